"""Analytic answers for the verification cases in ``models/verification/``.

- Vertical descent in a constant atmosphere, the chain straight and vertical: the system moves
  as one body of inertia M' = mp + mb + a11 (the apparent mass along the axis) under the
  weight (mp + mb) g and the summed drag k s², k = ½ρ(CTp Sp + CDb Sb), s the downward speed.
  With vs = √(M g / k) and τ = M' / (k vs): s(t) = vs coth(t/τ + acoth(s0/vs)) for s0 > vs,
  s = vs for s0 = vs.  The riser tension follows from B: T = mb g − ½ρ s² CDb Sb − mb ṡ.
- Free fall without aerodynamic loads: every point follows the same parabola and the total
  energy is conserved.
- Free fall without aerodynamic loads but with the apparent mass: the parachute's inertia
  exceeds its weight's mass, it lags and swings, and the apparent-mass terms (the Munk
  moment and −φ̇ M_a' v) do work on the motion.  They derive from the kinetic energy, so the
  total energy and the horizontal momentum :func:`momentum_x` are conserved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .physics import params as P
from .physics.apparent_mass import apparent_mass
from .physics.deployment import deployment_state


@dataclass(frozen=True)
class VerticalDescent:
    """The analytic vertical descent of a scenario (see the module docstring)."""

    t0: float
    y0: float
    s0: float  # initial downward speed, m/s
    terminal_speed: float
    tau: float  # s
    mb: float
    g: float
    kb: float  # ½ρ CDb Sb

    def speed(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float) - self.t0
        vs = self.terminal_speed
        if math.isclose(self.s0, vs, rel_tol=1e-14):
            return np.full_like(t, vs)
        u = t / self.tau + math.atanh(vs / self.s0)  # acoth(x) = atanh(1/x)
        return vs / np.tanh(u)

    def altitude(self, t: np.ndarray) -> np.ndarray:
        """B's CM altitude."""
        t = np.asarray(t, dtype=float) - self.t0
        vs = self.terminal_speed
        if math.isclose(self.s0, vs, rel_tol=1e-14):
            return self.y0 - vs * t
        u0 = math.atanh(vs / self.s0)
        u = t / self.tau + u0
        # ∫ vs coth(u) dt = vs τ ln(sinh u / sinh u0)
        return self.y0 - vs * self.tau * (np.log(np.sinh(u)) - math.log(math.sinh(u0)))

    def deceleration(self, t: np.ndarray) -> np.ndarray:
        """ṡ, the rate of change of the downward speed (negative while decelerating)."""
        s = self.speed(t)
        return -(s * s - self.terminal_speed**2) / (self.tau * self.terminal_speed)

    def tension(self, t: np.ndarray) -> np.ndarray:
        s = self.speed(t)
        return self.mb * self.g - self.kb * s * s - self.mb * self.deceleration(t)


def vertical_descent(scenario, with_apparent_mass: bool = True) -> VerticalDescent:
    """The analytic solution for a vertical, constant-density scenario.

    ``with_apparent_mass=False`` gives the answer for a backend that has none.
    """
    if scenario.environment.atmosphere != "constant":
        raise ValueError("the analytic vertical descent needs a constant atmosphere")
    if scenario.parachute.apparent_mass_weight:
        raise ValueError("the analytic vertical descent assumes apparent_mass_weight = false")
    start = deployment_state(scenario)
    if abs(start.vx) > 0.0 or start.vy >= 0.0:
        raise ValueError("the analytic vertical descent needs a vertical, downward start")
    p = P.pack(scenario)
    rho = p[P.DENSITY]
    a11 = apparent_mass(rho, p)[0] if with_apparent_mass else 0.0
    m = p[P.MP] + p[P.MB]
    k = 0.5 * rho * (p[P.CTP] * p[P.SP] + p[P.CDB] * p[P.SB])
    vs = math.sqrt(m * p[P.G] / k)
    return VerticalDescent(
        t0=start.time,
        y0=start.y_b,
        s0=-start.vy,
        terminal_speed=vs,
        tau=(m + a11) / (k * vs),
        mb=p[P.MB],
        g=p[P.G],
        kb=0.5 * rho * p[P.CDB] * p[P.SB],
    )


def free_fall(scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B's CM (x, y) on the vacuum parabola from the deployment state."""
    start = deployment_state(scenario)
    tt = np.asarray(t, dtype=float) - start.time
    g = scenario.environment.g
    return start.x_b + start.vx * tt, start.y_b + start.vy * tt - 0.5 * g * tt * tt


def momentum_x(columns, p: np.ndarray) -> np.ndarray:
    """Horizontal momentum of the system including the apparent mass's, kg m/s.

    p_x = mp v_px + (M_a v_p)_x + mb v_bx with M_a v = a11 (v·e) e + a22 (v·n) n, e_x = cos φp,
    n_x = sin φp; constant without horizontal forces (constant density).
    """
    a11, a22, _ = apparent_mass(p[P.DENSITY] if p[P.ATMOSPHERE] else np.nan, p)
    c, s = np.cos(columns["phi_p"]), np.sin(columns["phi_p"])
    vx, vy = columns["dx_p"], columns["dy_p"]
    ve, vn = vx * c - vy * s, vx * s + vy * c
    return p[P.MP] * vx + a11 * ve * c + a22 * vn * s + p[P.MB] * columns["vx_b"]
