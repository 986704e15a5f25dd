"""The energy balance of the two-body system (MODEL.md §10: the Jacobi function).

h = q̇·∂T/∂q̇ − T + V with T the bodies' and the entrained air's kinetic energy and V the
weight's and the elastic riser's potential energy.  Along a solution

    dh/dt = P_nc − ∂T/∂t + (ρ̇/ρ)·h_a,

P_nc the power of the non-conservative loads (aerodynamics, the apparent-mass weight, the
riser's damping), ∂T/∂t the explicit time dependence (inflation, gusts) and the last term the
frozen-density assumption's.  In still air without inflation h = T + V.  Backends with a
compiled right-hand side integrate :func:`power` as a state; the others' samples are
integrated by :mod:`crosscheck.invariants` with the same function.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

from . import params as P
from .apparent_mass import apparent_energy
from .riser import dissipated_power, strain_energy


@njit(cache=True)
def jacobi(t, xp, yp, vxp, vyp, phip, dphip, xb, yb, vxb, vyb, phib, dphib, d, p) -> float:
    """h, J: the bodies' kinetic energy, the apparent mass's h_a, gravity and riser strain.

    P's CM (xp, yp), velocity, clockwise angle and rate; the same for B; d the riser length.
    """
    h_a, _, _ = apparent_energy(t, yp, vxp, vyp, phip, dphip, p)
    kinetic = 0.5 * (
        p[P.MP] * (vxp * vxp + vyp * vyp)
        + p[P.JP] * dphip * dphip
        + p[P.MB] * (vxb * vxb + vyb * vyb)
        + p[P.JB] * dphib * dphib
    )
    potential = p[P.G] * (p[P.MP] * yp + p[P.MB] * yb) + strain_energy(d, p)
    return kinetic + h_a + potential


#: What the energy balance's rate takes besides the parameters, named: P's and B's velocity,
#: angular rate (clockwise) and external loads without weight (moments counter-clockwise);
#: the riser's tension, length and rate; the apparent mass's ∂T/∂t and frozen-density rate
#: (as :func:`~crosscheck.physics.loads.parachute_dynamics` gives them).  A named tuple of
#: floats: numba passes it as one homogeneous tuple and the fields are read by name.
PowerTerms = namedtuple(
    "PowerTerms",
    [
        "vxp",
        "vyp",
        "dphip",
        "fpx",
        "fpy",
        "mzp",
        "vxb",
        "vyb",
        "dphib",
        "fbx",
        "fby",
        "mzb",
        "tension",
        "d",
        "d_dot",
        "dT_dt",
        "frozen",
    ],
)


@njit(cache=True)
def power_from(terms, p) -> float:
    """dh/dt, W, from a :data:`PowerTerms`; see :func:`power`."""
    x = terms
    loads = (
        x.fpx * x.vxp
        + x.fpy * x.vyp
        - x.mzp * x.dphip
        + x.fbx * x.vxb
        + x.fby * x.vyb
        - x.mzb * x.dphib
    )
    return loads + dissipated_power(x.tension, x.d, x.d_dot, p) - x.dT_dt + x.frozen


@njit(cache=True)
def power(
    t,
    yp,
    vxp,
    vyp,
    phip,
    dphip,
    fpx,
    fpy,
    mzp,
    vxb,
    vyb,
    dphib,
    fbx,
    fby,
    mzb,
    tension,
    d,
    d_dot,
    p,
) -> float:
    """dh/dt, W: P_nc − ∂T/∂t + (ρ̇/ρ)·h_a.

    (fpx, fpy, mzp) and (fbx, fby, mzb) are the external loads on P and B without weight
    (:func:`~crosscheck.physics.loads.parachute_loads`, ``projectile_loads``); moments are
    counter-clockwise, the angles clockwise (ϑ̇ = −φ̇).  ``tension``, ``d`` and ``d_dot`` give
    the elastic riser's damping power (0 for the rigid riser).
    """
    _, dT_dt, frozen = apparent_energy(t, yp, vxp, vyp, phip, dphip, p)
    return power_from(
        PowerTerms(
            vxp=vxp,
            vyp=vyp,
            dphip=dphip,
            fpx=fpx,
            fpy=fpy,
            mzp=mzp,
            vxb=vxb,
            vyb=vyb,
            dphib=dphib,
            fbx=fbx,
            fby=fby,
            mzb=mzb,
            tension=tension,
            d=d,
            d_dot=d_dot,
            dT_dt=dT_dt,
            frozen=frozen,
        ),
        p,
    )
