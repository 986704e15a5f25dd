"""Apparent (added) mass of the parachute, eqs. 6–9 (MODEL.md §2).

The density is the one at P's CM, evaluated at the current altitude but treated as a
constant in the equations of motion (the dρ/dy terms are neglected, as in the paper).
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P


@njit(cache=True)
def parachute_diameter(p) -> float:
    """Reference diameter dp = √(4 Sp / π), m."""
    return math.sqrt(4.0 * p[P.SP] / math.pi)


@njit(cache=True)
def apparent_mass(rho: float, p):
    """(a11, a22, a66): along the axis, normal to it (kg), and in rotation (kg m²).

    Vf = π dp³/12 (eq. 8), If = ρ Vf dp²/16 (eq. 9), aii = kii ρ Vf (eq. 6), a66 = k66 If (eq. 7).
    """
    dp = parachute_diameter(p)
    vf = math.pi * dp**3 / 12.0
    i_f = rho * vf * dp * dp / 16.0
    return p[P.K11] * rho * vf, p[P.K22] * rho * vf, p[P.K66] * i_f
