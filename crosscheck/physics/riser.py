"""The riser: its tension-only elastic law (MODEL.md §10.2) and the rigid riser's tension
recovered from the projectile's Newton equation (MODEL.md §4).

Sign conventions: T > 0 pulls.  The riser acts on P at C with +T·ê and on B at A with −T·ê,
ê the unit vector from C to A (e(φc) for a straight riser).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from . import params as P

MIN_LENGTH_FRACTION = 1e-3  # d below this fraction of lc: the bodies close on each other
LENGTH_ROUNDING = 1e-9  # |d − lc| below this fraction of lc is line stretch exactly


@njit(cache=True)
def stretch(d: float, p) -> float:
    """d − lc, m, with a rounding-level difference taken as 0: a maximal-coordinate backend's
    d = |A − C| at line stretch is lc only to the last digits.  Used where a state is judged
    (the law on AUTO, the mode a segment starts in); the switching function is exact."""
    x = d - p[P.LC]
    return 0.0 if abs(x) <= LENGTH_ROUNDING * p[P.LC] else x


@njit(cache=True)
def switch_value(d: float, d_dot: float, p) -> float:
    """g = k(d − lc) + min(0, c·ḋ), N: the riser is taut where g > 0 and slack where g ≤ 0.

    Where g > 0 the law's value k(d − lc) + c·ḋ is positive with d ≥ lc, so this is MODEL.md's
    condition written as one continuous function whose zero crossings are the switching
    events (taut → slack: the law's T reaches 0; slack → taut: d reaches lc with ḋ > 0).
    """
    return p[P.RISER_K] * (d - p[P.LC]) + min(0.0, p[P.RISER_C] * d_dot)


@njit(cache=True)
def elastic_tension(d: float, d_dot: float, p) -> float:
    """The tension-only Kelvin–Voigt law, N: k(d − lc) + c·ḋ where d ≥ lc and that value is
    positive, else 0 (a riser does not push).

    ``p[RISER_MODE]`` = TAUT evaluates the law's first branch whatever its sign and SLACK gives
    0: an integrator whose segment runs between two switching events sets the mode, so that
    the right-hand side is smooth inside the segment; AUTO applies the law as written.
    """
    x = stretch(d, p)
    law = p[P.RISER_K] * x + p[P.RISER_C] * d_dot
    mode = p[P.RISER_MODE]
    if mode == P.TAUT:
        return law
    if mode == P.SLACK:
        return 0.0
    if x >= 0.0 and law > 0.0:
        return law
    return 0.0


@njit(cache=True)
def taut_at(d: float, d_dot: float, p) -> bool:
    """Whether a segment that starts at (d, ḋ) is taut: g > 0, or g = 0 and rising."""
    g = p[P.RISER_K] * stretch(d, p) + min(0.0, p[P.RISER_C] * d_dot)
    return g > 0.0 or (g == 0.0 and d_dot > 0.0)


@njit(cache=True)
def strain_energy(d: float, p) -> float:
    """½k·max(d − lc, 0)², J (0 for the rigid riser)."""
    if p[P.ELASTIC] == 0.0:
        return 0.0
    x = max(d - p[P.LC], 0.0)
    return 0.5 * p[P.RISER_K] * x * x


@njit(cache=True)
def dissipated_power(tension: float, d: float, d_dot: float, p) -> float:
    """The riser's non-conservative power, W: −(T − k·max(d − lc, 0))·ḋ.

    −c·ḋ² while taut; +k(d − lc)·ḋ in a spell where d > lc but the law gives T = 0.
    """
    if p[P.ELASTIC] == 0.0:
        return 0.0
    return -(tension - p[P.RISER_K] * max(d - p[P.LC], 0.0)) * d_dot


@njit(cache=True)
def closing_on_each_other(d: float, p) -> bool:
    """d < 1e-3·lc: the bodies have closed on each other, which the model cannot continue."""
    return d < MIN_LENGTH_FRACTION * p[P.LC]


@njit(cache=True)
def riser_event_values(g, d: float, d_dot: float, p) -> None:
    """The elastic riser's two event functions, written into ``g[2]`` and ``g[3]`` of an
    integrator's event vector: the taut/slack switch, positive inside the current mode's
    segment (:func:`switch_value` > 0 is taut), and the closing of the bodies on each other,
    d − 1e-3·lc (−1 once closed)."""
    value = switch_value(d, d_dot, p)
    g[2] = value if p[P.RISER_MODE] == P.TAUT else -value
    g[3] = d - MIN_LENGTH_FRACTION * p[P.LC] if not closing_on_each_other(d, p) else -1.0


@njit(cache=True)
def tension_from_projectile(mb: float, ax: float, ay: float, fx: float, fy: float, phi_c: float):
    """(tension, transverse) in N from B's Newton equation mb·a_b = F_b − T·e(φc) + R·n(φc).

    ``(ax, ay)`` is B's CM acceleration, ``(fx, fy)`` every force on B but the riser's
    (weight included).  ``transverse`` = (mb·a_b − F_b)·n(φc) must vanish for a massless
    riser pinned at both ends: it is reported as a check.
    """
    rx, ry = mb * ax - fx, mb * ay - fy
    s, c = math.sin(phi_c), math.cos(phi_c)
    # e(φ) = (cos φ, −sin φ), n(φ) = (sin φ, cos φ)
    return -(rx * c - ry * s), rx * s + ry * c


def reduced_mass(p) -> float:
    """μ = mp·mb/(mp + mb), kg: the bare bodies' reduced mass, which the axial mode moves."""
    return p[P.MP] * p[P.MB] / (p[P.MP] + p[P.MB])


@dataclass(frozen=True)
class AxialMode:
    """The elastic riser's axial mode between the bare bodies, without loads (MODEL.md §10.2):
    μ ẍ + c ẋ + k x = 0 for the stretch x = d − lc, started at line stretch with ẋ = Δv."""

    stiffness: float  # k, N/m
    damping: float  # c, N s/m
    reduced_mass: float  # μ, kg
    stretch_speed: float  # Δv, m/s

    @property
    def omega(self) -> float:
        """ω = √(k/μ), rad/s (undamped)."""
        return math.sqrt(self.stiffness / self.reduced_mass)

    @property
    def half_period(self) -> float:
        """π/ω = π√(μ/k), s: how long the undamped snatch without loads pulls."""
        return math.pi * math.sqrt(self.reduced_mass / self.stiffness)

    @property
    def damping_ratio(self) -> float:
        """ζ = c/(2√(kμ))."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.reduced_mass))

    @property
    def snatch_peak(self) -> float:
        """Δv·√(kμ), N: the undamped snatch's peak tension without loads."""
        return self.stretch_speed * math.sqrt(self.stiffness * self.reduced_mass)


def axial_mode(p) -> AxialMode:
    """The axial mode of the elastic riser packed in ``p``."""
    return AxialMode(p[P.RISER_K], p[P.RISER_C], reduced_mass(p), p[P.STRETCH_SPEED])


def axial_frequency(p) -> float:
    """ω = √(k/μ), rad/s: the elastic riser's axial mode between the bare bodies (the
    apparent mass only adds inertia and lowers it, so an upper bound for a step choice);
    0 for a rigid riser."""
    if p[P.ELASTIC] == 0.0:
        return 0.0
    return axial_mode(p).omega


def damping_ratio(p) -> float:
    """ζ = c/(2√(kμ)) of the axial mode (elastic riser)."""
    return axial_mode(p).damping_ratio
