"""A Monte Carlo study (``crosscheck sweep --method montecarlo``) on the sweep's machinery.

The draws (:mod:`.draws`) are made once, in this process, and stored in ``design.parquet``;
the runs go through the sweep's runner (:func:`..runner.run_sweep`: any executor, part files,
``--resume``); the statistics (:mod:`.statistics`) and the page (:mod:`.summary`) read only
the study's own tables.  With ``until`` the draws run in batches of ``batch`` cases, and
after each batch the first n at which the criterion holds is looked for
(:func:`.statistics.stopping_point`); the estimate then rests on cases 1 … n whatever the batch
size.  Cases a last batch ran beyond n stay in the parts (a later ``--resume`` with a tighter
criterion uses them) but not in ``results.parquet`` or the statistics.

Files, besides the sweep's (``sweep.json``, ``design.parquet``, ``parts/``):
``results.parquet`` and ``results.csv`` (one row per case and backend: case, role, backend,
the draws, the outputs, status, error, warnings, wall time, worker), ``statistics.csv``,
``agreement.csv`` (two or more backends), ``correlations.csv``, ``convergence.csv``,
``summary.html`` and ``plots/*.png``; with the landing points (a spatial scenario, whose
outputs hold ``landing_x`` and ``landing_z``) also ``dispersion.csv`` (:mod:`.dispersion`:
the mean point, the 50 % and 99.7 % ellipses, CEP50 and CEP90, each with its interval), whose
agreement across the backends joins ``agreement.csv``, and ``plots/footprint.png``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ...outputs import atomic_write_text
from ...scenario import Scenario
from ..executor import Pool
from ..outputs import montecarlo_metrics
from ..progress import Progress
from ..runner import SweepError, SweepRun, run_sweep
from ..session import check_names, identity
from ..store import SweepStore
from .draws import MonteCarloDesign
from .statistics import (
    DEFAULT_BATCH,
    INTERVALS,
    PERCENTILES,
    Until,
    agreement_table,
    convergence_table,
    correlation_table,
    progress_note,
    statistics_table,
    stopping_point,
    until_given,
)

__all__ = ["MonteCarloStudy", "Stop", "run_montecarlo"]


@dataclass
class Stop:
    """How a study with ``--until`` ended: at ``cases`` with the criterion met (``met``), or
    at the largest number of cases without it."""

    until: Until
    met: bool
    cases: int
    backends: dict[str, dict[str, float]] = field(default_factory=dict)

    def as_dict(self, interval: str) -> dict[str, Any]:
        check_every = self.until.check_every(interval)
        return {
            "until": self.until.text,
            "met": self.met,
            "cases": self.cases,
            "check_every": check_every,
            "backends": self.backends,
        }


@dataclass
class MonteCarloStudy:
    design: MonteCarloDesign  # every draw stored (the estimate uses the first ``cases``)
    cases: int  # draws in the estimate
    run: SweepRun
    results: pd.DataFrame  # one row per (case, backend), cases 0 … ``cases``
    statistics: pd.DataFrame
    agreement: pd.DataFrame
    correlations: pd.DataFrame
    convergence: pd.DataFrame
    summary: Path | None
    stop: Stop | None
    warnings: list[str]
    #: dispersion.csv's rows (:func:`.dispersion.dispersion_table`), empty without landings
    dispersion: pd.DataFrame = field(default_factory=pd.DataFrame)


def _contiguous(store: SweepStore, backends: Sequence[str], upto: int) -> int:
    """The largest n ≤ ``upto`` such that cases 0 … n are finished for every backend."""
    done = store.done()
    n = -1
    while n < upto and all((n + 1, b) in done for b in backends):
        n += 1
    return n


def _combine(runs: list[SweepRun], total: int, before: int, pool: Pool) -> SweepRun:
    computed = sum(r.runs_computed for r in runs)
    first = next((r for r in runs if r.runs_computed), None)
    return SweepRun(
        total,
        before,
        computed,
        sum(r.failed for r in runs),
        sum(r.elapsed for r in runs),
        sum(r.run_time for r in runs),
        pool.workers,
        pool.description,
        first.startup if first else math.nan,
        first.first_rows if first else 0,
    )


def run_montecarlo(
    scenario: Scenario,
    design: MonteCarloDesign,
    out: str | Path,
    pool: Pool,
    *,
    backends: Sequence[str] = ("lagrange",),
    metrics: Sequence[str] | None = None,
    until: Until | None = None,
    batch: int | None = None,
    interval: str = "order",
    percentiles: Sequence[float] = PERCENTILES,
    resume: bool = False,
    chunk: int | None = None,
    progress: bool | None = None,
    plots: bool = True,
    on_part: Callable[[Path], None] | None = None,
    timeout: float | None = None,
) -> MonteCarloStudy:
    """Run the Monte Carlo ``design`` on ``pool`` into ``out`` (see the module docstring).

    ``metrics`` None: :func:`~.outputs.montecarlo_metrics` of the scenario; the output of
    ``until`` is added when missing.  ``interval``: ``order`` or ``bootstrap``
    (:mod:`.statistics`).  ``chunk`` None: up to 10 cases per task.
    """
    if interval not in INTERVALS:
        raise ValueError(f"interval must be one of {', '.join(INTERVALS)}")
    backends = list(backends)
    metrics = list(montecarlo_metrics(scenario) if metrics is None else metrics)
    for output in until.outputs if until is not None else ():
        if output not in metrics:
            metrics.append(output)
    stopping = {until.percentile} if until is not None and not until.dispersion else set()
    percentiles = sorted(set(percentiles) | stopping)
    check_names(backends, metrics, scenario)
    store = SweepStore(out)
    ident = identity(scenario, design, metrics)
    store.check(ident, resume)
    stored = store.read_design() if resume else None
    full = design.with_stored(stored) if stored is not None else design
    store.open(ident, full.cases, backends, resume)
    limit = int(design.samples)
    batch = batch or (DEFAULT_BATCH if until is not None else limit)
    size = chunk or max(1, min(10, math.ceil(limit / (pool.workers * 8))))
    total = (limit + 1) * len(backends)
    before = len({(c, b) for c, b in store.done() if c <= limit and b in backends})
    runs: list[SweepRun] = []
    stop: Stop | None = None
    checked, previous = 0, None
    # one bar for the study (not one per batch): its ceiling is every draw's run
    mode = None if progress is None else "bar" if progress else "off"
    bar = Progress(total, initial=before, desc="montecarlo", mode=mode)
    try:
        while True:
            done = _contiguous(store, backends, limit)
            if done == previous:  # a batch that finished nothing: never loop on it
                raise SweepError(f"no progress past case {done}; continue with --resume")
            previous = done
            if until is not None and done > checked:
                results = store.read_parts()
                if runs and not until_given(results, backends, until):
                    raise SweepError(
                        f"--until {until.text}: no backend gives {' and '.join(until.outputs)} "
                        "in the first cases (every value NaN or failed); nothing to stop on"
                    )
                found = stopping_point(
                    results, backends, until, interval, design.seed, checked, done
                )
                checked = done
                if found is not None:
                    stop = Stop(until, True, found[0], found[1])
                    bar.set_note(f"--until {until.text} met at {found[0]} cases")
                    break
                bar.set_note(
                    progress_note(results, backends, until, interval, design.seed, done, limit)
                )
            if done >= limit:
                break
            target = limit if until is None else min(limit, (max(done, 0) // batch + 1) * batch)
            runs.append(
                run_sweep(
                    full.prefix(target),
                    scenario,
                    backends,
                    metrics,
                    store,
                    pool,
                    chunk=size,
                    progress=bar,
                    on_part=on_part,
                    timeout=timeout,
                    record=False,
                )
            )
    finally:
        bar.close()
        if runs:
            store.record_session(_combine(runs, total, before, pool).as_dict())
    cases = stop.cases if stop is not None else limit
    if until is not None and stop is None:
        stop = Stop(until, False, cases)
    run = _combine(runs, total, before, pool)
    results = store.consolidate(full.keys, metrics, last_case=cases, roles=full.cases["role"])
    return _finish(
        store,
        full,
        cases,
        run,
        results,
        backends,
        metrics,
        scenario,
        stop,
        interval,
        percentiles,
        plots,
    )


def _finish(
    store: SweepStore,
    design: MonteCarloDesign,
    cases: int,
    run: SweepRun,
    results: pd.DataFrame,
    backends: list[str],
    metrics: list[str],
    scenario: Scenario,
    stop: Stop | None,
    interval: str,
    percentiles: Sequence[float],
    plots: bool,
) -> MonteCarloStudy:
    from .dispersion import cep_convergence, dispersion_table
    from .statistics import convergence_points
    from .summary import study_warnings, write_montecarlo_report

    seed = design.seed
    statistics = statistics_table(results, backends, metrics, percentiles, interval, seed)
    dispersion = dispersion_table(results, backends, seed)
    agreement = agreement_table(statistics)
    if not dispersion.empty:  # do the backends' footprints lie within each other's intervals
        agreement = pd.concat([agreement, agreement_table(dispersion)], ignore_index=True)
    correlations = correlation_table(results, design.keys, backends, metrics)
    convergence = convergence_table(results, backends, metrics, percentiles, interval, seed)
    if not dispersion.empty:  # the CEPs' convergence beside the outputs' percentiles
        counts = convergence_points(cases)
        convergence = pd.concat(
            [convergence, cep_convergence(results, backends, counts, seed)], ignore_index=True
        )
    tables = {
        "statistics.csv": statistics,
        "agreement.csv": agreement,
        "correlations.csv": correlations,
        "convergence.csv": convergence,
        "dispersion.csv": dispersion,
    }
    for name, table in tables.items():
        if name in ("agreement.csv", "dispersion.csv") and table.empty:
            continue
        atomic_write_text(store.dir / name, table.to_csv(index=False))
        store.record_files([store.dir / name])
    record = {"cases": cases, "interval": interval, "percentiles": list(percentiles)}
    if stop is not None:
        record["stop"] = stop.as_dict(interval)
    store.record_entry("montecarlo", record)
    manifest = store.manifest() or {}
    study = MonteCarloStudy(
        design.prefix(cases),
        cases,
        run,
        results,
        statistics,
        agreement,
        correlations,
        convergence,
        None,
        stop,
        [],
        dispersion,
    )
    study.warnings = study_warnings(study, backends)
    study.summary = write_montecarlo_report(
        store.dir,
        study,
        backends,
        metrics,
        scenario,
        manifest.get("sessions", []),
        plots=plots,
        record=store.record_files,
    )
    return study
