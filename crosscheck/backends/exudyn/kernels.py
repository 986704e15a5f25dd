"""Compiled kernels of the two Exudyn backends: the shared physics in their coordinates.

Exudyn's rotation coordinates are counter-clockwise, ϑ = −φ (MODEL.md's φ is clockwise), so
each kernel converts and then calls :mod:`crosscheck.physics`: the loads, the apparent mass
and its Kirchhoff terms (:func:`~crosscheck.physics.loads.parachute_forces`), the riser's
law (:func:`~crosscheck.physics.riser.elastic_tension`) and the rigid riser's tension
(:func:`~crosscheck.physics.riser.tension_from_projectile`), the energy balance's Jacobi
function and rate (:mod:`crosscheck.physics.energy`).  Nothing here is a formula of the
physics; it is the mapping onto each model's coordinates (the chain's geometry, the
virtual-work map of loads onto joint coordinates).

- ``exudyn`` (maximal coordinates): the node coordinates (xp, yp, ϑp, xb, yb, ϑb).
- ``exudyn-tree`` (minimal coordinates): the joint values (xp, yp, ϑp, ϑc − ϑp, ϑb − ϑc),
  or with the elastic riser (xp, yp, ϑp, ϑc − ϑp, d, ϑb − ϑc): the tree's order, parents
  before children, puts the prismatic joint d between the riser's and B's revolute joints.

Every kernel takes the time ``t`` on the scenario's clock and passes it on, so inflation and
gusts act at the true time.  Scalar arguments where a user function calls in: Exudyn's
lists unpack faster than they convert to arrays, and the Python boundary is where a run's
time goes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass, inertial_matrix
from ...physics.energy import jacobi, power
from ...physics.loads import parachute_forces, parachute_loads, projectile_loads
from ...physics.riser import elastic_tension, switch_value, tension_from_projectile

PROBE_SIZE = 14  # the entries of a probe, see :func:`body_probe`


@njit(cache=True)
def parachute_terms(t: float, x_dot: float, y_dot: float, theta: float, omega: float, y: float, p):
    """(m_xx, m_xy, m_yy, a66, Fx, Fy, Mz_ccw) of P in Exudyn's counter-clockwise ϑ."""
    return parachute_forces(t, y, x_dot, y_dot, -theta, -omega, p)


@njit(cache=True)
def apparent_mass_matrix(n: int, t: float, yp: float, thp: float, p):
    """(n, n) matrix with M_a(ϑp) on the first two coordinates and a66 on the third, at time t
    (the current canopy's apparent mass while it inflates).

    Both Exudyn paths order their coordinates (xp, yp, ϑp, ...), so one builder serves both.
    """
    m = np.zeros((n, n))
    a11, a22, a66, _, _, _ = current_apparent_mass(t, yp, p)
    mxx, mxy, myy = inertial_matrix(-thp, a11, a22)
    m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[2, 2] = mxx, mxy, mxy, myy, a66
    return m


@njit(cache=True)
def riser_law(delta: float, rate: float, p) -> float:
    """The riser tension (N) at the stretch ``delta`` = d − lc (m) and rate ḋ (m/s): the
    spring-damper connector's force, positive when it pulls (the elastic riser's law)."""
    return elastic_tension(p[P.LC] + delta, rate, p)


@njit(cache=True)
def _energy_terms(t, xp, yp, vxp, vyp, thp, wp, xb, yb, vxb, vyb, thb, wb, d, d_dot, p):
    """(h, dh/dt, T) of the energy balance at a state in counter-clockwise angles: the Jacobi
    function, its rate and the riser's tension (0 for the rigid riser, whose tension does
    no work)."""
    tension = elastic_tension(d, d_dot, p) if p[P.ELASTIC] != 0.0 else 0.0
    h = jacobi(t, xp, yp, vxp, vyp, -thp, -wp, xb, yb, vxb, vyb, -thb, -wb, d, p)
    fpx, fpy, mzp = parachute_loads(t, yp, vxp, vyp, -thp, p)
    fbx, fby, mzb = projectile_loads(t, yb, vxb, vyb, -thb, p)
    loads = (fpx, fpy, mzp, vxb, vyb, -wb, fbx, fby, mzb)
    rate = power(t, yp, vxp, vyp, -thp, -wp, *loads, tension, d, d_dot, p)
    return h, rate, tension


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
    # columns filled element by element: a slice assignment would compile numba's
    # shape-mismatch message (string formatting), about 2 s of every first compile
    for j in range(6):
        if f_q != 0.0:
            eps = 1e-7 * max(1.0, abs(q[j]))
            qq[j] = q[j] + eps
            df = body_forces(t, qq, v, p)
            for i in range(6):
                jac[i, j] -= f_q * (df[i] - f0[i]) / eps
            qq[j] = q[j]
        if f_v != 0.0:
            eps = 1e-7 * max(1.0, abs(v[j]))
            vv[j] = v[j] + eps
            df = body_forces(t, q, vv, p)
            for i in range(6):
                jac[i, j] -= f_v * (df[i] - f0[i]) / eps
            vv[j] = v[j]
    return jac


