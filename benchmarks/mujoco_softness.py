"""What MuJoCo's soft constraint does to a riser load: tension error and length drift of the
``mujoco`` backend against ``solref``'s time constant and the timestep, on the paper's case
and, with ``--spatial``, on its crosswind twin in three dimensions (MODEL.md §11: the free
joints, the spatial tendon; issue 28).

Reference: ``lagrange`` (exact, minimal coordinates) at rtol = atol = 1e-12 in the plane,
``newton`` (Newton–Euler with unit quaternions, the spatial reference) at rtol = atol = 1e-12
in three dimensions, on the same sample times.  For each (timestep, solref time constant)
with time constant ≥ 2·timestep (MuJoCo's refsafe limit) the backend runs the case to
``stop_altitude`` (1300 m by default: the errors are made in the deployment transient, the
first 0.1 s; below it the load is quasi-steady and the soft constraint's force is exact) and
reports

- ``tension_error_rel_peak``: max |T − T_ref| over the samples / max T_ref;
- ``tension_error_first_rel``: the same at deployment alone (the constraint starts at rest
  and delivers d of the hard force: 1 − d for a constant impedance d);
- ``tension_error_late_rel``: the largest error after the first 0.1 s;
- ``drift_max_m``: max | |A − C| − lc | at the samples;
- ``position_error_m``: max |r_b − r_b,ref| (the 3-D distance in three dimensions);
- ``energy_residual``: the relative energy-balance residual; ``wall_time`` (s), ``steps``.

Plotting (for the report's convergence section): :func:`softness_study` returns one row per
run as a :class:`pandas.DataFrame`; plot ``tension_error_rel_peak`` and ``drift_max_m``
against ``solref_timeconst`` on log axes, one line per ``timestep``.

Run: ``PYTHONPATH=. python benchmarks/mujoco_softness.py`` (about 2 minutes on one core);
``--impedances`` adds solimp's d from 0.9 (MuJoCo's default) to 0.9999 at two time constants,
``--integrators`` MuJoCo's Euler and implicitfast at the default step and time constant;
``--spatial`` runs all of it on the crosswind case instead (about 3 minutes), ``--tumbling``
on the tumbling canopy in three dimensions (:data:`TUMBLING_3D`, to 300 m).

In three dimensions MuJoCo's constraint acceleration is J·q̈ without the velocity-product term
J̇·q̇ (the riser's relative centripetal acceleration |v_⊥|²/d and the bodies' ω × (ω × r)), so
under rotation the length error settles where k·r makes up for it and the tension lags it by
the reference's time constant; on the crosswind case (a spin about B's axis, which does not
move A, and slow transverse rates) this is below the impedance's 1 − d at deployment.  On the
tumbling canopy (``--tumbling``), whose tension is all centripetal, measured: the first
tension off by 65 % of the peak (the constraint starts at rest and sees no J̇q̇), 6 % after
0.1 s at the defaults (τ = 2 ms, h = 1 ms), 0.9 % at τ = 1 ms, h = 0.25 ms; the drift
2.6e-5 m at τ = 2 ms, as τ².
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "models" / "zhu_liu_2009.toml"
CROSSWIND = ROOT / "models" / "zhu_liu_2009_crosswind.toml"
TUMBLING = ROOT / "models" / "verification" / "tumbling_apparent_mass.toml"
#: the tumbling canopy in three dimensions (no air loads, the apparent mass on): transverse
#: rates on both bodies and a spin, where the riser's tension (1.3 N at most) is centripetal
#: and the velocity-product term J̇q̇ that MuJoCo's constraint leaves out is all of it
TUMBLING_3D = (
    "simulation.model=spatial",
    "projectile.axial_inertia=0.029",
    "parachute.axial_inertia=0.0015",
    "deployment.omega_p=[2.0, -1.0, 3.0]",
    "deployment.omega_b=[0.5, 1.0, -0.7]",
    "deployment.vz=10.0",
    "projectile.spin_rate=15.0",
)
TIMESTEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)  # s
TIMECONSTS = (5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2)  # s: solref[0]; 0.02 is MuJoCo's default
TRANSIENT = 0.1  # s after deployment: the deployment transient


def softness_study(
    scenario_path: str | Path = PAPER,
    timesteps: Sequence[float] = TIMESTEPS,
    timeconsts: Sequence[float] = TIMECONSTS,
    solimp: float = 0.9999,
    dampratio: float = 1.0,
    integrator: str = "RK4",
    stop_altitude: float = 1300.0,
    overrides: Sequence[str] = (),
) -> pd.DataFrame:
    """One row per (timestep, solref time constant) run of ``mujoco`` against ``lagrange``.

    ``scenario_path`` and ``overrides`` (``key=value`` as for ``--set``) give the scenario,
    stopped at ``stop_altitude`` (m); a spatial scenario is compared with ``newton``, a
    planar one with ``lagrange``; ``solimp`` is the constant impedance d, ``dampratio``
    solref's damping ratio, ``integrator`` MuJoCo's.  Pairs with a time constant below twice
    the timestep are left out (MuJoCo's refsafe would raise it).  Columns: ``timestep``,
    ``solref_timeconst`` (s), ``solimp``, ``integrator``, ``tension_error_rel_peak``,
    ``tension_error_first_rel``, ``tension_error_late_rel`` (of the reference's peak
    tension), ``drift_max_m``, ``position_error_m`` (m), ``energy_residual`` (relative),
    ``wall_time`` (s), ``steps``, ``error`` (the one-line failure, or "").
    """
    from crosscheck.backends import get_backend
    from crosscheck.errors import CrosscheckError
    from crosscheck.scenario import load_scenario

    scenario = load_scenario(
        scenario_path, [f"simulation.stop_altitude={stop_altitude!r}", *overrides]
    )
    spatial = scenario.simulation.spatial
    reference = "newton" if spatial else "lagrange"
    ref = get_backend(reference).run(scenario, rtol=1e-12, atol=1e-12).on_grid()
    peak = float(np.max(ref["tension"]))
    axes = ("x_b", "y_b", "z_b") if spatial else ("x_b", "y_b")
    backend = get_backend("mujoco")
    rows = []
    for h in timesteps:
        for tc in timeconsts:
            if tc < 2.0 * h * (1.0 - 1e-12):
                continue
            row = {
                "timestep": h,
                "solref_timeconst": tc,
                "solimp": solimp,
                "integrator": integrator,
            }
            settings = {
                "timestep": h,
                "solref_timeconst": tc,
                "solref_dampratio": dampratio,
                "solimp": solimp,
                "integrator": integrator,
                "max_drift": 1.0,
                "max_energy_residual": 1.0,
            }
            t0 = time.perf_counter()
            try:
                tr = backend.run(scenario, **settings)
            except CrosscheckError as exc:
                rows.append({**row, "error": str(exc), "wall_time": time.perf_counter() - t0})
                continue
            tr = tr.on_grid()
            n = min(len(tr), len(ref)) - 1
            err = np.abs(tr["tension"][:n] - ref["tension"][:n]) / peak
            late = tr.t[:n] - tr.t[0] > TRANSIENT
            pos = np.sqrt(sum((tr[c][:n] - ref[c][:n]) ** 2 for c in axes))
            rows.append(
                {
                    **row,
                    "tension_error_rel_peak": float(err.max()),
                    "tension_error_first_rel": float(err[0]),
                    "tension_error_late_rel": float(err[late].max()) if late.any() else np.nan,
                    "drift_max_m": float(np.max(np.abs(tr["riser_drift"]))),
                    "position_error_m": float(pos.max()),
                    "energy_residual": tr.meta["invariants"]["energy_residual_relative"],
                    "wall_time": tr.meta["wall_time"],
                    "steps": tr.meta["stats"]["steps"],
                    "error": "",
                }
            )
    return pd.DataFrame(rows)


def integrator_study(
    scenario_path: str | Path = PAPER, stop_altitude: float = 1300.0
) -> pd.DataFrame:
    """The default step and time constant with each of MuJoCo's integrators RK4, Euler and
    implicitfast (the loads at every stage of RK4, once per step for the others)."""
    frames = [
        softness_study(
            scenario_path, (1e-3,), (2e-3,), integrator=name, stop_altitude=stop_altitude
        )
        for name in ("RK4", "Euler", "implicitfast")
    ]
    return pd.concat(frames, ignore_index=True)


IMPEDANCES = (0.9, 0.99, 0.999, 0.9999)  # solimp's d; 0.9 is MuJoCo's default dmin


def impedance_study(
    scenario_path: str | Path = PAPER,
    impedances: Sequence[float] = IMPEDANCES,
    timeconsts: Sequence[float] = (2e-3, 2e-2),
    stop_altitude: float = 1300.0,
) -> pd.DataFrame:
    """The impedance d against the time constant at the default step (1 ms): the first
    tension is low by 1 − d, the drift grows as (1 − d)·τ²; τ = 0.02 s, d = 0.9 is MuJoCo's
    default."""
    frames = [
        softness_study(scenario_path, (1e-3,), timeconsts, solimp=d, stop_altitude=stop_altitude)
        for d in impedances
    ]
    return pd.concat(frames, ignore_index=True)


def markdown(table: pd.DataFrame) -> str:
    """The study as a Markdown table."""
    cols = [
        ("timestep", "step (s)", "{:g}"),
        ("solref_timeconst", "solref τ (s)", "{:g}"),
        ("solimp", "d", "{:g}"),
        ("integrator", "integrator", "{}"),
        ("tension_error_rel_peak", "T error / peak", "{:.2e}"),
        ("tension_error_first_rel", "at t_d", "{:.2e}"),
        ("tension_error_late_rel", "after 0.1 s", "{:.2e}"),
        ("drift_max_m", "drift (m)", "{:.2e}"),
        ("position_error_m", "position (m)", "{:.2e}"),
        ("energy_residual", "energy", "{:.1e}"),
        ("wall_time", "wall (s)", "{:.2f}"),
    ]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for _, r in table.iterrows():
        if r.get("error"):
            lines.append(f"| {r['timestep']:g} | {r['solref_timeconst']:g} | failed: {r['error']}")
            continue
        lines.append("| " + " | ".join(f.format(r[c]) for c, _, f in cols) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solimp", type=float, default=0.9999)
    parser.add_argument("--stop-altitude", type=float, default=1300.0)
    parser.add_argument("--integrators", action="store_true", help="also RK4/Euler/implicitfast")
    parser.add_argument("--impedances", action="store_true", help="also solimp's d: 0.9 to 0.9999")
    parser.add_argument(
        "--spatial", action="store_true", help="the crosswind case in 3-D (against newton)"
    )
    parser.add_argument(
        "--tumbling", action="store_true", help="the tumbling canopy in 3-D (its main table)"
    )
    parser.add_argument("--csv", type=Path, help="write the table as CSV too")
    args = parser.parse_args()
    path = CROSSWIND if args.spatial else PAPER
    if args.tumbling:
        table = softness_study(TUMBLING, stop_altitude=300.0, overrides=TUMBLING_3D)
    else:
        table = softness_study(path, solimp=args.solimp, stop_altitude=args.stop_altitude)
    if args.impedances:
        table = pd.concat([table, impedance_study(path, stop_altitude=args.stop_altitude)])
    if args.integrators:
        table = pd.concat([table, integrator_study(path, stop_altitude=args.stop_altitude)])
    print(markdown(table))
    if args.csv:
        table.to_csv(args.csv, index=False)


if __name__ == "__main__":
    main()
