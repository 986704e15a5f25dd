"""A whole sweep in one call: specs → design → store → runs → results, indices, summary.

The command line (:mod:`.command`), the tests and the benchmark all go through
:func:`run_study`; it takes an open :class:`~.executor.Pool`, so a caller may reuse one pool
(and its compiled workers) for several sweeps.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..backends import REGISTRY
from ..scenario import Scenario, ScenarioError
from .design import Design, build_design
from .executor import Pool
from .indices import index_warnings, indices_table
from .outputs import METRICS, NEEDS_DESIGN, default_metrics
from .runner import SweepRun, run_sweep
from .spec import parse_specs, resolve
from .store import SweepStore
from .summary import write_report

__all__ = ["Study", "make_design", "run_study", "check_names", "identity"]


@dataclass
class Study:
    design: Design
    run: SweepRun
    results: pd.DataFrame  # one row per (case, backend)
    summary: Path | None
    indices: pd.DataFrame  # empty for a grid
    warnings: list[str]  # indices that cannot be trusted as they stand


def check_names(
    backends: Sequence[str], metrics: Sequence[str], scenario: Scenario | None = None
) -> None:
    """Unknown backend or metric names are one-line errors, and so is a metric of the design
    point for a ``scenario`` without a [design] table."""
    for b in backends:
        if b not in REGISTRY:
            raise ScenarioError(
                "--backends", "backend", b, f"unknown backend (known: {', '.join(REGISTRY)})"
            )
    for m in metrics:
        if m not in METRICS:
            raise ScenarioError(
                "--metrics", "metric", m, f"unknown metric (known: {', '.join(METRICS)})"
            )
    for m in metrics:
        if scenario is not None and scenario.design is None and m in NEEDS_DESIGN:
            raise ScenarioError(
                "--metrics",
                "metric",
                m,
                f"{scenario.source} has no [design] table (altitude, speed) to give it",
            )
    if not backends or not metrics:
        raise ScenarioError(
            "--backends", "backends", ",".join(backends), "give at least one backend and one metric"
        )


def make_design(
    scenario: Scenario,
    vary: Sequence[str],
    method: str = "grid",
    samples: int | None = None,
    seed: int = 1,
    **montecarlo,
) -> Design:
    """Parse the ``--vary`` texts against ``scenario`` and build the design
    (``montecarlo``: ``sampling`` and ``block`` of a Monte Carlo design)."""
    parameters = [resolve(spec, scenario) for spec in parse_specs(vary)]
    design = build_design(method, parameters, samples, seed, **montecarlo)
    if method == "montecarlo":
        from .draws import check_draws

        check_draws(design, scenario)
    return design


def identity(scenario: Scenario, design: Design, metrics: Sequence[str]) -> dict:
    """What ``--resume`` requires to be unchanged: the scenario, the design, the metrics."""
    return {"scenario": scenario.digest(), "metrics": list(metrics), **design.identity()}


def run_study(
    scenario: Scenario,
    design: Design,
    out: str | Path,
    pool: Pool,
    *,
    backends: Sequence[str] = ("lagrange",),
    metrics: Sequence[str] | None = None,
    resume: bool = False,
    chunk: int | None = None,
    progress: bool | None = None,
    plots: bool = True,
    on_part: Callable[[Path], None] | None = None,
    timeout: float | None = None,
) -> Study:
    """Run ``design`` on ``pool`` into directory ``out`` and write its summary.

    ``metrics`` None: :func:`~.outputs.default_metrics` of the scenario.  ``timeout``:
    each run's limit in seconds (None: none); a run past it is recorded as failed.
    """
    backends = list(backends)
    metrics = list(default_metrics(scenario) if metrics is None else metrics)
    check_names(backends, metrics, scenario)
    store = SweepStore(out)
    store.open(identity(scenario, design, metrics), design.cases, backends, resume)
    run = run_sweep(
        design,
        scenario,
        backends,
        metrics,
        store,
        pool,
        chunk=chunk,
        progress=progress,
        on_part=on_part,
        timeout=timeout,
    )
    results = store.consolidate(design.keys, metrics)
    manifest = store.manifest() or {}
    all_backends = [b for b in manifest.get("backends", backends) if b in set(results["backend"])]
    shown = all_backends or backends
    indices = indices_table(design, results, shown, metrics)
    summary = write_report(
        store.dir,
        design,
        results,
        shown,
        metrics,
        scenario,
        manifest.get("sessions", []),
        plots=plots,
        record=store.record_files,
        indices=indices,
    )
    return Study(design, run, results, summary, indices, index_warnings(design, indices))
