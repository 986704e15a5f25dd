"""Compiled kernels of ``exudyn`` in three dimensions: the shared spatial physics on the
coordinates of two ``NodeRigidBodyEP`` nodes.

The ODE2 coordinates of the two nodes, in the order of the ``ObjectGenericODE2`` that holds
them, are q = (r_p, ψ_p, r_b, ψ_b) (14): each CM's position (world axes, m; x and z measured
from B's deployment point) and its Euler parameters ψ = (w, x, y, z), the unit quaternion of
the body → world rotation (:mod:`crosscheck.physics.frames`' convention, which is Exudyn's:
``EulerParameters2RotationMatrix`` is :func:`~crosscheck.physics.frames.rotation_matrix`).
The angular velocity in world axes is ω = G(ψ) ψ̇ with Exudyn's G = 2 [−x w −z y; −y z w −x;
−z −y x w] (``EulerParameters2G``); since G(ψ̇) ψ̇ = 0 for Euler parameters, ω̇ = G ψ̈.

So a world moment M does the virtual work Mᵀ G δψ: its generalized force is Gᵀ M; and an
inertia tensor I (world axes) adds ½ ψ̇ᵀ Gᵀ I G ψ̇ to the kinetic energy: Gᵀ I G to the mass
matrix, whose equation Gᵀ (I ω̇ − M) = 0 is the rigid body's Euler equation projected on
the Euler parameters (the part along ψ, where G ψ = 0, is the Euler-parameter constraint's).
This is the whole mapping; every load, tensor and Kirchhoff term is the shared physics':

- P: the loads of :func:`~crosscheck.physics.spatial_loads.parachute_loads3_from` and the
  apparent mass's force and moment of
  :func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3_from` (−Ṁ_a u, the
  wind's terms, the Munk moment, −ȧ66 ω_⊥ and the rotating I_a's −ω × (I_a ω)); the
  tensors M_a (on r_p) and I_a (as Gᵀ I_a G on ψ_p) of
  :func:`~crosscheck.physics.spatial_apparent_mass.translational_tensor` and
  ``rotational_tensor``.  P's own inertia and its −ω × (I_p ω) are ``ObjectRigidBody``'s.
- B: :func:`~crosscheck.physics.spatial_loads.projectile_loads3`.
- the riser's law :func:`~crosscheck.physics.riser.elastic_tension`, its geometry
  :func:`~crosscheck.physics.spatial_riser.riser_geometry`, the energy balance's
  :func:`~crosscheck.physics.spatial_energy.jacobi3` and ``power3``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass
from ...physics.atmosphere import density
from ...physics.frames import body_axis, cross3
from ...physics.riser import elastic_tension, switch_value
from ...physics.spatial_apparent_mass import (
    kirchhoff_terms3_from,
    rotational_tensor,
    translational_tensor,
)
from ...physics.spatial_energy import jacobi3, power3
from ...physics.spatial_loads import (
    flying_backwards,
    parachute_loads3_from,
    projectile_aero3,
    projectile_loads3,
)
from ...physics.spatial_riser import riser_geometry
from ...physics.spatial_wind import relative_velocity3, wind3

N = 14  # the generic object's coordinates
R_P, E_P, R_B, E_B = 0, 3, 7, 10  # where each block starts in q
PROBE_SIZE = 16  # the entries of a probe, see :func:`spatial_probe`


@njit(cache=True)
def ep_g(psi):
    """G (3, 4) of the Euler parameters ψ = (w, x, y, z): ω (world axes) = G ψ̇ (Exudyn's
    ``EulerParameters2G``)."""
    w, x, y, z = psi[0], psi[1], psi[2], psi[3]
    g = np.empty((3, 4))
    g[0, 0], g[0, 1], g[0, 2], g[0, 3] = -2.0 * x, 2.0 * w, -2.0 * z, 2.0 * y
    g[1, 0], g[1, 1], g[1, 2], g[1, 3] = -2.0 * y, 2.0 * z, 2.0 * w, -2.0 * x
    g[2, 0], g[2, 1], g[2, 2], g[2, 3] = -2.0 * z, -2.0 * y, 2.0 * x, 2.0 * w
    return g


@njit(cache=True)
def _omega(g, psi_dot):
    out = np.empty(3)
    for i in range(3):
        out[i] = g[i, 0] * psi_dot[0] + g[i, 1] * psi_dot[1] + g[i, 2] * psi_dot[2]
        out[i] += g[i, 3] * psi_dot[3]
    return out


@njit(cache=True)
def _moment_force(g, m, f, at):
    """f[at : at + 4] = Gᵀ M: the generalized force of the world moment M on ψ."""
    for j in range(4):
        f[at + j] = g[0, j] * m[0] + g[1, j] * m[1] + g[2, j] * m[2]


@njit(cache=True)
def bodies(q, v):
    """(r_p, v_p, e_p, ω_p, G_p, r_b, v_b, e_b, ω_b, G_b) of the node coordinates."""
    g_p, g_b = ep_g(q[E_P : E_P + 4]), ep_g(q[E_B : E_B + 4])
    return (
        q[R_P : R_P + 3],
        v[R_P : R_P + 3],
        body_axis(q[E_P : E_P + 4]),
        _omega(g_p, v[E_P : E_P + 4]),
        g_p,
        q[R_B : R_B + 3],
        v[R_B : R_B + 3],
        body_axis(q[E_B : E_B + 4]),
        _omega(g_b, v[E_B : E_B + 4]),
        g_b,
    )


@njit(cache=True)
def _air(t, y, projectile: bool, p):
    """(ρ, w, ∂w/∂y, ∂w/∂t, the apparent mass's (a11, a22, a66, ȧ11, ȧ22, ȧ66)) at the
    altitude y: what a body's loads take from the air, which depends on y and t alone (the
    apparent mass only for P)."""
    w, dw_dy, dw_dt = wind3((0.0, y, 0.0), t, p)
    coefficients = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if not projectile:
        coefficients = current_apparent_mass(t, y, p)
    return density(y, p), w, dw_dy, dw_dt, coefficients


@njit(cache=True)
def _parachute(t, v_p, e_p, w_p, air, p):
    """(f_p, m_p, k_force, k_moment): the external loads on P (weight excluded, Exudyn
    applies it) and the apparent mass's Kirchhoff force and moment, in the ``air`` of
    :func:`_air` at P's CM."""
    rho, w, dw_dy, dw_dt, coefficients = air
    u_p = v_p - w
    f_p, m_p = parachute_loads3_from(t, u_p, e_p, rho, p)
    _, _, k_force, k_moment = kirchhoff_terms3_from(v_p, u_p, e_p, w_p, coefficients, dw_dy, dw_dt)
    return f_p, m_p, k_force, k_moment


