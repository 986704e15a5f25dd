"""``pymunk``: two Chipmunk2D rigid bodies joined by a PinJoint, fixed step (MODEL.md §6).

Engine.  Two dynamic ``pymunk.Body`` without shapes, P (parachute) and B (projectile), each
with its mass and its moment about its CM (``Body.position`` is the CM).  A ``PinJoint``
joins the confluence point C = r_p + lp e(φp) on P to the attachment point A = r_b − lb e(φb)
on B; its distance is the riser length lc.  It pushes as well as pulls (``max_force`` = ∞),
so a slack riser shows as T < 0 instead of being hidden.  Gravity (0, −g) is the space's;
``space.damping = 1.0`` is no damping in pymunk's convention (the fraction of velocity kept
after 1 s).  pymunk's angles are counter-clockwise: ``body.angle`` = ϑ = −φ.

Time stepping.  One ``space.step(h)`` is Chipmunk's semi-implicit Euler: x_k = x_{k−1} +
h v_{k−1}; then each body's velocity callback applies its loads, evaluated at the new
positions and the old velocities, v ← v + h (g + F/m); then the joint impulse sets the
velocity of A relative to C along the riser to the bias −β (|A − C| − lc)/h, with
β = 1 − error_biasʰ.  The default error_bias = 0 (β = 1) removes the drift at every step:
it stays near 1e-9 m for the paper's case, against 3e-7 m with pymunk's default.  The loads
come from the shared physics
(:func:`~crosscheck.physics.loads.parachute_nongravity`,
:func:`~crosscheck.physics.loads.projectile_nongravity`, both without weight) and are
re-evaluated in the callback at every step.  For the position-dependent loads (the canopy's
restoring moment) that is the symplectic, stable choice.  The scheme is first order.  Its
stability limit is h·ω < 2 for the canopy's pitch mode, which is stiff and almost undamped:
ω ≈ 2.3 U rad/s (U the parachute's speed in m/s).  For the paper's case at deployment
(309 m/s) that is ω ≈ 700 rad/s and h < 2.9 ms, or 3.5 ms without apparent mass.

Apparent mass (approximate, MODEL.md §2).  pymunk holds a scalar mass, so P's translational
mass matrix mp·I + M_a(φp), M_a = a11 e eᵀ + a22 n nᵀ, is split.  (mp + a11)·I is pymunk's
mass, so the inertia along the axis, the one that meets the impulsive riser load, is held
exactly inside the joint solve.  The remainder ΔM = (a22 − a11) n nᵀ is applied as a force.
Kirchhoff's equation d/dt[(mp I + M_a) v] = F (density frozen) gives the force
−[ΔM(ϑ_k) v_k − ΔM(ϑ_{k−1}) v_{k−1}]/h.  This one difference carries both ΔM v̇ and the
velocity force −φ̇ (dM_a/dφ) v.  With it, P's discrete momentum (mp I + M_a) v changes by
exactly h times the applied loads.  v_k is the end-of-step velocity: the step is taken
``apparent_mass_passes`` times from the same start, first with v_k extrapolated from the
last two steps and then with the v_k the previous pass produced.  The Munk moment
(a11 − a22)(v·e)(v·n) (counter-clockwise) uses the same v_k.  That pairs it with the velocity
force, whose rotation enters through ϑ_k − ϑ_{k−1} = h ω_{k−1}, as symplectic Euler pairs a
gyroscopic coupling.  Evaluated at v_{k−1} instead, it anti-damps the almost undamped pitch
mode in proportion to h: an extra growth rate of +1.4 s⁻¹ at deployment at 1 ms for the paper's
case, enough to excite it visibly at 2 ms.  Two passes cut that to +0.25 s⁻¹.  The remaining
part grows with (a11 − a22)², so a much larger apparent mass needs a smaller step.  The
folded a11 must not weigh, so an upward a11·g is added.  The paper's
apparent-mass weight (eq. 24) is part of the shared load when the scenario asks for it.  a66
is isotropic in 2-D and is folded into the moment exactly.  Without anisotropy (a11 = a22,
for example with no apparent mass) each step is taken once.

Riser tension (MODEL.md §4).  The joint's ``impulse`` is unsigned.  The signed tension of
step k comes from P's velocity change instead.  The riser acts on P at C with +T e_c, where
e_c is the unit vector C → A at the new positions, as in the joint, so
T = [(mp + a11)(v_k − v_{k−1}) − h F]·e_c / h.  F is every force on P but the riser's: the
callback's loads and the space's gravity on pymunk's mass.  The magnitude of T is checked
against ``impulse/h`` at every step, and so is the transverse part, which must vanish.  T is an
average over the step, attributed to the step's midpoint t_{k−1} + h/2.  (The loads in the
step are evaluated with the velocity at its start.  On the paper's case the step average is
therefore closer to T(t_{k−1}), four times closer than to T at the midpoint.  Both errors are
first order.)  The extra columns ``tension_step`` and ``tension_step_t`` give it
for the step that ends at the sample (the first step for the deployment row, the last step
with its midpoint not after the stop for the stop row).  The ``tension`` column is that
midpoint series interpolated linearly to the sample times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import deadline
from ..errors import BackendError, ScenarioError
from ..physics import params as P
from ..physics.apparent_mass import current_apparent_mass, inertial_matrix, kirchhoff_terms
from ..physics.geometry import minimal_from_maximal
from ..physics.loads import parachute_loads, projectile_loads
from ..tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT
from .base import Backend, BackendSettings, Capability, RawSolution

MAX_SPEED = 1.0e4  # m/s; beyond it the step has diverged (the descent starts near 300 m/s)
MAX_RATE = 1.0e4  # rad/s; likewise for the bodies' angular rates
IMPULSE_CHECK_RTOL = 1e-6  # allowed | |T| − impulse/h |, relative to the largest |T| so far
# A step-to-step oscillation of the tension, |T_k − 2 T_{k−1} + T_{k−2}|, beyond this fraction
# of max(largest |T| so far, the system's weight) is an unstable mode (h ω > 2); a smooth
# descent keeps it near (h/τ)² (3e-6 of the peak for the paper's case at 1 ms).
MAX_TENSION_JITTER = 0.02


@dataclass(frozen=True)
class PymunkSettings(BackendSettings):
    """Numerical settings of ``pymunk`` (fixed-step Chipmunk2D)."""

    step_field = "step"

    step: float = 1.0e-3  # s; fixed step, must divide simulation.output_step
    iterations: int = 10  # pymunk's impulse-solver iterations (one joint: the first is exact)
    error_bias: float = 0.0  # riser-length error left after 1 s (pymunk's); 0: all, each step
    max_drift: float = DRIFT_LIMIT["pymunk"]  # m; a larger | |A − C| − lc | is a divergence
    apparent_mass_passes: int = 2  # passes per step for the end-of-step velocity (see above)
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["pymunk"]

    def validate(self):
        if not self.step > 0.0:
            return "step", "must be positive"
        if self.iterations < 1:
            return "iterations", "must be at least 1"
        if not 0.0 <= self.error_bias < 1.0:
            return "error_bias", "must be in [0, 1)"
        if self.apparent_mass_passes < 1:
            return "apparent_mass_passes", "must be at least 1"
        return self.check_positive("max_drift", "max_energy_residual")


def steps_per_output(step: float, output_step: float) -> int:
    """The number of fixed steps per output step; 0 when ``step`` does not divide it."""
    n = round(output_step / step)
    return n if n >= 1 and abs(n * step - output_step) <= 1e-9 * output_step else 0


class _ParachuteLoads:
    """P's velocity callback: shared loads, the apparent-mass split, bookkeeping for T."""

    def __init__(self, p: np.ndarray, h: float):
        self.p, self.h = p, h
        self.mp, self.g = p[P.MP], p[P.G]
        self.a_f = 0.0  # the apparent mass folded into pymunk's mass for the current step
        self.anisotropic = False  # a11 ≠ a22 for the current step
        self.start = None  # (ϑ, vx, vy) at the start of the current step
        self.v_before = None  # (vx, vy) at the start of the previous step
        self.v_end = (0.0, 0.0)  # the end-of-step velocity used by the loads
        self.v_old = (0.0, 0.0)  # velocity at the callback (start of step)
        self.force = (0.0, 0.0)  # the force applied in the callback (without gravity)
        self.t = 0.0  # the time at the end of the current step (the loads' time)

    def prepare(self, body) -> None:
        """Set P's mass and moment for the coming step at the density of its new position,
        and the first guess of its end-of-step velocity (extrapolated)."""
        y_new = body.position.y + self.h * body.velocity.y  # where the step will move P
        a11, a22, a66, _, _, _ = current_apparent_mass(self.t, y_new, self.p)
        self.a_f, self.anisotropic = a11, a11 != a22
        body.mass = self.mp + a11
        body.moment = self.p[P.JP] + a66
        vx, vy = body.velocity
        self.v_end = (
            (vx, vy)
            if self.v_before is None
            else (2.0 * vx - self.v_before[0], 2.0 * vy - self.v_before[1])
        )
        self.v_before, self.start = (vx, vy), (body.angle, vx, vy)

    def _remainder_momentum(self, theta, vx, vy, a11, a22):
        """ΔM(ϑ) v with ΔM = (a11 − a_f) e eᵀ + (a22 − a_f) n nᵀ, e = (cos ϑ, sin ϑ)."""
        mxx, mxy, myy = inertial_matrix(-theta, a11 - self.a_f, a22 - self.a_f)
        return mxx * vx + mxy * vy, mxy * vx + myy * vy

    def __call__(self, body, gravity, damping, dt):
        theta = body.angle
        vx, vy = body.velocity
        y = body.position.y
        fx, fy, mz = parachute_loads(self.t, y, vx, vy, -theta, self.p)
        a11, a22, _, _, _, _ = current_apparent_mass(self.t, y, self.p)
        fy += self.a_f * self.g  # the folded apparent mass has no weight
        wx, wy = self.v_end
        mz += kirchhoff_terms(self.t, y, wx, wy, -theta, 0.0, self.p)[6]  # the Munk moment
        mx, my = self._remainder_momentum(theta, wx, wy, a11, a22)
        px, py = self._remainder_momentum(*self.start, a11, a22)
        fx -= (mx - px) / dt
        fy -= (my - py) / dt
        self.v_old, self.force = (vx, vy), (fx, fy)
        body.force = (fx, fy)
        body.torque = mz
        type(body).update_velocity(body, gravity, damping, dt)


