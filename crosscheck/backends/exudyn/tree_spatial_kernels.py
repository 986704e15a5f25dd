"""Compiled kernels of ``exudyn-tree`` in three dimensions: the chain's kinematics and the
shared spatial physics mapped onto its joint coordinates.

The chain (:mod:`.tree_spatial`) is a list of joints, each on a link with a parent; a
joint's frame is its parent link's frame moved by a constant offset (parent axes) and
turned by a constant rotation, and the joint moves its link along (prismatic) or about
(revolute) one local axis of that frame: Exudyn's ``ObjectKinematicTree`` convention,
checked against Exudyn's own sensors in ``tests/test_exudyn_tree_spatial.py``.
:func:`kinematics` gives every link's rotation, origin, angular velocity and origin
velocity, the velocity-product parts of their accelerations (q̈ = 0), and the joints'
world axes; from these the partial velocities of any point (:func:`point_jacobian`).

Nothing here is a formula of the physics: the loads
(:func:`~crosscheck.physics.spatial_loads.parachute_loads3`,
:func:`~crosscheck.physics.spatial_loads.projectile_loads3`), the apparent mass and its
Kirchhoff terms (:func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3`), the
riser's law (:func:`~crosscheck.physics.riser.elastic_tension`), the rigid riser's tension
(:func:`~crosscheck.physics.spatial_riser.tension_from_projectile3`) and the energy balance
(:func:`~crosscheck.physics.spatial_energy.jacobi3`, ``power3``) are called; this module
projects them on the joint coordinates by virtual work, Q = Σ J_vᵀ F + J_ωᵀ M.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...physics import params as P
from ...physics.frames import quaternion_from_matrix
from ...physics.riser import elastic_tension, switch_value
from ...physics.spatial_apparent_mass import kirchhoff_terms3
from ...physics.spatial_energy import jacobi3, power3
from ...physics.spatial_loads import flying_backwards, parachute_loads3, projectile_loads3
from ...physics.spatial_riser import tension_from_projectile3
from ...physics.spatial_wind import relative_velocity3

# the joints' kinds (Exudyn's JointType order): the local axis is kind % 3
PRISMATIC_X, PRISMATIC_Y, PRISMATIC_Z, REVOLUTE_X, REVOLUTE_Y, REVOLUTE_Z = range(6)
# the links of the chain (see tree_spatial.layout): P's body, the riser's frame (x along ê)
P_LINK, RISER_LINK = 5, 7
# the tilt angles (the middle of each z-y-x triple): P's, the riser's; B's is n − 2
P_TILT, RISER_TILT = 4, 7
D_INDEX = 8  # the elastic riser's length d (its prismatic joint)
PROBE_SIZE = 17  # the driver's 14 entries and the three tilt angles (rad)


@njit(cache=True)
def _cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def _mv(m, x):
    """m·x of a (3, 3) matrix and a 3-vector, written out (numba's @ calls BLAS, whose
    overhead is most of the cost at this size)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = m[i, 0] * x[0] + m[i, 1] * x[1] + m[i, 2] * x[2]
    return out


