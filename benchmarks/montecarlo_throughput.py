"""Monte Carlo throughput of the crosswind scenario with newton (spatial) against the planar
opening case with lagrange: cases per second on this machine, and their ratio.

    .venv/bin/python benchmarks/montecarlo_throughput.py [--samples N] [--workers N]
        [--rounds R] [--out DIR]

Each study draws the same four parameters (the drag area, the projectile's mass, the riser's
length and the deployment time, each ±5 %: keys both scenarios have) and runs the full
descent to the ground through :func:`crosscheck.sweep.run_montecarlo` (storage, statistics,
and for the crosswind case the landing dispersion; figures skipped), on a process pool of
``--workers`` (default 1: the ratio is what matters, and it is the same on any number of
workers).  Printed for each: the steady cases per second (after the start-up, which is the
workers' start and the kernels' loading or compilation), the study's wall time, and the
serial seconds of one warmed-up run in this process; then the ratio planar / spatial.  The
two studies alternate ``--rounds`` times so that both see the same load on a shared machine.
A benchmark, not a test: it reports figures, it does not pass or fail.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "crosswind, newton": (ROOT / "models" / "zhu_liu_2009_crosswind.toml", "newton"),
    "opening, lagrange": (ROOT / "models" / "zhu_liu_2009_opening.toml", "lagrange"),
}
VARY = [
    "parachute.reference_area=±5%",
    "projectile.mass=±5%",
    "riser.length=±5%",
    "flight.deploy_time=±5%",
]


def serial_seconds(scenario, backend_name: str, repeats: int = 3) -> float:
    """Median wall time of one warmed-up run in this process."""
    from crosscheck.backends import get_backend

    backend = get_backend(backend_name)
    backend.run(scenario)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        backend.run(scenario)
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def study(name: str, samples: int, seed: int, pool, out: Path) -> tuple[float, float]:
    """(steady cases per second, wall seconds) of one Monte Carlo study."""
    from crosscheck.scenario import load_scenario
    from crosscheck.sweep import make_design, run_montecarlo

    path, backend = CASES[name]
    scenario = load_scenario(path)
    design = make_design(scenario, VARY, "montecarlo", samples, seed)
    t0 = time.perf_counter()
    result = run_montecarlo(
        scenario, design, out, pool, backends=[backend], progress=False, plots=False
    )
    wall = time.perf_counter() - t0
    failed = int((result.results["status"] != "ok").sum())
    if failed:
        print(f"  {name}: {failed} runs not ok")
    return result.run.steady_runs_per_second, wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=40, help="draws per study (default 40)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=2, help="alternations (default 2)")
    parser.add_argument("--out", default=None, help="studies' directory (default: a temporary one)")
    args = parser.parse_args(argv)

    from crosscheck.scenario import load_scenario
    from crosscheck.sweep import open_executor

    base = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="mc_bench_"))
    rates: dict[str, list[float]] = {name: [] for name in CASES}
    walls: dict[str, list[float]] = {name: [] for name in CASES}
    with open_executor("processes", args.workers) as pool:
        print(f"{args.samples} draws (+ the nominal case) per study on {pool.description}")
        for r in range(args.rounds):
            for name in CASES:
                out = base / f"{name.split(',')[0]}-{r}"
                rate, wall = study(name, args.samples, r + 1, pool, out)
                rates[name].append(rate)
                walls[name].append(wall)
                print(f"  round {r + 1}, {name}: {rate:.2f} cases/s steady, {wall:.1f} s wall")
    for name, (path, backend) in CASES.items():
        serial = serial_seconds(load_scenario(path), backend)
        print(
            f"{name}: median {statistics.median(rates[name]):.2f} cases/s steady "
            f"(rounds {', '.join(f'{v:.2f}' for v in rates[name])}); one warmed-up run "
            f"{serial:.3f} s in this process ({1 / serial:.2f} runs/s)"
        )
    spatial, planar = (statistics.median(rates[n]) for n in CASES)
    print(f"ratio planar / spatial throughput: {planar / spatial:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
