"""Convergence, accuracy and cost of ``pymunk`` against ``lagrange`` (a script, not a test).

1. The paper's case, whole descent, fixed steps 4, 2, 1 and 0.5 ms.  It runs first with the
   apparent mass off (k11 = k22 = k66 = 0), then on.  Errors are against a tight lagrange
   reference (DOP853, rtol = atol = 1e-12) for the same physics, with the observed order
   between neighbouring steps:
   - B's position: max |r_b − r_b,ref| over the samples;
   - the riser tension: pymunk's step averages (``tension_step``) against lagrange at the
     step midpoints (``tension_step_t``), relative to lagrange's peak tension;
   - the stop time.
   A step beyond the stability limit ends in a BackendError, which is printed.
2. At the default step, against the targets of issue 4: position < 0.5 m, tension < 2 % of
   the peak at the step midpoints.  Also the apparent mass's effect (on − off) as pymunk and
   lagrange see it, and where in the step the step average of the tension sits best.
3. Wall time of pymunk's default against lagrange's default, on the same scenario in the same
   run: the runs are interleaved and the best of ``--repeat`` is kept (the machine is shared).

    python benchmarks/convergence_pymunk.py [--repeat 3] [--skip-convergence]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from crosscheck.backends import BackendError, get_backend
from crosscheck.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009.toml"
STEPS = (4e-3, 2e-3, 1e-3, 5e-4)  # s
COARSE = ["simulation.output_step=0.02"]  # a multiple of every step in STEPS
FINE = ["simulation.output_step=0.00025"]  # holds every sample and step midpoint of STEPS
NO_APPARENT_MASS = [
    "parachute.apparent_mass.k11=0",
    "parachute.apparent_mass.k22=0",
    "parachute.apparent_mass.k66=0",
]
TARGET_POSITION_M, TARGET_TENSION = 0.5, 0.02


def lagrange(overrides, **settings):
    settings = settings or {"rtol": 1e-12, "atol": 1e-12}
    return get_backend("lagrange").run(load_scenario(PAPER, overrides), **settings)


def pymunk(overrides, **settings):
    return get_backend("pymunk").run(load_scenario(PAPER, overrides), **settings)


def errors(tr, ref, shift: float = 0.0) -> dict[str, float]:
    """Errors of ``tr`` against ``ref`` (which holds every time of ``tr`` on its grid).

    ``shift`` moves the time the step averages are compared at from the step midpoint.
    """
    t = tr.t
    pos = np.hypot(
        tr["x_b"] - np.interp(t, ref.t, ref["x_b"]), tr["y_b"] - np.interp(t, ref.t, ref["y_b"])
    )
    peak = float(np.max(ref["tension"]))
    t_mid = tr["tension_step_t"] + shift
    mid = np.abs(tr["tension_step"] - np.interp(t_mid, ref.t, ref["tension"])) / peak
    col = np.abs(tr["tension"] - np.interp(t, ref.t, ref["tension"])) / peak
    return {
        "position": float(pos.max()),
        "tension_mid": float(mid.max()),
        "tension_col": float(col.max()),
        "stop": abs(t[-1] - ref.t[-1]),
        "wall": tr.meta["wall_time"],
    }


def order(e0: float, e1: float, h0: float, h1: float) -> str:
    if not (e0 > 0 and e1 > 0) or math.isnan(e0) or math.isnan(e1):
        return "—"
    return f"{math.log(e0 / e1) / math.log(h0 / h1):.2f}"


def convergence(label: str, extra: list[str]) -> None:
    ref = lagrange(FINE + extra)
    print(f"\n### apparent mass {label}: whole descent, against lagrange (rtol = atol = 1e-12)")
    print("| step (ms) | position (m) | order | tension / peak | order | stop (s) | wall (s) |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    prev = None
    for h in STEPS:
        try:
            e = errors(pymunk(COARSE + extra, step_size=h), ref)
        except BackendError as exc:
            print(f"| {h * 1e3:g} | diverged: {exc} | | | | | |")
            prev = None
            continue
        o_pos = order(prev[1]["position"], e["position"], prev[0], h) if prev else "—"
        o_ten = order(prev[1]["tension_mid"], e["tension_mid"], prev[0], h) if prev else "—"
        print(
            f"| {h * 1e3:g} | {e['position']:.4g} | {o_pos} | {e['tension_mid']:.3e} | "
            f"{o_ten} | {e['stop']:.2e} | {e['wall']:.2f} |"
        )
        prev = (h, e)


def default_step() -> None:
    h = get_backend("pymunk").Settings().step_size
    on, off = pymunk([]), pymunk(NO_APPARENT_MASS)
    ref_on = lagrange(["simulation.output_step=0.0005"])
    ref_off = lagrange(["simulation.output_step=0.0005"] + NO_APPARENT_MASS)
    e = errors(on, ref_on)
    print(f"\n### default step {h * 1e3:g} ms, whole descent, apparent mass on")
    print("| quantity | pymunk error | target | verdict |")
    print("|---|---:|---:|---|")
    print(
        f"| B's position (m) | {e['position']:.4g} | {TARGET_POSITION_M} | "
        f"{'pass' if e['position'] < TARGET_POSITION_M else 'FAIL'} |"
    )
    print(
        f"| tension at step midpoints / peak | {e['tension_mid']:.3e} | {TARGET_TENSION} | "
        f"{'pass' if e['tension_mid'] < TARGET_TENSION else 'FAIL'} |"
    )
    print(f"| `tension` column at the samples / peak | {e['tension_col']:.3e} | | |")
    print(f"| stop time (s) | {e['stop']:.2e} | | |")
    ev, ev_ref = on.meta["events"]["design_altitude"], ref_on.meta["events"]["design_altitude"]
    print(f"| t at 1000 m (s) | {abs(ev['t'] - ev_ref['t']):.2e} | | |")
    print(f"| v_b at 1000 m (m/s) | {abs(ev['v_b'] - ev_ref['v_b']):.2e} | | |")
    inv, stats = on.meta["invariants"], on.meta["stats"]
    print(f"| riser drift max (m) | {inv['riser_drift_max_m']:.2e} | | |")
    print(f"| \\| \\|T\\| − impulse/h \\| max (N) | {stats['impulse_check_max_N']:.2e} | | |")
    print(f"| energy residual, relative | {inv['energy_residual_relative']:.2e} | | |")

    print("\n### the apparent mass's effect (on − off), default step, whole descent")
    n = min(len(on), len(off)) - 1
    t = on.t[:n]
    print("| quantity | lagrange effect (max) | pymunk's effect − lagrange's (max) |")
    print("|---|---:|---:|")
    for column, unit in (("x_b", "m"), ("y_b", "m"), ("tension", "N")):
        effect = np.interp(t, ref_on.t, ref_on[column]) - np.interp(t, ref_off.t, ref_off[column])
        seen = on[column][:n] - off[column][:n]
        print(
            f"| {column} ({unit}) | {np.abs(effect).max():.4g} | "
            f"{np.abs(seen - effect).max():.3g} |"
        )

    print("\n### where in the step the step-average tension fits lagrange best (default step)")
    print("| compared at | tension error / peak |")
    print("|---|---:|")
    for name, shift in (("step start", -h / 2), ("step midpoint", 0.0), ("step end", h / 2)):
        print(f"| {name} | {errors(on, ref_on, shift)['tension_mid']:.3e} |")


def timing(repeat: int) -> None:
    scenario = load_scenario(PAPER)
    runs = {
        "lagrange (default)": ("lagrange", {}),
        "pymunk (default)": ("pymunk", {}),
        "pymunk, apparent_mass_passes=1": ("pymunk", {"apparent_mass_passes": 1}),
    }
    best = dict.fromkeys(runs, math.inf)
    for backend, settings in runs.values():  # warm-up: compilation, caches
        get_backend(backend).run(scenario, **settings)
    for _ in range(repeat):
        for name, (backend, settings) in runs.items():
            best[name] = min(
                best[name], get_backend(backend).run(scenario, **settings).meta["wall_time"]
            )
    base = best["lagrange (default)"]
    print(f"\n### wall time, whole descent, best of {repeat} (interleaved)")
    print("| run | wall (s) | ratio to lagrange |")
    print("|---|---:|---:|")
    for name, wall in best.items():
        print(f"| {name} | {wall:.3f} | {wall / base:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-convergence", action="store_true")
    args = ap.parse_args()
    if not args.skip_convergence:
        convergence("off", NO_APPARENT_MASS)
        convergence("on", [])
    default_step()
    timing(args.repeat)


if __name__ == "__main__":
    main()
