"""Figures of a Monte Carlo study (matplotlib, Agg), PNG files; each returns its paths.

- :func:`convergence`: each statistic (mean and percentiles) of each output and its 95 %
  interval against the number of cases, every backend on the same axes: a sample is large
  enough when the band has narrowed to what the user needs and the estimate has settled;
- :func:`distributions`: per output, a histogram and the empirical CDF of every backend, the
  percentiles marked and the nominal case's value dashed;
- :func:`scatter`: per backend, each output against each drawn input, with Spearman's rank
  correlation and its interval in the panel's title;
- :func:`footprint`: the landing footprint of a spatial scenario's study on the ground seen
  from above (x to the right, z down the page, y toward the reader): every landing point,
  each backend's mean point, its 50 % and 99.7 % ellipses and its CEP50 and CEP90 circles
  (:mod:`.dispersion`), the line of fire and the nominal case's landing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..figure import COLORS, axis_label, draw_all, legend, panels, pyplot, save
from ..units import parameter_label
from ..worker import OK
from .statistics import sample_values, stat_name

__all__ = ["convergence", "distributions", "scatter", "footprint", "montecarlo_plots"]


def _given(results: pd.DataFrame, backends: Sequence[str], output: str) -> list[str]:
    return [b for b in backends if sample_values(results, b, output).notna().any()]


def convergence(
    table: pd.DataFrame,
    backends: Sequence[str],
    outputs: Sequence[str],
    percentiles: Sequence[float],
    out: Path,
) -> list[Path]:
    if table.empty:
        return []
    shown = [o for o in outputs if (table["output"] == o).any()]
    statistics = ["mean", *(stat_name(p) for p in percentiles)]
    fig, axes = panels(len(shown) * len(statistics), len(statistics), w=3.6, h=2.7)
    for i, output in enumerate(shown):
        for j, statistic in enumerate(statistics):
            ax = axes[i * len(statistics) + j]
            drawn = False
            for k, b in enumerate(backends):
                t = table[
                    (table["backend"] == b)
                    & (table["output"] == output)
                    & (table["statistic"] == statistic)
                ]
                if t.empty:
                    continue
                color = COLORS[k % len(COLORS)]
                n = t["cases"].to_numpy(dtype=float)
                lo = t["lower"].to_numpy(dtype=float)
                hi = t["upper"].to_numpy(dtype=float)
                est = t["estimate"].to_numpy(dtype=float)
                closed = np.isfinite(lo) & np.isfinite(hi)
                ax.fill_between(n, lo, hi, where=closed, color=color, alpha=0.2, lw=0)
                ax.plot(n, est, "-", color=color, lw=1.2, label=b)
                drawn = drawn or bool(np.isfinite(est).any())
                # an end without a bound: the other bound dashed, ▲ at the estimate
                ax.plot(
                    n, np.where(closed | ~np.isfinite(lo), np.nan, lo), "--", color=color, lw=0.8
                )
                ax.plot(
                    n, np.where(closed | ~np.isfinite(hi), np.nan, hi), "--", color=color, lw=0.8
                )
                open_up = ~np.isfinite(hi)
                if open_up.any():
                    ax.plot(n[open_up], est[open_up], "^", ms=3, color=color)
            if drawn:
                ax.set_xscale("log")
            else:  # a log axis of nothing fails to draw: a small study's extreme percentile
                ax.text(0.5, 0.5, "not estimable at these n", ha="center", transform=ax.transAxes)
            ax.set_title(f"{output}: {statistic}", fontsize=8)
            ax.set_xlabel("cases", fontsize=7)
            ax.set_ylabel(axis_label(output), fontsize=7)
            ax.tick_params(labelsize=7)
    legend(fig, axes)
    fig.suptitle(
        "convergence: each estimate and its 95 % interval (band) against the number of "
        "cases; where the interval has no upper bound yet, ▲ and its lower bound dashed",
        fontsize=9,
    )
    return [save(fig, out / "convergence.png")]


def distributions(
    results: pd.DataFrame,
    statistics: pd.DataFrame,
    backends: Sequence[str],
    outputs: Sequence[str],
    out: Path,
) -> list[Path]:
    shown = [o for o in outputs if _given(results, backends, o)]
    if not shown:
        return []
    fig, axes = panels(2 * len(shown), 2, w=5.0, h=3.0)
    nominal = results[results["case"].astype(int) == 0].set_index("backend")
    for i, output in enumerate(shown):
        hist, ecdf = axes[2 * i], axes[2 * i + 1]
        for k, b in enumerate(_given(results, backends, output)):
            color = COLORS[k % len(COLORS)]
            x = np.sort(sample_values(results, b, output).dropna().to_numpy())
            x = x[np.isfinite(x)]
            hist.hist(x, bins="auto", density=True, histtype="step", color=color, label=b)
            ecdf.step(x, np.arange(1, len(x) + 1) / len(x), where="post", color=color, label=b)
            s = statistics[
                (statistics["backend"] == b)
                & (statistics["output"] == output)
                & statistics["percentile"].notna()
            ]
            for _, r in s.iterrows():
                ecdf.plot([r["estimate"]], [r["percentile"] / 100.0], "o", ms=3, color=color)
                if k == 0:
                    ecdf.annotate(
                        f"{r['percentile']:g}",
                        (r["estimate"], r["percentile"] / 100),
                        fontsize=6,
                        xytext=(3, -8),
                        textcoords="offset points",
                    )
            if b in nominal.index and np.isfinite(nominal.loc[b, output]):
                for ax in (hist, ecdf):
                    ax.axvline(nominal.loc[b, output], color=color, ls="--", lw=0.8)
        hist.set_xlabel(axis_label(output), fontsize=8)
        hist.set_ylabel("probability density", fontsize=8)
        ecdf.set_xlabel(axis_label(output), fontsize=8)
        ecdf.set_ylabel("fraction of cases ≤ x", fontsize=8)
    legend(fig, axes[1::2])  # the CDF panels' lines
    fig.suptitle(
        "histogram and empirical CDF of each output (dots: the percentiles; dashed: the "
        "nominal case)",
        fontsize=9,
    )
    return [save(fig, out / "distributions.png")]


def scatter(
    results: pd.DataFrame,
    correlations: pd.DataFrame,
    keys: Sequence[str],
    backend: str,
    outputs: Sequence[str],
    out: Path,
) -> list[Path]:
    shown = [o for o in outputs if _given(results, [backend], o)]
    if not shown or not keys:
        return []
    rows = results[
        (results["backend"] == backend)
        & (results["case"].astype(int) >= 1)
        & (results["status"] == OK)
    ]
    fig, axes = panels(len(shown) * len(keys), len(keys), w=3.8, h=2.9)
    for i, output in enumerate(shown):
        for j, key in enumerate(keys):
            ax = axes[i * len(keys) + j]
            ax.plot(rows[key], rows[output], ".", ms=2, alpha=0.5, color="tab:blue")
            c = correlations[
                (correlations["backend"] == backend)
                & (correlations["output"] == output)
                & (correlations["parameter"] == key)
            ]
            if len(c) and np.isfinite(c["spearman"].iloc[0]):
                r = c.iloc[0]
                title = f"ρ = {r['spearman']:.3f} [{r['lower']:.3f}, {r['upper']:.3f}]"
            else:
                title = "ρ: –"
            ax.set_title(title, fontsize=8)
            ax.set_xlabel(parameter_label(key), fontsize=7)
            ax.set_ylabel(axis_label(output), fontsize=7)
            ax.tick_params(labelsize=7)
    fig.suptitle(
        f"each output against each input ({backend}), Spearman's rank correlation ρ with its "
        "95 % interval",
        fontsize=9,
    )
    return [save(fig, out / f"scatter_{backend}.png")]


def _ellipse(ax, cx, cz, major, minor, azimuth_deg, **style) -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 181)
    a = np.radians(azimuth_deg)  # the major axis along h(ψ) = (cos ψ, sin ψ) in (x, z)
    u, v = major * np.cos(t), minor * np.sin(t)
    ax.plot(cx + u * np.cos(a) - v * np.sin(a), cz + u * np.sin(a) + v * np.cos(a), **style)


def footprint(
    results: pd.DataFrame,
    dispersion: pd.DataFrame,
    backends: Sequence[str],
    scenario,
    out: Path,
    convergence: pd.DataFrame | None = None,
) -> list[Path]:
    """plots/footprint.png (see the module docstring), with CEP50 and CEP90 against the number
    of cases beside it when ``convergence`` holds them; nothing without landing points."""
    from ...spatial_metrics import line_of_fire
    from .dispersion import landing_points

    if dispersion.empty or not (dispersion["n"] > 0).any():
        return []
    from .dispersion import CEP_FRACTIONS, DISPERSION_OUTPUT

    ceps = pd.DataFrame()
    if convergence is not None and not convergence.empty:
        ceps = convergence[convergence["output"] == DISPERSION_OUTPUT]
    fig, axes = panels(2 if len(ceps) else 1, 2, w=6.5, h=5.5)
    ax = axes[0]
    nominal = results[(results["case"].astype(int) == 0) & (results["status"] == OK)]
    every = []
    for k, b in enumerate(backends):
        points = landing_points(results, b)[0]
        row = dispersion[dispersion["backend"] == b].set_index("statistic")["estimate"]
        if not len(points) or row.isna().all():
            continue
        every.append(points)
        color = COLORS[k % len(COLORS)]
        ax.plot(points[:, 0], points[:, 1], ".", ms=3, alpha=0.5, color=color, label=b)
        cx, cz = row["mean_x"], row["mean_z"]
        ax.plot([cx], [cz], "X", ms=9, color=color, mec="black", mew=0.6)
        for name, ls in (("ellipse50", "-"), ("ellipse997", "--")):
            _ellipse(
                ax, cx, cz, row[f"{name}_major"], row[f"{name}_minor"],
                row["ellipse_azimuth_deg"], color=color, ls=ls, lw=1.2,
            )  # fmt: skip
        for name in ("cep50", "cep90"):
            t = np.linspace(0.0, 2.0 * np.pi, 121)
            r = row[name]
            ax.plot(cx + r * np.cos(t), cz + r * np.sin(t), ":", color=color, lw=0.9)
        mine = nominal[nominal["backend"] == b]
        if len(mine) and np.isfinite(mine[["landing_x", "landing_z"]].to_numpy(float)).all():
            ax.plot(mine["landing_x"], mine["landing_z"], "*", ms=11, color=color, mec="black")
    if not every:
        pyplot().close(fig)
        return []
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    x0, z0, psi = line_of_fire(scenario)
    (xa, xb), (za, zb) = ax.get_xlim(), ax.get_ylim()
    reach = 2.0 * np.hypot(max(abs(xa - x0), abs(xb - x0)), max(abs(za - z0), abs(zb - z0)))
    s = np.array([-reach, reach])
    ax.plot(
        x0 + s * np.cos(psi),
        z0 + s * np.sin(psi),
        "-.",
        color="black",
        lw=1.0,
        label="line of fire",
        scalex=False,
        scaley=False,
    )
    ax.invert_yaxis()  # seen from above: y toward the reader, so +z is down the page
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("z (m), down the page: seen from above", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3, alpha=0.5)
    if len(ceps):
        _cep_convergence(axes[1], ceps, backends, list(CEP_FRACTIONS))
    legend(fig, axes)
    fig.suptitle(
        "landing footprint seen from above: every landing (dots), each backend's mean point "
        "(X), 50 % ellipse (solid), 99.7 % ellipse (dashed), CEP50 and CEP90 circles "
        "(dotted), the nominal case (★), the line of fire (dash-dot)",
        fontsize=8,
        wrap=True,
    )
    return [save(fig, out / "footprint.png")]


def _cep_convergence(ax, ceps: pd.DataFrame, backends: Sequence[str], names) -> None:
    """CEP50 (solid) and CEP90 (dashed) and their 95 % intervals (bands) against the cases."""
    for k, b in enumerate(backends):
        color = COLORS[k % len(COLORS)]
        for name, ls in zip(names, ("-", "--"), strict=False):
            t = ceps[(ceps["backend"] == b) & (ceps["statistic"] == name)]
            if t.empty:
                continue
            n = t["cases"].to_numpy(dtype=float)
            ax.fill_between(n, t["lower"].to_numpy(float), t["upper"].to_numpy(float),
                            color=color, alpha=0.15, lw=0)  # fmt: skip
            ax.plot(n, t["estimate"].to_numpy(float), ls, color=color, lw=1.2)
    ax.set_xscale("log")
    ax.set_xlabel("cases", fontsize=8)
    ax.set_ylabel("CEP50 (solid), CEP90 (dashed), m", fontsize=8)
    ax.set_title("the CEPs and their 95 % intervals against the number of cases", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3, alpha=0.5)


def montecarlo_plots(
    study,
    backends: Sequence[str],
    outputs: Sequence[str],
    out: Path,
    record: Callable[[list[Path]], None] | None = None,
    scenario=None,
) -> list[Path]:
    """Every figure of ``study`` (a :class:`~.montecarlo.MonteCarloStudy`) under ``out``;
    ``record`` is called with each figure's paths as soon as they are written.  The
    footprint needs the ``scenario`` (its line of fire)."""
    percentiles = sorted(p for p in study.statistics["percentile"].dropna().unique())
    jobs: list[Callable[[], list[Path]]] = [
        lambda: convergence(study.convergence, backends, outputs, percentiles, out),
        lambda: distributions(study.results, study.statistics, backends, outputs, out),
    ]
    for b in backends:
        jobs.append(
            lambda b=b: scatter(
                study.results, study.correlations, study.design.keys, b, outputs, out
            )
        )
    if scenario is not None and not study.dispersion.empty:
        jobs.insert(
            0,
            lambda: footprint(
                study.results, study.dispersion, backends, scenario, out, study.convergence
            ),
        )
    return draw_all(jobs, record)
