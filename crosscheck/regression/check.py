"""Verdicts: a run against a reference, channel by channel and metric by metric.

The metrics are those of :func:`crosscheck.compare.compare_frames`: the run is interpolated
linearly onto the reference's sample times inside the overlap of the two time spans, so a
reference sampled differently or over part of the span (a digitised figure) is compared on
its own points.  An overlap shorter than ``min_overlap`` of the reference's span, a channel
missing on either side, or a reference with nothing to check is a
:class:`~crosscheck.compare.ComparisonError`, never a pass.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import pandas as pd

from ..compare import ComparisonError, compare_frames
from ..trajectory import UNITS, Trajectory
from .references import Reference
from .tolerance_file import Tolerances, ToleranceTable

__all__ = ["ChannelCheck", "RegressionVerdict", "check_frame", "check_reference"]


@dataclass(frozen=True)
class ChannelCheck:
    """One metric of one channel against its tolerance; ``t_worst`` is where |Δ| peaks, s."""

    channel: str
    metric: str
    value: float
    tolerance: float
    t_worst: float

    @property
    def passed(self) -> bool:
        return math.isfinite(self.value) and self.value <= self.tolerance

    @property
    def unit(self) -> str:
        if self.metric in ("nrms", "theil"):
            return "-"
        return "m" if self.channel == "position" else UNITS.get(self.channel, "")

    @property
    def ratio(self) -> float:
        """value / tolerance (inf for a zero tolerance exceeded)."""
        if self.tolerance > 0:
            return self.value / self.tolerance
        return 0.0 if self.value == 0 else math.inf


@dataclass(frozen=True)
class RegressionVerdict:
    """All checks of one run against one reference.

    Parameters
    ----------
    label : str
        The run's name in the messages.
    checks : tuple of ChannelCheck
        One per (channel, metric): its value, tolerance, unit and the time of the worst
        difference.
    t_start, t_end : float
        The overlap in time over which the curves were compared, s.
    notes : tuple of str
        Remarks said under the table.
    """

    label: str
    checks: tuple[ChannelCheck, ...]
    t_start: float
    t_end: float
    notes: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """Every check within its tolerance."""
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> list[ChannelCheck]:
        """The checks beyond their tolerance."""
        return [c for c in self.checks if not c.passed]

    @property
    def failed_channels(self) -> list[str]:
        """The channels that moved, each once, in order."""
        return list(dict.fromkeys(c.channel for c in self.failures))

    def summary(self) -> str:
        """One line: pass or FAIL, the number of checks, the span, the closest or moved ones.

        Returns
        -------
        str
            The line.
        """
        span = f"t = {self.t_start:.3f} … {self.t_end:.3f} s"
        if self.passed:
            worst = max(self.checks, key=lambda c: c.ratio)
            return (
                f"{self.label}: pass, {len(self.checks)} checks over {span} (closest: "
                f"{worst.channel} {worst.metric} at {100 * worst.ratio:.2g}% of tolerance)"
            )
        return (
            f"{self.label}: FAIL, {len(self.failures)} of {len(self.checks)} checks over "
            f"{span}; moved: {', '.join(self.failed_channels)}"
        )

    def table(self) -> str:
        """The readable table: channel, metric, value, tolerance, when the worst difference is,
        result.

        Returns
        -------
        str
            The summary line, the table and the notes.
        """
        head = (
            "channel",
            "metric",
            "value",
            "tolerance",
            "unit",
            "value/tol",
            "t_worst [s]",
            "result",
        )
        rows = [
            (
                c.channel,
                c.metric,
                f"{c.value:.4g}",
                f"{c.tolerance:.4g}",
                c.unit,
                f"{c.ratio:.3g}",
                f"{c.t_worst:.3f}",
                "pass" if c.passed else "FAIL",
            )
            for c in self.checks
        ]
        widths = [max(len(r[i]) for r in (head, *rows)) for i in range(len(head))]
        lines = [
            ("  " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True))).rstrip()
            for r in (head, *rows)
        ]
        return "\n".join([self.summary(), *lines, *(f"  note: {n}" for n in self.notes)])


def check_frame(
    run: pd.DataFrame,
    reference: pd.DataFrame,
    tolerances: Tolerances,
    *,
    min_overlap: float,
    label: str = "run",
    reference_name: str = "reference",
    notes: tuple[str, ...] = (),
) -> RegressionVerdict:
    """Check ``run`` against ``reference`` (tables with ``t``) for every declared tolerance.

    Every channel named in ``tolerances`` must be in both tables (``position`` needs
    ``x_b`` and ``y_b``); raises :class:`ComparisonError` otherwise, or when the overlap
    covers less than ``min_overlap`` of the reference's span.
    """
    if not tolerances:
        raise ComparisonError(f"{label}: no tolerances declared, nothing to check")
    run = _numeric(run, tolerances, label)
    reference = _numeric(reference, tolerances, reference_name)
    try:
        comparison = compare_frames(
            run,
            reference,
            name=label,
            reference_name=reference_name,
            channels=list(tolerances),
            min_fraction=min_overlap,
        )
    except ComparisonError as exc:
        raise ComparisonError(f"{label} against {reference_name}: {exc}") from None
    checks = tuple(
        ChannelCheck(
            channel=c,
            metric=metric,
            value=comparison.metric(c, metric),
            tolerance=tol,
            t_worst=comparison.channels[c].t_worst,
        )
        for c, metrics in tolerances.items()
        for metric, tol in metrics.items()
    )
    return RegressionVerdict(
        label=label, checks=checks, t_start=comparison.t_start, t_end=comparison.t_end, notes=notes
    )


def check_reference(
    trajectory: Trajectory, reference: Reference, table: ToleranceTable, scenario_name: str
) -> RegressionVerdict:
    """Check a run against a stored reference with the tolerances the store declares.

    The reference's channels are checked (and ``position`` when it has ``x_b`` and
    ``y_b``); a channel without a declared tolerance is listed in the notes.
    """
    declared = table.resolve(scenario_name, reference.backend)
    channels = list(reference.channels)
    if {"x_b", "y_b"} <= set(channels):
        channels.insert(0, "position")
    tolerances = {c: declared[c] for c in channels if c in declared}
    label = f"{scenario_name} / {reference.backend}"
    if not tolerances:
        raise ComparisonError(
            f"{reference.path}: none of its channels ({', '.join(channels)}) "
            f"has a tolerance in {table.source}"
        )
    notes = _notes(trajectory, reference, [c for c in channels if c not in declared])
    return check_frame(
        trajectory.data,
        reference.frame,
        tolerances,
        min_overlap=table.min_overlap,
        label=label,
        reference_name=str(reference.path),
        notes=notes,
    )


def _numeric(frame: pd.DataFrame, tolerances: Mapping[str, object], side: str) -> pd.DataFrame:
    """``t`` and the columns the checks need, as floats; missing or empty ones are an error."""
    needed: list[str] = ["t"]
    for c in tolerances:
        needed += ["x_b", "y_b"] if c == "position" else [c]
    needed = list(dict.fromkeys(needed))
    absent = [c for c in needed if c not in frame.columns]
    if "position" in tolerances and "z_b" in frame.columns and "z_b" not in needed:
        needed.append("z_b")  # a spatial table: |Δr_b| in 3-D against another spatial one
    if absent:
        raise ComparisonError(f"{side}: missing columns: {', '.join(absent)}")
    try:
        out = frame[needed].astype(float)
    except (TypeError, ValueError):
        raise ComparisonError(f"{side}: non-numeric values in {', '.join(needed)}") from None
    empty = [c for c in needed if not out[c].notna().any()]
    if empty:
        raise ComparisonError(f"{side}: no values in columns: {', '.join(empty)}")
    return out


def _notes(trajectory: Trajectory, reference: Reference, unchecked: list[str]) -> tuple[str, ...]:
    notes = []
    digest = (trajectory.meta.get("scenario") or {}).get("digest")
    if reference.digest and digest and digest != reference.digest:
        notes.append(
            f"the scenario differs from the reference's (digest {reference.digest} → {digest})"
        )
    engine, ref_engine = trajectory.meta.get("engine"), reference.meta.get("engine")
    if ref_engine and engine and engine != ref_engine:
        notes.append(f"engine {ref_engine} → {engine}")
    if unchecked:
        notes.append(f"not checked (no tolerance declared): {', '.join(unchecked)}")
    return tuple(notes)
