"""``DIR/summary.html``: the sweep on one page (design, counts, throughput, indices,
figures, failures), plus ``DIR/indices.csv``.  Reads only the sweep's own tables."""

from __future__ import annotations

import html
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from ..outputs import atomic_write_text
from ..scenario import Scenario
from .design import Design
from .indices import index_warnings, indices_table
from .outputs import METRICS, STEADY_FRACTION
from .page import (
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
from .plots import all_plots

__all__ = ["write_report"]

_INDEX_TITLES = {
    "oat": "one at a time: each metric, in its unit, at each parameter's lowest and highest level",
    "morris": "Morris elementary effects: μ, μ* and σ in each metric's unit per full "
    "parameter range (95 % interval of μ*)",
    "sobol": "Sobol first-order S1 and total-order ST: dimensionless fractions of each "
    "metric's variance, in [0, 1] (95 % intervals)",
}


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
        f"<p>{len(design.cases)} cases ({html.escape(design.count_text())}, case 0) × "
        f"{len(backends)} "
        f"backend(s): {html.escape(', '.join(backends))}; "
        + (f"{design.samples} base samples, seed {design.seed}. " if design.samples else "")
        + "</p>",
        "<h2>Parameters</h2>",
        table(
            pd.DataFrame(
                [
                    {
                        "key": p.key,
                        "unit": unit_text(p.key),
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
    parts.append(outputs_table(metrics, lambda m: _meaning(m, scenario)))
    note = metric_note(metrics, scenario)
    if note:
        parts.append(f'<p class="note">{html.escape(note)}</p>')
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
        parts.append(table(indices))
    parts += figures_html(directory, figures, note)
    parts += results_html(results, design.keys, metrics)
    return write_page(directory, f"sweep {scenario_name}", parts, results, design.keys, record)
