"""``DIR/summary.html`` of a Monte Carlo study, in the sweep's style: the draws, the runs,
the statistics of each output with their intervals, the backends' agreement, the rank
correlations, the figures and the failures.  Reads only the study's own tables."""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...scenario import Scenario
from ..outputs import METRICS
from ..page import (
    figures_html,
    metric_note,
    outputs_table,
    results_html,
    runs_table,
    sessions_table,
    table,
    unit_text,
    write_page,
)
from ..worker import FAILED, NOT_APPLICABLE
from .statistics import BOOTSTRAP_MIN_TAIL, CONF_LEVEL, estimable_from

__all__ = ["study_warnings", "write_montecarlo_report", "needed_cases", "interval_text"]


def needed_cases(percentile: float, conf: float = CONF_LEVEL) -> tuple[int, int]:
    """The fewest values for which the distribution-free interval of the percentile has a
    lower and an upper bound: (1 − q)ⁿ ≤ α/2 and qⁿ ≤ α/2."""
    q, a = percentile / 100.0, (1.0 - conf) / 2.0
    return math.ceil(math.log(a) / math.log(1.0 - q)), math.ceil(math.log(a) / math.log(q))


def _num(value: float) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "∞" if value > 0 else "−∞"
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.6g}"


def interval_text(row, number: Callable[[float], str] | None = None) -> str:
    """``estimate [lower, upper]`` of one statistics row; for a percentile not estimable at
    its n, that and the n it needs."""
    number = number or _num
    estimate = row["estimate"]
    if isinstance(estimate, float) and math.isnan(estimate) and row["n"] >= 2:
        q = row["percentile"]
        if row["method"] == "order" and isinstance(q, float) and not math.isnan(q):
            return f"not estimable at n = {int(row['n'])} (needs n ≥ {estimable_from(q / 100)})"
    return f"{number(estimate)} [{number(row['lower'])}, {number(row['upper'])}]"


def study_warnings(study, backends: Sequence[str]) -> list[str]:
    """What a reader must know before using the numbers: failed runs (the statistics are
    over the rest), NaN values, intervals without a bound, a criterion not met."""
    out = []
    res = study.results[study.results["case"].astype(int) >= 1]
    for b in backends:
        mine = res[res["backend"] == b]
        failed = int((mine["status"] == FAILED).sum())
        if failed:
            out.append(
                f"{b}: {failed} of {len(mine)} runs failed; the statistics are over the "
                "others, which biases them if the failures depend on the draws"
            )
    stats = study.statistics
    for (b, output), group in stats.groupby(["backend", "output"], sort=False):
        first = group.iloc[0]
        if first["nan"] and first["n"]:
            out.append(f"{b}: {output} is NaN in {first['nan']} runs, left out of its statistics")
    # one line per backend and percentile, naming the outputs
    given = stats[stats["percentile"].notna() & (stats["n"] >= 2)]
    for (b, statistic), group in given.groupby(["backend", "statistic"], sort=False):
        q = group["percentile"].iloc[0] / 100.0
        n = ", ".join(sorted({str(int(v)) for v in group["n"]}))
        names = ", ".join(group["output"])
        if group["method"].iloc[0] == "order":
            unknown = group[group["estimate"].isna()]
            if len(unknown):
                out.append(
                    f"{b}: {statistic} of {', '.join(unknown['output'])}: not estimable at "
                    f"n = {n} (it needs n ≥ {estimable_from(q)}: below that its "
                    f"{CONF_LEVEL:.0%} interval cannot hold the sample's estimate)"
                )
            open_up = group[np.isposinf(group["upper"].to_numpy(dtype=float))]
            if len(open_up):
                need = needed_cases(100.0 * q)[1]
                out.append(
                    f"{b}: {statistic} of {', '.join(open_up['output'])}: at n = {n} the "
                    f"{CONF_LEVEL:.0%} interval has no upper bound (it needs n ≥ {need}): the "
                    "sample has not shown how large the percentile can be"
                )
        elif group["upper"].isna().any():
            need = math.ceil(BOOTSTRAP_MIN_TAIL / min(q, 1 - q))
            out.append(
                f"{b}: {statistic} of {names}: no bootstrap interval at n = {n} (it needs "
                f"n ≥ {need}, {BOOTSTRAP_MIN_TAIL:g} values beyond the percentile)"
            )
    if study.stop is not None and not study.stop.met:
        out.append(
            f"--until {study.stop.until.text}: not met after {study.stop.cases} cases "
            "(raise --samples and --resume to go on)"
        )
    return out


