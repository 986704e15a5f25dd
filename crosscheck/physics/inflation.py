"""Canopy inflation: the area fraction s(τ) after deployment (MODEL.md §10.1).

s(τ) = s0 + (1 − s0)·(τ/t_f)^j for 0 ≤ τ < t_f and 1 afterwards, τ = t − t_d.  Without an
[inflation] table the canopy is fully open from deployment on (s ≡ 1, the paper's
assumption).  The current area is S = s·Sp; the apparent mass follows it
(:mod:`.apparent_mass`).
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P


@njit(cache=True)
def area_fraction(t: float, p):
    """(s, ds/dt) at time t on the scenario's clock: the canopy's area over its full area.

    ds/dt jumps at τ = t_f.  ``p[INFLATION_PHASE]`` = FILLING makes the filling law hold past
    t_f (the left limit, for a segment that ends there), FULL makes s = 1 before it; AUTO
    decides by the time, right-continuously (τ = t_f is already full).
    """
    if p[P.INFLATION] == 0.0:
        return 1.0, 0.0
    tau = t - p[P.DEPLOY_TIME]
    tf = p[P.FILL_TIME]
    phase = p[P.INFLATION_PHASE]
    if phase == P.FULL or (phase == P.AUTO and tau >= tf):
        return 1.0, 0.0
    if tau <= 0.0:
        tau = 0.0
    j, s0 = p[P.AREA_EXPONENT], p[P.S0]
    x = tau / tf
    s = s0 + (1.0 - s0) * x**j
    ds = (1.0 - s0) * j * x ** (j - 1.0) / tf if (j != 1.0) else (1.0 - s0) / tf
    return s, ds


@njit(cache=True)
def current_area(t: float, p) -> float:
    """S(τ) = s(τ)·Sp, m²."""
    return area_fraction(t, p)[0] * p[P.SP]


def opening_end(p) -> float:
    """t_d + t_f, the end of the filling on the scenario's clock (t_d without inflation)."""
    return p[P.DEPLOY_TIME] + (p[P.FILL_TIME] if p[P.INFLATION] != 0.0 else 0.0)


def filled_from(p) -> float:
    """The first time (s, scenario clock) from t_d + t_f on that :func:`area_fraction` with
    the phase AUTO takes as full: τ = t − t_d ≥ t_f in floating point, which t_d + t_f may
    round below (then t_d + t_f, the breakpoint, is still the filling's and a later float the
    first filled one); +inf without inflation."""
    if p[P.INFLATION] == 0.0:
        return math.inf
    t_d, t_f = float(p[P.DEPLOY_TIME]), float(p[P.FILL_TIME])
    t = t_d + t_f
    while t - t_d < t_f:
        t = math.nextafter(t, math.inf)
    return t


@njit(cache=True)
def canopy_diameter(area: float) -> float:
    """The diameter √(4S/π) of a canopy of area S, m: the reference diameter dp of the full
    canopy (``Sp``) for the apparent mass and the fill time."""
    return math.sqrt(4.0 * area / math.pi)


def fill_time(scenario, airspeed: float) -> float:
    """The inflation's fill time t_f, s: ``fill_time``, or n·dp/v_d from ``fill_constant``
    (``airspeed`` = v_d, the projectile's airspeed at deployment, m/s)."""
    inf = scenario.inflation
    if inf.fill_time is not None:
        return inf.fill_time
    return inf.fill_constant * canopy_diameter(scenario.parachute.reference_area) / airspeed
