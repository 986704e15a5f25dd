"""The step loop of the ``mujoco`` backend: fixed steps to the stop, samples on step ends.

One loop for both models, the planar :class:`~.model.MujocoModel` and the spatial
:class:`~.spatial_model.SpatialMujocoModel`: it reads the state through the model's layout
(``Y_B``, ``VY_B``, ``speed_and_rate``, ``speed_b``) and nothing else of it.

The steps are the stepping layer's (:mod:`crosscheck.backends.stepping`, a split
:class:`~crosscheck.backends.stepping.StepPlan`): output_step / k (k the smallest whole
number with a step not above the largest allowed), so that every sample at
t_d + i·output_step is a step end; a time breakpoint of the physics (the end of the filling,
a gust's start and end: :func:`~crosscheck.physics.params.time_breakpoints`) splits the step
it falls in, so that a step boundary lies on it; the elastic riser's taut/slack switches are
located by repeating the step from its start with its length solved for
(:func:`~crosscheck.backends.stepping.locate_switch`, Illinois on the shared switching
function :func:`~crosscheck.physics.riser.switch_value`), and the segment after it runs in
the new mode; the last step lands on the stop altitude exactly
(:func:`~crosscheck.backends.stepping.land`: the crossing step repeated from its start with
its length found by Newton's method on y_b(τ) = stop, starting from the root of the step's
cubic Hermite interpolant).  After a breakpoint or a switch the
physics is told the new segment's side (``INFLATION_PHASE``, ``RISER_MODE``), so every
evaluation inside a step uses one smooth branch and RK4 keeps its order.

The states the table's extra rows start from are kept as the loop runs (every step end over
the opening window, one an output step elsewhere, both sides of a segment's start:
:class:`~crosscheck.backends.stepping.Checkpoints`); ``Descent.rows_at`` steps on from them.

Loud failures (one-line :class:`~crosscheck.errors.BackendError`): a state that is not finite,
a speed above 10 km/s or an angular rate above 10⁴ rad/s (divergence), a rigid riser's drift
beyond ``max_drift``, the elastic riser's bodies closing on each other (d < 10⁻³ lc after a
step, or at a closest approach inside one, from the step's cubic Hermite interpolant of d).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ... import deadline
from ...errors import BackendError
from ...events import opening_window
from ...physics import params as P
from ...physics.riser import closing_on_each_other, switch_value, taut_at
from ...physics.switching import segment_parameters
from ..interpolation import cubic_hermite
from ..stepping import (
    Checkpoints,
    Probe,
    Resolution,
    StepPlan,
    design_crossing,
    land,
    locate_switch,
    steps_per_interval,
)

MAX_SPEED = 1.0e4  # m/s: beyond this the solution has diverged (the descent starts near 300)
MAX_RATE = 1.0e4  # rad/s: likewise for the angular rates
DEADLINE_EVERY = 500  # steps between deadline checks


@dataclass
class Descent:
    """The samples of one descent.

    ``rows``: t, qpos, qvel, tension, work, d, ḋ per row (the model's qpos and qvel: 6 and 6
    in the plane, 14 and 12 with free joints).
    """

    rows: np.ndarray
    reached_stop: bool
    stats: dict
    events: dict
    fine: dict | None = None
    switches: list = field(default_factory=list)
    #: rows_at(t_end, step) -> raw rows as ``rows`` at t_d + k·step and t_end (the engine's
    #: state there, :class:`~crosscheck.backends.stepping.Checkpoints`)
    rows_at: Callable[[float, float], np.ndarray] | None = None


class _Run:
    """The loop's state: the model, the packed parameters of the current segment, the rows."""

    def __init__(self, name, model, start, p, simulation, step, max_drift):
        self.name, self.model, self.p = name, model, p
        self.pp = model.p  # the array the kernels read: the segment's switches are set in it
        self.t0, self.sim = start.time, simulation
        self.h = simulation.output_step / steps_per_interval(simulation.output_step, step)
        self.max_drift = max_drift
        self.elastic = p[P.ELASTIC] != 0.0
        self.taut = bool(taut_at(start.d, start.d_dot, p)) if self.elastic else None
        self.window = (
            self.t0 + opening_window(p)
            if (p[P.INFLATION] != 0.0 or p[P.ELASTIC] != 0.0)
            else -math.inf
        )
        self.rows, self.fine_t, self.fine_T, self.switches = [], [], [], []
        self.events, self.steps, self.repeats, self.drift = {}, 0, 0, 0.0

    # ------------------------------------------------------------------ helpers
    def segment(self, t: float) -> None:
        """Tell the physics which side of each switch the segment starting at t is on."""
        self.pp[:] = segment_parameters(self.p, t, self.taut)

    def row(self, t_row: float) -> np.ndarray:
        """The raw row of the current (settled) state, labelled ``t_row``."""
        m = self.model
        d, d_dot = m.riser()
        return np.concatenate(([t_row], m.state(), [m.tension(), m.work, d, d_dot]))

    def emit(self, t_row: float) -> None:
        self.rows.append(self.row(t_row))

    def keep(self, kept: Checkpoints, force: bool = False) -> None:
        """Keep the current state for the table's rows (with the riser's side)."""
        t = self.model.d.time
        if kept.wants(t, force):
            row = self.row(t) if kept.wants_row(force) else None
            kept.add(t, (self.model.snapshot(), self.taut), row)

    def resume(self, snap, t: float) -> None:
        """Back to a kept state, in its segment's mode (:class:`~..stepping.Checkpoints`)."""
        state, self.taut = snap
        self.segment(state[0])
        self.model.restore(state)

    def record_fine(self) -> None:
        t = self.model.d.time
        if t <= self.window:
            self.fine_t.append(t)
            self.fine_T.append(self.model.tension())

    def fail(self, what: str) -> None:
        raise BackendError(
            f"{self.name}: {what} at t = {self.model.d.time:.6g} s with step {self.h:.3g} s"
        )

    def check(self, prev_riser: tuple[float, float], step: float):
        """The loud failures after a step (see the module docstring); returns the state and
        (d, ḋ) at its end."""
        m = self.model
        state = m.state()
        if not math.isfinite(state.sum() + m.views[2].sum()):
            self.fail("NaN: the state is not finite (the solution diverged)")
        speed, rate = m.speed_and_rate(state)
        if speed > MAX_SPEED or rate > MAX_RATE:
            self.fail(
                f"diverged (speed above {MAX_SPEED:g} m/s or angular rate above "
                f"{MAX_RATE:g} rad/s); use a smaller solver.{self.name}.timestep"
            )
        riser = d, d_dot = m.riser()
        if not self.elastic:
            drift = abs(d - self.p[P.LC])
            self.drift = max(self.drift, drift)
            if drift > self.max_drift:
                self.fail(
                    f"the riser's length drifts by {drift:.3g} m > max_drift {self.max_drift:g} m "
                    f"(stiffen solver.{self.name}.solref_timeconst or solimp)"
                )
            return state, riser
        closing = closing_on_each_other(d, self.p)
        d0, v0 = prev_riser
        if not closing and v0 < 0.0 < d_dot:  # a closest approach inside the step
            s = np.linspace(0.0, 1.0, 65)
            closing = bool(
                np.min(cubic_hermite(s * step, step, d0, v0, d, d_dot)[0])
                < closing_threshold(self.p)
            )
        if closing:
            raise BackendError(
                f"{self.name}: the riser's length fell below 1e-3 of its unstretched length "
                f"at t = {m.d.time:.6g} s: the bodies close on each other"
            )
        return state, riser

    def switched(self, riser: tuple[float, float]) -> bool:
        g = switch_value(*riser, self.p)
        return g <= 0.0 if self.taut else g > 0.0

    # ------------------------------------------------------------------ the engine
    # (the stepping layer's FixedStepEngine: the locators redo a step from its start)
    def snapshot(self):
        return self.model.snapshot()

    def restore(self, snap) -> None:
        self.model.restore(snap)

    def advance(self, h: float) -> None:
        t = self.model.d.time
        self.model.advance(h, t + h)
        self.repeats += 1

    def probe(self) -> Probe:
        m = self.model
        s = m.state()
        g = switch_value(*m.riser(), self.p) if self.elastic else 0.0
        return Probe(m.d.time, s[m.Y_B], s[m.VY_B], g)

    def design_crossing(self, prev, s, t: float, h: float) -> None:
        """The design altitude's event inside the step from state ``prev`` at t to ``s``
        (:func:`~crosscheck.backends.stepping.design_crossing`)."""
        if "design_altitude" in self.events:
            return
        m = self.model
        speeds = m.speed_b(prev), m.speed_b(s)
        a, b = Probe(t, prev[m.Y_B], prev[m.VY_B]), Probe(t + h, s[m.Y_B], s[m.VY_B])
        event = design_crossing(a, b, speeds, self.p[P.DESIGN_ALTITUDE])
        if event is not None:
            self.events["design_altitude"] = event


