"""The ``mujoco`` backend in three dimensions (MODEL.md §11.6): free bodies, the riser tendon,
the loads and the apparent mass through ``mjcb_passive`` at every RK4 stage.

Bodies.  P and B each on a free joint, in the model's own world frame (x and z horizontal, y
up: MuJoCo's gravity is set to −g ŷ, so no axis is mapped).  The body frame is the model's:
its x axis is the body's axis e, its inertia about the CM diag(I_ax, J, J).  A free joint's
qpos is the CM position and the unit quaternion (w, x, y, z), body → world, which is
:mod:`crosscheck.physics.frames`' convention (``tests/test_mujoco_spatial.py`` checks
MuJoCo's ``xmat`` against :func:`~crosscheck.physics.frames.rotation_matrix`); its qvel is the
CM velocity in world axes and the angular velocity in *body* axes, so a world moment M is the
generalized force Rᵀ M on the rotational dofs and ω = R·qvel[3:6].  MuJoCo integrates the
quaternion on the unit sphere (``mj_integratePos`` normalises it), so its norm drifts by
round-off only; the largest | |q| − 1 | is the ``quaternion_drift`` channel, limited to
``max_quaternion_drift``.

Riser.  As in the plane (:mod:`.model`): a spatial tendon between the sites C = r_p + lp e_p
and A = r_b − lb e_b, its length |A − C| and Jacobian MuJoCo's own; the rigid riser an
equality on the tendon (the same solref/solimp), its tension −efc_force; the elastic riser
the shared :func:`~crosscheck.physics.riser.elastic_tension` of the tendon's length and rate
applied as −T·J_tendon.  The tendon transmits no moment about either site: the ball joints.

Loads.  Gravity is MuJoCo's; every other load is the shared spatial physics', evaluated in
``mjcb_passive`` (:func:`spatial_stage_forces`): :func:`~crosscheck.physics.spatial_loads.
parachute_loads3_from`, :func:`~crosscheck.physics.spatial_loads.projectile_aero3`, the wind
of :mod:`~crosscheck.physics.spatial_wind`, and the apparent mass's Kirchhoff force and
moment of :func:`~crosscheck.physics.spatial_apparent_mass.kirchhoff_terms3_from`.

Apparent mass (approximate, declared as such; measured in ``tests/test_mujoco_spatial.py``).

- Rotation: exact up to the renewal.  I_a = a66 (I − e eᵀ) is diag(0, a66, a66) in P's body
  axes, and the free joint's rotational dofs are the body-axis angular velocity, so
  ``dof_armature`` = (0, a66, a66) on them is I_a itself in the mass matrix.  Armature adds
  no bias force (MuJoCo's RNE takes the bodies' inertias only: checked in the tests), so the
  rotating tensor's −ω × (I_a ω), the inflation's −ȧ66 ω_⊥ and the Munk moment come through
  the passive force: they are exactly kirchhoff_terms3's moment, and P's own −ω × (I_p ω)
  is MuJoCo's.  The armature is renewed as in the plane (when a66 has moved by more than
  10⁻³ of P's transverse inertia); in between, (a66 − a66_armature) times the estimated
  angular acceleration is the passive force's, as in the plane.
- Translation: M_a = a11 e eᵀ + a22 (I − e eᵀ) in world axes against the free joint's
  world-axis translational dofs; armature is per dof, so only its isotropic part can be held:
  a = max(a11, a22) on the three translational dofs, and the remainder (M_a − a I) v̇_p, of
  rank one ((a11 − a22) of the axis or the plane across it), is the passive force's with the
  acceleration estimated as in the plane (:mod:`.model`: the previous stages' accelerations
  extrapolated to the stage's time, O(h²); at a restart the first evaluation repeated to its
  fixed point, which contracts by |a11 − a22|/(mp + a) < 1).

Measured (``tests/test_mujoco_spatial.py``): P's angular acceleration at deployment is
newton's to 1.6e-12 (the constraint solver's tolerance) on a tumbling canopy with transverse
rates on both bodies, and off by a66/(J + a66) without the armature; the translational
equation at a restart holds to 1.6e-6 (0.036⁴, four evaluations); over 8.5 s of tumbling at
constant density the horizontal momentum, which only the remainder's estimate can move, is
kept to 4.8e-8 and the energy balance to 2.6e-8.  Against newton on the crosswind case the
run agrees to 2.2e-6 m and 1.0e-4 of the peak tension with the apparent mass, as without it
and as the planar model does; without the isotropic armature it is off by 3.3e-2 m, without
the remainder by 1.2e-3 m.

The soft constraint in three dimensions.  MuJoCo's constraint acceleration is J·q̈: the
velocity-product term J̇·q̇ of the tendon's length (the joints' relative centripetal
acceleration, |v_⊥|²/d and ω × (ω × r) at C and A) is not in its reference, so under rotation
the riser's length error settles where k·r makes up for it (2.6e-5 m on the tumbling case,
at the default τ = 2 ms) and the tension follows it with the reference's lag: at deployment
it is the hard tension less μ·J̇q̇ (−0.045 N against newton's 0.642 N on the tumbling case,
whose tension is a centripetal 1.3 N at most), and after 0.1 s it follows within 6 % of the
peak (0.9 % at τ = 1 ms with h = 0.25 ms).  On the crosswind case (B's spin about its axis
does not move A; P's and B's transverse rates are slow) this is below the impedance's 1 − d
at deployment.  ``benchmarks/mujoco_softness.py --spatial`` and ``--tumbling`` measure both.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...physics import params as P
from ...physics.apparent_mass import apparent_mass_at
from ...physics.atmosphere import density
from ...physics.frames import rotation_matrix
from ...physics.riser import elastic_tension
from ...physics.spatial_apparent_mass import apparent_energy3_from, kirchhoff_terms3_from
from ...physics.spatial_body import apply3, body_inertia
from ...physics.spatial_energy import power3_from
from ...physics.spatial_loads import flying_backwards, parachute_loads3_from, projectile_aero3
from ...physics.spatial_wind import relative_velocity3, wind3_tuples
from ..spatial_columns import backwards_flight_error, check_quaternion_drift
from .model import MujocoModel

# the kernel's scratch array ``w``: P's first-stage accelerations of the last step (6: the
# translational, then the body-axis rotational), P's armature (translational, transverse
# rotational), the first stage's elastic tension, the four stages' dh/dt, the extrapolation
# ratio, then the tendon Jacobian's column indices
W_A1, W_ARMATURE, W_TENSION, W_POWER, W_RATIO, W_COLUMNS = 0, 6, 8, 9, 13, 14
N_P = 6  # P's dofs
# qpos: r_p (3), q_p (4), r_b (3), q_b (4); qvel: v_p, ω_p (body axes), v_b, ω_b (body axes)
R_P, Q_P, R_B, Q_B = 0, 3, 7, 10
V_P, W_P, V_B, W_B = 0, 3, 6, 9
NQ, NV = 14, 12


@njit(cache=True)
def _to_world(r, x, at):
    """R·x[at : at + 3] (a body-axis vector to world axes)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[i, 0] * x[at] + r[i, 1] * x[at + 1] + r[i, 2] * x[at + 2]
    return out


