"""The energy balance of the spatial model (MODEL.md §11.7): the Jacobi function in three
dimensions and its rate.

h = Σ_bodies (v·∂T/∂v + ω·∂T/∂ω) − T + V = Σ (½ m |v|² + ½ ωᵀ I ω) + h_a + V, with
I = I_ax e eᵀ + J (I − e eᵀ) each body's inertia in world axes, h_a the entrained air's part
(:func:`~crosscheck.physics.spatial_apparent_mass.apparent_energy3`) and V the weight's and
the elastic riser's potential energy.  Along a solution dh/dt = P_nc − ∂T/∂t + (ρ̇/ρ)·h_a,
P_nc the power of the external loads (without weight and without the Kirchhoff terms, which
are part of T) and of the riser's damping.  In the plane these are
:func:`~crosscheck.physics.energy.jacobi` and :func:`~crosscheck.physics.energy.power`.
"""

from __future__ import annotations

from numba import njit

from . import params as P
from .frames import dot
from .riser import dissipated_power, strain_energy
from .spatial_apparent_mass import apparent_energy3


@njit(cache=True)
def rotational_energy(omega, e, axial: float, transverse: float) -> float:
    """½ ωᵀ I ω of an axisymmetric body, I = I_ax e eᵀ + J (I − e eᵀ), J."""
    oe = dot(omega, e)
    return 0.5 * (axial * oe * oe + transverse * (dot(omega, omega) - oe * oe))


@njit(cache=True)
def jacobi3(t, r_p, v_p, e_p, omega_p, r_b, v_b, e_b, omega_b, d, p) -> float:
    """h, J: the bodies' kinetic energy, the apparent mass's h_a, gravity and riser strain."""
    h_a, _, _ = apparent_energy3(t, r_p, v_p, e_p, omega_p, p)
    kinetic = (
        0.5 * (p[P.MP] * dot(v_p, v_p) + p[P.MB] * dot(v_b, v_b))
        + rotational_energy(omega_p, e_p, p[P.IAX_P], p[P.JP])
        + rotational_energy(omega_b, e_b, p[P.IAX_B], p[P.JB])
    )
    potential = p[P.G] * (p[P.MP] * r_p[1] + p[P.MB] * r_b[1]) + strain_energy(d, p)
    return kinetic + h_a + potential


@njit(cache=True)
def power3(
    t, r_p, v_p, e_p, omega_p, f_p, m_p, v_b, omega_b, f_b, m_b, tension, d, d_dot, p
) -> float:
    """dh/dt, W: P_nc − ∂T/∂t + (ρ̇/ρ)·h_a.

    (f_p, m_p) and (f_b, m_b) are the external loads on P and B without weight
    (:func:`~crosscheck.physics.spatial_loads.parachute_loads3`, ``projectile_loads3``),
    moments about each CM in world axes; ``tension``, ``d`` and ``d_dot`` give the elastic
    riser's damping power (0 for the rigid riser).
    """
    _, dT_dt, frozen = apparent_energy3(t, r_p, v_p, e_p, omega_p, p)
    return power3_from(
        v_p, omega_p, f_p, m_p, v_b, omega_b, f_b, m_b, tension, d, d_dot, dT_dt, frozen, p
    )


@njit(cache=True)
def power3_from(
    v_p, omega_p, f_p, m_p, v_b, omega_b, f_b, m_b, tension, d, d_dot, dT_dt, frozen, p
) -> float:
    """:func:`power3` of the apparent mass's ∂T_a/∂t ``dT_dt`` and ``frozen`` term
    (:func:`~crosscheck.physics.spatial_apparent_mass.apparent_energy3_from`), for a
    formulation that has them already."""
    loads = dot(f_p, v_p) + dot(m_p, omega_p) + dot(f_b, v_b) + dot(m_b, omega_b)
    return loads + dissipated_power(tension, d, d_dot, p) - dT_dt + frozen
