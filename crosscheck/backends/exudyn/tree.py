"""``exudyn-tree``: the chain in minimal coordinates as an Exudyn ``ObjectKinematicTree``.

MODEL.md §6, §10: a second, independent route through the same engine.  The joints, each
link's frame at its joint: PrismaticX, PrismaticY (P's CM), RevoluteZ (P: mass mp, inertia
Jp), RevoluteZ at C, lp along P's axis (the riser: massless), then for the elastic riser
(MODEL.md §10.2) a PrismaticX along the riser (massless: the riser's length d), and RevoluteZ
at A, lc (or d) along the riser (B: mass mb, inertia Jb, CM lb along its axis).  The tree
builds its own mass matrix and inertial forces (composite rigid body) and applies the weight
of the links (``gravity``).  The tree's coordinates are the joint values

    q = (xp, yp, ϑp, ϑc − ϑp, ϑb − ϑc)   or   q = (xp, yp, ϑp, ϑc − ϑp, d, ϑb − ϑc),

ϑ = −φ (counter-clockwise, MODEL.md's φ clockwise).

An ``ObjectGenericODE2`` on the tree's node adds what a tree cannot hold, through the shared
physics: the current apparent mass M_a(ϑp) on (xp, yp) and a66 on ϑp (mass-matrix user
function, at time t: the inflating canopy's), and the loads without weight with the
apparent-mass Kirchhoff terms (the inflation's ∂M_a/∂t, the wind's), mapped to the joint
coordinates by virtual work, and the elastic riser's force −T on d from its law (force user
function).  No constraints, so Exudyn's explicit solvers apply: RK44 (default), RK67, or
DOPRI5 with step-size control (its samples are interpolated within a step).  The stepping,
the samples, the located riser switches and the exact stop are in :mod:`.driver`.

A spatial scenario (``simulation.model = "spatial"``, MODEL.md §11) goes to
:mod:`.tree_spatial`: the same tree in three dimensions, each ball joint as three revolute
joints (z–y–x, singular at a middle angle of ±90°, which the run refuses to come within 10°
of), with the same settings and driver.

Riser tension as in MODEL.md §4: T = −(mb a_b − F_b)·e(φc), with a_b from q̈ = M⁻¹ f of
the sample's own state (Exudyn's mass matrix and right-hand side); the component along
n(φc), which vanishes for a massless link, is reported as ``transverse_force``.  The elastic
riser's tension is its law at the sample's (d, ḋ), and ``transverse_force`` the residual of
B's Newton equation against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...physics import params as P
from ...tolerances import ENERGY_RESIDUAL_LIMIT
from ..base import Backend, BackendSettings, Capability, RawSolution
from ..stepping import RK4, RK67
from .driver import (
    Driver,
    Limits,
    energy_ceiling,
    engine_version,
    explicit_resolution,
    import_exudyn,
    simulation_settings,
)
from .kernels import (
    tree_apparent_mass,
    tree_forces_of,
    tree_forces_of6,
    tree_probe,
    tree_riser_force,
)
from .tree_spatial import prepare_spatial, solve_spatial

INTEGRATORS = ("RK44", "RK67", "DOPRI5")
# the fixed-step methods' stability regions (measured on Exudyn's solvers: RK44 at its
# theoretical 2√2 on the imaginary axis; RK67 is weakly unstable there, an undamped
# oscillator grows by half in 200 steps at |λ|h = 1.2)
STABILITY = {"RK44": RK4, "RK67": RK67}


def to_model_coordinates(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) of MODEL.md, (n, 5) or (n, 6) with d last, from joint coordinates and rates."""
    out = []
    n = q.shape[1]
    ib = n - 1
    for x in (q, v):
        y = np.empty_like(x)
        y[:, :2] = x[:, :2]
        y[:, 2] = -x[:, 2]
        y[:, 3] = -(x[:, 2] + x[:, 3])
        y[:, 4] = -(x[:, 2] + x[:, 3] + x[:, ib])
        if n == 6:
            y[:, 5] = x[:, 4]
        out.append(y)
    return out[0], out[1]


def joint_state(start, elastic: bool) -> tuple[list[float], list[float]]:
    """The deployment state as joint coordinates and rates."""
    q, dq = start.q, start.dq
    q0 = [q[0], q[1], -q[2], q[2] - q[3], q[3] - q[4]]
    v0 = [dq[0], dq[1], -dq[2], dq[2] - dq[3], dq[3] - dq[4]]
    if elastic:
        q0.insert(4, start.d)
        v0.insert(4, start.d_dot)
    return q0, v0


