"""Apparent (added) mass of the parachute and its Kirchhoff terms (MODEL.md §2, §10.1, §10.3).

The one home of the apparent-mass physics: every formulation with the parachute's CM among
its coordinates (Lagrange's q = (xp, yp, φp, …), the maximal-coordinate bodies of Newton–
Euler, Exudyn, pymunk and MuJoCo) adds :func:`kirchhoff_terms` to the parachute, and the
energy balance takes :func:`apparent_energy`.  Only ``symbolic`` derives the same terms
itself, from T, as the independent check.

- Full canopy (eqs. 6–9): dp = √(4Sp/π), Vf = π dp³/12, If = ρ Vf dp²/16,
  a11 = k11 ρ Vf, a22 = k22 ρ Vf, a66 = k66 If.
- Inflation: the same formulas on the current area S = s·Sp, so a11, a22 ∝ s^(3/2) and
  a66 ∝ s^(5/2); ȧ = (da/ds)(ds/dt).
- ρ is the density at P's CM, evaluated at its altitude but frozen in the equations of
  motion (the dρ/dy and dρ/dt terms are neglected, as in the paper).
- The entrained air's kinetic energy is that of the relative flow,
  T_a = ½ uᵀ M_a u + ½ a66 φ̇p², u = v_p − w(y_p, t), M_a = a11 e eᵀ + a22 n nᵀ.
"""

from __future__ import annotations

import math

from numba import njit

from . import params as P
from .atmosphere import density, density_gradient
from .inflation import area_fraction, canopy_diameter
from .wind import wind


@njit(cache=True)
def parachute_diameter(p) -> float:
    """Reference diameter of the full canopy, dp = √(4 Sp / π), m."""
    return canopy_diameter(p[P.SP])


@njit(cache=True)
def apparent_mass(rho: float, p):
    """(a11, a22, a66) of the full canopy: along the axis, normal to it (kg), rotation (kg m²).

    Vf = π dp³/12 (eq. 8), If = ρ Vf dp²/16 (eq. 9), aii = kii ρ Vf (eq. 6), a66 = k66 If (eq. 7).
    """
    dp = parachute_diameter(p)
    vf = math.pi * dp**3 / 12.0
    i_f = rho * vf * dp * dp / 16.0
    return p[P.K11] * rho * vf, p[P.K22] * rho * vf, p[P.K66] * i_f


@njit(cache=True)
def scaled_apparent_mass(a11: float, a22: float, a66: float, t: float, p):
    """(a11, a22, a66, ȧ11, ȧ22, ȧ66) of the current area from the full canopy's values.

    a11, a22 ∝ s^1.5 and a66 ∝ s^2.5; the rates come from the inflation alone.
    """
    if p[P.INFLATION] == 0.0:
        return a11, a22, a66, 0.0, 0.0, 0.0
    s, ds = area_fraction(t, p)
    r = math.sqrt(s)
    s15, s25 = s * r, s * s * r
    return (
        a11 * s15,
        a22 * s15,
        a66 * s25,
        1.5 * a11 * r * ds,
        1.5 * a22 * r * ds,
        2.5 * a66 * s15 * ds,
    )


@njit(cache=True)
def current_apparent_mass(t: float, y: float, p):
    """(a11, a22, a66, ȧ11, ȧ22, ȧ66) at time t with P's CM at altitude y.

    The current area's apparent mass (∝ s^1.5, s^1.5, s^2.5) at the density there, and its
    rate from the inflation alone (the density's rate is neglected).
    """
    return apparent_mass_at(t, density(y, p), p)


@njit(cache=True)
def apparent_mass_at(t: float, rho: float, p):
    """(a11, a22, a66, ȧ11, ȧ22, ȧ66) at time t and the density ``rho`` at P's CM: the
    current area's apparent mass of :func:`current_apparent_mass`, for a formulation that
    has the density already."""
    a11, a22, a66 = apparent_mass(rho, p)
    return scaled_apparent_mass(a11, a22, a66, t, p)


@njit(cache=True)
def inertial_matrix(phi: float, a11: float, a22: float):
    """(m_xx, m_xy, m_yy): M_a = a11 e eᵀ + a22 n nᵀ in the inertial frame, kg.

    e = (cos φ, −sin φ), n = (sin φ, cos φ), φ clockwise (eq. A, columns 1–2).
    """
    c, s = math.cos(phi), math.sin(phi)
    return a11 * c * c + a22 * s * s, (a22 - a11) * c * s, a11 * s * s + a22 * c * c


@njit(cache=True)
def kirchhoff_from(c, s, vy, ux, uy, dphi, a11, a22, d11, d22, d66, dwx_dy, dwx_dt, dwy_dt):
    """The Kirchhoff terms from their ingredients: (m_xx, m_xy, m_yy, fx, fy, mz).

    c, s = cos φp, sin φp; ẏp = ``vy``; u = (ux, uy) = v_p − w; the apparent mass and its
    inflation rates; the wind's gradients.  See :func:`kirchhoff_terms`.
    """
    mxx, mxy, myy = a11 * c * c + a22 * s * s, (a22 - a11) * c * s, a11 * s * s + a22 * c * c
    ue = ux * c - uy * s  # u·e
    un = ux * s + uy * c  # u·n
    dam = a22 - a11
    # −φ̇ (dM_a/dφ) u − (∂M_a/∂t) u, with (e nᵀ + n eᵀ) u = e (u·n) + n (u·e)
    ke = dphi * dam * un + d11 * ue  # along e
    kn = dphi * dam * ue + d22 * un  # along n
    fx = -(ke * c + kn * s)
    fy = -(-ke * s + kn * c)
    if dwx_dy != 0.0 or dwx_dt != 0.0 or dwy_dt != 0.0:
        # + M_a (∂w/∂y ẏ + ∂w/∂t) − (uᵀ M_a ∂w/∂y) ŷ
        ax, ay = dwx_dy * vy + dwx_dt, dwy_dt
        fx += mxx * ax + mxy * ay
        fy += mxy * ax + myy * ay
        fy -= (mxx * ux + mxy * uy) * dwx_dy
    mz = -dam * ue * un + d66 * dphi
    return mxx, mxy, myy, fx, fy, mz


