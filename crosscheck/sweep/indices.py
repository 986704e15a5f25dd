"""Sensitivity indices from a finished sweep, per backend and metric.

- one-at-a-time: for each parameter, the metric at its lowest and highest level and the
  swing (high − low) about the nominal case;
- Morris (SALib): μ, μ* (mean |elementary effect|, in the metric's unit per unit of the
  normalized parameter range, i.e. per full range), σ, and the bootstrap confidence
  interval of μ* (95 %); trajectories holding a failed or NaN run are left out;
- Sobol (SALib): first-order S1 and total-order ST with their bootstrap 95 % intervals;
  they need every sample, so a metric with a failed or NaN run gets no indices.

The tables are long: one row per (backend, metric, parameter), with ``index_unit``, the
unit of the indices in that row: the metric's (one-at-a-time), the metric's per full
parameter range (Morris), ``1``, a dimensionless fraction of the metric's variance (Sobol).

:func:`index_warnings` says when indices cannot be trusted: a Sobol index outside [0, 1] by
more than its confidence interval, or intervals too wide to read (too few samples).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from .design import MORRIS_LEVELS, Design
from .outputs import METRICS
from .worker import OK

__all__ = [
    "metric_matrix",
    "oat_table",
    "morris_table",
    "sobol_table",
    "indices_table",
    "index_warnings",
    "CONF_LEVEL",
    "RESAMPLES",
    "WIDE_SOBOL_CONF",
    "WIDE_MORRIS_CONF",
]

CONF_LEVEL = 0.95
RESAMPLES = 200
#: a Sobol interval (half-width) wider than this, on indices in [0, 1], says too few samples
WIDE_SOBOL_CONF = 0.2
#: a Morris interval of μ* wider than this fraction of μ* says too few trajectories
WIDE_MORRIS_CONF = 0.5


def metric_matrix(design: Design, results: pd.DataFrame, backend: str, metric: str) -> pd.Series:
    """The metric per case id (NaN for a failed or missing run), over all design cases."""
    rows = results[(results["backend"] == backend)]
    values = (
        rows[metric].where(rows["status"] == OK).to_numpy(dtype=float)
        if len(rows)
        else np.array([])
    )
    series = pd.Series(values, index=rows["case"].to_numpy(dtype=int), dtype=float)
    return series.reindex(design.cases.index)


def oat_table(design: Design, results: pd.DataFrame, backend: str, metric: str) -> pd.DataFrame:
    """One-at-a-time: per parameter, the metric at the lowest and highest level."""
    y = metric_matrix(design, results, backend, metric)
    nominal = float(y.loc[0])
    out = []
    for p in design.parameters:
        cases = design.cases.index[design.cases["varied"] == p.key]
        if not len(cases):
            continue
        values = design.cases.loc[cases, p.key]
        numeric = pd.to_numeric(values, errors="coerce")
        order = numeric.sort_values().index if numeric.notna().all() else cases
        lo_case, hi_case = order[0], order[-1]
        lo, hi = float(y.loc[lo_case]), float(y.loc[hi_case])
        out.append(
            {
                "backend": backend,
                "metric": metric,
                "parameter": p.key,
                "low_value": values.loc[lo_case],
                "high_value": values.loc[hi_case],
                "nominal_value": p.nominal,
                "at_low": lo,
                "at_high": hi,
                "at_nominal": nominal,
                "swing": hi - lo,
            }
        )
    return pd.DataFrame(out)


def morris_table(design: Design, results: pd.DataFrame, backend: str, metric: str) -> pd.DataFrame:
    """Morris μ, μ*, σ and the confidence interval of μ* (SALib)."""
    from SALib.analyze import morris

    sample = design.samples_frame()
    d = len(design.parameters)
    x = sample[design.keys].to_numpy(dtype=float)
    y = metric_matrix(design, results, backend, metric).loc[sample.index].to_numpy()
    traj = len(y) // (d + 1)
    good = [k for k in range(traj) if np.isfinite(y[k * (d + 1) : (k + 1) * (d + 1)]).all()]
    rows = {"backend": backend, "metric": metric, "trajectories": len(good)}
    if len(good) < 2:
        return pd.DataFrame(
            [
                {
                    **rows,
                    "parameter": k,
                    "mu": np.nan,
                    "mu_star": np.nan,
                    "sigma": np.nan,
                    "mu_star_conf": np.nan,
                }
                for k in design.keys
            ]
        )
    idx = np.concatenate([np.arange(k * (d + 1), (k + 1) * (d + 1)) for k in good])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        si = morris.analyze(
            design.problem,
            x[idx],
            y[idx],
            num_resamples=RESAMPLES,
            conf_level=CONF_LEVEL,
            num_levels=MORRIS_LEVELS,
            seed=design.seed,
        )
    return pd.DataFrame(
        [
            {
                **rows,
                "parameter": k,
                "mu": float(si["mu"][i]),
                "mu_star": float(si["mu_star"][i]),
                "sigma": float(si["sigma"][i]),
                "mu_star_conf": float(si["mu_star_conf"][i]),
            }
            for i, k in enumerate(design.keys)
        ]
    )


def sobol_table(design: Design, results: pd.DataFrame, backend: str, metric: str) -> pd.DataFrame:
    """Sobol S1 and ST with their confidence intervals (SALib); NaN when runs are missing."""
    from SALib.analyze import sobol

    sample = design.samples_frame()
    y = metric_matrix(design, results, backend, metric).loc[sample.index].to_numpy()
    base = {"backend": backend, "metric": metric, "missing": int((~np.isfinite(y)).sum())}
    nan = {"S1": np.nan, "S1_conf": np.nan, "ST": np.nan, "ST_conf": np.nan}
    if base["missing"] or np.ptp(y) == 0:
        return pd.DataFrame([{**base, "parameter": k, **nan} for k in design.keys])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        si = sobol.analyze(
            design.problem,
            y,
            calc_second_order=False,
            num_resamples=RESAMPLES,
            conf_level=CONF_LEVEL,
            seed=design.seed,
        )
    return pd.DataFrame(
        [
            {**base, "parameter": k, **{n: float(si[n][i]) for n in nan}}
            for i, k in enumerate(design.keys)
        ]
    )


_TABLES = {"oat": oat_table, "morris": morris_table, "sobol": sobol_table}


def index_unit(method: str, metric: str) -> str:
    """The unit of ``method``'s indices of ``metric``."""
    unit = METRICS[metric].unit
    if method == "sobol":
        return "1"
    if method == "morris":
        return f"{unit} per full range"
    return unit


