"""``mujoco``: the two bodies in MuJoCo, the riser as a tendon held by a soft equality.

MODEL.md §6.  The model (bodies on planar joints, the riser tendon, the loads through
``mjcb_passive`` at every RK4 stage, the apparent mass as armature plus a corrected remainder)
is described in :mod:`.model`, its spatial counterpart (MODEL.md §11: two free joints, the
same tendon, the spatial physics) in :mod:`.spatial_model`; the one step loop of both (samples
on step ends, breakpoints, the located riser switches, the exact stop, the loud failures) in
:mod:`.driver`.

What MuJoCo's soft constraint does to the riser.  The equality's force is not a Lagrange
multiplier: with impedance d (``solimp``) and the exact diagonal A of J M⁻¹ Jᵀ, it makes the
length error's acceleration r̈ = d·a_ref + (1 − d)·a_u, a_ref = −b ṙ − k r the reference
(b = 2/(d τ), k = 1/(d τ² ζ²) for a constant d; τ, ζ = ``solref``) and a_u the riser's
unconstrained relative acceleration (≈ 1.4·10⁴ m/s² when the canopy opens at 309 m/s).  So

- at deployment the constraint is at rest (r = ṙ = 0, a_ref = 0) and the first tension is
  d times the hard one: the peak is low by 1 − d (MuJoCo's largest d, 0.9999, gives 1e-4);
- under a quasi-steady load r settles at (1 − d)·a_u·τ²·ζ² (5.5 µm at the defaults), where
  the force is exact again; the tension's error after the transient, the position's and the
  energy balance's all scale as (1 − d)·τ²; the timestep hardly matters with RK4;
- under rotation the reference lacks the length's velocity-product term J̇·q̇ (MuJoCo's
  constraint acceleration is J·q̈), which the length error then makes up for, as k·r: small
  on the paper's and the crosswind cases, all of the tension on a tumbling canopy
  (:mod:`.spatial_model`, ``benchmarks/mujoco_softness.py --tumbling``).

The defaults are the stiffest MuJoCo allows at a 1 ms step: τ = 2 ms, the least ``solref``
that ``refsafe`` accepts at that step (2·timestep), critically damped (ζ = 1), d = 0.9999.
MuJoCo's own defaults (τ = 0.02 s, d from 0.9) stretch the paper's riser by half a metre and
lose 10 % of the peak.  ``benchmarks/mujoco_softness.py`` measures all of this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass
from ...physics.geometry import minimal_from_maximal
from ...physics.loads import parachute_dynamics, projectile_loads
from ...physics.riser import axial_frequency
from ...tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT, QUATERNION_DRIFT_LIMIT
from ..base import Backend, BackendSettings, Capability, RawSolution
from ..stepping import RK4, SYMPLECTIC_EULER, require_stable_step, stable_step
from .driver import descend
from .model import W_COLUMNS, MujocoModel, import_mujoco, stage_forces
from .spatial_model import (
    SpatialMujocoModel,
    check_samples,
    spatial_channels,
    spatial_precompile,
)

INTEGRATORS = ("RK4", "Euler", "implicitfast")
MIN_IMPEDANCE, MAX_IMPEDANCE = 1e-4, 0.9999  # MuJoCo clamps solimp to this range


@dataclass(frozen=True)
class MujocoSettings(BackendSettings):
    """Numerical settings of ``mujoco`` (MuJoCo's own integrator at a fixed step).

    ``timestep`` is the largest step (s): the step used is output_step / k with k the
    smallest whole number that does not exceed it (every sample a step end), and for an
    elastic riser also not above ``max_riser_phase_step`` / ω, ω = √(k/μ) the riser's axial
    frequency, nor above ``stability_fraction`` of the integrator's stable step for the
    riser's axial mode from both its rates, √(k/μ) and the damper's c/μ
    (:func:`crosscheck.backends.stepping.stable_step`; RK4's region, or semi-implicit Euler's
    for the first-order integrators).  A riser whose stable step is below 1 µs is refused up
    front in one line.  ``solref_timeconst`` (s) and ``solref_dampratio`` are the rigid riser's
    ``solref``; it must be at least twice the timestep (MuJoCo's refsafe would otherwise
    raise it silently).  ``solimp`` is the impedance d of ``solimp = (d, d, 0.001, 0.5, 2)``.
    ``exact_diagonal`` sets MuJoCo's ``diagexact`` flag (the impedance from the exact
    diagonal of J M⁻¹ Jᵀ at the current state).  ``integrator`` is MuJoCo's: "RK4" (the
    default: the loads are evaluated at each of its four stages), or "Euler" or "implicitfast"
    (first order; for comparison only).  ``max_quaternion_drift`` limits | |q| − 1 | of the
    spatial model's free joints (MODEL.md §11.1; MuJoCo normalises them at every step).
    """

    integrator: str = "RK4"
    timestep: float = 1.0e-3
    solref_timeconst: float = 2.0e-3
    solref_dampratio: float = 1.0
    solimp: float = 0.9999
    exact_diagonal: bool = True
    max_riser_phase_step: float = 0.2  # rad: h·ω of the elastic riser's axial mode
    stability_fraction: float = 0.5  # of the integrator's stable step for the axial mode
    max_drift: float = DRIFT_LIMIT["mujoco"]
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["mujoco"]
    max_quaternion_drift: float = QUATERNION_DRIFT_LIMIT["mujoco"]
    step_field = "timestep"

    def validate(self):
        if self.integrator not in INTEGRATORS:
            return "integrator", f"must be one of {', '.join(INTEGRATORS)}"
        problem = self.check_positive(
            "timestep",
            "solref_dampratio",
            "max_riser_phase_step",
            "max_drift",
            "max_energy_residual",
            "max_quaternion_drift",
        )
        if problem:
            return problem
        if not self.solref_timeconst >= 2.0 * self.timestep * (1.0 - 1e-12):
            return "solref_timeconst", "must be at least 2·timestep (MuJoCo's refsafe limit)"
        if not 0.0 < self.stability_fraction < 1.0:
            return "stability_fraction", "must lie in (0, 1)"
        if not MIN_IMPEDANCE <= self.solimp <= MAX_IMPEDANCE:
            return "solimp", f"must lie in [{MIN_IMPEDANCE:g}, {MAX_IMPEDANCE:g}] (MuJoCo's range)"
        return None


def largest_step(p: np.ndarray, settings: MujocoSettings, name: str = "mujoco") -> float:
    """The largest step allowed, s: ``timestep``, and for the elastic riser also
    ``max_riser_phase_step``/ω with ω = √(k/μ), μ = mp mb/(mp + mb), and the integrator's
    stable step (:func:`~crosscheck.backends.stepping.stable_step`; refused below 1 µs)."""
    step = settings.timestep
    if p[P.ELASTIC] != 0.0:
        step = min(step, settings.max_riser_phase_step / axial_frequency(p))
        method = RK4 if settings.integrator == "RK4" else SYMPLECTIC_EULER
        stable = stable_step(p, method, settings.stability_fraction)
        require_stable_step(name, p, stable, method)
        step = min(step, stable)
    return step


class MujocoBackend(Backend):
    name = "mujoco"
    description = (
        "MuJoCo bodies on planar joints (free joints in 3-D), the riser a tendon held by a "
        "soft equality (or the elastic law); apparent mass as armature plus a corrected "
        "remainder"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_APPROXIMATE
        | Capability.CONSTRAINT_DRIFT
        | Capability.INFLATION
        | Capability.ELASTIC_RISER
        | Capability.WIND
        | Capability.SPATIAL
    )
    integrator = (
        "MuJoCo RK4 (fixed step; loads in mjcb_passive at every stage; soft riser constraint "
        "solved by Newton)"
    )
    Settings = MujocoSettings
    engine_modules = ("mujoco",)

    def engine_version(self) -> str:
        return f"mujoco {import_mujoco().__version__}"

    def prepare(self, scenario, start, p, settings) -> None:
        """Import MuJoCo and load the compiled shared loads (outside the run's wall time)."""
        import_mujoco()
        if scenario.simulation.spatial:
            spatial_precompile(start, p)
            return
        parachute_dynamics(start.time, start.y_b, 1.0, -1.0, 0.5, 0.1, p)
        projectile_loads(start.time, start.y_b, 1.0, -1.0, 0.5, p)
        current_apparent_mass(start.time, start.y_b, p)
        z6, one = np.zeros(6), np.ones(1)
        w = np.zeros(W_COLUMNS + 6)
        w[W_COLUMNS:] = np.arange(6)
        stage_forces(1, start.time, z6 + 1.0, z6 + 1.0, z6.copy(), z6.copy(), one, one, z6, p, w)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        mujoco = import_mujoco()
        step = largest_step(p, settings, self.name)
        spatial = scenario.simulation.spatial
        model = (SpatialMujocoModel if spatial else MujocoModel)(
            mujoco, start, p.copy(), settings, step
        )
        run = descend(self.name, model, start, p, scenario.simulation, step, settings.max_drift)
        stats = dict(run.stats)
        stats["engine_step"] = float(step)
        events = dict(run.events)
        if p[P.ELASTIC] != 0.0:
            events["riser_switches"] = run.switches[:1000]
        if spatial:
            return self._spatial_raw(run, p, settings, stats, events)

        def channels_of(rows: np.ndarray) -> dict[str, np.ndarray]:
            s = rows[:, 1:13]
            q, dq, length, rate = minimal_from_maximal(
                s[:, 0:2], s[:, 2], s[:, 3:5], s[:, 5], s[:, 6:8], s[:, 8], s[:, 9:11], s[:, 11], p
            )
            return {
                "t": rows[:, 0],
                "q": q,
                "dq": dq,
                "x_b": s[:, 3],
                "y_b": s[:, 4],
                "vx_b": s[:, 9],
                "vy_b": s[:, 10],
                "tension": rows[:, 13],
                "work": rows[:, 14],
                "riser_length": length,
                "riser_rate": rate,
            }

        return RawSolution(
            channels=channels_of(run.rows),
            reached_stop=run.reached_stop,
            stats=stats,
            events=events,
            fine=run.fine,
            rows_at=lambda t_end, step: channels_of(run.rows_at(t_end, step)),
        )

    def _spatial_raw(self, run, p, settings, stats, events) -> RawSolution:
        """The spatial raw channels (:mod:`.spatial_model`), the quaternions' and the
        backwards-flight checks at the samples."""
        channels = spatial_channels(run.rows, p)
        stats["quaternion_drift_max"] = check_samples(
            self.name, channels, run.rows, p, settings.max_quaternion_drift
        )
        return RawSolution(
            channels=channels,
            reached_stop=run.reached_stop,
            stats=stats,
            events=events,
            fine=run.fine,
            rows_at=lambda t_end, step: spatial_channels(run.rows_at(t_end, step), p),
        )