@njit(cache=True)
def _cross_to(a, b, out):
    """out = a × b (no allocation: this runs for every link at every evaluation)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def kinematics(q, v, kinds, parents, offsets, turns):
    """(R, o, ω, v_o, α0, a0, s) of every link, world axes: rotation (n, 3, 3), origin,
    angular velocity, origin velocity, the velocity-product angular and origin accelerations
    (the accelerations at q̈ = 0) and the joint's axis (n, 3 each).

    A joint's frame is its parent's moved by the offset (arm = R_parent·offset) and turned by
    the constant rotation; a revolute joint turns its link about the axis s through the
    frame's origin (ω = ω_parent + s q̇, α0 = α0_parent + ω_parent × s q̇), a prismatic one
    slides it along s (v_o gains ω_parent × s q + s q̇, a0 gains α0_parent × s q
    + ω_parent × (ω_parent × s q) + 2 ω_parent × s q̇)."""
    n = q.shape[0]
    rot = np.zeros((n, 3, 3))
    origin, omega, vel = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    alpha0, acc0, axis = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    eye, zero = np.eye(3), np.zeros(3)
    r_j, turn = np.empty((3, 3)), np.empty((3, 3))
    arm, c1, c2, c3 = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for i in range(n):
        k = parents[i]
        if k < 0:
            r_par, o_par, w_par, v_par, al_par, a_par = eye, zero, zero, zero, zero, zero
        else:
            r_par, o_par, w_par = rot[k], origin[k], omega[k]
            v_par, al_par, a_par = vel[k], alpha0[k], acc0[k]
        off, tr = offsets[i], turns[i]
        for a in range(3):
            arm[a] = r_par[a, 0] * off[0] + r_par[a, 1] * off[1] + r_par[a, 2] * off[2]
            for b in range(3):
                r_j[a, b] = r_par[a, 0] * tr[0, b] + r_par[a, 1] * tr[1, b] + r_par[a, 2] * tr[2, b]
        local = kinds[i] % 3
        s = axis[i]
        for a in range(3):
            s[a] = r_j[a, local]
        revolute = kinds[i] >= REVOLUTE_X
        if not revolute:  # the slide s·q is part of the arm from the parent's origin
            for a in range(3):
                arm[a] += s[a] * q[i]
        _cross_to(w_par, arm, c1)  # ω_parent × arm
        _cross_to(al_par, arm, c2)
        _cross_to(w_par, c1, c3)
        for a in range(3):
            origin[i, a] = o_par[a] + arm[a]
            vel[i, a] = v_par[a] + c1[a]
            acc0[i, a] = a_par[a] + c2[a] + c3[a]
        _cross_to(w_par, s, c1)  # ω_parent × s
        if revolute:
            cq, sq = math.cos(q[i]), math.sin(q[i])
            turn[:] = 0.0
            j1, j2 = (local + 1) % 3, (local + 2) % 3
            turn[local, local], turn[j1, j1], turn[j2, j2] = 1.0, cq, cq
            turn[j1, j2], turn[j2, j1] = -sq, sq
            for a in range(3):
                omega[i, a] = w_par[a] + s[a] * v[i]
                alpha0[i, a] = al_par[a] + c1[a] * v[i]
                for b in range(3):
                    rot[i, a, b] = (
                        r_j[a, 0] * turn[0, b] + r_j[a, 1] * turn[1, b] + r_j[a, 2] * turn[2, b]
                    )
        else:
            for a in range(3):
                omega[i, a], alpha0[i, a] = w_par[a], al_par[a]
                vel[i, a] += s[a] * v[i]
                acc0[i, a] += 2.0 * c1[a] * v[i]
                for b in range(3):
                    rot[i, a, b] = r_j[a, b]
    return rot, origin, omega, vel, alpha0, acc0, axis


@njit(cache=True)
def point_jacobian(link: int, r, parents, kinds, origin, axis):
    """(J_v, J_ω), (3, n) each: the partial velocities of the point ``r`` (world) fixed on
    ``link`` and of the link's angular velocity, with respect to the joint rates."""
    n = parents.shape[0]
    jv, jw = np.zeros((3, n)), np.zeros((3, n))
    j = link
    while j >= 0:
        s = axis[j]
        if kinds[j] >= REVOLUTE_X:
            c = _cross(s, r - origin[j])
            for a in range(3):
                jv[a, j], jw[a, j] = c[a], s[a]
        else:
            for a in range(3):
                jv[a, j] = s[a]
        j = parents[j]
    return jv, jw


@njit(cache=True)
def _point(link: int, local, rot, origin, omega, vel, alpha0, acc0):
    """(r, v, a0) of a point at ``local`` (link axes) on ``link``."""
    arm = _mv(rot[link], local)
    turn = _cross(omega[link], arm)
    r = origin[link] + arm
    v = vel[link] + turn
    a0 = acc0[link] + _cross(alpha0[link], arm) + _cross(omega[link], turn)
    return r, v, a0


