"""Convergence and cost of the two Exudyn paths against ``lagrange`` (a script, not a test).

1. Error against a very tight lagrange reference (DOP853, rtol = atol = 1e-13) on the paper
   case's full descent, at several step sizes of each path: ``exudyn`` (generalized-α, riser
   as a distance constraint) and ``exudyn-tree`` (kinematic tree, RK44), with the observed
   order of accuracy between neighbouring step sizes.
2. Wall time of the default settings (and two variants), side by side with lagrange's default
   in the same run: the runs are interleaved and the best of ``--repeat`` is kept (the machine
   is shared), CPU time of the whole ``run`` alongside.  Issue 3 asks for at most 10× lagrange.

    python benchmarks/convergence_exudyn.py [--repeat 5] [--skip-convergence]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from crosscheck.backends import BackendError, get_backend
from crosscheck.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009.toml"
STUDY = {  # path -> (backend, settings, step sizes in s); output_step / k, so samples are steps
    "exudyn (generalized-α)": ("exudyn", {}, [1e-2 / 3, 2.5e-3, 1e-3, 5e-4, 2.5e-4]),
    "exudyn-tree (RK44)": (
        "exudyn-tree",
        {"integrator": "RK44"},
        [1e-2 / 3, 2.5e-3, 1e-3, 5e-4, 2.5e-4],
    ),
}
TIMED = [
    ("lagrange", "default", {}),
    ("exudyn", "default (distance)", {}),
    ("exudyn", "riser=revolute", {"riser": "revolute"}),
    ("exudyn-tree", "default (RK44)", {}),
    ("exudyn-tree", "DOPRI5, rtol 1e-6, step ≤ 10 ms", {"integrator": "DOPRI5", "step_size": 1e-2}),
]


def errors(tr, ref) -> tuple[float, float, float]:
    """(max |r_b − r_b,ref| m, max |T − T_ref| / max T_ref, |t_stop − t_stop,ref| s)."""
    n = min(len(tr.data), len(ref.data))
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    peak = float(np.max(ref["tension"]))
    tension = np.abs(tr["tension"][:n] - ref["tension"][:n]) / peak
    return float(pos.max()), float(tension.max()), abs(tr.t[-1] - ref.t[-1])


def order(e0: float, e1: float, h0: float, h1: float) -> str:
    if not (e0 > 0 and e1 > 0):
        return "—"
    return f"{math.log(e0 / e1) / math.log(h0 / h1):.2f}"


def convergence(scenario, ref) -> None:
    print("\n## Convergence against lagrange (paper case, full descent)\n")
    print(
        "| path | step (ms) | position error (m) | order | tension error / peak | order "
        "| stop time error (s) | wall (s) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for label, (name, settings, steps) in STUDY.items():
        backend = get_backend(name)
        prev = None
        for h in steps:
            try:
                tr = backend.run(scenario, step_size=h, **settings)
            except BackendError as exc:
                print(f"| {label} | {h * 1e3:.3g} | failed: {exc} | | | | | |")
                prev = None
                continue
            e = errors(tr, ref)
            po = order(prev[1][0], e[0], prev[0], h) if prev else ""
            to = order(prev[1][1], e[1], prev[0], h) if prev else ""
            print(
                f"| {label} | {h * 1e3:.3g} | {e[0]:.2e} | {po} | {e[1]:.2e} | {to} | "
                f"{e[2]:.1e} | {tr.meta['wall_time']:.2f} |",
                flush=True,
            )
            prev = (h, e)


def timing(scenario, ref, repeat: int) -> None:
    backends = {(name, label): (get_backend(name), settings) for name, label, settings in TIMED}
    best = {key: (math.inf, math.inf) for key in backends}
    last = {}
    for backend, settings in backends.values():  # warm-up: compilation, imports
        backend.run(scenario, **settings)
    for _ in range(repeat):
        for key, (backend, settings) in backends.items():
            cpu = time.process_time()
            tr = backend.run(scenario, **settings)
            cpu = time.process_time() - cpu
            wall = tr.meta["wall_time"]
            best[key] = (min(best[key][0], wall), min(best[key][1], cpu))
            last[key] = tr
    wall_ref, cpu_ref = best[("lagrange", "default")]
    print(f"\n## Wall time, full paper descent, best of {repeat} interleaved runs\n")
    print(
        "| backend | settings | wall (s) | × lagrange | CPU (s) | × lagrange | position "
        "error (m) | tension error / peak | drift (m) | solver steps | Newton it./step |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for key, (wall, cpu) in best.items():
        tr = last[key]
        pos, ten, _ = errors(tr, ref)
        st = tr.meta["stats"]
        steps = st.get("solver_steps", st.get("steps", ""))
        newton = st.get("newton_iterations")
        per_step = f"{newton / steps:.2f}" if newton and steps else ""
        drift = tr.meta["invariants"].get("riser_drift_max_m")
        print(
            f"| {key[0]} | {key[1]} | {wall:.3f} | {wall / wall_ref:.1f} | {cpu:.3f} | "
            f"{cpu / cpu_ref:.1f} | {pos:.1e} | {ten:.1e} | "
            f"{'' if drift is None else f'{drift:.1e}'} | {steps} | {per_step} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-convergence", action="store_true")
    args = ap.parse_args()
    scenario = load_scenario(PAPER)
    ref = get_backend("lagrange").run(scenario, rtol=1e-13, atol=1e-13, max_step=0.01)
    print(
        f"reference: lagrange rtol = atol = 1e-13, {len(ref.data)} rows, stop at "
        f"t = {ref.t[-1]:.6f} s, peak tension {np.max(ref['tension']):.2f} N"
    )
    if not args.skip_convergence:
        convergence(scenario, ref)
    timing(scenario, ref, args.repeat)


if __name__ == "__main__":
    main()
