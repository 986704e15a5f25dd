"""The driver shared by ``exudyn`` and ``exudyn-tree``: one Exudyn system stepped to the stop.

A descent is a sequence of *runs*: one Exudyn ``SolveSystem`` each, of equal fixed steps
between two *marks* (:class:`~crosscheck.backends.stepping.StepPlan`).  The marks are the
output samples,
the times of the fine series over the opening (:func:`crosscheck.events.opening_window`, on
the same grid as the adaptive backends' :func:`~crosscheck.backends.base.opening_series`),
and the times at which the right-hand side jumps or kinks
(:func:`crosscheck.physics.params.time_breakpoints`: the end of the filling, a gust's start
and end), so that every sample is a step end and no step straddles a breakpoint.  Each run
starts afresh from the state its predecessor ended in, with the inflation's phase and the
riser's mode fixed for it (:func:`~crosscheck.physics.switching.segment_parameters`): inside
a run every evaluation uses one smooth branch, and a run that ends at τ = t_f ends on the
filling's left limit; the rows at a breakpoint are taken at the next run's start, so they
show the values just after it (MODEL.md §10: right-continuous).

Events inside a step are located, not stepped over:

- the elastic riser's taut/slack switch (a sign change of
  :func:`~crosscheck.physics.riser.switch_value` against the run's mode): the step is redone
  from its start with lengths found by the Illinois method (to 1e-12 s,
  :func:`crosscheck.backends.stepping.locate_switch`), the run ends there,
  and the next one starts in the other mode (``riser_switches``).  So a fixed-step method
  makes no first-order error at a transition: each step sees one branch of the law;
- the stop altitude (the crossing step redone with its length solved for by Newton,
  :func:`crosscheck.backends.stepping.land`);
- the design altitude (the crossing of the step's cubic Hermite interpolant,
  :func:`crosscheck.backends.stepping.design_crossing`).

The step ends over the opening window, one an output step elsewhere, and every run's start
are kept (:class:`~crosscheck.backends.stepping.Checkpoints`): :meth:`Driver.rows_at` steps
on from them to the table's event rows and resolved rows after the descent.

After every step: the state must be finite, the Jacobi function h must stay below what the
deployment's energy allows (a runaway), a rigid riser's drift below its limit, and the riser
must not close (d < 1e-3·lc, looked for inside the step too: d = |A − C| of two bodies has a
minimum a step can straddle).  Any of these, or a failed Newton iteration, is a one-line
:class:`~crosscheck.backends.base.BackendError`.  The work W of the energy balance is
integrated at every step (trapezoid on fixed steps; Simpson with the interpolated midpoint
on adaptive ones) from :func:`crosscheck.physics.energy.power`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...physics import params as P
from ...physics.riser import MIN_LENGTH_FRACTION, taut_at
from ...physics.switching import segment_parameters
from ..base import BackendError
from ..interpolation import cubic_hermite, quintic_hermite
from ..stepping import (
    BREAK,
    FINE,
    MARK_TOLERANCE,
    SAMPLE,
    SWITCH_RTOL,
    Checkpoints,
    Probe,
    Resolution,
    StepPlan,
    design_crossing,
    land,
    locate_switch,
    require_stable_step,
    stable_step,
)

SWITCH_TOLERANCE = SWITCH_RTOL  # s (relative to max(1, |t|)): two switches this close chatter
# a probe's entries (kernels.PROBE_SIZE)
Y, VY, SPEED, ENERGY, DRIFT, FINITE, D, D_DOT, G, POWER, DELTA = range(11)


def import_exudyn():
    """The exudyn module (imported on first use: it is heavy)."""
    import exudyn

    return exudyn


def engine_version() -> str:
    return f"exudyn {import_exudyn().__version__}"


def energy_ceiling(h0: float, start, p: np.ndarray, scenario) -> float:
    """The largest Jacobi function h (J) a physical descent can have: its deployment value
    plus twice the deployment kinetic energy and the whole potential energy down to the stop
    altitude.  The loads take energy out (the apparent-mass weight and the frozen-density work
    are orders of magnitude smaller), so h beyond this is a runaway solution."""
    m = p[P.MP] + p[P.MB]
    if hasattr(start, "v_b"):  # a spatial deployment state (MODEL.md §11.4)
        kinetic = 0.5 * m * float(start.v_b @ start.v_b)
        top = max(start.r_p[1], start.r_b[1])
    else:
        kinetic = 0.5 * m * (start.vx**2 + start.vy**2)
        top = max(start.q[1], start.y_b)
    drop = top - scenario.simulation.stop_altitude
    return h0 + 2.0 * (kinetic + m * p[P.G] * drop) + 1.0


@dataclass(frozen=True)
class Limits:
    """What counts as a runaway solution: checked after every step."""

    max_energy: float  # J, the Jacobi function's ceiling (:func:`energy_ceiling`)
    max_drift: float = math.inf  # m, |A − C| − lc of a rigid riser


def closest_approach(a: _Step, b: _Step) -> tuple[float, float]:
    """(τ, |Δ(τ)|): the smallest riser length inside a step, from the cubic Hermite
    interpolant of the vector Δ = A − C and its rate at both ends (32 intervals, then a
    golden-section search in the best two).  The probe ends with Δ and its rate, two
    components each in the plane and three in space."""
    h = b.t - a.t
    s, e = a.probe, b.probe
    n = (len(s) - DELTA) // 2

    def length(tau: float) -> float:
        total = 0.0
        for k in range(DELTA, DELTA + n):
            x, _ = cubic_hermite(tau, h, s[k], s[k + n], e[k], e[k + n])
            total += x * x
        return math.sqrt(total)

    taus = np.linspace(0.0, h, 33)
    k = int(np.argmin([length(tau) for tau in taus]))
    lo, hi = taus[max(k - 1, 0)], taus[min(k + 1, 32)]
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(40):
        m1, m2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if length(m1) < length(m2):
            hi = m2
        else:
            lo = m1
    tau = 0.5 * (lo + hi)
    return float(tau), length(tau)


# ---------------------------------------------------------------------------------- the descent
@dataclass(slots=True)
class _Step:
    """A step end as the driver keeps it: the state, its probe and the work W so far."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray | None
    probe: tuple
    work: float = 0.0

    @property
    def y(self) -> float:
        return self.probe[Y]


