"""``exudyn-tree`` in three dimensions (MODEL.md §11.6): the chain as an Exudyn
``ObjectKinematicTree`` whose two ball joints are three revolute joints each.

The joints, parents before children (each joint's frame is its parent link's, moved by a
constant offset and turned by a constant rotation; the joint slides or turns its link along or
about one local axis: Exudyn's convention):

- q0–q2, PrismaticX, Y, Z: P's CM (x, y, z), world axes (massless links);
- q3, RevoluteZ (the constant rotation: the line of fire's frame F, F.x = h(ψ), F.y = ŷ,
  F.z = F.x × F.y): a_p;
- q4, RevoluteY: b_p, P's axis out of F's vertical plane (its tilt);
- q5, RevoluteX: c_p, P's spin angle; the link is P (mass mp, inertia diag(I_ax, J, J));
- q6, RevoluteZ at C, lp along P's axis, child of q4 (P's frame before its spin, so that the
  riser does not turn with P's spin; massless): a_c;
- q7, RevoluteY: b_c, the riser's frame, x along ê (massless);
- (q8, PrismaticX: the elastic riser's length d, massless; MODEL.md §10.2);
- the last three, RevoluteZ, Y, X at A, lc (or d) along the riser: a_b, b_b, c_b; the last
  link is B (mass mb, inertia diag(I_ax, J, J), CM lb along its axis).

11 coordinates for the rigid riser, 12 for the elastic one, as MODEL.md §11.1 counts them.
In the plane (ψ = 0) a_p = −φp, a_c = φp − φc, a_b = φc − φb and every other angle but the
spins is 0: the planar tree's joints exactly.

**Singularity.** Each z–y–x triple (and the riser's z–y pair) is singular where its middle
angle is ±90° (the z and x joint axes in line: the tree's mass matrix loses rank): P's axis
along ±F.z (horizontal, square to the line of fire, as the ``symbolic`` model's angles), the
riser square to P's axis, B's axis square to the riser.  The run stops with a one-line
:class:`~crosscheck.errors.BackendError` naming the angle and the time when one comes within
90° − :data:`MAX_TILT_DEG` = 10° of it (the step's end is checked, and the deployment).  On
the crosswind cases b_p stays below 5.7°, b_c below 0.16° and b_b below 0.51° over the whole
descent (the run's ``max_tilt_deg`` statistic; newton's axes give the same): a margin of 74°
or more.

Loads and apparent mass as in the plane (:mod:`.tree`): an ``ObjectGenericODE2`` on the
tree's node adds, through the shared spatial physics (:mod:`.tree_spatial_kernels`), the
apparent mass J_vᵀ M_a J_v + J_ωᵀ I_a J_ω of P to the mass matrix and the loads, the
Kirchhoff terms, the apparent mass's velocity-product inertia and the elastic riser's −T on
d to the right-hand side; the tree has its own mass matrix, gyroscopic and Coriolis terms and
weight.  The stepping, events and samples are the planar driver's (:mod:`.driver`); the
rigid riser's tension from B's Newton equation with a_b from q̈ = M⁻¹ f (Exudyn's M and f).

**Accuracy** (RK44 at its default 2.5 ms, against newton on the crosswind case): B's position
to 2e-8 m, the tension to 3e-9 of its peak, B's spin to 5e-10; P's α_t to 1.1e-5 rad only:
P pitches against the riser in a lightly damped 44 Hz mode (ω·h = 0.69) that the fixed step
carries out of phase (RK67, weakly unstable there, to 1.7e-4 rad; DOPRI5 at its default
tolerances to 1.6e-6 rad).  ω·e is no coordinate of the tree: with every load on and the
bodies tumbling it is kept to RK44's truncation error (fourth order in the step).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import BackendError
from ...physics import params as P
from ...physics.frames import rotation_matrix
from ..base import RawSolution
from ..spatial_columns import backwards_flight_error
from . import tree_spatial_kernels as K
from .driver import Driver, Limits, explicit_resolution, import_exudyn, simulation_settings

#: the largest middle angle |b| of a z–y–x triple before the run stops (at 90° the joints are
#: singular; up to 80° the joint rates are at most 1/cos 80° = 5.8 times the angular velocity)
MAX_TILT_DEG = 80.0
TILT_NAMES = (
    "the parachute's axis (the angle b_p from the vertical plane of the line of fire)",
    "the riser (its angle b_c from the parachute's axis)",
    "the projectile's axis (its angle b_b from the riser)",
)


def line_of_fire(p: np.ndarray) -> np.ndarray:
    """F (body → world): the rotation about y by −ψ, F.x = h(ψ) = (cos ψ, 0, sin ψ)."""
    c, s = math.cos(p[P.AZIMUTH]), math.sin(p[P.AZIMUTH])
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def layout(p: np.ndarray, elastic: bool):
    """(kinds, parents, offsets, turns, masses, inertias, coms) of the chain (module table)."""
    J = K
    kinds = [J.PRISMATIC_X, J.PRISMATIC_Y, J.PRISMATIC_Z, J.REVOLUTE_Z, J.REVOLUTE_Y]
    kinds += [J.REVOLUTE_X, J.REVOLUTE_Z, J.REVOLUTE_Y]
    parents = [-1, 0, 1, 2, 3, 4, 4, 6]
    offsets = [[0.0, 0.0, 0.0]] * 6 + [[p[P.LP], 0.0, 0.0], [0.0, 0.0, 0.0]]
    if elastic:
        kinds.append(J.PRISMATIC_X)
        parents.append(7)
        offsets.append([0.0, 0.0, 0.0])
    first_b = len(kinds)
    kinds += [J.REVOLUTE_Z, J.REVOLUTE_Y, J.REVOLUTE_X]
    parents += [first_b - 1, first_b, first_b + 1]
    offsets += [[0.0 if elastic else p[P.LC], 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    n = len(kinds)
    turns = np.array([np.eye(3)] * n)
    turns[3] = line_of_fire(p)
    masses = np.zeros(n)
    inertias = np.zeros((n, 3, 3))
    coms = np.zeros((n, 3))
    masses[K.P_LINK] = p[P.MP]
    inertias[K.P_LINK] = np.diag([p[P.IAX_P], p[P.JP], p[P.JP]])
    masses[n - 1] = p[P.MB]
    inertias[n - 1] = np.diag([p[P.IAX_B], p[P.JB], p[P.JB]])
    coms[n - 1, 0] = p[P.LB]
    return (
        np.array(kinds, dtype=np.int64),
        np.array(parents, dtype=np.int64),
        np.array(offsets, dtype=float),
        turns,
        masses,
        inertias,
        coms,
    )


def _zyx(r: np.ndarray) -> tuple[float, float, float]:
    """(a, b, c) of r = R_z(a)·R_y(b)·R_x(c)."""
    return (
        math.atan2(r[1, 0], r[0, 0]),
        math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0])),
        math.atan2(r[2, 1], r[2, 2]),
    )


def _zy(f: np.ndarray) -> tuple[float, float]:
    """(a, b) with R_z(a)·R_y(b)·x̂ = f (a unit vector)."""
    return math.atan2(f[1], f[0]), math.atan2(-f[2], math.hypot(f[0], f[1]))


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(b: float) -> np.ndarray:
    c, s = math.cos(b), math.sin(b)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def joint_state3(start, p: np.ndarray, chain) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) of the tree at the deployment state ``start`` (a ``SpatialDeploymentState``).

    The angles from the bodies' rotations and the riser's direction, the rates by least
    squares from the bodies' CM velocities and angular velocities; both are checked against
    the state (the tree's joints must put the bodies where the state has them)."""
    kinds, parents, offsets, turns = chain[:4]
    elastic = p[P.ELASTIC] != 0.0
    r_p, r_b = rotation_matrix(start.q_p), rotation_matrix(start.q_b)
    e_p, e_b = r_p[:, 0], r_b[:, 0]
    chord = (start.r_b - p[P.LB] * e_b) - (start.r_p + p[P.LP] * e_p)
    d = float(np.linalg.norm(chord))
    a_p, b_p, c_p = _zyx(line_of_fire(p).T @ r_p)
    unspun = line_of_fire(p) @ _rz(a_p) @ _ry(b_p)
    a_c, b_c = _zy(unspun.T @ (chord / d))
    riser = unspun @ _rz(a_c) @ _ry(b_c)
    a_b, b_b, c_b = _zyx(riser.T @ r_b)
    q = [*start.r_p, a_p, b_p, c_p, a_c, b_c, *([d] if elastic else []), a_b, b_b, c_b]
    q = np.array(q, dtype=float)
    n = len(q)
    zero = np.zeros(n)
    state = K.bodies(q, zero, p, kinds, parents, offsets, turns)
    size = max(1.0, float(np.linalg.norm(start.r_b)))
    if np.linalg.norm(state[6] - start.r_b) > 1e-9 * size:
        raise BackendError(
            f"exudyn-tree: the deployment state is not consistent with the riser: B's CM at "
            f"{start.r_b} is not where the tree's joints put it, {state[6]}"
        )
    jvp, jwp, jvb, jwb = state[14:18]
    jac = np.vstack((jvp, jwp, jvb, jwb))
    target = np.concatenate((start.v_p, start.omega_p, start.v_b, start.omega_b))
    dq, *_ = np.linalg.lstsq(jac, target, rcond=None)
    scale = max(1.0, float(np.linalg.norm(target)))
    if np.linalg.norm(jac @ dq - target) > 1e-9 * scale:
        raise BackendError(
            "exudyn-tree: the deployment velocities are not consistent with the riser "
            f"(residual {np.linalg.norm(jac @ dq - target):.3g} m/s)"
        )
    return q, dq


