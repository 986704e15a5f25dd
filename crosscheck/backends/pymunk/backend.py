"""``pymunk``: two Chipmunk2D rigid bodies and a riser, at a fixed step (MODEL.md §6, §10).

Engine.  Two dynamic ``pymunk.Body`` without shapes, P (parachute) and B (projectile), each
with its mass and its moment about its CM (``Body.position`` is the CM).  The rigid riser is
a ``PinJoint`` from the confluence point C = r_p + lp e(φp) on P to the attachment point
A = r_b − lb e(φb) on B, of length lc.  It pushes as well as pulls (``max_force`` = ∞), so a
slack riser shows as T < 0 instead of being hidden.  The elastic riser (§10.2) is no joint:
its force is applied by the bodies' callbacks (below).  Gravity (0, −g) is the space's;
``space.damping = 1.0`` is no damping in pymunk's convention (the fraction of velocity kept
after 1 s).  pymunk's angles are counter-clockwise: ``body.angle`` = ϑ = −φ.  The engine side
(callbacks, the step plan) is :mod:`crosscheck.backends.pymunk.bodies`.

Time stepping.  One ``space.step(h)`` is Chipmunk's semi-implicit Euler: x_k = x_{k−1} +
h v_{k−1}; then each body's velocity callback applies its loads, evaluated at the new
positions and the old velocities, v ← v + h (g + F/m); then the joint impulse sets the
velocity of A relative to C along the riser to the bias −β (|A − C| − lc)/h, with
β = 1 − error_biasʰ.  The default error_bias = 0 (β = 1) removes the drift at every step:
it stays near 1e-9 m for the paper's case, against 3e-7 m with pymunk's default.  The loads
come from the shared physics (:func:`~crosscheck.physics.loads.parachute_loads`,
:func:`~crosscheck.physics.loads.projectile_loads`, both without weight) at every step.  For
the position-dependent loads (the canopy's restoring moment) that is the symplectic, stable
choice.  The scheme is first order.  Its stability limit is h·ω < 2 for the canopy's pitch
mode, which is stiff and almost undamped: ω ≈ 2.3 U rad/s (U the parachute's speed in m/s).
For the paper's case at deployment (309 m/s) that is ω ≈ 700 rad/s and h < 2.9 ms, or
3.5 ms without apparent mass.

- The loads' time.  A step's loads (x_k, v_{k−1}) give its impulse h·F, which is what the
  step averages; their explicit time dependence (the canopy's area, a gust) is evaluated at
  the step's midpoint t_{k−1} + h/2, where the step-average tension is attributed too.  At
  the step's end (or its start) instead, the closed-form opening (MODEL.md §10.1) is 9×
  less accurate in speed and 40× in tension (1.4e-5 and 3.0e-3 against 1.6e-6 and 7.7e-5 at
  the default steps).  The apparent mass and the wind of the momentum difference below
  belong to the step's ends.
- The steps.  ``step_size`` h (1 ms), or the output step where that is shorter; it must divide
  ``simulation.output_step``.  With an [inflation] table or an elastic riser, the whole
  output intervals of the opening window (:func:`crosscheck.events.opening_window`: five
  fill times or snatch half-periods and 20 ms) are stepped finer: ``fill_steps`` steps per
  fill time t_f, and ω h ≤ ``opening_axial_phase`` for an elastic riser's axial mode ω = √(k/μ),
  μ = mp mb/(mp + mb).  The paper's opening lasts 3.6 ms and its peak load is the jump of
  the tension at t_f (∂M_a/∂t ends), which the step averages approach from half a step
  before: at 1 ms steps the peak comes out 17 % low, 2.3 % at 30 steps per fill, 0.9 % at
  100 and at most T'·h/2 = 0.3 % at the default 300 (12 µs).  After the window, while the
  riser's axial transient lasts (``riser_decay`` time constants 2μ/c of its damping,
  :func:`~crosscheck.backends.stepping.riser_transient_end`: the whole taut spell that the
  opening's shock sets ringing), ω h ≤ ``riser_axial_phase`` (issue 28: with the mode resolved
  over the window only, a riser at damping ratio 0.06 rang on at 1 ms steps and its tension
  was off by 3.0e-3 of the peak; 7.0e-4 now).  After that the elastic riser's step keeps ω h
  below ``axial_fraction`` of the scheme's stability limit
  2(√(1 + ζ²) − ζ) (ζ its damping ratio; the damper acts on the old velocity), so the
  defaults are stable at any stiffness, at a cost that grows as √k (1e6 N/m on the paper's
  masses: ω = 2600 rad/s, 0.33 ms steps after the window, 0.77 µs in it).  The times
  where the right-hand side jumps or kinks (:func:`crosscheck.physics.params.time_breakpoints`:
  τ = t_f, a gust's start and end) are step boundaries: a step that straddles one is split
  there (on the 1 ms grid the paper's gust times already are).

Apparent mass (approximate, MODEL.md §2, §10.1, §10.3).  pymunk holds a scalar mass, so P's
translational mass matrix mp·I + M_a(φp), M_a = a11 e eᵀ + a22 n nᵀ, is split.
(mp + a_f)·I, a_f = a11 at the step's end, is pymunk's mass, so the inertia along the axis,
the one that meets the impulsive riser load, is held exactly inside the joint solve.  The
rest is applied as a force, from Kirchhoff's equation of the relative flow (MODEL.md §10.3),
u = v − w(y, t), ẇ = ∂w/∂y ẏ + ∂w/∂t:

    (mp I + M_a) v̇ = F − Ṁ_a u + M_a ẇ − (uᵀ M_a ∂w/∂y) ŷ,  Ṁ_a = φ̇ dM_a/dφ + ∂M_a/∂t,

which, since u̇ = v̇ − ẇ, is mp v̇ + d/dt(M_a u) = F − (uᵀ M_a ∂w/∂y) ŷ.  Its discrete form is

    mp (v_k − v_{k−1}) + M_k u_k − M_{k−1} u_{k−1} = h F + h G_k,  G_k = −(u_kᵀ M_k ∂w/∂y) ŷ,

with M_j = M_a(t_j, ϑ_j) (a11, a22 of the area at t_j, both at the density of the step's end
altitude: ρ is frozen, as §2 freezes it), u_j = v_j − w(y_j, t_j).  pymunk's update with mass
mp + a_f then needs the force F + G_k − [R_k − R_{k−1}]/h, R_j = M_j u_j − a_f v_j.  This one
difference carries the anisotropic remainder's ΔM v̇, the velocity force −φ̇ (dM_a/dφ) u
(through ϑ_k − ϑ_{k−1} = h ω_{k−1}), the inflation's −(∂M_a/∂t) u (a11 and a22 change between
t_{k−1} and t_k) and the wind's M_a ẇ: its ∂w/∂y ẏ through y_k − y_{k−1} = h v_{y,k−1} and its
∂w/∂t through t_k − t_{k−1}.  With it, P's discrete momentum mp v + M_a u changes by exactly
h times the applied loads.  The rotation likewise: (Jp + a66) is pymunk's moment, a66 at the
step's end, and −(a66_k − a66_{k−1}) ω_{k−1}/h is the inflation's −ȧ66 φ̇p.  G_k and the Munk
moment (a11 − a22)(u·e)(u·n) (counter-clockwise) are −∂T_a/∂q at the step's end: the shared
:func:`~crosscheck.physics.apparent_mass.kirchhoff_from` with every rate set to zero.  v_k
is the end-of-step velocity: the step is taken ``apparent_mass_passes`` times from the same
start, first with v_k extrapolated from the last two steps and then with the v_k the
previous pass produced.  The Munk moment at v_k pairs with the velocity force, whose
rotation enters through ϑ_k − ϑ_{k−1}, as symplectic Euler pairs a gyroscopic coupling.
Evaluated at v_{k−1} instead, it anti-damps the almost undamped pitch mode in proportion to
h: an extra growth rate of +1.4 s⁻¹ at deployment at 1 ms for the paper's case, enough to
excite it visibly at 2 ms.  Two passes cut that to +0.25 s⁻¹.  The remaining part grows with
(a11 − a22)², so a much larger apparent mass needs a smaller step.  The folded a_f must not
weigh, so an upward a_f·g is added.  The paper's apparent-mass weight (eq. 24) is part of
the shared load when the scenario asks for it.  Where nothing depends on v_k (a11 = a22 and
no wind shear, for example with no apparent mass) each step is taken once.  What is
approximate: the split of an anisotropic mass matrix, resolved by a fixed number of passes,
and the first-order time discretization of the Kirchhoff terms (they converge with h).

Elastic riser (MODEL.md §10.2).  Its tension T = ``elastic_tension(d, ḋ)`` (the shared
tension-only law), d = |A − C| and ḋ = ê·(Ȧ − Ċ) at the new positions and the old
velocities, is evaluated once per step and applied by the callbacks: +T ê on P at C and −T ê
on B at A, with their moments about each CM.  A switch between taut and slack inside a step
is thus taken at a step boundary.  From slack to taut with damping the law jumps from 0 to
c ḋ, so the step that straddles it makes an impulse error up to c ḋ h: first order.  From taut
to slack T reaches 0 continuously, leaving the damper's own first-order error (it acts on
the old velocity).  On the snatch case with ζ = 0.1 the riser length after the snatch is off
by 4.0e-4, 2.7e-4, 1.3e-4 m at ω h = 0.02, 0.01, 0.005; undamped by 5.5e-6, 3.2e-6, 1.1e-6 m.
The ``tension`` column is the law at each row's state, so a slack riser shows T = 0 exactly.
The switches are located by the sign of
:func:`~crosscheck.physics.riser.switch_value` at the step ends (linear interpolation of it
within the step).  d < 1e-3 lc after a step, or at the closest approach within it (A − C
taken as moving linearly over the step), is a one-line BackendError: the bodies close on
each other.

Rigid riser tension (MODEL.md §4).  The joint's ``impulse`` is unsigned.  The signed tension
of step k comes from P's velocity change instead.  The riser acts on P at C with +T e_c,
where e_c is the unit vector C → A at the new positions, as in the joint, so
T = [(mp + a_f)(v_k − v_{k−1}) − h F]·e_c / h.  F is every force on P but the riser's: the
callback's loads and the space's gravity on pymunk's mass.  The magnitude of T is checked
against ``impulse/h`` at every step, and so is the transverse part, which must vanish.  T is an
average over the step, attributed to the step's midpoint t_{k−1} + h/2.  (The velocity in the
step's loads is its start's.  On the paper's case the step average is therefore closer to
T(t_{k−1}), four times closer than to T at the midpoint.  Both errors are first order.)  The
extra columns ``tension_step`` and ``tension_step_t`` give it for the step that ends at the
sample (the first step for the deployment row, the last step with its midpoint not after the
stop for the stop row).  The ``tension`` column is that midpoint series interpolated
linearly to the sample times, within each span between breakpoints (the tension jumps at
τ = t_f when ∂M_a/∂t ends) and right-continuously at one.  For the elastic riser
``tension_step`` is the force the step applied and ``tension_step_t`` the step's end.

Outputs.  ``work``: :func:`crosscheck.physics.energy.power` at every step's end, integrated
by the trapezoidal rule over the steps (the energy balance's W; a 100 Hz sample quadrature
would miss the few-millisecond opening).  :attr:`RawSolution.fine`: the tension at every step
of the opening window (the rigid riser's step averages at their midpoints, the elastic law
at the step ends), from which the load events are located.  ``rows_at``: the state at any
time, the space stepped on from a state kept as the run went
(:class:`~crosscheck.backends.stepping.Checkpoints`; the rigid riser's tension there is the
step series interpolated as above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ... import deadline
from ...errors import BackendError, ScenarioError
from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass, inertial_matrix, kirchhoff_from
from ...physics.energy import power
from ...physics.geometry import minimal_from_maximal
from ...physics.inflation import filled_from
from ...physics.loads import parachute_loads, projectile_loads
from ...physics.riser import (
    axial_frequency,
    closing_on_each_other,
    elastic_tension,
    switch_value,
    taut_at,
)
from ...physics.wind import wind
from ...tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT
from ..base import Backend, BackendSettings, Capability, RawSolution
from ..stepping import (
    SYMPLECTIC_EULER,
    Checkpoints,
    Probe,
    Resolution,
    StepPlan,
    linear_crossing,
    require_stable_step,
    riser_transient_end,
    steps_per_interval,
)
from .bodies import (
    advance,
    axial_stability_limit,
    build,
    closest_approach,
    read,
    riser_state,
)

MAX_SPEED = 1.0e4  # m/s; beyond it the step has diverged (the descent starts near 300 m/s)
MAX_RATE = 1.0e4  # rad/s; likewise for the bodies' angular rates
IMPULSE_CHECK_RTOL = 1e-6  # allowed | |T| − impulse/h |, relative to the largest |T| so far
# A step-to-step oscillation of the tension, |T_k − 2 T_{k−1} + T_{k−2}|, beyond this fraction
# of max(largest |T| so far, the system's weight), with the tension turning back at every
# step, is an unstable mode (h ω > 2); a smooth descent keeps it near (h/τ)² (3e-6 of the
# peak for the paper's case at 1 ms), and a fast opening's rise, large as it is, does not
# turn back.  Checked between regular steps only (not across a breakpoint or a step change).
MAX_TENSION_JITTER = 0.02
ZIGZAG_STEPS = 3  # ... in this many consecutive steps, each against the one before
MAX_SWITCHES = 1000  # riser taut/slack switches recorded as events


@dataclass(frozen=True)
class PymunkSettings(BackendSettings):
    """Numerical settings of ``pymunk`` (fixed-step Chipmunk2D)."""

    step_field = "step_size"

    step_size: float = 1.0e-3  # s; fixed step, divides simulation.output_step (or is cut to it)
    iterations: int = 10  # pymunk's impulse-solver iterations (one joint: the first is exact)
    error_bias: float = 0.0  # riser-length error left after 1 s (pymunk's); 0: all, each step
    max_drift: float = DRIFT_LIMIT["pymunk"]  # m; a larger | |A − C| − lc | is a divergence
    apparent_mass_passes: int = 2  # passes per step for the end-of-step velocity (see above)
    fill_steps: int = 300  # steps per fill time t_f over the opening window (inflation)
    axial_fraction: float = 0.5  # elastic riser: ω h over its stability limit (after the window)
    opening_axial_phase: float = 0.002  # rad; elastic riser: ω h over the opening window
    riser_axial_phase: float = 0.02  # rad; elastic riser: ω h while its axial transient lasts
    riser_decay: float = 9.0  # time constants 2μ/c of the riser's damping resolved after it
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["pymunk"]

    def validate(self):
        if not self.step_size > 0.0:
            return "step_size", "must be positive"
        if self.iterations < 1:
            return "iterations", "must be at least 1"
        if not 0.0 <= self.error_bias < 1.0:
            return "error_bias", "must be in [0, 1)"
        if self.apparent_mass_passes < 1:
            return "apparent_mass_passes", "must be at least 1"
        if self.fill_steps < 1:
            return "fill_steps", "must be at least 1"
        if not 0.0 < self.axial_fraction < 1.0:
            return "axial_fraction", "must be in (0, 1) (a fraction of the stability limit)"
        for name in ("opening_axial_phase", "riser_axial_phase"):
            if not 0.0 < getattr(self, name) <= 1.0:
                return name, "must be in (0, 1] rad"
        return self.check_positive("max_drift", "max_energy_residual", "riser_decay")


def steps_per_sample(step: float, output_step: float) -> int:
    """The number of fixed steps per output step; 0 when ``step`` does not divide it (to
    1e-9).  A step at least twice the output step gives 1 (the run steps at the output
    step)."""
    if step >= 2.0 * output_step:
        return 1
    n = steps_per_interval(output_step, step * (1.0 + 1e-9))
    return n if abs(n * step - output_step) <= 1e-9 * output_step else 0


def _ceil(x: float) -> int:
    """⌈x⌉ for a ratio of steps, at least 1, forgiving rounding just above an integer."""
    return max(1, math.ceil(x - 1e-9))


def plan_steps(scenario, start, p: np.ndarray, settings: PymunkSettings) -> StepPlan:
    """The run's steps (see the module docstring: Time stepping): a split
    :class:`~crosscheck.backends.stepping.StepPlan` of ``after`` steps per output interval,
    ``window`` over the opening window's intervals."""
    sim = scenario.simulation
    dt_out = sim.output_step
    per_output = steps_per_sample(settings.step_size, dt_out)
    if not per_output:
        raise ScenarioError(
            scenario.source,
            "solver.pymunk.step_size",
            settings.step_size,
            f"must divide simulation.output_step = {dt_out:g} s",
        )
    h = dt_out / per_output
    omega, limit = axial_frequency(p), axial_stability_limit(p)
    after = per_output * _ceil(h * omega / (settings.axial_fraction * limit))
    require_stable_step("pymunk", p, dt_out / after, SYMPLECTIC_EULER)
    window = after
    if p[P.INFLATION] != 0.0 or p[P.ELASTIC] != 0.0:
        refine = _ceil(h * omega / settings.opening_axial_phase)
        if p[P.INFLATION] != 0.0:
            refine = max(refine, _ceil(h * settings.fill_steps / p[P.FILL_TIME]))
        window = max(after, per_output * refine)
    resolution = Resolution(coarse=dt_out / after, opening=dt_out / window)
    if omega:  # the axial mode resolved while its transient lasts (the whole taut spell)
        resolution = replace(
            resolution,
            riser=dt_out / (per_output * _ceil(h * omega / settings.riser_axial_phase)),
            riser_until=riser_transient_end(start.time, p, settings.riser_decay),
        )
    return StepPlan(start.time, sim, resolution, p, False, split_breakpoints=True)


