"""What both of ``symbolic``'s models use: the dense solve of M·a = f and the segments of
an integration between switching instants (the segment loop) with their sampling and the
opening's fine series (:mod:`.symbolic` in the
plane, :mod:`.symbolic_spatial` in three dimensions)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import BackendError
from ..events import opening_window
from ..physics import params as P
from ..physics.riser import closing_on_each_other
from ..physics.switching import auto, configurator
from .base import FINE_SAMPLES


@njit(cache=True)
def _accelerations(mf, n):
    """q̈ from ``mf``: M (n × n, row by row), then f, by Gaussian elimination with partial
    pivoting (LAPACK's dgesv does the same; numba's binding of it takes 4.6 s to compile,
    this 0.3 s); all NaN where M or f is not finite, or M singular."""
    x = np.full(n, np.nan)
    if not np.isfinite(mf).all():
        return x
    a = mf[: n * n].copy().reshape((n, n))
    b = mf[n * n :].copy()
    for k in range(n):
        pivot = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[pivot, k]):
                pivot = i
        if a[pivot, k] == 0.0:
            return x
        if pivot != k:
            for j in range(k, n):
                a[k, j], a[pivot, j] = a[pivot, j], a[k, j]
            b[k], b[pivot] = b[pivot], b[k]
        for i in range(k + 1, n):
            factor = a[i, k] / a[k, k]
            for j in range(k + 1, n):
                a[i, j] -= factor * a[k, j]
            b[i] -= factor * b[k]
    for i in range(n - 1, -1, -1):
        total = b[i]
        for j in range(i + 1, n):
            total -= a[i, j] * x[j]
        x[i] = total / a[i, i]
    return x


@dataclass
class _Segment:
    """One integration between switching instants: [t0, t1] with its dense output."""

    t0: float
    t1: float
    sol: object  # scipy OdeSolution
    p: np.ndarray


def sample(segments: list[_Segment], ts: np.ndarray) -> np.ndarray:
    """The states at the times ``ts`` from the segments' dense output, right-continuous: a
    time where one segment ends and the next begins takes the next one's."""
    starts = np.array([s.t0 for s in segments])
    which = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(segments) - 1)
    out = np.empty((len(ts), segments[0].sol(segments[0].t0).shape[0]))
    for k in np.unique(which):
        rows = which == k
        seg = segments[k]
        out[rows] = seg.sol(np.clip(ts[rows], seg.t0, seg.t1)).T
    return out


START, BREAKPOINT = -1, -2  # causes of a segment's start, besides the riser's event
STOP_EVENT, DESIGN_EVENT, RISER_EVENT, CLOSING_EVENT = 0, 1, 2, 3  # the events' order
MAX_SEGMENTS = 10_000  # more riser switches than this is chattering


def closing_error(t: float) -> BackendError:
    return BackendError(
        f"symbolic: the riser's length fell below 1e-3 of its unstretched length at "
        f"t = {t:.6g} s: the bodies close on each other"
    )