@dataclass
class Descent:
    """Samples of one descent: ``rows`` has the time first, the model's sample columns, then
    the work W (J); ``fine`` the opening's fine series {"t", "tension"} (or None)."""

    rows: np.ndarray
    reached_stop: bool
    stats: dict
    events: dict
    fine: dict | None = None
    #: rows_at(t_end, step) -> raw rows as ``rows`` at t_d + k·step and t_end (the engine's
    #: state there, :class:`~crosscheck.backends.stepping.Checkpoints`)
    rows_at: Callable[[float, float], np.ndarray] | None = None


@dataclass
class _Progress:
    """The state of a descent between steps (the post-step function's memory)."""

    mark: int = 0  # index of the next mark to reach
    prev: _Step | None = None  # the last accepted step end
    run_start: bool = True  # the next post-step call is a run's initial state
    event: str | None = None  # "stop" or "switch": why a run stopped early
    event_step: _Step | None = None  # the step end past the event
    fail: tuple[float, str] | None = None
    error: Exception | None = None  # raised in the post-step function
    design: dict | None = None
    steps: int = 0
    runs: int = 0
    offset: float = 0.0  # largest |step end − sample time| at a sample, s
    drift: float = 0.0  # largest |drift| at a step end, m
    switches: list = field(default_factory=list)
    fine_t: list = field(default_factory=list)
    fine_tension: list = field(default_factory=list)