class _ProjectileLoads:
    """B's velocity callback: the shared aerodynamic load (weight is the space's gravity)."""

    def __init__(self, p: np.ndarray):
        self.p = p
        self.t = 0.0  # the time at the end of the current step (the loads' time)

    def __call__(self, body, gravity, damping, dt):
        vx, vy = body.velocity
        fx, fy, mz = projectile_loads(self.t, body.position.y, vx, vy, -body.angle, self.p)
        body.force = (fx, fy)
        body.torque = mz
        type(body).update_velocity(body, gravity, damping, dt)


def _build(pymunk, start, p: np.ndarray, settings: PymunkSettings):
    """The space with P, B and the riser joint at the deployment state."""
    space = pymunk.Space()
    space.gravity = (0.0, -p[P.G])
    space.damping = 1.0
    space.iterations = settings.iterations
    q, dq = start.q, start.dq
    par = pymunk.Body(p[P.MP], p[P.JP])
    par.position, par.angle = (q[0], q[1]), -q[2]
    par.velocity, par.angular_velocity = (dq[0], dq[1]), -dq[2]
    pro = pymunk.Body(p[P.MB], p[P.JB])
    pro.position, pro.angle = (start.x_b, start.y_b), -q[4]
    pro.velocity, pro.angular_velocity = (start.vx, start.vy), -dq[4]
    joint = pymunk.PinJoint(par, pro, (p[P.LP], 0.0), (-p[P.LB], 0.0))
    joint.distance = p[P.LC]
    joint.collide_bodies = False
    joint.error_bias = settings.error_bias
    loads = _ParachuteLoads(p, settings.step)
    par.velocity_func = loads
    pro.velocity_func = _ProjectileLoads(p)
    space.add(par, pro, joint)
    return space, par, pro, joint, loads


