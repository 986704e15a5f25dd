"""Cost and accuracy of ``symbolic`` as the elastic riser stiffens, and its derivation time
(a script, not a test).

1. The opening scenario (``models/zhu_liu_2009_opening.toml``, the whole descent unless
   ``--stop-altitude``) at several stiffnesses, the damping ratio held at the scenario's
   (10 % of critical): symbolic's wall time as a ratio to lagrange's (both at their defaults,
   run one after the other, best of ``--repeat``), its steps and riser switches, and its
   error against a tight lagrange (rtol = atol = 1e-12): B's position, the tension (of its
   peak), the riser length, the snatch load; and its energy residual.
2. ``--derivation``: the time to derive and compile each configuration (rigid/elastic riser,
   still air/wind) in a fresh process, the first one including sympy's import.

    python benchmarks/symbolic_stiffness.py [--stiffness 1e4,1e5,1e6] [--repeat 1]
        [--stop-altitude 1300] [--derivation]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario

OPENING = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009_opening.toml"
DERIVE = """
import time
t0 = time.perf_counter()
from crosscheck.backends.symbolic_model import equations
for elastic, wind in ((False, False), (True, False), (False, True), (True, True)):
    t1 = time.perf_counter()
    eq = equations(elastic, wind)
    print(f"{'elastic' if elastic else 'rigid':8s} {'wind' if wind else 'still air':9s} "
          f"derive {eq.derive_time:5.2f} s  compile {eq.compile_time:5.2f} s  "
          f"total {time.perf_counter() - t1:5.2f} s")
print(f"all four in one process, with the imports: {time.perf_counter() - t0:.2f} s")
"""


def best(backend: str, scenario, repeat: int):
    runs = [get_backend(backend).run(scenario) for _ in range(repeat)]
    return min(r.meta["wall_time"] for r in runs), runs[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stiffness", default="1e4,1e5,1e6", help="N/m, comma-separated")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--stop-altitude", type=float, default=None)
    ap.add_argument("--derivation", action="store_true")
    args = ap.parse_args()
    if args.derivation:
        subprocess.run([sys.executable, "-c", DERIVE], check=True)
    overrides = (
        [] if args.stop_altitude is None else [f"simulation.stop_altitude={args.stop_altitude}"]
    )
    base = load_scenario(OPENING, overrides)
    mp, mb = base.parachute.mass, base.projectile.mass
    mu = mp * mb / (mp + mb)
    zeta = base.riser.damping / (2 * math.sqrt(base.riser.stiffness * mu))
    span = overrides[0] if overrides else "whole descent"
    print(f"opening scenario, damping ratio {zeta:.3f}, {span}")
    print(
        f"{'k N/m':>8s} {'f_axial Hz':>10s} {'sym s':>7s} {'lag s':>7s} {'ratio':>6s} "
        f"{'steps':>6s} {'switch':>6s} {'pos m':>8s} {'T/peak':>8s} {'d m':>8s} "
        f"{'snatch':>8s} {'energy':>8s}"
    )
    for k in (float(x) for x in args.stiffness.split(",")):
        s = base.replace(**{"riser.stiffness": k, "riser.damping": 2 * zeta * math.sqrt(k * mu)})
        ref = get_backend("lagrange").run(s, rtol=1e-12, atol=1e-12)
        wall_l, _ = best("lagrange", s, max(args.repeat, 3))
        wall_s, tr = best("symbolic", s, args.repeat)
        n = min(len(tr), len(ref)) - 1
        pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n]).max()
        peak = ref.meta["events"]["peak_tension"]["tension"]
        ten = np.abs(tr["tension"][:n] - ref["tension"][:n]).max() / peak
        d = np.abs(tr["riser_length"][:n] - ref["riser_length"][:n]).max()
        sn = abs(
            tr.meta["events"]["snatch_load"]["tension"]
            - ref.meta["events"]["snatch_load"]["tension"]
        )
        stats = tr.meta["stats"]
        print(
            f"{k:8.0e} {math.sqrt(k / mu) / (2 * math.pi):10.1f} {wall_s:7.2f} {wall_l:7.3f} "
            f"{wall_s / wall_l:6.0f} {stats['steps']:6d} {stats['switches']:6d} "
            f"{pos:8.1e} {ten:8.1e} {d:8.1e} {sn / peak:8.1e} "
            f"{tr.meta['invariants']['energy_residual_relative']:8.1e}",
            flush=True,
        )


if __name__ == "__main__":
    main()
