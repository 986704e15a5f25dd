"""``symbolic`` in three dimensions: Kane's equations in minimal coordinates (MODEL.md §11.6).

:mod:`.symbolic_spatial_model` derives M(q)·u̇ = f(q, u, loads) with ``KanesMethod`` from
the bodies (diag(I_ax, J, J) in body axes), the points (C on P, A on B) and the loads as
symbols (forces at the CMs with the weights, torques on the body frames, the elastic
riser's pull at C and A); 11 coordinates for the rigid riser, 12 for the elastic one.  The
attitudes are body-fixed z–y–x angles from the line of fire's frame F, singular where an
axis lies along ±F.z (horizontal, square to the line of fire); the run stops with a
one-line :class:`~crosscheck.errors.BackendError` naming the body when one comes within 10°
of it (:data:`~.symbolic_spatial_model.MAX_TILT_DEG`), and the paper's crosswind case
keeps every axis within 6° of the vertical plane of fire.

The physics is the shared one, called at run time, and only it:

- the loads (:func:`~crosscheck.physics.spatial_loads.parachute_loads3`,
  :func:`~crosscheck.physics.spatial_loads.projectile_loads3`) and the elastic riser's law
  (:func:`~crosscheck.physics.riser.elastic_tension` of the coordinate d and its rate) fill
  in the load symbols of Kane's forcing, which projects them on the partial velocities;
- the entrained air (MODEL.md §11.2) enters as a generalized inertia evaluated at run time:
  :func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3` gives M_a, I_a and the
  Kirchhoff force and moment (−Ṁ_a·u, the wind's terms, the Munk moment, −ȧ66·ω_⊥ and the
  rotating I_a's term).  M gains V_pᵀ·M_a·V_p + W_pᵀ·I_a·W_p and f gains
  −V_pᵀ·M_a·a_p0, with V_p = ∂v_p/∂u and a_p0 (P's CM acceleration at u̇ = 0) printed by
  sympy and W_p = ∂ω_p/∂u = R_p on P's three speeds (whose ω̇_p has no other part); the
  Kirchhoff force and moment are added to P's load symbols.  This is Kirchhoff's form of
  the relative flow's kinetic energy T_a, projected as Kane's method projects every load:
  the generalized forces Lagrange's equations of T_a would give.

scipy's DOP853 integrates (q, u, W) between the switching instants as the planar backend
does (W the work of :func:`~crosscheck.physics.spatial_energy.power3`).  The rigid riser's
tension follows from B's Newton equation (u̇'s first three components are B's CM
acceleration) through :func:`~crosscheck.physics.spatial_riser.tension_from_projectile3`,
whose transverse residual is reported as ``transverse_force``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import deadline
from ..errors import BackendError
from ..physics import params as P
from ..physics.frames import quaternion_from_matrix
from ..physics.riser import (
    MIN_LENGTH_FRACTION,
    elastic_tension,
    switch_value,
)
from ..physics.spatial_apparent_mass import kirchhoff_terms3
from ..physics.spatial_energy import power3
from ..physics.spatial_loads import flying_backwards, parachute_loads3, projectile_loads3
from ..physics.spatial_riser import tension_from_projectile3
from ..physics.spatial_wind import relative_velocity3
from ..physics.switching import auto
from .base import RawSolution
from .symbolic_numerics import (
    _accelerations,
    integrate_segments,
    opening_series,
    sample,
)
from .symbolic_spatial_model import (
    MAX_TILT_DEG,
    N_KINEMATICS,
    TILT_INDEX,
    TILT_NAMES,
    SpatialEquations,
    spatial_equations,
)

TILT_EVENTS = (4, 5, 6)  # after symbolic_numerics' four events
OK, NOT_FINITE, P_BACKWARDS, B_BACKWARDS = 0, 1, 2, 3


def equations_for3(p: np.ndarray) -> SpatialEquations:
    return spatial_equations(bool(p[P.ELASTIC] != 0.0))


def constants3(p: np.ndarray) -> tuple[float, ...]:
    """(mp, Jp, Iax_p, mb, Jb, Iax_b, lp, lc, lb, g, ψ): the order of the equations' ``c``."""
    keys = (P.MP, P.JP, P.IAX_P, P.MB, P.JB, P.IAX_B, P.LP, P.LC, P.LB, P.G, P.AZIMUTH)
    return tuple(float(p[i]) for i in keys)