def _advance(space, par, pro, loads: _ParachuteLoads, h: float, passes: int) -> None:
    """One step, taken ``passes`` times from the same start when M_a is anisotropic."""
    loads.prepare(par)
    if not loads.anisotropic:
        passes = 1
    if passes > 1:
        saved = [(b.position, b.angle, b.velocity, b.angular_velocity) for b in (par, pro)]
    space.step(h)
    for _ in range(passes - 1):
        v_end = tuple(par.velocity)
        for b, (x, a, v, w) in zip((par, pro), saved, strict=True):
            b.position, b.angle, b.velocity, b.angular_velocity = x, a, v, w
        loads.v_end = v_end
        space.step(h)


def _read(par, pro) -> tuple[float, ...]:
    """(xp, yp, ϑp, vxp, vyp, ωp, xb, yb, ϑb, vxb, vyb, ωb), angles counter-clockwise."""
    (xp, yp), (vxp, vyp) = par.position, par.velocity
    (xb, yb), (vxb, vyb) = pro.position, pro.velocity
    return (
        xp,
        yp,
        par.angle,
        vxp,
        vyp,
        par.angular_velocity,
        xb,
        yb,
        pro.angle,
        vxb,
        vyb,
        pro.angular_velocity,
    )


def _riser(s, lp: float, lb: float):
    """Unit vector C → A and the length |A − C| of state tuple ``s``."""
    dx = s[6] - lb * math.cos(s[8]) - s[0] - lp * math.cos(s[2])
    dy = s[7] - lb * math.sin(s[8]) - s[1] - lp * math.sin(s[2])
    length = math.hypot(dx, dy)
    return dx / length, dy / length, length


