"""What a user waits for: the whole `crosscheck run` process against its own computing time.

For lagrange, newton and point-mass on the paper's case, each command is run ``--repeat``
times in fresh processes after one warm-up run (the first process after an installation, or
after a change of the source, compiles and caches the kernels: its time is printed apart).
The table gives, side by side in one run: the best whole-process time, the backend's own
computing time (``wall_time`` in its JSON), the preparation time (loading the kernels), the
overhead (process − computing) and the ratio process / computing.

    python benchmarks/cold_start.py [--backends lagrange,newton,point-mass] [--repeat 5]
        [--first-run]   # also measure the compiling first run, with a fresh numba cache
"""

from __future__ import annotations

import argparse
import json
import os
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