def _end_power(t: float, s, tension: float, d: float, d_dot: float, p) -> float:
    """dh/dt (W) at the state tuple s: :func:`crosscheck.physics.energy.power` of the loads
    there (the energy balance's rate, integrated over the steps)."""
    fpx, fpy, mzp = parachute_loads(t, s[1], s[3], s[4], -s[2], p)
    fbx, fby, mzb = projectile_loads(t, s[7], s[9], s[10], -s[8], p)
    return power(
        t, s[1], s[3], s[4], -s[2], -s[5], fpx, fpy, mzp,
        s[9], s[10], -s[11], fbx, fby, mzb, tension, d, d_dot, p,
    )  # fmt: skip


class _Engine:
    """The space as :class:`~crosscheck.backends.stepping.Checkpoints`' engine after the
    descent: a kept state is (t, the state tuple, the loads' last start velocity and step for
    the end velocity's extrapolation, W, the power there); a step is the run's
    (:func:`~.bodies.advance`), its work the trapezoid."""

    def __init__(self, space, par, pro, loads, riser, p, passes: int):
        self.space, self.par, self.pro, self.loads, self.riser = space, par, pro, loads, riser
        self.p, self.passes = p, passes
        self.snap = None

    def snapshot(self):
        return self.snap

    def restore(self, snap) -> None:
        self.snap = snap
        t, s, v_before, dt_before, _, _ = snap
        par, pro = self.par, self.pro
        par.position, par.angle, par.velocity, par.angular_velocity = s[0:2], s[2], s[3:5], s[5]
        pro.position, pro.angle = s[6:8], s[8]
        pro.velocity, pro.angular_velocity = s[9:11], s[11]
        self.loads.t, self.loads.v_before, self.loads.dt_before = t, v_before, dt_before

    def resume(self, snap, t: float) -> None:
        self.restore(snap)

    def advance(self, h: float) -> None:
        t0, s0, _, _, work, power0 = self.snap
        t = t0 + h
        advance(self.space, self.par, self.pro, self.loads, self.riser, t, h, self.passes, s0)
        s = read(self.par, self.pro)
        p = self.p
        if self.riser is not None:
            d, d_dot, _, _ = riser_state(s, p[P.LP], p[P.LB])
            tension = elastic_tension(d, d_dot, p)
        else:
            d, d_dot, tension = p[P.LC], 0.0, 0.0
        power_k = _end_power(t, s, tension, d, d_dot, p)
        work += 0.5 * h * (power0 + power_k)
        self.snap = (t, s, self.loads.v_before, self.loads.dt_before, work, power_k)

    def probe(self) -> Probe:
        t, s = self.snap[0], self.snap[1]
        return Probe(t, s[7], s[10])

    def row(self, t: float) -> np.ndarray:
        _, s, _, _, work, _ = self.snap
        return np.array((t, *s, work))


