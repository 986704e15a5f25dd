"""``lagrange``: the paper's Lagrange equations, eq. 12 as derived (MODEL.md §2, §10).

A(q) q̈ = B(q) q̇² + C(q, q̇) + Q, with q = (xp, yp, φp, φc, φb) for the rigid riser and
q = (xp, yp, φp, φc, φb, d) for the elastic one (MODEL.md §10.2).  A is the paper's (it is
right); B and C are the derived ones (``crosscheck errata`` lists where the printed ones
differ).  The equations are assembled from their two bodies:

- B's CM r_b = r_p + lp e(φp) + d e(φc) + lb e(φb) gives its Jacobian J (2 × n) and the
  velocity-product term γ of r̈_b = J q̈ + γ; B contributes mb JᵀJ to A and
  Jᵀ(F_b − mb g ŷ − mb γ) to the right-hand side, and its moment to the φb equation (the rows
  and columns of the rigid riser's 5 coordinates are the paper's A, B q̇² and C);
- P's CM is (xp, yp): its mass and apparent mass and its loads with the apparent mass's
  Kirchhoff terms come from :func:`~crosscheck.physics.loads.parachute_loads` and
  :func:`~crosscheck.physics.apparent_mass.kirchhoff_terms` (time-dependent with inflation,
  air-relative with wind);
- the elastic riser's law gives the generalized force −T on d.

The right-hand side and the integrator are compiled with numba.  The state also carries the
work W of the non-conservative loads (the energy balance's, MODEL.md §10).  The rigid riser's
tension is recovered from B's Newton equation (MODEL.md §4), and the transverse component of
that equation, which must vanish for a massless link, is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from ..integrate import RECORD, SWITCH, TERMINAL, precompile, solve, specialize
from ..physics import params as P
from ..physics.energy import PowerTerms, power_from
from ..physics.geometry import projectile_state
from ..physics.loads import parachute_dynamics, projectile_loads
from ..physics.riser import (
    elastic_tension,
    riser_event_values,
    tension_from_projectile,
)
from ..physics.switching import configurator
from ..tolerances import ENERGY_RESIDUAL_LIMIT
from .base import (
    Backend,
    BackendSettings,
    Capability,
    opening_series,
    rows_from_runs,
    solution_to_raw,
    switch_events,
)

EVENT_KINDS = (TERMINAL, RECORD, SWITCH, TERMINAL)  # stop, design altitude, riser, closing
RISER_EVENT, CLOSING_EVENT = 2, 3


@njit(cache=True)
def n_coordinates(p) -> int:
    """5 with the rigid riser, 6 (… and d) with the elastic one."""
    return 6 if p[P.ELASTIC] != 0.0 else 5


@njit(cache=True)
def _solve_spd(A, b, n):
    """Solve A x = b in place (b ← x) for a small symmetric positive-definite A (Cholesky)."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= A[i, k] * A[j, k]
            A[i, j] = v / d
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= A[i, k] * b[k]
        b[i] = v / A[i, i]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for k in range(i + 1, n):
            v -= A[k, i] * b[k]
        b[i] = v / A[i, i]


@njit(cache=True)
def _projectile_kinematics(y, n, p, J, gamma):
    """B's CM (xb, yb, vxb, vyb) and, into J (2, n) and γ (2,), r̈_b = J q̈ + γ."""
    lp, lb = p[P.LP], p[P.LB]
    d = y[5] if n == 6 else p[P.LC]
    d_dot = y[n + 5] if n == 6 else 0.0
    xb, yb, vxb, vyb = y[0], y[1], y[n], y[n + 1]
    J[0, 0], J[1, 0], J[0, 1], J[1, 1] = 1.0, 0.0, 0.0, 1.0
    gamma[0], gamma[1] = 0.0, 0.0
    for k in range(3):
        ell = lp if k == 0 else (d if k == 1 else lb)
        s, c = math.sin(y[2 + k]), math.cos(y[2 + k])
        w = y[n + 2 + k]
        xb += ell * c
        yb -= ell * s
        vxb -= ell * w * s
        vyb -= ell * w * c
        J[0, 2 + k], J[1, 2 + k] = -ell * s, -ell * c  # ∂r_b/∂φk = −ℓk n(φk)
        gamma[0] -= ell * w * w * c  # −ℓk φ̇k² e(φk)
        gamma[1] += ell * w * w * s
    if n == 6:
        s, c = math.sin(y[3]), math.cos(y[3])
        w = y[n + 3]
        J[0, 5], J[1, 5] = c, -s  # ∂r_b/∂d = e(φc)
        vxb += d_dot * c
        vyb -= d_dot * s
        gamma[0] -= 2.0 * d_dot * w * s  # −2 ḋ φ̇c n(φc)
        gamma[1] -= 2.0 * d_dot * w * c
    return xb, yb, vxb, vyb


