"""Air density: the 1976 standard atmosphere (−1 km to 20 km) or a constant (MODEL.md §3).

With a flat Earth and constant g the altitude is taken as geopotential altitude, as in the
ICAO tables (below 2 km the two differ by less than 0.03 % in density).
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P

T0 = 288.15  # K
P0 = 101325.0  # Pa
LAPSE = 0.0065  # K/m
R_AIR = 287.05287  # J/(kg K)
G0 = 9.80665  # m/s², the barometric formula's constant (not the scenario's g)
H_TROPOPAUSE = 11000.0  # m
ISA_MIN_ALTITUDE = -1000.0
ISA_MAX_ALTITUDE = 20000.0

_T11 = T0 - LAPSE * H_TROPOPAUSE
_EXP = G0 / (R_AIR * LAPSE)
_P11 = P0 * (_T11 / T0) ** _EXP


@njit(cache=True)
def isa_density(h: float) -> float:
    """ISA 1976 density (kg/m³) at geometric altitude h (m), troposphere + isothermal layer.

    Outside −1…20 km the same two layers are continued; backends flag such altitudes.
    """
    if h <= H_TROPOPAUSE:
        t = T0 - LAPSE * h
        return P0 * (t / T0) ** _EXP / (R_AIR * t)
    return _P11 * math.exp(-G0 * (h - H_TROPOPAUSE) / (R_AIR * _T11)) / (R_AIR * _T11)


@njit(cache=True)
def isa_density_gradient(h: float) -> float:
    """dρ/dh of :func:`isa_density`, kg/m⁴ (used by the energy balance only)."""
    if h <= H_TROPOPAUSE:
        t = T0 - LAPSE * h
        return isa_density(h) * (LAPSE / t) * (1.0 - _EXP)
    return -isa_density(h) * G0 / (R_AIR * _T11)


@njit(cache=True)
def density(h: float, p) -> float:
    """Density for the scenario packed in ``p`` at altitude h."""
    if p[P.ATMOSPHERE] != 0.0:
        return p[P.DENSITY]
    return isa_density(h)


@njit(cache=True)
def density_gradient(h: float, p) -> float:
    """dρ/dh for the scenario packed in ``p``."""
    if p[P.ATMOSPHERE] != 0.0:
        return 0.0
    return isa_density_gradient(h)


def constant_density(p) -> float:
    """The constant atmosphere's density, kg/m³; NaN with the ISA atmosphere."""
    return float(p[P.DENSITY]) if p[P.ATMOSPHERE] != 0.0 else math.nan
