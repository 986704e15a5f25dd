"""``DIR/summary.html``: the sweep on one page (design, counts, throughput, indices,
figures, failures), plus ``DIR/indices.csv``.  Reads only the sweep's own tables."""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..scenario import Scenario
from ..trajectory import atomic_write_text
from .design import Design
from .indices import index_warnings, indices_table
from .outputs import METRICS, STEADY_FRACTION
from .plots import all_plots
from .units import parameter_unit
from .worker import FAILED, NOT_APPLICABLE

__all__ = ["failure_counts", "runs_table", "sessions_table", "page", "write_report"]

MAX_FAILURES_SHOWN = 50
_INDEX_TITLES = {
    "oat": "one at a time: each metric, in its unit, at each parameter's lowest and highest level",
    "morris": "Morris elementary effects: μ, μ* and σ in each metric's unit per full "
    "parameter range (95 % interval of μ*)",
    "sobol": "Sobol first-order S1 and total-order ST: dimensionless fractions of each "
    "metric's variance, in [0, 1] (95 % intervals)",
}


def failure_counts(results: pd.DataFrame) -> dict[str, tuple[int, int, int]]:
    """backend → (runs, failed runs, runs not applicable)."""
    out = {}
    for backend, rows in results.groupby("backend", sort=True):
        out[str(backend)] = (
            len(rows),
            int((rows["status"] == FAILED).sum()),
            int((rows["status"] == NOT_APPLICABLE).sum()),
        )
    return out


def runs_table(results: pd.DataFrame) -> str:
    """Per backend: runs, failed, not applicable, ok."""
    return _table(
        pd.DataFrame(
            [
                {"backend": b, "runs": n, "failed": f, "not applicable": na, "ok": n - f - na}
                for b, (n, f, na) in failure_counts(results).items()
            ]
        )
    )


def sessions_table(sessions: list[dict[str, Any]]) -> str:
    """One row per session of a sweep: executor, counts, times and throughput."""
    return _table(
        pd.DataFrame(
            [
                {
                    "session": i + 1,
                    "executor": s.get("executor"),
                    "workers": s.get("workers"),
                    "runs computed": s.get("runs_computed"),
                    "failed": s.get("failed"),
                    "elapsed (s)": s.get("elapsed"),
                    "start-up (s)": s.get("startup"),
                    "runs/s": s.get("runs_per_second"),
                    "runs/s after start-up": s.get("steady_runs_per_second"),
                    "mean run wall time (s)": (s["run_time"] / s["runs_computed"])
                    if s.get("runs_computed")
                    else float("nan"),
                }
                for i, s in enumerate(sessions)
            ]
        )
    )


def page(title: str, parts: list[str]) -> str:
    """A whole HTML page in the sweep's style."""
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_STYLE}</style></head><body>{''.join(parts)}</body></html>\n"
    )


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.6g}"
    return html.escape(str(value))


def _is_text(column: pd.Series) -> bool:
    """A column of words (names, specs, errors), not of numbers: shown left-aligned."""
    values = [v for v in column if not (isinstance(v, float) and math.isnan(v))]
    return bool(values) and not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in values
    )


def _table(frame: pd.DataFrame) -> str:
    if frame.empty:
        return "<p><em>none</em></p>"
    text = [_is_text(frame[c]) for c in frame.columns]
    cls = ['class="text"' if t else 'class="num"' for t in text]
    head = "".join(
        f"<th {k}>{html.escape(str(c))}</th>" for c, k in zip(frame.columns, cls, strict=True)
    )
    body = "".join(
        "<tr>" + "".join(f"<td {k}>{_fmt(v)}</td>" for v, k in zip(row, cls, strict=True)) + "</tr>"
        for row in frame.itertuples(index=False)
    )
    return f"<table><tr>{head}</tr>{body}</table>"


_STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 1300px; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
td, th { border: 1px solid #ccc; padding: 2px 6px; }
.num { text-align: right; } .text { text-align: left; }
th { background: #eee; } img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
.bad { color: #a00; }
"""


def _meaning(metric: str, scenario: Scenario) -> str:
    label = METRICS[metric].label
    if metric == "v_design" and scenario.design is not None:
        return f"{label}, {scenario.design.altitude:g} m ([design])"
    return label


def write_report(
    directory: Path,
    design: Design,
    results: pd.DataFrame,
    backends: list[str],
    metrics: list[str],
    scenario: Scenario,
    sessions: list[dict[str, Any]],
    plots: bool = True,
    record: Callable[[list[Path]], None] | None = None,
    indices: pd.DataFrame | None = None,
) -> Path:
    """Compute the indices, draw the figures and write ``summary.html``; returns its path.

    Every file (``indices.csv``, the figures, the summary) is written atomically and passed
    to ``record`` as soon as it is written.
    """
    directory = Path(directory)
    scenario_name = scenario.meta.name
    record = record or (lambda paths: None)
    if indices is None:
        indices = indices_table(design, results, backends, metrics)
    warnings = index_warnings(design, indices)
    if not indices.empty:
        atomic_write_text(directory / "indices.csv", indices.to_csv(index=False))
        record([directory / "indices.csv"])
    figures = (
        all_plots(design, results, indices, backends, metrics, directory / "plots", record)
        if plots
        else []
    )
    parts = [
        f"<h1>Sweep of {html.escape(scenario_name)}: {design.method}</h1>",
        f"<p>{len(design.cases)} cases (case 0 is the nominal point) × {len(backends)} "
        f"backend(s): {html.escape(', '.join(backends))}; "
        + (f"{design.samples} base samples, seed {design.seed}. " if design.samples else "")
        + "</p>",
        "<h2>Parameters</h2>",
        _table(
            pd.DataFrame(
                [
                    {
                        "key": p.key,
                        "unit": {None: "", "1": "–"}.get(
                            parameter_unit(p.key), parameter_unit(p.key)
                        ),
                        "spec": p.spec.text,
                        "nominal": p.nominal,
                        "levels": len(p.levels),
                        "bounds": ""
                        if p.bounds is None
                        else f"{p.bounds[0]:.6g} … {p.bounds[1]:.6g}",
                    }
                    for p in design.parameters
                ]
            )
        ),
        "<h2>Runs</h2>",
        runs_table(results),
    ]
    if sessions:
        parts.append(sessions_table(sessions))
    parts.append("<h2>Metrics</h2>")
    parts.append(
        _table(
            pd.DataFrame(
                [
                    {"metric": m, "meaning": _meaning(m, scenario), "unit": METRICS[m].unit}
                    for m in metrics
                ]
            )
        )
    )
    parts.append(
        f"<p>t_steady: first time after deployment from which |dv_b/dt| stays below "
        f"{STEADY_FRACTION:g}·g; descent_range: x_b at the stop minus x_b at "
        "deployment (the distance under the parachute); landing_x: x_b at the stop (the "
        "range from the launch point); v_design: the speed where B first crosses the "
        "scenario's design altitude; peak_alpha_deg: max |α_b|.  NaN (–) where a run "
        "cannot give the value.</p>"
    )
    if not indices.empty:
        parts.append(f"<h2>Sensitivity indices: {_INDEX_TITLES[design.method]}</h2>")
        if warnings:
            parts.append(
                '<div class="bad"><p><strong>Warnings: these indices cannot be trusted as '
                "they stand.</strong></p><ul>"
                + "".join(f"<li>{html.escape(w)}</li>" for w in warnings)
                + "</ul></div>"
            )
        parts.append(_table(indices))
    for fig in figures:
        rel = fig.relative_to(directory).as_posix()
        parts.append(f'<h3>{html.escape(fig.stem)}</h3><img src="{html.escape(rel)}">')
    return write_page(directory, f"sweep {scenario_name}", parts, results, design.keys, record)


def write_page(
    directory: Path,
    title: str,
    parts: list[str],
    results: pd.DataFrame,
    keys: Sequence[str],
    record: Callable[[list[Path]], None],
) -> Path:
    """``parts`` and the failures (case, backend, the varied keys, the error) as
    ``directory/summary.html``, written atomically and passed to ``record``."""
    failed = results[results["status"] == FAILED]
    parts.append(f'<h2 class="{"bad" if len(failed) else ""}">Failures: {len(failed)}</h2>')
    if len(failed):
        parts.append(_table(failed[["case", "backend", *keys, "error"]].head(MAX_FAILURES_SHOWN)))
    path = directory / "summary.html"
    atomic_write_text(path, page(title, parts))
    record([path])
    return path