def indices_table(
    design: Design, results: pd.DataFrame, backends: list[str], metrics: list[str]
) -> pd.DataFrame:
    """Every backend's and metric's table for the design's method (empty for a grid)."""
    table = _TABLES.get(design.method)
    if table is None:
        return pd.DataFrame()
    frames = [table(design, results, b, m) for b in backends for m in metrics]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame()
    out = pd.concat(frames, ignore_index=True)
    out.insert(
        out.columns.get_loc("metric") + 1,
        "index_unit",
        [index_unit(design.method, m) for m in out["metric"]],
    )
    return out


def _finite(*values: float) -> bool:
    return all(np.isfinite(v) for v in values)


def index_warnings(design: Design, indices: pd.DataFrame) -> list[str]:
    """One line per (backend, metric) whose indices cannot be trusted as they stand.

    Sobol: an index outside [0, 1] by more than its confidence interval (an estimator
    artefact of too few samples), or an interval wider than :data:`WIDE_SOBOL_CONF`.
    Morris: an interval of μ* wider than :data:`WIDE_MORRIS_CONF` of μ*.
    """
    if indices.empty or design.method not in ("sobol", "morris"):
        return []
    lines = []
    advice = (
        f"too few samples (--samples {design.samples}): use more"
        if design.method == "sobol"
        else f"too few trajectories (--samples {design.samples}): use more"
    )
    for (backend, metric), rows in indices.groupby(["backend", "metric"], sort=False):
        outside, wide = [], []
        for r in rows.itertuples(index=False):
            if design.method == "sobol":
                for name in ("S1", "ST"):
                    value, conf = getattr(r, name), getattr(r, f"{name}_conf")
                    if not _finite(value, conf):
                        continue
                    if value < -conf or value > 1 + conf:
                        outside.append(f"{name}({r.parameter}) = {value:.3g} ± {conf:.2g}")
                    elif conf > WIDE_SOBOL_CONF:
                        wide.append(f"{name}({r.parameter}) = {value:.3g} ± {conf:.2g}")
            elif _finite(r.mu_star, r.mu_star_conf) and r.mu_star > 0:
                if r.mu_star_conf > WIDE_MORRIS_CONF * r.mu_star:
                    wide.append(f"μ*({r.parameter}) = {r.mu_star:.3g} ± {r.mu_star_conf:.2g}")
        where = f"{design.method} {metric} ({backend})"
        if outside:
            lines.append(
                f"{where}: {', '.join(outside)} outside [0, 1] by more than the "
                f"{CONF_LEVEL:.0%} interval: {advice}"
            )
        if wide:
            limit = (
                f"wider than ±{WIDE_SOBOL_CONF:g}"
                if design.method == "sobol"
                else f"wider than {WIDE_MORRIS_CONF:.0%} of μ*"
            )
            lines.append(
                f"{where}: {CONF_LEVEL:.0%} intervals {limit}: {', '.join(wide)}: {advice}"
            )
    return lines
