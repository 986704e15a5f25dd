"""Compiled kernels of the two Exudyn backends: the shared physics in their coordinates.

Exudyn's rotation coordinates are counter-clockwise, ϑ = −φ (MODEL.md's φ is clockwise), so
each kernel converts and then calls :mod:`crosscheck.physics`: the loads, the apparent mass
and its Kirchhoff terms (:func:`~crosscheck.physics.loads.parachute_forces`) and the rigid
riser's tension (:func:`~crosscheck.physics.riser.tension_from_projectile`).  Nothing here
is a formula of the physics; it is the mapping onto each model's coordinates.

- ``exudyn`` (maximal coordinates): the node coordinates (xp, yp, ϑp, xb, yb, ϑb).
- ``exudyn-tree`` (minimal coordinates): the joint values (xp, yp, ϑp, ϑc − ϑp, ϑb − ϑc).

Scalar arguments where a user function calls in: Exudyn's lists unpack faster than they
convert to arrays, and the Python boundary is where a run's time goes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import params as P
from ..physics.loads import parachute_forces, projectile_loads
from ..physics.riser import tension_from_projectile


@njit(cache=True)
def parachute_terms(t: float, x_dot: float, y_dot: float, theta: float, omega: float, y: float, p):
    """(m_xx, m_xy, m_yy, a66, Fx, Fy, Mz_ccw) of P in Exudyn's counter-clockwise ϑ."""
    return parachute_forces(t, y, x_dot, y_dot, -theta, -omega, p)


@njit(cache=True)
def apparent_mass_matrix(n: int, t: float, yp: float, thp: float, p):
    """(n, n) matrix with M_a(ϑp) on the first two coordinates and a66 on the third.

    Both Exudyn paths order their coordinates (xp, yp, ϑp, ...), so one builder serves both.
    """
    m = np.zeros((n, n))
    mxx, mxy, myy, a66, _, _, _ = parachute_forces(t, yp, 0.0, 0.0, -thp, 0.0, p)
    m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[2, 2] = mxx, mxy, mxy, myy, a66
    return m


# ------------------------------------------------------------------ exudyn: two bodies
@njit(cache=True)
def body_forces_of(t, xp, yp, thp, xb, yb, thb, vxp, vyp, wp, vxb, vyb, wb, p):
    """Generalized force (6,) on the node coordinates (xp, yp, ϑp, xb, yb, ϑb), weight excluded."""
    f = np.empty(6)
    _, _, _, _, f[0], f[1], f[2] = parachute_terms(t, vxp, vyp, thp, wp, yp, p)
    f[3], f[4], f[5] = projectile_loads(t, yb, vxb, vyb, -thb, p)
    return f


@njit(cache=True)
def body_forces(t, q, v, p):
    """:func:`body_forces_of` on arrays q, v (6,)."""
    return body_forces_of(
        t, q[0], q[1], q[2], q[3], q[4], q[5], v[0], v[1], v[2], v[3], v[4], v[5], p
    )


@njit(cache=True)
def body_jacobian(t, q, v, p, f_q: float, f_v: float):
    """−f_q ∂F/∂q − f_v ∂F/∂v of :func:`body_forces`, by forward differences.

    The form Exudyn's ``jacobianUserFunction`` asks for (the derivative of the left-hand side);
    the differences run on the shared load code in compiled form, one Python call in all.
    """
    f0 = body_forces(t, q, v, p)
    jac = np.zeros((6, 6))
    qq, vv = q.copy(), v.copy()
    for j in range(6):
        if f_q != 0.0:
            eps = 1e-7 * max(1.0, abs(q[j]))
            qq[j] = q[j] + eps
            jac[:, j] -= f_q * (body_forces(t, qq, v, p) - f0) / eps
            qq[j] = q[j]
        if f_v != 0.0:
            eps = 1e-7 * max(1.0, abs(v[j]))
            vv[j] = v[j] + eps
            jac[:, j] -= f_v * (body_forces(t, q, vv, p) - f0) / eps
            vv[j] = v[j]
    return jac


@njit(cache=True)
def body_apparent_mass(t, yp: float, thp: float, p):
    """The apparent-mass part (6, 6) of the mass matrix on (xp, yp, ϑp, xb, yb, ϑb)."""
    return apparent_mass_matrix(6, t, yp, thp, p)