def _lerp(a, b, w: float) -> tuple[float, ...]:
    return tuple(x + w * (y - x) for x, y in zip(a, b, strict=True))


def _interp_extrapolated(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation, continued linearly beyond both ends."""
    if len(xp) == 1:
        return np.full(len(x), fp[0])
    out = np.interp(x, xp, fp)
    lo, hi = x < xp[0], x > xp[-1]
    out[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
    out[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return out


def _interp_between_breaks(
    x: np.ndarray, xp: np.ndarray, fp: np.ndarray, breaks: tuple[float, ...]
) -> np.ndarray:
    """:func:`_interp_extrapolated` within each span between breakpoints (where the tension
    may jump: the end of the filling), right-continuous: a row at a breakpoint takes the
    span after it."""
    out = np.empty(len(x))
    edges = (-math.inf, *breaks, math.inf)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        rows, points = (x >= lo) & (x < hi), (xp >= lo) & (xp < hi)
        if rows.any():
            inside = points.sum() >= 2
            src_x, src_f = (xp[points], fp[points]) if inside else (xp, fp)
            out[rows] = _interp_extrapolated(x[rows], src_x, src_f)
    return out


class PymunkBackend(Backend):
    name = "pymunk"
    description = (
        "Chipmunk2D (pymunk) rigid bodies and a PinJoint (or the elastic riser's force) at "
        "a fixed step; apparent mass split into pymunk's mass and a corrected force "
        "(approximate)"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_APPROXIMATE
        | Capability.CONSTRAINT_DRIFT
        | Capability.INFLATION
        | Capability.ELASTIC_RISER
        | Capability.WIND
    )
    integrator = "Chipmunk2D semi-implicit Euler with sequential impulses (fixed step, 1st order)"
    Settings = PymunkSettings
    engine_modules = ("pymunk",)

    def engine_version(self) -> str:
        import pymunk

        return (
            f"pymunk {pymunk.version} (Munk2D, its Chipmunk2D fork, "
            f"{pymunk.chipmunk_version.split('-')[0]})"
        )

    def prepare(self, scenario, start, p, settings) -> None:
        """Import pymunk and load the compiled shared physics (outside the run's wall time)."""
        import pymunk  # noqa: F401

        t, y = start.time, start.y_b
        parachute_loads(t, y, 1.0, -1.0, 0.5, p)
        projectile_loads(t, y, 1.0, -1.0, 0.5, p)
        current_apparent_mass(t, y, p)
        inertial_matrix(0.5, 1.0, 2.0)
        kirchhoff_from(0.5, 0.5, 0.0, 1.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        wind(y, t, p)
        elastic_tension(p[P.LC], 0.0, p)
        switch_value(p[P.LC], 0.0, p)
        power(t, y, 1.0, -1.0, 0.5, 0.0, 1.0, 1.0, 1.0, 1.0, -1.0, 0.0, 1.0, 1.0, 1.0, 0.0,
              p[P.LC], 0.0, p)  # fmt: skip

    def _solve(self, scenario, start, p, settings):
        import pymunk

        sim = scenario.simulation
        plan = plan_steps(scenario, start, p, settings)
        space, par, pro, joint, loads, _, riser = build(pymunk, start, p, settings)
        elastic = riser is not None
        lp, lb, lc, g = p[P.LP], p[P.LB], p[P.LC], p[P.G]
        weight = (p[P.MP] + p[P.MB]) * g
        t0, stop, design = start.time, sim.stop_altitude, p[P.DESIGN_ALTITUDE]
        window_end = t0 + plan.window_intervals * plan.output_step
        prev = read(par, pro)
        d_prev, d_dot_prev = (start.d, start.d_dot) if elastic else (lc, 0.0)
        tension_prev = elastic_tension(d_prev, d_dot_prev, p) if elastic else 0.0
        power_prev = _end_power(t0, prev, tension_prev, d_prev, d_dot_prev, p)
        rows, row_t, row_step, row_work = [prev], [t0], [0], [0.0]
        step_end, step_dt, tension = [], [], []  # per step; tension: applied (elastic)
        state_tension = []  # elastic: the law at each step's end state
        peak, gap, transverse, drift_max, most_passes = 0.0, 0.0, 0.0, 0.0, 1
        smooth = zigzag = 0
        taut = bool(taut_at(start.d, start.d_dot, p)) if elastic else True
        switch_prev, switches = switch_value(d_prev, d_dot_prev, p) if elastic else 0.0, []
        events, reached, work, k, t, sample = {}, False, 0.0, 0, t0, 0
        engine = _Engine(space, par, pro, loads, riser, p, settings.apparent_mass_passes)
        kept = Checkpoints(window_end, sim.output_step, plan.step_at)
        # the tension's spans (rigid riser): the filling's ends where the physics takes the
        # canopy as full, a float after t_d + t_f when that rounds below (a row at t_d + t_f
        # is the filling's left limit, as the physics has it)
        fill_end = P.time_breakpoints(p)[0] if p[P.INFLATION] != 0.0 else math.nan
        breaks = tuple(filled_from(p) if b == fill_end else b for b in plan.breakpoints)
        kept.add(t0, (t0, prev, None, math.nan, 0.0, power_prev), (t0, *prev, 0.0))
        for t, dt, sample, regular, at_break in plan:
            k += 1
            if k % 1000 == 0:
                deadline.check()
            passes = advance(
                space, par, pro, loads, riser, t, dt, settings.apparent_mass_passes, prev
            )
            most_passes = max(most_passes, passes)
            s, m_par = read(par, pro), par.mass
            step_end.append(t)
            step_dt.append(dt)
            if elastic:
                d, d_dot, _, _ = riser_state(s, lp, lb)
                self._check_step(s, t, dt, 0.0, settings)
                self._check_closing(prev, s, d, t, p)
                tk = elastic_tension(d, d_dot, p)
                tension.append(riser.terms[0])
                state_tension.append(tk)
                value = switch_value(d, d_dot, p)
                if (value > 0.0) != taut and value != 0.0 and len(switches) < MAX_SWITCHES:
                    # g moves linearly within the step (the positions do): the run's side
                    # first, so the locator is handed g taut and −g slack
                    sign = 1.0 if taut else -1.0
                    at = linear_crossing(t - dt, dt, sign * switch_prev, sign * value, not taut)
                    taut = value > 0.0
                    switches.append({"t": at, "state": "taut" if taut else "slack"})
                switch_prev = value
            else:
                ex, ey, length = self._riser(s, lp, lb)
                d, d_dot, tk = lc, 0.0, 0.0
                self._check_step(s, t, dt, length - lc, settings)
                drift_max = max(drift_max, abs(length - lc))
                # signed tension from P's velocity change; the joint's impulse is its magnitude
                (v0x, v0y), (fx, fy) = loads.v_old, loads.force
                jx = m_par * (s[3] - v0x) - dt * fx
                jy = m_par * (s[4] - v0y) - dt * (fy - m_par * g)
                tj = (jx * ex + jy * ey) / dt
                tension.append(tj)
                peak = max(peak, abs(tj))
                smooth = smooth + 1 if regular else 0
                if smooth >= 2:
                    zigzag = zigzag + 1 if self._zigzag(tension, peak, weight) else 0
                    if zigzag >= ZIGZAG_STEPS:
                        self._diverged(t, dt, "the riser tension oscillates from step to step")
                gap = max(gap, abs(abs(tj) - joint.impulse / dt))
                transverse = max(transverse, abs(jy * ex - jx * ey) / dt)
                if max(gap, transverse) > IMPULSE_CHECK_RTOL * max(peak, 1.0):
                    raise BackendError(
                        f"{self.name}: the riser force from P's velocity change "
                        f"disagrees with the joint impulse by {gap:.3g} N "
                        f"(transverse {transverse:.3g} N) at t = {t:.6g} s "
                        "(load bookkeeping error)"
                    )
            power_k = _end_power(t, s, tk, d, d_dot, p)
            work_prev, work = work, work + 0.5 * dt * (power_prev + power_k)
            power_prev = power_k
            if "design_altitude" not in events and prev[7] > design >= s[7]:
                at = linear_crossing(t - dt, dt, prev[7] - design, s[7] - design)
                w = (at - (t - dt)) / dt
                events["design_altitude"] = {
                    "t": at,
                    "v_b": math.hypot(*_lerp(prev[9:11], s[9:11], w)),
                }
            if s[7] <= stop:  # B's CM moves linearly within the step: interpolate exactly
                at = linear_crossing(t - dt, dt, prev[7] - stop, s[7] - stop)
                w = (at - (t - dt)) / dt
                rows.append(_lerp(prev, s, w))
                row_t.append(at)
                row_step.append(k)
                row_work.append(work_prev + w * (work - work_prev))
                reached = True
                break
            if sample > 0:
                rows.append(s)
                row_t.append(t)
                row_step.append(k)
                row_work.append(work)
            if kept.wants(t, at_break):
                snap = (t, s, loads.v_before, loads.dt_before, work, power_k)
                kept.add(t, snap, (t, *s, work) if kept.wants_row(at_break) else None)
            prev = s
        if not reached and sample <= 0 and k > 0:  # max_time off the output grid
            rows.append(s)
            row_t.append(t)
            row_step.append(k)
            row_work.append(work)
        h_window, _ = plan.step_sizes()
        riser = plan.resolution
        stats = {
            "steps": k,
            "step_size": plan.step_at(max(plan.fine_until, riser.riser_until, plan.t0)),
            "riser_step": riser.riser if math.isfinite(riser.riser) else None,
            "riser_until": riser.riser_until if math.isfinite(riser.riser) else None,
            "opening_step": h_window if plan.window_intervals else None,
            "opening_window_end": window_end if plan.window_intervals else None,
            "apparent_mass_passes": most_passes,
            "kept_states": len(kept.times),  # for the table's rows (Checkpoints)
        }
        if elastic:
            stats["axial_frequency_rad_s"] = axial_frequency(p)
        else:
            stats.update(
                {
                    "riser_drift_max_m": float(drift_max),
                    "impulse_check_max_N": float(gap),
                    "transverse_impulse_max_N": float(transverse),
                }
            )
        raw = self._raw(
            np.array(rows),
            np.array(row_t),
            np.array(row_step),
            np.array(row_work),
            np.array(step_end),
            np.array(step_dt),
            np.array(tension),
            p,
            reached,
            events,
            stats,
            breaks,
        )
        step_arrays = np.array(step_end), np.array(step_dt), np.array(tension)

        def rows_at(t_end: float, step: float) -> dict[str, np.ndarray]:
            rows = kept.rows_at(engine, t_end, step)
            t_rows = rows[:, 0]
            # the step each row falls in (1-based, as a sample's: the one that ends there)
            at_step = np.minimum(np.searchsorted(step_arrays[0], t_rows) + 1, len(step_arrays[0]))
            return self._raw(
                rows[:, 1:13], t_rows, at_step, rows[:, 13], *step_arrays, p, reached, {}, {},
                breaks,
            ).channels  # fmt: skip

        raw.rows_at = rows_at
        if plan.window_intervals:
            raw.fine = self._fine(
                raw, np.array(step_end), np.array(step_dt), tension, state_tension, window_end
            )
        if elastic:
            raw.events["riser_switches"] = switches
        return raw

    @staticmethod
    def _riser(s, lp: float, lb: float):
        """Unit vector C → A and the length |A − C| of state tuple ``s``."""
        d, _, ex, ey = riser_state(s, lp, lb)
        return ex, ey, d

    @staticmethod
    def _fine(raw, step_end, step_dt, tension, state_tension, window_end):
        """The tension at every step of the opening window: the elastic law at the step ends,
        or the rigid riser's step averages at the step midpoints."""
        if state_tension:
            t, values = step_end, np.array(state_tension)
        else:
            t, values = step_end - 0.5 * step_dt, np.asarray(tension)
        inside = t <= window_end
        return {"t": t[inside], "tension": values[inside]}

    @staticmethod
    def _zigzag(tension: list[float], peak: float, weight: float) -> bool:
        """The last three step tensions turn back, by more than the jitter limit."""
        t2, t1, t0 = tension[-1], tension[-2], tension[-3]
        return (t2 - t1) * (t1 - t0) < 0.0 and abs(t2 - 2.0 * t1 + t0) > (
            MAX_TENSION_JITTER * max(peak, weight)
        )

    def _check_closing(self, prev, s, d: float, t: float, p) -> None:
        """d → 0: the bodies close on each other (also within the step, which |A − C| at its
        ends would miss)."""
        if closing_on_each_other(d, p) or closing_on_each_other(
            closest_approach(prev, s, p[P.LP], p[P.LB]), p
        ):
            raise BackendError(
                f"{self.name}: the riser's length fell below 1e-3 of its unstretched length "
                f"near t = {t:.6g} s: the bodies close on each other"
            )

    def _check_step(self, s, t: float, h: float, drift: float, settings) -> None:
        """Loud failure: NaN, overflow or riser drift after a step."""
        if not all(map(math.isfinite, s)) or not math.isfinite(drift):
            self._diverged(t, h, "the state is not finite")
        if (
            max(math.hypot(s[3], s[4]), math.hypot(s[9], s[10])) > MAX_SPEED
            or max(abs(s[5]), abs(s[11])) > MAX_RATE
        ):
            self._diverged(
                t, h, f"speed above {MAX_SPEED:g} m/s or angular rate above {MAX_RATE:g} rad/s"
            )
        if abs(drift) > settings.max_drift:
            self._diverged(
                t,
                h,
                f"riser drift {drift:.3g} m beyond max_drift = {settings.max_drift:g} m",
            )

    def _diverged(self, t: float, h: float, what: str):
        smaller = PymunkSettings.step_size if h > PymunkSettings.step_size else h / 2
        raise BackendError(
            f"{self.name}: diverged at t = {t:.6g} s with step = {h:g} s "
            f"({what}); use a smaller solver.{self.name}.step_size, e.g. "
            f"{smaller:g} s"
        )

    def _raw(
        self,
        S,
        t,
        row_step,
        row_work,
        step_end,
        step_dt,
        tension,
        p,
        reached,
        events,
        stats,
        breaks,
    ) -> RawSolution:
        q, dq, length, rate = minimal_from_maximal(
            S[:, 0:2], -S[:, 2], S[:, 6:8], -S[:, 8], S[:, 3:5], -S[:, 5], S[:, 9:11], -S[:, 11], p
        )
        if p[P.ELASTIC] != 0.0:
            # the law at each row's state; the step's own force at its end for tension_step
            column = np.array([elastic_tension(d, r, p) for d, r in zip(length, rate, strict=True)])
            step_t = step_end
            step_idx = np.maximum(row_step - 1, 0)
        else:
            # step averages at the step midpoints; for a row, the step that ends there, for
            # the stop row the last one whose midpoint is not after the stop, for the
            # deployment row the first
            step_t = step_end - 0.5 * step_dt
            column = _interp_between_breaks(t, step_t, tension, breaks)
            step_idx = np.minimum(row_step, np.searchsorted(step_t, t, side="right")) - 1
            step_idx = np.maximum(step_idx, 0)
        channels = {
            "t": t,
            "q": q,
            "dq": dq,
            # B's own CM state (the q-derived one would assume the riser length is exact);
            # the base derives v_b, θb and αb from it
            "x_b": S[:, 6],
            "y_b": S[:, 7],
            "vx_b": S[:, 9],
            "vy_b": S[:, 10],
            "tension": column,
            "tension_step": tension[step_idx],
            "tension_step_t": step_t[step_idx],
            "riser_length": length,
            "riser_rate": rate,
            "work": row_work,
        }
        return RawSolution(channels=channels, reached_stop=reached, stats=stats, events=events)
