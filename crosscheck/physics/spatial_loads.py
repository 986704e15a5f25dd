"""The loads of MODEL.md §3 in vector form (MODEL.md §11.3): the one implementation of the
spatial model's aerodynamics.

Forces in world axes (N), moments about the body's CM in world axes (N m).  Weight is left
out, as in :mod:`.loads`.  With u the air-relative velocity at the CM, q = ½ρ|u|²,
û = u/|u| and the total angle of attack α_t = atan2(|e × û|, e·û) ∈ [0, π] (not
arccos(e·û), which loses half the digits near alignment), κ = α_t/sin α_t (1 at α_t = 0)
scales the unnormalised directions, so that no direction is normalised:

- parachute: tangential −q S CTp e; normal −q S CNα,p (180/π) κ (û − e(e·û)), of magnitude
  q S CNα,p α_t in degrees; it acts Lp behind the CM: moment −Lp e × (normal force);
- projectile: drag −q Sb CDb û; lift q Sb CLα,b κ (e − û(û·e)); moment q Sb db Cmα,b κ (û × e);
- the paper's apparent-mass weight −g (a11 (e·ŷ) + a22 (e·d̂)) ŷ, d̂ the line of fire.

No load has a moment about the body's own axis.  The coefficients, the dynamic pressure, the
drag constant, the current area and the density are :mod:`.loads`', :mod:`.inflation`'s and
:mod:`.atmosphere`'s.  In the plane these are :mod:`.loads`' forces and counter-clockwise
moments (the z component), to a few ulp: ``tests/test_spatial_physics.py``.

At α_t = π exactly (flying backwards along the axis) the normal direction is undefined; the
normal force and the lift are then 0 here, and :func:`flying_backwards` tells a formulation
to stop with a one-line error, as MODEL.md §11.3 asks.
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P
from .apparent_mass import apparent_mass_at
from .atmosphere import density
from .frames import cross, dot, horizontal, norm, vec
from .inflation import area_fraction
from .loads import drag_constant, dynamic_pressure
from .spatial_apparent_mass import kirchhoff_terms3
from .spatial_wind import relative_velocity3

DEG_PER_RAD = 180.0 / math.pi


@njit(cache=True)
def total_angle_of_attack(u, e):
    """(α_t, κ): the angle between the axis e and the relative velocity u, rad in [0, π], and
    κ = α_t/sin α_t (1 at α_t = 0 and where u = 0; 0 at α_t = π, where the normal direction
    is undefined)."""
    speed = norm(u)
    if speed == 0.0:
        return 0.0, 1.0
    cx, cy, cz = e[1] * u[2] - e[2] * u[1], e[2] * u[0] - e[0] * u[2], e[0] * u[1] - e[1] * u[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz) / speed  # |e × û| = sin α_t
    alpha = math.atan2(s, dot(e, u) / speed)
    if s == 0.0:
        return alpha, 1.0 if alpha == 0.0 else 0.0
    return alpha, alpha / s


@njit(cache=True)
def flying_backwards(u, e) -> bool:
    """α_t = π exactly: the body flies backwards along its axis (MODEL.md §11.3)."""
    speed = norm(u)
    return speed > 0.0 and norm(cross(e, u)) == 0.0 and dot(e, u) < 0.0


@njit(cache=True)
def parachute_aero3(u, e, rho: float, area: float, p):
    """The aerodynamic load on P at its CM: (force, moment), of the relative velocity ``u``,
    the axis ``e`` and the current canopy area ``area``."""
    speed2 = dot(u, u)
    if speed2 == 0.0:
        return vec(0.0, 0.0, 0.0), vec(0.0, 0.0, 0.0)
    qs = dynamic_pressure(rho, speed2) * area
    _, kappa = total_angle_of_attack(u, e)
    speed = math.sqrt(speed2)
    # element by element (two arrays: this runs at every evaluation of a right-hand side)
    ux, uy, uz = u[0] / speed, u[1] / speed, u[2] / speed  # û
    eu = e[0] * ux + e[1] * uy + e[2] * uz
    k = -qs * p[P.CNP_PER_DEG] * DEG_PER_RAD * kappa
    nx, ny, nz = k * (ux - eu * e[0]), k * (uy - eu * e[1]), k * (uz - eu * e[2])  # normal
    t = -qs * p[P.CTP]
    force = vec(t * e[0] + nx, t * e[1] + ny, t * e[2] + nz)
    arm = -p[P.CP_OFFSET]
    moment = vec(
        arm * (e[1] * nz - e[2] * ny), arm * (e[2] * nx - e[0] * nz), arm * (e[0] * ny - e[1] * nx)
    )
    return force, moment


@njit(cache=True)
def projectile_aero3(u, e, rho: float, p):
    """The aerodynamic load on B at its CM: (force, moment)."""
    speed2 = dot(u, u)
    if speed2 == 0.0:
        return vec(0.0, 0.0, 0.0), vec(0.0, 0.0, 0.0)
    qs = dynamic_pressure(rho, speed2) * p[P.SB]
    _, kappa = total_angle_of_attack(u, e)
    speed = math.sqrt(speed2)
    # element by element (two arrays: this runs at every evaluation of a right-hand side)
    ux, uy, uz = u[0] / speed, u[1] / speed, u[2] / speed  # û
    ue = ux * e[0] + uy * e[1] + uz * e[2]
    k = qs * p[P.CLB_PER_RAD] * kappa
    drag = -qs * p[P.CDB]
    force = vec(
        drag * ux + k * (e[0] - ue * ux),
        drag * uy + k * (e[1] - ue * uy),
        drag * uz + k * (e[2] - ue * uz),
    )
    m = qs * p[P.DB] * p[P.CMB_PER_RAD] * kappa
    moment = vec(  # m (û × e)
        m * (uy * e[2] - uz * e[1]), m * (uz * e[0] - ux * e[2]), m * (ux * e[1] - uy * e[0])
    )
    return force, moment


@njit(cache=True)
def apparent_mass_weight3(e, a11: float, a22: float, p) -> float:
    """The y component of the paper's apparent-mass weight, −g (a11 (e·ŷ) + a22 (e·d̂)), N, with
    d̂ = h(azimuth) the line of fire (0 unless the scenario asks).  It is the paper's term in
    the firing plane and not invariant under a rotation about ŷ relative to that plane."""
    if p[P.AM_WEIGHT] == 0.0:
        return 0.0
    return -p[P.G] * (a11 * e[1] + a22 * dot(e, horizontal(p[P.AZIMUTH])))


@njit(cache=True)
def parachute_loads3(t: float, r, v, e, p):
    """Every external load on P but its weight, at its CM: (force, moment).

    The aerodynamic load on the current area with the air-relative velocity, and the
    apparent-mass weight.  ``r``, ``v``: P's CM position and velocity; ``e`` its axis.
    """
    return parachute_loads3_from(t, relative_velocity3(v, r, t, p), e, density(r[1], p), p)


@njit(cache=True)
def parachute_loads3_from(t: float, u, e, rho: float, p):
    """:func:`parachute_loads3` of the air-relative velocity ``u`` and the density ``rho``
    at P's CM, for a formulation that has them already: (force, moment)."""
    force, moment = parachute_aero3(u, e, rho, area_fraction(t, p)[0] * p[P.SP], p)
    if p[P.AM_WEIGHT] != 0.0:  # (the apparent mass only where the term is asked for)
        a11, a22, _, _, _, _ = apparent_mass_at(t, rho, p)
        force[1] += apparent_mass_weight3(e, a11, a22, p)
    return force, moment