def tilt_error(t: float, k: int, angle: float, name: str = "exudyn-tree") -> BackendError:
    """The one-line refusal of an attitude near the joints' singularity."""
    return BackendError(
        f"{name}: {TILT_NAMES[k]} comes within {90.0 - math.degrees(abs(angle)):.3g}° of "
        f"90° at t = {t:.6g} s, where the tree's z-y-x revolute joints are singular; it "
        f"stops {90.0 - MAX_TILT_DEG:g}° before (newton has no such limit)"
    )


def check_tilts(t: float, tilts, name: str = "exudyn-tree") -> None:
    """Raise :func:`tilt_error` for the first tilt angle beyond :data:`MAX_TILT_DEG`."""
    limit = math.cos(math.radians(MAX_TILT_DEG))
    for k, angle in enumerate(tilts):
        if not math.cos(angle) > limit:
            raise tilt_error(t, k, angle, name)


def energy_ceiling3(h0: float, start, p: np.ndarray, scenario) -> float:
    """:func:`.driver.energy_ceiling` in three dimensions: h beyond it is a runaway."""
    m = p[P.MP] + p[P.MB]
    kinetic = 0.5 * m * float(start.v_b @ start.v_b)
    drop = max(start.r_p[1], start.r_b[1]) - scenario.simulation.stop_altitude
    return h0 + 2.0 * (kinetic + m * p[P.G] * drop) + 1.0