def integrate_segments(
    right_hand_side, events, riser_of, p: np.ndarray, y0: np.ndarray, t0: float, max_time, settings,
    other_event=None,
):  # fmt: skip
    """Integrate from (t0, y0) to the stop altitude or t0 + max_time, segment by segment (both
    of ``symbolic``'s models: the plane's and the spatial one).

    A segment ends at a time breakpoint (:func:`~crosscheck.physics.params.time_breakpoints`)
    or at a terminal event; after the riser's taut/slack event the next one starts with its
    switches set by :func:`~crosscheck.physics.switching.configurator`.  ``right_hand_side``
    and ``events`` make a segment's functions from its parameters; ``riser_of(y)`` is the
    elastic riser's (d, ḋ), None with a rigid riser; ``other_event(k, t, y)`` raises for a
    terminal event after the four of this module (the spatial model's attitude limits).
    Returns the segments and a dict of what happened: ``stop`` and ``design`` ((t, y) of the
    events), ``riser_switches`` ([{"t", "state"}]) and ``stats``.
    """
    from scipy.integrate import solve_ivp

    t_end = t0 + max_time
    stops = [b for b in P.time_breakpoints(p) if t0 < b < t_end] + [t_end]
    configure = configurator(
        (lambda y, _p: riser_of(y)) if riser_of is not None else None, RISER_EVENT
    )
    segments: list[_Segment] = []
    stats = {"steps": 0, "function_evaluations": 0, "segments": 0, "switches": 0}
    info = {"riser_switches": [], "stats": stats}
    t, y, cause, seg_p = t0, np.asarray(y0, dtype=float), START, p
    while True:
        seg_p = configure(seg_p, t, y, cause)
        if riser_of is not None and closing_on_each_other(riser_of(y)[0], seg_p):
            raise closing_error(t)
        seg_end = next(b for b in stops if b > t)
        try:
            sol = solve_ivp(
                right_hand_side(seg_p),
                (t, seg_end),
                y,
                method="DOP853",
                rtol=settings.rtol,
                atol=settings.atol,
                max_step=settings.max_step,
                dense_output=True,
                events=events(seg_p),
            )
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
            raise BackendError(f"symbolic: integration failed: {exc}") from None
        stats["steps"] += len(sol.t) - 1
        stats["function_evaluations"] += int(sol.nfev)
        stats["segments"] += 1
        if sol.status < 0 or not np.all(np.isfinite(sol.y)):
            raise BackendError(
                f"symbolic: integration failed near t = {sol.t[-1]:.6g} s: {sol.message}"
            )
        if "design" not in info and len(sol.t_events[DESIGN_EVENT]):
            info["design"] = (float(sol.t_events[DESIGN_EVENT][0]), sol.y_events[DESIGN_EVENT][0])
        segments.append(_Segment(t0=t, t1=float(sol.t[-1]), sol=sol.sol, p=seg_p))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:  # a terminal event: which one ended the segment
            fired = [k for k, te in enumerate(sol.t_events) if k != DESIGN_EVENT and len(te)]
            k = min(fired, key=lambda k: sol.t_events[k][0])
            t, y = float(sol.t_events[k][0]), sol.y_events[k][0].copy()
            segments[-1].t1 = t
            if k == STOP_EVENT:
                info["stop"] = (t, y)
                break
            if k == CLOSING_EVENT:
                raise closing_error(t)
            if k != RISER_EVENT:
                other_event(k, t, y)
            cause = RISER_EVENT
            taut = seg_p[P.RISER_MODE] != P.TAUT
            info["riser_switches"].append({"t": t, "state": "taut" if taut else "slack"})
            stats["switches"] += 1
            if len(segments) > MAX_SEGMENTS:
                raise BackendError(
                    f"symbolic: more than {MAX_SEGMENTS} riser switches by t = {t:.6g} s "
                    f"(chattering)"
                )
            continue
        if t >= t_end:
            break
        cause = BREAKPOINT
    return segments, info


def opening_series(segments, tension_at, p: np.ndarray, t0: float, max_time: float):
    """:attr:`RawSolution.fine`: the tension ``tension_at(t, y, p)`` at
    :data:`~crosscheck.backends.base.FINE_SAMPLES` steps over the opening window, from the
    dense output, with the left limit at the end of the filling, where the tension is largest
    and drops (None without inflation or an elastic riser)."""
    if p[P.INFLATION] == 0.0 and p[P.ELASTIC] == 0.0:
        return None
    window = min(max_time, opening_window(p))
    ts = t0 + np.arange(FINE_SAMPLES + 1) * (window / FINE_SAMPLES)
    ts = ts[ts <= segments[-1].t1]
    pa = auto(p)
    ys = sample(segments, ts)
    tension = [tension_at(t, y, pa) for t, y in zip(ts, ys, strict=True)]
    t_fill = t0 + p[P.FILL_TIME] if p[P.INFLATION] != 0.0 else math.inf
    if t_fill < ts[-1]:
        filling = pa.copy()
        filling[P.INFLATION_PHASE] = P.FILLING
        seg = next(g for g in segments if g.t0 < t_fill <= g.t1)
        left = tension_at(t_fill, seg.sol(t_fill), filling)
        i = int(np.searchsorted(ts, t_fill))
        ts = np.insert(ts, i, np.nextafter(t_fill, -math.inf))
        tension.insert(i, left)
    return {"t": ts, "tension": np.array(tension)}
