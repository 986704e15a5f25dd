"""The frame every figure of a sweep or a Monte Carlo study is drawn in (matplotlib, Agg):
the panel grid, one legend, the atomic write, the metric's axis label and the loop that
records each figure as it is written.  The figures themselves are :mod:`.plots` (a sweep's)
and :mod:`.montecarlo.plots` (a study's)."""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from .outputs import METRICS

__all__ = ["COLORS", "pyplot", "save", "panels", "no_offset", "legend", "axis_label", "draw_all"]

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def pyplot():
    """matplotlib's pyplot on the Agg backend (no display needed), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def axis_label(metric: str) -> str:
    """``label (unit)`` of a metric for an axis, ``(–)`` when it is dimensionless."""
    m = METRICS[metric]
    return f"{m.label} ({'–' if m.unit == '1' else m.unit})"


def save(fig, path: Path) -> Path:
    """Write the figure atomically (a kill leaves the old file or the new one, whole)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        pyplot().close(fig)
    return path


def panels(n: int, ncols: int, w: float = 4.6, h: float = 3.2):
    """A figure of ``n`` panels in rows of ``ncols`` (the spare ones hidden): (fig, axes)."""
    plt = pyplot()
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False, layout="constrained"
    )
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    no_offset(axes.flat)
    return fig, list(axes.flat)


def no_offset(axes: Iterable) -> None:
    """Tick labels in full (18624.4 m), not as an offset "+1.862e4" and a remainder."""
    for ax in axes:
        ax.ticklabel_format(useOffset=False)


def legend(fig, axes) -> None:
    """One legend for the figure, from the first axes that has labelled artists."""
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=len(handles))
            return


def draw_all(
    jobs: Iterable[Callable[[], list[Path]]],
    record: Callable[[list[Path]], None] | None = None,
) -> list[Path]:
    """Run each figure job in turn; ``record`` is called with each one's paths as soon as
    they are written, so that a failure in a later figure leaves the earlier ones known as
    the study's own."""
    paths: list[Path] = []
    for job in jobs:
        written = job()
        if record is not None and written:
            record(written)
        paths += written
    return paths
