"""``exudyn`` in three dimensions (MODEL.md §11.6): two Exudyn rigid bodies with Euler
parameters, the riser between ball joints, loads and apparent mass from the shared physics.

- P and B are ``NodeRigidBodyEP`` + ``ObjectRigidBody`` with their physical mass and inertia
  diag(I_ax, J, J) about the CM in body axes (body x̂ is the axis); the engine applies their
  weight (``LoadMassProportional``) and their own inertia's −ω × (I ω).  Euler parameters
  rather than Exudyn's Lie-group nodes: ``NodeRigidBodyRotVecLG`` is documented for the
  explicit Lie-group integrators, while the implicit generalized-α this backend needs (its
  explicit solvers reject constraints, and the riser is one) takes the Euler parameters'
  node with their norm as an algebraic constraint of the body (index 3, kept to Newton's
  tolerance at every step, so the norm does not drift as an integrated quaternion's would;
  the drift is reported as ``quaternion_drift`` all the same).  Exudyn's Euler parameters
  are the unit quaternion (w, x, y, z) of the body → world rotation, as
  :mod:`crosscheck.physics.frames` (``EulerParameters2RotationMatrix`` is its
  :func:`~crosscheck.physics.frames.rotation_matrix`), so they are the raw ``q_p``, ``q_b``
  once normalised.
- Markers at C (lp along P's axis) and A (−lb along B's); the rigid riser is an
  ``ObjectConnectorDistance`` between them (a massless rod with a ball joint at each end),
  whose force, positive in tension, is the tension; the elastic riser an
  ``ObjectConnectorSpringDamper`` whose force user function is the shared tension-only law
  (:func:`~crosscheck.physics.riser.elastic_tension`), as in the plane.
- One ``ObjectGenericODE2`` on the two nodes' 14 coordinates carries the rest
  (:mod:`.spatial_kernels`): the mass-matrix user function adds M_a on P's position and
  Gᵀ I_a G on its Euler parameters; the force user function returns the loads without
  weight and the apparent mass's Kirchhoff terms (the translation's −Ṁ_a u and wind terms,
  the Munk moment, −ȧ66 ω_⊥ and −ω × (I_a ω)), moments as Gᵀ M.

The stepping is the plane's (:class:`.driver.Driver`: fixed steps on the marks of
:class:`~crosscheck.backends.stepping.StepPlan`, the riser's switches located inside a step,
the exact stop, the design altitude, the kept states for the event rows); only the state's
layout differs.  x and z are measured from B's deployment point (the loads depend on the
altitude alone), which keeps the constraint's residual's digits.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import BackendError
from ...physics import params as P
from ...physics.frames import quaternion_rate
from ..base import RawSolution
from ..spatial_columns import backwards_flight_error, check_quaternion_drift
from ..stepping import Resolution
from .driver import Driver, Limits, energy_ceiling, simulation_settings
from .spatial_kernels import (
    spatial_apparent_mass,
    spatial_forces,
    spatial_jacobian,
    spatial_probe,
    spatial_rows,
    spatial_tension,
)

#: the nodes' reference coordinates (Exudyn wants unit Euler parameters there): its ODE2
#: coordinates, which the user functions get, are the displacements from it
REFERENCE = np.zeros(14)
REFERENCE[3] = REFERENCE[10] = 1.0


def node_state(start, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The deployment state as the generic object's coordinates q (14) and rates q̇, the
    positions from ``origin``; ψ̇ = ½ (0, ω) ⊗ ψ for the world-axis ω."""
    q = np.concatenate((start.r_p - origin, start.q_p, start.r_b - origin, start.q_b))
    v = np.concatenate(
        (
            start.v_p,
            quaternion_rate(start.q_p, start.omega_p),
            start.v_b,
            quaternion_rate(start.q_b, start.omega_b),
        )
    )
    return q, v


