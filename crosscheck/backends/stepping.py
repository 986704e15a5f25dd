"""The fixed-step layer of the engines (exudyn, exudyn-tree, mujoco, pymunk), MODEL.md §10.

It owns what every fixed-step descent shares; each engine keeps only its own physics and
its solver's calls.

- The step plan (:class:`StepPlan`).  A fixed-step descent's step ends include every output
  sample and, for Exudyn, the fine series' times over the opening
  (:func:`crosscheck.events.opening_window`, on the adaptive backends' grid,
  :func:`~crosscheck.backends.base.opening_series`); the breakpoints where the right-hand side
  jumps or kinks (:func:`crosscheck.physics.params.time_breakpoints`: the end of the filling,
  a gust's edges) are step ends as well.  These are the *marks* of a plan; between two marks
  the steps are equal and no longer than the :class:`Resolution` allows there (finer over the
  opening window, and while an elastic riser's axial transient lasts).  Exudyn solves each
  run of equal intervals at once (:meth:`StepPlan.next_run`, breakpoints as marks); MuJoCo
  and pymunk take the plan's steps one by one (iterating the plan, the breakpoint splitting
  the step it falls in, so that the steps of an output interval stay equal).
- The step's length (:func:`stable_step`): the largest step whose amplification of the
  riser's damped axial mode, both of its rates √(k/μ) and c/μ, stays inside the engine's
  integrator's stability region (issue 32 item 3: a heavy damper is a fast real rate).
- Events between two step ends, located on the engine's own solution: the riser's taut/slack
  switch (:func:`locate_switch`, the one Illinois locator :func:`crosscheck.locator.illinois`
  over fresh steps from the step's start) and the stop altitude (:func:`land`, Newton's method
  on the step's length, started from the interpolant's crossing).  The design altitude's
  crossing (:func:`design_crossing`) is the same locator's on the step's cubic Hermite
  interpolant of B's altitude, which is all it needs (an event, not a state to go on from).

An engine gives the locators the small protocol :class:`FixedStepEngine`: take and restore a
snapshot, advance by h, read the probed quantities (:class:`Probe`).  A located event is as
accurate as the engine's own step of length τ (no interpolation error), to the locator's
bracket (:data:`SWITCH_RTOL`).

- The table's rows between the samples (issue 30: a row at each event, the opening written
  finely, :class:`~crosscheck.backends.base.EventRows`): :class:`Checkpoints` keeps states
  while the engine runs and, afterwards, steps the engine on from the last one before each
  requested time (:class:`RowEngine`: the protocol, with ``resume`` in the kept state's
  mode and ``row``), which makes every fixed-step engine's ``RawSolution.rows_at``.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from ..errors import BackendError, NotApplicableError
from ..events import opening_window
from ..locator import illinois
from ..physics import params as P
from ..physics.inflation import filled_from
from ..physics.riser import axial_frequency, damping_ratio, reduced_mass
from .base import FINE_SAMPLES
from .interpolation import cubic_hermite

MARK_MERGE = 0.25  # a fine-series time closer than this (in fine spacings) to another mark goes
SAMPLE, FINE, BREAK, END = 1, 2, 4, 8  # kinds of mark (bits)
MARK_TOLERANCE = 1e-3  # steps: the largest distance of a fixed step's end from its mark
SNAP = 1e-9  # steps: a breakpoint this close to a step end is that step end (split plans)
STOP_TOLERANCE = 1e-9  # m: the last row's B altitude against stop_altitude
SWITCH_RTOL = 1e-12  # a located riser switch's bracket, relative to max(1, |t|) (s)
INTERPOLANT_RTOL = 1e-14  # a crossing of an interpolant (cheap to evaluate): as integrate's


def steps_per_interval(length: float, step: float) -> int:
    """The smallest whole number of equal steps not longer than ``step`` over ``length``
    (at least 1; a ratio within 1e-12 above a whole number counts as that number)."""
    return max(1, math.ceil(length / step * (1.0 - 1e-12)))


def riser_transient_end(t0: float, p: np.ndarray, decay: float) -> float:
    """When the riser's axial transient has decayed by e^−``decay`` (s, scenario clock): the
    opening window and ``decay`` time constants 2μ/c of the riser's own damping (the loads
    damp it too, so this is an upper bound); +inf without damping."""
    if p[P.ELASTIC] == 0.0:
        return -math.inf
    if p[P.RISER_C] == 0.0:
        return math.inf
    return t0 + opening_window(p) + decay * 2.0 * reduced_mass(p) / p[P.RISER_C]


@dataclass(frozen=True)
class Resolution:
    """The largest step (s) in each stretch of a descent (fixed steps), or the largest step
    of an adaptive method (``coarse``).

    ``opening`` holds over the opening window (:func:`crosscheck.events.opening_window`) and
    ``riser`` until the time ``riser_until`` (the riser's axial transient); each stretch's
    step is the smallest that applies.  The step used between two marks is their distance
    over the smallest whole number of steps that keeps within it.
    """

    coarse: float
    opening: float = math.inf
    riser: float = math.inf
    riser_until: float = -math.inf  # s, on the scenario's clock

    @classmethod
    def of(
        cls,
        t0,
        p,
        simulation,
        coarse,
        opening,
        steps_per_period,
        decay,
        stable_step=math.inf,
        phase_error=math.inf,
    ):
        """The resolution of a descent from t0: ``coarse`` (at most ``stable_step``, the
        method's stable step for an elastic riser, :func:`stable_step`), ``opening`` over the
        opening window, and until the riser's transient has decayed
        (:func:`riser_transient_end`) at most 2π/(ω·``steps_per_period``) and the step h
        whose phase error (ωh)²/12 per radian, a second-order method's, adds up to
        ``phase_error`` (rad) over the ω·T radians of the transient (T to its end, at most
        ``max_time``)."""
        omega = axial_frequency(p)
        if omega == 0.0:
            return cls(coarse=coarse, opening=opening)
        until = riser_transient_end(t0, p, decay)
        span = min(until, t0 + simulation.max_time) - t0
        riser = min(
            2.0 * math.pi / (omega * steps_per_period),
            math.sqrt(12.0 * phase_error / (omega**3 * span)),
        )
        return cls(coarse=min(coarse, stable_step), opening=opening, riser=riser, riser_until=until)

    @classmethod
    def of_settings(cls, t0, p, simulation, settings, stable_step=math.inf):
        """:meth:`of` with a fixed-step engine's own settings: ``step_size``,
        ``opening_step``, ``riser_steps_per_period``, ``riser_decay`` and, where the engine
        has one, ``riser_phase_error``."""
        return cls.of(
            t0,
            p,
            simulation,
            settings.step_size,
            settings.opening_step,
            settings.riser_steps_per_period,
            settings.riser_decay,
            stable_step=stable_step,
            phase_error=getattr(settings, "riser_phase_error", math.inf),
        )


class StepPlan:
    """The marks of a fixed-step descent and the runs of equal steps between them.

    ``times`` (sorted) and ``kinds`` (bits SAMPLE, FINE, BREAK, END) are the marks from
    deployment to ``max_time``; ``steps[i]`` is the number of equal steps from mark i to
    i + 1, and ``run_end[i]`` the last mark of the run of equal intervals that starts at i.
    An adaptive descent's marks are the breakpoints and the end only (its samples are
    interpolated).  With ``split_breakpoints`` the marks are the samples and the end only:
    a breakpoint splits the step it falls in (:meth:`__iter__`), so that the steps of every
    output interval keep their length (MuJoCo, pymunk: the engines that step one by one).
    """

    def __init__(
        self,
        t0,
        simulation,
        resolution: Resolution,
        p: np.ndarray,
        adaptive: bool,
        split_breakpoints: bool = False,
    ):
        self.t0, self.dt = t0, simulation.output_step
        self.resolution = resolution
        t_end = t0 + simulation.max_time
        self.fine_times = fine_times(t0, p, simulation.max_time)
        self.fine_until = self.fine_times[-1] if self.fine_times is not None else -math.inf
        breaks = [b for b in P.time_breakpoints(p) if t0 < b < t_end]
        self.split = split_breakpoints
        self.breakpoints = tuple(breaks) if split_breakpoints else ()
        if split_breakpoints:
            breaks = []
        times = [np.array([t0]), np.array(breaks, dtype=float), np.array([t_end])]
        kinds = [np.zeros(1, np.int64), np.full(len(breaks), BREAK), np.array([END])]
        if not adaptive:
            n_out = math.floor(simulation.max_time / self.dt * (1.0 + 1e-12))
            times.append(t0 + np.arange(n_out + 1) * self.dt)
            kinds.append(np.full(n_out + 1, SAMPLE))
        times, kinds = _merge(np.concatenate(times), np.concatenate(kinds), 1e-9 * self.dt)
        if self.fine_times is not None and not (adaptive or split_breakpoints):
            times, kinds = _with_fine(times, kinds, self.fine_times)
        self.times, self.kinds = times, kinds
        length = np.diff(times)
        # a mark's time carries the clock's rounding (a few ulps of t): an interval that is a
        # whole number of steps long to that rounding takes that number (not one more)
        clock = 4.0 * float(np.spacing(max(abs(t0), abs(t_end))))
        self.steps = np.maximum(
            1, np.ceil((length - clock) / self._steps_at(times[:-1]) * (1.0 - 1e-12))
        ).astype(np.int64)
        # runs: consecutive intervals of the same length and step count
        same = (
            (self.steps[:-1] == self.steps[1:])
            & (np.abs(length[:-1] - length[1:]) <= 1e-9 * length[:-1])
            & (kinds[1:-1] & BREAK == 0)  # a run ends at a breakpoint
        )
        last = np.nonzero(~np.append(same, False))[0]  # the last interval of each run
        self.run_end = last[np.searchsorted(last, np.arange(len(length)))] + 1

    def _steps_at(self, t: np.ndarray) -> np.ndarray:
        r = self.resolution
        h = np.full(len(t), r.coarse)
        h = np.where(t < self.fine_until, np.minimum(h, r.opening), h)
        return np.where(t < r.riser_until, np.minimum(h, r.riser), h)

    def step_at(self, t: float) -> float:
        """The largest step that applies at time t."""
        return float(self._steps_at(np.array([t]))[0])

    def next_run(self, t: float, tol: float) -> tuple[float, int]:
        """(end time, number of steps) of the run that starts at t (0 steps at the end).

        t is on a mark when it is within ``tol`` (the clock's rounding) of it and within half
        :data:`MARK_TOLERANCE` of a planned step there: the run then takes the plan's steps,
        shifted by at most that distance, so each of its step ends is within
        :data:`MARK_TOLERANCE` steps of its mark.  A run that starts between marks (after an
        event, however close to the next mark) ends at the next mark, so the plan's step ends
        are marks again after it."""
        times, last = self.times, len(self.times) - 1
        i = int(np.searchsorted(times, t))  # the first mark at or after t
        for k in (i - 1, i):
            if 0 <= k <= last and abs(times[k] - t) <= self._on_mark(k, tol):
                if k == last:
                    return t, 0
                j = int(self.run_end[k])
                return float(times[j]), int(self.steps[k] * (j - k))
        if i > last:
            return t, 0
        # a run that starts between marks (after an event): to the next mark
        length = times[i] - t
        return float(times[i]), max(1, math.ceil(length / self.step_at(t) * (1 - 1e-12)))

    def _on_mark(self, k: int, tol: float) -> float:
        """How close to mark k a run's start is on it (s): ``tol``, and half
        :data:`MARK_TOLERANCE` of the plan's step from mark k."""
        if k == len(self.times) - 1:
            return tol
        h = (self.times[k + 1] - self.times[k]) / self.steps[k]
        return min(tol, 0.5 * MARK_TOLERANCE * h)

    @property
    def output_step(self) -> float:
        return self.dt

    @property
    def window_intervals(self) -> int:
        """The number of mark intervals that start inside the opening window (refined)."""
        return int(np.count_nonzero(self.times[:-1] < self.fine_until))

    def step_sizes(self) -> tuple[float, float]:
        """(the step at deployment, the step after the opening window), s."""
        return self.step_at(self.t0), self.step_at(max(self.fine_until, self.t0))

    def __iter__(self) -> Iterator[Step]:
        """Every step of the plan, one by one (a split plan: see the class docstring).

        An output interval's n steps are output_step / n long, their ends the interval's
        start plus whole steps, its last the sample's own time; a breakpoint inside a step
        splits it there, one within :data:`SNAP` steps of a step end moves that end onto it
        (a sample keeps its time)."""
        pending = list(self.breakpoints)
        t_prev, dt_prev, after_break = self.t0, math.nan, False
        times, kinds, last = self.times, self.kinds, len(self.times) - 1
        sample = 0
        for j in range(last):
            n = int(self.steps[j])
            start, end = float(times[j]), float(times[j + 1])
            on_grid = kinds[j + 1] & SAMPLE and (j == 0 or kinds[j] & SAMPLE)
            h = self.dt / n if on_grid else (end - start) / n
            for i in range(1, n + 1):
                whole = i == n
                t = end if whole else start + i * h
                split = False
                while pending and pending[0] < t - SNAP * h:  # inside this step: split it
                    b = pending.pop(0)
                    if b > t_prev + SNAP * h:
                        yield Step(b, b - t_prev, -1, False, True)
                        t_prev, split = b, True
                on_break = bool(pending) and pending[0] <= t + SNAP * h
                if on_break:
                    b = pending.pop(0)
                    t = t if whole else b  # a sample keeps its time (within 1e-9 of a step)
                irregular = split or on_break
                dt = t - t_prev if irregular else h
                regular = not (irregular or after_break) and dt == dt_prev
                index = -1
                if whole and kinds[j + 1] & SAMPLE:
                    sample += 1
                    index = sample
                yield Step(t, dt, index, regular, on_break)
                t_prev, dt_prev, after_break = t, dt, irregular


class Step(NamedTuple):
    """One step of a split :class:`StepPlan`: its end on the scenario's clock, its length,
    the output sample it ends on (−1: none), whether it is regular (False for a step that
    ends on or starts from a breakpoint, or changes the length), and whether it ends on a
    breakpoint."""

    t: float
    dt: float
    sample: int
    regular: bool
    at_break: bool


def fine_times(t0: float, p: np.ndarray, max_time: float) -> np.ndarray | None:
    """The fine series' times over the opening (None without inflation or an elastic riser):
    :data:`~crosscheck.backends.base.FINE_SAMPLES` intervals over
    :func:`~crosscheck.events.opening_window`, as the adaptive backends sample it."""
    if p[P.INFLATION] == 0.0 and p[P.ELASTIC] == 0.0:
        return None
    window = min(max_time, opening_window(p))
    return t0 + np.arange(FINE_SAMPLES + 1) * (window / FINE_SAMPLES)


def _merge(times: np.ndarray, kinds: np.ndarray, tol: float):
    """Sorted marks; those closer than ``tol`` become one with all their kinds, at the
    breakpoint's time if one of them is a breakpoint (where the right-hand side switches),
    else at the first's."""
    order = np.argsort(times, kind="stable")
    times, kinds = times[order], kinds[order]
    first = np.concatenate(([True], np.diff(times) > tol))
    starts = np.nonzero(first)[0]
    merged_t, merged_k = times[starts], np.bitwise_or.reduceat(kinds, starts)
    group = np.cumsum(first) - 1
    for i in np.nonzero(kinds & BREAK)[0]:
        merged_t[group[i]] = times[i]
    return merged_t, merged_k


def _with_fine(times: np.ndarray, kinds: np.ndarray, fine: np.ndarray):
    """The marks with the fine series' times; one closer than :data:`MARK_MERGE` fine spacings
    to another mark is that mark instead (which then also feeds the fine series)."""
    spacing = fine[1] - fine[0]
    i = np.clip(np.searchsorted(times, fine), 1, len(times) - 1)
    nearest = np.where(np.abs(times[i - 1] - fine) <= np.abs(times[i] - fine), i - 1, i)
    close = np.abs(times[nearest] - fine) <= MARK_MERGE * spacing
    kinds = kinds.copy()
    kinds[nearest[close]] |= FINE
    extra = fine[~close]
    all_t = np.concatenate((times, extra))
    all_k = np.concatenate((kinds, np.full(len(extra), FINE, dtype=np.int64)))
    order = np.argsort(all_t, kind="stable")
    return all_t[order], all_k[order]


# ---------------------------------------------------------------------------- the events
class Probe(NamedTuple):
    """What the locators read of an engine's state: the time, B's CM altitude and vertical
    velocity, and the riser's switching function
    (:func:`~crosscheck.physics.riser.switch_value`; 0 for a rigid riser)."""

    t: float
    y: float
    vy: float
    g: float = 0.0


class FixedStepEngine(Protocol):
    """The protocol an engine gives the stepping layer's locators."""

    def snapshot(self) -> object:
        """The current state, to come back to (a step's start)."""

    def restore(self, snap: object) -> None:
        """Back to a state taken by :meth:`snapshot`."""

    def advance(self, h: float) -> None:
        """One step of length h from the current state, in the current segment's mode."""

    def probe(self) -> Probe:
        """The probed quantities of the current state."""


def locate_switch(engine: FixedStepEngine, snap, h: float, taut: bool) -> float | None:
    """The riser's switching instant inside the step of length h from ``snap``: Illinois
    (:func:`~crosscheck.locator.illinois`) on the step's length, each trial a fresh step from
    ``snap``; the engine is left on the far side of the switch, at the returned time.

    The run's side is g > 0 while taut and g ≤ 0 while slack: the locator is handed g taut
    and −g slack (strict), so that "before" is the run's side either way.  A run that starts
    on the switch itself (g = 0, or g on the far side) gives the start's time (the engine at
    ``snap``); a fresh step from ``snap`` that shows no switch gives None (the engine at its
    end)."""
    engine.restore(snap)
    start = engine.probe()
    t, g0 = start.t, start.g
    if g0 == 0.0 or (g0 <= 0.0 if taut else g0 > 0.0):
        return t
    engine.advance(h)
    g1 = engine.probe().g
    if (g1 > 0.0) == (g0 > 0.0):
        return None
    sign = 1.0 if taut else -1.0
    at = [t + h]

    def f(c: float) -> float:
        engine.restore(snap)
        engine.advance(c - t)
        at[0] = c
        return sign * engine.probe().g

    b = illinois(f, t, t + h, sign * g0, sign * g1, not taut, SWITCH_RTOL)
    if at[0] != b:
        engine.restore(snap)
        engine.advance(b - t)
    return b


def land(engine: FixedStepEngine, snap, start: Probe, end: Probe, level: float, name: str) -> int:
    """Put the last step's end on the stop altitude: the crossing step from ``snap``
    (``start``, to ``end``) repeated with its length τ solved for by Newton's method on
    y_b(τ) = ``level`` (dy_b/dτ = ẏ_b(τ)), from the root of the step's cubic Hermite
    interpolant (:func:`hermite_crossing`).  The engine is left there; returns the number of
    steps taken."""
    h = end.t - start.t
    tau = hermite_crossing(start, end, level) - start.t
    y = end.y
    for iteration in range(1, 11):
        tau = min(max(tau, 1e-6 * h), 1.5 * h)
        engine.restore(snap)
        engine.advance(tau)
        here = engine.probe()
        y = here.y
        if abs(y - level) <= STOP_TOLERANCE:
            return iteration
        if here.vy >= 0.0 or not math.isfinite(y):
            break
        tau -= (y - level) / here.vy
    raise BackendError(
        f"{name}: could not place the last step on the stop altitude "
        f"{level:g} m (B's CM at {y:.9g} m)"
    )


def hermite_crossing(start: Probe, end: Probe, level: float) -> float:
    """When B's altitude crosses ``level`` downward inside the step ``start`` → ``end``, on
    the step's cubic Hermite interpolant of (y, ẏ) (by the one locator); the step's end when
    it does not cross."""
    t0, h = start.t, end.t - start.t

    def f(c: float) -> float:
        return cubic_hermite(c - t0, h, start.y, start.vy, end.y, end.vy)[0] - level

    if not start.y - level > 0.0 >= end.y - level:
        return end.t
    return illinois(f, t0, end.t, start.y - level, end.y - level, False, INTERPOLANT_RTOL)


def design_crossing(start: Probe, end: Probe, speeds: tuple[float, float], level: float):
    """The design altitude's event inside the step ``start`` → ``end``, or None when B's
    altitude does not cross ``level`` there: {"t": the crossing (:func:`hermite_crossing`),
    "v_b": B's speed interpolated linearly between ``speeds`` (at the step's ends)}."""
    if not start.y > level >= end.y:
        return None
    t = hermite_crossing(start, end, level)
    w = (t - start.t) / (end.t - start.t)
    return {"t": t, "v_b": (1 - w) * speeds[0] + w * speeds[1]}


def linear_crossing(t0: float, h: float, g0: float, g1: float, strict: bool = False) -> float:
    """The crossing time of a quantity that moves linearly over a step (g0 at t0, g1 at
    t0 + h, g0 before: > 0, or ≥ 0 with ``strict``), by the same locator; for an engine whose
    scheme moves the state along a straight line within a step (pymunk's)."""

    def f(c: float) -> float:
        return g0 + (c - t0) / h * (g1 - g0)

    return illinois(f, t0, t0 + h, g0, g1, strict, SWITCH_RTOL)


# ----------------------------------------------------------------------- the table's rows
class RowEngine(FixedStepEngine, Protocol):
    """What :class:`Checkpoints` needs of an engine beyond the locators' protocol."""

    def resume(self, snap: object, t: float) -> None:
        """Back to a snapshot kept by :class:`Checkpoints`, in the mode (the inflation's
        phase, the riser's side) of a step from it toward t."""

    def row(self, t: float) -> np.ndarray:
        """The engine's raw row of the current state, labelled t (its samples' layout)."""


#: a requested row this close to a kept state (in its step's lengths) is that state's row:
#: a step of a few ulps would divide by nothing (an index-3 multiplier goes as 1/h²)
ROW_SNAP = 1e-6


class Checkpoints:
    """States of a fixed-step descent kept while it runs, from which the engine's own state
    at any later requested time is made (:attr:`~crosscheck.backends.base.RawSolution.rows_at`,
    issue 30: the table's rows at the events and, finely, over the opening).

    Kept are every step end up to ``until`` (the opening window's end, where the resolved
    rows and the loads' peaks are), the first step end at least ``spacing`` after the last
    kept one elsewhere, and every state a segment starts from (a breakpoint, a riser switch:
    ``force``).  Two states kept at the same time (a breakpoint's left and right limits) are
    kept in that order.  A row at t is the engine resumed at the last kept state at or before
    t, in its mode, and advanced by the fewest equal steps not longer than ``step_at`` there:
    a state of the engine's own scheme, as accurate as its steps (one step, usually shorter
    than the run's, inside the opening window).  At a kept time (within :data:`ROW_SNAP`
    steps) it is the state's own row, which the first state and a segment's start keep
    (:meth:`wants_row`: the right limit, which no step reaches); for any other kept state the
    step that ended there is taken again from the state before, so that the run keeps no
    row per step (a row can cost a solve: the constraint's force, the accelerations).

    The second state kept at an instant (a segment's start, the right limit) holds from the
    first time the physics itself takes as the new segment's: at the end of the filling that
    may be a float after the breakpoint t_d + t_f (:func:`~crosscheck.physics.inflation.
    filled_from`), so that a row at the breakpoint itself is the filling's left limit."""

    def __init__(
        self,
        until: float,
        spacing: float,
        step_at: Callable[[float], float],
        p: np.ndarray | None = None,
    ):
        self.until, self.spacing, self.step_at = until, spacing, step_at
        inflation = p is not None and p[P.INFLATION] != 0.0
        self.fill_break = float(p[P.DEPLOY_TIME] + p[P.FILL_TIME]) if inflation else math.nan
        self.filled = filled_from(p) if inflation else math.nan
        self.times: list[float] = []
        self.since: list[float] = []  # from when each kept state holds (its time, but above)
        self.snaps: list[object] = []
        self.rows: list[np.ndarray] = []
        self.resumed_steps = 0

    def wants(self, t: float, force: bool = False) -> bool:
        """Whether the state at t is kept (see the class docstring)."""
        if not self.times or force or t <= self.until:
            return True
        return t >= self.times[-1] + self.spacing * (1.0 - 1e-9)

    def wants_row(self, force: bool = False) -> bool:
        """Whether a state kept now needs its row (the first one, a segment's start)."""
        return force or not self.times

    def add(self, t: float, snap: object, row: np.ndarray | None = None) -> None:
        """Keep the state ``snap`` at t (not before the last one kept), with its raw row
        where :meth:`wants_row`."""
        if row is None and not self.times:
            raise BackendError("the first state kept for the table's rows needs its row")
        if self.times and t < self.times[-1]:
            raise BackendError(f"a state kept at t = {t:.9g} s before the last one")
        since = t
        if self.times and t == self.times[-1] and t == self.fill_break:
            since = self.filled  # the right limit at the end of the filling
        self.times.append(t)
        self.since.append(since)
        self.snaps.append(snap)
        self.rows.append(None if row is None else np.asarray(row, dtype=float))

    def rows_at(self, engine: RowEngine, t_end: float, step: float) -> np.ndarray:
        """The raw rows at t_d + k·step before ``t_end`` and at ``t_end`` (the contract of
        :attr:`~crosscheck.backends.base.RawSolution.rows_at`), t_d the first kept time."""
        if not self.times:
            raise BackendError("no state was kept for the table's rows")
        t0 = self.times[0]
        n = max(0, math.ceil((t_end - t0) / step * (1.0 - 1e-12)))
        times = [*(t0 + k * step for k in range(n)), t_end]
        return np.array([self.row_at(engine, t) for t in times])

    def row_at(self, engine: RowEngine, t: float) -> np.ndarray:
        """The raw row at t (see the class docstring)."""
        i = bisect_right(self.since, t) - 1
        if i < 0:
            raise BackendError(f"no kept state at or before t = {t:.9g} s")
        h = self.step_at(self.times[i])
        engine.resume(self.snaps[i], t)
        t_kept = engine.probe().t  # the state's own time (a kept time may be its mark's)
        if t - t_kept <= ROW_SNAP * h:
            if self.rows[i] is not None:
                row = self.rows[i].copy()
                row[0] = t
                return row
            i -= 1  # the step that ended here, again from the state before
            h = self.step_at(self.times[i])
            engine.resume(self.snaps[i], t)
            t_kept = engine.probe().t
        n = steps_per_interval(t - t_kept, h)
        for k in range(1, n + 1):
            engine.advance((t - t_kept) / n if k < n else t - engine.probe().t)
        self.resumed_steps += n
        return np.asarray(engine.row(t), dtype=float)


# ---------------------------------------------------------------------- the step's length
MIN_STABLE_STEP = 1e-6  # s: a riser that needs a shorter step is refused, not stepped for hours
EXIT_SCAN = 4000  # points on a ray from 0 to a method's radius, before the bisection


@dataclass(frozen=True)
class Stability:
    """An explicit method's stability region as the step rule reads it.

    ``radius`` is its reach on the imaginary axis (an undamped mode's limit |λ|h).  With
    ``polynomial`` (the coefficients of the stability function R(z), from z⁰ up), the reach
    along a ray is the first |z| where |R(z)| exceeds 1, cut at ``radius`` (so that a light
    damper never lengthens the undamped step); without, the region is taken as the left
    half-disk of that radius.  ``symplectic``: the semi-implicit Euler of pymunk and of
    MuJoCo's first-order integrators, whose limit for the damped oscillator is in closed form
    (:func:`symplectic_euler_limit`)."""

    name: str
    radius: float
    polynomial: tuple[float, ...] | None = None
    symplectic: bool = False

    def reach(self, angle: float) -> float:
        """The largest |z| = |λ|h inside the region along the ray at ``angle`` (rad)."""
        if self.polynomial is None:
            return self.radius
        direction = complex(math.cos(angle), math.sin(angle))

        def outside(r: float) -> bool:
            z, value, power = r * direction, 0.0j, 1.0 + 0.0j
            for coefficient in self.polynomial:
                value += coefficient * power
                power *= z
            return abs(value) > 1.0 + 1e-12

        rs = np.linspace(0.0, self.radius, EXIT_SCAN + 1)
        for i in range(1, EXIT_SCAN + 1):
            if outside(rs[i]):
                lo, hi = rs[i - 1], rs[i]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if outside(mid) else (mid, hi)
                return lo if lo < self.radius * (1.0 - 1e-9) else self.radius
        return self.radius


#: the classical Runge–Kutta method (MuJoCo's RK4, Exudyn's RK44): R(z) = Σ zⁿ/n!, n ≤ 4;
#: 2√2 on the imaginary axis, 2.785 on the negative real one
RK4 = Stability("RK4", 2.0 * math.sqrt(2.0), (1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0))
#: Exudyn's RK67: 1.2 measured on the imaginary axis (an undamped oscillator grows by half in
#: 200 steps there); its stability function is not published, so the half-disk is assumed
RK67 = Stability("RK67", 1.2)
#: semi-implicit (symplectic) Euler with the damper on the step's old velocity
SYMPLECTIC_EULER = Stability("semi-implicit Euler", 2.0, symplectic=True)


def symplectic_euler_limit(zeta: float) -> float:
    """The largest stable ω h of semi-implicit Euler for the damped oscillator, the damper
    acting on the step's old velocity: 2(√(1 + ζ²) − ζ), ζ the damping ratio.

    x_k = x_{k−1} + h v_{k−1}, v_k = v_{k−1} − h(ω² x_k + 2ζω v_{k−1}): the amplification
    matrix has determinant 1 − 2ζωh and trace 2 − (ωh)² − 2ζωh; both eigenvalues lie in the
    unit circle while (ωh)² + 4ζ(ωh) < 4.  2 for an undamped riser, 1.81 at ζ = 0.1, 1.24 at
    ζ = 0.5, about 1/ζ for a heavy damper (h < 2μ/c: the damper's own rate c/μ).
    """
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta)


def axial_rates(p: np.ndarray) -> list[complex]:
    """The eigenvalues λ (1/s) of the taut riser's axial mode μẍ + cẋ + kx = 0 that bound a
    step: one of the complex pair below critical damping (|λ| = ω = √(k/μ)), both real ones
    above it (the fast one tends to −c/μ, the damper's own rate)."""
    omega = axial_frequency(p)
    zeta = damping_ratio(p)
    if zeta < 1.0:
        return [complex(-zeta * omega, math.sqrt(1.0 - zeta * zeta) * omega)]
    root = math.sqrt(zeta * zeta - 1.0)
    return [complex(-omega * (zeta + root), 0.0), complex(-omega / (zeta + root), 0.0)]


def stable_step(p: np.ndarray, method: Stability, fraction: float) -> float:
    """``fraction`` of the largest step (s) at which ``method`` is stable for the elastic
    riser's axial mode, from both its rates (√(k/μ) and c/μ: :func:`axial_rates`); +inf for
    a rigid riser.  For every eigenvalue λ: h ≤ fraction · reach(arg λ) / |λ|."""
    if p[P.ELASTIC] == 0.0 or p[P.RISER_K] == 0.0:
        return math.inf
    omega = axial_frequency(p)
    if method.symplectic:
        return fraction * symplectic_euler_limit(damping_ratio(p)) / omega
    return min(fraction * method.reach(math.atan2(lam.imag, lam.real)) / abs(lam)
               for lam in axial_rates(p))  # fmt: skip


def require_stable_step(name: str, p: np.ndarray, step: float, method: Stability) -> None:
    """Refuse, in one line, a riser whose stable step is below :data:`MIN_STABLE_STEP`: an
    explicit method would take hours of steps (a lagrange, newton or exudyn run does not)."""
    if step >= MIN_STABLE_STEP:
        return
    rate = max(abs(lam) for lam in axial_rates(p))
    raise NotApplicableError(
        f"{name}: riser.stiffness = {p[P.RISER_K]:g} N/m with riser.damping = "
        f"{p[P.RISER_C]:g} N·s/m gives the riser's axial mode a rate of {rate:.3g} 1/s: "
        f"{method.name} needs steps below {step:.3g} s, under this engine's least step "
        f"{MIN_STABLE_STEP:g} s (lagrange, newton and exudyn have no such limit)"
    )