@njit(cache=True)
def _state3(q, u, kin):
    """(r_p, v_p, e_p, ω_p, r_b, v_b, e_b, ω_b, ê, R_p) from q, u and the kinematics."""
    e_b = np.array([kin[0], kin[3], kin[6]])
    r_mat = kin[9:18].copy().reshape((3, 3))
    e_p = r_mat[:, 0].copy()
    return (
        kin[21:24].copy(), kin[24:27].copy(), e_p, kin[30:33].copy(),
        q[0:3].copy(), u[0:3].copy(), e_b, kin[27:30].copy(), kin[18:21].copy(), r_mat,
    )  # fmt: skip


@njit(cache=True)
def _loads3(t, y, kin, p):
    """The numbers the load symbols take at (t, y): ((F_p, M_p, F_b, M_b, T) as 13 floats,
    M_a, I_a, P's and B's loads without the Kirchhoff terms, the tension)."""
    n = y.size // 2
    q, u = y[:n], y[n : 2 * n]
    r_p, v_p, e_p, w_p, r_b, v_b, e_b, _, _, _ = _state3(q, u, kin)
    f_p, m_p = parachute_loads3(t, r_p, v_p, e_p, p)
    m_a, i_a, k_f, k_m = kirchhoff_terms3(t, r_p, v_p, e_p, w_p, p)
    f_b, m_b = projectile_loads3(t, r_b, v_b, e_b, p)
    tension = elastic_tension(q[n - 1], u[n - 1], p) if p[P.ELASTIC] != 0.0 else 0.0
    fp, mp = f_p + k_f, m_p + k_m
    loads = (
        fp[0], fp[1], fp[2], mp[0], mp[1], mp[2],
        f_b[0], f_b[1], f_b[2], m_b[0], m_b[1], m_b[2], tension,
    )  # fmt: skip
    return loads, m_a, i_a, f_p, m_p, f_b, m_b, tension


@njit(cache=True)
def _with_apparent_mass(mf, n, partials, m_a, i_a, r_p):
    """M and f (``mf``) with the entrained air's generalized inertia: M + V_pᵀ M_a V_p +
    W_pᵀ I_a W_p and f − V_pᵀ M_a a_p0 (W_p = R_p on P's speeds 8–10).  Written as loops:
    numba's ``@`` calls BLAS, whose overhead is most of the time at 3 × 11."""
    out = mf.copy()
    mv = np.zeros((3, n))  # M_a V_p
    ma0 = np.zeros(3)  # M_a a_p0
    for i in range(3):
        for k in range(3):
            for j in range(n):
                mv[i, j] += m_a[i, k] * partials[k * n + j]
            ma0[i] += m_a[i, k] * partials[3 * n + k]
    for i in range(n):
        for j in range(n):
            total = 0.0
            for k in range(3):
                total += partials[k * n + i] * mv[k, j]
            out[i * n + j] += total
        out[n * n + i] -= (
            partials[i] * ma0[0] + partials[n + i] * ma0[1] + partials[2 * n + i] * ma0[2]
        )
    for i in range(3):  # R_pᵀ I_a R_p on P's three speeds
        for j in range(3):
            total = 0.0
            for k in range(3):
                for m in range(3):
                    total += r_p[k, i] * i_a[k, m] * r_p[m, j]
            out[(8 + i) * n + 8 + j] += total
    return out


@njit(cache=True)
def _derivative3(t, y, kin, qd, partials, mf, m_a, i_a, f_p, m_p, f_b, m_b, tension, p):
    """((q̇, u̇, Ẇ), status) at (t, y) from Kane's M and f (``mf``, the loads filled in by
    :func:`_loads3`): the status is OK, NOT_FINITE (u̇ is not finite) or P_BACKWARDS /
    B_BACKWARDS (a body flies backwards along its axis, MODEL.md §11.3)."""
    n = y.size // 2
    q, u = y[:n], y[n : 2 * n]
    r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, _, r_mat = _state3(q, u, kin)
    udot = _accelerations(_with_apparent_mass(mf, n, partials, m_a, i_a, r_mat), n)
    out = np.empty(2 * n + 1)
    for i in range(n):
        out[i] = qd[i]
        out[n + i] = udot[i]
    d, d_dot = (q[n - 1], u[n - 1]) if p[P.ELASTIC] != 0.0 else (p[P.LC], 0.0)
    out[2 * n] = power3(t, r_p, v_p, e_p, w_p, f_p, m_p, v_b, w_b, f_b, m_b, tension, d, d_dot, p)
    status = OK
    if not np.isfinite(out).all():
        status = NOT_FINITE
    elif flying_backwards(relative_velocity3(v_p, r_p, t, p), e_p):
        status = P_BACKWARDS
    elif flying_backwards(relative_velocity3(v_b, r_b, t, p), e_b):
        status = B_BACKWARDS
    return out, status


