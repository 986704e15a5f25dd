"""What a user waits for: each command's whole process against what it cannot do without.

Three tables, from fresh processes, each command run ``--repeat`` times after one warm-up
(the first process after an installation, or after a change of the source, compiles and
caches the kernels: its time is printed apart with ``--first-run``):

1. the small commands, ``crosscheck --version`` and ``crosscheck backends``, against
   ``python -c "import numpy"`` (target: at most 1.5×);
2. ``crosscheck run`` on the paper's case, its whole process against
   ``python -c "import numba, scipy.integrate"``, the imports no run can do without
   (target: at most 1.3×), and against numba's floor: the same imports plus one cached
   ``@njit`` kernel loaded and called, which every process that computes with numba pays
   (numba sets up its CPU target and typing registries at the first kernel it loads);
3. for lagrange, newton and point-mass, the best whole-process time of a run, the backend's
   own computing time (``wall_time`` in its JSON), the preparation time (loading the
   kernels), the overhead (process − computing) and the ratio process / computing.

The command and its yardstick run in turn (A B A B ...) and each ratio is the median of the
pairs' ratios, so that a machine whose speed drifts during the call moves both alike.

    python benchmarks/cold_start.py [--backends lagrange,newton,point-mass] [--repeat 5]
        [--first-run]   # also measure the compiling first run, with a fresh numba cache
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PAPER = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009.toml"


def one_run(backend: str, out: Path, env: dict[str, str]) -> tuple[float, dict]:
    cmd = [
        sys.executable,
        "-m",
        "crosscheck.cli",
        "run",
        str(PAPER),
        "--backend",
        backend,
        "--out",
        str(out),
    ]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    elapsed = time.perf_counter() - t0
    return elapsed, json.loads((out / f"{backend}.json").read_text())


def whole_process(cmd: list[str], env: dict[str, str]) -> float:
    """Seconds from the start of ``cmd`` to its exit (its output thrown away)."""
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def paired(
    a: list[str], b: list[str], repeat: int, env: dict[str, str]
) -> tuple[float, float, float]:
    """Median seconds of ``a`` and of ``b``, and the median of the ratios a/b of pairs run in
    turn, after one warm-up of each."""
    whole_process(a, env), whole_process(b, env)
    pairs = [(whole_process(a, env), whole_process(b, env)) for _ in range(repeat)]
    return (
        statistics.median(x for x, _ in pairs),
        statistics.median(y for _, y in pairs),
        statistics.median(x / y for x, y in pairs),
    )


#: the floor of a process that computes with numba: the yardstick's imports and one cached kernel
FLOOR = """
import numba, scipy.integrate
import numpy as np
from numba import njit

@njit(cache=True)
def f(x):
    return np.sum(x * x)

f(np.arange(3.0))
"""


def startup_table(repeat: int, out: Path, env: dict[str, str]) -> None:
    crosscheck = [sys.executable, "-m", "crosscheck.cli"]
    numpy = [sys.executable, "-c", "import numpy"]
    engines = [sys.executable, "-c", "import numba, scipy.integrate"]
    run = [*crosscheck, "run", str(PAPER), "--backend", "lagrange", "--out", str(out)]
    floor_file = out / "numba_floor.py"  # a file, so that numba can cache its kernel
    floor_file.write_text(FLOOR)
    floor = [sys.executable, str(floor_file)]
    rows = [
        (
            "crosscheck --version",
            [*crosscheck, "--version"],
            'python -c "import numpy"',
            numpy,
            1.5,
        ),
        ("crosscheck backends", [*crosscheck, "backends"], 'python -c "import numpy"', numpy, 1.5),
        (
            "crosscheck run (lagrange)",
            run,
            'python -c "import numba, scipy.integrate"',
            engines,
            1.3,
        ),
        ("numba's floor", floor, 'python -c "import numba, scipy.integrate"', engines, None),
        (
            "crosscheck run (lagrange)",
            run,
            "numba's floor (imports + one cached kernel)",
            floor,
            None,
        ),
    ]
    print(f"{'command':<26} {'s':>7}   {'against':<44} {'s':>7} {'ratio':>6} {'target':>7}")
    for name, a, yardstick, b, target in rows:
        ta, tb, ratio = paired(a, b, repeat, env)
        aim = f"{target:6.1f}×" if target else "      –"
        print(f"{name:<26} {ta:7.3f}   {yardstick:<44} {tb:7.3f} {ratio:6.2f} {aim}")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", default="lagrange,newton,point-mass")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--first-run",
        action="store_true",
        help="measure the first (compiling) run with an empty numba cache",
    )
    args = ap.parse_args()
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        if args.first_run:
            env_first = {**env, "NUMBA_CACHE_DIR": str(out / "cache")}
            t0 = time.perf_counter()
            for b in args.backends.split(","):
                one_run(b, out, env_first)
            print(
                f"first runs (compiling {args.backends} into an empty cache): "
                f"{time.perf_counter() - t0:.1f} s in all"
            )
        startup_table(args.repeat, out, env)
        rows = []
        for b in args.backends.split(","):
            one_run(b, out, env)  # warm-up: the cache holds this revision's kernels
            best, meta = min((one_run(b, out, env) for _ in range(args.repeat)), key=lambda r: r[0])
            rows.append((b, best, meta["wall_time"], meta["prepare_time"]))
    print(
        f"{'backend':<12} {'process s':>10} {'compute s':>10} {'prepare s':>10} "
        f"{'overhead s':>11} {'process/compute':>16}"
    )
    for b, whole, wall, prep in rows:
        print(
            f"{b:<12} {whole:10.3f} {wall:10.4f} {prep:10.3f} {whole - wall:11.3f} "
            f"{whole / wall:16.1f}"
        )


if __name__ == "__main__":
    main()