@njit(cache=True)
def _add_to_body(r, v, qfrc, at):
    """qfrc[at : at + 3] += Rᵀ v (a world moment as the body-axis rotational dofs' force)."""
    for i in range(3):
        qfrc[at + i] += r[0, i] * v[0] + r[1, i] * v[1] + r[2, i] * v[2]


@njit(cache=True)
def spatial_stage_forces(stage, t, qpos, qvel, qacc, qfrc, length, rate, ten_j, p, w):
    """Add the shared loads of one evaluation to ``qfrc`` (MuJoCo's qfrc_passive), in three
    dimensions: the planar :func:`~.model.stage_forces` on the free joints' layout.

    ``stage`` 1–4 is the evaluation's place in the step; ``qacc`` holds the previous
    evaluation's accelerations, from which P's is estimated (:mod:`.model`).  ``w``: see
    ``W_*``; this evaluation's dh/dt is written to ``w[W_POWER + stage − 1]`` and, at stage 1,
    the elastic riser's tension to ``w[W_TENSION]``.
    """
    acc = np.empty(N_P)  # P's acceleration at this evaluation's time, estimated
    for i in range(N_P):
        acc[i] = qacc[i]
    if stage == 2:
        r = w[W_RATIO]
        for i in range(N_P):
            before = w[W_A1 + i]
            w[W_A1 + i] = acc[i]
            acc[i] = acc[i] + r * (acc[i] - before)
    elif stage == 4:
        for i in range(N_P):
            acc[i] = 2.0 * acc[i] - w[W_A1 + i]
    rot_p, rot_b = rotation_matrix(qpos[Q_P : Q_P + 4]), rotation_matrix(qpos[Q_B : Q_B + 4])
    e_p, e_b = rot_p[:, 0].copy(), rot_b[:, 0].copy()
    r_p, v_p, omega_p = qpos[R_P : R_P + 3], qvel[V_P : V_P + 3], _to_world(rot_p, qvel, W_P)
    r_b, v_b, omega_b = qpos[R_B : R_B + 3], qvel[V_B : V_B + 3], _to_world(rot_b, qvel, W_B)
    rho_p = density(r_p[1], p)
    wind_p, dw_dy, dw_dt = wind3_tuples(r_p, t, p)
    u_p = np.empty(3)
    for i in range(3):
        u_p[i] = v_p[i] - wind_p[i]
    coefficients = apparent_mass_at(t, rho_p, p)
    f_p, m_p = parachute_loads3_from(t, u_p, e_p, rho_p, p)
    m_axes, i_axes, k_force, k_moment = kirchhoff_terms3_from(
        v_p, u_p, e_p, omega_p, coefficients, dw_dy, dw_dt
    )
    _, dT_dt, frozen = apparent_energy3_from(
        r_p[1], v_p, e_p, omega_p, rho_p, coefficients, wind_p, dw_dt, p
    )
    wind_b = wind3_tuples(r_b, t, p)[0]
    u_b = np.empty(3)
    for i in range(3):
        u_b[i] = v_b[i] - wind_b[i]
    f_b, m_b = projectile_aero3(u_b, e_b, density(r_b[1], p), p)
    # the apparent mass that the armature does not hold, times the estimated acceleration:
    # M_a − a I in world axes; I_a − diag(0, a66', a66') in P's body axes
    arm, arm66 = w[W_ARMATURE], w[W_ARMATURE + 1]
    remainder = apply3(body_inertia(e_p, m_axes[0] - arm, m_axes[1] - arm), acc[0:3])
    moment_p = np.empty(3)
    for i in range(3):
        qfrc[V_P + i] += f_p[i] + k_force[i] - remainder[i]
        qfrc[V_B + i] += f_b[i]
        moment_p[i] = m_p[i] + k_moment[i]
    _add_to_body(rot_p, moment_p, qfrc, W_P)
    _add_to_body(rot_b, m_b, qfrc, W_B)
    qfrc[W_P] -= i_axes[0] * acc[3]  # about the axis: no apparent inertia, no armature
    qfrc[W_P + 1] -= (i_axes[1] - arm66) * acc[4]
    qfrc[W_P + 2] -= (i_axes[1] - arm66) * acc[5]
    d, d_dot, tension = length[0], rate[0], 0.0
    if p[P.ELASTIC] != 0.0:
        tension = elastic_tension(d, d_dot, p)
        for k in range(ten_j.shape[0]):
            qfrc[int(w[W_COLUMNS + k])] -= tension * ten_j[k]
    w[W_POWER + stage - 1] = power3_from(
        v_p, omega_p, f_p, m_p, v_b, omega_b, f_b, m_b, tension, d, d_dot, dT_dt, frozen, p
    )
    if stage == 1:
        w[W_TENSION] = tension


