"""Throughput of a 1000-case sweep of ``lagrange`` on the FULL paper case.

    /work/venv/bin/python benchmarks/sweep_throughput.py [--method sobol|grid] [--workers N]
        [--executor processes|dask] [--out DIR]
    /work/venv/bin/python benchmarks/sweep_throughput.py --costs [--backends a,b,...]

``sobol``: 6 parameters, N = 128 → 128·(6 + 2) = 1024 cases (+ the nominal case);
``grid``: 10 × 10 × 10 = 1000 cases (+ the nominal case).  The sweep goes through the same
:func:`crosscheck.sweep.run_study` as ``crosscheck sweep`` (storage, indices, figures and
summary included).  Printed: the wall time, the start-up (worker processes and numba
compilation, once per worker), runs per second overall and after start-up, and the ratio of
the sweep's steady throughput to ``workers`` × the serial throughput of one warmed-up
process (1.0 = perfect scaling; below it: contention for the cores and the sweep's own
overhead).  A benchmark, not a test: it reports figures, it does not pass or fail.

``--costs``: one warmed-up run of each backend on the opening scenario in this process, as a
ratio to the estimate ``crosscheck.sweep.progress.SECONDS_PER_RUN`` from which a study says
its expected time (1.0: the estimate holds on this machine).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "models" / "zhu_liu_2009.toml"
OPENING = ROOT / "models" / "zhu_liu_2009_opening.toml"

DESIGNS = {
    "sobol": (
        [
            "parachute.reference_area=±10%",
            "parachute.apparent_mass.k11=±20%",
            "parachute.apparent_mass.k22=±20%",
            "riser.length=±20%",
            "projectile.mass=±5%",
            "flight.deploy_time=±1%",
        ],
        128,
    ),
    "grid": (
        ["parachute.reference_area=±10%:10", "riser.length=0.8:1.2:10", "projectile.mass=±5%:10"],
        None,
    ),
}


def serial_seconds_per_run(scenario, repeats: int = 5) -> float:
    """Wall time of one warmed-up lagrange run in this process (median of ``repeats``)."""
    from crosscheck.backends import get_backend

    backend = get_backend("lagrange")
    backend.run(scenario)  # compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        backend.run(scenario)
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def costs(backends: list[str]) -> int:
    """Each backend's warmed-up run of the opening scenario against its estimate."""
    from crosscheck.backends import get_backend
    from crosscheck.scenario import load_scenario
    from crosscheck.sweep.progress import SECONDS_PER_RUN

    scenario = load_scenario(OPENING)
    print(f"one run of {OPENING.name} per backend, after its preparation (compilation)")
    for name in backends:
        backend = get_backend(name)
        try:
            backend.run(scenario)  # prepare
            t0 = time.perf_counter()
            backend.run(scenario)
            seconds = time.perf_counter() - t0
        except Exception as exc:  # noqa: BLE001  (a benchmark reports, it does not stop)
            print(f"  {name:12s} failed: {str(exc).splitlines()[0] if str(exc) else exc!r}")
            continue
        estimate = SECONDS_PER_RUN.get(name)
        ratio = f"{seconds / estimate:.2f}" if estimate else "no estimate"
        print(
            f"  {name:12s} {seconds:7.2f} s a run; estimate {estimate or float('nan'):5.2f} s; "
            f"measured / estimate = {ratio}"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", choices=sorted(DESIGNS), default="sobol")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--executor", choices=("processes", "dask"), default="processes")
    parser.add_argument(
        "--out",
        default=None,
        help="sweep directory (default: a new one under the temporary directory)",
    )
    parser.add_argument(
        "--no-serial", action="store_true", help="skip the serial reference (saves one compilation)"
    )
    parser.add_argument(
        "--costs",
        action="store_true",
        help="time one run of each backend against the sweep's per-backend estimate",
    )
    parser.add_argument("--backends", default=None, help="with --costs (default: all)")
    args = parser.parse_args(argv)
    if args.costs:
        from crosscheck.backends import REGISTRY

        names = args.backends.split(",") if args.backends else list(REGISTRY)
        return costs([n.strip() for n in names if n.strip()])

    from crosscheck.scenario import load_scenario
    from crosscheck.sweep import make_design, open_executor, run_study

    scenario = load_scenario(PAPER)
    vary, samples = DESIGNS[args.method]
    design = make_design(scenario, vary, args.method, samples)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="sweep_bench_"))
    serial = None if args.no_serial else serial_seconds_per_run(scenario)
    t0 = time.perf_counter()
    with open_executor(args.executor, args.workers) as pool:
        study = run_study(scenario, design, out, pool, progress=None)
    total = time.perf_counter() - t0
    r, res = study.run, study.results
    failed = int((res["status"] == "failed").sum())
    print(
        f"{args.method}: {len(design.cases)} cases of lagrange on the full paper case, "
        f"{pool.description}"
    )
    print(
        f"  wall {total:.1f} s in all (pool start to summary written); sweep loop "
        f"{r.elapsed:.1f} s, of which start-up {r.startup:.1f} s (workers, compilation)"
    )
    print(
        f"  {r.runs_per_second:.2f} cases/s overall, {r.steady_runs_per_second:.2f} cases/s "
        f"after start-up; mean run wall time in the workers {r.run_time / r.runs_computed:.3f} s"
        f"; {failed} failed"
    )
    if serial:
        ideal = r.workers / serial
        print(
            f"  serial reference: {serial:.3f} s per run in one warmed-up process "
            f"({1 / serial:.2f} cases/s); steady sweep / ({r.workers} × serial) = "
            f"{r.steady_runs_per_second / ideal:.2f}"
        )
    print(f"  → {out / 'results.parquet'}, {study.summary}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
