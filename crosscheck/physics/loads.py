"""Loads on the parachute and the projectile: the one implementation all backends use.

MODEL.md §3.  Forces in the inertial frame (x downrange, y up), N; moments counter-clockwise
positive, N m.  Weight is returned separately so that engines with their own gravity
(Exudyn, pymunk) can leave it to the engine.
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P
from .apparent_mass import apparent_mass
from .atmosphere import density
from .geometry import angle_of_attack


@njit(cache=True)
def parachute_aero(vx: float, vy: float, phi: float, rho: float, p):
    """Aerodynamic load on P at its CM: (Fx, Fy, Mz_ccw).  Eqs. 21–22.

    Tangential force Xp = q Sp CTp along −e(φp); normal force Yp = q Sp CNp along +n(φp) with
    CNp = CNα αp, αp in degrees; pitching moment Mzp = −Yp Lp (restoring).
    """
    qdyn = 0.5 * rho * (vx * vx + vy * vy)
    alpha_deg = math.degrees(angle_of_attack(phi, vx, vy))
    xt = qdyn * p[P.SP] * p[P.CTP]
    yn = qdyn * p[P.SP] * p[P.CNP_PER_DEG] * alpha_deg
    c, s = math.cos(phi), math.sin(phi)
    fx = -xt * c + yn * s
    fy = xt * s + yn * c
    return fx, fy, -yn * p[P.CP_OFFSET]


@njit(cache=True)
def projectile_aero(vx: float, vy: float, phi: float, rho: float, p):
    """Aerodynamic load on B at its CM: (Fx, Fy, Mz_ccw).  Eqs. 13, 16.

    Drag along −u, lift CLα αb along the counter-clockwise normal of u (αb in radians),
    moment q Sb db Cmα αb.
    """
    v2 = vx * vx + vy * vy
    if v2 == 0.0:
        return 0.0, 0.0, 0.0
    v = math.sqrt(v2)
    ux, uy = vx / v, vy / v
    qs = 0.5 * rho * v2 * p[P.SB]
    alpha = angle_of_attack(phi, vx, vy)
    drag = qs * p[P.CDB]
    lift = qs * p[P.CLB_PER_RAD] * alpha
    return -drag * ux - lift * uy, -drag * uy + lift * ux, qs * p[P.DB] * p[P.CMB_PER_RAD] * alpha


@njit(cache=True)
def apparent_mass_weight(phi: float, a11: float, a22: float, p) -> float:
    """The extra vertical force a11 g sin φp − a22 g cos φp of eq. 24, when the scenario asks."""
    if p[P.AM_WEIGHT] == 0.0:
        return 0.0
    return p[P.G] * (a11 * math.sin(phi) - a22 * math.cos(phi))


@njit(cache=True)
def parachute_nongravity(vx: float, vy: float, phi: float, y: float, p):
    """Everything on P but its weight (aero, apparent-mass weight), and (a11, a22, a66)."""
    rho = density(y, p)
    fx, fy, m = parachute_aero(vx, vy, phi, rho, p)
    a11, a22, a66 = apparent_mass(rho, p)
    return fx, fy + apparent_mass_weight(phi, a11, a22, p), m, a11, a22, a66


@njit(cache=True)
def projectile_nongravity(vx: float, vy: float, phi: float, y: float, p):
    """Everything on B but its weight (aero only)."""
    return projectile_aero(vx, vy, phi, density(y, p), p)
