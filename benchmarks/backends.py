"""Side-by-side timing of the backends on the paper case's full descent (a script, not a test).

Each backend runs at its default settings (and the adaptive ones also at a common rtol), after
its one-off preparation (compilation, symbolic derivation), which is reported apart.  The
accuracy of every run is measured against a very tight lagrange reference, so that speed-ups
are compared at the same accuracy.  Timings are printed as ratios to lagrange in one run.

The spatial rows (MODEL.md §11, issue 27) follow, for the backends named that have the SPATIAL
capability: the paper's case run with ``model = "spatial"`` and the crosswind case
(models/zhu_liu_2009_crosswind.toml), each at default settings, as ratios to planar newton and
planar lagrange on the planar counterpart (the paper's case; for the crosswind case its file
folded into the plane: the spatial keys left out, so the same wind blows along the line of
fire and the projectile does not spin), and the other spatial backends as ratios to spatial
newton.  Their accuracy is |Δr_b| in three dimensions against spatial newton at rtol = 1e-12
(at 1e-13 its steps reach the rounding of the state and the run does not end in minutes).
Measured (2 shared cores, best of 3): exudyn-tree 5.0× spatial newton on the crosswind case
(0.91 s, |Δr_b| 2.0e-8 m) and 6.6× on the paper's case made spatial (2.3 s, 1.8e-8 m).

    python benchmarks/backends.py [--backends lagrange,symbolic,...] [--repeat 3] [--rtol 1e-10]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.compare import compare
from crosscheck.scenario import load_scenario

MODELS = Path(__file__).resolve().parents[1] / "models"
PAPER = MODELS / "zhu_liu_2009.toml"
CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
#: the paper's case in three dimensions: the crosswind case's axial inertias
SPATIAL_PAPER = (
    ("simulation.model", "spatial"),
    ("projectile.axial_inertia", 0.0324),
    ("parachute.axial_inertia", 0.002),
)
#: the issue's targets for the spatial engines' wall time, as a ratio to spatial newton
SPATIAL_TARGET = {"exudyn": 10.0}
#: the spatial keys of MODEL.md §11.4, left out of the crosswind case's planar counterpart
SPATIAL_KEYS = {
    "flight": ("azimuth_deg",),
    "deployment": ("z", "vz", "azimuth_deg", "omega_p", "omega_b"),
    "projectile": ("axial_inertia", "spin_rate"),
    "parachute": ("axial_inertia",),
    "simulation": ("model",),
    "wind": ("direction_deg",),
    "wind.gust": ("amplitude_z",),
}


def timed(backend, scenario, repeat, **settings):
    best, tr = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        tr = backend.run(scenario, **settings)
        best = min(best, tr.meta["wall_time"])
        _ = time.perf_counter() - t0
    return best, tr


def planar_counterpart(path: Path):
    """The scenario of ``path`` with its spatial keys left out (a planar scenario)."""
    text = path.read_text()
    lines = []
    section = None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            section = stripped.strip("[]")
        key = stripped.split("=")[0].strip() if "=" in stripped else None
        if key and key in SPATIAL_KEYS.get(section, ()):
            continue
        lines.append(line)
    if "model" in tomllib.loads("\n".join(lines)).get("simulation", {}):
        raise ValueError(f"{path}: its spatial keys were not all left out")
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as out:
        out.write("\n".join(lines) + "\n")
    return load_scenario(out.name)


def spatial_rows(names: list[str], repeat: int) -> None:
    """The spatial section: time ratios of the spatial backends to planar newton and lagrange."""
    spatial = [n for n in names if Capability.SPATIAL in REGISTRY[n].capabilities]
    if "newton" not in spatial:
        return
    cases = (
        ("paper", load_scenario(PAPER, SPATIAL_PAPER), load_scenario(PAPER)),
        ("crosswind", load_scenario(CROSSWIND), planar_counterpart(CROSSWIND)),
    )
    print(
        "\nspatial (MODEL.md §11), default settings, best of "
        f"{repeat}; planar: the case's planar counterpart"
    )
    print(
        f"{'case':<10} {'backend':<12} {'wall s':>9} {'÷ newton 2-D':>13} {'÷ lagrange 2-D':>15} "
        f"{'÷ newton 3-D':>13} {'prepare s':>10} {'pos err m':>10} {'target':>7}"
    )
    for label, scenario, planar in cases:
        walls = {}
        for name in ("newton", "lagrange"):
            walls[name], _ = timed(get_backend(name), planar, repeat)
        ref = get_backend("newton").run(scenario, rtol=1e-12, atol=1e-12).on_grid()
        newton3 = None
        for name in ["newton", *(n for n in spatial if n != "newton")]:
            try:
                wall, tr = timed(get_backend(name), scenario, 1)
                if wall < 1.0:
                    wall, tr = timed(get_backend(name), scenario, repeat)
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, it does not stop
                print(f"{label:<10} {name:<12} {str(exc)[:70]}")
                continue
            newton3 = wall if name == "newton" else newton3
            grid = tr.on_grid()
            n = min(len(grid.t), len(ref.t)) - 1
            d = np.stack([grid[c][:n] - ref[c][:n] for c in ("x_b", "y_b", "z_b")], axis=1)
            pos = float(np.max(np.linalg.norm(d, axis=1)))
            target = f"≤ {SPATIAL_TARGET[name]:g}×" if name in SPATIAL_TARGET else ""
            print(
                f"{label:<10} {name:<12} {wall:9.4f} {wall / walls['newton']:13.2f} "
                f"{wall / walls['lagrange']:15.2f} {wall / newton3:13.2f} "
                f"{tr.meta['prepare_time']:10.2f} {pos:10.2e} {target:>7}"
            )
        print(
            f"{label:<10} {'(planar)':<12} newton {walls['newton']:.4f} s, "
            f"lagrange {walls['lagrange']:.4f} s"
        )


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
    ap.add_argument("--spatial-only", action="store_true", help="only the spatial rows")
    args = ap.parse_args()
    if args.spatial_only:
        spatial_rows(args.backends.split(","), args.repeat)
        return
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
    spatial_rows(args.backends.split(","), args.repeat)


if __name__ == "__main__":
    main()