class _Quiet:
    """Silence Exudyn's console output (its failure hints): our errors are one line."""

    def __init__(self, exu):
        self.config = exu.config

    def __enter__(self):
        self.saved = self.config.printToConsole
        self.config.printToConsole = False

    def __exit__(self, *exc):
        self.config.printToConsole = self.saved


def explicit_resolution(name, start, p, simulation, settings, stability) -> Resolution:
    """exudyn-tree's steps, in the plane and in space: DOPRI5 controls its own, up to
    ``step_size``; a fixed-step Runge–Kutta method takes the plan's, within its stable step
    for the riser's axial rates (``stability``: the methods' stability regions, refused in
    one line when the riser is beyond their reach)."""
    if settings.integrator == "DOPRI5":
        return Resolution(coarse=settings.step_size)
    method = stability[settings.integrator]
    stable = stable_step(p, method, settings.stability_fraction)
    require_stable_step(name, p, stable, method)
    return Resolution.of_settings(start.time, p, simulation, settings, stable_step=stable)


def simulation_settings(exu, solver_type):
    """Settings common to both Exudyn backends: fixed steps, no files, no step adaptation
    (a reduced step would move samples off their times; a Newton failure is an error)."""
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.solverType = solver_type
    ti.verboseMode = 0
    ti.stepInformation = 0
    ti.adaptiveStep = False
    ti.automaticStepSize = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 1e30
    ss.show.statistics = False
    return ss


class _Redo:
    """The driver as the stepping layer's engine (:class:`~..stepping.FixedStepEngine`):
    a snapshot is a step end, and every advance a fresh step from the current one
    (:meth:`Driver.step_from`)."""

    def __init__(self, driver: Driver, at: _Step):
        self.driver, self.at = driver, at

    def snapshot(self) -> _Step:
        return self.at

    def restore(self, snap: _Step) -> None:
        self.at = snap

    def advance(self, h: float) -> None:
        self.at = self.driver.step_from(self.at, h)

    @staticmethod
    def probe_of(step: _Step) -> Probe:
        return Probe(step.t, step.probe[Y], step.probe[VY], step.probe[G])

    def probe(self) -> Probe:
        return self.probe_of(self.at)


class _Rows(_Redo):
    """The driver as :class:`~..stepping.Checkpoints`' engine after the descent: a kept
    state is (step end, the riser's side); resumed, the run's parameters are its segment's."""

    def resume(self, snap: tuple[_Step, bool | None], t: float) -> None:
        self.at, taut = snap
        self.driver.taut = taut
        self.driver._configure(self.at.t, t)

    def row(self, t: float) -> np.ndarray:
        return self.driver.raw_row(t, self.at)


