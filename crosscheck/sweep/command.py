"""``crosscheck sweep``: parameter sensitivity sweeps across parameters and backends.

    crosscheck sweep SCENARIO --vary KEY=SPEC [--vary ...] [--method grid|oat|morris|sobol]
        [--samples N] [--backends lagrange,...] [--metrics ...] [--executor processes|dask]
        [--scheduler ADDRESS] [--workers N] [--timeout SECONDS] [--out DIR] [--resume]

Writes DIR/results.parquet (one row per case and backend: parameters, metrics, status,
error, wall time), DIR/summary.html with its figures in DIR/plots/, and DIR/indices.csv.
"""

from __future__ import annotations

import argparse
import math
import sys

from ..options import add_overrides
from ..scenario import load_scenario
from .design import DEFAULT_SAMPLES, METHODS
from .executor import EXECUTORS, ExecutorError, open_executor
from .outputs import DEFAULT_METRICS, METRICS, default_metrics

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``sweep`` with the ``crosscheck`` command line."""
    p = subparsers.add_parser(
        "sweep",
        help="parameter sensitivity sweep (grid, one-at-a-time, Morris, Sobol)",
        description="Run a scenario over varied parameters with one or more backends, locally "
        "or on Dask; write DIR/results.parquet and DIR/summary.html.",
        epilog="SPEC: a list 0.05,0.06,0.07 | a range start:stop:count 0.05:0.08:7 | a band "
        "around the scenario's value ±10% (or +-10%; ±10%:5 for 5 grid levels).  Metrics: "
        + ", ".join(f"{k} ({m.unit})" for k, m in METRICS.items())
        + ".",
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
        help="grid (default), oat (one at a time), morris, sobol",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help=f"morris: trajectories (default {DEFAULT_SAMPLES['morris']}); sobol: "
        f"base samples, a power of 2, N·(D+2) cases (default "
        f"{DEFAULT_SAMPLES['sobol']})",
    )
    p.add_argument("--seed", type=int, default=1, help="sampling seed (default 1)")
    p.add_argument("--backends", default="lagrange", help="comma-separated backend names")
    p.add_argument(
        "--metrics",
        default=None,
        help=f"comma-separated metrics (default: {','.join(DEFAULT_METRICS)}; without "
        "v_design for a scenario with no [design] table)",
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
        help="cases per task (default 1: each case is stored as soon as it "
        "finishes; larger chunks lose their unfinished part on a kill)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="time limit of each run (case × backend); a run past it is recorded as "
        "failed and the sweep goes on (default: none)",
    )
    p.add_argument("--out", default="sweep", help="output directory (default: sweep)")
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
    from .runner import SweepError
    from .store import StoreError, SweepStore
    from .study import check_names, identity, make_design, run_study

    if args.chunk is not None and args.chunk < 1:
        raise UsageError(f"--chunk {args.chunk}: must be at least 1")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout {args.timeout!r}: must be a positive number of seconds")
    scenario = load_scenario(args.scenario, args.overrides)
    backends = _names(args.backends)
    metrics = list(default_metrics(scenario)) if args.metrics is None else _names(args.metrics)
    check_names(backends, metrics, scenario)
    design = make_design(scenario, args.vary, args.method, args.samples, args.seed)
    kind = args.executor or ("dask" if args.scheduler else "processes")
    n_cases = len(design.cases)
    try:
        SweepStore(args.out).check(identity(scenario, design, metrics), args.resume)
        with open_executor(kind, args.workers, args.scheduler) as pool:
            print(
                f"sweep {scenario.meta.name}: {design.method}, {n_cases} cases × "
                f"{len(backends)} backend(s) on {pool.description} → {args.out}",
                file=sys.stderr,
            )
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
    except (ExecutorError, StoreError) as exc:
        raise UsageError(str(exc)) from None
    except SweepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    r, res = study.run, study.results
    failed = int((res["status"] == "failed").sum())
    print(
        f"{len(res)} runs ({n_cases} cases × {len(backends)} backends): {len(res) - failed} "
        f"ok, {failed} failed; this session {r.runs_computed} runs in {r.elapsed:.1f} s on "
        f"{r.executor}: {r.runs_per_second:.2f} runs/s, {r.steady_runs_per_second:.2f} "
        f"runs/s after the {r.startup:.1f} s start-up (workers, compilation)"
        + (f"; skipped {r.runs_before} finished" if r.runs_before else "")
    )
    print(f"  {study.summary.parent / 'results.parquet'}, {study.summary}")
    for line in study.warnings:
        print(f"warning: {line}", file=sys.stderr)
    if failed:
        first = res[res["status"] == "failed"].iloc[0]
        print(f"  first failure: case {first['case']} ({first['backend']}): {first['error']}")
    return EXIT_FAILED if failed == len(res) and len(res) else EXIT_OK