@njit(cache=True)
def parachute_forces3(t: float, r, v, e, omega, p):
    """P's loads without weight and its apparent mass, for a maximal-coordinate formulation:
    (M_a, I_a, force, moment), the loads of :func:`parachute_loads3` plus the Kirchhoff terms
    of :func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3`."""
    force, moment = parachute_loads3(t, r, v, e, p)
    m_a, i_a, k_force, k_moment = kirchhoff_terms3(t, r, v, e, omega, p)
    return m_a, i_a, force + k_force, moment + k_moment


@njit(cache=True)
def projectile_loads3(t: float, r, v, e, p):
    """Every external load on B but its weight, at its CM: (force, moment)."""
    return projectile_aero3(relative_velocity3(v, r, t, p), e, density(r[1], p), p)


@njit(cache=True)
def point_mass_acceleration3(t: float, r, v, mass: float, cd_area: float, p):
    """(a, power) of a point mass under ½ρ|u|² CdA drag along −û and its weight, in three
    dimensions: the ballistic phase (m0, CD0·S0) and the spatial point-mass descent."""
    u = relative_velocity3(v, r, t, p)
    k = drag_constant(density(r[1], p), cd_area) * norm(u)
    force = -k * u
    a = force / mass
    a[1] -= p[P.G]
    return a, dot(force, v)
