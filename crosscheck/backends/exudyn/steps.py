"""Where the two Exudyn backends' fixed steps end: the step plan of a descent (MODEL.md §10).

A fixed-step descent's step ends must include every output sample, the fine series' times
over the opening (:func:`crosscheck.events.opening_window`, on the adaptive backends' grid,
:func:`~crosscheck.backends.base.opening_series`), and the breakpoints where the right-hand
side jumps or kinks (:func:`crosscheck.physics.params.time_breakpoints`).  These are the
*marks* of a :class:`StepPlan`; between two marks the steps are equal and no longer than the
:class:`Resolution` allows there (finer over the opening, and while an elastic riser's axial
transient lasts), and runs of equal intervals become one Exudyn solve.  The interpolants
here serve the located events and the adaptive method's samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...events import opening_window
from ...physics import params as P
from ...physics.riser import axial_frequency, reduced_mass
from ..base import FINE_SAMPLES

MARK_MERGE = 0.25  # a fine-series time closer than this (in fine spacings) to another mark goes
SAMPLE, FINE, BREAK, END = 1, 2, 4, 8  # kinds of mark (bits)
MARK_TOLERANCE = 1e-3  # steps: the largest distance of a fixed step's end from its mark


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
        stable=math.inf,
        phase_error=math.inf,
    ):
        """The resolution of a descent from t0: ``coarse`` (at most ``stable`` / ω with an
        elastic riser), ``opening`` over the opening window, and until the riser's transient
        has decayed (:func:`riser_transient_end`) at most 2π/(ω·``steps_per_period``) and the
        step h whose phase error (ωh)²/12 per radian, a second-order method's, adds up to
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
        return cls(
            coarse=min(coarse, stable / omega), opening=opening, riser=riser, riser_until=until
        )


class StepPlan:
    """The marks of a fixed-step descent and the runs of equal steps between them.

    ``times`` (sorted) and ``kinds`` (bits SAMPLE, FINE, BREAK, END) are the marks from
    deployment to ``max_time``; ``steps[i]`` is the number of equal steps from mark i to
    i + 1, and ``run_end[i]`` the last mark of the run of equal intervals that starts at i.
    An adaptive descent's marks are the breakpoints and the end only (its samples are
    interpolated).
    """

    def __init__(self, t0, simulation, resolution: Resolution, p: np.ndarray, adaptive: bool):
        self.t0, self.dt = t0, simulation.output_step
        self.resolution = resolution
        t_end = t0 + simulation.max_time
        self.fine_times = fine_times(t0, p, simulation.max_time)
        self.fine_until = self.fine_times[-1] if self.fine_times is not None else -math.inf
        breaks = [b for b in P.time_breakpoints(p) if t0 < b < t_end]
        times = [np.array([t0]), np.array(breaks, dtype=float), np.array([t_end])]
        kinds = [np.zeros(1, np.int64), np.full(len(breaks), BREAK), np.array([END])]
        if not adaptive:
            n_out = math.floor(simulation.max_time / self.dt * (1.0 + 1e-12))
            times.append(t0 + np.arange(n_out + 1) * self.dt)
            kinds.append(np.full(n_out + 1, SAMPLE))
        times, kinds = _merge(np.concatenate(times), np.concatenate(kinds), 1e-9 * self.dt)
        if self.fine_times is not None and not adaptive:
            times, kinds = _with_fine(times, kinds, self.fine_times)
        self.times, self.kinds = times, kinds
        length = np.diff(times)
        self.steps = np.maximum(
            1, np.ceil(length / self._steps_at(times[:-1]) * (1.0 - 1e-12))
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
