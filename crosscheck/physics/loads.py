"""Loads on the parachute and the projectile: the one implementation all backends use.

MODEL.md §3, with §10's current canopy area and air-relative velocity.  Forces in the
inertial frame (x downrange, y up), N; moments counter-clockwise positive, N m.  Weight is
left out (engines with their own gravity apply it), except in the point-mass models, which
return accelerations.

Every aerodynamic load uses the velocity relative to the air, u = v − w(y, t), at the point
where it acts: dynamic pressure ½ρ|u|², drag along −û, lift normal to û, α measured from u.
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P
from .apparent_mass import (
    apparent_mass,
    current_apparent_mass,
    energy_from,
    kirchhoff_from,
    scaled_apparent_mass,
)
from .atmosphere import density, density_gradient
from .geometry import angle_of_attack
from .inflation import area_fraction
from .wind import relative_velocity, wind


@njit(cache=True)
def dynamic_pressure(rho: float, speed_squared: float) -> float:
    """q = ½ρ|u|², Pa, of an air-relative speed squared |u|² (m²/s²)."""
    return 0.5 * rho * speed_squared


@njit(cache=True)
def drag_constant(rho: float, cd_area: float) -> float:
    """½ρ·CdA, kg/m: the drag of a body of drag area CdA over its speed squared."""
    return 0.5 * rho * cd_area


@njit(cache=True)
def parachute_drag_area(p) -> float:
    """The full canopy's drag area CTp·Sp along its axis, m²."""
    return p[P.CTP] * p[P.SP]


@njit(cache=True)
def projectile_drag_area(p) -> float:
    """The projectile's drag area CDb·Sb, m²."""
    return p[P.CDB] * p[P.SB]


def terminal_speed(mass: float, g: float, rho: float, cd_area: float) -> float:
    """The steady speed √(m g / (½ρ·CdA)) at which drag balances the weight m·g, m/s."""
    return math.sqrt(mass * g / drag_constant(rho, cd_area))


@njit(cache=True)
def parachute_aero(ux: float, uy: float, phi: float, rho: float, area: float, p):
    """Aerodynamic load on P at its CM: (Fx, Fy, Mz_ccw).  Eqs. 21–22.

    (ux, uy) is P's velocity relative to the air and ``area`` the canopy's current area S.
    Tangential force Xp = q S CTp along −e(φp); normal force Yp = q S CNp along +n(φp) with
    CNp = CNα αp, αp in degrees; pitching moment Mzp = −Yp Lp (restoring).
    """
    qdyn = dynamic_pressure(rho, ux * ux + uy * uy)
    alpha_deg = math.degrees(angle_of_attack(phi, ux, uy))
    xt = qdyn * area * p[P.CTP]
    yn = qdyn * area * p[P.CNP_PER_DEG] * alpha_deg
    c, s = math.cos(phi), math.sin(phi)
    fx = -xt * c + yn * s
    fy = xt * s + yn * c
    return fx, fy, -yn * p[P.CP_OFFSET]


@njit(cache=True)
def projectile_aero(ux: float, uy: float, phi: float, rho: float, p):
    """Aerodynamic load on B at its CM: (Fx, Fy, Mz_ccw).  Eqs. 13, 16.

    (ux, uy) is B's velocity relative to the air.  Drag along −û, lift CLα αb along the
    counter-clockwise normal of û (αb in radians), moment q Sb db Cmα αb.
    """
    v2 = ux * ux + uy * uy
    if v2 == 0.0:
        return 0.0, 0.0, 0.0
    v = math.sqrt(v2)
    ex, ey = ux / v, uy / v
    qs = dynamic_pressure(rho, v2) * p[P.SB]
    alpha = angle_of_attack(phi, ux, uy)
    drag = qs * p[P.CDB]
    lift = qs * p[P.CLB_PER_RAD] * alpha
    return -drag * ex - lift * ey, -drag * ey + lift * ex, qs * p[P.DB] * p[P.CMB_PER_RAD] * alpha


@njit(cache=True)
def apparent_mass_weight(phi: float, a11: float, a22: float, p) -> float:
    """The extra vertical force a11 g sin φp − a22 g cos φp of eq. 24, when the scenario asks
    (with the current a11, a22)."""
    if p[P.AM_WEIGHT] == 0.0:
        return 0.0
    return p[P.G] * (a11 * math.sin(phi) - a22 * math.cos(phi))