def kinematics3(eq: SpatialEquations, y: np.ndarray, c) -> np.ndarray:
    """The :data:`N_KINEMATICS` numbers of ``eq.kinematics`` at y = (q, u, …)."""
    y = np.ascontiguousarray(y, dtype=float)
    out = np.empty(N_KINEMATICS)
    eq.kinematics(y[: eq.n], y[eq.n : 2 * eq.n], c, out)
    return out


def riser_force3(t: float, y: np.ndarray, p: np.ndarray, eq: SpatialEquations, c=None):
    """(tension, |transverse|), N, at (t, y): from B's Newton equation for the rigid riser
    (MODEL.md §4); for the elastic one the law's tension and the whole residual of B's
    equation with it."""
    c = constants3(p) if c is None else c
    n = eq.n
    y = np.ascontiguousarray(y, dtype=float)
    dy, _ = eq.derivative(t, y, p, c)
    kin = kinematics3(eq, y, c)
    _, _, _, _, _, f_b, _, law = _loads3(t, y[: 2 * n], kin, p)
    weight = np.array([0.0, -c[3] * c[9], 0.0])
    e_c = kin[18:21]
    tension, transverse = tension_from_projectile3(c[3], dy[n : n + 3], f_b + weight, e_c)
    if eq.elastic:
        return law, float(np.linalg.norm(transverse + (tension - law) * e_c))
    return tension, float(np.linalg.norm(transverse))


def _angles(r: np.ndarray) -> tuple[float, float, float]:
    """(a, b, c) of R = R_z(a)·R_y(b)·R_x(c) (body → world)."""
    return (
        math.atan2(r[1, 0], r[0, 0]),
        math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0])),
        math.atan2(r[2, 1], r[2, 2]),
    )


def initial_state3(start, p: np.ndarray, eq: SpatialEquations) -> np.ndarray:
    """(q, u, W = 0) at deployment from the common :class:`SpatialDeploymentState`; the
    parachute's CM velocity the kinematics give back is checked against the state's."""
    from ..physics.frames import cross, rotation_matrix

    r_b, r_p = rotation_matrix(start.q_b), rotation_matrix(start.q_p)
    e_b, e_p = r_b[:, 0], r_p[:, 0]
    chord = (start.r_b - p[P.LB] * e_b) - (start.r_p + p[P.LP] * e_p)
    d = float(np.linalg.norm(chord))
    e_c = chord / d
    # the angles are the line of fire's frame F's: R_F = rotation about y by −ψ
    cos_psi, sin_psi = math.cos(p[P.AZIMUTH]), math.sin(p[P.AZIMUTH])
    r_f = np.array([[cos_psi, 0.0, -sin_psi], [0.0, 1.0, 0.0], [sin_psi, 0.0, cos_psi]])
    f_c = r_f.T @ e_c
    a_c = math.atan2(f_c[1], f_c[0])
    b_c = math.atan2(-f_c[2], math.hypot(f_c[0], f_c[1]))
    v_a = start.v_b - p[P.LB] * cross(start.omega_b, e_b)
    v_c = start.v_p + p[P.LP] * cross(start.omega_p, e_p)
    d_dot = float((v_a - v_c) @ e_c)
    e_c_dot = r_f.T @ ((v_a - v_c - d_dot * e_c) / d)
    da = e_c_dot @ np.array([-math.sin(a_c), math.cos(a_c), 0.0]) / math.cos(b_c)
    db = e_c_dot @ np.array(
        [-math.sin(b_c) * math.cos(a_c), -math.sin(b_c) * math.sin(a_c), -math.cos(b_c)]
    )
    q = [*start.r_b, *_angles(r_f.T @ r_b), a_c, b_c, *_angles(r_f.T @ r_p)]
    u = [*start.v_b, *(r_b.T @ start.omega_b), da, db, *(r_p.T @ start.omega_p)]
    if eq.elastic:
        q.append(d)
        u.append(d_dot)
    y = np.array([*q, *u, 0.0])
    kin = kinematics3(eq, y, constants3(p))
    scale = max(1.0, float(np.linalg.norm(start.v_p)))
    size = max(1.0, float(np.linalg.norm(start.r_p)))
    if (
        np.linalg.norm(kin[21:24] - start.r_p) > 1e-12 * size
        or np.linalg.norm(kin[24:27] - start.v_p) > 1e-9 * scale
    ):
        raise BackendError(
            "symbolic: the deployment state is not consistent with the riser: P's CM at "
            f"{start.r_p} with {start.v_p} m/s is not where its joints put it, {kin[21:27]}"
        )
    return y


