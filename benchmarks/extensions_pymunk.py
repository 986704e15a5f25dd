"""``pymunk`` on MODEL.md §10 (inflation, elastic riser, wind): accuracy, cost, stiffness.

A script, not a test: it prints markdown tables.

1. The analytic verification cases (``models/verification/``), measured as
   ``tests/test_extensions.py`` measures them: the closed-form and quadrature openings, the
   undamped snatch, the Galilean wind.
2. The three §10 paper scenarios over the whole descent against a tight lagrange reference
   (DOP853, rtol = atol = 1e-12): B's position, the tension on the 100 Hz samples (of the
   peak), the riser length, the snatch and opening loads (located on each backend's fine
   series; of the peak), the energy residual; the targets of issues 11–13 are 0.5 m and 2 %.
3. The stiffness ladder on ``zhu_liu_2009_opening`` (damping ratio 0.1 kept): pymunk's
   steps, its errors against lagrange and both wall times.
4. Wall time as a ratio to lagrange's (both at their defaults) on the paper case, the
   inflation, opening and wind cases: the runs are interleaved and the best of ``--repeat``
   is kept (the machine is shared).

    python benchmarks/extensions_pymunk.py [--repeat 3] [--short] [--skip ...]

``--short`` stops every paper scenario at 1300 m (about 1.1 s of descent through the
opening) instead of the ground; the wind case's gust (at 66 s) then falls outside the run.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario
from crosscheck.verification import galilean_counterpart, opening, snatch

ROOT = Path(__file__).resolve().parents[1]
MODELS, CASES = ROOT / "models", ROOT / "models" / "verification"
PAPER_CASES = ("zhu_liu_2009_inflation", "zhu_liu_2009_opening", "zhu_liu_2009_wind")
STIFFNESSES = (1e4, 5e4, 1e5, 1e6)  # N/m; 5e4 is the scenario's own
ZETA = 0.1  # the opening scenario's damping ratio
SHORT = ["simulation.stop_altitude=1300"]


def lagrange(scenario):
    return get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12)


def pymunk(scenario, **settings):
    return get_backend("pymunk").run(scenario, **settings)


def verification() -> None:
    print("\n### analytic cases (models/verification), pymunk at its defaults")
    print("| case | check | error | steps | wall (s) |")
    print("|---|---|---:|---:|---:|")
    for case in ("inflation_closed_form", "inflation_quadrature"):
        s = load_scenario(CASES / f"{case}.toml")
        tr, an = pymunk(s), opening(s)
        speed = np.max(np.abs(tr["v_b"] / an.speed(tr.t) - 1))
        ref = an.tension(tr.t)
        tension = np.max(np.abs(tr["tension"] - ref)) / ref.max()
        steps, wall = tr.meta["stats"]["steps"], tr.meta["wall_time"]
        print(f"| {case} | speed (relative) | {speed:.2e} | {steps} | {wall:.2f} |")
        print(f"| {case} | tension (of the peak) | {tension:.2e} | | |")
        energy = tr.meta["invariants"]["energy_residual_relative"]
        print(f"| {case} | energy residual (relative) | {energy:.2e} | | |")
    s = load_scenario(CASES / "snatch.toml")
    tr, an = pymunk(s), snatch(s)
    curve = np.max(np.abs(tr["tension"] - an.tension(tr.t))) / an.peak
    peak = abs(tr.meta["events"]["snatch_load"]["tension"] / an.peak - 1)
    first = next(x for x in tr.meta["events"]["riser_switches"] if x["state"] == "slack")
    half = abs((first["t"] - tr.t[0]) / an.half_period - 1)
    slack = tr.t > tr.t[0] + an.half_period * (1 + 1e-6)
    d_ref = s.riser.length - an.dv * (tr.t[slack] - tr.t[0] - an.half_period)
    length = np.max(np.abs(tr["riser_length"][slack] - d_ref))
    exact = bool(np.all(tr["tension"][slack] == 0.0))
    steps, wall = tr.meta["stats"]["steps"], tr.meta["wall_time"]
    print(f"| snatch | tension curve (of Δv√(kμ)) | {curve:.2e} | {steps} | {wall:.2f} |")
    print(f"| snatch | snatch load (relative) | {peak:.2e} | | |")
    print(f"| snatch | slack onset (relative to π/ω) | {half:.2e} | | |")
    print(f"| snatch | riser length while slack (m) | {length:.2e} | | |")
    print(f"| snatch | T = 0 exactly while slack | {exact} | | |")
    s = load_scenario(CASES / "galilean_wind.toml")
    still, w0 = galilean_counterpart(s)
    windy, calm = pymunk(s), pymunk(still)
    n = min(len(windy), len(calm)) - 1
    t = windy.t[:n]
    dx = windy["x_b"][:n] - (calm["x_b"][:n] + w0 * (t - t[0]))
    dy = windy["y_b"][:n] - calm["y_b"][:n]
    ten = np.abs(windy["tension"][:n] - calm["tension"][:n]) / calm["tension"].max()
    steps, wall = windy.meta["stats"]["steps"], windy.meta["wall_time"]
    print(
        f"| galilean_wind | position (m) | {np.max(np.hypot(dx, dy)):.2e} | {steps} | {wall:.2f} |"
    )
    print(f"| galilean_wind | tension (of the peak) | {ten.max():.2e} | | |")


def agreement(tr, ref) -> dict[str, float]:
    """pymunk against lagrange: the metrics of tests/test_agreement.py."""
    n = min(len(tr), len(ref)) - 1
    out = {
        "position": float(
            np.max(np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n]))
        ),
        "tension": float(
            np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / np.max(ref["tension"])
        ),
        "riser_length": float(np.max(np.abs(tr["riser_length"][:n] - ref["riser_length"][:n]))),
        "energy": tr.meta["invariants"]["energy_residual_relative"],
    }
    peak = ref.meta["events"]["peak_tension"]["tension"]
    for event in ("snatch_load", "opening_load"):
        if event in ref.meta["events"]:
            a, b = tr.meta["events"][event], ref.meta["events"][event]
            out[event] = abs(a["tension"] - b["tension"]) / peak
            out[event + "_dt"] = abs(a["t"] - b["t"])
    return out


def _load(e: dict[str, float], event: str) -> str:
    if event not in e:
        return "—"
    return f"{e[event]:.2e} (Δt {e[event + '_dt']:.1e} s)"


def paper_cases(extra: list[str]) -> None:
    where = "to 1300 m" if extra else "whole descent"
    print(f"\n### the §10 paper scenarios, {where}, against lagrange (rtol = atol = 1e-12)")
    print(
        "| scenario | position (m) | tension / peak | riser length (m) | snatch load / peak "
        "| opening load / peak | energy residual | steps |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for case in PAPER_CASES:
        s = load_scenario(MODELS / f"{case}.toml", extra)
        tr = pymunk(s)
        e = agreement(tr, lagrange(s))
        length = f"{e['riser_length']:.2e}" if s.riser.elastic else "—"
        print(
            f"| {case} | {e['position']:.4f} | {e['tension']:.2e} | {length} | "
            f"{_load(e, 'snatch_load')} | {_load(e, 'opening_load')} | {e['energy']:.2e} | "
            f"{tr.meta['stats']['steps']} |"
        )


def stiffness(extra: list[str]) -> None:
    where = "to 1300 m" if extra else "whole descent"
    print(f"\n### stiffness on zhu_liu_2009_opening ({where}, damping ratio {ZETA})")
    print(
        "| k (N/m) | ω (rad/s) | pymunk steps | step in / after the opening (µs) | "
        "position (m) | tension / peak | snatch load / peak | opening load / peak | "
        "pymunk wall (s) | lagrange wall (s) | ratio |"
    )
    print("|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for k in STIFFNESSES:
        s = load_scenario(MODELS / "zhu_liu_2009_opening.toml", extra)
        mu = s.parachute.mass * s.projectile.mass / (s.parachute.mass + s.projectile.mass)
        c = 2.0 * ZETA * math.sqrt(k * mu)
        s = s.replace(**{"riser.stiffness": k, "riser.damping": c})
        ref, ref_default = lagrange(s), get_backend("lagrange").run(s)
        tr = pymunk(s)
        e = agreement(tr, ref)
        st = tr.meta["stats"]
        print(
            f"| {k:.0e} | {math.sqrt(k / mu):.0f} | {st['steps']} | "
            f"{st['opening_step'] * 1e6:.3g} / {st['step_size'] * 1e6:.3g} | "
            f"{e['position']:.4f} | {e['tension']:.2e} | {e['snatch_load']:.2e} | "
            f"{e['opening_load']:.2e} | {tr.meta['wall_time']:.2f} | "
            f"{ref_default.meta['wall_time']:.2f} | "
            f"{tr.meta['wall_time'] / ref_default.meta['wall_time']:.1f} |"
        )


def timing(repeat: int, extra: list[str]) -> None:
    cases = ("zhu_liu_2009", *PAPER_CASES)
    scenarios = {c: load_scenario(MODELS / f"{c}.toml", extra) for c in cases}
    best = {(c, b): math.inf for c in cases for b in ("lagrange", "pymunk")}
    for c, b in best:  # warm-up: compilation, caches
        get_backend(b).run(scenarios[c])
    for _ in range(repeat):
        for c, b in best:
            wall = get_backend(b).run(scenarios[c]).meta["wall_time"]
            best[c, b] = min(best[c, b], wall)
    where = "to 1300 m" if extra else "whole descent"
    print(f"\n### wall time at the defaults, {where}, best of {repeat} (interleaved)")
    print("| scenario | lagrange (s) | pymunk (s) | ratio pymunk / lagrange |")
    print("|---|---:|---:|---:|")
    for c in cases:
        lag, pym = best[c, "lagrange"], best[c, "pymunk"]
        print(f"| {c} | {lag:.3f} | {pym:.3f} | {pym / lag:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--short", action="store_true", help="stop the paper scenarios at 1300 m")
    ap.add_argument(
        "--skip",
        nargs="*",
        default=[],
        choices=("verification", "paper", "stiffness", "timing"),
    )
    args = ap.parse_args()
    extra = SHORT if args.short else []
    if "verification" not in args.skip:
        verification()
    if "paper" not in args.skip:
        paper_cases(extra)
    if "stiffness" not in args.skip:
        stiffness(extra)
    if "timing" not in args.skip:
        timing(args.repeat, extra)


if __name__ == "__main__":
    main()