def _parameters(design) -> pd.DataFrame:
    draws = design.draws()
    rows = []
    for p in design.parameters:
        x = draws[p.key].to_numpy(dtype=float)
        rows.append(
            {
                "key": p.key,
                "unit": unit_text(p.key),
                "spec": p.spec.text,
                "distribution": p.distribution.text,
                "nominal": p.nominal,
                "mean": p.distribution.mean(),
                "sd": p.distribution.std(),
                "draws: mean": float(x.mean()) if len(x) else math.nan,
                "draws: sd": float(x.std(ddof=1)) if len(x) > 1 else math.nan,
                "draws: min": float(x.min()) if len(x) else math.nan,
                "draws: max": float(x.max()) if len(x) else math.nan,
            }
        )
    return pd.DataFrame(rows)


def _statistics(stats: pd.DataFrame, output: str) -> pd.DataFrame:
    """One row per backend: n, then each statistic as ``estimate [lower, upper]``."""
    rows = []
    mine = stats[stats["output"] == output]
    for b, group in mine.groupby("backend", sort=False):
        first = group.iloc[0]
        row: dict[str, Any] = {"backend": b, "n": int(first["n"])}
        if first["not_applicable"] and not first["n"]:
            row["note"] = "not applicable"
        for _, r in group.iterrows():
            row[r["statistic"]] = interval_text(r)
        rows.append(row)
    return pd.DataFrame(rows)


def _correlations(corr: pd.DataFrame, backend: str) -> pd.DataFrame:
    mine = corr[corr["backend"] == backend]
    if mine.empty or mine["spearman"].isna().all():
        return pd.DataFrame()
    wide = mine.pivot_table(
        index="output", columns="parameter", values="spearman", aggfunc="first", sort=False
    )
    return wide.reset_index()


def _dispersion_html(dispersion: pd.DataFrame) -> list[str]:
    """The landing dispersion's section: one row per backend, each statistic as
    ``estimate [lower, upper]`` (dispersion.csv holds the numbers)."""
    from .dispersion import DISPERSION_RESAMPLES, chi2_2dof

    rows = []
    for b, group in dispersion.groupby("backend", sort=False):
        row: dict[str, Any] = {"backend": b, "landings": int(group["n"].iloc[0])}
        for _, r in group.iterrows():
            row[f"{r['statistic']} ({r['unit']})"] = interval_text({**r, "percentile": None})
        rows.append(row)
    return [
        "<h2>Landing dispersion</h2>",
        "<p>From each backend's landing points (x, z) = (landing_x, landing_z) of the drawn "
        "cases that ran (failed runs and NaN landings left out, counted in dispersion.csv): "
        "the mean point; the covariance ellipses about it holding 50 % and 99.7 % of a "
        f"normal footprint (semi-axes √(λ·χ²₂), χ²₂ = {chi2_2dof(0.5):.4g} and "
        f"{chi2_2dof(0.997):.4g}; the azimuth ψ of the major axis, from +x toward +z); CEP50 "
        "and CEP90, the radii about the mean point holding half and 90 % of the landings "
        f"(distribution-free).  Each with its {CONF_LEVEL:.0%} bootstrap interval, "
        f"{DISPERSION_RESAMPLES} resamples of the landing points seeded from the study's "
        "seed: BCa for the mean point, the ellipses and the azimuth, percentile for the "
        "CEPs.  The footprint is plots/footprint.png.</p>",
        table(pd.DataFrame(rows)),
    ]


