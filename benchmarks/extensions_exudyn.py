"""Cost and accuracy of the two Exudyn paths on MODEL.md §10 against ``lagrange`` (a script).

1. Wall time as a ratio to lagrange's, side by side in one run, on the paper case and its §10
   variants (``_inflation``, ``_opening``, ``_wind``): the runs are interleaved and the best of
   ``--repeat`` is kept (the machine is shared), with CPU time alongside, and each run's error
   against a tight lagrange reference (DOP853, rtol = atol = 1e-12) over the whole descent and
   at the snatch and opening peaks (the fine series over the opening).
2. Stiff risers: the opening case at k = 1e4, 1e5, 1e6 N/m (the scenario's damping, 17 N s/m,
   held), cost and accuracy of each backend at its default settings, as ratios to lagrange's
   default run at the same k.

    python benchmarks/extensions_exudyn.py [--repeat 3] [--skip-stiffness] [--skip-timing]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from crosscheck.backends import BackendError, get_backend
from crosscheck.scenario import load_scenario

MODELS = Path(__file__).resolve().parents[1] / "models"
CASES = ["zhu_liu_2009", "zhu_liu_2009_inflation", "zhu_liu_2009_opening", "zhu_liu_2009_wind"]
BACKENDS = ["lagrange", "exudyn", "exudyn-tree"]
STIFFNESS = [1e4, 1e5, 1e6]  # N/m


def reference(scenario):
    return get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12)


def errors(tr, ref) -> dict[str, float]:
    """Position (m), tension (of the samples' peak), riser length (m), and the snatch and
    opening loads (of the peak load, from the fine series) against the reference."""
    n = min(len(tr.data), len(ref.data)) - 1
    out = {
        "position": float(
            np.max(np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n]))
        ),
        "tension": float(
            np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / np.max(ref["tension"])
        ),
        "riser_length": float(np.max(np.abs(tr["riser_length"][:n] - ref["riser_length"][:n]))),
    }
    peak = ref.meta["events"]["peak_tension"]["tension"]
    for event in ("snatch_load", "opening_load"):
        if event in ref.meta["events"]:
            a, b = tr.meta["events"][event], ref.meta["events"][event]
            out[event] = abs(a["tension"] - b["tension"]) / peak
    return out


def timed(backend, scenario) -> tuple[float, float, object]:
    cpu = time.process_time()
    tr = backend.run(scenario)
    return tr.meta["wall_time"], time.process_time() - cpu, tr


def best_of(scenarios: dict, repeat: int) -> dict:
    """{(case, backend): (best wall, best CPU, last trajectory)}, interleaved runs."""
    backends = {name: get_backend(name) for name in BACKENDS}
    best = {}
    for scenario in scenarios.values():  # warm-up: compilation, imports
        for backend in backends.values():
            backend.run(scenario)
    for _ in range(repeat):
        for case, scenario in scenarios.items():
            for name, backend in backends.items():
                wall, cpu, tr = timed(backend, scenario)
                w0, c0, _ = best.get((case, name), (math.inf, math.inf, None))
                best[(case, name)] = (min(w0, wall), min(c0, cpu), tr)
    return best


def fmt(x: float | None) -> str:
    return "" if x is None else f"{x:.1e}"


def timing(repeat: int) -> None:
    scenarios = {case: load_scenario(MODELS / f"{case}.toml") for case in CASES}
    refs = {case: reference(s) for case, s in scenarios.items()}
    best = best_of(scenarios, repeat)
    print(f"\n## Wall time against lagrange, full descents, best of {repeat} interleaved runs\n")
    print(
        "| scenario | backend | wall (s) | × lagrange | CPU (s) | × lagrange | position (m) | "
        "tension / peak | riser length (m) | snatch load | opening load | energy residual |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for case in CASES:
        wall_ref, cpu_ref, _ = best[(case, "lagrange")]
        for name in BACKENDS:
            wall, cpu, tr = best[(case, name)]
            e = errors(tr, refs[case])
            print(
                f"| {case} | {name} | {wall:.3f} | {wall / wall_ref:.1f} | {cpu:.3f} | "
                f"{cpu / cpu_ref:.1f} | {fmt(e['position'])} | {fmt(e['tension'])} | "
                f"{fmt(e['riser_length'])} | {fmt(e.get('snatch_load'))} | "
                f"{fmt(e.get('opening_load'))} | "
                f"{tr.meta['invariants']['energy_residual_relative']:.1e} |",
                flush=True,
            )


def stiffness(repeat: int) -> None:
    base = load_scenario(MODELS / "zhu_liu_2009_opening.toml")
    scenarios = {k: base.replace(**{"riser.stiffness": k}) for k in STIFFNESS}
    refs = {k: reference(s) for k, s in scenarios.items()}
    try:
        best = best_of(scenarios, repeat)
    except BackendError as exc:
        print(f"failed: {exc}")
        return
    print(
        f"\n## Stiff risers: zhu_liu_2009_opening at k = {', '.join(f'{k:g}' for k in STIFFNESS)}"
        f" N/m (c = 17 N s/m), best of {repeat}\n"
    )
    print(
        "| k (N/m) | axial mode (Hz) | backend | wall (s) | × lagrange | solver steps | "
        "riser switches | position (m) | tension / peak | snatch load | opening load |"
    )
    print("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    mu = base.parachute.mass * base.projectile.mass / (base.parachute.mass + base.projectile.mass)
    for k in STIFFNESS:
        wall_ref, _, _ = best[(k, "lagrange")]
        for name in BACKENDS:
            wall, _, tr = best[(k, name)]
            e = errors(tr, refs[k])
            stats = tr.meta["stats"]
            steps = stats.get("solver_steps", stats.get("steps", ""))
            switches = len(tr.meta["events"].get("riser_switches") or [])
            print(
                f"| {k:g} | {math.sqrt(k / mu) / (2 * math.pi):.0f} | {name} | {wall:.3f} | "
                f"{wall / wall_ref:.1f} | {steps} | {switches} | {fmt(e['position'])} | "
                f"{fmt(e['tension'])} | {fmt(e.get('snatch_load'))} | "
                f"{fmt(e.get('opening_load'))} |",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-timing", action="store_true")
    ap.add_argument("--skip-stiffness", action="store_true")
    args = ap.parse_args()
    if not args.skip_timing:
        timing(args.repeat)
    if not args.skip_stiffness:
        stiffness(args.repeat)


if __name__ == "__main__":
    main()
