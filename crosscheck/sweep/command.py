"""``crosscheck sweep``: parameter sensitivity sweeps across parameters and backends.

    crosscheck sweep SCENARIO --vary KEY=SPEC [--vary ...] [--method grid|oat|morris|sobol]
        [--samples N] [--backends lagrange,...] [--metrics ...] [--executor processes|dask]
        [--scheduler ADDRESS] [--workers N] [--timeout SECONDS] [--out DIR] [--resume]
    crosscheck sweep SCENARIO --method montecarlo --vary KEY=DISTRIBUTION [--vary ...]
        [--samples N] [--sampling random|lhs] [--lhs-block N] [--seed S]
        [--until OUTPUT:PERCENTILE:HALFWIDTH | cep50::HALFWIDTH] [--batch N]
        [--interval order|bootstrap] ...

Writes DIR/results.parquet and DIR/results.csv (one row per case and backend: parameters,
metrics, status, error, wall time), DIR/summary.html with its figures in DIR/plots/, and
DIR/indices.csv; a
Monte Carlo study DIR/statistics.csv and the other tables of :mod:`.montecarlo.study`.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from pathlib import Path

from ..options import add_overrides
from ..scenario import load_scenario
from .design import DEFAULT_SAMPLES, METHODS
from .executor import EXECUTORS, open_executor
from .montecarlo.draws import LHS_UNTIL_BLOCK, SAMPLINGS
from .montecarlo.statistics import DEFAULT_BATCH, DEFAULT_UNTIL_SAMPLES, INTERVALS
from .outputs import (
    DEFAULT_METRICS,
    METRICS,
    MONTECARLO_METRICS,
    SPATIAL_METRICS,
    default_metrics,
)

_MONTECARLO_OPTIONS = ("sampling", "lhs_block", "until", "batch", "interval")

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``sweep`` with the ``crosscheck`` command line."""
    p = subparsers.add_parser(
        "sweep",
        help="parameter sensitivity sweep (grid, one-at-a-time, Morris, Sobol)",
        description="Run a scenario over varied parameters with one or more backends, locally "
        "or on Dask; write DIR/results.parquet and DIR/summary.html.",
        epilog="SPEC: a list 0.05,0.06,0.07 | a range start:stop:count 0.05:0.08:7 | a band "
        "around the scenario's value ±10% (or +-10%; ±10%:5 for 5 grid levels) | for "
        "montecarlo a distribution: normal(mean,sd), uniform(lo,hi), triangular(lo,mode,hi), "
        "lognormal(median,sigma) (sigma: the standard deviation of ln x), "
        "truncnormal(mean,sd,lo[,hi]) (the parent normal's mean and sd), or a band (uniform "
        "over it).  Metrics: " + ", ".join(f"{k} ({m.unit})" for k, m in METRICS.items()) + ".",
    )
    p.add_argument("scenario", help="scenario TOML file (see models/)")
    add_overrides(p, "override a scenario key for every case")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        required=True,
        help="a varied parameter (repeatable)",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="grid",
        help="grid (default), oat (one at a time), morris, sobol, montecarlo",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help=f"morris: trajectories (default {DEFAULT_SAMPLES['morris']}); sobol: "
        f"base samples, a power of 2, N·(D+2) cases (default "
        f"{DEFAULT_SAMPLES['sobol']}); montecarlo: draws (default "
        f"{DEFAULT_SAMPLES['montecarlo']}; with --until the most, default "
        f"{DEFAULT_UNTIL_SAMPLES})",
    )
    p.add_argument("--seed", type=int, default=1, help="sampling seed (default 1)")
    mc = p.add_argument_group("montecarlo")
    mc.add_argument(
        "--sampling",
        choices=SAMPLINGS,
        default=None,
        help="plain random (default) or Latin hypercube draws",
    )
    mc.add_argument(
        "--lhs-block",
        type=int,
        default=None,
        metavar="N",
        help="draws per Latin hypercube (default: all of them; with --until "
        f"{LHS_UNTIL_BLOCK}); part of the draws, unlike --batch",
    )
    mc.add_argument(
        "--until",
        default=None,
        metavar="OUTPUT:PERCENTILE:HALFWIDTH",
        help="stop once that percentile's 95%% interval has a half-width at most HALFWIDTH "
        "(in the output's unit, or relative with %%), e.g. opening_load:99.865:2%%; or, "
        "for a spatial scenario, a CEP of the landing dispersion without a percentile: "
        "cep50::HALFWIDTH or cep90::HALFWIDTH (m, or relative with %%), e.g. cep50::5%%",
    )
    mc.add_argument(
        "--batch",
        type=int,
        default=None,
        metavar="N",
        help=f"with --until: cases run between checks (default {DEFAULT_BATCH}); the "
        "result does not depend on it",
    )
    mc.add_argument(
        "--interval",
        choices=INTERVALS,
        default=None,
        help="percentile intervals from order statistics (default, distribution-free) or "
        "a bootstrap seeded by --seed",
    )
    p.add_argument("--backends", default="lagrange", help="comma-separated backend names")
    p.add_argument(
        "--metrics",
        default=None,
        help=f"comma-separated metrics (default: {','.join(DEFAULT_METRICS)}; without "
        "v_design for a scenario with no [design] table; montecarlo: those of "
        f"{','.join(MONTECARLO_METRICS)} the scenario gives, peak_tension only without "
        f"an opening load; a spatial scenario adds {','.join(SPATIAL_METRICS)} after "
        "landing_x, max_alpha_b in place of peak_alpha_deg)",
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=None,
        help="processes (default) or dask (implied by --scheduler)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local processes or LocalCluster workers (default: the cores present)",
    )
    p.add_argument(
        "--chunk",
        type=int,
        default=None,
        metavar="CASES",
        help="cases per task (default 1, montecarlo up to 10: each case is stored as soon "
        "as it finishes; larger chunks lose their unfinished part on a kill)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="time limit of each run (case × backend); a run past it is recorded as "
        "failed and the sweep goes on (default: none)",
    )
    p.add_argument(
        "--out",
        default=None,
        help="output directory (default: out/sweep/<scenario name>, or "
        "out/montecarlo/<scenario name>)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in --out, skipping finished (case, backend) runs",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.set_defaults(handler=run)
    return p


def _names(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def run(args) -> int:
    """Handler of ``crosscheck sweep``; user mistakes raise ScenarioError / UsageError."""
    from ..errors import EXIT_FAILED, EXIT_OK, UsageError
    from .store import SweepStore
    from .study import check_names, identity, make_design, run_study

    if args.chunk is not None and args.chunk < 1:
        raise UsageError(f"--chunk {args.chunk}: must be at least 1")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout {args.timeout!r}: must be a positive number of seconds")
    if args.method != "montecarlo":
        for name in _MONTECARLO_OPTIONS:
            if getattr(args, name) is not None:
                option = "--" + name.replace("_", "-")
                raise UsageError(f"{option}: only for --method montecarlo")
    scenario = load_scenario(args.scenario, args.overrides)
    if args.out is None:  # an untracked place of its own, never a folder of the user's
        kind = "montecarlo" if args.method == "montecarlo" else "sweep"
        args.out = str(Path("out") / kind / scenario.meta.name)
    if args.method == "montecarlo":
        return _run_montecarlo(args, scenario)
    backends = _names(args.backends)
    metrics = list(default_metrics(scenario)) if args.metrics is None else _names(args.metrics)
    check_names(backends, metrics, scenario)
    design = make_design(scenario, args.vary, args.method, args.samples, args.seed)
    kind = args.executor or ("dask" if args.scheduler else "processes")
    n_cases = len(design.cases)
    with _study_errors(args.out):
        SweepStore(args.out).check(identity(scenario, design, metrics), args.resume)
        with open_executor(kind, args.workers, args.scheduler, backends) as pool:
            print(
                f"sweep {scenario.meta.name}: {design.method}, {n_cases} cases "
                f"({design.count_text()}) × {len(backends)} backend(s) on "
                f"{pool.description} → {args.out}",
                file=sys.stderr,
            )
            _say_expected_time(backends, n_cases, pool.workers)
            study = run_study(
                scenario,
                design,
                args.out,
                pool,
                backends=backends,
                metrics=metrics,
                resume=args.resume,
                chunk=args.chunk,
                plots=not args.no_plots,
                timeout=args.timeout,
            )
    r, res = study.run, study.results
    failed = int((res["status"] == "failed").sum())
    na = int((res["status"] == "not applicable").sum())
    print(
        f"{len(res)} runs ({n_cases} cases × {len(backends)} backends): "
        f"{len(res) - failed - na} ok, {failed} failed"
        + (f", {na} not applicable" if na else "")
        + f"; this session {r.runs_computed} runs in {r.elapsed:.1f} s on "
        f"{r.executor}: {r.runs_per_second:.2f} runs/s, {r.steady_runs_per_second:.2f} "
        f"runs/s after the {r.startup:.1f} s start-up (workers, compilation)"
        + (f"; skipped {r.runs_before} finished" if r.runs_before else "")
    )
    print(f"  {study.summary.parent / 'results.parquet'}, results.csv, {study.summary}")
    for line in study.warnings:
        print(f"warning: {line}", file=sys.stderr)
    if failed:
        first = res[res["status"] == "failed"].iloc[0]
        print(f"  first failure: case {first['case']} ({first['backend']}): {first['error']}")
    return EXIT_FAILED if failed == len(res) and len(res) else EXIT_OK


def _run_montecarlo(args, scenario) -> int:
    """``--method montecarlo``: draw, run, print the headline statistics."""
    from ..errors import EXIT_FAILED, EXIT_OK, UsageError
    from .montecarlo.statistics import parse_until
    from .montecarlo.study import run_montecarlo
    from .montecarlo.summary import interval_text
    from .outputs import montecarlo_metrics
    from .store import SweepStore
    from .study import check_names, identity, make_design

    if args.batch is not None and args.batch < 1:
        raise UsageError(f"--batch {args.batch}: must be at least 1")
    if args.batch is not None and args.until is None:
        raise UsageError("--batch: only with --until (the cases run between two checks)")
    until = parse_until(args.until, scenario) if args.until is not None else None
    backends = _names(args.backends)
    metrics = list(montecarlo_metrics(scenario)) if args.metrics is None else _names(args.metrics)
    for output in until.outputs if until is not None else ():
        if output not in metrics:
            metrics.append(output)
    check_names(backends, metrics, scenario)
    samples = args.samples
    if samples is None and until is not None:
        samples = DEFAULT_UNTIL_SAMPLES
    sampling = args.sampling or "random"
    block = args.lhs_block
    if block is None and sampling == "lhs" and until is not None:
        block = LHS_UNTIL_BLOCK
    design = make_design(
        scenario, args.vary, "montecarlo", samples, args.seed, sampling=sampling, block=block
    )
    kind = args.executor or ("dask" if args.scheduler else "processes")
    with _study_errors(args.out):
        SweepStore(args.out).check(identity(scenario, design, metrics), args.resume)
        with open_executor(kind, args.workers, args.scheduler, backends) as pool:
            print(
                f"montecarlo {scenario.meta.name}: {design.samples} draws"
                + (f" at most, until {until.text}" if until else "")
                + f" × {len(backends)} backend(s) on {pool.description} → {args.out}",
                file=sys.stderr,
            )
            _say_expected_time(backends, len(design.cases), pool.workers)
            study = run_montecarlo(
                scenario,
                design,
                args.out,
                pool,
                backends=backends,
                metrics=metrics,
                until=until,
                batch=args.batch,
                interval=args.interval or "order",
                resume=args.resume,
                chunk=args.chunk,
                plots=not args.no_plots,
                timeout=args.timeout,
            )
    r, res = study.run, study.results
    counts = res["status"].value_counts()
    failed, na = int(counts.get("failed", 0)), int(counts.get("not applicable", 0))
    beyond = r.runs_before + r.runs_computed - len(res)  # past the stopping point
    print(
        f"{len(res)} runs in the statistics ({study.cases} draws and the nominal case × "
        f"{len(backends)} backends): {len(res) - failed - na} ok, {failed} failed, {na} not "
        f"applicable; this session computed {r.runs_computed} runs"
        + (
            f" ({beyond} past the stopping point, kept in parts/ for a later --resume)"
            if beyond > 0
            else ""
        )
        + f" in {r.elapsed:.1f} s on {r.executor}: "
        f"{r.runs_per_second:.2f} runs/s, {r.steady_runs_per_second:.2f} runs/s after the "
        f"{r.startup:.1f} s start-up"
        + (f"; skipped {r.runs_before} runs finished earlier" if r.runs_before else "")
    )
    if study.stop is not None:
        print(
            f"  --until {study.stop.until.text}: "
            + (f"met at {study.stop.cases} cases" if study.stop.met else "not met")
        )
    stats = study.statistics
    for (output, backend), group in stats.groupby(["output", "backend"], sort=False):
        if not group["n"].iloc[0]:
            continue
        cells = []
        for _, row in group.iterrows():
            if row["statistic"] in ("mean", "p50", "p99.865"):
                cells.append(f"{row['statistic']} {interval_text(row, '{:.6g}'.format)}")
        print(f"  {output} ({row['unit']}), {backend}: " + "; ".join(cells))
    for line in _footprint_lines(study.dispersion):
        print(line)
    print(
        f"  {study.summary.parent / 'results.parquet'}, results.csv, statistics.csv, "
        + ("dispersion.csv, " if not study.dispersion.empty else "")
        + f"{study.summary}"
    )
    for line in study.warnings:
        print(f"warning: {line}", file=sys.stderr)
    ok = len(res) - failed - na
    return EXIT_FAILED if ok == 0 and len(res) else EXIT_OK


def _footprint_lines(dispersion) -> list[str]:
    """One line per backend of the landing footprint: the mean point, CEP50 and CEP90 and
    the 99.7 % ellipse, each with its 95 % interval."""
    out = []
    if dispersion.empty:
        return out
    for backend, group in dispersion.groupby("backend", sort=False):
        if not group["n"].iloc[0] or group["estimate"].isna().all():
            continue
        row = group.set_index("statistic")

        def cell(name, row=row):
            r = row.loc[name]
            return f"{r['estimate']:.6g} [{r['lower']:.6g}, {r['upper']:.6g}]"

        out.append(
            f"  landing footprint (m), {backend}, {int(group['n'].iloc[0])} landings: mean "
            f"point x {cell('mean_x')}, z {cell('mean_z')}; CEP50 {cell('cep50')}; CEP90 "
            f"{cell('cep90')}; 99.7 % ellipse {cell('ellipse997_major')} × "
            f"{cell('ellipse997_minor')} at azimuth {cell('ellipse_azimuth_deg')}°"
        )
    return out


def _say_expected_time(backends: list[str], cases: int, workers: int) -> None:
    """The expected time, before the start, of a study with a slow backend."""
    from .progress import expected_time

    line = expected_time(backends, cases, workers)
    if line:
        print(line, file=sys.stderr)


@contextlib.contextmanager
def _study_errors(out: str):
    """A study's errors as the command reports them: a file that cannot be written once cases
    have run is one line (exit 1) that keeps what was written.  (A directory or executor that
    does not fit is a usage mistake, exit 2, and a task that failed as a whole a
    :class:`~crosscheck.sweep.runner.SweepError`, exit 1, each by its class.)"""
    from ..locks import hold
    from .store import SweepWriteError

    try:
        with hold(out):  # one study at a time in ``out`` (crosscheck.locks)
            yield
    except OSError as exc:  # a summary, a plot or a table on a full disk, say
        raise SweepWriteError(exc.filename or out, exc) from None