class SpatialMujocoModel(MujocoModel):
    """The planar :class:`~.model.MujocoModel` on two free joints (the module docstring):
    the same stepping, settling, armature renewal and bookkeeping, the spatial kernel."""

    Y_B, VY_B = R_B + 1, NQ + V_B + 1  # B's altitude and vertical velocity in state()
    SPATIAL = True
    W_A1, W_ARMATURE, W_TENSION, W_POWER, W_RATIO, W_COLUMNS = (
        W_A1,
        W_ARMATURE,
        W_TENSION,
        W_POWER,
        W_RATIO,
        W_COLUMNS,
    )
    N_HIST = N_P
    TRANSLATION_DOFS, ROTATION_DOFS = (V_P, V_P + 1, V_P + 2), (W_P + 1, W_P + 2)
    kernel = staticmethod(spatial_stage_forces)

    @staticmethod
    def initial_state(start) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of a :class:`~crosscheck.physics.spatial_deployment.
        SpatialDeploymentState` (the angular velocities turned to body axes)."""
        qpos = np.concatenate((start.r_p, start.q_p, start.r_b, start.q_b))
        omega_p = rotation_matrix(np.asarray(start.q_p, float)).T @ start.omega_p
        omega_b = rotation_matrix(np.asarray(start.q_b, float)).T @ start.omega_b
        qvel = np.concatenate((start.v_p, omega_p, start.v_b, omega_b))
        return qpos, qvel

    @staticmethod
    def speed_and_rate(state: np.ndarray) -> tuple[float, float]:
        """The larger CM speed (m/s) and the larger angular rate (rad/s) of the two bodies."""
        v = state[NQ:].tolist()  # floats: math.hypot is far cheaper than a numpy norm here
        return (
            max(math.hypot(*v[V_P : V_P + 3]), math.hypot(*v[V_B : V_B + 3])),
            max(math.hypot(*v[W_P : W_P + 3]), math.hypot(*v[W_B : W_B + 3])),
        )

    @staticmethod
    def speed_b(state: np.ndarray) -> float:
        """B's CM speed, m/s."""
        return math.hypot(*state[NQ + V_B : NQ + V_B + 3].tolist())


