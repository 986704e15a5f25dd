"""``exudyn``: the two bodies in maximal coordinates, the riser as an Exudyn connector.

MODEL.md §6, §10.  P and B are ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` with their physical
mass and inertia; the engine applies their weight (``LoadMassProportional``).  The riser:

- rigid: an ``ObjectConnectorDistance`` between body markers at C and A (``riser =
  "distance"``, the default) or a massless link body pinned by two ``ObjectJointRevolute2D``
  (``"revolute"``); its tension is the constraint's force, positive in tension (MODEL.md §4);
- elastic (MODEL.md §10.2): an ``ObjectConnectorSpringDamper`` between the same markers whose
  force user function is the shared tension-only law
  (:func:`~crosscheck.physics.riser.elastic_tension`), +T·ê on P at C and −T·ê on B at A,
  ê = (A − C)/|A − C|; no constraint.  The tension of a sample is the law at its state.

Everything else comes from the shared physics through one ``ObjectGenericODE2`` on the two
body nodes (Kirchhoff's form of T, MODEL.md §2, §10.1, §10.3):
- its mass-matrix user function adds the current apparent mass M_a(ϑp) = a11 e eᵀ + a22 n nᵀ
  to P's translation and a66 to its rotation (the inflating canopy's, at time t), with a11,
  a22, a66 at the density of P's current altitude, treated as constants;
- its force user function returns the loads without weight (aero on the current area with
  the air-relative velocity, apparent-mass weight) and the Kirchhoff terms: −Ṁ_a·u with the
  inflation's ∂M_a/∂t, the wind's terms and the Munk moment of the relative flow.

Every user function gets Exudyn's time t (the scenario's clock) and passes it on.  Exudyn's
rotation coordinate ϑ is counter-clockwise, the model's φ clockwise: ϑ = −φ (the kernels in
:mod:`.kernels` convert).

The integrator is Exudyn's implicit generalized-α (index 3 with the rigid riser): its
explicit solvers reject constraints.  Fixed steps: :mod:`.driver` puts step ends on
the samples, the fine series over the opening and the breakpoints, locates the riser's
switches inside a step and the exact stop; it is shared with ``exudyn-tree``.

A spatial scenario (MODEL.md §11) goes to :mod:`.spatial`: the same system in three
dimensions, ``NodeRigidBodyEP`` + ``ObjectRigidBody`` bodies, the same riser connectors
between ball joints, the same driver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import BackendError
from ...physics import params as P
from ...physics.geometry import minimal_from_maximal
from ...tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT, QUATERNION_DRIFT_LIMIT
from ..base import Backend, BackendSettings, Capability, RawSolution
from ..stepping import Resolution
from .driver import (
    Driver,
    Limits,
    energy_ceiling,
    engine_version,
    import_exudyn,
    simulation_settings,
)
from .kernels import (
    body_apparent_mass,
    body_forces,
    body_forces_of,
    body_jacobian,
    body_probe,
    body_tension,
    riser_law,
)
from .spatial import prepare_kernels, solve_spatial

RISERS = ("distance", "revolute")


# ------------------------------------------------------------------ settings and backend
@dataclass(frozen=True)
class ExudynSettings(BackendSettings):
    """Numerical settings of ``exudyn`` (generalized-α, Newton).

    ``step_size`` is the largest step (s); between two samples the step is output_step / k
    with k the smallest whole number that keeps within it, so that every sample is a step
    end.  Defaults, on the paper case: 2.5 ms keeps B's position within 2e-4 m of lagrange
    (the method is second order) and a factor 2 from the step at which Newton fails in the
    deployment shock (5 ms); with the Jacobian renewed every step (by compiled differences of
    the shared loads) one Newton iteration per step meets the relative tolerance 1e-6, which
    is what makes the run cheap: the time goes into the Python user-function calls.

    MODEL.md §10: ``opening_step`` bounds the step over the opening window (the fine series'
    times, :func:`crosscheck.events.opening_window`, are step ends there as well: 2000 of them,
    19 µs apart on the paper's inflation case, whose filling lasts 3.6 ms).  With an elastic
    riser, until ``riser_decay`` time constants 2μ/c of its damping after the opening window
    (the whole descent without damping), the step resolves the riser's axial mode
    ω = √(k/μ): at least ``riser_steps_per_period`` steps a period, and short enough that the
    method's phase error, (ωh)²/12 per radian, adds up to at most ``riser_phase_error`` over
    the transient (so the steps a period grow as √(ωT): 140 at k = 5e4 N/m, 290 at 1e6 on the
    opening case).  Measured there against lagrange: the tension within 3e-4 of its peak at
    k = 1e6 and 4e-4 at 1e7 N/m.  Generalized-α is unconditionally stable: after the
    transient the axial mode of a stiff riser is left to its numerical damping (ρ∞), at any
    stiffness.  ``opening_step`` 25 µs keeps the undamped snatch within 7e-6 of its analytic
    curve.  With the elastic riser there is no constraint, and ``elastic_spectral_radius``
    (ρ∞ = 0.99) keeps the method's numerical damping of the snatch small (ρ∞ = 0.9 takes 4e-5
    of the relative speed, and the bodies' slack approach then misses by 1.6e-5 m).  The rigid
    riser's tension is the index-3 constraint's multiplier, whose round-off grows as 1/h² at
    the opening's short steps: about 7e-6 of the peak (the bodies sit with x measured from B's
    deployment point, which keeps the constraint's residual's digits).

    MODEL.md §11 (:mod:`.spatial`): the same steps, measured against newton on the crosswind
    case: 2.5 ms keeps B's position within 1.5e-4 m over the whole descent and the tension
    within 5.7e-7 of its peak; the elastic crosswind opening case within 1.1e-4 m and 1.3e-5
    of the peak, at 4.6× and 6× newton's wall time (``benchmarks/backends.py``).  Each body's
    Euler parameters carry an index-3 norm constraint, so ρ∞ is ``spectral_radius`` with either
    riser (with ``elastic_spectral_radius``' 0.99 Newton fails
    2.9 s after the opening of the elastic case).  ``spatial_newton_relative_tolerance``
    1e-7: with 1e-6 a tumbling parachute's first step leaves the rigid riser 1.2e-6 m off its
    length (beyond ``max_drift``), with 1e-7 3.9e-9 m, at 4.8 Newton iterations a step on
    the crosswind case instead of 3.3 (the spinning projectile's Euler parameters); over
    the opening's short steps h it shrinks as (h/step_size)², down to 1e-10, since the rigid
    riser's tension is the index-3 multiplier, the position residual over h² (2.9e-4 of the
    peak between a run and its rotation about the vertical at 1e-7, 5.1e-6 so).  The
    projectile's spin about its axis is kept to the method's error, 1.3e-6 of itself at
    2.5 ms (second order: 2.2e-7 at 1.25 ms), not to round-off.
    """

    step_size: float = 2.5e-3
    spectral_radius: float = 0.9  # ρ∞ of generalized-α; < 1 for the index-3 constraint
    elastic_spectral_radius: float = 0.99  # ρ∞ with the elastic riser (no constraint)
    riser: str = "distance"  # "distance" (ObjectConnectorDistance) | "revolute" (massless link)
    newton_relative_tolerance: float = 1e-6
    spatial_newton_relative_tolerance: float = 1e-7  # MODEL.md §11: see above
    newton_absolute_tolerance: float = 1e-10
    newton_max_iterations: int = 25
    jacobian_every_step: bool = True  # False: Exudyn's modified Newton keeps a Jacobian longer
    opening_step: float = 2.5e-5  # s, the largest step over the opening window
    riser_steps_per_period: float = 40.0  # at least, per axial period while the transient lasts
    riser_phase_error: float = 0.02  # rad: the axial mode's phase error over its transient
    riser_decay: float = 9.0  # time constants of the riser's damping resolved after the opening
    max_drift: float = DRIFT_LIMIT["exudyn"]  # m; a riser drift beyond this is a failure
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["exudyn"]
    # the spatial model's Euler parameters (MODEL.md §11.1): their norm is an algebraic
    # constraint of Exudyn's body, met to Newton's tolerance at every step
    max_quaternion_drift: float = QUATERNION_DRIFT_LIMIT["exudyn"]
    step_field = "step_size"

    def validate(self):
        problem = self.check_positive(
            "step_size",
            "newton_relative_tolerance",
            "spatial_newton_relative_tolerance",
            "newton_absolute_tolerance",
            "opening_step",
            "riser_steps_per_period",
            "riser_phase_error",
            "riser_decay",
            "max_drift",
            "max_energy_residual",
            "max_quaternion_drift",
        )
        if problem:
            return problem
        if not 0.0 <= self.spectral_radius < 1.0:
            return "spectral_radius", "must lie in [0, 1) for the index-3 riser constraint"
        if not 0.0 <= self.elastic_spectral_radius <= 1.0:
            return "elastic_spectral_radius", "must lie in [0, 1]"
        if self.riser not in RISERS:
            return "riser", f"must be one of {', '.join(RISERS)}"
        if self.newton_max_iterations < 1:
            return "newton_max_iterations", "must be at least 1"
        return None


class _BodyModel:
    """The assembled maximal-coordinate system and how to read it (see :class:`.Driver`)."""

    tension_column = 12  # in a sample row: q (6), v (6), tension

    def __init__(self, exu, start, p: np.ndarray, settings: ExudynSettings):
        from exudyn.itemInterface import (
            LoadMassProportional,
            MarkerBodyMass,
            MarkerBodyPosition,
            NodeRigidBody2D,
            ObjectConnectorDistance,
            ObjectConnectorSpringDamper,
            ObjectGenericODE2,
            ObjectJointRevolute2D,
            ObjectRigidBody2D,
            SensorObject,
        )

        self.exu, self.p = exu, p
        self.p_run = p.copy()  # what the user functions read; the driver sets it per run
        p_run = self.p_run
        self.elastic = p[P.ELASTIC] != 0.0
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

        # x from B's deployment point: the loads do not depend on x, and the constraint's
        # residual |A − C| − lc keeps its digits (its multiplier's round-off grows as 1/h²)
        x0 = self.x_origin = start.x_b
        n_p = node(q[0] - x0, q[1], q[2], dq[0], dq[1], dq[2])
        n_b = node(start.x_b - x0, start.y_b, q[4], start.vx, start.vy, dq[4])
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
        self.sensor = None
        if self.elastic:

            def law(mbs, t, item, stretch, rate, stiffness, damping, force):
                return riser_law(stretch, rate, p_run)

            # stiffness and damping only feed Exudyn's connector Jacobian (the taut branch's)
            mbs.AddObject(
                ObjectConnectorSpringDamper(
                    markerNumbers=[m_c, m_a],
                    referenceLength=lc,
                    stiffness=p[P.RISER_K],
                    damping=p[P.RISER_C],
                    springForceUserFunction=law,
                )
            )
        elif self.revolute:
            xc, yc = q[0] - x0 + lp * math.cos(q[2]), q[1] - lp * math.sin(q[2])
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
            riser = mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_l1, m_a]))
        else:
            riser = mbs.AddObject(ObjectConnectorDistance(markerNumbers=[m_c, m_a], distance=lc))

        def forces(mbs, t, item, qq, vv):
            return body_forces_of(t, *qq, *vv, p_run)

        def mass(mbs, t, item, qq, vv):
            return body_apparent_mass(t, qq[1], qq[2], p_run)

        def jacobian(mbs, t, item, qq, vv, f_q, f_v):
            return body_jacobian(t, np.asarray(qq), np.asarray(vv), p_run, f_q, f_v)

        mbs.AddObject(
            ObjectGenericODE2(
                nodeNumbers=[n_p, n_b],
                massMatrix=np.zeros((6, 6)),
                forceUserFunction=forces,
                massMatrixUserFunction=mass,
                jacobianUserFunction=jacobian,
            )
        )
        if not self.elastic:
            # the constraint's force, read at each sample's own step end
            self.sensor = mbs.AddSensor(
                SensorObject(
                    objectNumber=riser,
                    outputVariableType=exu.OutputVariableType.Force,
                    storeInternal=False,
                    writeToFile=False,
                )
            )
        mbs.Assemble()

    def probe(self, t, q, v):
        return body_probe(t, q, v, self.p_run)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One raw row: node coordinates, velocities and the riser tension (N), at the
        system's current state (the constraint's force) or the law at (q, v)."""
        if self.elastic:
            tension = body_tension(q, v, self.p)
        else:
            force = self.mbs.GetSensorValues(self.sensor)
            if self.revolute:
                # the joint's force on the link is +T e_c, e_c along the link (node angle ϑc)
                th = q[8]
                tension = force[0] * math.cos(th) + force[1] * math.sin(th)
            else:
                tension = float(force)
        return np.concatenate((q[:6], v[:6], [tension]))