@njit(cache=True)
def _body_force(t, q, v, projectile: bool, air, p, out, at: int):
    """out[at : at + 7] = the generalized force on one body's node coordinates (its 7 of q
    and v: position, Euler parameters), weight excluded, in the ``air`` at its CM."""
    psi = q[3:7]
    g = ep_g(psi)
    e = body_axis(psi)
    if projectile:
        force, moment = projectile_aero3(v[0:3] - air[1], e, air[0], p)
    else:
        f_p, m_p, k_force, k_moment = _parachute(t, v[0:3], e, _omega(g, v[3:7]), air, p)
        force, moment = f_p, k_moment
        for i in range(3):
            force[i] += k_force[i]
            moment[i] += m_p[i]
    for i in range(3):
        out[at + i] = force[i]
    _moment_force(g, moment, out, at + 3)


@njit(cache=True)
def spatial_forces(t, q, v, p):
    """The generalized force (14,) on (r_p, ψ_p, r_b, ψ_b), weight excluded."""
    f = np.empty(N)
    for at in (R_P, R_B):
        air = _air(t, q[at + 1], at == R_B, p)
        _body_force(t, q[at : at + 7], v[at : at + 7], at == R_B, air, p, f, at)
    return f


@njit(cache=True)
def spatial_jacobian(t, q, v, p, f_q: float, f_v: float):
    """−f_q ∂F/∂q − f_v ∂F/∂v of :func:`spatial_forces`, by forward differences (the form
    of Exudyn's ``jacobianUserFunction``, as the planar :func:`~.kernels.body_jacobian`).

    Each body's loads depend on its own coordinates alone, and not on x and z (the air
    depends on the altitude alone, MODEL.md §10.3): two 7 × 7 blocks, 12 columns of each
    differenced, the air evaluated again for the altitude's column only."""
    jac = np.zeros((N, N))
    f0, df = np.empty(7), np.empty(7)
    for at in (R_P, R_B):
        projectile = at == R_B
        qb, vb = q[at : at + 7].copy(), v[at : at + 7].copy()
        air = _air(t, qb[1], projectile, p)
        _body_force(t, qb, vb, projectile, air, p, f0, 0)
        for j in range(7):
            if f_q != 0.0 and j != 0 and j != 2:
                x = qb[j]
                eps = 1e-7 * max(1.0, abs(x))
                qb[j] = x + eps
                moved = _air(t, qb[1], projectile, p) if j == 1 else air
                _body_force(t, qb, vb, projectile, moved, p, df, 0)
                for i in range(7):
                    jac[at + i, at + j] -= f_q * (df[i] - f0[i]) / eps
                qb[j] = x
            if f_v != 0.0:
                x = vb[j]
                eps = 1e-7 * max(1.0, abs(x))
                vb[j] = x + eps
                _body_force(t, qb, vb, projectile, air, p, df, 0)
                for i in range(7):
                    jac[at + i, at + j] -= f_v * (df[i] - f0[i]) / eps
                vb[j] = x
    return jac


