"""The compiled right-hand side of ``newton`` in three dimensions (MODEL.md §11.2, §11.6).

State (27): r_p, v_p, q_p, ω_p, r_b, v_b, q_b, ω_b, W: P's and B's CM position and velocity,
unit quaternion (w, x, y, z; body → world) and angular velocity (world axes), and the work W
of the non-conservative loads.  Every load, tensor and Kirchhoff term comes from the shared
spatial physics; this module writes the mechanics only:

- P: (mp I + M_a) v̇_p = F + K + T ê − mp g ŷ and (I_p + I_a) ω̇_p = M + K_M − ω_p × (I_p ω_p)
  + lp e_p × T ê, with K, K_M the apparent mass's Kirchhoff force and moment
  (:func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3`: the Munk moment,
  −ȧ66 ω_⊥ and −ω_p × (I_a ω_p)).  With P's own gyroscopic term the moment is MODEL.md
  §11.2's −ȧ66 ω_⊥ − (I_ax − J − a66)(e·ω_p)(ω_p × e) − u × (M_a u).
- B, a plain rigid body: mb v̇_b = F_b − T ê − mb g ŷ, I_b ω̇_b = M_b − ω_b × (I_b ω_b)
  + (−lb e_b) × (−T ê).
- q̇ = ½ (0, ω) ⊗ q − γ (|q|² − 1) q: the second term (γ = ``p[QUATERNION_GAIN]``) pulls the
  norm back to 1 without touching the rotation, as Baumgarte's terms pull the riser back to
  its length; the physics uses q/|q|.
- Rigid riser: T from the acceleration-level constraint g̈ + 2ζω ġ + ω² g = 0,
  g = ½(|A − C|² − lc²); both bodies' accelerations are affine in T (a = a⁰ + T a¹), so is
  the residual, and T is one division.  Elastic riser: T from the tension-only law of
  d = |A − C| and ḋ.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..integrate import RECORD, SWITCH, TERMINAL, specialize
from ..physics import params as P
from ..physics.apparent_mass import apparent_mass_at
from ..physics.atmosphere import density
from ..physics.frames import body_axis, cross3, quaternion_rate
from ..physics.riser import riser_event_values
from ..physics.spatial_apparent_mass import apparent_energy3_from, kirchhoff_terms3_from
from ..physics.spatial_body import gyroscopic_moment, point_acceleration, solve_axisymmetric
from ..physics.spatial_energy import power3_from
from ..physics.spatial_loads import flying_backwards, parachute_loads3_from, projectile_aero3
from ..physics.spatial_riser import elastic_riser_loads, riser_geometry, riser_pull
from ..physics.spatial_wind import relative_velocity3, wind3_tuples

# the state's layout
R_P, V_P, Q_P, W_P, R_B, V_B, Q_B, W_B, WORK = 0, 3, 6, 10, 13, 16, 19, 23, 26
N_STATE = 27
# after the packed physics: the Baumgarte gains 2ζω and ω², and the quaternions' norm gain γ
ZETA_OMEGA, OMEGA2, QUATERNION_GAIN = P.N_PARAMS, P.N_PARAMS + 1, P.N_PARAMS + 2
# stop, design altitude, riser taut/slack, closing, closest approach (d·ḋ from < 0 to > 0)
EVENT_KINDS = (TERMINAL, RECORD, SWITCH, TERMINAL, SWITCH)
RISER_EVENT, CLOSING_EVENT, APPROACH_EVENT = 2, 3, 4


@njit(cache=True)
def _axes(y):
    """(e_p, e_b): the bodies' axes of the normalised quaternions."""
    return body_axis(y[Q_P : Q_P + 4]), body_axis(y[Q_B : Q_B + 4])


@njit(cache=True)
def riser_state(y, p):
    """(d, ḋ, ê) of the state ``y``."""
    e_p, e_b = _axes(y)
    return _riser(y, p, e_p, e_b)


@njit(cache=True)
def _riser(y, p, e_p, e_b):
    """:func:`riser_state` of the bodies' axes already computed."""
    return riser_geometry(
        y[R_P : R_P + 3],
        e_p,
        y[V_P : V_P + 3],
        y[W_P : W_P + 3],
        y[R_B : R_B + 3],
        e_b,
        y[V_B : V_B + 3],
        y[W_B : W_B + 3],
        p,
    )


