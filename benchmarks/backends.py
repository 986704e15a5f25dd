"""Side-by-side timing of the backends on the paper case's full descent (a script, not a test).

Each backend runs at its default settings (and the adaptive ones also at a common rtol), after
its one-off preparation (compilation, symbolic derivation), which is reported apart.  The
accuracy of every run is measured against a very tight lagrange reference, so that speed-ups
are compared at the same accuracy.  Timings are printed as ratios to lagrange in one run.

    python benchmarks/backends.py [--backends lagrange,symbolic,...] [--repeat 3] [--rtol 1e-10]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from crosscheck.backends import REGISTRY, get_backend
from crosscheck.compare import compare
from crosscheck.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009.toml"


def timed(backend, scenario, repeat, **settings):
    best, tr = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        tr = backend.run(scenario, **settings)
        best = min(best, tr.meta["wall_time"])
        _ = time.perf_counter() - t0
    return best, tr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", default=",".join(REGISTRY))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--rtol",
        type=float,
        default=1e-10,
        help="common tolerance for the adaptive backends (rtol = atol)",
    )
    ap.add_argument("--scenario", default=str(PAPER))
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    ref = get_backend("lagrange").run(scenario, rtol=1e-13, atol=1e-13)
    peak = float(np.max(ref["tension"]))
    rows = []
    for name in args.backends.split(","):
        backend = get_backend(name)
        variants = [("default", {})]
        if "rtol" in {f for f in backend.Settings.__dataclass_fields__}:
            variants.append((f"rtol={args.rtol:g}", {"rtol": args.rtol, "atol": args.rtol}))
        for label, settings in variants:
            try:
                wall, tr = timed(backend, scenario, 1, **settings)
                if wall < 1.0:  # repeat the fast ones: the best of several is steadier
                    wall, tr = timed(backend, scenario, args.repeat, **settings)
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, it does not stop
                rows.append((name, label, np.nan, np.nan, np.nan, np.nan, str(exc)[:60]))
                continue
            c = compare(tr, ref)
            pos = c.channels["position"].max_abs
            ten = c.channels["tension"].max_abs / peak if "tension" in c.channels else np.nan
            rows.append((name, label, wall, tr.meta["prepare_time"], pos, ten, ""))
    base = {lab: w for n, lab, w, *_ in rows if n == "lagrange"}
    print(
        f"{scenario.meta.name}, full descent ({ref.t[-1] - ref.t[0]:.2f} s of flight); "
        f"reference: lagrange rtol=1e-13; best of {args.repeat}"
    )
    print(
        f"{'backend':<12} {'settings':<14} {'wall s':>9} {'÷ lagrange':>11} {'prepare s':>10} "
        f"{'pos err m':>10} {'T err/peak':>11}"
    )
    for name, label, wall, prep, pos, ten, err in rows:
        ratio = wall / base.get(label, base["default"])
        print(
            f"{name:<12} {label:<14} {wall:9.4f} {ratio:11.1f} {prep:10.2f} {pos:10.2e} "
            f"{ten:11.2e} {err}"
        )
    if "symbolic" in args.backends.split(","):
        lab = f"rtol={args.rtol:g}"
        sym = next((w for n, lb, w, *_ in rows if n == "symbolic" and lb == lab), np.nan)
        print(f"\nlagrange speed-up over symbolic at rtol={args.rtol:g}: {sym / base[lab]:.0f}x")


if __name__ == "__main__":
    main()