@dataclass(frozen=True)
class ExudynTreeSettings(BackendSettings):
    """Numerical settings of ``exudyn-tree`` (Exudyn's explicit Runge–Kutta solvers).

    RK44 and RK67 run at fixed steps of output_step / k ≤ ``step_size``; DOPRI5 controls its
    step with ``rtol``/``atol`` up to ``step_size``.  The explicit stability limit of the
    deployment shock lies between 3.3 and 5 ms for RK44 (2.5 to 3.3 ms for RK67): the default
    2.5 ms keeps a margin of 1.3 to 2 from it, and a run beyond it fails loudly (energy
    balance, runaway energy); B's position is then within 1e-7 m of lagrange.

    MODEL.md §10 (fixed steps): ``opening_step`` bounds the step over the opening window (the
    fine series' times are step ends there as well); with an elastic riser the step is at most
    2π/(ω·``riser_steps_per_period``) (ω = √(k/μ), the axial mode) until ``riser_decay``
    time constants 2μ/c of its damping after the opening window (for the whole descent
    without damping), and everywhere at most ``stability_fraction`` of the method's stable
    step for the riser's axial mode, from both its rates, √(k/μ) and the damper's c/μ
    (:func:`crosscheck.backends.stepping.stable_step`: |λ|h = 2.83 for RK44 undamped, 2.79
    for a heavy damper): the cost grows as √k, or as c, and the run stays stable.  A riser
    whose stable step is below 1 µs is refused up front (one line naming its stiffness and
    damping).
    """

    integrator: str = "RK44"
    step_size: float = 2.5e-3  # s
    rtol: float = 1e-6  # DOPRI5 only
    atol: float = 1e-6  # DOPRI5 only
    opening_step: float = 5e-5  # s, the largest step over the opening window
    riser_steps_per_period: float = 20.0  # steps per axial period while the transient lasts
    riser_decay: float = 9.0  # time constants of the riser's damping resolved after the opening
    stability_fraction: float = 0.5  # of the explicit stability limit over the axial mode
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["exudyn-tree"]
    step_field = "step_size"

    def validate(self):
        if self.integrator not in INTEGRATORS:
            return "integrator", f"must be one of {', '.join(INTEGRATORS)}"
        if not 0.0 < self.stability_fraction < 1.0:
            return "stability_fraction", "must lie in (0, 1)"
        return self.check_positive(
            "step_size",
            "rtol",
            "atol",
            "opening_step",
            "riser_steps_per_period",
            "riser_decay",
            "max_energy_residual",
        )


class _TreeModel:
    """The assembled kinematic tree and how to read it (see :class:`.Driver`)."""

    def __init__(self, exu, start, p: np.ndarray):
        from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, ObjectKinematicTree

        self.p = p
        self.p_run = p.copy()  # what the user functions read; the driver sets it per run
        p_run = self.p_run
        elastic = p[P.ELASTIC] != 0.0
        n = self.n = 6 if elastic else 5
        self.tension_column = 2 * n  # in a sample row: q (n), v (n), tension, transverse
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        q0, v0 = joint_state(start, elastic)
        node = mbs.AddNode(
            NodeGenericODE2(
                referenceCoordinates=[0.0] * n,
                initialCoordinates=q0,
                initialCoordinates_t=v0,
                numberOfODE2Coordinates=n,
            )
        )

        def inertia(jz: float) -> np.ndarray:
            out = np.zeros((3, 3))
            out[2, 2] = jz
            return out

        joint = exu.JointType
        lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
        types = [joint.PrismaticX, joint.PrismaticY, joint.RevoluteZ, joint.RevoluteZ]
        offsets = [[0, 0, 0], [0, 0, 0], [0, 0, 0], [lp, 0, 0]]
        inertias = [inertia(0.0), inertia(0.0), inertia(p[P.JP]), inertia(0.0)]
        masses = [0.0, 0.0, p[P.MP], 0.0]
        if elastic:  # the riser's length: a massless prismatic link along it
            types.append(joint.PrismaticX)
            offsets.append([0, 0, 0])
            inertias.append(inertia(0.0))
            masses.append(0.0)
        types.append(joint.RevoluteZ)
        offsets.append([0, 0, 0] if elastic else [lc, 0, 0])
        inertias.append(inertia(p[P.JB]))
        masses.append(p[P.MB])
        mbs.AddObject(
            ObjectKinematicTree(
                nodeNumber=node,
                jointTypes=types,
                linkParents=list(range(-1, n - 1)),
                jointTransformations=exu.Matrix3DList([np.eye(3)] * n),
                jointOffsets=exu.Vector3DList(offsets),
                linkInertiasCOM=exu.Matrix3DList(inertias),
                linkCOMs=exu.Vector3DList([[0, 0, 0]] * (n - 1) + [[lb, 0, 0]]),
                linkMasses=masses,
                gravity=[0.0, -p[P.G], 0.0],
            )
        )

        if elastic:

            def forces(mbs, t, item, qq, vv):
                return tree_forces_of6(t, *qq, *vv, p_run)

        else:

            def forces(mbs, t, item, qq, vv):
                return tree_forces_of(t, *qq, *vv, p_run)

        def mass(mbs, t, item, qq, vv):
            return tree_apparent_mass(n, t, qq[1], qq[2], p_run)

        mbs.AddObject(
            ObjectGenericODE2(
                nodeNumbers=[node],
                massMatrix=np.zeros((n, n)),
                forceUserFunction=forces,
                massMatrixUserFunction=mass,
            )
        )
        mbs.Assemble()

    def probe(self, t, q, v):
        return tree_probe(t, q, v, self.p_run)

    def sample_state(self, t, q, v, a) -> np.ndarray:
        """One raw row: joint coordinates, rates, tension and transverse force (N)."""
        tension, transverse = tree_riser_force(t, q, v, a, self.p)
        return np.concatenate((q, v, [tension, transverse]))

    def sample(self, t, q, v) -> np.ndarray:
        """The row of the current state (q, v), with q̈ from :meth:`accelerations`."""
        return self.sample_state(t, q, v, self.accelerations())

    def start_evaluator(self, exu, ss) -> None:
        """A second explicit solver on the same system, used only to evaluate q̈ at samples.

        Exudyn's end-of-step accelerations would cost one more right-hand side at every step;
        evaluating q̈ = M⁻¹ f at the samples only (Exudyn's own M and f, the same user
        functions, at the system's current time and state) is exact and costs a fraction.
        """
        self._evaluator = exu.MainSolverExplicit()
        self._evaluator.InitializeSolver(self.mbs, ss)

    def accelerations(self) -> np.ndarray:
        """q̈ at the system's current state: M⁻¹ f with Exudyn's mass matrix and right-hand side."""
        ev = self._evaluator
        ev.ComputeMassMatrix(self.mbs)
        ev.ComputeODE2RHS(self.mbs)
        return np.linalg.solve(
            np.asarray(ev.GetSystemMassMatrix()), np.asarray(ev.GetSystemResidual())
        )