class SpatialTreeModel:
    """The assembled spatial kinematic tree and how to read it (see :class:`.Driver`)."""

    def __init__(self, exu, start, p: np.ndarray, name: str = "exudyn-tree"):
        from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, ObjectKinematicTree

        self.name = name
        self.p = p
        self.p_run = p.copy()  # what the user functions read; the driver sets it per run
        p_run = self.p_run
        elastic = p[P.ELASTIC] != 0.0
        chain = layout(p, elastic)
        kinds, parents, offsets, turns, masses, inertias, coms = chain
        self.chain = chain[:4]
        n = self.n = len(kinds)
        self.tension_column = 2 * n  # in a sample row: q (n), v (n), tension, transverse
        q0, v0 = joint_state3(start, p, chain)
        self.q0, self.v0 = q0, v0
        check_tilts(start.time, (q0[K.P_TILT], q0[K.RISER_TILT], q0[n - 2]), name)
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        node = mbs.AddNode(
            NodeGenericODE2(
                referenceCoordinates=[0.0] * n,
                initialCoordinates=q0.tolist(),
                initialCoordinates_t=v0.tolist(),
                numberOfODE2Coordinates=n,
            )
        )
        types = [getattr(exu.JointType, _JOINT_NAMES[k]) for k in kinds]
        self.tree = mbs.AddObject(
            ObjectKinematicTree(
                nodeNumber=node,
                jointTypes=types,
                linkParents=parents.tolist(),
                jointTransformations=exu.Matrix3DList(list(turns)),
                jointOffsets=exu.Vector3DList(offsets.tolist()),
                linkInertiasCOM=exu.Matrix3DList(list(inertias)),
                linkCOMs=exu.Vector3DList(coms.tolist()),
                linkMasses=masses.tolist(),
                gravity=[0.0, -p[P.G], 0.0],
            )
        )

        chain_ = self.chain
        last: list = [None, None, None, None, None]  # (t, q, v, p_run) and the terms there

        def terms(t, qq, vv):
            """M_add and Q at (t, q, v), computed once for the two user functions (and again
            when the driver has set another run's parameters: a breakpoint's, a switch's
            first evaluation is at the state the previous run ended in)."""
            key = p_run.tobytes()
            if last[0] != t or last[1] != qq or last[2] != vv or last[3] != key:
                q, v = np.asarray(qq), np.asarray(vv)
                last[:] = t, list(qq), list(vv), key, K.tree_terms3(t, q, v, p_run, *chain_)
            return last[4]

        def forces(mbs, t, item, qq, vv):
            return terms(t, qq, vv)[1]

        def mass(mbs, t, item, qq, vv):
            return terms(t, qq, vv)[0]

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
        pr = K.tree_probe3(t, np.asarray(q), np.asarray(v), self.p_run, *self.chain)
        check_tilts(t, pr[14:17], self.name)
        return pr

    def sample_state(self, t, q, v, a) -> np.ndarray:
        """One raw row: joint coordinates, rates, tension and transverse force (N)."""
        q, v = np.asarray(q), np.asarray(v)
        tension, transverse = K.tree_riser_force3(t, q, v, np.asarray(a), self.p, *self.chain)
        return np.concatenate((q, v, [tension, transverse]))

    def sample(self, t, q, v) -> np.ndarray:
        return self.sample_state(t, q, v, self.accelerations())

    def start_evaluator(self, exu, ss) -> None:
        """A second explicit solver on the same system for q̈ at the samples (:mod:`.tree`)."""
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

    def channels_of(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The spatial raw channels of the driver's rows (time, q, v, tension, transverse, W)."""
        n = self.n
        t = np.ascontiguousarray(rows[:, 0])
        qs = np.ascontiguousarray(rows[:, 1 : 1 + n])
        vs = np.ascontiguousarray(rows[:, 1 + n : 1 + 2 * n])
        r_p, v_p, q_p, w_p, r_b, v_b, q_b, w_b, d, d_dot, backwards = K.tree_channels3(
            t, qs, vs, self.p, *self.chain
        )
        if backwards >= 0:
            raise backwards_flight_error(self.name, t[backwards])
        return {
            "t": t,
            "r_p": r_p,
            "v_p": v_p,
            "q_p": q_p,
            "omega_p": w_p,
            "r_b": r_b,
            "v_b": v_b,
            "q_b": q_b,
            "omega_b": w_b,
            "tension": rows[:, 1 + 2 * n],
            "riser_length": d,
            "riser_rate": d_dot,
            "work": rows[:, 3 + 2 * n],
            "transverse_force": rows[:, 2 + 2 * n],
        }


_JOINT_NAMES = {
    K.PRISMATIC_X: "PrismaticX",
    K.PRISMATIC_Y: "PrismaticY",
    K.PRISMATIC_Z: "PrismaticZ",
    K.REVOLUTE_X: "RevoluteX",
    K.REVOLUTE_Y: "RevoluteY",
    K.REVOLUTE_Z: "RevoluteZ",
}


def prepare_spatial(start, p: np.ndarray) -> None:
    """Compile (or load) the kernels at the deployment state, off the clock."""
    import_exudyn()
    chain = layout(p, p[P.ELASTIC] != 0.0)
    q, v = joint_state3(start, p, chain)
    c = chain[:4]
    K.tree_terms3(start.time, q, v, p, *c)
    K.tree_probe3(start.time, q, v, p, *c)
    K.tree_riser_force3(start.time, q, v, v, p, *c)
    K.tree_channels3(np.array([start.time]), q[None, :], v[None, :], p, *c)


def solve_spatial(name: str, scenario, start, p: np.ndarray, settings, stability) -> RawSolution:
    """The spatial descent from ``start`` with the planar tree's settings (RK44, RK67 at
    fixed steps, DOPRI5) and the planar driver; ``stability`` the fixed-step methods'
    stability regions (:data:`.tree.STABILITY`)."""
    exu = import_exudyn()
    model = SpatialTreeModel(exu, start, p, name)
    ss = simulation_settings(exu, getattr(exu.DynamicSolverType, settings.integrator))
    ti = ss.timeIntegration
    adaptive = settings.integrator == "DOPRI5"
    ti.explicit.computeEndOfStepAccelerations = adaptive
    ti.automaticStepSize = adaptive
    ti.relativeTolerance, ti.absoluteTolerance = settings.rtol, settings.atol
    ti.startTime, ti.endTime, ti.numberOfSteps = start.time, start.time + 1.0, 1
    model.start_evaluator(exu, ss)
    h0 = model.probe(start.time, model.q0, model.v0)[3]
    limits = Limits(max_energy=energy_ceiling3(h0, start, p, scenario))
    resolution = explicit_resolution(name, start, p, scenario.simulation, settings, stability)
    run = Driver(
        name,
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
    tilts = np.degrees(np.abs(run.rows[:, 1 + np.array([K.P_TILT, K.RISER_TILT, n - 2])]))
    stats = dict(run.stats)  # the largest middle angles at the samples (the refusal: 80°)
    stats["max_tilt_deg"] = dict(
        zip(("b_p", "b_c", "b_b"), np.max(tilts, axis=0).tolist(), strict=True)
    )
    return RawSolution(
        channels=model.channels_of(run.rows),
        reached_stop=run.reached_stop,
        stats=stats,
        events=run.events,
        fine=run.fine,
        rows_at=lambda t_end, step: model.channels_of(run.rows_at(t_end, step)),
    )