@njit(cache=True)
def body_apparent_mass(t, yp: float, thp: float, p):
    """The apparent-mass part (6, 6) of the mass matrix on (xp, yp, ϑp, xb, yb, ϑb) at time t."""
    return apparent_mass_matrix(6, t, yp, thp, p)


@njit(cache=True)
def body_riser(q, v, p):
    """The riser between the bodies: (d, ḋ, Δx, Δy, Δ̇x, Δ̇y) with Δ = A − C (m, m/s).

    C = r_p + lp e(ϑp) on P, A = r_b − lb e(ϑb) on B, e(ϑ) = (cos ϑ, sin ϑ); d = |Δ|.
    """
    lp, lb = p[P.LP], p[P.LB]
    cp, sp, cb, sb = math.cos(q[2]), math.sin(q[2]), math.cos(q[5]), math.sin(q[5])
    dx = (q[3] - lb * cb) - (q[0] + lp * cp)
    dy = (q[4] - lb * sb) - (q[1] + lp * sp)
    # Ȧ = v_b − lb ϑ̇b (−sin ϑb, cos ϑb), Ċ = v_p + lp ϑ̇p (−sin ϑp, cos ϑp)
    ddx = (v[3] + lb * v[5] * sb) - (v[0] - lp * v[2] * sp)
    ddy = (v[4] - lb * v[5] * cb) - (v[1] + lp * v[2] * cp)
    d = math.hypot(dx, dy)
    rate = (dx * ddx + dy * ddy) / d if d > 0.0 else 0.0
    return d, rate, dx, dy, ddx, ddy


@njit(cache=True)
def body_probe(t, q, v, p):
    """What the driver checks after every step, as a tuple of :data:`PROBE_SIZE`:

    (y_b, ẏ_b, v_b (m, m/s), the Jacobi function h (J), the riser's drift d − lc (m),
    whether the state is finite, d (m), ḋ (m/s), the switching function g (N, 0 for the
    rigid riser), dh/dt (W), Δx, Δy, Δ̇x, Δ̇y (the vector A − C and its rate)).
    """
    d, d_dot, dx, dy, ddx, ddy = body_riser(q, v, p)
    h, rate, _ = _energy_terms(
        t, q[0], q[1], v[0], v[1], q[2], v[2], q[3], q[4], v[3], v[4], q[5], v[5], d, d_dot, p
    )
    g = switch_value(d, d_dot, p) if p[P.ELASTIC] != 0.0 else 0.0
    finite = np.isfinite(q).all() and np.isfinite(v).all()
    return (
        q[4],
        v[4],
        math.hypot(v[3], v[4]),
        h,
        d - p[P.LC],
        finite,
        d,
        d_dot,
        g,
        rate,
        dx,
        dy,
        ddx,
        ddy,
    )


@njit(cache=True)
def body_tension(q, v, p) -> float:
    """The elastic riser's tension (N) at a state of the bodies: the law at its d and ḋ."""
    d, d_dot, _, _, _, _ = body_riser(q, v, p)
    return elastic_tension(d, d_dot, p)


# ------------------------------------------------------------------ exudyn-tree: the chain
@njit(cache=True)
def chain(q, v, p):
    """The chain's absolute angles ϑ and rates ϑ̇ of (P, riser, B), the riser length d and
    rate ḋ (lc and 0 for 5 coordinates), and B's CM (x, y, ẋ, ẏ)."""
    lp, lb = p[P.LP], p[P.LB]
    if q.shape[0] == 6:
        d, d_dot, ib = q[4], v[4], 5
    else:
        d, d_dot, ib = p[P.LC], 0.0, 4
    th = (q[2], q[2] + q[3], q[2] + q[3] + q[ib])
    w = (v[2], v[2] + v[3], v[2] + v[3] + v[ib])
    ell = (lp, d, lb)
    xb, yb = q[0], q[1]
    vxb, vyb = v[0] + d_dot * math.cos(th[1]), v[1] + d_dot * math.sin(th[1])
    for k in range(3):
        c, s = math.cos(th[k]), math.sin(th[k])
        xb += ell[k] * c
        yb += ell[k] * s
        vxb -= ell[k] * w[k] * s
        vyb += ell[k] * w[k] * c
    return th, w, d, d_dot, xb, yb, vxb, vyb