class ExudynTreeBackend(Backend):
    name = "exudyn-tree"
    description = (
        "Exudyn ObjectKinematicTree in minimal coordinates (the massless riser a "
        "link; a prismatic joint when elastic; in 3-D each ball joint three revolute joints, "
        "refused within 10 degrees of their singularity), explicit Runge-Kutta"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.TRANSVERSE_FORCE
        | Capability.INFLATION
        | Capability.ELASTIC_RISER
        | Capability.WIND
        | Capability.SPATIAL
    )
    integrator = (
        "Exudyn explicit Runge-Kutta (RK44 fixed steps by default, finer over the opening, "
        "riser switches located inside a step; RK67; DOPRI5)"
    )
    Settings = ExudynTreeSettings
    engine_modules = ("exudyn", "exudyn.itemInterface")

    def engine_version(self) -> str:
        return engine_version()

    def prepare(self, scenario, start, p, settings):
        import_exudyn()
        if scenario.simulation.spatial:
            return prepare_spatial(start, p)
        elastic = p[P.ELASTIC] != 0.0
        q, v = (np.array(x) for x in joint_state(start, elastic))
        if elastic:
            tree_forces_of6(start.time, *q, *v, p)
        else:
            tree_forces_of(start.time, *q, *v, p)
        tree_apparent_mass(len(q), start.time, q[1], q[2], p)
        tree_probe(start.time, q, v, p)
        tree_riser_force(start.time, q, v, v, p)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        if scenario.simulation.spatial:  # MODEL.md §11.6: its own module
            return solve_spatial(self.name, scenario, start, p, settings, STABILITY)
        exu = import_exudyn()
        model = _TreeModel(exu, start, p)
        ss = simulation_settings(exu, getattr(exu.DynamicSolverType, settings.integrator))
        ti = ss.timeIntegration
        adaptive = settings.integrator == "DOPRI5"
        # the samples take q̈ from the evaluator; DOPRI5 interpolates with q̈ at every step end
        ti.explicit.computeEndOfStepAccelerations = adaptive
        ti.automaticStepSize = adaptive
        ti.relativeTolerance, ti.absoluteTolerance = settings.rtol, settings.atol
        ti.startTime, ti.endTime, ti.numberOfSteps = start.time, start.time + 1.0, 1
        model.start_evaluator(exu, ss)
        q0, v0 = (np.array(x) for x in joint_state(start, model.n == 6))
        h0 = model.probe(start.time, q0, v0)[3]
        limits = Limits(max_energy=energy_ceiling(h0, start, p, scenario))
        resolution = explicit_resolution(
            self.name, start, p, scenario.simulation, settings, STABILITY
        )
        run = Driver(
            self.name,
            model,
            exu,
            ss,
            exu.MainSolverExplicit,
            start,
            scenario.simulation,
            resolution,
            limits,
        ).descend()
        n = model.n

        def channels_of(rows: np.ndarray) -> dict[str, np.ndarray]:
            q, dq = to_model_coordinates(rows[:, 1 : 1 + n], rows[:, 1 + n : 1 + 2 * n])
            channels = {
                "t": rows[:, 0],
                "q": q,
                "dq": dq,
                "tension": rows[:, 1 + 2 * n],
                "transverse_force": rows[:, 2 + 2 * n],
                "work": rows[:, 3 + 2 * n],
            }
            if n == 6:
                channels["riser_length"], channels["riser_rate"] = q[:, 5], dq[:, 5]
            return channels

        return RawSolution(
            channels=channels_of(run.rows),
            reached_stop=run.reached_stop,
            stats=run.stats,
            events=run.events,
            fine=run.fine,
            rows_at=lambda t_end, step: channels_of(run.rows_at(t_end, step)),
        )