@njit(cache=True)
def _responses(t, y, p, e_p, e_b, e_c):
    """The bodies' accelerations without the riser and per unit tension.

    Returns (base, unit, loads, rates): ``base`` and ``unit`` are (a_p, α_p, a_b, α_b) at
    T = 0 and their change per newton of tension; ``loads`` = (f_p, m_p, f_b, m_b) the
    external loads without weight, and ``rates`` = (∂T_a/∂t, frozen) the apparent mass's
    terms, for the energy balance.  The density and the wind at each CM are evaluated once.
    """
    r_p, v_p, w_p = y[R_P : R_P + 3], y[V_P : V_P + 3], y[W_P : W_P + 3]
    r_b, v_b, w_b = y[R_B : R_B + 3], y[V_B : V_B + 3], y[W_B : W_B + 3]
    rho_p = density(r_p[1], p)
    wind_p, dw_dy, dw_dt = wind3_tuples(r_p, t, p)
    u_p = (v_p[0] - wind_p[0], v_p[1] - wind_p[1], v_p[2] - wind_p[2])
    coefficients = apparent_mass_at(t, rho_p, p)
    f_p, m_p = parachute_loads3_from(t, u_p, e_p, rho_p, p)
    m_axes, i_axes, k_force, k_moment = kirchhoff_terms3_from(
        v_p, u_p, e_p, w_p, coefficients, dw_dy, dw_dt
    )
    _, dT_dt, frozen = apparent_energy3_from(
        r_p[1], v_p, e_p, w_p, rho_p, coefficients, wind_p, dw_dt, p
    )
    wind_b = wind3_tuples(r_b, t, p)[0]
    u_b = (v_b[0] - wind_b[0], v_b[1] - wind_b[1], v_b[2] - wind_b[2])
    f_b, m_b = projectile_aero3(u_b, e_b, density(r_b[1], p), p)
    mp, mb, g = p[P.MP], p[P.MB], p[P.G]
    # mp I + M_a and I_p + I_a are axisymmetric about e_p, B's inertia about e_b
    mass_along, mass_across = mp + m_axes[0], mp + m_axes[1]
    inertia_along, inertia_across = p[P.IAX_P] + i_axes[0], p[P.JP] + i_axes[1]
    gyro_p = gyroscopic_moment(w_p, e_p, p[P.IAX_P], p[P.JP])
    gyro_b = gyroscopic_moment(w_b, e_b, p[P.IAX_B], p[P.JB])
    # the sums in the Kirchhoff terms' and the gyroscopic moments' own arrays
    force_p, moment_p, moment_b = k_force, k_moment, gyro_b
    for i in range(3):
        force_p[i] += f_p[i]
        moment_p[i] = (moment_p[i] + m_p[i]) + gyro_p[i]
        moment_b[i] += m_b[i]
    force_p[1] -= mp * g
    force_b = (f_b[0] / mb, f_b[1] / mb - g, f_b[2] / mb)
    base = (
        solve_axisymmetric(e_p, mass_along, mass_across, force_p),
        solve_axisymmetric(e_p, inertia_along, inertia_across, moment_p),
        force_b,
        solve_axisymmetric(e_b, p[P.IAX_B], p[P.JB], moment_b),
    )
    uf_p, um_p, uf_b, um_b = riser_pull(1.0, e_c, e_p, e_b, p)
    unit = (
        solve_axisymmetric(e_p, mass_along, mass_across, uf_p),
        solve_axisymmetric(e_p, inertia_along, inertia_across, um_p),
        (uf_b[0] / mb, uf_b[1] / mb, uf_b[2] / mb),
        solve_axisymmetric(e_b, p[P.IAX_B], p[P.JB], um_b),
    )
    return base, unit, (f_p, m_p, f_b, m_b), (dT_dt, frozen)


@njit(cache=True)
def _constraint(y, base, unit, p, e_p, e_b):
    """(r0, r1): g̈ + 2ζω ġ + ω² g of the rigid riser, r0 + T r1, for the accelerations
    ``base`` + T ``unit`` (each (a_p, α_p, a_b, α_b))."""
    lp, lb = p[P.LP], p[P.LB]
    w_p, w_b = y[W_P : W_P + 3], y[W_B : W_B + 3]
    arm_p = (lp * e_p[0], lp * e_p[1], lp * e_p[2])
    arm_b = (-lb * e_b[0], -lb * e_b[1], -lb * e_b[2])
    a_c = point_acceleration(base[0], base[1], w_p, arm_p)
    a_a = point_acceleration(base[2], base[3], w_b, arm_b)
    turn_p, turn_b = cross3(w_p, arm_p), cross3(w_b, arm_b)
    # per unit tension the joints' accelerations have no velocity terms: a + α × r
    unit_p, unit_b = cross3(unit[1], arm_p), cross3(unit[3], arm_b)
    gap = rate = second = slope = 0.0
    for i in range(3):
        chord = (y[R_B + i] + arm_b[i]) - (y[R_P + i] + arm_p[i])
        # v_A − v_C: its part along ê is ḋ; the rest is the chord's turning
        v_rel = (y[V_B + i] + turn_b[i]) - (y[V_P + i] + turn_p[i])
        gap += chord * chord
        rate += chord * v_rel
        second += v_rel * v_rel + chord * (a_a[i] - a_c[i])
        slope += chord * ((unit[2][i] + unit_b[i]) - (unit[0][i] + unit_p[i]))
    gap = 0.5 * (gap - p[P.LC] ** 2)
    return second + p[ZETA_OMEGA] * rate + p[OMEGA2] * gap, slope


@njit(cache=True)
def _combined(a, tension, b):
    """a + T b of two 3-vectors, a tuple."""
    return a[0] + tension * b[0], a[1] + tension * b[1], a[2] + tension * b[2]


