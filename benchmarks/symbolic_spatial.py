"""``symbolic`` in three dimensions against ``newton``: cost ratios and agreement (a script,
not a test).

1. Cost: symbolic's wall time (the descent's, ``meta.wall_time``, best of ``--repeat``) as a
   ratio to newton's, in the plane (the paper's case) and in three dimensions (the paper's
   case made spatial, and the crosswind case), each backend at its defaults; the function
   evaluations of each.  The target (issue 27): the spatial ratio no worse than the planar.
2. Agreement on the crosswind case, newton against symbolic on the output grid: the largest
   difference of each body's CM position (m) and of the tension (of its peak), and the
   crosswind case's figures (landing x and z, the largest total angle of attack of each
   body, the peak tension, the spin at the ground).
3. ``--derivation``: the time to derive and compile each spatial configuration (rigid and
   elastic riser) in a fresh process with an empty cache of the derivation.

    python benchmarks/symbolic_spatial.py [--repeat 3] [--derivation]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario

MODELS = Path(__file__).resolve().parents[1] / "models"
SPATIAL = (
    "simulation.model=spatial",
    "parachute.axial_inertia=0.002",
    "projectile.axial_inertia=0.0324",
)
DERIVE = """
import time
from crosscheck.backends.symbolic_spatial_model import spatial_equations
for elastic in (False, True):
    t1 = time.perf_counter()
    eq = spatial_equations(elastic)
    print(f"{'elastic' if elastic else 'rigid':8s} n = {eq.n}  derive {eq.derive_time:5.2f} s  "
          f"compile {eq.compile_time:5.2f} s  total {time.perf_counter() - t1:5.2f} s")
"""


def best(backend: str, scenario, repeat: int):
    runs = [get_backend(backend).run(scenario) for _ in range(repeat)]
    return min(r.meta["wall_time"] for r in runs), runs[0]


def numeric(trajectory) -> dict[str, np.ndarray]:
    data = trajectory.data
    return {k: np.asarray(data[k], dtype=float) for k in data if data[k].dtype.kind in "fiu"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--derivation", action="store_true")
    args = ap.parse_args()
    if args.derivation:
        with tempfile.TemporaryDirectory() as cache:  # numba's kernels compiled afresh too
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            subprocess.run([sys.executable, "-c", DERIVE], check=True, env=env)
    cases = {
        "paper, planar": load_scenario(MODELS / "zhu_liu_2009.toml"),
        "paper, spatial": load_scenario(MODELS / "zhu_liu_2009.toml", SPATIAL),
        "crosswind": load_scenario(MODELS / "zhu_liu_2009_crosswind.toml"),
    }
    runs = {}
    print(f"{'case':16s} {'newton s':>9s} {'symbolic s':>11s} {'ratio':>6s} {'nfev n/s':>16s}")
    for name, scenario in cases.items():
        tn, rn = best("newton", scenario, args.repeat)
        ts, rs = best("symbolic", scenario, args.repeat)
        runs[name] = (rn, rs)
        nfev = f"{rn.meta['stats']['function_evaluations']}/"
        nfev += f"{rs.meta['stats']['function_evaluations']}"
        print(f"{name:16s} {tn:9.3f} {ts:11.3f} {ts / tn:6.2f} {nfev:>16s}")
    rn, rs = runs["crosswind"]
    a, b = numeric(rn.on_grid()), numeric(rs.on_grid())
    print("\ncrosswind, newton against symbolic (output grid):")
    for k in ("b", "p"):
        diff = max(np.max(np.abs(a[f"{c}_{k}"] - b[f"{c}_{k}"])) for c in "xyz")
        print(f"  {k}'s CM position: {diff:.2e} m")
    peak = np.max(np.abs(b["tension"]))
    print(f"  tension: {np.max(np.abs(a['tension'] - b['tension'])) / peak:.2e} of the peak")
    print("crosswind case (symbolic):")
    print(f"  landing x_b = {b['x_b'][-1]:.3f} m, z_b = {b['z_b'][-1]:.3f} m (cross-range drift)")
    for k in ("p", "b"):
        print(f"  largest total angle of attack, {k}: {np.degrees(np.max(b[f'alpha_{k}'])):.3f}°")
    print(f"  peak tension {peak:.2f} N")
    e = np.array([b["ex_b"][-1], b["ey_b"][-1], b["ez_b"][-1]])
    w = np.array([b["omega_x_b"][-1], b["omega_y_b"][-1], b["omega_z_b"][-1]])
    print(f"  spin of B at the ground {e @ w:.12f} rad/s")


if __name__ == "__main__":
    main()
