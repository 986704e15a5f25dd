"""Geometry of the chain P – riser – B (MODEL.md §1, eq. 20) and the attitude angles.

Angles φ are clockwise from +x.  e(φ) = (cos φ, −sin φ) is a body's axis, n(φ) = (sin φ, cos φ)
its counter-clockwise normal; de/dφ = −n and dn/dφ = e.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import params as P


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle into (−π, π]."""
    two_pi = 2.0 * math.pi
    r = math.pi - a
    return math.pi - (r - two_pi * math.floor(r / two_pi))


@njit(cache=True)
def angle_of_attack(phi: float, vx: float, vy: float) -> float:
    """α = wrap(ϑ − θ) with pitch ϑ = −φ and flight-path angle θ = atan2(vy, vx); 0 at rest."""
    if vx == 0.0 and vy == 0.0:
        return 0.0
    return wrap_angle(-phi - math.atan2(vy, vx))


@njit(cache=True)
def projectile_state(q, dq, p):
    """B's CM position and velocity (xb, yb, vxb, vyb) from q, eqs. 15 and 20."""
    lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
    xb = q[0] + lp * math.cos(q[2]) + lc * math.cos(q[3]) + lb * math.cos(q[4])
    yb = q[1] - lp * math.sin(q[2]) - lc * math.sin(q[3]) - lb * math.sin(q[4])
    vxb = (
        dq[0]
        - dq[2] * lp * math.sin(q[2])
        - dq[3] * lc * math.sin(q[3])
        - dq[4] * lb * math.sin(q[4])
    )
    vyb = (
        dq[1]
        - dq[2] * lp * math.cos(q[2])
        - dq[3] * lc * math.cos(q[3])
        - dq[4] * lb * math.cos(q[4])
    )
    return xb, yb, vxb, vyb


@njit(cache=True)
def projectile_states(q, dq, p):
    """:func:`projectile_state` for every row of (n, 5) arrays: (n, 4) of xb, yb, vxb, vyb."""
    out = np.empty((q.shape[0], 4))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = projectile_state(q[i], dq[i], p)
    return out


def derived_channels(q: np.ndarray, dq: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """The MODEL.md §7 channels that follow from (q, q̇) samples of shape (n, 5)."""
    b = projectile_states(
        np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float), p
    )
    x_b, y_b, vx_b, vy_b = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    v_b, theta_b, alpha_b = flight_angles(q[:, 4], vx_b, vy_b)
    v_p, theta_p, alpha_p = flight_angles(q[:, 2], dq[:, 0], dq[:, 1])
    return {
        "x_b": x_b,
        "y_b": y_b,
        "vx_b": vx_b,
        "vy_b": vy_b,
        "v_b": v_b,
        "v_p": v_p,
        "theta_b": theta_b,
        "theta_p": theta_p,
        "alpha_b": alpha_b,
        "alpha_p": alpha_p,
    }


def flight_angles(phi: np.ndarray, vx: np.ndarray, vy: np.ndarray):
    """Speed, flight-path angle θ = atan2(vy, vx) and angle of attack wrap(−φ − θ) (0 at rest)."""
    v = np.hypot(vx, vy)
    theta = np.arctan2(vy, vx)
    alpha = np.pi - np.mod(np.pi - (-phi - theta), 2.0 * np.pi)
    return v, theta, np.where(v > 0, alpha, 0.0)


def minimal_from_maximal(rp, phi_p, rb, phi_b, vp, dphi_p, vb, dphi_b, p):
    """Generalized coordinates q, q̇ (n, 5) and the riser-length drift from two body states.

    rp, rb, vp, vb have shape (n, 2).  φc is the direction of C→A, so a backend whose riser
    stretches still reports its real riser angle; ``drift`` is |A − C| − lc.
    """
    lp, lb, lc = p[P.LP], p[P.LB], p[P.LC]
    ep = np.column_stack((np.cos(phi_p), -np.sin(phi_p)))
    np_ = np.column_stack((np.sin(phi_p), np.cos(phi_p)))
    eb = np.column_stack((np.cos(phi_b), -np.sin(phi_b)))
    nb = np.column_stack((np.sin(phi_b), np.cos(phi_b)))
    c = rp + lp * ep
    a = rb - lb * eb
    d = a - c
    dc = vp - lp * dphi_p[:, None] * np_
    da = vb + lb * dphi_b[:, None] * nb
    dd = da - dc
    length = np.hypot(d[:, 0], d[:, 1])
    phi_c = -np.arctan2(d[:, 1], d[:, 0])
    dphi_c = -(d[:, 0] * dd[:, 1] - d[:, 1] * dd[:, 0]) / length**2
    q = np.column_stack((rp[:, 0], rp[:, 1], phi_p, phi_c, phi_b))
    dq = np.column_stack((vp[:, 0], vp[:, 1], dphi_p, dphi_c, dphi_b))
    return q, dq, length - lc
