"""Vectors, rotations and unit quaternions of the spatial model (MODEL.md §11.1).

World frame: x and z horizontal, y up, right-handed (z = x × y); the plane of §1 is z = 0.
A body's orientation R maps body axes to world axes; its axis is e = R·x̂.  In the plane R is
the rotation about +z by −φ (φ clockwise from +x), so that e = (cos φ, −sin φ, 0) and the
body's y-axis is the planar normal n(φ) = (sin φ, cos φ, 0).

Vectors are float64 arrays of 3 and quaternions arrays of 4, scalar first (w, x, y, z),
right-handed (Hamilton): v_world = q ⊗ v_body ⊗ q*.  No I/O here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: |û × ŷ| below this: the direction is vertical and the line of fire orients the
#: transverse axes (MODEL.md §11.4)
VERTICAL = 1e-9


@njit(cache=True)
def vec(x: float, y: float, z: float):
    """The 3-vector (x, y, z)."""
    out = np.empty(3)
    out[0], out[1], out[2] = x, y, z
    return out


@njit(cache=True)
def dot(a, b) -> float:
    """a·b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def cross(a, b):
    """a × b."""
    return vec(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def cross3(a, b):
    """a × b as a tuple of three floats (no array: for the inner loops of a right-hand side;
    ``a`` and ``b`` may be arrays or tuples)."""
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def norm(a) -> float:
    """|a|."""
    return math.sqrt(dot(a, a))


@njit(cache=True)
def horizontal(psi: float):
    """h(ψ) = (cos ψ, 0, sin ψ): the horizontal unit vector of azimuth ψ (rad)."""
    return vec(math.cos(psi), 0.0, math.sin(psi))


@njit(cache=True)
def planar_axis(phi: float):
    """e(φ) = (cos φ, −sin φ, 0): a body's axis at the clockwise planar angle φ."""
    return vec(math.cos(phi), -math.sin(phi), 0.0)


@njit(cache=True)
def planar_normal(phi: float):
    """n(φ) = (sin φ, cos φ, 0): the counter-clockwise normal of e(φ) (the body's y-axis)."""
    return vec(math.sin(phi), math.cos(phi), 0.0)


@njit(cache=True)
def planar_angle(e) -> float:
    """φ = atan2(−e_y, e_x): the clockwise angle of an axis' projection on the plane (the
    ``phi_*`` output channels of MODEL.md §11.5)."""
    return math.atan2(-e[1], e[0])


@njit(cache=True)
def rotation_matrix(q):
    """R (body → world) of a unit quaternion (w, x, y, z); ``q`` need not be normalised
    exactly: R is that of q/|q|."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    r = np.empty((3, 3))
    r[0, 0] = 1.0 - s * (y * y + z * z)
    r[0, 1] = s * (x * y - w * z)
    r[0, 2] = s * (x * z + w * y)
    r[1, 0] = s * (x * y + w * z)
    r[1, 1] = 1.0 - s * (x * x + z * z)
    r[1, 2] = s * (y * z - w * x)
    r[2, 0] = s * (x * z - w * y)
    r[2, 1] = s * (y * z + w * x)
    r[2, 2] = 1.0 - s * (x * x + y * y)
    return r


@njit(cache=True)
def body_axis(q):
    """e = R·x̂, the body's axis in world axes, of a unit quaternion: the first column of
    :func:`rotation_matrix`, written alone (this runs at every evaluation of a right-hand
    side)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return vec(1.0 - s * (y * y + z * z), s * (x * y + w * z), s * (x * z - w * y))


@njit(cache=True)
def quaternion_from_matrix(r):
    """The unit quaternion (w ≥ 0) of a rotation matrix (Shepperd's method: the largest of
    the four squares is taken first, so that no division loses digits)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    q = np.empty(4)
    if tr >= r[0, 0] and tr >= r[1, 1] and tr >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0], q[1], q[2], q[3] = (
            0.25 * s,
            (r[2, 1] - r[1, 2]) / s,
            (r[0, 2] - r[2, 0]) / s,
            (r[1, 0] - r[0, 1]) / s,
        )
    elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q[0], q[1], q[2], q[3] = (
            (r[2, 1] - r[1, 2]) / s,
            0.25 * s,
            (r[0, 1] + r[1, 0]) / s,
            (r[0, 2] + r[2, 0]) / s,
        )
    elif r[1, 1] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q[0], q[1], q[2], q[3] = (
            (r[0, 2] - r[2, 0]) / s,
            (r[0, 1] + r[1, 0]) / s,
            0.25 * s,
            (r[1, 2] + r[2, 1]) / s,
        )
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q[0], q[1], q[2], q[3] = (
            (r[1, 0] - r[0, 1]) / s,
            (r[0, 2] + r[2, 0]) / s,
            (r[1, 2] + r[2, 1]) / s,
            0.25 * s,
        )
    if q[0] < 0.0:
        q = -q
    return q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


@njit(cache=True)
def planar_quaternion(phi: float):
    """The quaternion of the rotation about +z by −φ: a planar body at clockwise angle φ."""
    return np.array([math.cos(0.5 * phi), 0.0, 0.0, -math.sin(0.5 * phi)])


@njit(cache=True)
def quaternion_rate(q, omega):
    """q̇ = ½ (0, ω) ⊗ q for the angular velocity ω in world axes."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    a, b, c = omega[0], omega[1], omega[2]
    out = np.empty(4)
    out[0] = 0.5 * (-a * x - b * y - c * z)
    out[1] = 0.5 * (a * w + b * z - c * y)
    out[2] = 0.5 * (b * w + c * x - a * z)
    out[3] = 0.5 * (c * w + a * y - b * x)
    return out


@njit(cache=True)
def axis_frame(u, line_of_fire):
    """R (body → world) of a body whose axis points along the unit vector ``u``.

    The transverse axes are arbitrary for an axisymmetric body; they are chosen so that the
    planar case is exactly §1's: the body's z-axis is the normal û × ŷ of the vertical plane
    that holds û (ẑ for a planar body flying downrange), and for a vertical û (|û × ŷ| < 1e-9,
    MODEL.md §11.4) the line of fire's normal d̂ × ŷ, made normal to û.  The body's y-axis
    completes the right-handed triad, z × x.
    """
    up = vec(0.0, 1.0, 0.0)
    bz = cross(u, up)
    if norm(bz) < VERTICAL:
        k = cross(line_of_fire, up)
        bz = k - dot(k, u) * u
    bz = bz / norm(bz)
    by = cross(bz, u)
    r = np.empty((3, 3))
    for i in range(3):
        r[i, 0], r[i, 1], r[i, 2] = u[i], by[i], bz[i]
    return r


def rotate_about_vertical(v: np.ndarray, dpsi: float) -> np.ndarray:
    """The rotation that adds Δψ to every azimuth of h(ψ) = (cos ψ, 0, sin ψ):
    (x, z) → (x cos Δψ − z sin Δψ, x sin Δψ + z cos Δψ), y unchanged (MODEL.md §11.7).
    Applies to the last axis of ``v`` (3 components)."""
    c, s = math.cos(dpsi), math.sin(dpsi)
    v = np.asarray(v, dtype=float)
    out = v.copy()
    out[..., 0] = v[..., 0] * c - v[..., 2] * s
    out[..., 2] = v[..., 0] * s + v[..., 2] * c
    return out