@njit(cache=True)
def accelerations_into(t, y, p, A, rhs, J, gamma):
    """q̈ into ``rhs`` (n,) for the state y = (q, q̇, …), with A (n, n) as work space.

    Returns (Fbx, Fby, T, power): the force on B but the riser's (weight included), the riser
    tension of an elastic riser (NaN for the rigid one, whose tension follows from q̈) and the
    energy balance's dh/dt.
    """
    n = n_coordinates(p)
    mp, mb, g = p[P.MP], p[P.MB], p[P.G]
    vx, vy, phi_p, w_p = y[n], y[n + 1], y[2], y[n + 2]
    # P: loads, apparent mass and its Kirchhoff terms (shared physics)
    fpx, fpy, mzp, mxx, mxy, myy, a66, kx, ky, kz, dT_dt, frozen = parachute_dynamics(
        t, y[1], vx, vy, phi_p, w_p, p
    )
    # B: kinematics and loads
    xb, yb, vxb, vyb = _projectile_kinematics(y, n, p, J, gamma)
    fbx, fby, mzb = projectile_loads(t, yb, vxb, vyb, y[4], p)
    gx, gy = fbx - mb * gamma[0], fby - mb * g - mb * gamma[1]
    for i in range(n):
        for k in range(i, n):
            A[i, k] = A[k, i] = mb * (J[0, i] * J[0, k] + J[1, i] * J[1, k])
        rhs[i] = J[0, i] * gx + J[1, i] * gy
    A[0, 0] += mp + mxx
    A[0, 1] += mxy
    A[1, 0] += mxy
    A[1, 1] += mp + myy
    A[2, 2] += p[P.JP] + a66
    A[4, 4] += p[P.JB]
    rhs[0] += fpx + kx
    rhs[1] += fpy + ky - mp * g
    rhs[2] -= mzp + kz  # a counter-clockwise moment on a clockwise angle
    rhs[4] -= mzb
    tension, d, d_dot = np.nan, p[P.LC], 0.0
    if n == 6:
        d, d_dot = y[5], y[n + 5]
        tension = elastic_tension(d, d_dot, p)
        rhs[5] -= tension
    riser_tension = 0.0 if n == 5 else tension  # NaN for the rigid riser: not computed here
    dh = power_from(
        PowerTerms(
            vxp=vx,
            vyp=vy,
            dphip=w_p,
            fpx=fpx,
            fpy=fpy,
            mzp=mzp,
            vxb=vxb,
            vyb=vyb,
            dphib=y[n + 4],
            fbx=fbx,
            fby=fby,
            mzb=mzb,
            tension=riser_tension,
            d=d,
            d_dot=d_dot,
            dT_dt=dT_dt,
            frozen=frozen,
        ),
        p,
    )
    _solve_spd(A, rhs, n)
    return fbx, fby - mb * g, tension, dh


@njit(cache=True)
def rhs(t, y, p, out):
    """(q̇, q̈, Ẇ) into ``out`` for the integrator."""
    n = n_coordinates(p)
    for i in range(n):
        out[i] = y[n + i]
    work = np.empty(n * n + 2 * n + 2)  # one allocation for A, J and γ
    A = work[: n * n].reshape((n, n))
    J = work[n * n : n * n + 2 * n].reshape((2, n))
    _, _, _, dh = accelerations_into(t, y, p, A, out[n : 2 * n], J, work[n * n + 2 * n :])
    out[2 * n] = dh


@njit(cache=True)
def events(t, y, p):
    """Stop altitude, design altitude (B's CM), the riser's switch, and d → 0."""
    n = n_coordinates(p)
    g = np.empty(4)
    g[2] = g[3] = 1.0  # the rigid riser's: never crossed
    _, yb, _, _ = _projectile_kinematics(y, n, p, np.empty((2, n)), np.empty(2))
    g[0] = yb - p[P.STOP_ALTITUDE]
    g[1] = yb - p[P.DESIGN_ALTITUDE]
    if n == 6:
        riser_event_values(g, y[5], y[n + 5], p)
    return g


@njit(cache=True)
def riser_forces(ts, ys, p):
    """(tension, transverse, d, ḋ) at every sample (t, y).

    The rigid riser's tension is recovered from B's Newton equation, T = −(mb a_b − F_b)·e(φc)
    (MODEL.md §4), and ``transverse`` is that equation's component along n(φc), which vanishes
    for a massless riser.  The elastic riser's tension is its law, and ``transverse`` the
    whole residual |mb a_b − F_b + T e(φc)| of B's equation, which vanishes too.
    """
    n = n_coordinates(p)
    out = np.empty((ys.shape[0], 4))
    A, ddq, J, gamma = np.empty((n, n)), np.empty(n), np.empty((2, n)), np.empty(2)
    for r in range(ys.shape[0]):
        y = ys[r]
        fbx, fby, t_law, _ = accelerations_into(ts[r], y, p, A, ddq, J, gamma)
        ax = gamma[0]
        ay = gamma[1]
        for i in range(n):
            ax += J[0, i] * ddq[i]
            ay += J[1, i] * ddq[i]
        tension, transverse = tension_from_projectile(p[P.MB], ax, ay, fbx, fby, y[3])
        if n == 6:
            transverse = math.hypot(tension - t_law, transverse)
            tension = t_law
            out[r, 2], out[r, 3] = y[5], y[n + 5]
        else:
            out[r, 2], out[r, 3] = p[P.LC], 0.0
        out[r, 0], out[r, 1] = tension, transverse
    return out


