"""The channels of a spatial run that follow from the bodies' states (MODEL.md §11.5).

From each sample's positions, velocities, unit quaternions (body → world) and angular
velocities of P and B, in world axes: the axes e_p = R_p x̂ and e_b = R_b x̂, the riser's
direction ê = (A − C)/|A − C| with its length and rate (:func:`.spatial_riser.riser_geometry`),
the planar angles φ = atan2(−e_y, e_x) of each axis (:func:`.frames.planar_angle`), the total
angles of attack α_t of P and B with their air-relative velocities
(:func:`.spatial_loads.total_angle_of_attack`), and the wind at P's CM.  No I/O here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .frames import body_axis, planar_angle
from .spatial_loads import total_angle_of_attack
from .spatial_riser import riser_geometry
from .spatial_wind import relative_velocity3, wind3


@njit(cache=True)
def body_channels(t, r_p, v_p, q_p, omega_p, r_b, v_b, q_b, omega_b, p):
    """(axes, angles, riser): per sample (n rows),

    - ``axes`` (n, 9): e_p, ê, e_b (unit vectors, world axes);
    - ``angles`` (n, 5): φ_p, φ_c, φ_b (rad, atan2(−e_y, e_x)), α_p, α_b (rad, in [0, π]);
    - ``riser`` (n, 2): |A − C| (m) and its rate (m/s).
    """
    n = t.shape[0]
    axes = np.empty((n, 9))
    angles = np.empty((n, 5))
    riser = np.empty((n, 2))
    for i in range(n):
        e_p = body_axis(q_p[i])
        e_b = body_axis(q_b[i])
        d, d_dot, e_c = riser_geometry(
            r_p[i], e_p, v_p[i], omega_p[i], r_b[i], e_b, v_b[i], omega_b[i], p
        )
        for k in range(3):
            axes[i, k], axes[i, 3 + k], axes[i, 6 + k] = e_p[k], e_c[k], e_b[k]
        angles[i, 0] = planar_angle(e_p)
        angles[i, 1] = planar_angle(e_c)
        angles[i, 2] = planar_angle(e_b)
        angles[i, 3] = total_angle_of_attack(relative_velocity3(v_p[i], r_p[i], t[i], p), e_p)[0]
        angles[i, 4] = total_angle_of_attack(relative_velocity3(v_b[i], r_b[i], t[i], p), e_b)[0]
        riser[i, 0], riser[i, 1] = d, d_dot
    return axes, angles, riser


@njit(cache=True)
def winds3(t, r, p):
    """(n, 3): the wind w(r, t) at each sample's point ``r`` (n, 3), m/s."""
    out = np.empty((t.shape[0], 3))
    for i in range(t.shape[0]):
        w, _, _ = wind3(r[i], t[i], p)
        out[i, 0], out[i, 1], out[i, 2] = w[0], w[1], w[2]
    return out
