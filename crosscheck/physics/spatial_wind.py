"""The wind in three dimensions (MODEL.md §11.4, §10.3).

w(r, t) = w_x(y)·h(χ) + g(t)·(A_x, A_y, A_z): the horizontal profile of :mod:`.wind` blowing
toward h(χ) = (cos χ, 0, sin χ), χ = ``[wind] direction_deg``, plus the 1 − cos gust with a
cross component A_z.  The profile and the gust's shape are :mod:`.wind`'s own functions: only
the direction is new.  In the plane (χ = 0, A_z = 0) this is §10.3's wind with w_z = 0.
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P
from .frames import vec
from .wind import _profile, gust_shape


@njit(cache=True)
def wind3(r, t: float, p):
    """(w, ∂w/∂y, ∂w/∂t) at the point ``r`` (world, m) and time t, each a 3-vector.

    m/s, 1/s, m/s².  The profile depends on the altitude r[1] alone and the gust on t alone,
    so ∂w/∂x = ∂w/∂z = 0 and these are all the wind's derivatives.  All zero in still air.
    """
    w, dw_dy, dw_dt = wind3_tuples(r, t, p)
    return (
        vec(w[0], w[1], w[2]),
        vec(dw_dy[0], dw_dy[1], dw_dy[2]),
        vec(dw_dt[0], dw_dt[1], dw_dt[2]),
    )


@njit(cache=True)
def wind3_tuples(r, t: float, p):
    """:func:`wind3` as three tuples of three floats (no arrays: for the inner loops of a
    right-hand side)."""
    if p[P.WIND_PROFILE] == P.NO_WIND:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    speed, shear = _profile(r[1], p)
    c, s = math.cos(p[P.WIND_DIRECTION]), math.sin(p[P.WIND_DIRECTION])
    shape, rate = gust_shape(t, p)
    ax, ay, az = p[P.GUST_AX], p[P.GUST_AY], p[P.GUST_AZ]
    w = (speed * c + shape * ax, shape * ay, speed * s + shape * az)
    return w, (shear * c, 0.0, shear * s), (rate * ax, rate * ay, rate * az)


@njit(cache=True)
def relative_velocity3(v, r, t: float, p):
    """u = v − w(r, t): the velocity relative to the air of a point at ``r`` moving with
    ``v``, m/s."""
    w, _, _ = wind3(r, t, p)
    return v - w