@njit(cache=True)
def world_rates(qpos, qvel):
    """(ω_p, ω_b, |q_p|, |q_b|) at each sample: the angular velocities in world axes (n, 3)
    and the quaternions' norms (n,)."""
    n = qpos.shape[0]
    omega_p, omega_b = np.empty((n, 3)), np.empty((n, 3))
    norm_p, norm_b = np.empty(n), np.empty(n)
    for k in range(n):
        q_p, q_b = qpos[k, Q_P : Q_P + 4], qpos[k, Q_B : Q_B + 4]
        omega_p[k] = _to_world(rotation_matrix(q_p), qvel[k], W_P)
        omega_b[k] = _to_world(rotation_matrix(q_b), qvel[k], W_B)
        norm_p[k] = np.sqrt(np.sum(q_p * q_p))
        norm_b[k] = np.sqrt(np.sum(q_b * q_b))
    return omega_p, omega_b, norm_p, norm_b


@njit(cache=True)
def backwards_at(t, qpos, qvel, p) -> int:
    """The first sample where a body flies backwards along its axis (α_t = π exactly,
    MODEL.md §11.3), or −1."""
    for k in range(qpos.shape[0]):
        e_p = rotation_matrix(qpos[k, Q_P : Q_P + 4])[:, 0].copy()
        e_b = rotation_matrix(qpos[k, Q_B : Q_B + 4])[:, 0].copy()
        u_p = relative_velocity3(qvel[k, V_P : V_P + 3].copy(), qpos[k, R_P : R_P + 3], t[k], p)
        u_b = relative_velocity3(qvel[k, V_B : V_B + 3].copy(), qpos[k, R_B : R_B + 3], t[k], p)
        if flying_backwards(u_p, e_p) or flying_backwards(u_b, e_b):
            return k
    return -1


def spatial_channels(rows: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """The spatial raw channels (base.py's contract) of the driver's rows: t, qpos (14),
    qvel (12), tension, work, d, ḋ; the quaternions normalised, their largest norm error
    per sample as ``quaternion_drift``."""
    qpos, qvel = rows[:, 1 : 1 + NQ], rows[:, 1 + NQ : 1 + NQ + NV]
    omega_p, omega_b, norm_p, norm_b = world_rates(
        np.ascontiguousarray(qpos), np.ascontiguousarray(qvel)
    )
    after = 1 + NQ + NV
    return {
        "t": rows[:, 0],
        "r_p": qpos[:, R_P : R_P + 3],
        "v_p": qvel[:, V_P : V_P + 3],
        "q_p": qpos[:, Q_P : Q_P + 4] / norm_p[:, None],
        "omega_p": omega_p,
        "r_b": qpos[:, R_B : R_B + 3],
        "v_b": qvel[:, V_B : V_B + 3],
        "q_b": qpos[:, Q_B : Q_B + 4] / norm_b[:, None],
        "omega_b": omega_b,
        "tension": rows[:, after],
        "work": rows[:, after + 1],
        "riser_length": rows[:, after + 2],
        "riser_rate": rows[:, after + 3],
        "quaternion_drift": np.maximum(np.abs(norm_p - 1.0), np.abs(norm_b - 1.0)),
    }


def check_samples(name: str, channels: dict, rows: np.ndarray, p, limit: float) -> float:
    """Fail in one line on a quaternion's norm beyond ``limit`` or a body flying backwards
    along its axis at a sample; returns the largest norm error."""
    worst = check_quaternion_drift(name, rows[:, 0], channels["quaternion_drift"], limit)
    qpos = np.ascontiguousarray(rows[:, 1 : 1 + NQ])
    qvel = np.ascontiguousarray(rows[:, 1 + NQ : 1 + NQ + NV])
    backwards = backwards_at(np.ascontiguousarray(rows[:, 0]), qpos, qvel, p)
    if backwards >= 0:
        raise backwards_flight_error(name, rows[backwards, 0])
    return worst


def spatial_precompile(start, p: np.ndarray) -> None:
    """Load (or compile) the kernels at the deployment state, outside the run's wall time."""
    qpos, qvel = SpatialMujocoModel.initial_state(start)
    rows = np.concatenate(([start.time], qpos, qvel, [0.0, 0.0, start.d, start.d_dot]))[None]
    w = np.zeros(W_COLUMNS + NV)
    w[W_COLUMNS:] = np.arange(NV)
    one, zero = np.ones(1), np.zeros(NV)
    spatial_stage_forces(1, start.time, qpos, qvel, zero.copy(), zero.copy(), one, one, zero, p, w)
    check_samples("mujoco", spatial_channels(rows, p), rows, p, np.inf)
