"""``exudyn-tree``: the chain in minimal coordinates as an Exudyn ``ObjectKinematicTree``.

MODEL.md §6: a second, independent route through the same engine.  Five joints, each link's
frame at its joint: PrismaticX, PrismaticY (P's CM), RevoluteZ (P: mass mp, inertia Jp),
RevoluteZ at C, lp along P's axis (the riser: massless), RevoluteZ at A, lc along the riser
(B: mass mb, inertia Jb, CM lb along its axis).  The tree builds its own mass matrix and
inertial forces (composite rigid body) and applies the weight of the links (``gravity``).
The tree's coordinates are the joint values

    q = (xp, yp, ϑp, ϑc − ϑp, ϑb − ϑc),  ϑ = −φ (counter-clockwise, MODEL.md's φ clockwise).

An ``ObjectGenericODE2`` on the tree's node adds what a tree cannot hold, through the shared
load code: the apparent mass M_a(ϑp) on (xp, yp) and a66 on ϑp (mass-matrix user function),
and the loads without weight with the apparent-mass velocity and Munk terms, mapped to the
joint coordinates by virtual work (force user function).  No constraints, so Exudyn's
explicit solvers apply: RK44 (default), RK67, or DOPRI5 with step-size control (its samples
are interpolated within a step, see :func:`.exudyn_backend.descend`).

Riser tension as in MODEL.md §4: T = −(mb a_b − F_b)·e(φc), with a_b from q̈ = M⁻¹ f of
the sample's own state (Exudyn's mass matrix and right-hand side); the component along
n(φc), which vanishes for a massless link, is reported as ``transverse_force``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics import params as P
from ..tolerances import ENERGY_RESIDUAL_LIMIT
from .base import Backend, BackendSettings, Capability, RawSolution
from .exudyn_driver import (
    Limits,
    descend,
    engine_version,
    import_exudyn,
    kinetic_energy_ceiling,
    simulation_settings,
)
from .exudyn_kernels import (
    tree_apparent_mass,
    tree_forces_of,
    tree_probe,
    tree_riser_force,
)

INTEGRATORS = ("RK44", "RK67", "DOPRI5")


def to_model_coordinates(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) of MODEL.md, (n, 5), from joint coordinates and rates (n, 5)."""
    out = []
    for x in (q, v):
        y = np.empty_like(x)
        y[:, :2] = x[:, :2]
        y[:, 2] = -x[:, 2]
        y[:, 3] = -(x[:, 2] + x[:, 3])
        y[:, 4] = -(x[:, 2] + x[:, 3] + x[:, 4])
        out.append(y)
    return out[0], out[1]


@dataclass(frozen=True)
class ExudynTreeSettings(BackendSettings):
    """Numerical settings of ``exudyn-tree`` (Exudyn's explicit Runge–Kutta solvers).

    RK44 and RK67 run at fixed steps of output_step / k ≤ ``step_size``; DOPRI5 controls its
    step with ``rtol``/``atol`` up to ``step_size``.  The explicit stability limit of the
    deployment shock lies between 3.3 and 5 ms for RK44 (2.5 to 3.3 ms for RK67): the default
    2.5 ms keeps a margin of 1.3 to 2 from it, and a run beyond it fails loudly (energy
    balance, runaway kinetic energy); B's position is then within 1e-7 m of lagrange.
    """

    integrator: str = "RK44"
    step_size: float = 2.5e-3  # s
    rtol: float = 1e-6  # DOPRI5 only
    atol: float = 1e-6  # DOPRI5 only
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["exudyn-tree"]
    step_field = "step_size"

    def validate(self):
        if self.integrator not in INTEGRATORS:
            return "integrator", f"must be one of {', '.join(INTEGRATORS)}"
        return self.check_positive("step_size", "rtol", "atol", "max_energy_residual")


