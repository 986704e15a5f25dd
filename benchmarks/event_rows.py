"""What the table's event rows and resolved opening cost each backend (a script, not a test).

Issue 30 item 1: every run's table holds a row at each event and, over the opening window,
rows at the resolved step.  The adaptive backends run their solver again for them; the
fixed-step engines keep states while they run (``stepping.Checkpoints``) and step on from
them afterwards.  For each backend on the opening scenario this prints, best of ``--repeat``:

- ``descent``: the run's ``wall_time`` (the descent alone, with the states kept);
- ``keeping``: for a fixed-step engine, the share of that the keeping costs (the time spent
  in the keeping calls during the run: ``Checkpoints.wants``/``add`` and the engines' own
  keep helpers, outermost calls only; timing two whole descents against each other drowns
  a few per cent in the machine's load);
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
from crosscheck.scenario import load_scenario

OPENING = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009_opening.toml"
FIXED_STEP = ("exudyn", "exudyn-tree", "mujoco", "pymunk")


class KeepTimer:
    """Time spent in the keeping calls while installed (outermost calls only)."""

    def __init__(self):
        from crosscheck.backends.exudyn import driver as exudyn_driver
        from crosscheck.backends.mujoco import driver as mujoco_driver

        self.targets = [
            (S.Checkpoints, "wants"),
            (S.Checkpoints, "add"),
            (exudyn_driver.Driver, "_keep"),
            (mujoco_driver._Run, "keep"),
        ]
        self.total, self.depth, self.saved = 0.0, 0, []

    def _wrap(self, fn):
        def timed(*args, **kwargs):
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.depth -= 1
                if self.depth == 0:
                    self.total += time.perf_counter() - t0

        return timed

    def __enter__(self):
        self.total = 0.0
        for cls, name in self.targets:
            fn = getattr(cls, name)
            self.saved.append((cls, name, fn))
            setattr(cls, name, self._wrap(fn))
        return self

    def __exit__(self, *exc):
        for cls, name, fn in self.saved:
            setattr(cls, name, fn)
        self.saved.clear()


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
            runs, shares = [], []
            for _ in range(args.repeat):
                with KeepTimer() as timer:
                    runs.append(backend.run(scenario))
                shares.append(timer.total / runs[-1].meta["wall_time"])
        except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
            print(f"{name:<12} {exc}")
            continue
        wall = min(r.meta["wall_time"] for r in runs)
        rows = min(r.meta["output"].get("rows_time", 0.0) for r in runs)
        keeping = f"{min(shares):.1%}" if name in FIXED_STEP else ""
        tr = runs[-1]
        snatch = tr.meta["events"].get("snatch_load", {}).get("tension", np.nan)
        peak = float(np.max(tr["tension"])) if "tension" in tr.data else np.nan
        print(
            f"{name:<12} {wall:9.3f} {keeping:>8} {rows:7.3f} {rows / wall:8.2f} "
            f"{peak:12.1f} {snatch:10.1f} {len(tr):6d}"
        )


if __name__ == "__main__":
    main()