@njit(cache=True)
def bodies(q, v, p, kinds, parents, offsets, turns):
    """The bodies' states and what the projections need:

    (r_p, v_p, a0_p, R_p, ω_p, α0_p, r_b, v_b, a0_b, R_b, ω_b, e_c, d, ḋ, J_vp, J_ωp, J_vb,
    J_ωb) with a0, α0 the velocity-product accelerations and J the (3, n) partial
    velocities of each CM and angular velocity."""
    n = q.shape[0]
    rot, origin, omega, vel, alpha0, acc0, axis = kinematics(q, v, kinds, parents, offsets, turns)
    b_link = n - 1
    zero = np.zeros(3)
    r_p, v_p, a0_p = _point(P_LINK, zero, rot, origin, omega, vel, alpha0, acc0)
    cm_b = np.zeros(3)
    cm_b[0] = p[P.LB]
    r_b, v_b, a0_b = _point(b_link, cm_b, rot, origin, omega, vel, alpha0, acc0)
    jvp, jwp = point_jacobian(P_LINK, r_p, parents, kinds, origin, axis)
    jvb, jwb = point_jacobian(b_link, r_b, parents, kinds, origin, axis)
    if n == D_INDEX + 4:
        d, d_dot = q[D_INDEX], v[D_INDEX]
    else:
        d, d_dot = p[P.LC], 0.0
    e_c = rot[RISER_LINK][:, 0].copy()
    return (
        r_p, v_p, a0_p, rot[P_LINK], omega[P_LINK], alpha0[P_LINK],
        r_b, v_b, a0_b, rot[b_link], omega[b_link], e_c, d, d_dot, jvp, jwp, jvb, jwb,
    )  # fmt: skip


@njit(cache=True)
def _congruence(jac, m):
    """Jᵀ·m·J of a (3, n) Jacobian and a (3, 3) matrix, written out (see :func:`_mv`)."""
    n = jac.shape[1]
    mj = np.empty((3, n))
    for a in range(3):
        for j in range(n):
            mj[a, j] = m[a, 0] * jac[0, j] + m[a, 1] * jac[1, j] + m[a, 2] * jac[2, j]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = jac[0, i] * mj[0, j] + jac[1, i] * mj[1, j] + jac[2, i] * mj[2, j]
    return out


@njit(cache=True)
def _project(jv, jw, force, moment, out):
    """out += J_vᵀ F + J_ωᵀ M."""
    for j in range(out.shape[0]):
        out[j] += (
            jv[0, j] * force[0] + jv[1, j] * force[1] + jv[2, j] * force[2]
            + jw[0, j] * moment[0] + jw[1, j] * moment[1] + jw[2, j] * moment[2]
        )  # fmt: skip


@njit(cache=True)
def tree_terms3(t, q, v, p, kinds, parents, offsets, turns):
    """(M_add (n, n), Q (n,)): what the ``ObjectGenericODE2`` adds to the tree's equations.

    M_add = J_vᵀ M_a J_v + J_ωᵀ I_a J_ω, the apparent mass of P's CM and angular velocity
    at time t (the inflating canopy's); Q the generalized force, weight excluded (the tree
    applies it): P's loads with the apparent mass's Kirchhoff terms and its velocity-product
    inertia −J_vᵀ M_a a0_p − J_ωᵀ I_a α0_p, B's loads, and the elastic riser's −T on d.
    Both at once: Exudyn asks for the two at the same state, one kinematics serves both."""
    (r_p, v_p, a0_p, rot_p, w_p, al0_p, r_b, v_b, _, rot_b, _, _, d, d_dot,
     jvp, jwp, jvb, jwb) = bodies(q, v, p, kinds, parents, offsets, turns)  # fmt: skip
    e_p, e_b = rot_p[:, 0].copy(), rot_b[:, 0].copy()
    f_p, m_p = parachute_loads3(t, r_p, v_p, e_p, p)
    m_a, i_a, k_f, k_m = kirchhoff_terms3(t, r_p, v_p, e_p, w_p, p)
    f_b, m_b = projectile_loads3(t, r_b, v_b, e_b, p)
    out = np.zeros(q.shape[0])
    _project(jvp, jwp, f_p + k_f - _mv(m_a, a0_p), m_p + k_m - _mv(i_a, al0_p), out)
    _project(jvb, jwb, f_b, m_b, out)
    if q.shape[0] == D_INDEX + 4:
        out[D_INDEX] -= elastic_tension(d, d_dot, p)
    return _congruence(jvp, m_a) + _congruence(jwp, i_a), out


