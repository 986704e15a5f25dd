"""The axisymmetric rigid body of the spatial model (MODEL.md §11.1, §11.2): its inertia in
world axes, its gyroscopic moment, the acceleration of a point on it, and the solve of an
axisymmetric tensor.

Both bodies are axisymmetric about their axis e (body x̂ in world axes): I = I_ax e eᵀ +
J (I − e eᵀ), and so are the parachute's apparent-mass tensors M_a and I_a (MODEL.md §11.2).
A tensor of that form, along·e eᵀ + across·(I − e eᵀ), is inverted along and across the axis.
No I/O here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .frames import cross, dot


@njit(cache=True)
def body_inertia(e, axial: float, transverse: float):
    """I = I_ax e eᵀ + J (I − e eᵀ), kg m², in world axes, of a body with axis ``e``."""
    out = np.empty((3, 3))
    k = axial - transverse
    for i in range(3):
        for j in range(3):
            out[i, j] = k * e[i] * e[j]
        out[i, i] += transverse
    return out


@njit(cache=True)
def gyroscopic_moment(omega, e, axial: float, transverse: float):
    """−ω × (I ω) = −(I_ax − J)(e·ω)(ω × e), N m: the rigid body's own term of Euler's
    equation I ω̇ = M − ω × (I ω) written in world axes (I ω̇ = d(I ω)/dt − İ ω)."""
    k = -(axial - transverse) * dot(e, omega)
    out = cross(omega, e)
    for i in range(3):
        out[i] = k * out[i]
    return out


@njit(cache=True)
def point_acceleration(a, alpha, omega, arm):
    """a + α × r + ω × (ω × r), m/s²: the acceleration of the point at ``arm`` = r from the CM
    of a body whose CM accelerates with ``a``, rotating with ``omega``, ``alpha`` = ω̇."""
    c = cross(omega, arm)
    ox, oy, oz = omega[0], omega[1], omega[2]
    ax, ay, az = alpha[0], alpha[1], alpha[2]
    rx, ry, rz = arm[0], arm[1], arm[2]
    c[0], c[1], c[2] = (
        a[0] + (ay * rz - az * ry) + (oy * c[2] - oz * c[1]),
        a[1] + (az * rx - ax * rz) + (oz * c[0] - ox * c[2]),
        a[2] + (ax * ry - ay * rx) + (ox * c[1] - oy * c[0]),
    )
    return c


@njit(cache=True)
def solve_axisymmetric(e, along: float, across: float, b):
    """x with (along·e eᵀ + across·(I − e eᵀ)) x = b: b's part along the unit axis ``e`` over
    ``along`` and the rest over ``across`` (the bodies' and the apparent mass's tensors).
    A tuple of three floats (no array: this runs at every evaluation of a right-hand side)."""
    be = dot(b, e)
    k = be / along - be / across
    return k * e[0] + b[0] / across, k * e[1] + b[1] / across, k * e[2] + b[2] / across


@njit(cache=True)
def inverse3(m):
    """m⁻¹ of a 3×3 matrix (its cofactors over the determinant), for several solves with the
    same mass or inertia tensor."""
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    out = np.empty((3, 3))
    out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
    out[0, 1] = (m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]) / det
    out[1, 1] = (m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]) / det
    out[2, 1] = (m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]) / det
    out[0, 2] = (m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]) / det
    out[1, 2] = (m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]) / det
    out[2, 2] = (m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]) / det
    return out


@njit(cache=True)
def apply3(m, b):
    """m b for a 3×3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = m[i, 0] * b[0] + m[i, 1] * b[1] + m[i, 2] * b[2]
    return out


@njit(cache=True)
def solve3(m, b):
    """x with m x = b for a 3×3 matrix (Cramer's rule: the bodies' mass and inertia tensors,
    symmetric and positive definite)."""
    c0 = cross(m[1], m[2])
    det = dot(m[0], c0)
    c1 = cross(m[2], m[0])
    c2 = cross(m[0], m[1])
    # the rows of the inverse's transpose are c0, c1, c2 over det: x = (c0 b0 + c1 b1 + c2 b2)/det
    return (c0 * b[0] + c1 * b[1] + c2 * b[2]) / det
