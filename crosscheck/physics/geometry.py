"""Geometry of the chain P – riser – B (MODEL.md §1, eq. 20) and the attitude angles.

Angles φ are clockwise from +x.  e(φ) = (cos φ, −sin φ) is a body's axis, n(φ) = (sin φ, cos φ)
its counter-clockwise normal; de/dφ = −n and dn/dφ = e.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import params as P
from .wind import relative_velocity, wind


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
def riser_length(q, p) -> float:
    """d: the 6th coordinate of an elastic riser's q, else the rigid length lc."""
    return q[5] if q.shape[0] > 5 else p[P.LC]


@njit(cache=True)
def projectile_state(q, dq, p):
    """B's CM position and velocity (xb, yb, vxb, vyb) from q, eqs. 15 and 20.

    q = (xp, yp, φp, φc, φb) with the rigid riser, or (…, d) with the elastic one:
    r_b = r_p + lp e(φp) + d e(φc) + lb e(φb).
    """
    lp, lb = p[P.LP], p[P.LB]
    lc = riser_length(q, p)
    d_dot = dq[5] if dq.shape[0] > 5 else 0.0
    xb = q[0] + lp * math.cos(q[2]) + lc * math.cos(q[3]) + lb * math.cos(q[4])
    yb = q[1] - lp * math.sin(q[2]) - lc * math.sin(q[3]) - lb * math.sin(q[4])
    vxb = (
        dq[0]
        - dq[2] * lp * math.sin(q[2])
        - dq[3] * lc * math.sin(q[3])
        - dq[4] * lb * math.sin(q[4])
        + d_dot * math.cos(q[3])
    )
    vyb = (
        dq[1]
        - dq[2] * lp * math.cos(q[2])
        - dq[3] * lc * math.cos(q[3])
        - dq[4] * lb * math.cos(q[4])
        - d_dot * math.sin(q[3])
    )
    return xb, yb, vxb, vyb


@njit(cache=True)
def projectile_states(q, dq, p):
    """:func:`projectile_state` for every row of (n, 5|6) arrays: (n, 4) of xb, yb, vxb, vyb."""
    out = np.empty((q.shape[0], 4))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = projectile_state(q[i], dq[i], p)
    return out


@njit(cache=True)
def _relative(t, y, vx, vy, p):
    """(n, 2) velocities relative to the air at altitudes y and times t."""
    out = np.empty((t.shape[0], 2))
    for i in range(t.shape[0]):
        out[i, 0], out[i, 1] = relative_velocity(vx[i], vy[i], y[i], t[i], p)
    return out


def air_relative(
    t: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity components relative to the air (MODEL.md §10.3) of points at altitudes y."""
    u = _relative(*(np.ascontiguousarray(a, dtype=float) for a in (t, y, vx, vy)), p)
    return u[:, 0], u[:, 1]


def derived_channels(
    t: np.ndarray, q: np.ndarray, dq: np.ndarray, p: np.ndarray
) -> dict[str, np.ndarray]:
    """The MODEL.md §7 channels that follow from (q, q̇) samples of shape (n, 5|6)."""
    b = projectile_states(
        np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float), p
    )
    x_b, y_b, vx_b, vy_b = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return {
        "x_b": x_b,
        "y_b": y_b,
        "vx_b": vx_b,
        "vy_b": vy_b,
        **flight_channels(t, q[:, 1], dq[:, 0], dq[:, 1], q[:, 2], y_b, vx_b, vy_b, q[:, 4], p),
    }


def flight_channels(t, y_p, vx_p, vy_p, phi_p, y_b, vx_b, vy_b, phi_b, p) -> dict:
    """Speeds, inertial flight-path angles θ and air-relative angles of attack α of P and B."""
    out = {}
    for body, (y, vx, vy, phi) in (
        ("p", (y_p, vx_p, vy_p, phi_p)),
        ("b", (y_b, vx_b, vy_b, phi_b)),
    ):
        ux, uy = air_relative(t, y, vx, vy, p)
        out[f"v_{body}"] = np.hypot(vx, vy)
        out[f"theta_{body}"] = np.arctan2(vy, vx)
        out[f"alpha_{body}"] = attack_angles(phi, ux, uy)
    return out


def attack_angles(phi: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> np.ndarray:
    """α = wrap(−φ − atan2(uy, ux)) for arrays; 0 where u = 0."""
    alpha = np.pi - np.mod(np.pi - (-phi - np.arctan2(uy, ux)), 2.0 * np.pi)
    return np.where(np.hypot(ux, uy) > 0, alpha, 0.0)


def minimal_from_maximal(rp, phi_p, rb, phi_b, vp, dphi_p, vb, dphi_b, p):
    """Generalized coordinates q, q̇ (n, 5), the riser length d and its rate ḋ (n,), from two
    body states.

    rp, rb, vp, vb have shape (n, 2).  φc is the direction of C→A, so a backend whose riser
    stretches or drifts still reports its real riser angle; d = |A − C|.
    """
    lp, lb = p[P.LP], p[P.LB]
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
    rate = (d[:, 0] * dd[:, 0] + d[:, 1] * dd[:, 1]) / length
    q = np.column_stack((rp[:, 0], rp[:, 1], phi_p, phi_c, phi_b))
    dq = np.column_stack((vp[:, 0], vp[:, 1], dphi_p, dphi_c, dphi_b))
    return q, dq, length, rate


@njit(cache=True)
def _winds(t, y, p):
    out = np.empty((t.shape[0], 2))
    for i in range(t.shape[0]):
        wx, wy, _, _, _ = wind(y[i], t[i], p)
        out[i, 0], out[i, 1] = wx, wy
    return out


def wind_channels(t: np.ndarray, y_p: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """``wind_x``, ``wind_y``: the wind at P's CM at each sample, m/s (MODEL.md §10.3)."""
    w = _winds(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(y_p, dtype=float), p)
    return {"wind_x": w[:, 0], "wind_y": w[:, 1]}
