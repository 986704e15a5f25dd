"""The MuJoCo model of the ``mujoco`` backend and its per-stage loads (MODEL.md §6).

Bodies.  P (parachute) and B (projectile) are two bodies in MuJoCo's x–z plane, each on three
joints: a slide along world x, a slide along world z and a hinge about world y, all anchored at
the body's CM.  The model's altitude y is MuJoCo's z.  A hinge about +y by the angle θ turns
the body's x axis to (cos θ, 0, −sin θ), which is e(φ) = (cos φ, −sin φ) of MODEL.md §1 with
φ = θ: the hinge angle *is* the clockwise angle φ.  The out-of-plane axis of the model,
x × y, is MuJoCo's −y, so a counter-clockwise moment M is the hinge torque −M (the generalized
force of a clockwise angle, MODEL.md §3).  The slides are world-aligned and anchored at the CM,
so their generalized forces are the force's components.  qpos = (xp, yp, φp, xb, yb, φb), and
qpos0 = 0 puts both CMs at the origin (no contacts are computed: there are no geoms).

Riser.  A spatial tendon between the site C = r_p + lp e(φp) on P and A = r_b − lb e(φb) on B:
its length is |A − C| and its Jacobian is MuJoCo's own.  The rigid riser is an equality
constraint on that tendon (MuJoCo 4.x has no distance equality).  The equality holds
L − L(qpos0) = polycoef[0], an offset from the tendon's length at qpos0 (lp + lb here), so
polycoef[0] = lc − L(qpos0) is written after compiling.  The constraint is soft: its
reference acceleration is −b ṙ − k r with (k, b) from ``solref`` = (time constant, damping
ratio) and its impedance d from ``solimp``; ``diagexact`` makes the impedance use the exact
diagonal of J M⁻¹ Jᵀ rather than one frozen at qpos0.  The tension is −efc_force of the
equality's row (MuJoCo's sign: negative pulls).  The elastic riser (MODEL.md §10.2) has no
constraint: the shared law :func:`~crosscheck.physics.riser.elastic_tension` of the tendon's
length and rate gives T, applied as the generalized force −T·J_tendon (MuJoCo's own
``springlength="0 L"`` cable is a smoothed pull-only spring since 4.1, not this law).

Loads.  Every load comes from the shared physics through ``mjcb_passive``, which MuJoCo calls
in every evaluation of the dynamics, so in each of RK4's four stages
(:func:`stage_forces`).  Gravity on mp and mb is MuJoCo's.

Apparent mass (approximate, declared as such).  P's translational inertia is mp I + M_a(φp),
M_a = a11 e eᵀ + a22 n nᵀ, which a MuJoCo body cannot hold: its mass is a scalar, armature is
per joint (slide x and slide z get the same), tendon and actuator armature add ½ a L̇² of a
length L(q), and the surge velocity v·e is not the rate of any length (it is not
integrable).  So:

- the isotropic part a I, a = max(a11, a22) (a11 for the paper's canopy: the axis, along
  which the riser's impulsive load at deployment and the opening load act), is the armature
  of P's two slides and a66 that of its hinge.  Armature has no weight.  ``dof_armature``
  takes effect only through ``mj_setConst``, which overwrites the MjData it is given, so a
  scratch MjData is passed; it is renewed at the start of a step when a or a66 has moved by
  more than 10⁻³ of P's inertia (density and inflation);
- the remainder, (M_a − a_step I) v̇p and (a66 − a66_step) φ̈p, is applied as a passive force
  with an estimate of the acceleration, since MuJoCo calls the callback before it solves for
  the accelerations: in each RK4 stage the previous stages' accelerations extrapolated to the
  stage's time (stage 1: the previous step's stage 4, same time; stage 2: stage 1 extrapolated
  with the previous step's stage 1; stage 3: stage 2, same time; stage 4: 2·a3 − a1), an
  O(h²) error.  At a restart (deployment, a breakpoint, a riser switch) the first evaluation
  is repeated until the estimate is its own result: a fixed point that contracts by
  |a11 − a22|/(mp + a) < 1 whatever the masses, because a is the larger coefficient (3 % for
  the paper's canopy).  Measured, the approximation is below the soft constraint's error
  (the paper's case agrees with lagrange to 2.2e-6 m with it and 2.3e-6 m without apparent
  mass; the tumbling case keeps its momentum to 1.8e-8).
- The velocity terms (−Ṁ_a u, the Munk moment, the inflation's and the wind's terms) are the
  shared :func:`~crosscheck.physics.loads.parachute_dynamics`'s, with the full M_a.

Editing MuJoCo's mass matrix from the callback would be exact, but the factor, the island
copies and the solver's metric are internal to the engine and change between versions (4.x
removed ``qM``); an extra body on a slider along n has T depending on its offset (a
centrifugal coupling) and is exact only at zero offset; a Runge–Kutta loop of our own around
repeated ``mj_forward`` calls would be exact but would no longer be MuJoCo's integrator.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit

from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass
from ...physics.energy import PowerTerms, power_from
from ...physics.loads import parachute_dynamics, projectile_loads
from ...physics.riser import elastic_tension

RESTART_ITERATIONS = 4  # evaluations of the first stage after a restart (fixed point)
# P's armature is renewed when a11 or a66 has moved by more than this fraction of P's mass or
# moment of inertia (the corrected remainder carries the difference in between)
ARMATURE_TOLERANCE = 1e-3
_CALLBACK_LOCK = threading.Lock()  # mjcb_passive is one global of the MuJoCo library


def import_mujoco():
    """The mujoco module (imported on first use: it is heavy)."""
    import mujoco

    return mujoco


def _num(x) -> str:
    """A number as MJCF text, exactly (the shortest repr of the double)."""
    return repr(float(x))


def model_xml(
    p: np.ndarray,
    integrator: str,
    timestep: float,
    solref,
    solimp,
    exact_diagonal,
    spatial: bool = False,
):
    """The MJCF text of the two bodies and the riser (the equality only for the rigid riser).

    ``solref`` = (time constant s, damping ratio), ``solimp`` the constant impedance d.
    ``spatial``: each body on a free joint in the model's own world (y up, gravity along −y,
    inertia diag(I_ax, J, J) about the body's x axis, :mod:`.spatial_model`), instead of the
    planar joints in MuJoCo's x–z plane.
    """
    elastic = p[P.ELASTIC] != 0.0
    solref, solimp, timestep = tuple(map(_num, solref)), _num(solimp), _num(timestep)
    equality = (
        ""
        if elastic
        else (
            '<equality><tendon name="riser_length" tendon1="riser" polycoef="0 0 0 0 0" '
            f'solref="{solref[0]} {solref[1]}" '
            f'solimp="{solimp} {solimp} 0.001 0.5 2"/></equality>'
        )
    )
    flags = 'contact="disable" energy="disable"'
    if exact_diagonal:
        flags += ' diagexact="enable"'

    def body(name, mass, axial, inertia, site, offset):
        mass, axial, inertia, offset = _num(mass), _num(axial), _num(inertia), _num(offset)
        joints = (
            f'<freejoint name="{name}_free"/>'
            if spatial
            else (
                f'<joint name="{name}_x" type="slide" axis="1 0 0"/>'
                f'<joint name="{name}_z" type="slide" axis="0 0 1"/>'
                f'<joint name="{name}_phi" type="hinge" axis="0 1 0"/>'
            )
        )
        return (
            f'<body name="{name}">{joints}'
            f'<inertial pos="0 0 0" mass="{mass}" '
            f'diaginertia="{axial} {inertia} {inertia}"/>'
            f'<site name="{site}" pos="{offset} 0 0"/>'
            "</body>"
        )

    g = _num(-p[P.G])
    gravity = f"0 {g} 0" if spatial else f"0 0 {g}"
    axial_p, axial_b = (p[P.IAX_P], p[P.IAX_B]) if spatial else (p[P.JP], p[P.JB])
    return (
        '<mujoco model="parachute_projectile">'
        '<compiler inertiafromgeom="false"/>'
        f'<option timestep="{timestep}" integrator="{integrator}" '
        f'gravity="{gravity}" solver="Newton" tolerance="1e-12" iterations="50">'
        f"<flag {flags}/></option>"
        "<worldbody>"
        + body("parachute", p[P.MP], axial_p, p[P.JP], "confluence", p[P.LP])
        + body("projectile", p[P.MB], axial_b, p[P.JB], "attachment", -p[P.LB])
        + "</worldbody>"
        '<tendon><spatial name="riser"><site site="confluence"/><site site="attachment"/>'
        "</spatial></tendon>" + equality + "</mujoco>"
    )


# the kernel's scratch array ``w``: P's first-stage acceleration of the last step (3), P's
# armature (slides, hinge), the first stage's elastic tension, the four stages' dh/dt, the
# extrapolation ratio, then the tendon Jacobian's column indices
W_A1, W_ARMATURE, W_TENSION, W_POWER, W_RATIO, W_COLUMNS = 0, 3, 5, 6, 10, 11


@njit(cache=True)
def stage_forces(stage, t, qpos, qvel, qacc, qfrc, length, rate, ten_j, p, w):
    """Add the shared loads of one evaluation to ``qfrc`` (MuJoCo's qfrc_passive).

    ``stage`` 1–4 is the evaluation's place in the step (1: the ``mj_forward`` at its start;
    2–4: RK4's stages); ``qacc`` holds the previous evaluation's accelerations.  ``w`` is the
    scratch array (``W_*``): the first stage's accelerations of the last step (updated here),
    the extrapolation ratio (h/2)/h_previous (0 after a restart: no extrapolation across a
    jump), P's armature (the slides', the hinge's); this evaluation's dh/dt (W) is written to
    ``w[W_POWER + stage − 1]`` and, at stage 1, the elastic riser's tension (N) to
    ``w[W_TENSION]``.
    """
    # P's acceleration at this evaluation's time, estimated (see the module docstring)
    ax, ay, aphi = qacc[0], qacc[1], qacc[2]
    if stage == 2:
        r = w[W_RATIO]
        bx, by, bphi = w[W_A1], w[W_A1 + 1], w[W_A1 + 2]
        w[W_A1], w[W_A1 + 1], w[W_A1 + 2] = ax, ay, aphi
        ax, ay, aphi = ax + r * (ax - bx), ay + r * (ay - by), aphi + r * (aphi - bphi)
    elif stage == 4:
        ax, ay, aphi = 2.0 * ax - w[W_A1], 2.0 * ay - w[W_A1 + 1], 2.0 * aphi - w[W_A1 + 2]
    yp, vxp, vyp, php, dphp = qpos[1], qvel[0], qvel[1], qpos[2], qvel[2]
    fpx, fpy, mzp, mxx, mxy, myy, a66, kx, ky, kz, dT_dt, frozen = parachute_dynamics(
        t, yp, vxp, vyp, php, dphp, p
    )
    # the apparent mass that the armature does not hold, times the estimated acceleration
    arm, arm66 = w[W_ARMATURE], w[W_ARMATURE + 1]
    rxx, ryy, rr = mxx - arm, myy - arm, a66 - arm66
    qfrc[0] += fpx + kx - (rxx * ax + mxy * ay)
    qfrc[1] += fpy + ky - (mxy * ax + ryy * ay)
    qfrc[2] += -(mzp + kz) - rr * aphi
    fbx, fby, mzb = projectile_loads(t, qpos[4], qvel[3], qvel[4], qpos[5], p)
    qfrc[3] += fbx
    qfrc[4] += fby
    qfrc[5] += -mzb
    d, d_dot, tension = length[0], rate[0], 0.0
    if p[P.ELASTIC] != 0.0:
        tension = elastic_tension(d, d_dot, p)
        for k in range(ten_j.shape[0]):
            qfrc[int(w[W_COLUMNS + k])] -= tension * ten_j[k]
    w[W_POWER + stage - 1] = power_from(
        PowerTerms(
            vxp=vxp,
            vyp=vyp,
            dphip=dphp,
            fpx=fpx,
            fpy=fpy,
            mzp=mzp,
            vxb=qvel[3],
            vyb=qvel[4],
            dphib=qvel[5],
            fbx=fbx,
            fby=fby,
            mzb=mzb,
            tension=tension,
            d=d,
            d_dot=d_dot,
            dT_dt=dT_dt,
            frozen=frozen,
        ),
        p,
    )
    if stage == 1:
        w[W_TENSION] = tension


class MujocoModel:
    """One compiled model with its data, the passive callback and the state bookkeeping.

    ``settle`` evaluates the dynamics at the current state (MuJoCo's ``mj_forward``, the first
    stage of the next step); ``advance(h)`` takes one step from a settled state and settles
    again at its end.  The integrated work W = ∫ dh/dt (RK4's weights over the stages, or h
    times the first stage's for Euler-type integrators) is kept in ``work``.
    """

    #: the state's layout (:meth:`state`: qpos, then qvel): B's altitude and vertical velocity
    Y_B, VY_B = 4, 10
    SPATIAL = False  # the bodies on planar joints (:func:`model_xml`)
    #: the scratch array's layout (the kernel's ``W_*``) and the kernel
    W_A1, W_ARMATURE, W_TENSION, W_POWER, W_RATIO, W_COLUMNS = (
        W_A1,
        W_ARMATURE,
        W_TENSION,
        W_POWER,
        W_RATIO,
        W_COLUMNS,
    )
    N_HIST = 3  # P's accelerations kept from the first stage (one per dof of P)
    #: P's dofs that carry the isotropic translational armature, and the rotational one
    TRANSLATION_DOFS, ROTATION_DOFS = (0, 1), (2,)
    kernel = staticmethod(stage_forces)

    def __init__(self, mujoco, start, p: np.ndarray, settings, timestep: float):
        self.mj, self.p = mujoco, p
        self.rk4 = settings.integrator == "RK4"
        xml = model_xml(
            p,
            settings.integrator,
            timestep,
            (settings.solref_timeconst, settings.solref_dampratio),
            settings.solimp,
            settings.exact_diagonal,
            self.SPATIAL,
        )
        self.m = m = mujoco.MjModel.from_xml_string(xml)
        self.d = d = mujoco.MjData(m)
        self.scratch = mujoco.MjData(m)  # mj_setConst overwrites the data it is given
        self.elastic = p[P.ELASTIC] != 0.0
        if not self.elastic:
            m.eq_data[0, 0] = p[P.LC] - m.tendon_length0[0]
        d.qpos[:], d.qvel[:] = self.initial_state(start)
        d.time = start.time
        adr, nnz = int(m.ten_J_rowadr[0]), int(m.ten_J_rownnz[0])
        # views of MjData's buffers, fixed for its lifetime (the callback reads them often)
        self.views = (
            d.qpos,
            d.qvel,
            d.qacc,
            d.qfrc_passive,
            d.ten_length,
            d.ten_velocity,
            d.ten_J[adr : adr + nnz],
        )
        self.w = np.zeros(self.W_COLUMNS + nnz)
        self.w[self.W_COLUMNS :] = m.ten_J_colind[adr : adr + nnz]
        self.hist = self.w[self.W_A1 : self.W_A1 + self.N_HIST]
        self.armature = self.w[self.W_ARMATURE : self.W_ARMATURE + 2]
        self.power = self.w[self.W_POWER : self.W_POWER + 4]
        self.stage, self.h_prev = 0, 0.0
        self.work = 0.0
        self.restart = True  # the next settle repeats the first stage to its fixed point
        self.fresh = True  # the next step does not extrapolate across the restart
        self.set_const_calls = 0

    @staticmethod
    def initial_state(start) -> tuple[tuple, tuple]:
        """(qpos, qvel) of the deployment state: (xp, yp, φp, xb, yb, φb) and their rates."""
        q, dq = start.q, start.dq
        return (
            (q[0], q[1], q[2], start.x_b, start.y_b, q[4]),
            (dq[0], dq[1], dq[2], start.vx, start.vy, dq[4]),
        )

    @staticmethod
    def speed_and_rate(state: np.ndarray) -> tuple[float, float]:
        """The larger CM speed (m/s) and the larger angular rate (rad/s) of the two bodies."""
        return (
            max(math.hypot(state[6], state[7]), math.hypot(state[9], state[10])),
            max(abs(state[8]), abs(state[11])),
        )

    @staticmethod
    def speed_b(state: np.ndarray) -> float:
        """B's CM speed, m/s."""
        return math.hypot(state[9], state[10])

    # ------------------------------------------------------------------ the callback
    def passive(self, m, d) -> None:
        """``mjcb_passive``: the shared loads of this evaluation (see :func:`stage_forces`)."""
        self.stage += 1
        v = self.views
        self.kernel(
            self.stage if self.rk4 else 1,
            d.time,
            v[0],
            v[1],
            v[2],
            v[3],
            v[4],
            v[5],
            v[6],
            self.p,
            self.w,
        )

    def install(self) -> None:
        """Take the process's one ``mjcb_passive`` (a global of MuJoCo's): one run at a time
        per process (threads of a dask worker wait for each other)."""
        _CALLBACK_LOCK.acquire()
        self.mj.set_mjcb_passive(self.passive)

    def uninstall(self) -> None:
        self.mj.set_mjcb_passive(None)
        _CALLBACK_LOCK.release()

    # ------------------------------------------------------------------ stepping
    def _set_armature(self) -> None:
        """P's armature: max(a11, a22) on its translational dofs (both slides; the free
        joint's three) and a66 on the rotational ones (the hinge; the free joint's two
        transverse ones) at the current state (renewed when it has moved by more than
        ARMATURE_TOLERANCE)."""
        a11, a22, a66, _, _, _ = current_apparent_mass(self.d.time, self.d.qpos[1], self.p)
        a11 = max(a11, a22)  # the larger: the remainder.s fixed point then contracts
        scale = self.p[P.MP] + self.armature[0]
        if abs(a11 - self.armature[0]) > ARMATURE_TOLERANCE * scale or abs(
            a66 - self.armature[1]
        ) > ARMATURE_TOLERANCE * (self.p[P.JP] + self.armature[1]):
            self.armature[:] = (a11, a66)
            m = self.m
            m.dof_armature[list(self.TRANSLATION_DOFS)] = a11
            m.dof_armature[list(self.ROTATION_DOFS)] = a66
            self.mj.mj_setConst(m, self.scratch)
            self.set_const_calls += 1

    def settle(self) -> None:
        """The dynamics at the current state: tension, accelerations, the first stage's power."""
        self._set_armature()
        for _ in range(RESTART_ITERATIONS if self.restart else 1):
            self.stage = 0
            self.mj.mj_forward(self.m, self.d)
        if self.restart:
            self.fresh, self.restart = True, False

    def advance(self, h: float, t_end: float) -> None:
        """One step of length h from a settled state, then settle at its end, whose time is
        set to ``t_end`` (the exact grid time, not an accumulated sum)."""
        m, d = self.m, self.d
        m.opt.timestep = h
        self.w[self.W_RATIO] = 0.0 if self.fresh else 0.5 * h / self.h_prev
        if self.rk4:
            self.stage = 1
            self.mj.mj_RungeKutta(m, d, 4)
            w = self.power
            self.work += h * (w[0] + 2.0 * w[1] + 2.0 * w[2] + w[3]) / 6.0
        else:
            self.work += h * self.power[0]
            if m.opt.integrator == self.mj.mjtIntegrator.mjINT_EULER:
                self.mj.mj_Euler(m, d)
            else:
                self.mj.mj_implicit(m, d)
        d.time = t_end
        self.h_prev, self.fresh = h, False
        self.settle()

    # ------------------------------------------------------------------ reading
    def tension(self) -> float:
        """The riser tension at the settled state, N (positive pulls)."""
        if self.elastic:
            return float(self.w[self.W_TENSION])
        return -float(self.d.efc_force[0]) if self.d.nefc else 0.0

    def riser(self) -> tuple[float, float]:
        """(d, ḋ): the tendon's length and rate, m and m/s."""
        return float(self.d.ten_length[0]), float(self.d.ten_velocity[0])

    def snapshot(self) -> tuple:
        d = self.d
        return (
            d.time,
            d.qpos.copy(),
            d.qvel.copy(),
            d.qacc.copy(),
            d.qacc_warmstart.copy(),
            self.hist.copy(),
            self.work,
            self.h_prev,
            self.fresh,
        )

    def restore(self, snap: tuple) -> None:
        """Back to a settled state taken by :meth:`snapshot` (and settled again there)."""
        d = self.d
        d.time, qpos, qvel, qacc, warm, hist, self.work, self.h_prev, self.fresh = snap
        d.qpos[:], d.qvel[:], d.qacc[:], d.qacc_warmstart[:] = qpos, qvel, qacc, warm
        self.hist[:] = hist
        self.stage, self.restart = 0, False
        self._set_armature()
        self.mj.mj_forward(self.m, self.d)

    def state(self) -> np.ndarray:
        """(qpos, qvel) of the settled state (the planar model's: (xp, yp, φp, xb, yb, φb)
        and their rates)."""
        return np.concatenate((self.views[0], self.views[1]))