@njit(cache=True)
def spatial_apparent_mass(t, q, p):
    """The apparent-mass part (14, 14) of the mass matrix at time t: M_a on r_p and
    Gᵀ I_a G on ψ_p (a11, a22, a66 of the current canopy at the density of P's altitude)."""
    m = np.zeros((N, N))
    a11, a22, a66, _, _, _ = current_apparent_mass(t, q[R_P + 1], p)
    psi = q[E_P : E_P + 4]
    e = body_axis(psi)
    m_a = translational_tensor(e, a11, a22)
    i_a = rotational_tensor(e, a66)
    g = ep_g(psi)
    for i in range(3):
        for j in range(3):
            m[R_P + i, R_P + j] = m_a[i, j]
    for a in range(4):
        for b in range(4):
            s = 0.0
            for i in range(3):
                for j in range(3):
                    s += g[i, a] * i_a[i, j] * g[j, b]
            m[E_P + a, E_P + b] = s
    return m


@njit(cache=True)
def spatial_riser(q, v, p):
    """(d, ḋ, Δ, Δ̇): the riser's length and rate, the vector Δ = A − C and its rate v_A − v_C."""
    r_p, v_p, e_p, w_p, _, r_b, v_b, e_b, w_b, _ = bodies(q, v)
    d, d_dot, e_c = riser_geometry(r_p, e_p, v_p, w_p, r_b, e_b, v_b, w_b, p)
    lp, lb = p[P.LP], p[P.LB]
    turn_c, turn_a = cross3(w_p, e_p), cross3(w_b, e_b)
    chord, rate = np.empty(3), np.empty(3)
    for i in range(3):
        chord[i] = d * e_c[i]
        rate[i] = (v_b[i] - lb * turn_a[i]) - (v_p[i] + lp * turn_c[i])
    return d, d_dot, chord, rate


