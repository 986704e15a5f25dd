"""Comparison of trajectories (or external curves) on a common time grid.

Metrics per channel, on the overlap of the two time spans (the other curve is interpolated
linearly onto the reference's sample times inside the overlap):

- ``max_abs``: max |a − r|, and ``t_worst``, the time where it occurs;
- ``rms``: √mean (a − r)²;
- ``nrms``: rms / (max r − min r), or rms / max |r| for a constant reference;
- ``theil``: Theil's inequality coefficient √mean (a − r)² / (√mean a² + √mean r²), 0 for
  identical curves and 1 for the worst possible agreement.

``position`` is a derived channel: the distance |r_b − r_b,ref| of B's CM (in three
dimensions when both tables have ``z_b``: two spatial runs, MODEL.md §11.5; a spatial and a
planar run are compared in the plane's x_b, y_b, on the columns they share).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .errors import ComparisonError
from .trajectory import Trajectory

#: channels compared by default (``position`` is |Δr_b|)
DEFAULT_CHANNELS: tuple[str, ...] = (
    "position",
    "x_b",
    "y_b",
    "v_b",
    "v_p",
    "theta_b",
    "phi_p",
    "phi_c",
    "phi_b",
    "alpha_b",
    "alpha_p",
    "tension",
)
METRICS: tuple[str, ...] = ("max_abs", "rms", "nrms", "theil")
MIN_OVERLAP_POINTS = 5


@dataclass(frozen=True)
class ChannelMetrics:
    channel: str
    max_abs: float
    rms: float
    nrms: float
    theil: float
    t_worst: float
    n: int

    def as_dict(self) -> dict[str, float]:
        return {
            "max_abs": self.max_abs,
            "rms": self.rms,
            "nrms": self.nrms,
            "theil": self.theil,
            "t_worst": self.t_worst,
            "n": self.n,
        }


@dataclass(frozen=True)
class Comparison:
    """The metrics of one curve set against a reference, channel by channel."""

    name: str
    reference: str
    t_start: float
    t_end: float
    channels: Mapping[str, ChannelMetrics] = field(default_factory=dict)

    def metric(self, channel: str, metric: str) -> float:
        return getattr(self.channels[channel], metric)

    def to_frame(self) -> pd.DataFrame:
        rows = [
            {"backend": self.name, "reference": self.reference, "channel": c, **m.as_dict()}
            for c, m in self.channels.items()
        ]
        return pd.DataFrame(rows)


def channel_metrics(
    channel: str, t: np.ndarray, a: np.ndarray, r: np.ndarray, scale: float | None = None
) -> ChannelMetrics:
    """The four metrics of ``a`` against ``r`` sampled at the same times ``t``.

    ``scale`` replaces the reference's range in ``nrms`` (used for ``position``).
    """
    d = a - r
    ok = np.isfinite(d)
    if ok.sum() < MIN_OVERLAP_POINTS:
        raise ComparisonError(f"{channel}: fewer than {MIN_OVERLAP_POINTS} comparable points")
    t, a, r, d = t[ok], a[ok], r[ok], d[ok]
    i = int(np.argmax(np.abs(d)))
    rms = float(np.sqrt(np.mean(d * d)))
    if scale is None:
        span = float(np.max(r) - np.min(r))
        scale = span if span > 0 else float(np.max(np.abs(r)))
    denom = float(np.sqrt(np.mean(a * a)) + np.sqrt(np.mean(r * r)))
    return ChannelMetrics(
        channel=channel,
        max_abs=float(abs(d[i])),
        rms=rms,
        nrms=rms / scale if scale > 0 else (0.0 if rms == 0 else np.inf),
        theil=rms / denom if denom > 0 else 0.0,
        t_worst=float(t[i]),
        n=int(ok.sum()),
    )


def overlap_grid(t_ref: np.ndarray, t_other: np.ndarray, min_fraction: float = 0.0) -> np.ndarray:
    """The reference's sample times inside the overlap of both spans.

    Raises :class:`ComparisonError` when the overlap has too few points, or covers less than
    ``min_fraction`` of the reference's span.
    """
    lo, hi = max(t_ref[0], t_other[0]), min(t_ref[-1], t_other[-1])
    grid = t_ref[(t_ref >= lo - 1e-12) & (t_ref <= hi + 1e-12)]
    if grid.size < MIN_OVERLAP_POINTS or hi <= lo:
        raise ComparisonError(
            f"time overlap too short: reference {t_ref[0]:.6g}…{t_ref[-1]:.6g} s, other "
            f"{t_other[0]:.6g}…{t_other[-1]:.6g} s"
        )
    span = t_ref[-1] - t_ref[0]
    if span > 0 and (hi - lo) < min_fraction * span:
        raise ComparisonError(
            f"time overlap {lo:.6g}…{hi:.6g} s covers {100 * (hi - lo) / span:.1f}% of the "
            f"reference span, less than the required {100 * min_fraction:.0f}%"
        )
    return grid


def _series(frame: pd.DataFrame, channel: str) -> np.ndarray | None:
    if channel in frame:
        return frame[channel].to_numpy(dtype=float)
    return None


def distinct_times(frame: pd.DataFrame) -> pd.DataFrame:
    """The table with one row per time: where an event's row repeats a time (a
    right-continuous switch written beside the sample, or two times the CSV's decimals make
    equal), the last row, the state after it; a table whose times decrease is left as it is
    (and refused by the caller).  The one place the comparison drops event rows."""
    t = frame["t"].to_numpy(dtype=float)
    step = np.diff(t)
    if not np.any(step == 0.0) or np.any(step < 0.0):
        return frame
    keep = np.append(step > 0.0, True)
    return frame.loc[keep]


def compare_frames(
    other: pd.DataFrame,
    reference: pd.DataFrame,
    *,
    name: str = "other",
    reference_name: str = "reference",
    channels: Iterable[str] | None = None,
    min_fraction: float = 0.0,
) -> Comparison:
    """Compare two tables with a ``t`` column; channels absent or all-NaN in either are skipped.

    ``position`` is computed when both have ``x_b`` and ``y_b``.
    """
    for label, frame in (("reference", reference), (name, other)):
        if "t" not in frame:
            raise ComparisonError(f"{label}: no 't' column")
    reference, other = distinct_times(reference), distinct_times(other)
    for label, frame in (("reference", reference), (name, other)):
        t = frame["t"].to_numpy(dtype=float)
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise ComparisonError(f"{label}: 't' must increase strictly")
    t_ref = reference["t"].to_numpy(dtype=float)
    t_oth = other["t"].to_numpy(dtype=float)
    grid = overlap_grid(t_ref, t_oth, min_fraction)
    wanted = list(channels) if channels is not None else list(DEFAULT_CHANNELS)
    out: dict[str, ChannelMetrics] = {}
    on_ref = np.isin(t_ref, grid)
    for channel in wanted:
        if channel == "position":
            parts = [(_series(other, c), _series(reference, c)) for c in ("x_b", "y_b")]
            if any(a is None or r is None for a, r in parts):
                continue
            dx = np.interp(grid, t_oth, parts[0][0]) - parts[0][1][on_ref]
            dy = np.interp(grid, t_oth, parts[1][0]) - parts[1][1][on_ref]
            dist = np.hypot(dx, dy)
            za, zr = _series(other, "z_b"), _series(reference, "z_b")
            dz = zs = None
            if za is not None and zr is not None:  # two spatial runs: |Δr_b| in 3-D
                zs = zr[on_ref]
                dz = np.interp(grid, t_oth, za) - zs
                dist = np.sqrt(dx * dx + dy * dy + dz * dz)
            if np.isfinite(dist).sum() >= MIN_OVERLAP_POINTS:
                xr, yr = parts[0][1][on_ref], parts[1][1][on_ref]
                span = float(np.hypot(np.ptp(xr), np.ptp(yr)))
                if zs is not None:
                    span = float(np.sqrt(np.ptp(xr) ** 2 + np.ptp(yr) ** 2 + np.ptp(zs) ** 2))
                m = channel_metrics(channel, grid, dist, np.zeros_like(dist), scale=span)
                # Theil's U of the two paths as 2-D curves
                if zs is None:
                    denom = float(
                        np.sqrt(np.mean(xr**2 + yr**2))
                        + np.sqrt(np.mean((xr + dx) ** 2 + (yr + dy) ** 2))
                    )
                else:
                    denom = float(
                        np.sqrt(np.mean(xr**2 + yr**2 + zs**2))
                        + np.sqrt(np.mean((xr + dx) ** 2 + (yr + dy) ** 2 + (zs + dz) ** 2))
                    )
                out[channel] = ChannelMetrics(
                    channel,
                    m.max_abs,
                    m.rms,
                    m.nrms,
                    m.rms / denom if denom > 0 else 0.0,
                    m.t_worst,
                    m.n,
                )
            continue
        a, r = _series(other, channel), _series(reference, channel)
        if a is None or r is None or not np.isfinite(a).any() or not np.isfinite(r).any():
            continue
        out[channel] = channel_metrics(channel, grid, np.interp(grid, t_oth, a), r[on_ref])
    if channels is not None:
        missing = [c for c in wanted if c not in out]
        if missing:
            raise ComparisonError(f"{name}: channels not comparable: {', '.join(missing)}")
    return Comparison(
        name=name,
        reference=reference_name,
        t_start=float(grid[0]),
        t_end=float(grid[-1]),
        channels=out,
    )


def compare(
    trajectory: Trajectory, reference: Trajectory, channels: Iterable[str] | None = None
) -> Comparison:
    """Compare two trajectories (the reference's samples define the grid).

    The final rows (each backend's exact stop, at slightly different times) are excluded so
    that the common grid is the shared output grid.
    """
    return compare_frames(
        trajectory.data.iloc[:-1],
        reference.data.iloc[:-1],
        name=trajectory.backend,
        reference_name=reference.backend,
        channels=channels,
    )