@njit(cache=True)
def parachute_loads(t: float, y: float, vx: float, vy: float, phi: float, p):
    """Every external load on P but its weight, at its CM: (Fx, Fy, Mz_ccw).

    The aerodynamic load on the current area with the air-relative velocity, and the
    apparent-mass weight (a non-conservative load).  ``t`` on the scenario's clock; (vx, vy)
    P's inertial CM velocity at altitude ``y``.
    """
    rho = density(y, p)
    ux, uy = relative_velocity(vx, vy, y, t, p)
    fx, fy, mz = parachute_aero(ux, uy, phi, rho, area_fraction(t, p)[0] * p[P.SP], p)
    a11, a22, _, _, _, _ = current_apparent_mass(t, y, p)
    return fx, fy + apparent_mass_weight(phi, a11, a22, p), mz


@njit(cache=True)
def parachute_dynamics(t: float, y: float, vx: float, vy: float, phi: float, dphi: float, p):
    """Everything a formulation with P's CM among its coordinates takes from the physics,
    with the density, the wind and the apparent mass evaluated once.

    Returns a 12-tuple: the external loads without weight (Fx, Fy, Mz_ccw) as
    :func:`parachute_loads`; the apparent mass (m_xx, m_xy, m_yy, a66) and its Kirchhoff
    force and moment (kx, ky, kz) as
    :func:`~crosscheck.physics.apparent_mass.kirchhoff_terms`; and the energy balance's
    ∂T/∂t and frozen-density rate as :func:`~crosscheck.physics.apparent_mass.apparent_energy`.
    """
    rho = density(y, p)
    wx, wy, dwx_dy, dwx_dt, dwy_dt = wind(y, t, p)
    ux, uy = vx - wx, vy - wy
    s_area, _ = area_fraction(t, p)
    fx, fy, mz = parachute_aero(ux, uy, phi, rho, s_area * p[P.SP], p)
    f11, f22, f66 = apparent_mass(rho, p)
    a11, a22, a66, d11, d22, d66 = scaled_apparent_mass(f11, f22, f66, t, p)
    fy += apparent_mass_weight(phi, a11, a22, p)
    c, s = math.cos(phi), math.sin(phi)
    mxx, mxy, myy, kx, ky, kz = kirchhoff_from(
        c, s, vy, ux, uy, dphi, a11, a22, d11, d22, d66, dwx_dy, dwx_dt, dwy_dt
    )
    rate = density_gradient(y, p) * vy / rho if rho > 0.0 else 0.0
    _, dT_dt, frozen = energy_from(
        c, s, vx, vy, wx, wy, dphi, a11, a22, a66, d11, d22, d66, dwx_dt, dwy_dt, rate
    )
    return fx, fy, mz, mxx, mxy, myy, a66, kx, ky, kz, dT_dt, frozen


@njit(cache=True)
def parachute_forces(t: float, y: float, vx: float, vy: float, phi: float, dphi: float, p):
    """P's loads without weight and its apparent mass, for a formulation with P's CM among
    its coordinates: (m_xx, m_xy, m_yy, a66, Fx, Fy, Mz_ccw).

    The first four add to P's mass matrix (inertial frame); the force and moment are
    :func:`parachute_loads` plus the Kirchhoff terms of
    :func:`~crosscheck.physics.apparent_mass.kirchhoff_terms`.
    """
    fx, fy, mz, mxx, mxy, myy, a66, kx, ky, kz, _, _ = parachute_dynamics(
        t, y, vx, vy, phi, dphi, p
    )
    return mxx, mxy, myy, a66, fx + kx, fy + ky, mz + kz


@njit(cache=True)
def projectile_loads(t: float, y: float, vx: float, vy: float, phi: float, p):
    """Every external load on B but its weight, at its CM: (Fx, Fy, Mz_ccw)."""
    ux, uy = relative_velocity(vx, vy, y, t, p)
    return projectile_aero(ux, uy, phi, density(y, p), p)


@njit(cache=True)
def drag_area(t: float, p) -> float:
    """The system's summed drag area CTp·S(τ) + CDb·Sb, m² (the point-mass model's)."""
    return parachute_drag_area(p) * area_fraction(t, p)[0] + projectile_drag_area(p)


@njit(cache=True)
def point_mass_acceleration(
    t: float, y: float, vx: float, vy: float, mass: float, cd_area: float, p
):
    """(ax, ay, power) of a point mass under ½ρ|u|² CdA drag along −û and its weight.

    ``power`` (W) is the drag's rate of work, F·v.  The same law serves the ballistic phase
    (m0, CD0·S0) and the point-mass descent (mp + mb, :func:`drag_area`).
    """
    ux, uy = relative_velocity(vx, vy, y, t, p)
    k = drag_constant(density(y, p), cd_area) * math.hypot(ux, uy)
    fx, fy = -k * ux, -k * uy
    return fx / mass, fy / mass - p[P.G], fx * vx + fy * vy
