"""Invariants computed from a trajectory's samples, the same way for every backend.

Energy balance: E = kinetic energy (including the apparent mass's) + potential energy, and
W = work of the non-conservative loads (aerodynamics, apparent-mass weight) plus the work of
the frozen-density assumption (∂T/∂a · ȧ: the equations treat a11, a22, a66 as constants
while the density changes with altitude).  The residual E(t) − E(t_d) − W(t) is zero for the
exact solution of the model; what remains is integration and sampling error, or the effect
of an approximation (pymunk's apparent mass).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_simpson, cumulative_trapezoid

from .physics import params as P
from .physics.apparent_mass import apparent_mass
from .physics.atmosphere import density, density_gradient
from .physics.loads import apparent_mass_weight, parachute_aero, projectile_aero


def energy_balance(columns: dict[str, np.ndarray], p: np.ndarray) -> dict[str, np.ndarray]:
    """Energy E, work W and residual E − E0 − W (J) at every sample.

    ``columns`` holds the MODEL.md §7 channels of a backend with attitude.
    """
    t = columns["t"]
    vxp, vyp, phip, dphip = columns["dx_p"], columns["dy_p"], columns["phi_p"], columns["dphi_p"]
    vxb, vyb, phib, dphib = columns["vx_b"], columns["vy_b"], columns["phi_b"], columns["dphi_b"]
    yp, yb = columns["y_p"], columns["y_b"]
    n = len(t)
    kinetic, power = np.empty(n), np.empty(n)
    for i in range(n):
        rho_p = density(yp[i], p)
        a11, a22, a66 = apparent_mass(rho_p, p)
        c, s = np.cos(phip[i]), np.sin(phip[i])
        ve = vxp[i] * c - vyp[i] * s
        vn = vxp[i] * s + vyp[i] * c
        kinetic[i] = 0.5 * (
            p[P.MP] * (vxp[i] ** 2 + vyp[i] ** 2)
            + a11 * ve**2
            + a22 * vn**2
            + (p[P.JP] + a66) * dphip[i] ** 2
            + p[P.MB] * (vxb[i] ** 2 + vyb[i] ** 2)
            + p[P.JB] * dphib[i] ** 2
        )
        fx, fy, mp = parachute_aero(vxp[i], vyp[i], phip[i], rho_p, p)
        fy += apparent_mass_weight(phip[i], a11, a22, p)
        gx, gy, mb = projectile_aero(vxb[i], vyb[i], phib[i], density(yb[i], p), p)
        # moments are counter-clockwise, the angles clockwise: ϑ̇ = −φ̇
        power[i] = (
            fx * vxp[i] + fy * vyp[i] - mp * dphip[i] + gx * vxb[i] + gy * vyb[i] - mb * dphib[i]
        )
        if rho_p > 0.0:
            rate = density_gradient(yp[i], p) * vyp[i] / rho_p  # ȧ/a, all three ∝ ρ
            power[i] += 0.5 * rate * (a11 * ve**2 + a22 * vn**2 + a66 * dphip[i] ** 2)
    potential = p[P.G] * (p[P.MP] * yp + p[P.MB] * yb)
    energy = kinetic + potential
    work = _cumulative(power, t)
    return {"energy": energy, "work": work, "energy_residual": energy - energy[0] - work}


def _cumulative(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """∫ y dt from t[0]; Simpson on the uniform part, trapezoid for the short last interval."""
    out = np.zeros_like(y)
    if len(t) < 2:
        return out
    uniform = len(t) - 1 if len(t) > 3 and not np.isclose(t[-1] - t[-2], t[1] - t[0]) else len(t)
    if uniform >= 3:
        out[1:uniform] = cumulative_simpson(y[:uniform], x=t[:uniform])
    else:
        out[1:uniform] = cumulative_trapezoid(y[:uniform], x=t[:uniform])
    if uniform < len(t):
        out[-1] = out[-2] + 0.5 * (y[-1] + y[-2]) * (t[-1] - t[-2])
    return out


def relative_energy_residual(columns: dict[str, np.ndarray]) -> float:
    """max |residual| / max(|E0|, max |W|): the energy balance as one number."""
    ref = max(abs(columns["energy"][0]), float(np.max(np.abs(columns["work"]))), 1e-300)
    return float(np.max(np.abs(columns["energy_residual"])) / ref)