def _node_state(start, x0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The deployment state in node coordinates (xp, yp, ϑp, xb, yb, ϑb), x from x0, and rates."""
    q = np.array([start.q[0] - x0, start.q[1], -start.q[2], start.x_b - x0, start.y_b, -start.q[4]])
    v = np.concatenate((start.dq[:2], [-start.dq[2]], [start.vx, start.vy, -start.dq[4]]))
    return q, v


class ExudynBackend(Backend):
    name = "exudyn"
    description = (
        "Exudyn rigid bodies in maximal coordinates, riser as a distance constraint "
        "(or a massless link with two revolute joints; a spring-damper connector when "
        "elastic), generalized-α"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.CONSTRAINT_DRIFT
        | Capability.INFLATION
        | Capability.ELASTIC_RISER
        | Capability.WIND
        | Capability.SPATIAL
    )
    integrator = (
        "Exudyn generalized-α (implicit, index 3, fixed steps, finer over the opening; Newton "
        "with the Jacobian renewed every step; riser switches located inside a step)"
    )
    Settings = ExudynSettings
    engine_modules = ("exudyn", "exudyn.itemInterface")

    def engine_version(self) -> str:
        return engine_version()

    def prepare(self, scenario, start, p, settings):
        import_exudyn()
        riser_law(0.0, 0.0, p)
        if scenario.simulation.spatial:
            prepare_kernels(start, p)
            return
        q, v = _node_state(start)
        body_forces(start.time, q, v, p)
        body_apparent_mass(start.time, q[1], q[2], p)
        body_jacobian(start.time, q, v, p, 1.0, 1.0)
        body_probe(start.time, q, v, p)
        body_tension(q, v, p)
        riser_law(0.0, 0.0, p)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        if scenario.simulation.spatial:  # MODEL.md §11: the bodies in three dimensions
            return solve_spatial(self, scenario, start, p, settings, riser_law)
        exu = import_exudyn()
        if p[P.ELASTIC] != 0.0 and settings.riser == "revolute":
            raise BackendError(
                f'{self.name}: riser = "revolute" is a rigid link and cannot hold an elastic '
                f'riser (use riser = "distance", whose elastic form is a spring-damper)'
            )
        model = _BodyModel(exu, start, p, settings)
        ss = simulation_settings(exu, exu.DynamicSolverType.GeneralizedAlpha)
        newton = ss.timeIntegration.newton
        newton.relativeTolerance = settings.newton_relative_tolerance
        newton.absoluteTolerance = settings.newton_absolute_tolerance
        newton.maxIterations = settings.newton_max_iterations
        newton.modifiedNewtonJacUpdatePerStep = settings.jacobian_every_step
        ss.timeIntegration.generalizedAlpha.spectralRadius = (
            settings.elastic_spectral_radius if model.elastic else settings.spectral_radius
        )
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        q0, v0 = _node_state(start, model.x_origin)
        limits = Limits(
            max_energy=energy_ceiling(model.probe(start.time, q0, v0)[3], start, p, scenario),
            max_drift=settings.max_drift if p[P.ELASTIC] == 0.0 else math.inf,
        )
        resolution = Resolution.of_settings(start.time, p, scenario.simulation, settings)
        run = Driver(
            self.name,
            model,
            exu,
            ss,
            exu.MainSolverImplicitSecondOrder,
            start,
            scenario.simulation,
            resolution,
            limits,
        ).descend()
        x0 = model.x_origin

        def channels_of(rows: np.ndarray) -> dict[str, np.ndarray]:
            rows = rows.copy()
            rows[:, 1] += x0  # x_p, x_b on the scenario's axes
            rows[:, 4] += x0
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
            return {
                "t": rows[:, 0],
                "q": q,
                "dq": dq,
                "tension": rows[:, 13],
                "riser_length": length,
                "riser_rate": rate,
                "work": rows[:, 14],
                "x_b": rows[:, 4],
                "y_b": rows[:, 5],
                "vx_b": vb[:, 0],
                "vy_b": vb[:, 1],
            }

        return RawSolution(
            channels=channels_of(run.rows),
            reached_stop=run.reached_stop,
            stats=run.stats,
            events=run.events,
            fine=run.fine,
            rows_at=lambda t_end, step: channels_of(run.rows_at(t_end, step)),
        )
