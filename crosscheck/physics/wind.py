"""Wind: a horizontal profile w_x(y) and a 1 − cos gust g(t) (MODEL.md §10.3).

w(y, t) = (w_x(y) + g_x(t), g_y(t)).  Profiles: constant; power law
w_x = speed·(max(y, 1 m)/y_ref)^exponent; a table interpolated linearly and constant beyond
its ends.  The gust g(t) = ½(1 − cos(2π(t − t_g)/T_g))·(A_x, A_y) for t_g ≤ t ≤ t_g + T_g.

Every aerodynamic load uses the air-relative velocity u = v − w at the point where it acts,
and the apparent mass is that of the relative flow (:mod:`.apparent_mass`).
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P

POWER_FLOOR = 1.0  # m: the power law's altitude floor


@njit(cache=True)
def _profile(y: float, p):
    """(w_x, ∂w_x/∂y) of the steady profile at altitude y."""
    kind = p[P.WIND_PROFILE]
    if kind == P.CONSTANT:
        return p[P.WIND_SPEED], 0.0
    if kind == P.POWER:
        ref, ex = p[P.WIND_REF_ALTITUDE], p[P.WIND_EXPONENT]
        if y <= POWER_FLOOR:
            return p[P.WIND_SPEED] * (POWER_FLOOR / ref) ** ex, 0.0
        w = p[P.WIND_SPEED] * (y / ref) ** ex
        return w, w * ex / y
    if kind == P.TABLE:
        n = int(p[P.WIND_TABLE_N])
        a0, s0 = P.WIND_TABLE, P.WIND_TABLE + P.WIND_TABLE_MAX
        if y <= p[a0] or n == 1:
            return p[s0], 0.0
        if y >= p[a0 + n - 1]:
            return p[s0 + n - 1], 0.0
        lo, hi = 0, n - 1
        while hi - lo > 1:  # bisection: the last altitude ≤ y
            mid = (lo + hi) // 2
            if p[a0 + mid] <= y:
                lo = mid
            else:
                hi = mid
        slope = (p[s0 + hi] - p[s0 + lo]) / (p[a0 + hi] - p[a0 + lo])
        return p[s0 + lo] + slope * (y - p[a0 + lo]), slope
    return 0.0, 0.0


@njit(cache=True)
def gust(t: float, p):
    """(g_x, g_y, ∂g_x/∂t, ∂g_y/∂t) of the gust at time t (zero outside it)."""
    shape, rate = gust_shape(t, p)
    return shape * p[P.GUST_AX], shape * p[P.GUST_AY], rate * p[P.GUST_AX], rate * p[P.GUST_AY]


@njit(cache=True)
def gust_shape(t: float, p):
    """(½(1 − cos(2π(t − t_g)/T_g)), its time derivative, 1/s): the gust's profile, which
    multiplies each amplitude (zero outside the gust and without one)."""
    if p[P.GUST] == 0.0:
        return 0.0, 0.0
    x = (t - p[P.GUST_START]) / p[P.GUST_DURATION]
    if x < 0.0 or x > 1.0:
        return 0.0, 0.0
    shape = 0.5 * (1.0 - math.cos(2.0 * math.pi * x))
    rate = math.pi * math.sin(2.0 * math.pi * x) / p[P.GUST_DURATION]
    return shape, rate


@njit(cache=True)
def wind(y: float, t: float, p):
    """(w_x, w_y, ∂w_x/∂y, ∂w_x/∂t, ∂w_y/∂t) at altitude y (m) and time t (s), m/s, 1/s, m/s².

    ∂w_y/∂y = 0: the profile is horizontal and the gust uniform.  All zero in still air.
    """
    if p[P.WIND_PROFILE] == P.NO_WIND:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    wx, dwx_dy = _profile(y, p)
    gx, gy, dgx, dgy = gust(t, p)
    return wx + gx, gy, dwx_dy, dgx, dgy


@njit(cache=True)
def relative_velocity(vx: float, vy: float, y: float, t: float, p):
    """u = v − w(y, t): the velocity relative to the air of a point at altitude y, m/s."""
    wx, wy, _, _, _ = wind(y, t, p)
    return vx - wx, vy - wy