def _tilt_error(t: float, k: int, angle: float) -> BackendError:
    return BackendError(
        f"symbolic: {TILT_NAMES[k]} comes within {90.0 - math.degrees(abs(angle)):.3g}° of "
        f"the horizontal normal to the line of fire at t = {t:.6g} s, where the spatial "
        f"model's body-fixed angles are singular; it stops {90.0 - MAX_TILT_DEG:g}° before "
        "(newton has no such limit)"
    )


def _right_hand_side3(eq: SpatialEquations, p: np.ndarray):
    c = constants3(p)
    derivative = eq.derivative

    def rhs(t, y):
        deadline.check()
        out, status = derivative(t, y, p, c)
        if status == NOT_FINITE:
            raise BackendError(f"symbolic: integration failed: u̇ is not finite at t = {t:.6g} s")
        if status != OK:
            body = "the parachute" if status == P_BACKWARDS else "the projectile"
            raise BackendError(
                f"symbolic: {body} flies backwards along its axis at t = {t:.6g} s (total "
                "angle of attack 180°: the normal direction is undefined, MODEL.md §11.3)"
            )
        return out

    return rhs


def _events3(eq: SpatialEquations, p: np.ndarray) -> list:
    """stop, design, [riser, closing for the elastic riser, else never-firing stand-ins],
    then one tilt event per angle b (B's, the riser's, P's)."""
    n = eq.n

    def stop(_t, y):
        return y[1] - p[P.STOP_ALTITUDE]

    def design(_t, y):
        return y[1] - p[P.DESIGN_ALTITUDE]

    stop.terminal, stop.direction = True, -1.0
    design.direction = -1.0
    sign = 1.0 if p[P.RISER_MODE] == P.TAUT else -1.0

    def riser(_t, y):
        return sign * switch_value(y[n - 1], y[2 * n - 1], p) if eq.elastic else 1.0

    def closing(_t, y):
        return y[n - 1] - MIN_LENGTH_FRACTION * p[P.LC] if eq.elastic else 1.0

    riser.terminal, riser.direction = True, -1.0
    closing.terminal, closing.direction = True, -1.0
    limit = math.cos(math.radians(MAX_TILT_DEG))
    tilts = []
    for k in TILT_INDEX:

        def tilt(_t, y, k=k):
            return math.cos(y[k]) - limit

        tilt.terminal, tilt.direction = True, -1.0
        tilts.append(tilt)
    return [stop, design, riser, closing, *tilts]


def integrate3(eq: SpatialEquations, p: np.ndarray, y0: np.ndarray, t0: float, max_time, settings):
    """Integrate from (t0, y0) to the stop altitude or t0 + max_time, segment by segment
    (:func:`~crosscheck.backends.symbolic_numerics.integrate_segments`, as in the plane),
    refusing an attitude that comes near the angles' singularity (at the start and at the
    tilt events)."""
    n = eq.n
    for k, index in enumerate(TILT_INDEX):
        if math.cos(y0[index]) <= math.cos(math.radians(MAX_TILT_DEG)):
            raise _tilt_error(t0, k, y0[index])

    def tilted(k, t, y):
        j = TILT_EVENTS.index(k)
        raise _tilt_error(t, j, y[TILT_INDEX[j]])

    riser_of = (lambda y: (float(y[n - 1]), float(y[2 * n - 1]))) if eq.elastic else None
    return integrate_segments(
        lambda q: _right_hand_side3(eq, q), lambda q: _events3(eq, q), riser_of, p, y0, t0,
        max_time, settings, other_event=tilted,
    )  # fmt: skip