@njit(cache=True)
def accelerations(t, y, p):
    """q̈ (n,) and the force on B but the riser's (Fx, Fy, weight included) at (t, q, q̇)."""
    n = n_coordinates(p)
    ddq = np.empty(n)
    fbx, fby, _, _ = accelerations_into(
        t, y, p, np.empty((n, n)), ddq, np.empty((2, n)), np.empty(2)
    )
    return ddq, fbx, fby


@njit(cache=True)
def riser_force(t, y, p):
    """(tension, transverse) at one state: :func:`riser_forces` of one row."""
    out = riser_forces(np.array([t]), y.reshape(1, -1), p)
    return out[0, 0], out[0, 1]


KERNEL = specialize(rhs, events)


@dataclass(frozen=True)
class LagrangeSettings(BackendSettings):
    """Numerical settings of ``lagrange`` (compiled DOP853)."""

    rtol: float = 1e-11
    atol: float = 1e-11
    max_step: float = 0.5  # s; keeps the step from skipping a short transient
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["lagrange"]

    def validate(self):
        return self.check_tolerances() or self.check_positive("max_step")


def riser_of(y: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(d, ḋ) of a state of the elastic riser's six coordinates."""
    return float(y[5]), float(y[11])


def initial_state(start, p: np.ndarray) -> np.ndarray:
    """(q, q̇, W = 0) at deployment, with 5 or 6 coordinates."""
    state = start.state_with_length if p[P.ELASTIC] != 0.0 else start.state
    return np.append(state, 0.0)


class LagrangeBackend(Backend):
    name = "lagrange"
    description = (
        "Lagrange equations (eq. 12 as derived; 6 coordinates with an elastic "
        "riser), numba-compiled RHS and DOP853"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.TRANSVERSE_FORCE
        | Capability.INFLATION
        | Capability.ELASTIC_RISER
        | Capability.WIND
    )
    integrator = "DOP853 (compiled, adaptive, 7th-order dense output, restarts at switches)"
    Settings = LagrangeSettings

    def engine_version(self) -> str:
        return f"numba {numba.__version__}"

    def prepare(self, scenario, start, p, settings):
        y0 = initial_state(start, p)
        precompile(KERNEL, y0, start.time, p, EVENT_KINDS)
        riser_forces(np.array([start.time]), y0[None, :], p)

    def _solve(self, scenario, start, p, settings):
        sim = scenario.simulation
        n = int(n_coordinates(p))

        def run(t_end, dt_out):
            return solve(
                KERNEL,
                initial_state(start, p),
                start.time,
                t_end,
                dt_out,
                p,
                kinds=EVENT_KINDS,
                rtol=settings.rtol,
                atol=settings.atol,
                max_step=settings.max_step,
                breakpoints=P.time_breakpoints(p),
                configure=configurator(riser_of if n == 6 else None, RISER_EVENT),
            )

        sol = run(start.time + sim.max_time, sim.output_step)
        raw = solution_to_raw(self.name, sol, closing_event=CLOSING_EVENT)
        raw.fine = opening_series(
            run, lambda tt, yy, pv: riser_forces(tt, yy, pv)[:, 0], start.time, p, sim.max_time
        )
        if p[P.ELASTIC] != 0.0:
            raw.events["riser_switches"] = switch_events(sol, p, RISER_EVENT)

        def channels_of(s):
            forces = riser_forces(s.t, s.y, p)
            return {
                "t": s.t,
                "q": s.y[:, :n],
                "dq": s.y[:, n : 2 * n],
                "work": s.y[:, 2 * n],
                "tension": forces[:, 0],
                "transverse_force": forces[:, 1],
                "riser_length": forces[:, 2],
                "riser_rate": forces[:, 3],
            }

        raw.channels.update(channels_of(sol))
        raw.rows_at = rows_from_runs(run, channels_of)
        if "design_altitude" in raw.events:
            e = sol.event_y[1]
            _, _, vx, vy = projectile_state(e[:n], e[n : 2 * n], p)
            raw.events["design_altitude"]["v_b"] = math.hypot(vx, vy)
        return raw