@njit(cache=True)
def tree_forces(t, q, v, p):
    """Generalized force (5,) or (6,) on the joint coordinates, weight excluded (the tree
    applies it), with the elastic riser's −T on d.

    Q = J_pᵀ F_p + J_bᵀ F_b + moments, with ∂r_b/∂ϑk = ℓk n(ϑk), n = (−sin ϑ, cos ϑ),
    ℓ = (lp, d, lb), and ∂r_b/∂d = e(ϑc), then mapped to relative angles (ϑp = q2,
    ϑc = q2 + q3, ϑb = ϑc + q_last).
    """
    n = q.shape[0]
    lp, lb = p[P.LP], p[P.LB]
    th, w, d, d_dot, xb, yb, vxb, vyb = chain(q, v, p)
    f = np.empty(n)
    _, _, _, _, fx, fy, mp = parachute_terms(t, v[0], v[1], th[0], w[0], q[1], p)
    gx, gy, mb = projectile_loads(t, yb, vxb, vyb, -th[2], p)
    f[0], f[1] = fx + gx, fy + gy
    q_p = mp + lp * (-math.sin(th[0]) * gx + math.cos(th[0]) * gy)
    q_c = d * (-math.sin(th[1]) * gx + math.cos(th[1]) * gy)
    q_b = lb * (-math.sin(th[2]) * gx + math.cos(th[2]) * gy) + mb
    f[2], f[3], f[n - 1] = q_p + q_c + q_b, q_c + q_b, q_b
    if n == 6:
        tension = elastic_tension(d, d_dot, p)
        f[4] = math.cos(th[1]) * gx + math.sin(th[1]) * gy - tension
    return f


@njit(cache=True)
def tree_forces_of(t, x0, x1, x2, x3, x4, v0, v1, v2, v3, v4, p):
    """:func:`tree_forces` from scalars, 5 coordinates (the user function's lists unpack faster)."""
    return tree_forces(t, np.array((x0, x1, x2, x3, x4)), np.array((v0, v1, v2, v3, v4)), p)


@njit(cache=True)
def tree_forces_of6(t, x0, x1, x2, x3, x4, x5, v0, v1, v2, v3, v4, v5, p):
    """:func:`tree_forces` from scalars, 6 coordinates (the elastic riser's)."""
    return tree_forces(t, np.array((x0, x1, x2, x3, x4, x5)), np.array((v0, v1, v2, v3, v4, v5)), p)


@njit(cache=True)
def tree_apparent_mass(n: int, t, yp: float, thp: float, p):
    """The apparent-mass part (n, n) of the mass matrix: M_a on (xp, yp), a66 on ϑp."""
    return apparent_mass_matrix(n, t, yp, thp, p)


@njit(cache=True)
def tree_probe(t, q, v, p):
    """As :func:`body_probe` for the joint coordinates: the drift is 0, and the vector
    (Δx, Δy, Δ̇x, Δ̇y) is (d, 0, ḋ, 0), so that its length is |d| (d may go negative)."""
    th, w, d, d_dot, xb, yb, vxb, vyb = chain(q, v, p)
    h, rate, _ = _energy_terms(
        t, q[0], q[1], v[0], v[1], th[0], w[0], xb, yb, vxb, vyb, th[2], w[2], d, d_dot, p
    )
    g = switch_value(d, d_dot, p) if p[P.ELASTIC] != 0.0 else 0.0
    finite = np.isfinite(q).all() and np.isfinite(v).all()
    return (
        yb,
        vyb,
        math.hypot(vxb, vyb),
        h,
        0.0,
        finite,
        d,
        d_dot,
        g,
        rate,
        d,
        0.0,
        d_dot,
        0.0,
    )


@njit(cache=True)
def tree_riser_force(t, q, v, a, p):
    """(tension, transverse), N, at a state with accelerations q̈ = ``a``.

    The rigid riser's tension from B's Newton equation with a_b from q̈ (MODEL.md §4), and
    its component along n(φc), which vanishes for a massless link.  The elastic riser's
    tension is its law at (d, ḋ), and ``transverse`` the whole residual of B's equation
    (the law against the Newton equation's tension, and its normal part), which vanishes.
    """
    lp, lb = p[P.LP], p[P.LB]
    th, w, d, d_dot, xb, yb, vxb, vyb = chain(q, v, p)
    n = q.shape[0]
    ib = n - 1
    al = (a[2], a[2] + a[3], a[2] + a[3] + a[ib])
    ell = (lp, d, lb)
    ax, ay = a[0], a[1]
    for k in range(3):
        c, s = math.cos(th[k]), math.sin(th[k])
        ax += ell[k] * (-al[k] * s - w[k] ** 2 * c)
        ay += ell[k] * (al[k] * c - w[k] ** 2 * s)
    if n == 6:
        # d̈ e(ϑc) + 2 ḋ ϑ̇c n(ϑc)
        c, s = math.cos(th[1]), math.sin(th[1])
        ax += a[4] * c - 2.0 * d_dot * w[1] * s
        ay += a[4] * s + 2.0 * d_dot * w[1] * c
    gx, gy, _ = projectile_loads(t, yb, vxb, vyb, -th[2], p)
    tension, transverse = tension_from_projectile(
        p[P.MB], ax, ay, gx, gy - p[P.MB] * p[P.G], -th[1]
    )
    if n == 6:
        law = elastic_tension(d, d_dot, p)
        return law, math.hypot(tension - law, transverse)
    return tension, transverse