def write_montecarlo_report(
    directory: Path,
    study,
    backends: list[str],
    metrics: list[str],
    scenario: Scenario,
    sessions: list[dict[str, Any]],
    plots: bool = True,
    record: Callable[[list[Path]], None] | None = None,
) -> Path:
    """Draw the figures and write ``summary.html``; returns its path.  Each file is written
    atomically and passed to ``record`` as soon as it is written."""
    from .plots import montecarlo_plots

    directory = Path(directory)
    record = record or (lambda paths: None)
    design = study.design
    figures = (
        montecarlo_plots(study, backends, metrics, directory / "plots", record, scenario)
        if plots
        else []
    )
    method = study.statistics["method"].iloc[0] if len(study.statistics) else "order"
    sampling = (
        "Latin hypercube" + (f" in blocks of {design.block}" if design.block else "")
        if design.sampling == "lhs"
        else "plain random"
    )
    parts = [
        f"<h1>Monte Carlo study of {html.escape(scenario.meta.name)}</h1>",
        f"<p>{study.cases} draws × {len(backends)} backend(s): "
        f"{html.escape(', '.join(backends))}; {sampling} sampling, seed {design.seed}, one "
        "random stream per parameter.  Case 0 is the nominal point (the scenario's own "
        "values): shown for reference, not a draw.  Intervals: "
        + (
            f"{CONF_LEVEL:.0%}, distribution-free from order statistics for the "
            "percentiles, Student's t for the mean, chi-square for the standard deviation "
            "(exact for normal values)"
            if method != "bootstrap"
            else f"{CONF_LEVEL:.0%} bootstrap percentile intervals"
        )
        + ".</p>",
    ]
    stop = study.stop
    if stop is not None:
        if stop.met:
            achieved = ", ".join(
                f"{b}: {v['estimate']:.6g} [{v['lower']:.6g}, {v['upper']:.6g}]"
                for b, v in stop.backends.items()
            )
            parts.append(
                f"<p><strong>Stopped by accuracy</strong> at {stop.cases} cases: "
                f"{html.escape(stop.until.text)} met ({html.escape(achieved)}).</p>"
            )
        else:
            parts.append(
                f'<p class="bad"><strong>{html.escape(stop.until.text)} not met</strong> '
                f"after {stop.cases} cases.</p>"
            )
    if study.warnings:
        parts.append(
            '<div class="bad"><p><strong>Warnings</strong></p><ul>'
            + "".join(f"<li>{html.escape(w)}</li>" for w in study.warnings)
            + "</ul></div>"
        )
    parts += ["<h2>Parameters</h2>", table(_parameters(design))]
    parts += ["<h2>Runs</h2>", runs_table(study.results[study.results["case"] >= 1])]
    if sessions:
        parts.append(sessions_table(sessions))
    parts.append("<h2>Outputs</h2>")
    parts.append(outputs_table(metrics))
    note = metric_note(metrics, scenario)
    if note:
        parts.append(f'<p class="note">{html.escape(note)}</p>')
    parts.append(
        "<h2>Statistics</h2><p>Each cell: the estimate [lower, upper] of its "
        f"{CONF_LEVEL:.0%} interval; p99.865 is the 99.865th percentile (the 3σ load).  "
        "n: the finite values (failed runs and NaN left out).  Also in statistics.csv.</p>"
    )
    for m in metrics:
        parts.append(f"<h3>{html.escape(m)} ({html.escape(METRICS[m].unit)})</h3>")
        parts.append(table(_statistics(study.statistics, m)))
    if not study.dispersion.empty:
        parts += _dispersion_html(study.dispersion)
    if not study.agreement.empty:
        parts.append(
            "<h2>Agreement of the backends</h2><p>The same draws through each backend: "
            "<em>agree</em> when every backend's estimate lies inside every other's interval "
            "(their difference is below the estimate's own uncertainty at this number of "
            "cases).</p>"
        )
        parts.append(table(study.agreement))
    parts.append("<h2>Rank correlations (Spearman) of each output with each input</h2>")
    for b in backends:
        wide = _correlations(study.correlations, b)
        if not wide.empty:
            parts += [f"<h3>{html.escape(b)}</h3>", table(wide)]
    parts += figures_html(directory, figures, note)
    res = study.results
    na = res[res["status"] == NOT_APPLICABLE]
    if len(na):
        parts.append("<h2>Not applicable</h2>")
        parts.append(
            table(
                na.groupby("backend", sort=True)
                .agg(runs=("case", "size"), reason=("error", "first"))
                .reset_index()
            )
        )
    parts += results_html(res, design.keys, metrics)
    return write_page(
        directory, f"Monte Carlo {scenario.meta.name}", parts, res, design.keys, record
    )