class Driver:
    """Steps an assembled model from deployment to the stop (see the module docstring).

    ``model`` has ``mbs``; ``p_run``, the parameter array its user functions read (set per
    run); ``p``, the packed parameters with every switch on AUTO (for samples);
    ``probe(t, q, v)`` (:func:`~.kernels.body_probe`'s tuple, with ``p_run``);
    ``sample(t, q, v) -> row`` at the system's current state and, for adaptive steps,
    ``sample_state(t, q, v, a) -> row``; ``tension_column``, the row's tension.
    """

    def __init__(self, name, model, exu, ss, solver_class, start, simulation, resolution, limits):
        self.name, self.model, self.exu, self.ss = name, model, exu, ss
        self.solver_class = solver_class
        self.t0, self.sim, self.limits = start.time, simulation, limits
        self.adaptive = bool(ss.timeIntegration.automaticStepSize)
        self.plan = StepPlan(start.time, simulation, resolution, model.p, self.adaptive)
        self._times, self._kinds = self.plan.times.tolist(), self.plan.kinds.tolist()
        self.h_max = resolution.coarse
        self.elastic = model.p[P.ELASTIC] != 0.0
        self.taut = bool(taut_at(start.d, start.d_dot, model.p)) if self.elastic else None
        self.rows: list[np.ndarray] = []
        self.st = _Progress()
        self.stats: dict = {"solver_steps": 0}
        self._solver = solver_class()
        self._single = solver_class()
        self.kept = Checkpoints(
            self.plan.fine_until, simulation.output_step, self.plan.step_at, model.p
        )

    # ------------------------------------------------------------------ bookkeeping
    def _tol(self, h: float) -> float:
        return 1e-10 * max(1.0, abs(self.t0)) if self.adaptive else MARK_TOLERANCE * h

    def _configure(self, t_a: float, t_b: float) -> None:
        """The run's parameters: the inflation's phase at its midpoint, the riser's mode."""
        m = self.model
        m.p_run[:] = segment_parameters(m.p, 0.5 * (t_a + t_b), self.taut)

    def _emit(self, t: float, step: _Step) -> np.ndarray:
        row = self.model.sample(t, step.q, step.v)
        self.rows.append(np.concatenate(([t], row, [step.work])))
        return row

    def raw_row(self, t: float, step: _Step) -> np.ndarray:
        """A row as :meth:`_emit` writes it, of the system's current state (``step``'s)."""
        return np.concatenate(([t], self.model.sample(t, step.q, step.v), [step.work]))

    def _keep(self, step: _Step, h: float, force: bool = False) -> None:
        """Keep the step end for the table's rows (:class:`~..stepping.Checkpoints`), at
        its mark's time when it is on one (as its sample is written)."""
        t = step.t
        if not self.kept.wants(t, force):
            return
        times, tol = self.plan.times, self._tol(h)
        i = int(np.searchsorted(times, t))
        for k in (i - 1, i):
            if 0 <= k < len(times) and abs(times[k] - t) <= tol:
                t = float(times[k])
                break
        if self.kept.times and t < self.kept.times[-1]:
            t = self.kept.times[-1]
        row = self.raw_row(t, step) if self.kept.wants_row(force) else None
        self.kept.add(t, (step, self.taut), row)

    def _emit_interpolated(self, a: _Step, b: _Step, t_until: float) -> None:
        """Samples and fine-series times strictly inside (a.t, t_until), interpolated."""
        st, span = self.st, b.t - a.t
        tol = self._tol(span)
        while True:
            tk = self.t0 + len(self.rows) * self.sim.output_step
            tf = (
                self.plan.fine_times[len(st.fine_t)]
                if self.plan.fine_times is not None and len(st.fine_t) < len(self.plan.fine_times)
                else math.inf
            )
            tn = min(tk, tf)
            if tn >= t_until - tol:
                return
            tau = tn - a.t
            q, v, acc = quintic_hermite(tau, span, a.q, a.v, a.a, b.q, b.v, b.a)
            row = self.model.sample_state(tn, q, v, acc)
            if tn == tf:
                st.fine_t.append(tn)
                st.fine_tension.append(row[self.model.tension_column])
            if tn == tk:
                w, _ = cubic_hermite(tau, span, a.work, a.probe[POWER], b.work, b.probe[POWER])
                self.rows.append(np.concatenate(([tk], row, [w])))

    def _first_marks(self, step: _Step) -> None:
        """The deployment's sample (and fine-series point) of an adaptive run."""
        row = self._emit(self.t0, step)
        if self.plan.fine_times is not None:
            self.st.fine_t.append(self.t0)
            self.st.fine_tension.append(row[self.model.tension_column])

    def _marks_at(self, step: _Step, h: float, run_start: bool) -> None:
        """Process the marks at this step end: samples, fine-series times.

        A breakpoint's marks wait for the next run's start, so that their rows show the
        values just after it (right-continuous; the constraint's force and the accelerations
        come from the system in the new run's parameters)."""
        st, times = self.st, self._times
        if self.adaptive:
            return
        tol = MARK_TOLERANCE * h
        while st.mark < len(times) and times[st.mark] <= step.t + tol:
            tm, kind = times[st.mark], self._kinds[st.mark]
            if abs(tm - step.t) > tol:
                raise BackendError(
                    f"{self.name}: a step end at t = {step.t:.9g} s missed the mark at "
                    f"t = {tm:.9g} s"
                )
            if kind & BREAK and not run_start:
                self._filling_left_limit(step, tm, tol)
                return
            row = None
            if kind & SAMPLE:
                st.offset = max(st.offset, abs(step.t - tm))
                row = self._emit(tm, step)
            if kind & FINE:
                if row is None:
                    row = self.model.sample(tm, step.q, step.v)
                st.fine_t.append(tm)
                st.fine_tension.append(row[self.model.tension_column])
            st.mark += 1

    def _filling_left_limit(self, step: _Step, tm: float, tol: float) -> None:
        """At the end of the filling, the tension of the run that ends there (the filling's
        law): the opening load is this left limit, the largest value before the tension drops
        with ∂M_a/∂t; it joins the fine series just before t_d + t_f."""
        p = self.model.p
        if self.plan.fine_times is None or p[P.INFLATION] == 0.0:
            return
        if abs(tm - (self.t0 + p[P.FILL_TIME])) > tol:
            return
        row = self.model.sample(tm, step.q, step.v)
        self.st.fine_t.append(float(np.nextafter(tm, -np.inf)))
        self.st.fine_tension.append(row[self.model.tension_column])

    def _step_end(self, t: float, sd) -> _Step:
        q = sd.GetODE2Coordinates()
        v = sd.GetODE2Coordinates_t()
        a = sd.GetODE2Coordinates_tt() if self.adaptive else None
        return _Step(t, q, v, a, self.model.probe(t, q, v))

    def _work_to(self, prev: _Step, here: _Step) -> float:
        """W at ``here`` from ``prev``: trapezoid on fixed steps, Simpson on adaptive ones
        (with the power at the quintic interpolant's midpoint)."""
        h = here.t - prev.t
        p0, p1 = prev.probe[POWER], here.probe[POWER]
        if not self.adaptive or prev.a is None or here.a is None:
            return prev.work + 0.5 * h * (p0 + p1)
        q, v, _ = quintic_hermite(0.5 * h, h, prev.q, prev.v, prev.a, here.q, here.v, here.a)
        pm = self.model.probe(prev.t + 0.5 * h, q, v)[POWER]
        return prev.work + h * (p0 + 4.0 * pm + p1) / 6.0

    def _check(self, step: _Step) -> str | None:
        """The failure a step end shows, or None."""
        pr = step.probe
        if not pr[FINITE]:
            return "NaN: the state is not finite (the solution diverged)"
        if pr[ENERGY] > self.limits.max_energy:
            return (
                f"runaway solution: the energy {pr[ENERGY]:.3g} J exceeds "
                f"{self.limits.max_energy:.3g} J (step too large?)"
            )
        if abs(pr[DRIFT]) > self.limits.max_drift:
            return f"riser drift {pr[DRIFT]:.3g} m exceeds max_drift {self.limits.max_drift:g} m"
        return None

    def _closing(self, prev: _Step, here: _Step) -> float | None:
        """The time at which the riser is shorter than 1e-3·lc within this step, or None."""
        if not self.elastic:
            return None
        limit = MIN_LENGTH_FRACTION * self.model.p[P.LC]
        if here.probe[D] < limit:
            return here.t
        if prev.probe[D_DOT] < 0.0 and here.probe[D_DOT] > 0.0:  # a minimum inside
            tau, d_min = closest_approach(prev, here)
            if d_min < limit:
                return prev.t + tau
        return None

    def _switched(self, here: _Step) -> bool:
        """Whether the riser's switching function has left the run's side at ``here``."""
        if not self.elastic:
            return False
        g = here.probe[G]
        return g <= 0.0 if self.taut else g > 0.0

    def _design(self, prev: _Step, here: _Step) -> None:
        """The design altitude's crossing inside the step prev → here
        (:func:`~crosscheck.backends.stepping.design_crossing`)."""
        if self.st.design is None:
            speeds = prev.probe[SPEED], here.probe[SPEED]
            self.st.design = design_crossing(
                _Redo.probe_of(prev), _Redo.probe_of(here), speeds, self.model.p[P.DESIGN_ALTITUDE]
            )

    # ------------------------------------------------------------------ the post-step function
    def _post(self, mbs, t) -> bool:
        """Exudyn's post-step user function: checks, events, marks; False stops the run.

        Exudyn reports an exception raised here only as a failed solve: it is kept and
        raised again once the run has returned."""
        try:
            return self._after_step(mbs, t)
        except Exception as exc:  # noqa: BLE001 - raised again by _run
            self.st.error = exc
            return False

    def _after_step(self, mbs, t) -> bool:
        st = self.st
        here = self._step_end(t, mbs.systemData)
        problem = self._check(here)
        if problem:
            st.fail = (t, problem)
            return False
        if st.run_start:
            st.run_start = False
            if st.prev is not None:
                here.work = st.prev.work
            if self.adaptive and hasattr(self.model, "accelerations"):
                here.a = self.model.accelerations()  # the new run's (right-continuous) q̈
            st.prev = here
            if self.adaptive and not self.rows:
                self._first_marks(here)  # deployment: the first sample
            self._marks_at(here, self.h_run, run_start=True)
            self._keep(here, self.h_run, force=True)  # a segment's start (right-continuous)
            return True
        prev = st.prev
        if t <= prev.t:
            return True
        here.work = self._work_to(prev, here)
        closing = self._closing(prev, here)
        if closing is not None:
            st.fail = (
                closing,
                "the riser's length fell below 1e-3 of its unstretched length: the bodies "
                "close on each other",
            )
            return False
        if here.y <= self.sim.stop_altitude:
            st.event, st.event_step = "stop", here
            return False
        if self._switched(here):
            st.event, st.event_step = "switch", here
            return False
        st.steps += 1
        st.drift = max(st.drift, abs(here.probe[DRIFT]))
        self._design(prev, here)
        if self.adaptive:
            self._emit_interpolated(prev, here, t)
        self._marks_at(here, self.h_run, run_start=False)
        self._keep(here, self.h_run)
        st.prev = here
        return True

    # ------------------------------------------------------------------ runs and single steps
    def _set_state(self, step: _Step) -> None:
        sd, cfg = self.model.mbs.systemData, self.exu.ConfigurationType.Initial
        sd.SetODE2Coordinates(step.q, configuration=cfg)
        sd.SetODE2Coordinates_t(step.v, configuration=cfg)

    def _solve(self, solver, t_a: float, t_b: float, n: int) -> tuple[bool, str]:
        ti = self.ss.timeIntegration
        ti.startTime, ti.endTime, ti.numberOfSteps = t_a, t_b, n
        why = ""
        try:
            ok = solver.SolveSystem(self.model.mbs, self.ss)
        except Exception as err:  # noqa: BLE001 - Exudyn raises several types
            ok, why = False, (str(err).strip().splitlines() or [""])[-1]
        return ok, why

    def _run(self, t_a: float, t_b: float, n: int) -> bool:
        """One run of n steps from the current start state; False when it stopped early."""
        st, mbs = self.st, self.model.mbs
        self._configure(t_a, t_b)
        self.h_run = (t_b - t_a) / n
        if hasattr(self.model, "tune"):  # the model's settings for this run's step
            self.model.tune(self.ss, self.h_run, self.h_max)
        st.run_start, st.event = True, None
        st.runs += 1
        mbs.SetPostStepUserFunction(self._post)
        try:
            ok, why = self._solve(self._solver, t_a, t_b, n)
        finally:
            mbs.SetPostStepUserFunction(0)
        self._add_stats(self._solver)
        if st.error is not None:
            raise st.error
        if st.fail:
            t, problem = st.fail
            raise BackendError(f"{self.name}: {problem} at t = {t:.6g} s")
        if st.event:
            return False
        if not ok:
            reason = _failure_reason(self._solver, why, mbs)
            hint = " (try a smaller step_size)" if reason.startswith("Newton") else ""
            raise BackendError(
                f"{self.name}: {reason} at t = {self._solver.it.currentTime:.6g} s with step "
                f"{self.h_run:.3g} s{hint}"
            )
        return True

    def step_from(self, prev: _Step, tau: float) -> _Step:
        """One step of length τ from the state ``prev`` (a fresh start of the solver there,
        in the current run's parameters)."""
        ti = self.ss.timeIntegration
        adaptive = ti.automaticStepSize
        ti.automaticStepSize = False
        self._set_state(prev)
        try:
            ok, _ = self._solve(self._single, prev.t, prev.t + tau, 1)
        finally:
            ti.automaticStepSize = adaptive
        sd = self.model.mbs.systemData
        q, v = np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())
        if not ok or not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise BackendError(
                f"{self.name}: {_failure_reason(self._single, '', self.model.mbs)} in the step "
                f"of {tau:.3g} s from t = {prev.t:.6g} s"
            )
        a = np.array(sd.GetODE2Coordinates_tt())
        step = _Step(prev.t + tau, q, v, a, self.model.probe(prev.t + tau, q, v))
        step.work = self._work_to(prev, step)
        return step

    def _add_stats(self, solver) -> None:
        it = solver.it
        self.stats["solver_steps"] += int(it.currentStepIndex)
        if it.newtonStepsCount:
            for key, value in (
                ("newton_iterations", it.newtonStepsCount),
                ("jacobians", it.newtonJacobiCount),
            ):
                self.stats[key] = self.stats.get(key, 0) + int(value)

    def _locate_switch(self, prev: _Step, cross: _Step) -> tuple[_Step, bool]:
        """(the state just past the riser's switch inside the step prev → cross, True):
        :func:`~crosscheck.backends.stepping.locate_switch`, each trial a fresh step from
        ``prev``; ``prev`` itself when the run started on the switch; (the step redone,
        False) when a fresh start shows no switch.  The system is left in the returned
        state."""
        redo = _Redo(self, prev)
        t = locate_switch(redo, prev, cross.t - prev.t, self.taut)
        if t is None:
            return redo.at, False  # redone from a fresh start, the step shows no switch
        return redo.at, True

    def _stop_step(self, prev: _Step, cross: _Step) -> tuple[_Step, int]:
        """The stop state: the crossing step repeated from its start with length τ,
        y_b(τ) = stop (:func:`~crosscheck.backends.stepping.land`)."""
        redo = _Redo(self, prev)
        stop = self.sim.stop_altitude
        iterations = land(redo, prev, redo.probe_of(prev), redo.probe_of(cross), stop, self.name)
        return redo.at, iterations

    # ------------------------------------------------------------------ the whole descent
    def descend(self) -> Descent:
        """Run from deployment to the stop altitude or ``max_time``, sampling every output step."""
        st, plan = self.st, self.plan
        t, t_end = self.t0, self.t0 + self.sim.max_time
        reached = False
        with _Quiet(self.exu):
            while True:
                tol = 1e-10 * max(1.0, abs(t))
                t_b, n = plan.next_run(t, tol)
                if n == 0 or t >= t_end - tol:
                    break
                if st.prev is not None:
                    self._set_state(st.prev)
                if self._run(t, t_b, n):
                    t = st.prev.t
                    continue
                prev, cross = st.prev, st.event_step
                if st.event == "stop":
                    final, iterations = self._stop_step(prev, cross)
                    self.stats["stop_iterations"] = iterations
                    self._design(prev, final)
                    if self.adaptive:
                        self._emit_interpolated(prev, final, final.t)
                    st.prev, reached = final, True
                    break
                # a riser switch inside the step prev → cross
                at, switched = self._locate_switch(prev, cross)
                again = st.switches and at.t - st.switches[-1]["t"] <= SWITCH_TOLERANCE
                if switched and again:
                    raise BackendError(
                        f"{self.name}: the riser chatters between taut and slack at "
                        f"t = {at.t:.6g} s"
                    )
                if switched:
                    self.taut = not self.taut
                    st.switches.append({"t": at.t, "state": "taut" if self.taut else "slack"})
                if at is not prev:  # its marks wait for the next run, in the new mode
                    st.steps += 1
                    self._design(prev, at)
                    if self.adaptive:
                        self._emit_interpolated(prev, at, at.t)
                st.prev = at
                t = at.t
        return self._finish(reached)

    def _finish(self, reached: bool) -> Descent:
        st = self.st
        final, dt = st.prev, self.sim.output_step
        if final is None or not self.rows or self.rows[0][0] != self.t0:
            raise BackendError(f"{self.name}: no sample at the deployment time {self.t0:.6g} s")
        tol = self._tol(self.h_max)
        k = round((final.t - self.t0) / dt)
        on_sample = abs(final.t - self.t0 - k * dt) <= tol and k == len(self.rows)
        if on_sample or abs(self.rows[-1][0] - final.t) > tol:
            self._emit(self.t0 + k * dt if on_sample else final.t, final)
        expected = math.floor((final.t - self.t0) / dt + 1e-6) + 1
        if len(self.rows) < expected:
            raise BackendError(
                f"{self.name}: {len(self.rows)} samples up to t = {final.t:.6g} s, expected "
                f"{expected}: a step end missed its sample time"
            )
        stats = {
            **self.stats,
            "step_size": self.h_max,
            "adaptive": self.adaptive,
            "steps": st.steps,
            "runs": st.runs,
            "max_sample_time_offset": st.offset,
            "max_step_drift": st.drift,
            "kept_states": len(self.kept.times),  # for the table's rows (Checkpoints)
        }
        events = {"design_altitude": st.design} if st.design else {}
        if self.elastic:
            events["riser_switches"] = st.switches[:1000]
            stats["riser_switches"] = len(st.switches)
        fine = None
        if st.fine_t:
            fine = {"t": np.array(st.fine_t), "tension": np.array(st.fine_tension)}
        return Descent(
            rows=np.array(self.rows),
            reached_stop=reached,
            stats=stats,
            events=events,
            fine=fine,
            rows_at=self.rows_at,
        )

    def rows_at(self, t_end: float, step: float) -> np.ndarray:
        """Raw rows at t_d + k·step and t_end, the engine's state resumed from the kept
        step ends (:meth:`~..stepping.Checkpoints.rows_at`)."""
        with _Quiet(self.exu):
            return self.kept.rows_at(_Rows(self, None), t_end, step)


def _failure_reason(solver, why: str, mbs=None) -> str:
    """One line on why an Exudyn solve failed, NaN first (it also makes Newton fail)."""
    conv = solver.conv
    state_finite = True
    if mbs is not None:
        sd = mbs.systemData
        state_finite = all(
            np.isfinite(np.asarray(x)).all()
            for x in (
                sd.GetODE2Coordinates(),
                sd.GetODE2Coordinates_t(),
                sd.GetODE2Coordinates_tt(),
            )
        )
    if not state_finite or not math.isfinite(getattr(conv, "residual", 0.0)):
        return "NaN: the state or the residual is not finite (the loads or the solution)"
    if getattr(conv, "linearSolverFailed", False):
        return "the linear solver failed (singular system)"
    if getattr(conv, "massMatrixNotInvertible", False):
        return "the mass matrix is not invertible"
    if solver.it.newtonStepsCount and not getattr(conv, "newtonConverged", True):
        return "Newton's method did not converge"
    return f"the solver failed{': ' + why if why else ''}"