def _lerp(a, b, w: float) -> tuple[float, ...]:
    return tuple(x + w * (y - x) for x, y in zip(a, b, strict=True))


def _interp_extrapolated(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation, continued linearly beyond both ends."""
    if len(xp) == 1:
        return np.full(len(x), fp[0])
    out = np.interp(x, xp, fp)
    lo, hi = x < xp[0], x > xp[-1]
    out[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
    out[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return out


class PymunkBackend(Backend):
    name = "pymunk"
    description = (
        "Chipmunk2D (pymunk) rigid bodies and a PinJoint at a fixed step; "
        "apparent mass split into pymunk's mass and a corrected force (approximate)"
    )
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_APPROXIMATE
        | Capability.CONSTRAINT_DRIFT
    )
    integrator = "Chipmunk2D semi-implicit Euler with sequential impulses (fixed step, 1st order)"
    Settings = PymunkSettings

    def engine_version(self) -> str:
        import pymunk

        return (
            f"pymunk {pymunk.version} (Munk2D, its Chipmunk2D fork, "
            f"{pymunk.chipmunk_version.split('-')[0]})"
        )

    def prepare(self, scenario, start, p, settings) -> None:
        """Import pymunk and load the compiled shared loads (outside the run's wall time)."""
        import pymunk  # noqa: F401

        parachute_loads(start.time, start.y_b, 1.0, -1.0, 0.5, p)
        projectile_loads(start.time, start.y_b, 1.0, -1.0, 0.5, p)
        current_apparent_mass(start.time, start.y_b, p)
        kirchhoff_terms(start.time, start.y_b, 1.0, -1.0, 0.5, 0.0, p)

    def _solve(self, scenario, start, p, settings):
        import pymunk

        sim, h = scenario.simulation, settings.step
        per_output = steps_per_output(h, sim.output_step)
        if not per_output:
            raise ScenarioError(
                scenario.source,
                f"solver.{self.name}.step",
                h,
                f"must divide simulation.output_step = {sim.output_step:g} s",
            )
        space, par, pro, joint, loads = _build(pymunk, start, p, settings)
        lp, lb, lc, g = p[P.LP], p[P.LB], p[P.LC], p[P.G]
        weight = (p[P.MP] + p[P.MB]) * g
        t0, stop, design = start.time, sim.stop_altitude, p[P.DESIGN_ALTITUDE]
        n_max = int(math.floor(sim.max_time / h + 1e-9))
        prev = _read(par, pro)
        rows, row_t, row_step = [prev], [t0], [1]
        tension, peak, gap, transverse, drift_max = [], 0.0, 0.0, 0.0, 0.0
        events, reached = {}, False
        for k in range(1, n_max + 1):
            if k % 1000 == 0:
                deadline.check()
            loads.t = pro.velocity_func.t = t0 + k * h
            _advance(space, par, pro, loads, h, settings.apparent_mass_passes)
            s, t, m_par = _read(par, pro), t0 + k * h, par.mass
            ex, ey, length = _riser(s, lp, lb)
            self._check_step(s, t, h, length - lc, settings)
            drift_max = max(drift_max, abs(length - lc))
            # signed tension from P's velocity change; the joint's impulse is its magnitude
            (v0x, v0y), (fx, fy) = loads.v_old, loads.force
            jx = m_par * (s[3] - v0x) - h * fx
            jy = m_par * (s[4] - v0y) - h * (fy - m_par * g)
            tk = (jx * ex + jy * ey) / h
            tension.append(tk)
            peak = max(peak, abs(tk))
            if k > 2 and abs(tk - 2.0 * tension[-2] + tension[-3]) > MAX_TENSION_JITTER * max(
                peak, weight
            ):
                self._diverged(t, h, "the riser tension oscillates from step to step")
            gap = max(gap, abs(abs(tk) - joint.impulse / h))
            transverse = max(transverse, abs(jy * ex - jx * ey) / h)
            if max(gap, transverse) > IMPULSE_CHECK_RTOL * max(peak, 1.0):
                raise BackendError(
                    f"{self.name}: the riser force from P's velocity change "
                    f"disagrees with the joint impulse by {gap:.3g} N "
                    f"(transverse {transverse:.3g} N) at t = {t:.6g} s "
                    "(load bookkeeping error)"
                )
            if "design_altitude" not in events and prev[7] > design >= s[7]:
                w = (prev[7] - design) / (prev[7] - s[7])
                events["design_altitude"] = {
                    "t": t - h + w * h,
                    "v_b": math.hypot(*_lerp(prev[9:11], s[9:11], w)),
                }
            if s[7] <= stop:  # B's CM moves linearly within the step: interpolate exactly
                w = (prev[7] - stop) / (prev[7] - s[7])
                rows.append(_lerp(prev, s, w))
                row_t.append(t - h + w * h)
                row_step.append(k)
                reached = True
                break
            if k % per_output == 0 or k == n_max:
                rows.append(s)
                row_t.append(t0 + (k // per_output) * sim.output_step if k % per_output == 0 else t)
                row_step.append(k)
            prev = s
        stats = {
            "steps": len(tension),
            "step": h,
            "riser_drift_max_m": float(drift_max),
            "impulse_check_max_N": float(gap),
            "transverse_impulse_max_N": float(transverse),
            "apparent_mass_passes": settings.apparent_mass_passes if loads.anisotropic else 1,
        }
        return self._raw(
            np.array(rows),
            np.array(row_t),
            np.array(row_step),
            np.array(tension),
            t0,
            h,
            p,
            reached,
            events,
            stats,
        )

    def _check_step(self, s, t: float, h: float, drift: float, settings) -> None:
        """Loud failure: NaN, overflow or riser drift after a step."""
        if not all(map(math.isfinite, s)) or not math.isfinite(drift):
            self._diverged(t, h, "the state is not finite")
        if (
            max(math.hypot(s[3], s[4]), math.hypot(s[9], s[10])) > MAX_SPEED
            or max(abs(s[5]), abs(s[11])) > MAX_RATE
        ):
            self._diverged(
                t, h, f"speed above {MAX_SPEED:g} m/s or angular rate above {MAX_RATE:g} rad/s"
            )
        if abs(drift) > settings.max_drift:
            self._diverged(
                t,
                h,
                f"riser drift {drift:.3g} m beyond max_drift = {settings.max_drift:g} m",
            )

    def _diverged(self, t: float, h: float, what: str):
        smaller = PymunkSettings.step if h > PymunkSettings.step else h / 2
        raise BackendError(
            f"{self.name}: diverged at t = {t:.6g} s with step = {h:g} s "
            f"({what}); use a smaller solver.{self.name}.step, e.g. "
            f"{smaller:g} s"
        )

    def _raw(self, S, t, row_step, tension, t0, h, p, reached, events, stats) -> RawSolution:
        q, dq, length, rate = minimal_from_maximal(
            S[:, 0:2], -S[:, 2], S[:, 6:8], -S[:, 8], S[:, 3:5], -S[:, 5], S[:, 9:11], -S[:, 11], p
        )
        t_mid = t0 + (np.arange(len(tension)) + 0.5) * h
        # the step that ends at the row; for the stop row the last one whose midpoint is
        # not after the stop; for the deployment row the first
        step_idx = np.minimum(row_step, np.searchsorted(t_mid, t, side="right")) - 1
        step_idx = np.maximum(step_idx, 0)
        channels = {
            "t": t,
            "q": q,
            "dq": dq,
            # B's own CM state (the q-derived one would assume the riser length is exact);
            # the base derives v_b, θb and αb from it
            "x_b": S[:, 6],
            "y_b": S[:, 7],
            "vx_b": S[:, 9],
            "vy_b": S[:, 10],
            "tension": _interp_extrapolated(t, t_mid, tension),
            "tension_step": tension[step_idx],
            "tension_step_t": t_mid[step_idx],
            "riser_length": length,
            "riser_rate": rate,
        }
        return RawSolution(channels=channels, reached_stop=reached, stats=stats, events=events)