def closing_threshold(p: np.ndarray) -> float:
    """The length below which the bodies close on each other, m (10⁻³ lc)."""
    from ...physics.riser import MIN_LENGTH_FRACTION

    return MIN_LENGTH_FRACTION * p[P.LC]


def descend(name, model, start, p, simulation, step: float, max_drift: float) -> Descent:
    """Run ``model`` from deployment to the stop altitude or ``max_time`` (module docstring).

    ``step`` is the largest step (s).  Returns the rows at t_d + i·output_step and the stop.
    """
    run = _Run(name, model, start, p, simulation, step, max_drift)
    t0, h0 = run.t0, run.h
    y_b, vy_b = model.Y_B, model.VY_B  # B's altitude and vertical velocity in the state
    plan = StepPlan(t0, simulation, Resolution(coarse=step), p, False, split_breakpoints=True)
    tol = 1e-9 * h0
    kept = Checkpoints(run.window, simulation.output_step, plan.step_at, p)
    run.segment(t0)
    model.install()
    try:
        model.settle()
        run.emit(t0)
        run.keep(kept, force=True)
        run.record_fine()
        t, reached = t0, False
        prev, prev_riser = model.state(), model.riser()
        for planned in plan:
            t_next = planned.t
            while t < t_next:  # one step; after a located switch, the rest of it
                if run.steps % DEADLINE_EVERY == 0:
                    deadline.check()
                t_end = t_next
                snap = model.snapshot()
                model.advance(t_end - t, t_end)
                run.steps += 1
                s, riser = run.check(prev_riser, t_end - t)
                new_segment = planned.at_break
                if run.elastic and run.switched(riser):
                    t_switch = locate_switch(run, snap, t_end - t, run.taut)
                    if t_switch is not None and t_switch <= t:
                        raise BackendError(
                            f"{name}: the riser chatters between taut and slack at t = {t:.6g} s"
                        )
                    if t_switch is not None:
                        t_end, new_segment = t_switch, True
                        run.taut = not run.taut
                        run.switches.append({"t": t_end, "state": "taut" if run.taut else "slack"})
                    s, riser = run.check(prev_riser, t_end - t)
                if s[y_b] <= simulation.stop_altitude:
                    a, b = Probe(t, prev[y_b], prev[vy_b]), Probe(t_end, s[y_b], s[vy_b])
                    land(run, snap, a, b, simulation.stop_altitude, name)
                    s, _ = run.check(prev_riser, model.d.time - t)
                    run.design_crossing(prev, s, t, model.d.time - t)
                    run.record_fine()
                    run.emit(model.d.time)
                    reached = True
                    break
                run.design_crossing(prev, s, t, t_end - t)
                # the fine series takes the left limit at a switching instant: the opening
                # load peaks at the end of the filling, where the inflation's force drops to 0
                run.record_fine()
                run.keep(kept)  # a breakpoint's left limit, before the new segment's
                if new_segment:  # a breakpoint or a switch: the next segment starts here
                    run.segment(t_end)
                    model.restart = True
                    model.settle()
                    run.keep(kept, force=True)
                t, prev, prev_riser = t_end, s, riser
            if reached:
                break
            if planned.sample > 0:
                run.emit(t0 + planned.sample * simulation.output_step)
        if not reached and run.rows[-1][0] < t - tol:
            run.emit(t)
    finally:
        model.uninstall()
    stats = {
        "steps": run.steps,
        "step": h0,
        "repeated_steps": run.repeats,
        "set_const_calls": model.set_const_calls,
        "kept_states": len(kept.times),  # for the table's rows (Checkpoints)
    }
    if not run.elastic:
        stats["riser_drift_max_m"] = run.drift
    fine = None
    if run.fine_t:
        fine = {"t": np.array(run.fine_t), "tension": np.array(run.fine_T)}

    def rows_at(t_end: float, step: float) -> np.ndarray:
        model.install()
        try:
            return kept.rows_at(run, t_end, step)
        finally:
            model.uninstall()

    return Descent(
        rows=np.array(run.rows),
        reached_stop=reached,
        stats=stats,
        events=run.events,
        fine=fine,
        switches=run.switches,
        rows_at=rows_at,
    )