def prepare_kernels(start, p: np.ndarray) -> None:
    """Load (or compile) the spatial kernels, outside the run's wall time."""
    q, v = node_state(start, np.zeros(3))
    spatial_forces(start.time, q, v, p)
    spatial_apparent_mass(start.time, q, p)
    spatial_jacobian(start.time, q, v, p, 1.0, 1.0)
    spatial_probe(start.time, q, v, p)
    spatial_tension(q, v, p)
    spatial_rows(np.array([start.time]), q[None, :], v[None, :], p)


class SpatialModel:
    """The assembled spatial system and how to read it (see :class:`.driver.Driver`)."""

    tension_column = 28  # in a sample row: q (14), v (14), tension

    def __init__(self, exu, start, p: np.ndarray, settings, riser_law):
        from exudyn.itemInterface import (
            LoadMassProportional,
            MarkerBodyMass,
            MarkerBodyPosition,
            NodeRigidBodyEP,
            ObjectConnectorDistance,
            ObjectConnectorSpringDamper,
            ObjectGenericODE2,
            ObjectRigidBody,
            SensorObject,
        )

        self.exu, self.p = exu, p
        self.p_run = p.copy()  # what the user functions read; the driver sets it per run
        p_run = self.p_run
        self.elastic = p[P.ELASTIC] != 0.0
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
        self.origin = np.array([start.r_b[0], 0.0, start.r_b[2]])
        q0, v0 = node_state(start, self.origin)

        def body(q, v, mass, axial, transverse):
            node = mbs.AddNode(
                NodeRigidBodyEP(
                    referenceCoordinates=list(REFERENCE[:7]),
                    initialCoordinates=list(q - REFERENCE[:7]),
                    initialVelocities=list(v),
                )
            )
            obj = mbs.AddObject(
                ObjectRigidBody(
                    mass=mass,
                    inertia=[axial, transverse, transverse, 0.0, 0.0, 0.0],
                    nodeNumber=node,
                )
            )
            marker = mbs.AddMarker(MarkerBodyMass(bodyNumber=obj))
            mbs.AddLoad(LoadMassProportional(markerNumber=marker, loadVector=[0.0, -p[P.G], 0.0]))
            return node, obj

        n_p, o_p = body(q0[:7], v0[:7], p[P.MP], p[P.IAX_P], p[P.JP])
        n_b, o_b = body(q0[7:], v0[7:], p[P.MB], p[P.IAX_B], p[P.JB])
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
        else:
            riser = mbs.AddObject(ObjectConnectorDistance(markerNumbers=[m_c, m_a], distance=lc))

        def forces(mbs, t, item, qq, vv):
            return spatial_forces(t, np.asarray(qq) + REFERENCE, np.asarray(vv), p_run)

        def mass(mbs, t, item, qq, vv):
            return spatial_apparent_mass(t, np.asarray(qq) + REFERENCE, p_run)

        def jacobian(mbs, t, item, qq, vv, f_q, f_v):
            qq = np.asarray(qq) + REFERENCE
            return spatial_jacobian(t, qq, np.asarray(vv), p_run, f_q, f_v)

        mbs.AddObject(
            ObjectGenericODE2(
                nodeNumbers=[n_p, n_b],
                massMatrix=np.zeros((14, 14)),
                forceUserFunction=forces,
                massMatrixUserFunction=mass,
                jacobianUserFunction=jacobian,
            )
        )
        if not self.elastic:
            self.sensor = mbs.AddSensor(
                SensorObject(
                    objectNumber=riser,
                    outputVariableType=exu.OutputVariableType.Force,
                    storeInternal=False,
                    writeToFile=False,
                )
            )
        mbs.Assemble()
        self.q0, self.v0 = q0 - REFERENCE, v0  # as the driver's states hold them

    def tune(self, ss, h: float, h_max: float) -> None:
        """Newton's relative tolerance for a run of steps h: the rigid riser's tension is the
        index-3 multiplier, whose error is the position residual over h², so the tolerance
        shrinks as (h/h_max)² over the opening's short steps, down to 1e-10."""
        scale = min(1.0, (h / h_max) ** 2)
        ss.timeIntegration.newton.relativeTolerance = max(self.tolerance * scale, 1e-10)

    def probe(self, t, q, v):
        return spatial_probe(t, np.asarray(q) + REFERENCE, np.asarray(v), self.p_run)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One raw row: the 14 coordinates, their rates and the riser tension (N), the
        constraint's force at the system's current state or the law at (q, v)."""
        q, v = np.asarray(q) + REFERENCE, np.asarray(v)
        if self.elastic:
            tension = spatial_tension(q, v, self.p)
        else:
            tension = float(self.mbs.GetSensorValues(self.sensor))
        return np.concatenate((q, v, [tension]))


def solve_spatial(backend, scenario, start, p: np.ndarray, settings, riser_law) -> RawSolution:
    """The spatial descent of ``exudyn`` (see the module docstring)."""
    from .driver import import_exudyn

    exu = import_exudyn()
    if settings.riser != "distance":
        raise BackendError(
            f'{backend.name}: riser = "{settings.riser}" is planar only (a spatial riser is '
            f'a distance constraint between two ball joints: use riser = "distance")'
        )
    model = SpatialModel(exu, start, p, settings, riser_law)
    model.tolerance = settings.spatial_newton_relative_tolerance
    ss = simulation_settings(exu, exu.DynamicSolverType.GeneralizedAlpha)
    newton = ss.timeIntegration.newton
    newton.relativeTolerance = settings.spatial_newton_relative_tolerance
    newton.absoluteTolerance = settings.newton_absolute_tolerance
    newton.maxIterations = settings.newton_max_iterations
    newton.modifiedNewtonJacUpdatePerStep = settings.jacobian_every_step
    # the Euler parameters' norm is an index-3 constraint of each body, elastic riser or not:
    # ρ∞ = spectral_radius (with the elastic riser's 0.99, Newton fails 2.9 s after the
    # opening of the crosswind opening case)
    ss.timeIntegration.generalizedAlpha.spectralRadius = settings.spectral_radius
    ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
    limits = Limits(
        max_energy=energy_ceiling(
            model.probe(start.time, model.q0, model.v0)[3], start, p, scenario
        ),
        max_drift=settings.max_drift if not model.elastic else math.inf,
    )
    resolution = Resolution.of_settings(start.time, p, scenario.simulation, settings)
    run = Driver(
        backend.name,
        model,
        exu,
        ss,
        exu.MainSolverImplicitSecondOrder,
        start,
        scenario.simulation,
        resolution,
        limits,
    ).descend()
    origin = np.concatenate((model.origin, [0.0] * 4, model.origin, [0.0] * 4))

    def channels_of(rows: np.ndarray) -> dict[str, np.ndarray]:
        t = np.ascontiguousarray(rows[:, 0])
        q = np.ascontiguousarray(rows[:, 1:15]) + origin
        v = np.ascontiguousarray(rows[:, 15:29])
        out, riser, drift, backwards = spatial_rows(t, q, v, p)
        if backwards >= 0:
            raise backwards_flight_error(backend.name, t[backwards])
        check_quaternion_drift(backend.name, t, drift, settings.max_quaternion_drift)
        return {
            "t": t,
            "r_p": out[:, 0:3],
            "v_p": out[:, 3:6],
            "q_p": out[:, 6:10],
            "omega_p": out[:, 10:13],
            "r_b": out[:, 13:16],
            "v_b": out[:, 16:19],
            "q_b": out[:, 19:23],
            "omega_b": out[:, 23:26],
            "tension": rows[:, 29],
            "riser_length": riser[:, 0],
            "riser_rate": riser[:, 1],
            "work": rows[:, 30],
            "quaternion_drift": drift,
        }

    channels = channels_of(run.rows)
    run.stats["quaternion_drift_max"] = float(np.max(channels["quaternion_drift"]))
    return RawSolution(
        channels=channels,
        reached_stop=run.reached_stop,
        stats=run.stats,
        events=run.events,
        fine=run.fine,
        rows_at=lambda t_end, step: channels_of(run.rows_at(t_end, step)),
    )