@njit(cache=True)
def solve_tension(t, y, p):
    """(tension, (a_p, α_p, a_b, α_b), dh/dt): the riser's tension (the stabilized
    constraint's, or the elastic law's), the bodies' accelerations and the energy balance's
    rate (:func:`~crosscheck.physics.spatial_energy.power3`)."""
    e_p, e_b = _axes(y)
    r_p, v_p, w_p = y[R_P : R_P + 3], y[V_P : V_P + 3], y[W_P : W_P + 3]
    r_b, v_b, w_b = y[R_B : R_B + 3], y[V_B : V_B + 3], y[W_B : W_B + 3]
    if p[P.ELASTIC] != 0.0:
        tension, d, d_dot, _, _, _, _ = elastic_riser_loads(
            r_p, e_p, v_p, w_p, r_b, e_b, v_b, w_b, p
        )
        _, _, e_c = _riser(y, p, e_p, e_b)
        base, unit, loads, rates = _responses(t, y, p, e_p, e_b, e_c)
    else:
        d, d_dot, e_c = _riser(y, p, e_p, e_b)
        base, unit, loads, rates = _responses(t, y, p, e_p, e_b, e_c)
        r0, r1 = _constraint(y, base, unit, p, e_p, e_b)
        tension = -r0 / r1  # the residual is affine in T
    acc = (
        _combined(base[0], tension, unit[0]),
        _combined(base[1], tension, unit[1]),
        _combined(base[2], tension, unit[2]),
        _combined(base[3], tension, unit[3]),
    )
    f_p, m_p, f_b, m_b = loads
    dh = power3_from(
        v_p, w_p, f_p, m_p, v_b, w_b, f_b, m_b, tension, d, d_dot, rates[0], rates[1], p
    )
    return tension, acc, dh


@njit(cache=True)
def dot4(a, b) -> float:
    """a·b of two quaternions."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


@njit(cache=True)
def _quaternion_rate(q, omega, gain, out, at):
    """½ (0, ω) ⊗ q − γ (|q|² − 1) q, written to out[at : at + 4]."""
    rate = quaternion_rate(q, omega)
    k = gain * (dot4(q, q) - 1.0)
    for i in range(4):
        out[at + i] = rate[i] - k * q[i]


@njit(cache=True)
def rhs(t, y, p, out):
    _, acc, dh = solve_tension(t, y, p)
    gain = p[QUATERNION_GAIN]
    _quaternion_rate(y[Q_P : Q_P + 4], y[W_P : W_P + 3], gain, out, Q_P)
    _quaternion_rate(y[Q_B : Q_B + 4], y[W_B : W_B + 3], gain, out, Q_B)
    for i in range(3):
        out[R_P + i] = y[V_P + i]
        out[V_P + i] = acc[0][i]
        out[W_P + i] = acc[1][i]
        out[R_B + i] = y[V_B + i]
        out[V_B + i] = acc[2][i]
        out[W_B + i] = acc[3][i]
    out[WORK] = dh


@njit(cache=True)
def events(t, y, p):
    g = np.empty(5)
    g[2] = g[3] = g[4] = 1.0  # the rigid riser's: never crossed
    g[0] = y[R_B + 1] - p[P.STOP_ALTITUDE]
    g[1] = y[R_B + 1] - p[P.DESIGN_ALTITUDE]
    if p[P.ELASTIC] != 0.0:
        d, d_dot, _ = riser_state(y, p)
        riser_event_values(g, d, d_dot, p)
        # d = |A − C| cannot go negative: bodies that pass through each other show only as a
        # minimum of d, which a step can straddle; stop at every minimum and look there
        g[4] = -d * d_dot
    return g


@njit(cache=True)
def tensions(ts, ys, p):
    """The tension at each sample (the law's own, as the right-hand side evaluates it)."""
    out = np.empty(ys.shape[0])
    for i in range(ys.shape[0]):
        out[i], _, _ = solve_tension(ts[i], ys[i], p)
    return out


@njit(cache=True)
def riser_of_samples(ys, p):
    """(d, ḋ) at each sample."""
    d = np.empty(ys.shape[0])
    d_dot = np.empty(ys.shape[0])
    for i in range(ys.shape[0]):
        d[i], d_dot[i], _ = riser_state(ys[i], p)
    return d, d_dot


@njit(cache=True)
def backwards_at(ts, ys, p) -> int:
    """The first sample where a body flies backwards along its axis (α_t = π exactly, where
    the normal force's direction is undefined: MODEL.md §11.3), or −1."""
    for i in range(ys.shape[0]):
        y = ys[i]
        e_p, e_b = _axes(y)
        u_p = relative_velocity3(y[V_P : V_P + 3], y[R_P : R_P + 3], ts[i], p)
        u_b = relative_velocity3(y[V_B : V_B + 3], y[R_B : R_B + 3], ts[i], p)
        if flying_backwards(u_p, e_p) or flying_backwards(u_b, e_b):
            return i
    return -1


KERNEL = specialize(rhs, events)


def riser_of(y: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(d, ḋ) of one state: the switching configurator's reader."""
    d, d_dot, _ = riser_state(y, p)
    return d, d_dot