@njit(cache=True)
def tree_probe3(t, q, v, p, kinds, parents, offsets, turns):
    """What the driver checks after every step (:data:`PROBE_SIZE` entries): (y_b, ẏ_b,
    |v_b|, h (J), 0 (no drift), finite, d, ḋ, g (the switching function, 0 rigid), dh/dt (W),
    d, 0, ḋ, 0 (the vector of the closest approach: its length is |d|), and the tilt angles
    of P, the riser and B (rad))."""
    n = q.shape[0]
    (r_p, v_p, _, rot_p, w_p, _, r_b, v_b, _, rot_b, w_b, _, d, d_dot,
     _, _, _, _) = bodies(q, v, p, kinds, parents, offsets, turns)  # fmt: skip
    e_p, e_b = rot_p[:, 0].copy(), rot_b[:, 0].copy()
    elastic = p[P.ELASTIC] != 0.0
    tension = elastic_tension(d, d_dot, p) if elastic else 0.0
    f_p, m_p = parachute_loads3(t, r_p, v_p, e_p, p)
    f_b, m_b = projectile_loads3(t, r_b, v_b, e_b, p)
    h = jacobi3(t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, d, p)
    rate = power3(t, r_p, v_p, e_p, w_p, f_p, m_p, v_b, w_b, f_b, m_b, tension, d, d_dot, p)
    g = switch_value(d, d_dot, p) if elastic else 0.0
    finite = np.isfinite(q).all() and np.isfinite(v).all()
    speed = math.sqrt(v_b[0] ** 2 + v_b[1] ** 2 + v_b[2] ** 2)
    return (
        r_b[1], v_b[1], speed, h, 0.0, finite, d, d_dot, g, rate, d, 0.0, d_dot, 0.0,
        q[P_TILT], q[RISER_TILT], q[n - 2],
    )  # fmt: skip


@njit(cache=True)
def tree_riser_force3(t, q, v, a, p, kinds, parents, offsets, turns):
    """(tension, |transverse|), N, at a state with accelerations q̈ = ``a``: the rigid
    riser's from B's Newton equation with a_b = J_vb q̈ + a0_b (MODEL.md §4), the
    transverse residual vanishing for a massless link between ball joints; the elastic
    riser's is its law at (d, ḋ), and the whole residual of B's equation with it."""
    (_, _, _, _, _, _, r_b, v_b, a0_b, rot_b, _, e_c, d, d_dot,
     _, _, jvb, _) = bodies(q, v, p, kinds, parents, offsets, turns)  # fmt: skip
    a_b = jvb @ a + a0_b
    f_b, _ = projectile_loads3(t, r_b, v_b, rot_b[:, 0].copy(), p)
    f_b[1] -= p[P.MB] * p[P.G]
    tension, transverse = tension_from_projectile3(p[P.MB], a_b, f_b, e_c)
    if q.shape[0] == D_INDEX + 4:
        law = elastic_tension(d, d_dot, p)
        residual = transverse + (tension - law) * e_c
        return law, math.sqrt(residual[0] ** 2 + residual[1] ** 2 + residual[2] ** 2)
    return tension, math.sqrt(transverse[0] ** 2 + transverse[1] ** 2 + transverse[2] ** 2)


@njit(cache=True)
def tree_channels3(ts, qs, vs, p, kinds, parents, offsets, turns):
    """The raw spatial channels of rows of joint states: (r_p, v_p, q_p, ω_p, r_b, v_b, q_b,
    ω_b, d, ḋ, backwards) with the quaternions body → world; ``backwards`` the first row
    at which a body flies backwards along its axis (−1 for none)."""
    m = qs.shape[0]
    r_p, v_p, w_p = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
    r_b, v_b, w_b = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
    q_p, q_b = np.empty((m, 4)), np.empty((m, 4))
    d, d_dot = np.empty(m), np.empty(m)
    backwards = -1
    for k in range(m):
        (rp, vp, _, rot_p, wp, _, rb, vb, _, rot_b, wb, _, dk, dk_dot,
         _, _, _, _) = bodies(qs[k], vs[k], p, kinds, parents, offsets, turns)  # fmt: skip
        r_p[k], v_p[k], w_p[k], r_b[k], v_b[k], w_b[k] = rp, vp, wp, rb, vb, wb
        q_p[k], q_b[k] = quaternion_from_matrix(rot_p), quaternion_from_matrix(rot_b)
        d[k], d_dot[k] = dk, dk_dot
        u_p = relative_velocity3(vp, rp, ts[k], p)
        u_b = relative_velocity3(vb, rb, ts[k], p)
        if backwards < 0 and (
            flying_backwards(u_p, rot_p[:, 0].copy()) or flying_backwards(u_b, rot_b[:, 0].copy())
        ):
            backwards = k
    return r_p, v_p, q_p, w_p, r_b, v_b, q_b, w_b, d, d_dot, backwards