@njit(cache=True)
def spatial_tension(q, v, p) -> float:
    """The elastic riser's tension (N) at a state of the bodies: the law at its d and ḋ."""
    d, d_dot, _, _ = spatial_riser(q, v, p)
    return elastic_tension(d, d_dot, p)


@njit(cache=True)
def spatial_probe(t, q, v, p):
    """What the driver checks after every step, as :func:`~.kernels.body_probe` (a tuple of
    :data:`PROBE_SIZE`): (y_b, ẏ_b, |v_b|, h, d − lc, finite, d, ḋ, g, dh/dt, Δ (3), Δ̇ (3))."""
    r_p, v_p, e_p, w_p, _, r_b, v_b, e_b, w_b, _ = bodies(q, v)
    d, d_dot, chord, rate = spatial_riser(q, v, p)
    elastic = p[P.ELASTIC] != 0.0
    tension = elastic_tension(d, d_dot, p) if elastic else 0.0
    h = jacobi3(t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, d, p)
    f_p, m_p, _, _ = _parachute(t, v_p, e_p, w_p, _air(t, r_p[1], False, p), p)
    f_b, m_b = projectile_loads3(t, r_b, v_b, e_b, p)
    dh = power3(t, r_p, v_p, e_p, w_p, f_p, m_p, v_b, w_b, f_b, m_b, tension, d, d_dot, p)
    g = switch_value(d, d_dot, p) if elastic else 0.0
    finite = np.isfinite(q).all() and np.isfinite(v).all()
    return (
        r_b[1],
        v_b[1],
        math.sqrt(v_b[0] ** 2 + v_b[1] ** 2 + v_b[2] ** 2),
        h,
        d - p[P.LC],
        finite,
        d,
        d_dot,
        g,
        dh,
        chord[0],
        chord[1],
        chord[2],
        rate[0],
        rate[1],
        rate[2],
    )


@njit(cache=True)
def spatial_rows(t, q, v, p):
    """The raw channels of sample rows (n,) t, (n, 14) q and v, x and z on the scenario's
    axes already: (r_p, v_p, q_p, ω_p, r_b, v_b, q_b, ω_b, d, ḋ, quaternion drift, backwards)
    with the quaternions normalised, the drift the largest | |ψ| − 1 | of the two, and
    ``backwards`` the first row with a body flying backwards along its axis (or −1)."""
    n = q.shape[0]
    out = np.empty((n, 26))
    riser = np.empty((n, 2))
    drift = np.empty(n)
    backwards = -1
    for k in range(n):
        r_p, v_p, e_p, w_p, _, r_b, v_b, e_b, w_b, _ = bodies(q[k], v[k])
        norm_p = math.sqrt(np.sum(q[k, E_P : E_P + 4] ** 2))
        norm_b = math.sqrt(np.sum(q[k, E_B : E_B + 4] ** 2))
        drift[k] = max(abs(norm_p - 1.0), abs(norm_b - 1.0))
        for i in range(3):
            out[k, i], out[k, 3 + i], out[k, 10 + i] = r_p[i], v_p[i], w_p[i]
            out[k, 13 + i], out[k, 16 + i], out[k, 23 + i] = r_b[i], v_b[i], w_b[i]
        for i in range(4):
            out[k, 6 + i] = q[k, E_P + i] / norm_p
            out[k, 19 + i] = q[k, E_B + i] / norm_b
        d, d_dot, _ = riser_geometry(r_p, e_p, v_p, w_p, r_b, e_b, v_b, w_b, p)
        riser[k, 0], riser[k, 1] = d, d_dot
        if backwards < 0:
            u_p = relative_velocity3(v_p, r_p, t[k], p)
            u_b = relative_velocity3(v_b, r_b, t[k], p)
            if flying_backwards(u_p, e_p) or flying_backwards(u_b, e_b):
                backwards = k
    return out, riser, drift, backwards
