"""``exudyn``: the two bodies in maximal coordinates, the riser as an Exudyn constraint.

MODEL.md §6.  P and B are ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` with their physical mass
and inertia; the engine applies their weight (``LoadMassProportional``).  The riser is an
``ObjectConnectorDistance`` between body markers at C and A (``riser = "distance"``, the
default) or a massless link body pinned by two ``ObjectJointRevolute2D`` (``"revolute"``).

Everything else comes from the shared physics through one ``ObjectGenericODE2`` on the two
body nodes (Kirchhoff's form of T, MODEL.md §2):
- its mass-matrix user function adds the apparent mass M_a(ϑp) = a11 e eᵀ + a22 n nᵀ to P's
  translation and a66 to its rotation, with a11, a22, a66 at the density of P's current
  altitude, treated as constants;
- its force user function returns the loads without weight (aero, apparent-mass weight), the
  velocity force −ϑ̇p (dM_a/dϑ) v_p and the Munk moment ½ v_pᵀ (dM_a/dϑ) v_p.

Exudyn's rotation coordinate ϑ is counter-clockwise, the model's φ clockwise: ϑ = −φ, so
e = (cos ϑ, sin ϑ), n = (−sin ϑ, cos ϑ), dM_a/dϑ = (a11 − a22)(e nᵀ + n eᵀ), and the Munk
moment (a11 − a22)(v·e)(v·n) is counter-clockwise (MODEL.md's (a22 − a11)(v·e)(v·n) on φ).

The integrator is Exudyn's implicit generalized-α (index 3): its explicit solvers reject
constraints.  The riser tension is the constraint's force, positive in tension (MODEL.md §4).
Sampling at exact output times, the exact stop and the failure checks are in
:mod:`.exudyn_driver`, shared with ``exudyn-tree`` (:mod:`.exudyn_tree`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import params as P
from ..physics.geometry import minimal_from_maximal
from ..tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT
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
    body_apparent_mass,
    body_forces,
    body_forces_of,
    body_jacobian,
    body_probe,
)

RISERS = ("distance", "revolute")


# ------------------------------------------------------------------ settings and backend
@dataclass(frozen=True)
class ExudynSettings(BackendSettings):
    """Numerical settings of ``exudyn`` (generalized-α, Newton).

    ``step_size`` is the largest step (s); the step used is output_step / k with k the
    smallest whole number that does not exceed it, so that every sample is a step end.
    Defaults, on the paper case: 2.5 ms keeps B's position within 2e-4 m of lagrange (the
    method is second order) and a factor 2 from the step at which Newton fails in the
    deployment shock (5 ms); with the Jacobian renewed every step (by compiled differences of
    the shared loads) one Newton iteration per step meets the relative tolerance 1e-6, which
    is what makes the run cheap: the time goes into the Python user-function calls.
    """

    step_size: float = 2.5e-3
    spectral_radius: float = 0.9  # ρ∞ of generalized-α; < 1 for the index-3 constraint
    riser: str = "distance"  # "distance" (ObjectConnectorDistance) | "revolute" (massless link)
    newton_relative_tolerance: float = 1e-6
    newton_absolute_tolerance: float = 1e-10
    newton_max_iterations: int = 25
    jacobian_every_step: bool = True  # False: Exudyn's modified Newton keeps a Jacobian longer
    max_drift: float = DRIFT_LIMIT["exudyn"]  # m; a riser drift beyond this is a failure
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["exudyn"]
    step_field = "step_size"

    def validate(self):
        problem = self.check_positive(
            "step_size",
            "newton_relative_tolerance",
            "newton_absolute_tolerance",
            "max_drift",
            "max_energy_residual",
        )
        if problem:
            return problem
        if not 0.0 <= self.spectral_radius < 1.0:
            return "spectral_radius", "must lie in [0, 1) for the index-3 riser constraint"
        if self.riser not in RISERS:
            return "riser", f"must be one of {', '.join(RISERS)}"
        if self.newton_max_iterations < 1:
            return "newton_max_iterations", "must be at least 1"
        return None


class _BodyModel:
    """The assembled maximal-coordinate system and how to read it (see :func:`descend`)."""

    def __init__(self, exu, start, p: np.ndarray, settings: ExudynSettings):
        from exudyn.itemInterface import (
            LoadMassProportional,
            MarkerBodyMass,
            MarkerBodyPosition,
            NodeRigidBody2D,
            ObjectConnectorDistance,
            ObjectGenericODE2,
            ObjectJointRevolute2D,
            ObjectRigidBody2D,
            SensorObject,
        )

        self.exu, self.p = exu, p
        self.revolute = settings.riser == "revolute"
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        q, dq = start.q, start.dq
        lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]

        def node(x, y, phi, vx, vy, dphi):
            # reference 0: the node's coordinates are absolute (ϑ = −φ)
            return mbs.AddNode(
                NodeRigidBody2D(
                    referenceCoordinates=[0.0, 0.0, 0.0],
                    initialCoordinates=[x, y, -phi],
                    initialVelocities=[vx, vy, -dphi],
                )
            )

        n_p = node(q[0], q[1], q[2], dq[0], dq[1], dq[2])
        n_b = node(start.x_b, start.y_b, q[4], start.vx, start.vy, dq[4])
        o_p = mbs.AddObject(ObjectRigidBody2D(mass=p[P.MP], inertia=p[P.JP], nodeNumber=n_p))
        o_b = mbs.AddObject(ObjectRigidBody2D(mass=p[P.MB], inertia=p[P.JB], nodeNumber=n_b))
        gravity = [0.0, -p[P.G], 0.0]
        for body in (o_p, o_b):
            mbs.AddLoad(
                LoadMassProportional(
                    markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=body)), loadVector=gravity
                )
            )
        m_c = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_p, localPosition=[lp, 0.0, 0.0]))
        m_a = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_b, localPosition=[-lb, 0.0, 0.0]))
        if self.revolute:
            xc, yc = q[0] + lp * math.cos(q[2]), q[1] - lp * math.sin(q[2])
            n_l = node(
                xc,
                yc,
                q[3],
                dq[0] - lp * dq[2] * math.sin(q[2]),
                dq[1] - lp * dq[2] * math.cos(q[2]),
                dq[3],
            )
            # a massless link: the KKT matrix stays regular because both ends are pinned
            o_l = mbs.AddObject(ObjectRigidBody2D(mass=0.0, inertia=0.0, nodeNumber=n_l))
            m_l0 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_l, localPosition=[0, 0, 0]))
            m_l1 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_l, localPosition=[lc, 0, 0]))
            mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_c, m_l0]))
            self.riser = mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_l1, m_a]))
        else:
            self.riser = mbs.AddObject(
                ObjectConnectorDistance(markerNumbers=[m_c, m_a], distance=lc)
            )

        def forces(mbs, t, item, qq, vv):
            return body_forces_of(t, *qq, *vv, p)

        def mass(mbs, t, item, qq, vv):
            return body_apparent_mass(t, qq[1], qq[2], p)

        def jacobian(mbs, t, item, qq, vv, f_q, f_v):
            return body_jacobian(t, np.asarray(qq), np.asarray(vv), p, f_q, f_v)

        mbs.AddObject(
            ObjectGenericODE2(
                nodeNumbers=[n_p, n_b],
                massMatrix=np.zeros((6, 6)),
                forceUserFunction=forces,
                massMatrixUserFunction=mass,
                jacobianUserFunction=jacobian,
            )
        )
        # the riser's force sensor, read at each sample's own step end (not at Exudyn's
        # sensor write times, which are the first step at or after each period)
        self.sensor = mbs.AddSensor(
            SensorObject(
                objectNumber=self.riser,
                outputVariableType=exu.OutputVariableType.Force,
                storeInternal=False,
                writeToFile=False,
            )
        )
        mbs.Assemble()

    def probe(self, q, v):
        return body_probe(q, v, self.p)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One raw row: node coordinates, velocities and the riser tension (N)."""
        force = self.mbs.GetSensorValues(self.sensor)
        if self.revolute:
            # the joint's force on the link is +T e_c, e_c along the link (node angle ϑc)
            th = q[8]
            tension = force[0] * math.cos(th) + force[1] * math.sin(th)
        else:
            tension = float(force)
        return np.concatenate((q[:6], v[:6], [tension]))


