"""What the table's event rows and resolved opening cost each backend (a script, not a test).

Issue 30 item 1: every run's table holds a row at each event and, over the opening window,
rows at the resolved step.  The adaptive backends run their solver again for them; the
fixed-step engines keep states while they run (``stepping.Checkpoints``) and step on from
them afterwards.  For each backend on the opening scenario this prints, best of ``--repeat``:

- ``descent``: the run's ``wall_time`` (the descent alone, with the states kept);
- ``keeping``: for a fixed-step engine, the share of that the keeping costs (the descent
  timed again through ``_solve`` with only the deployment state kept);
- ``rows``: ``output.rows_time`` (the extra rows, outside ``wall_time``), as a ratio to the
  descent;
- the CSV's largest tension against the reported snatch load, and the table's length.

    python benchmarks/event_rows.py [--backends exudyn,mujoco] [--repeat 3] [--scenario F]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from crosscheck.backends import REGISTRY, get_backend
from crosscheck.backends import stepping as S
from crosscheck.physics.deployment import prepare
from crosscheck.scenario import load_scenario

OPENING = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009_opening.toml"
FIXED_STEP = ("exudyn", "exudyn-tree", "mujoco", "pymunk")


def descent_time(backend, scenario, keep: bool) -> float:
    """The descent alone (``_solve``, as ``Backend.run`` times it), with or without the
    states kept for the table's rows."""
    settings = backend.settings_for(scenario)
    start, p = prepare(scenario)
    backend.prepare(scenario, start, p, settings)
    wants = S.Checkpoints.wants
    if not keep:
        S.Checkpoints.wants = lambda self, t, force=False: not self.times
    try:
        t0 = time.perf_counter()
        backend._solve(scenario, start, p, settings)
        return time.perf_counter() - t0
    finally:
        S.Checkpoints.wants = wants


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", default=",".join(REGISTRY))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default=str(OPENING))
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    print(f"{scenario.meta.name}: best of {args.repeat}")
    header = (
        f"{'backend':<12} {'descent s':>9} {'keeping':>8} {'rows s':>7} {'rows/run':>8} "
        f"{'max T (CSV)':>12} {'snatch':>10} {'rows':>6}"
    )
    print(header)
    for name in args.backends.split(","):
        backend = get_backend(name)
        if not scenario.riser.elastic and name == "point-mass":
            continue
        try:
            runs = [backend.run(scenario) for _ in range(args.repeat)]
        except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
            print(f"{name:<12} {exc}")
            continue
        wall = min(r.meta["wall_time"] for r in runs)
        rows = min(r.meta["output"].get("rows_time", 0.0) for r in runs)
        keeping = ""
        if name in FIXED_STEP:
            pairs = [  # interleaved, so that a change of the machine's load hits both
                (descent_time(backend, scenario, True), descent_time(backend, scenario, False))
                for _ in range(args.repeat)
            ]
            with_keep, without = (min(x) for x in zip(*pairs, strict=True))
            keeping = f"{(with_keep - without) / with_keep:+.1%}"
        tr = runs[-1]
        snatch = tr.meta["events"].get("snatch_load", {}).get("tension", np.nan)
        peak = float(np.max(tr["tension"])) if "tension" in tr.data else np.nan
        print(
            f"{name:<12} {wall:9.3f} {keeping:>8} {rows:7.3f} {rows / wall:8.2f} "
            f"{peak:12.1f} {snatch:10.1f} {len(tr):6d}"
        )


if __name__ == "__main__":
    main()
