"""Numbers of the report: comparisons, verdicts, events, design point, invariants, run times,
curves.

Everything here consumes :class:`~.runner.BackendResult` (trajectories and errors) or the
packed scenario and produces plain records; nothing draws or writes.  The verdicts apply
the tolerances of :data:`crosscheck.tolerances.AGREEMENT` (possibly overridden on the
command line), with the metric names defined there:

- ``position_m``: max |r_b − r_b,ref| over the descent, m (the ``position`` channel of
  :func:`crosscheck.compare.compare`);
- ``tension_rel_peak``: max |T − T_ref| / max T_ref;
- ``riser_length_m``: max |d − d_ref|, m (an elastic riser's length);
- ``load_rel_peak``: the largest |load − load_ref| / peak T_ref over the snatch and opening
  loads the reference records (located on the backends' fine opening series).
- ``alpha_rad``: max |Δα_t| of either body, rad, and ``spin_rel``: max |Δ(ω_b·e_b)| / max
  |ω_b·e_b|_ref, the spatial tiers of :data:`crosscheck.tolerances.SPATIAL_AGREEMENT`.

A spatial scenario is judged by :data:`crosscheck.tolerances.SPATIAL_AGREEMENT`, a scenario of
MODEL.md §10 that has its own table in :data:`crosscheck.tolerances.EXTENSION_AGREEMENT` by
that table (:func:`declared_tolerances`); every other scenario by ``AGREEMENT``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..compare import (
    DEFAULT_CHANNELS,
    METRICS,
    Comparison,
    ComparisonError,
    compare,
    compare_frames,
)
from ..physics import params as P
from ..physics.atmosphere import density
from ..physics.loads import parachute_drag_area, projectile_drag_area
from ..physics.loads import terminal_speed as _terminal_speed
from ..summary import LOAD_EVENTS, design_crossing
from ..tolerances import AGREEMENT, EXTENSION_AGREEMENT, SPATIAL_AGREEMENT
from ..trajectory import COLUMNS, EXTENSION_COLUMNS, Trajectory
from .convergence import ConvergencePoint, observed_order, position_difference
from .runner import NOT_APPLICABLE, BackendResult

# ----------------------------------------------------------------------------- comparisons
#: a spatial run's axis vectors (MODEL.md §11.5: e_p, the riser's ê, e_b in world axes)
AXIS_CHANNELS = tuple(f"e{a}_{body}" for body in ("p", "c", "b") for a in "xyz")
#: each body's spin ω·e about its own axis, derived from a spatial table's ω and e columns
SPIN_CHANNELS = ("spin_p", "spin_b")


def compared_channels(scenario) -> tuple[str, ...]:
    """The channels compared with the reference: :data:`crosscheck.compare.DEFAULT_CHANNELS`,
    and ``riser_length`` when the scenario's riser is elastic (its length is then a
    coordinate of the motion, not a constant or a constraint's drift).  A spatial
    scenario's spatial channels too: the cross-range ``z_b`` (``position`` is then the
    distance in three dimensions), the riser length (the spatial tiers declare it, rigid or
    elastic), the axis vectors and the spins ω·e (:data:`SPIN_CHANNELS`)."""
    spatial = scenario is not None and scenario.simulation.spatial
    elastic = scenario is not None and scenario.riser.elastic
    extra = ("riser_length",) if elastic or spatial else ()
    if spatial:
        extra = ("z_b", *extra, *AXIS_CHANNELS, *SPIN_CHANNELS)
    return (*DEFAULT_CHANNELS, *extra)


def with_spins(data: pd.DataFrame) -> pd.DataFrame:
    """``data`` with the columns of :data:`SPIN_CHANNELS` (ω·e of each body,
    :func:`.spatial_series.axis_spin`) where it has the axes and rates; the
    same frame otherwise."""
    from .spatial_series import axis_spin

    spins = {f"spin_{b}": axis_spin(data, b) for b in ("p", "b")}
    spins = {k: v for k, v in spins.items() if v is not None}
    return data.assign(**spins) if spins else data


def _has_channel(tr: Trajectory, channel: str) -> bool:
    if channel == "position":
        return True
    if channel in SPIN_CHANNELS:
        from .spatial_series import axis_spin

        return axis_spin(tr.data, channel[-1]) is not None
    return channel in tr.data and bool(np.isfinite(tr.data[channel].to_numpy(float)).any())


def reference_comparisons(
    results: Mapping[str, BackendResult], reference: str, channels: tuple[str, ...] = ()
) -> dict[str, Comparison | str]:
    """Each successful backend (the reference included) against the reference backend, on
    ``channels`` (default: :data:`~crosscheck.compare.DEFAULT_CHANNELS`) where both have them.

    Both tables on their output grid (:meth:`~crosscheck.trajectory.Trajectory.on_grid`), as
    the agreement tests measure the declared tiers: the rows a table holds at its own events
    and over its resolved opening lie at other times in each backend, and the comparison would
    interpolate one backend's straight lines against the other's resolved peak.  The loads at
    those rows are compared as loads (``load_rel_peak``).

    A value is the :class:`Comparison`, or the error text when it cannot be compared.
    """
    ref = results.get(reference)
    out: dict[str, Comparison | str] = {}
    for name, res in results.items():
        if not res.ok:
            continue
        if ref is None or not ref.ok:
            out[name] = f"the reference backend {reference!r} did not run"
            continue
        both = [
            c
            for c in channels or DEFAULT_CHANNELS
            if _has_channel(res.trajectory, c) and _has_channel(ref.trajectory, c)
        ]
        try:
            if any(c in SPIN_CHANNELS for c in both):  # derived: ω·e of each body
                a, r = res.trajectory.on_grid(), ref.trajectory.on_grid()
                out[name] = compare_frames(
                    with_spins(a.data.iloc[:-1]),
                    with_spins(r.data.iloc[:-1]),
                    name=a.backend,
                    reference_name=r.backend,
                    channels=both,
                )
            else:
                out[name] = compare(res.trajectory.on_grid(), ref.trajectory.on_grid(), both)
        except ComparisonError as exc:
            out[name] = str(exc)
    return out


# ----------------------------------------------------------------------------- verdicts
def _position_m(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    return cmp.metric("position", "max_abs")


def _tension_rel_peak(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    return cmp.metric("tension", "max_abs") / float(np.nanmax(ref["tension"]))


def _riser_length_m(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    return cmp.metric("riser_length", "max_abs")


def _load_rel_peak(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    """max over the reference's snatch and opening loads of |load − load_ref| / peak T_ref;
    KeyError naming what is missing."""
    ref_events, events = ref.events, tr.events
    loads = [e for e in LOAD_EVENTS if e in ref_events]
    if not loads:
        raise KeyError("load event")
    peak = float(ref_events["peak_tension"]["tension"])
    return max(abs(events[e]["tension"] - ref_events[e]["tension"]) / peak for e in loads)


def _alpha_rad(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    """max |Δα_t| of either body (a spatial run's total angles of attack), rad."""
    return max(cmp.metric(c, "max_abs") for c in ("alpha_p", "alpha_b"))


def _spin_rel(cmp: Comparison, ref: Trajectory, tr: Trajectory) -> float:
    """max |Δ(ω_b·e_b)| / max |ω_b·e_b| of the reference (the projectile's spin)."""
    from .spatial_series import axis_spin

    spin = axis_spin(ref.on_grid().data.iloc[:-1], "b")
    peak = 0.0 if spin is None else float(np.nanmax(np.abs(spin)))
    if peak == 0.0:
        raise KeyError("spin_b (the reference's projectile does not spin)")
    return cmp.metric("spin_b", "max_abs") / peak


#: metric name of AGREEMENT -> (meaning, unit, evaluation on (comparison, reference, run))
VERDICT_METRICS: dict[
    str, tuple[str, str, Callable[[Comparison, Trajectory, Trajectory], float]]
] = {
    "position_m": ("max |r_b − r_b,ref| over the descent, on the output grid", "m", _position_m),
    "tension_rel_peak": ("max |T − T_ref| / max T_ref", "–", _tension_rel_peak),
    "riser_length_m": ("max |d − d_ref|, the elastic riser's length", "m", _riser_length_m),
    "load_rel_peak": (
        "max |load − load_ref| / max T_ref over the snatch and opening loads",
        "–",
        _load_rel_peak,
    ),
    "alpha_rad": ("max |Δα_t| of either body, the total angles of attack", "rad", _alpha_rad),
    "spin_rel": (
        "max |Δ(ω_b·e_b)| / max |ω_b·e_b|_ref, the projectile's spin",
        "–",
        _spin_rel,
    ),
}


def declared_tolerances(scenario) -> tuple[Mapping[str, Mapping[str, float]], str]:
    """The declared tolerance table that judges ``scenario`` and its name.

    A spatial scenario (MODEL.md §11) is judged by its entry of
    :data:`~crosscheck.tolerances.SPATIAL_AGREEMENT` (the tiers against newton; a backend
    missing from it makes no claim).  A scenario of MODEL.md §10 (an [inflation] or [wind]
    table, an elastic riser) with an entry in
    :data:`~crosscheck.tolerances.EXTENSION_AGREEMENT` is judged by that entry (a backend
    missing from it makes no claim); every other scenario by ``AGREEMENT``.
    """
    from ..backends.base import required_capabilities

    name = scenario.meta.name
    if scenario.simulation.spatial:  # judged against SPATIAL_REFERENCE in three dimensions
        return SPATIAL_AGREEMENT.get(name, {}), f'crosscheck.tolerances.SPATIAL_AGREEMENT["{name}"]'
    if required_capabilities(scenario) and name in EXTENSION_AGREEMENT:
        return EXTENSION_AGREEMENT[name], f'crosscheck.tolerances.EXTENSION_AGREEMENT["{name}"]'
    return AGREEMENT, "crosscheck.tolerances.AGREEMENT"


@dataclass(frozen=True)
class ToleranceCheck:
    """One declared tolerance of a backend against its value (None: not evaluated)."""

    metric: str
    tolerance: float
    value: float | None
    passed: bool
    note: str = ""


REFERENCE = "reference"  # the verdict status of the reference backend: not scored


@dataclass(frozen=True)
class BackendVerdict:
    """A backend's verdict: "pass", "fail", "failed to run", "no declared tolerance",
    "not applicable" (it cannot represent the scenario) or "reference" (the reference
    backend, which is not scored against itself)."""

    backend: str
    status: str
    checks: tuple[ToleranceCheck, ...] = ()
    note: str = ""

    @property
    def passed(self) -> bool:
        return self.status in ("pass", "no declared tolerance", REFERENCE, NOT_APPLICABLE)


def effective_tolerances(
    table: Mapping[str, Mapping[str, float]], overrides: Mapping[tuple[str, str], float]
) -> dict[str, dict]:
    """A copy of ``table`` with ``(backend, metric) -> value`` overrides applied."""
    out = {b: dict(m) for b, m in table.items()}
    for (backend, metric), value in overrides.items():
        out.setdefault(backend, {})[metric] = value
    return out


def verdicts(
    results: Mapping[str, BackendResult],
    comparisons: Mapping[str, Comparison | str],
    reference: str,
    tolerances: Mapping[str, Mapping[str, float]],
) -> dict[str, BackendVerdict]:
    """Every backend's verdict against ``tolerances`` (backend -> metric -> tolerance)."""
    ref = results.get(reference)
    out = {}
    for name, res in results.items():
        if res.not_applicable:
            out[name] = BackendVerdict(name, NOT_APPLICABLE, note=res.error or "")
            continue
        if not res.ok:
            out[name] = BackendVerdict(name, "failed to run", note=res.error or "")
            continue
        if name == reference:
            out[name] = BackendVerdict(
                name, REFERENCE, note="the reference backend: not scored against itself"
            )
            continue
        declared = tolerances.get(name, {})
        if not declared:
            out[name] = BackendVerdict(
                name, "no declared tolerance", note="no entry in crosscheck.tolerances.AGREEMENT"
            )
            continue
        cmp = comparisons.get(name)
        checks = []
        for metric, tol in declared.items():
            if metric not in VERDICT_METRICS:
                checks.append(ToleranceCheck(metric, tol, None, False, "unknown metric"))
            elif not isinstance(cmp, Comparison):
                checks.append(ToleranceCheck(metric, tol, None, False, str(cmp)))
            else:
                try:
                    value = VERDICT_METRICS[metric][2](cmp, ref.trajectory, res.trajectory)
                except KeyError as exc:
                    what = exc.args[0] if exc.args else "a channel"
                    checks.append(ToleranceCheck(metric, tol, None, False, f"{what} not compared"))
                    continue
                checks.append(ToleranceCheck(metric, tol, value, bool(value <= tol)))
        status = "pass" if all(c.passed for c in checks) else "fail"
        out[name] = BackendVerdict(name, status, tuple(checks))
    return out


# ----------------------------------------------------------------------------- events
def load_events_present(results: Mapping[str, BackendResult]) -> list[str]:
    """The load events of :data:`crosscheck.summary.LOAD_EVENTS` that some run recorded."""
    return [
        e for e in LOAD_EVENTS if any(r.ok and e in r.trajectory.events for r in results.values())
    ]


def event_fields(design=None, stop_altitude: float = 0.0, loads=()) -> dict[str, tuple[str, str]]:
    """Event quantity -> (label, unit); the design rows only for a scenario with a design,
    the rows of the load events ``loads`` (opening, snatch) only when a run has them."""
    stop = "landing" if stop_altitude == 0.0 else f"stop (at {stop_altitude:g} m)"
    out: dict[str, tuple[str, str]] = {}
    if design is not None:
        h, v = design.altitude, design.speed
        out["v_design"] = (f"speed at {h:g} m", "m/s")
        out["dv_design"] = (f"speed at {h:g} m − {v:g} m/s", "m/s")
        out["t_design"] = (f"time of the {h:g} m crossing", "s")
    out["peak_tension"] = ("peak riser tension", "N")
    out["t_peak_tension"] = ("time of the peak tension", "s")
    for event in loads:
        what = event.replace("_", " ")
        out[event] = (what, "N")
        out[f"t_{event}"] = (f"time of the {what}", "s")
    out["t_stop"] = (f"{stop} time", "s")
    out["x_stop"] = (f"{stop} range x_b", "m")
    out["v_stop"] = (f"{stop} speed", "m/s")
    return out


#: the fields without a design point (kept for callers that need no scenario)
EVENT_FIELDS = event_fields()


def events_table(results: Mapping[str, BackendResult], design=None) -> tuple[dict[str, dict], dict]:
    """Per backend the :func:`event_fields` (None where absent), and their spread.

    ``design``: the scenario's :class:`~crosscheck.scenario.Design` (or None).  The spread
    of a quantity: min, max and max − min over the backends that have it.
    """
    rows: dict[str, dict[str, float | None]] = {}
    loads = load_events_present(results)
    for name, res in results.items():
        if not res.ok:
            continue
        ev = res.trajectory.events
        pk, st = ev.get("peak_tension"), ev["stop"]
        row: dict[str, float | None] = {}
        if design is not None:
            d = design_crossing(res.trajectory, design.altitude)
            row["v_design"] = d["v_b"] if d else None
            row["dv_design"] = d["v_b"] - design.speed if d else None
            row["t_design"] = d["t"] if d else None
        row.update(
            {
                "peak_tension": pk["tension"] if pk else None,
                "t_peak_tension": pk["t"] if pk else None,
                "t_stop": st["t"],
                "x_stop": st["x_b"],
                "v_stop": st["v_b"],
            }
        )
        for event in loads:
            row[event] = ev[event]["tension"] if event in ev else None
            row[f"t_{event}"] = ev[event]["t"] if event in ev else None
        rows[name] = row
    spread = {}
    keys = list(next(iter(rows.values()), {}))
    for key in keys:
        values = [float(r[key]) for r in rows.values() if r[key] is not None]
        if values:
            spread[key] = {
                "min": min(values),
                "max": max(values),
                "spread": max(values) - min(values),
                "n": len(values),
            }
    return rows, spread


# ----------------------------------------------------------------------------- design point
def terminal_speed(p: np.ndarray, altitude: float, parachute_only: bool = False) -> float:
    """Steady vertical descent speed at ``altitude``, m/s, for the scenario packed in ``p``.

    The weight (mp + mb) g balances the drag ½ρv²(CTp·Sp + CDb·Sb), or with
    ``parachute_only`` the parachute's alone, ½ρv²·CTp·Sp; ρ = ρ(altitude).
    """
    area = parachute_drag_area(p) + (0.0 if parachute_only else projectile_drag_area(p))
    return _terminal_speed(p[P.MP] + p[P.MB], p[P.G], density(altitude, p), area)


@dataclass(frozen=True)
class DesignPoint:
    """The scenario's design point next to the analytic terminal speeds there.

    ``backend_speeds``: each successful backend's speed at the design altitude (None when
    its run stopped above it).
    """

    altitude: float
    speed: float
    density: float
    terminal_speed: float
    terminal_speed_parachute_only: float
    backend_speeds: dict[str, float | None] = field(default_factory=dict)

    @property
    def conclusion(self) -> str:
        """One sentence: is the design speed above the terminal speed, i.e. still slowing?"""
        v, h = self.speed, self.altitude
        vt, vp = self.terminal_speed, self.terminal_speed_parachute_only
        terminal = f"{vt:.1f} m/s; {vp:.1f} m/s from the parachute alone"
        if v > vp:
            text = (
                f"{v:g} m/s exceeds the terminal speed at {h:g} m ({terminal}): the "
                f"design point is met only while still decelerating"
            )
        elif v > vt:
            text = (
                f"{v:g} m/s exceeds the terminal speed at {h:g} m ({terminal}) but not "
                f"the parachute-only one: the design point is met while still "
                f"decelerating, unless the projectile's drag is smaller than assumed"
            )
        else:
            text = (
                f"{v:g} m/s does not exceed the terminal speed at {h:g} m ({terminal}): "
                f"the design point does not require the descent to be still "
                f"decelerating"
            )
        reached = [s for s in self.backend_speeds.values() if s is not None]
        if reached:
            lo, hi = min(reached), max(reached)
            span = f"{lo:.2f} m/s" if f"{lo:.2f}" == f"{hi:.2f}" else f"{lo:.2f}–{hi:.2f} m/s"
            state = (
                "above the terminal speed, still decelerating"
                if lo > vt
                else "not above the terminal speed"
                if hi <= vt
                else "partly above the terminal speed"
            )
            text += f"; the backends cross {h:g} m at {span}, {state}"
        return text + "."

    def as_dict(self) -> dict[str, Any]:
        return {
            "altitude": self.altitude,
            "speed": self.speed,
            "density": self.density,
            "terminal_speed": self.terminal_speed,
            "terminal_speed_parachute_only": self.terminal_speed_parachute_only,
            "backend_speeds": dict(self.backend_speeds),
            "conclusion": self.conclusion,
        }


def design_point(
    p: np.ndarray, design, events: Mapping[str, Mapping[str, Any]] | None = None
) -> DesignPoint:
    """The design point (``design.speed`` at ``design.altitude``) against the terminal
    speeds there.

    ``p``: the packed scenario (:func:`crosscheck.physics.params.pack`); ``design``: the
    scenario's [design]; ``events``: the rows of :func:`events_table`, for the backends'
    speeds at the design altitude.
    """
    altitude = float(design.altitude)
    return DesignPoint(
        altitude=altitude,
        speed=float(design.speed),
        density=float(density(altitude, p)),
        terminal_speed=terminal_speed(p, altitude),
        terminal_speed_parachute_only=terminal_speed(p, altitude, parachute_only=True),
        backend_speeds={
            n: (None if r.get("v_design") is None else float(r["v_design"]))
            for n, r in (events or {}).items()
        },
    )


# ----------------------------------------------------------------------------- invariants
INVARIANT_FIELDS: dict[str, tuple[str, str]] = {
    "energy_residual_relative": ("energy-balance residual, relative", "–"),
    "riser_drift_max_m": ("riser-length drift, max", "m"),
    "transverse_force_relative": ("transverse riser force / peak tension", "–"),
    "slack_samples": ("slack-riser samples", "–"),
}


def invariants_table(results: Mapping[str, BackendResult]) -> dict[str, dict[str, Any]]:
    """Per successful backend: the :data:`INVARIANT_FIELDS` (None where not reported)."""
    out = {}
    for name, res in results.items():
        if res.ok:
            inv = res.trajectory.invariants
            out[name] = {k: inv.get(k) for k in INVARIANT_FIELDS}
            out[name]["warnings"] = list(res.trajectory.meta.get("warnings", []))
    return out


# ----------------------------------------------------------------------------- run times
def run_times(results: Mapping[str, BackendResult]) -> dict[str, dict[str, float]]:
    """Integration wall time (s), its ratio to the fastest, preparation and process time."""
    ok = {n: r for n, r in results.items() if r.ok}
    fastest = min((r.trajectory.meta["wall_time"] for r in ok.values()), default=math.nan)
    out = {}
    for name, res in results.items():
        if res.ok:
            wall = float(res.trajectory.meta["wall_time"])
            out[name] = {
                "wall_time": wall,
                "ratio": wall / fastest if fastest > 0 else math.nan,
                "prepare_time": float(res.trajectory.meta.get("prepare_time", 0.0)),
                "elapsed": res.elapsed,
            }
        else:
            out[name] = {
                "wall_time": None,
                "ratio": None,
                "prepare_time": None,
                "elapsed": res.elapsed,
            }
    return out


# ----------------------------------------------------------------------------- curves
@dataclass
class CurveScore:
    """An external curve and its scores against each successful backend."""

    path: str
    label: str
    data: pd.DataFrame | None = None
    error: str | None = None
    scores: dict[str, Comparison | str] = field(default_factory=dict)

    @property
    def channels(self) -> list[str]:
        """The curve's channels (its columns besides ``t``)."""
        return [] if self.data is None else [c for c in self.data.columns if c != "t"]

    @property
    def failed(self) -> bool:
        """True when the curve could not be scored against any backend."""
        return self.error is not None or not any(
            isinstance(s, Comparison) for s in self.scores.values()
        )


def read_curve(path: str | Path) -> pd.DataFrame:
    """An external curve: a ``t`` column (s) and trajectory channels, SI units.

    Lines starting with ``#`` are comments.  Raises :class:`ComparisonError` when the file
    cannot be read, lacks ``t``, has a column that is not a channel name, or holds text.
    """
    try:
        frame = pd.read_csv(path, comment="#")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ComparisonError(f"{path}: cannot be read as CSV ({exc})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    if "t" not in frame:
        raise ComparisonError(f"{path}: no 't' column")
    unknown = [c for c in frame.columns if c not in COLUMNS and c not in EXTENSION_COLUMNS]
    if unknown:
        raise ComparisonError(
            f"{path}: not trajectory channels (docs/model.md): {', '.join(unknown)}"
        )
    if len(frame.columns) < 2:
        raise ComparisonError(f"{path}: no channel besides 't'")
    try:
        frame = frame.apply(pd.to_numeric)
    except (ValueError, TypeError) as exc:
        raise ComparisonError(f"{path}: non-numeric value ({exc})") from None
    return frame


def score_curve(path: str | Path, results: Mapping[str, BackendResult]) -> CurveScore:
    """Read ``path`` and compare every successful backend with it (the curve is the
    reference: its sample times inside the overlap are the grid)."""
    score = CurveScore(path=str(path), label=Path(path).stem)
    try:
        score.data = read_curve(path)
    except ComparisonError as exc:
        score.error = str(exc)
        return score
    curve = score.data
    given = [c for c in curve.columns if c != "t" and np.isfinite(curve[c]).any()]
    for name, res in results.items():
        if not res.ok:
            continue
        data = res.trajectory.data
        if data["t"].iloc[-1] <= data["t"].iloc[-2]:
            data = data.iloc[:-1]
        channels = [c for c in given if np.isfinite(data[c]).any()]
        if {"x_b", "y_b"} <= set(channels):
            channels.append("position")
        if not channels:
            score.scores[name] = "no channel in common"
            continue
        try:
            score.scores[name] = compare_frames(
                data, curve, name=name, reference_name=score.label, channels=channels
            )
        except ComparisonError as exc:
            score.scores[name] = str(exc)
    if not score.scores:
        score.error = "no backend ran"
    return score


# ----------------------------------------------------------------------------- convergence
@dataclass(frozen=True)
class ConvergenceRow:
    backend: str
    parameter: str | None
    points: tuple[dict[str, Any], ...]
    order: float | None
    error: str | None = None


def convergence_table(
    results: Mapping[str, BackendResult], reference: str
) -> dict[str, ConvergenceRow]:
    """Per backend: each level's setting, wall time (s), error against the reference (m)."""
    ref = results.get(reference)
    out = {}
    for name, res in results.items():
        if not res.ok:
            continue
        points: list[ConvergencePoint] = res.convergence
        rows = []
        for p in points:
            err, note = None, p.error
            if p.samples is not None and ref is not None and ref.ok:
                try:
                    err = position_difference(p.samples, ref.trajectory.data)
                except ComparisonError as exc:
                    note = str(exc)
            rows.append(
                {
                    "value": p.value,
                    "wall_time": None if p.error else p.wall_time,
                    "error_m": err,
                    "failure": note,
                }
            )
        out[name] = ConvergenceRow(
            name,
            points[0].parameter if points else None,
            tuple(rows),
            observed_order(points),
            res.convergence_error or (None if points else "no step or tolerance setting"),
        )
    return out


# ----------------------------------------------------------------------------- export
def comparison_dict(cmp: Comparison | str | None) -> dict | None:
    if isinstance(cmp, Comparison):
        return {c: m.as_dict() for c, m in cmp.channels.items()}
    return None


def metrics_rows(
    comparisons: Mapping[str, Comparison | str], reference: str, curves: list[CurveScore]
) -> pd.DataFrame:
    """One row per (kind, backend, reference, channel) with the metrics, for metrics.csv."""
    rows = []
    for name, cmp in comparisons.items():
        if name != reference and isinstance(cmp, Comparison):
            rows += [
                {
                    "kind": "backend",
                    "backend": name,
                    "reference": reference,
                    "channel": c,
                    **m.as_dict(),
                }
                for c, m in cmp.channels.items()
            ]
    for curve in curves:
        for name, cmp in curve.scores.items():
            if isinstance(cmp, Comparison):
                rows += [
                    {
                        "kind": "curve",
                        "backend": name,
                        "reference": curve.label,
                        "channel": c,
                        **m.as_dict(),
                    }
                    for c, m in cmp.channels.items()
                ]
    columns = ["kind", "backend", "reference", "channel", *METRICS, "t_worst", "n"]
    return pd.DataFrame(rows, columns=columns)
