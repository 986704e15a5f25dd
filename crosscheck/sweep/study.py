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

from ..scenario import Scenario, ScenarioError
from .design import Design, build_design, check_domain
from .executor import Pool
from .indices import index_warnings, indices_table
from .outputs import default_metrics
from .runner import SweepRun, run_sweep
from .session import check_names, identity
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


def make_design(
    scenario: Scenario,
    vary: Sequence[str],
    method: str = "grid",
    samples: int | None = None,
    seed: int = 1,
    **montecarlo,
) -> Design:
    """Parse the ``--vary`` texts against ``scenario`` and build the design: the one place
    that chooses the builder (``montecarlo``: ``sampling`` and ``block`` of a Monte Carlo
    design, :mod:`.montecarlo.draws`).  Every value a case would take is checked against the
    scenario's domain before anything runs (:func:`~.design.check_domain`)."""
    parameters = [resolve(spec, scenario) for spec in parse_specs(vary)]
    if method == "montecarlo":
        from .montecarlo.draws import build_montecarlo, check_draws

        design = build_montecarlo(parameters, samples, seed, **montecarlo)
        check_draws(design, scenario)
        return design
    if montecarlo:
        raise ScenarioError(
            "--sampling", "option", ", ".join(montecarlo), "only for --method montecarlo"
        )
    design = build_design(method, parameters, samples, seed)
    check_domain(design, scenario, "choose levels inside the key's range")
    return design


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
