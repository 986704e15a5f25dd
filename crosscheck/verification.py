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
from .physics.atmosphere import constant_density
from .physics.deployment import deployment_state
from .physics.loads import drag_constant, parachute_drag_area, projectile_drag_area, terminal_speed
from .physics.riser import AxialMode, reduced_mass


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
    rho = constant_density(p)
    a11 = apparent_mass(rho, p)[0] if with_apparent_mass else 0.0
    m = p[P.MP] + p[P.MB]
    cd_area = parachute_drag_area(p) + projectile_drag_area(p)
    k = drag_constant(rho, cd_area)
    vs = terminal_speed(m, p[P.G], rho, cd_area)
    return VerticalDescent(
        t0=start.time,
        y0=start.y_b,
        s0=-start.vy,
        terminal_speed=vs,
        tau=(m + a11) / (k * vs),
        mb=p[P.MB],
        g=p[P.G],
        kb=drag_constant(rho, projectile_drag_area(p)),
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
    a11, a22, _ = apparent_mass(constant_density(p), p)
    c, s = np.cos(columns["phi_p"]), np.sin(columns["phi_p"])
    vx, vy = columns["dx_p"], columns["dy_p"]
    ve, vn = vx * c - vy * s, vx * s + vy * c
    return p[P.MP] * vx + a11 * ve * c + a22 * vn * s + p[P.MB] * columns["vx_b"]


# ----------------------------------------------------------------------------- MODEL.md §10
@dataclass(frozen=True)
class Opening:
    """The analytic opening of MODEL.md §10.1: constant density, no gravity, no projectile
    drag, a rigid riser, the velocity along the axis.

    The system's momentum P = (mp + mb + a11(τ))·v obeys dP/dτ = −½ρ·CTp·Sp·s(τ)·v², so
    1/P(τ) = 1/P(0) + ∫₀^τ ½ρ·CTp·Sp·s/(mp + mb + a11)² dτ' (a quadrature; closed form when
    a11 = 0), and the tension is mb·|dv/dτ| (B feels nothing else).
    """

    t0: float
    v0: float
    mass: float  # mp + mb, kg
    mb: float
    k: float  # ½ρ·CTp·Sp, kg/m
    a11_full: float  # the full canopy's a11, kg (0: the closed form)
    s0: float
    j: float
    fill_time: float

    def area(self, tau: np.ndarray) -> np.ndarray:
        x = np.clip(np.asarray(tau, dtype=float) / self.fill_time, 0.0, 1.0)
        return np.where(np.asarray(tau) >= self.fill_time, 1.0, self.s0 + (1 - self.s0) * x**self.j)

    def _inertia(self, tau):
        return self.mass + self.a11_full * self.area(tau) ** 1.5

    def _integrand(self, tau: float) -> float:
        """½ρ·CTp·Sp·s/(mp + mb + a11)² at one τ."""
        return self.k * float(self.area(tau)) / float(self._inertia(tau)) ** 2

    def _inverse_momenta(self, tau: np.ndarray) -> np.ndarray:
        """1/P(τ) at every τ ≥ 0: the quadrature over the filling, piece by piece between the
        sorted times (each piece to 1e-13), and exact after it, where the integrand is the
        full canopy's constant."""
        from scipy.integrate import quad

        tau = np.asarray(tau, dtype=float)
        ft = self.fill_time
        knots = np.unique(np.concatenate(([0.0], np.clip(tau, 0.0, ft))))
        pieces = [
            quad(self._integrand, a, b, epsabs=0, epsrel=1e-13, limit=200)[0]
            for a, b in zip(knots[:-1], knots[1:], strict=True)
        ]
        cumulative = np.concatenate(([0.0], np.cumsum(pieces)))
        integral = cumulative[np.searchsorted(knots, np.clip(tau, 0.0, ft))]
        integral = integral + np.maximum(tau - ft, 0.0) * self._integrand(ft)
        return 1.0 / float(self._inertia(0.0) * self.v0) + integral

    def speed(self, t: np.ndarray) -> np.ndarray:
        """v(t), m/s."""
        tau = np.asarray(t, dtype=float) - self.t0
        if self.a11_full == 0.0:
            x = np.clip(tau / self.fill_time, 0.0, 1.0)
            filling = self.s0 * x + (1 - self.s0) * x ** (self.j + 1) / (self.j + 1)
            integral = np.where(
                tau < self.fill_time,
                self.fill_time * filling,
                self.fill_time * (self.s0 + (1 - self.s0) / (self.j + 1)) + (tau - self.fill_time),
            )
            return 1.0 / (1.0 / self.v0 + self.k * integral / self.mass)
        tau = np.atleast_1d(tau)
        return 1.0 / (self._inverse_momenta(tau) * self._inertia(tau))

    def tension(self, t: np.ndarray) -> np.ndarray:
        """T(t) = −mb·dv/dt, N: dv/dt from dP/dt = −k s v² and the inertia's rate."""
        tau = np.asarray(t, dtype=float) - self.t0
        v = self.speed(t)
        s = self.area(tau)
        m = self._inertia(tau)
        x = np.clip(tau / self.fill_time, 0.0, 1.0)
        ds = np.where(
            tau < self.fill_time, (1 - self.s0) * self.j * x ** (self.j - 1) / self.fill_time, 0.0
        )
        dm = self.a11_full * 1.5 * np.sqrt(s) * ds
        dv = (-self.k * s * v * v - dm * v) / m
        return -self.mb * dv


def opening(scenario) -> Opening:
    """The analytic opening of a verification scenario (see :class:`Opening`)."""
    if scenario.environment.atmosphere != "constant" or scenario.environment.g != 0.0:
        raise ValueError("the analytic opening needs a constant atmosphere and no gravity")
    if scenario.inflation is None or scenario.inflation.fill_time is None:
        raise ValueError("the analytic opening needs an [inflation] table with a fill_time")
    start = deployment_state(scenario)
    p = P.pack(scenario)
    rho = constant_density(p)
    inf = scenario.inflation
    return Opening(
        t0=start.time,
        v0=math.hypot(start.vx, start.vy),
        mass=p[P.MP] + p[P.MB],
        mb=p[P.MB],
        k=drag_constant(rho, parachute_drag_area(p)),
        a11_full=apparent_mass(rho, p)[0],
        s0=inf.initial_area_fraction,
        j=inf.area_exponent,
        fill_time=inf.fill_time,
    )


@dataclass(frozen=True)
class Snatch:
    """The undamped snatch of MODEL.md §10.2: T(τ) = Δv·√(k·μ)·sin(ωτ) for 0 ≤ τ ≤ π/ω, then
    a slack riser; μ = mp·mb/(mp + mb), ω = √(k/μ)."""

    t0: float
    dv: float
    k: float
    mu: float

    @property
    def mode(self) -> AxialMode:
        return AxialMode(self.k, 0.0, self.mu, self.dv)

    @property
    def omega(self) -> float:
        return self.mode.omega

    @property
    def peak(self) -> float:
        return self.mode.snatch_peak

    @property
    def half_period(self) -> float:
        return self.mode.half_period

    def tension(self, t: np.ndarray) -> np.ndarray:
        tau = np.asarray(t, dtype=float) - self.t0
        return np.where(
            (tau >= 0) & (tau <= self.half_period),
            self.peak * np.sin(self.omega * np.clip(tau, 0, None)),
            0.0,
        )


def snatch(scenario) -> Snatch:
    """The analytic snatch of a verification scenario (see :class:`Snatch`)."""
    r = scenario.riser
    if not r.elastic or r.damping != 0.0:
        raise ValueError("the analytic snatch needs an undamped elastic riser")
    start = deployment_state(scenario)
    mu = float(reduced_mass(P.pack(scenario)))
    return Snatch(t0=start.time, dv=r.snatch_speed, k=r.stiffness, mu=mu)


def galilean_counterpart(scenario):
    """The still-air scenario whose motion relative to the air is ``scenario``'s: no wind,
    and the deployment velocity minus the constant wind w0 (MODEL.md §10.3).

    Returns (still-air scenario, w0).  The wind run's positions are the still run's plus
    w0·(t − t_d); its tension is the same.
    """
    w = scenario.wind
    if w is None or w.profile != "constant" or w.gust is not None or scenario.deployment is None:
        raise ValueError("the Galilean check needs a constant wind, no gust and a [deployment]")
    data = scenario.to_dict()
    data.pop("wind")
    data["deployment"]["vx"] -= w.speed
    data["meta"]["name"] = scenario.meta.name + "_still"
    from .scenario import scenario_from_dict

    return scenario_from_dict(data, scenario.source), w.speed


def galilean_counterpart3(scenario):
    """:func:`galilean_counterpart` of a spatial scenario (MODEL.md §11.7): the constant wind
    w0 = speed·h(direction) may blow across the line of fire; the still-air scenario deploys
    with the velocity minus w0.  Returns (still-air scenario, w0 as a 3-vector, m/s)."""
    import math

    import numpy as np

    w = scenario.wind
    if w is None or w.profile != "constant" or w.gust is not None or scenario.deployment is None:
        raise ValueError("the Galilean check needs a constant wind, no gust and a [deployment]")
    chi = math.radians(w.direction_deg or 0.0)
    w0 = np.array([w.speed * math.cos(chi), 0.0, w.speed * math.sin(chi)])
    data = scenario.to_dict()
    data.pop("wind")
    data["deployment"]["vx"] -= w0[0]
    data["deployment"]["vz"] = (scenario.deployment.vz or 0.0) - w0[2]
    data["meta"]["name"] = scenario.meta.name + "_still"
    from .scenario import scenario_from_dict

    return scenario_from_dict(data, scenario.source), w0


def rigid_counterpart(scenario):
    """The same scenario with the rigid riser (for the convergence of the elastic one)."""
    data = scenario.to_dict()
    data["riser"] = {"length": scenario.riser.length}
    from .scenario import scenario_from_dict

    return scenario_from_dict(data, scenario.source)
