"""Figures of a sweep (matplotlib, Agg), written as PNG files; each function returns the
paths it wrote.

- :func:`tornado` (one-at-a-time): per metric, the swing from each parameter's lowest to
  highest level about the nominal value, largest on top;
- :func:`response_curves` (grid): the metric against each parameter, the mean over the other
  parameters' levels with their min–max band;
- :func:`heatmap` (grid, ≥ 2 parameters): the metric over the first two parameters (mean over
  the rest), each cell's value written in it;
- :func:`morris_bars` and :func:`sobol_bars`: μ*/σ and S1/ST with 95 % confidence intervals;
- :func:`spread` (≥ 2 backends): the same metric from each backend, case by case, and the
  cross-backend spread (max − min) against each parameter, which shows where the
  formulations start to disagree.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from .design import Design
from .figure import axis_label, draw_all, legend, no_offset, panels, pyplot, save
from .indices import metric_matrix
from .outputs import METRICS
from .units import parameter_label
from .worker import OK

__all__ = [
    "tornado",
    "response_curves",
    "heatmap",
    "morris_bars",
    "sobol_bars",
    "spread",
    "all_plots",
]


LOW, HIGH = "tab:blue", "tab:red"


def _short(value) -> str:
    return f"{value:.4g}" if isinstance(value, int | float) else str(value)


def tornado(
    design: Design, indices: pd.DataFrame, backend: str, metrics: list[str], out: Path
) -> list[Path]:
    if indices.empty:
        return []
    fig, axes = panels(len(metrics), 2, w=6.0, h=1.2 + 0.5 * len(design.parameters))
    for ax, metric in zip(axes, metrics, strict=False):
        t = indices[(indices["backend"] == backend) & (indices["metric"] == metric)]
        t = t.assign(span=(t["at_high"] - t["at_low"]).abs()).sort_values("span")
        nominal = float(t["at_nominal"].iloc[0]) if len(t) else np.nan
        ypos = np.arange(len(t))
        for y, (_, r) in zip(ypos, t.iterrows(), strict=True):
            for value, color in ((r["at_low"], LOW), (r["at_high"], HIGH)):
                if np.isfinite(value) and np.isfinite(nominal):
                    ax.barh(y, value - nominal, left=nominal, color=color, alpha=0.8)
        ax.axvline(nominal, color="k", lw=0.8)
        ax.set_yticks(
            ypos,
            [
                f"{parameter_label(r.parameter)}\n[{_short(r.low_value)} … {_short(r.high_value)}]"
                for r in t.itertuples()
            ],
            fontsize=7,
        )
        ax.set_xlabel(axis_label(metric))
        ax.set_title(f"{metric}: nominal {nominal:.4g} {METRICS[metric].unit}", fontsize=9)
        if not np.isfinite(nominal):
            ax.text(0.5, 0.5, "no value at the nominal point", transform=ax.transAxes, ha="center")
    from matplotlib.patches import Patch

    fig.legend(
        [Patch(color=LOW), Patch(color=HIGH)],
        ["lowest level", "highest level"],
        fontsize=7,
        loc="outside lower center",
        ncols=2,
    )
    fig.suptitle(f"one-at-a-time sensitivity ({backend})")
    return [save(fig, out / f"tornado_{backend}.png")]


def _axis(values: pd.Series) -> tuple[np.ndarray, list[str] | None]:
    numeric = pd.to_numeric(values, errors="coerce")
    if numeric.notna().all():
        return numeric.to_numpy(dtype=float), None
    labels = sorted({str(v) for v in values})
    return np.array([labels.index(str(v)) for v in values], dtype=float), labels


def response_curves(
    design: Design, results: pd.DataFrame, backend: str, metrics: list[str], out: Path
) -> list[Path]:
    cases = design.samples_frame()
    keys = design.keys
    fig, axes = panels(len(metrics) * len(keys), len(keys))
    for i, metric in enumerate(metrics):
        y = metric_matrix(design, results, backend, metric).loc[cases.index]
        for j, key in enumerate(keys):
            ax = axes[i * len(keys) + j]
            x, labels = _axis(cases[key])
            frame = pd.DataFrame({"x": x, "y": y.to_numpy()}).groupby("x")["y"]
            mean, lo, hi = frame.mean(), frame.min(), frame.max()
            ax.plot(mean.index, mean.to_numpy(), "o-", ms=3, label="mean over the others")
            if len(keys) > 1:
                ax.fill_between(
                    mean.index, lo.to_numpy(), hi.to_numpy(), alpha=0.25, label="min–max"
                )
            if labels:
                ax.set_xticks(range(len(labels)), labels)
            ax.set_xlabel(parameter_label(key), fontsize=8)
            ax.set_ylabel(axis_label(metric), fontsize=8)
            if not np.isfinite(y.to_numpy()).any():
                ax.text(0.5, 0.5, "no values (NaN)", transform=ax.transAxes, ha="center")
    legend(fig, axes)
    fig.suptitle(f"grid response curves ({backend})")
    return [save(fig, out / f"response_{backend}.png")]


MAX_TICKS = 8  # tick labels per heatmap axis: more would overlap at a readable size


def _ticks(set_ticks, labels: list[str], rotate: bool = False) -> None:
    """Cell-centred tick labels, every k-th one so that at most MAX_TICKS show."""
    step = max(1, int(np.ceil(len(labels) / MAX_TICKS)))
    positions = np.arange(0, len(labels), step)
    shown = [labels[i] for i in positions]
    if rotate:
        set_ticks(
            positions + 0.5, shown, fontsize=7, rotation=30, ha="right", rotation_mode="anchor"
        )
    else:
        set_ticks(positions + 0.5, shown, fontsize=7)


MAX_LABELLED_CELLS = 400  # a heat map with more cells shows its colours only


def _cell_format(values: np.ndarray) -> Callable[[float], str]:
    """The format of a heat map's cells: two significant digits of their spread, so that
    neighbouring cells read apart (18624.05 and 18624.30, not 1.862e+04 twice)."""
    spread = float(np.ptp(values)) if values.size else 0.0
    scale = float(np.max(np.abs(values))) if values.size else 0.0
    if spread > 0 and scale < 1e7:
        decimals = max(0, 1 - int(np.floor(np.log10(spread))))
        if decimals <= 6:
            return lambda v: f"{v:.{decimals}f}"
    return lambda v: f"{v:.4g}"


def _cell_values(ax, mesh, values: np.ndarray) -> None:
    """Write each cell's value in it (dark text on the light cells, light on the dark), so
    that the map reads as a table too; NaN cells stay empty."""
    rows, cols = values.shape
    if rows * cols > MAX_LABELLED_CELLS:
        return
    size = 7 if rows * cols <= 36 else 6 if rows * cols <= 100 else 5
    text = _cell_format(values[np.isfinite(values)])
    for i in range(rows):
        for j in range(cols):
            v = values[i, j]
            if np.isfinite(v):
                light = mesh.norm(v) > 0.55  # viridis: light (yellow) at the top
                ax.text(
                    j + 0.5,
                    i + 0.5,
                    text(v),
                    ha="center",
                    va="center",
                    fontsize=size,
                    color="black" if light else "white",
                )


def heatmap(
    design: Design, results: pd.DataFrame, backend: str, metrics: list[str], out: Path
) -> list[Path]:
    if len(design.parameters) < 2:
        return []
    cases = design.samples_frame()
    kx, ky = design.keys[:2]
    fig, axes = panels(len(metrics), 3, w=4.4, h=3.6)
    for ax, metric in zip(axes, metrics, strict=False):
        y = metric_matrix(design, results, backend, metric).loc[cases.index]
        x1, lab1 = _axis(cases[kx])
        x2, lab2 = _axis(cases[ky])
        table = pd.DataFrame({"a": x1, "b": x2, "y": y.to_numpy()}).pivot_table(
            index="b", columns="a", values="y", aggfunc="mean", dropna=False
        )
        im = ax.pcolormesh(
            np.arange(table.shape[1] + 1),
            np.arange(table.shape[0] + 1),
            table.to_numpy(),
            shading="flat",
            cmap="viridis",
        )
        _cell_values(ax, im, table.to_numpy())
        _ticks(ax.set_xticks, lab1 or [_short(v) for v in table.columns], rotate=True)
        _ticks(ax.set_yticks, lab2 or [_short(v) for v in table.index])
        ax.set_xlabel(parameter_label(kx), fontsize=8)
        ax.set_ylabel(parameter_label(ky), fontsize=8)
        bar = fig.colorbar(im, ax=ax, label=axis_label(metric))
        bar.formatter.set_useOffset(False)  # 18624.4 m, not "+1.862e4" and 4.4
        bar.update_ticks()
        if not np.isfinite(table.to_numpy()).any():
            ax.text(0.5, 0.5, "no values (NaN)", transform=ax.transAxes, ha="center", fontsize=8)
    fig.suptitle(
        f"grid: {kx} × {ky}"
        + (" (mean over the others)" if len(design.keys) > 2 else "")
        + f" ({backend})"
    )
    return [save(fig, out / f"heatmap_{backend}.png")]


def _bars(
    indices: pd.DataFrame,
    backend: str,
    metrics: list[str],
    pairs,
    title: str,
    path: Path,
    ylabel: Callable[[str], str],
) -> list[Path]:
    if indices.empty:
        return []
    fig, axes = panels(len(metrics), 2, w=5.0, h=3.4)
    for ax, metric in zip(axes, metrics, strict=False):
        t = indices[(indices["backend"] == backend) & (indices["metric"] == metric)]
        x = np.arange(len(t))
        width = 0.8 / len(pairs)
        for k, (column, conf, name) in enumerate(pairs):
            err = t[conf].to_numpy(dtype=float) if conf else None
            ax.bar(
                x + (k - (len(pairs) - 1) / 2) * width,
                t[column].to_numpy(dtype=float),
                width,
                yerr=err,
                capsize=3,
                label=name,
            )
        ax.set_xticks(x, t["parameter"], rotation=30, ha="right", fontsize=7)
        ax.set_title(axis_label(metric), fontsize=9)
        ax.set_ylabel(ylabel(metric), fontsize=8)
        if t[pairs[0][0]].isna().all():
            ax.text(
                0.5,
                0.5,
                "no indices (failed or missing runs)",
                transform=ax.transAxes,
                ha="center",
                fontsize=8,
            )
    legend(fig, axes)
    fig.suptitle(f"{title} ({backend}), 95 % confidence intervals", fontsize=10)
    return [save(fig, path)]


def morris_bars(indices: pd.DataFrame, backend: str, metrics: list[str], out: Path) -> list[Path]:
    return _bars(
        indices,
        backend,
        metrics,
        [("mu_star", "mu_star_conf", "μ* (per full range)"), ("sigma", None, "σ")],
        "Morris elementary effects: μ* and σ in each metric's unit per full parameter range",
        out / f"morris_{backend}.png",
        lambda metric: f"μ*, σ ({METRICS[metric].unit} per full range)",
    )


def sobol_bars(indices: pd.DataFrame, backend: str, metrics: list[str], out: Path) -> list[Path]:
    return _bars(
        indices,
        backend,
        metrics,
        [("S1", "S1_conf", "S1 first order"), ("ST", "ST_conf", "ST total order")],
        "Sobol indices: dimensionless fractions of each metric's variance",
        out / f"sobol_{backend}.png",
        lambda metric: "index (–, fraction of variance)",
    )


def spread(
    design: Design, results: pd.DataFrame, backends: list[str], metrics: list[str], out: Path
) -> list[Path]:
    if len(backends) < 2:
        return []
    plt = pyplot()
    keys = design.keys
    ok = results[results["status"] == OK]
    fig, axes = plt.subplots(
        len(metrics),
        1 + len(keys),
        figsize=(4.4 * (1 + len(keys)), 3.0 * len(metrics)),
        squeeze=False,
        layout="constrained",
    )
    no_offset(axes.flat)
    for i, metric in enumerate(metrics):
        wide = ok.pivot_table(index="case", columns="backend", values=metric, aggfunc="first")
        wide = wide.reindex(columns=backends)
        ax = axes[i, 0]
        for b in backends:
            ax.plot(wide.index, wide[b], ".", ms=4, label=b)
        ax.set_xlabel("case", fontsize=8)
        ax.set_ylabel(axis_label(metric), fontsize=8)
        # a spread needs two values: NaN where only one backend gives this metric
        gap = (wide.max(axis=1) - wide.min(axis=1)).where(wide.notna().sum(axis=1) >= 2)
        if gap.isna().all():
            axes[i, 1].text(
                0.5,
                0.5,
                f"fewer than two backends give {metric}",
                transform=axes[i, 1].transAxes,
                ha="center",
                fontsize=8,
            )
        for j, key in enumerate(keys):
            x, labels = _axis(design.cases.loc[gap.index, key])
            axes[i, 1 + j].plot(x, gap.to_numpy(), ".", ms=4, color="tab:purple")
            axes[i, 1 + j].set_xlabel(parameter_label(key), fontsize=8)
            axes[i, 1 + j].set_ylabel(f"spread of {metric} ({METRICS[metric].unit})", fontsize=8)
            if labels:
                axes[i, 1 + j].set_xticks(range(len(labels)), labels)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("cross-backend spread: each backend per case, and max − min across backends")
    return [save(fig, out / "spread.png")]


def all_plots(
    design: Design,
    results: pd.DataFrame,
    indices: pd.DataFrame,
    backends: list[str],
    metrics: list[str],
    out: Path,
    record: Callable[[list[Path]], None] | None = None,
) -> list[Path]:
    """Every figure that fits the design; PNG files under ``out``, each passed to
    ``record`` as soon as it is written (:func:`~.figure.draw_all`)."""
    jobs: list[Callable[[], list[Path]]] = []
    for b in backends:
        if design.method == "oat":
            jobs.append(lambda b=b: tornado(design, indices, b, metrics, out))
        elif design.method == "grid":
            jobs.append(lambda b=b: response_curves(design, results, b, metrics, out))
            jobs.append(lambda b=b: heatmap(design, results, b, metrics, out))
        elif design.method == "morris":
            jobs.append(lambda b=b: morris_bars(indices, b, metrics, out))
        else:
            jobs.append(lambda b=b: sobol_bars(indices, b, metrics, out))
    jobs.append(lambda: spread(design, results, backends, metrics, out))
    return draw_all(jobs, record)