class _TreeModel:
    """The assembled kinematic tree and how to read it (see :func:`descend`)."""

    def __init__(self, exu, start, p: np.ndarray):
        from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, ObjectKinematicTree

        self.p = p
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        q, dq = start.q, start.dq
        q0 = [q[0], q[1], -q[2], q[2] - q[3], q[3] - q[4]]
        v0 = [dq[0], dq[1], -dq[2], dq[2] - dq[3], dq[3] - dq[4]]
        node = mbs.AddNode(
            NodeGenericODE2(
                referenceCoordinates=[0.0] * 5,
                initialCoordinates=q0,
                initialCoordinates_t=v0,
                numberOfODE2Coordinates=5,
            )
        )

        def inertia(jz: float) -> np.ndarray:
            out = np.zeros((3, 3))
            out[2, 2] = jz
            return out

        joint = exu.JointType
        lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
        mbs.AddObject(
            ObjectKinematicTree(
                nodeNumber=node,
                jointTypes=[joint.PrismaticX, joint.PrismaticY] + [joint.RevoluteZ] * 3,
                linkParents=[-1, 0, 1, 2, 3],
                jointTransformations=exu.Matrix3DList([np.eye(3)] * 5),
                jointOffsets=exu.Vector3DList(
                    [[0, 0, 0], [0, 0, 0], [0, 0, 0], [lp, 0, 0], [lc, 0, 0]]
                ),
                linkInertiasCOM=exu.Matrix3DList(
                    [inertia(0.0), inertia(0.0), inertia(p[P.JP]), inertia(0.0), inertia(p[P.JB])]
                ),
                linkCOMs=exu.Vector3DList([[0, 0, 0]] * 4 + [[lb, 0, 0]]),
                linkMasses=[0.0, 0.0, p[P.MP], 0.0, p[P.MB]],
                gravity=[0.0, -p[P.G], 0.0],
            )
        )

        def forces(mbs, t, item, qq, vv):
            return tree_forces_of(t, *qq, *vv, p)

        def mass(mbs, t, item, qq, vv):
            return tree_apparent_mass(t, qq[1], qq[2], p)

        mbs.AddObject(
            ObjectGenericODE2(
                nodeNumbers=[node],
                massMatrix=np.zeros((5, 5)),
                forceUserFunction=forces,
                massMatrixUserFunction=mass,
            )
        )
        mbs.Assemble()
        self._sd = mbs.systemData

    def probe(self, q, v):
        return tree_probe(q, v, self.p)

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
        functions) is exact and costs a fraction of that.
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
        "link), explicit Runge-Kutta"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.TRANSVERSE_FORCE
    )
    integrator = "Exudyn explicit Runge-Kutta (RK44 fixed step by default; RK67; DOPRI5)"
    Settings = ExudynTreeSettings

    def engine_version(self) -> str:
        return engine_version()

    def prepare(self, scenario, start, p, settings):
        import_exudyn()
        q = np.array([*start.q[:2], -start.q[2], 0.0, 0.0])
        v = np.array([*start.dq[:2], 0.0, 0.0, 0.0])
        tree_forces_of(start.time, *q, *v, p)
        tree_apparent_mass(start.time, q[1], q[2], p)
        tree_probe(q, v, p)
        tree_riser_force(start.time, q, v, v, p)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        exu = import_exudyn()
        model = _TreeModel(exu, start, p)
        ss = simulation_settings(exu, getattr(exu.DynamicSolverType, settings.integrator))
        ti = ss.timeIntegration
        adaptive = settings.integrator == "DOPRI5"
        # the samples take q̈ from the evaluator; DOPRI5 interpolates with q̈ at every step end
        ti.explicit.computeEndOfStepAccelerations = adaptive
        ti.relativeTolerance, ti.absoluteTolerance = settings.rtol, settings.atol
        ti.startTime, ti.endTime, ti.numberOfSteps = start.time, start.time + 1.0, 1
        model.start_evaluator(exu, ss)
        limits = Limits(max_kinetic=kinetic_energy_ceiling(start, p, scenario))
        run = descend(
            self.name,
            model,
            exu,
            ss,
            exu.MainSolverExplicit,
            start.time,
            scenario.simulation,
            settings.step_size,
            limits,
            adaptive=adaptive,
        )
        rows = run.rows
        q, dq = to_model_coordinates(rows[:, 1:6], rows[:, 6:11])
        channels = {
            "t": rows[:, 0],
            "q": q,
            "dq": dq,
            "tension": rows[:, 11],
            "transverse_force": rows[:, 12],
        }
        raw = RawSolution(
            channels=channels, reached_stop=run.reached_stop, stats=run.stats, events=run.events
        )
        return raw