@njit(cache=True)
def body_probe(q, v, p):
    """(y_b, ẏ_b, v_b, kinetic energy without apparent mass (J), drift |A − C| − lc (m),
    whether the state is finite)."""
    lp, lb = p[P.LP], p[P.LB]
    cx = q[0] + lp * math.cos(q[2])
    cy = q[1] + lp * math.sin(q[2])
    ax = q[3] - lb * math.cos(q[5])
    ay = q[4] - lb * math.sin(q[5])
    kinetic = 0.5 * (
        p[P.MP] * (v[0] ** 2 + v[1] ** 2)
        + p[P.JP] * v[2] ** 2
        + p[P.MB] * (v[3] ** 2 + v[4] ** 2)
        + p[P.JB] * v[5] ** 2
    )
    return (
        q[4],
        v[4],
        math.hypot(v[3], v[4]),
        kinetic,
        math.hypot(ax - cx, ay - cy) - p[P.LC],
        np.isfinite(q).all() and np.isfinite(v).all(),
    )


# ------------------------------------------------------------------ exudyn-tree: the chain
@njit(cache=True)
def chain(q, v, p):
    """Absolute angles ϑ, rates ϑ̇ of (P, riser, B), and B's CM (x, y, ẋ, ẏ)."""
    lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
    th = (q[2], q[2] + q[3], q[2] + q[3] + q[4])
    w = (v[2], v[2] + v[3], v[2] + v[3] + v[4])
    ell = (lp, lc, lb)
    xb, yb, vxb, vyb = q[0], q[1], v[0], v[1]
    for k in range(3):
        c, s = math.cos(th[k]), math.sin(th[k])
        xb += ell[k] * c
        yb += ell[k] * s
        vxb -= ell[k] * w[k] * s
        vyb += ell[k] * w[k] * c
    return th, w, xb, yb, vxb, vyb


@njit(cache=True)
def tree_forces(t, q, v, p):
    """Generalized force (5,) on the joint coordinates, weight excluded (the tree applies it).

    Q = J_pᵀ F_p + J_bᵀ F_b + moments, with ∂r_b/∂ϑk = lk n(ϑk), n = (−sin ϑ, cos ϑ), then
    mapped to relative angles (ϑp = q2, ϑc = q2 + q3, ϑb = q2 + q3 + q4).
    """
    lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
    th, w, xb, yb, vxb, vyb = chain(q, v, p)
    f = np.empty(5)
    _, _, _, _, fx, fy, mp = parachute_terms(t, v[0], v[1], th[0], w[0], q[1], p)
    gx, gy, mb = projectile_loads(t, yb, vxb, vyb, -th[2], p)
    f[0], f[1] = fx + gx, fy + gy
    q_p = mp + lp * (-math.sin(th[0]) * gx + math.cos(th[0]) * gy)
    q_c = lc * (-math.sin(th[1]) * gx + math.cos(th[1]) * gy)
    q_b = lb * (-math.sin(th[2]) * gx + math.cos(th[2]) * gy) + mb
    f[2], f[3], f[4] = q_p + q_c + q_b, q_c + q_b, q_b
    return f


@njit(cache=True)
def tree_forces_of(t, x0, x1, x2, x3, x4, v0, v1, v2, v3, v4, p):
    """:func:`tree_forces` from scalars (the user function's lists unpack faster)."""
    return tree_forces(t, np.array((x0, x1, x2, x3, x4)), np.array((v0, v1, v2, v3, v4)), p)


@njit(cache=True)
def tree_apparent_mass(t, yp: float, thp: float, p):
    """The apparent-mass part (5, 5) of the mass matrix: M_a on (xp, yp), a66 on ϑp."""
    return apparent_mass_matrix(5, t, yp, thp, p)


@njit(cache=True)
def tree_probe(q, v, p):
    """(y_b, ẏ_b, v_b, kinetic energy without apparent mass (J), 0: no drift, finite?)."""
    th, w, xb, yb, vxb, vyb = chain(q, v, p)
    kinetic = 0.5 * (
        p[P.MP] * (v[0] ** 2 + v[1] ** 2)
        + p[P.JP] * w[0] ** 2
        + p[P.MB] * (vxb**2 + vyb**2)
        + p[P.JB] * w[2] ** 2
    )
    finite = np.isfinite(q).all() and np.isfinite(v).all()
    return yb, vyb, math.hypot(vxb, vyb), kinetic, 0.0, finite


@njit(cache=True)
def tree_riser_force(t, q, v, a, p):
    """(tension, transverse), N, from B's Newton equation with a_b from q̈ (MODEL.md §4)."""
    lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
    th, w, xb, yb, vxb, vyb = chain(q, v, p)
    al = (a[2], a[2] + a[3], a[2] + a[3] + a[4])
    ell = (lp, lc, lb)
    ax, ay = a[0], a[1]
    for k in range(3):
        c, s = math.cos(th[k]), math.sin(th[k])
        ax += ell[k] * (-al[k] * s - w[k] ** 2 * c)
        ay += ell[k] * (al[k] * c - w[k] ** 2 * s)
    gx, gy, _ = projectile_loads(t, yb, vxb, vyb, -th[2], p)
    return tension_from_projectile(p[P.MB], ax, ay, gx, gy - p[P.MB] * p[P.G], -th[1])