class ExudynBackend(Backend):
    name = "exudyn"
    description = (
        "Exudyn rigid bodies in maximal coordinates, riser as a distance constraint "
        "(or a massless link with two revolute joints), generalized-α"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.CONSTRAINT_DRIFT
    )
    integrator = (
        "Exudyn generalized-α (implicit, index 3, fixed step; Newton with the "
        "Jacobian renewed every step)"
    )
    Settings = ExudynSettings

    def engine_version(self) -> str:
        return engine_version()

    def prepare(self, scenario, start, p, settings):
        import_exudyn()
        q = np.concatenate((start.q[:2], [-start.q[2]], [start.x_b, start.y_b, -start.q[4]]))
        v = np.concatenate((start.dq[:2], [-start.dq[2]], [start.vx, start.vy, -start.dq[4]]))
        body_forces(start.time, q, v, p)
        body_apparent_mass(start.time, q[1], q[2], p)
        body_jacobian(start.time, q, v, p, 1.0, 1.0)
        body_probe(q, v, p)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        exu = import_exudyn()
        model = _BodyModel(exu, start, p, settings)
        ss = simulation_settings(exu, exu.DynamicSolverType.GeneralizedAlpha)
        newton = ss.timeIntegration.newton
        newton.relativeTolerance = settings.newton_relative_tolerance
        newton.absoluteTolerance = settings.newton_absolute_tolerance
        newton.maxIterations = settings.newton_max_iterations
        newton.modifiedNewtonJacUpdatePerStep = settings.jacobian_every_step
        ss.timeIntegration.generalizedAlpha.spectralRadius = settings.spectral_radius
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        limits = Limits(
            max_drift=settings.max_drift, max_kinetic=kinetic_energy_ceiling(start, p, scenario)
        )
        run = descend(
            self.name,
            model,
            exu,
            ss,
            exu.MainSolverImplicitSecondOrder,
            start.time,
            scenario.simulation,
            settings.step_size,
            limits,
        )
        rows = run.rows
        vp, vb = rows[:, 7:9], rows[:, 10:12]
        q, dq, length, rate = minimal_from_maximal(
            rows[:, 1:3],
            -rows[:, 3],
            rows[:, 4:6],
            -rows[:, 6],
            vp,
            -rows[:, 9],
            vb,
            -rows[:, 12],
            p,
        )
        channels = {
            "t": rows[:, 0],
            "q": q,
            "dq": dq,
            "tension": rows[:, 13],
            "riser_length": length,
            "riser_rate": rate,
            "x_b": rows[:, 4],
            "y_b": rows[:, 5],
            "vx_b": vb[:, 0],
            "vy_b": vb[:, 1],
        }
        raw = RawSolution(
            channels=channels, reached_stop=run.reached_stop, stats=run.stats, events=run.events
        )
        return raw