def channels3(eq: SpatialEquations, p: np.ndarray, t_out: np.ndarray, ys: np.ndarray) -> dict:
    """The raw channels of the spatial contract at the times ``t_out`` with states ``ys``."""
    c = constants3(p)
    pa = auto(p)
    n = eq.n
    rows = len(t_out)
    out = {k: np.empty((rows, 3)) for k in ("r_p", "v_p", "r_b", "v_b", "omega_p", "omega_b")}
    out.update({k: np.empty((rows, 4)) for k in ("q_p", "q_b")})
    tension, transverse = np.empty(rows), np.empty(rows)
    length, rate = np.empty(rows), np.empty(rows)
    for i, (t, y) in enumerate(zip(t_out, ys, strict=True)):
        kin = kinematics3(eq, y, c)
        r_p, v_p, _, w_p, r_b, v_b, _, w_b, e_c, r_mat = _state3(y[:n], y[n : 2 * n], kin)
        out["r_p"][i], out["v_p"][i], out["r_b"][i], out["v_b"][i] = r_p, v_p, r_b, v_b
        out["omega_p"][i], out["omega_b"][i] = w_p, w_b
        out["q_p"][i] = quaternion_from_matrix(r_mat)
        out["q_b"][i] = quaternion_from_matrix(kin[0:9].copy().reshape((3, 3)))
        tension[i], transverse[i] = riser_force3(float(t), y, pa, eq, c)
        length[i], rate[i] = (y[n - 1], y[2 * n - 1]) if eq.elastic else (p[P.LC], 0.0)
    if not (np.all(np.isfinite(tension)) and np.all(np.isfinite(transverse))):
        raise BackendError("symbolic: the riser force is not finite")
    out.update(
        t=np.asarray(t_out, dtype=float),
        tension=tension,
        riser_length=length,
        riser_rate=rate,
        work=ys[:, 2 * n].copy(),
        transverse_force=transverse,
    )
    return out


def solve_spatial(scenario, start, p: np.ndarray, settings) -> RawSolution:
    """The spatial descent of ``scenario`` from ``start`` (a ``SpatialDeploymentState``)."""
    eq = equations_for3(p)
    sim = scenario.simulation
    t0 = float(start.time)
    y0 = initial_state3(start, p, eq)
    segments, events = integrate3(eq, p, y0, t0, sim.max_time, settings)
    t_end = segments[-1].t1

    def rows_at(t_last: float, step: float) -> dict[str, np.ndarray]:
        t_grid = t0 + np.arange(int((t_last - t0) / step) + 2) * step
        t_out = np.append(t_grid[t_grid < t_last], t_last)
        ys = sample(segments, t_out)
        ys[0] = y0
        return channels3(eq, p, t_out, ys)

    raw_events = {}
    if "design" in events:
        t_d, y_d = events["design"]
        v_b = float(np.linalg.norm(y_d[eq.n : eq.n + 3]))
        raw_events["design_altitude"] = {"t": t_d, "v_b": v_b}
    if eq.elastic:
        raw_events["riser_switches"] = events["riser_switches"][:1000]
    return RawSolution(
        channels=rows_at(t_end, sim.output_step),
        rows_at=rows_at,
        reached_stop="stop" in events,
        stats=events["stats"],
        events=raw_events,
        fine=_opening_series3(segments, eq, p, t0, sim.max_time),
    )


def prepare_spatial(start, p: np.ndarray) -> None:
    """Derive (or load) and compile the spatial equations and the shared physics they call,
    off the clock."""
    import scipy.integrate  # noqa: F401

    eq = equations_for3(p)
    y0 = initial_state3(start, p, eq)
    _right_hand_side3(eq, p)(start.time, y0)
    riser_force3(start.time, y0, auto(p), eq)


def _opening_series3(segments, eq, p, t0: float, max_time: float):
    """:attr:`RawSolution.fine` (:func:`~.symbolic_numerics.opening_series`)."""
    c = constants3(p)
    return opening_series(
        segments, lambda t, y, q: riser_force3(t, y, q, eq, c)[0], p, t0, max_time
    )
