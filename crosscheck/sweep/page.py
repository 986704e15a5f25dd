"""The page a sweep and a Monte Carlo study share: ``DIR/summary.html`` in one style, its
tables (runs, sessions, failures), its figures, and the writer.  :mod:`.summary` (a sweep's
sections) and :mod:`.montecarlo.summary` (a study's) fill it."""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..outputs import atomic_write_text
from .outputs import METRICS
from .status import FAILED, NOT_APPLICABLE
from .units import parameter_unit

__all__ = [
    "MAX_FAILURES_SHOWN",
    "failure_counts",
    "runs_table",
    "sessions_table",
    "table",
    "unit_text",
    "outputs_table",
    "figures_html",
    "results_html",
    "metric_note",
    "page",
    "write_page",
]

MAX_FAILURES_SHOWN = 50
MAX_ROWS_SHOWN = 2000  # rows of the table of numbers on the page (every row: results.csv)
#: what a metric is in a scenario without the feature that makes it a design load
INSTANT_INFLATION_NOTE = (
    "peak_tension: this scenario has no [inflation] table, so the canopy is taken as fully "
    "open at deployment and the peak riser tension is the instant-inflation value at the "
    "first sample: an artefact of that assumption, not an opening load (as the report says)."
)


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
    return table(
        pd.DataFrame(
            [
                {"backend": b, "runs": n, "failed": f, "not applicable": na, "ok": n - f - na}
                for b, (n, f, na) in failure_counts(results).items()
            ]
        )
    )


def sessions_table(sessions: list[dict[str, Any]]) -> str:
    """One row per session of a sweep: executor, counts, times and throughput."""
    return table(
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
    """A whole HTML page in the sweep's style (its sortable tables sort by plain script in
    the page: no network, the page works mailed or offline)."""
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_STYLE}</style></head><body>{''.join(parts)}"
        f"<script>{_SORT_SCRIPT}</script></body></html>\n"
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


def _cell(value: Any, k: str, sortable: bool) -> str:
    """One cell; a sortable table's numbers carry their full value to sort by."""
    key = ""
    if sortable and isinstance(value, int | float) and not isinstance(value, bool):
        key = f' data-v="{float(value)!r}"' if math.isfinite(float(value)) else ' data-v=""'
    return f"<td {k}{key}>{_fmt(value)}</td>"


def table(frame: pd.DataFrame, sortable: bool = False) -> str:
    """``frame`` as an HTML table (numbers right-aligned); ``sortable``: a click on a
    column's head sorts the rows by it (again: the other way)."""
    if frame.empty:
        return "<p><em>none</em></p>"
    text = [_is_text(frame[c]) for c in frame.columns]
    cls = ['class="text"' if t else 'class="num"' for t in text]
    head = "".join(
        f"<th {k}>{html.escape(str(c))}</th>" for c, k in zip(frame.columns, cls, strict=True)
    )
    body = "".join(
        "<tr>" + "".join(_cell(v, k, sortable) for v, k in zip(row, cls, strict=True)) + "</tr>"
        for row in frame.itertuples(index=False)
    )
    kind = ' class="sortable"' if sortable else ""
    return f"<table{kind}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


#: sorts a table.sortable by the clicked column: numbers by value (data-v), words as text
_SORT_SCRIPT = """
document.querySelectorAll("table.sortable").forEach(function (t) {
  Array.prototype.forEach.call(t.tHead.rows[0].cells, function (th, i) {
    th.style.cursor = "pointer";
    th.title = "sort by this column";
    th.addEventListener("click", function () {
      var up = th.getAttribute("data-order") !== "up";
      th.setAttribute("data-order", up ? "up" : "down");
      var key = function (row) {
        var c = row.cells[i], v = c.getAttribute("data-v");
        return v === null ? c.textContent : v === "" ? NaN : parseFloat(v);
      };
      var rows = Array.prototype.slice.call(t.tBodies[0].rows);
      rows.sort(function (a, b) {
        var x = key(a), y = key(b), d;
        if (typeof x === "number" && typeof y === "number") {
          if (isNaN(x) || isNaN(y)) { d = isNaN(x) - isNaN(y); return d; }
          d = x - y;
        } else { d = String(x).localeCompare(String(y)); }
        return up ? d : -d;
      });
      rows.forEach(function (r) { t.tBodies[0].appendChild(r); });
    });
  });
});
"""


_STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 1300px; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
td, th { border: 1px solid #ccc; padding: 2px 6px; }
.num { text-align: right; } .text { text-align: left; }
th { background: #eee; } img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
.bad { color: #a00; } .note { font-size: 0.9em; color: #444; max-width: 60em; }
"""


def unit_text(key: str) -> str:
    """A parameter's unit for a table: ``–`` when dimensionless, empty when unknown."""
    unit = parameter_unit(key)
    return {None: "", "1": "–"}.get(unit, unit)


def outputs_table(metrics: Sequence[str], meaning: Callable[[str], str] | None = None) -> str:
    """One row per metric: its name, its meaning and its unit."""
    meaning = meaning or (lambda m: METRICS[m].label)
    return table(
        pd.DataFrame(
            [{"output": m, "meaning": meaning(m), "unit": METRICS[m].unit} for m in metrics]
        )
    )


def figures_html(directory: Path, figures: Sequence[Path], note: str = "") -> list[str]:
    """Each figure under its name, linked relative to the page (the page travels with its
    ``plots/``), with ``note`` beside it."""
    parts = []
    aside = f'<p class="note">{html.escape(note)}</p>' if note else ""
    for fig in figures:
        rel = fig.relative_to(directory).as_posix()
        parts.append(f'<h3>{html.escape(fig.stem)}</h3><img src="{html.escape(rel)}">{aside}')
    return parts


def metric_note(metrics: Sequence[str], scenario: Any) -> str:
    """What the figures of ``metrics`` must say about the scenario: the instant-inflation
    artefact of ``peak_tension`` without [inflation]; "" when nothing."""
    if "peak_tension" in metrics and getattr(scenario, "inflation", None) is None:
        return INSTANT_INFLATION_NOTE
    return ""


def results_html(results: pd.DataFrame, keys: Sequence[str], metrics: Sequence[str]) -> list[str]:
    """The table of numbers: each run's case, backend, inputs, outputs and status (the
    first :data:`MAX_ROWS_SHOWN` rows; every row is in ``results.csv``)."""
    head = [c for c in ("case", "role", "backend") if c in results.columns]
    frame = results[[*head, *keys, *metrics, "status"]]
    shown = frame.head(MAX_ROWS_SHOWN)
    count = (
        f"all {len(frame)} rows"
        if len(shown) == len(frame)
        else f"the first {len(shown)} of {len(frame)} rows"
    )
    return [
        "<h2>The numbers</h2>",
        f"<p>Each run's inputs and outputs, {count} (a click on a column's head sorts by "
        "it); every row, at full precision, is in results.csv and results.parquet.</p>",
        table(shown, sortable=True),
    ]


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
        parts.append(table(failed[["case", "backend", *keys, "error"]].head(MAX_FAILURES_SHOWN)))
    path = directory / "summary.html"
    atomic_write_text(path, page(title, parts))
    record([path])
    return path