@njit(cache=True)
def kirchhoff_terms(t: float, y: float, vx: float, vy: float, phi: float, dphi: float, p):
    """The apparent mass of the parachute as a formulation with P's CM coordinates needs it.

    Returns (m_xx, m_xy, m_yy, a66, fx, fy, mz):

    - M_a in the inertial frame (kg) and a66 (kg m²), to add to P's mass matrix;
    - the force (fx, fy), N, to add to P's translational equation, in Kirchhoff's form
      (mp I + M_a) v̇p = F − Ṁ_a u + M_a (∂w/∂y ẏp + ∂w/∂t) − (uᵀ M_a ∂w/∂y) ŷ, with
      Ṁ_a = φ̇p dM_a/dφ + ∂M_a/∂t and dM_a/dφ = (a22 − a11)(e nᵀ + n eᵀ);
    - the moment mz (N m, counter-clockwise) on P: the Munk moment of the relative flow and
      the inflation's −ȧ66 φ̇p in the φp equation, (a11 − a22)(u·e)(u·n) + ȧ66 φ̇p.

    (vx, vy) is P's CM velocity, φ its clockwise angle and φ̇ its rate; u = v − w(y, t).
    """
    a11, a22, a66, d11, d22, d66 = current_apparent_mass(t, y, p)
    wx, wy, dwx_dy, dwx_dt, dwy_dt = wind(y, t, p)
    mxx, mxy, myy, fx, fy, mz = kirchhoff_from(
        math.cos(phi),
        math.sin(phi),
        vy,
        vx - wx,
        vy - wy,
        dphi,
        a11,
        a22,
        d11,
        d22,
        d66,
        dwx_dy,
        dwx_dt,
        dwy_dt,
    )
    return mxx, mxy, myy, a66, fx, fy, mz


@njit(cache=True)
def energy_from(c, s, vx, vy, wx, wy, dphi, a11, a22, a66, d11, d22, d66, dwx_dt, dwy_dt, rate):
    """The apparent mass's energy terms from their ingredients: (h_a, dT_dt, frozen).

    ``rate`` is ρ̇/ρ = ρ'(y)·ẏ/ρ.  See :func:`apparent_energy`.
    """
    ve, vn = vx * c - vy * s, vx * s + vy * c
    we, wn = wx * c - wy * s, wx * s + wy * c
    ue, un = ve - we, vn - wn
    h_a = 0.5 * (a11 * (ve * ve - we * we) + a22 * (vn * vn - wn * wn) + a66 * dphi * dphi)
    ge, gn = dwx_dt * c - dwy_dt * s, dwx_dt * s + dwy_dt * c  # ∂w/∂t on (e, n)
    dT_dt = (
        0.5 * (d11 * ue * ue + d22 * un * un)
        + 0.5 * d66 * dphi * dphi
        - (a11 * ue * ge + a22 * un * gn)
    )
    return h_a, dT_dt, rate * h_a


@njit(cache=True)
def apparent_energy(t: float, y: float, vx: float, vy: float, phi: float, dphi: float, p):
    """The apparent mass's part of the energy balance, at P's CM state.

    Returns (h_a, dT_dt, frozen), J, W, W:

    - h_a = ½ vᵀ M_a v − ½ wᵀ M_a w + ½ a66 φ̇²: its part of the Jacobi function
      h = q̇·∂T/∂q̇ − T + V (T_a is not quadratic in q̇ with wind; h_a = T_a in still air);
    - dT_dt = ∂T_a/∂t at fixed (q, q̇): the inflation's ½ uᵀ (∂M_a/∂t) u + ½ ȧ66 φ̇² and the
      gust's −uᵀ M_a ∂w/∂t;
    - frozen = (ρ̇/ρ)·h_a with ρ̇ = ρ'(y)·ẏ: the rate at which the frozen-density equations
      change h, dh/dt = P_nc − ∂T/∂t + frozen.
    """
    rho = density(y, p)
    a11, a22, a66 = apparent_mass(rho, p)
    a11, a22, a66, d11, d22, d66 = scaled_apparent_mass(a11, a22, a66, t, p)
    wx, wy, _, dwx_dt, dwy_dt = wind(y, t, p)
    rate = density_gradient(y, p) * vy / rho if rho > 0.0 else 0.0
    return energy_from(
        math.cos(phi),
        math.sin(phi),
        vx,
        vy,
        wx,
        wy,
        dphi,
        a11,
        a22,
        a66,
        d11,
        d22,
        d66,
        dwx_dt,
        dwy_dt,
        rate,
    )
