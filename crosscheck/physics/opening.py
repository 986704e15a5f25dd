"""The opening load in closed form: Pflanz's point-mass method (MODEL.md §10.1).

A point mass m decelerated by its canopy alone (no gravity, constant density, no apparent
mass), the drag area growing as s(x)·CTp·Sp with x = τ/t_f and s = s0 + (1 − s0)·x^j:
m dv/dτ = −½ρ v² CTp Sp s.  With the ballistic parameter A = 2m/(ρ CTp Sp v_d t_f)

    v_d / v(x) = 1 + (1/A)·(s0·x + (1 − s0)·x^(j+1)/(j + 1)),

and the force over q_d·CTp·Sp (q_d = ½ρ v_d²) is s(x)·(v/v_d)².  Its maximum over the
filling is the opening-load factor X1 (Pflanz); for s0 = 0 it is in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from . import params as P
from .loads import dynamic_pressure, parachute_drag_area


def ballistic_parameter(
    mass: float, rho: float, cd_area: float, speed: float, fill_time: float
) -> float:
    """A = 2m / (ρ·CdS·v_d·t_f): the mass over the air the full canopy sweeps in t_f."""
    return 2.0 * mass / (rho * cd_area * speed * fill_time)


def force_ratio(x, a: float, j: float, s0: float = 0.0):
    """F / (q_d·CdS) at x = τ/t_f ∈ [0, 1] of Pflanz's opening."""
    x = np.asarray(x, dtype=float)
    s = s0 + (1.0 - s0) * x**j
    inv = 1.0 + (s0 * x + (1.0 - s0) * x ** (j + 1.0) / (j + 1.0)) / a
    return s / inv**2


def pflanz_factor(a: float, j: float, s0: float = 0.0) -> tuple[float, float]:
    """(X1, x at the peak): the opening-load factor and where in the filling it falls.

    For s0 = 0: the peak is at x^(j+1) = j(j+1)A/(j+2) when that is ≤ 1, where
    X1 = x^j (1 + j/(j+2))^(−2); else at x = 1.  For s0 > 0 the maximum is found numerically.
    """
    if s0 == 0.0:
        x_peak = (j * (j + 1.0) * a / (j + 2.0)) ** (1.0 / (j + 1.0))
        x_peak = min(x_peak, 1.0)
        return float(force_ratio(x_peak, a, j)), x_peak
    x = np.linspace(0.0, 1.0, 20001)
    f = force_ratio(x, a, j, s0)
    i = int(np.argmax(f))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, len(x) - 1)]
    for _ in range(60):  # golden-section refinement of the grid's maximum
        m1, m2 = hi - 0.618 * (hi - lo), lo + 0.618 * (hi - lo)
        if force_ratio(m1, a, j, s0) < force_ratio(m2, a, j, s0):
            lo = m1
        else:
            hi = m2
    x_peak = 0.5 * (lo + hi)
    return float(force_ratio(x_peak, a, j, s0)), float(x_peak)


def opening_factors(peak: float, rho: float, airspeed: float, deploy_time: float, p):
    """The opening-load factor of ``peak`` (N) and Pflanz's estimate for the same opening.

    ``rho`` and ``airspeed`` are the density and the projectile's airspeed at deployment
    (``deploy_time``, s); ``p`` the packed parameters completed there.  The factor is
    peak / (q_d·CTp·Sp), q_d = ½ρ v_d²; Pflanz's X1 is for the ballistic parameter of the
    system's mass mp + mb and the full canopy's drag area.
    """
    q_d = dynamic_pressure(rho, airspeed * airspeed)
    cd_area = parachute_drag_area(p)
    mass = p[P.MP] + p[P.MB]
    a = ballistic_parameter(mass, rho, cd_area, airspeed, p[P.FILL_TIME])
    x1, x_peak = pflanz_factor(a, p[P.AREA_EXPONENT], p[P.S0])
    factor = peak / (q_d * cd_area) if q_d > 0 else math.nan
    return {
        "dynamic_pressure": q_d,
        "factor": factor,
        "fill_time": float(p[P.FILL_TIME]),
        "ballistic_parameter": a,
        "pflanz_factor": x1,
        "pflanz_peak_time": float(deploy_time + x_peak * p[P.FILL_TIME]),
        "factor_difference": factor - x1,
    }
