"""Every backend with an elastic riser on the opening scenario, at three stiffnesses, side by
side: wall time as a ratio to lagrange's, and the agreement with lagrange (a script, not a
test; issue 12).

The damping is rescaled with the stiffness so that the damping ratio stays that of the
scenario (ζ = c / (2√(kμ))).  Each backend runs at its defaults; the reference is lagrange
at rtol = atol = 1e-12 for the same stiffness.

    python benchmarks/stiffness.py [--stiffness 1e4,1e5,1e6] [--backends ...] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.scenario import load_scenario

OPENING = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009_opening.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stiffness", default="1e4,1e5,1e6")
    ap.add_argument(
        "--backends",
        default=",".join(
            n for n, c in REGISTRY.items() if Capability.ELASTIC_RISER in c.capabilities
        ),
    )
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    base = load_scenario(OPENING)
    r = base.riser
    mu = base.parachute.mass * base.projectile.mass / (base.parachute.mass + base.projectile.mass)
    zeta = r.damping / (2 * math.sqrt(r.stiffness * mu))
    print(f"{base.meta.name}, whole descent, damping ratio {zeta:.3f}; best of {args.repeat}")
    print(
        f"{'k N/m':>8} {'backend':<12} {'wall s':>8} {'÷ lagrange':>10} {'steps':>8} "
        f"{'pos err m':>10} {'T err/peak':>11}"
    )
    for k in (float(x) for x in args.stiffness.split(",")):
        s = base.replace(**{"riser.stiffness": k, "riser.damping": 2 * zeta * math.sqrt(k * mu)})
        ref = get_backend("lagrange").run(s, rtol=1e-12, atol=1e-12)
        peak = ref["tension"].max()
        walls = {}
        for name in args.backends.split(","):
            backend = get_backend(name)
            try:
                runs = [backend.run(s) for _ in range(args.repeat)]
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, it does not stop
                print(f"{k:8.0e} {name:<12} failed: {str(exc)[:70]}")
                continue
            tr = min(runs, key=lambda t: t.meta["wall_time"])
            walls[name] = tr.meta["wall_time"]
            n = min(len(tr), len(ref)) - 1
            pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n]).max()
            ten = np.abs(tr["tension"][:n] - ref["tension"][:n]).max() / peak
            steps = tr.meta["stats"].get("steps", tr.meta["stats"].get("solver_steps", 0))
            ratio = walls[name] / walls.get("lagrange", np.nan)
            print(
                f"{k:8.0e} {name:<12} {walls[name]:8.3f} {ratio:10.1f} {steps:8d} "
                f"{pos:10.2e} {ten:11.2e}"
            )


if __name__ == "__main__":
    main()
