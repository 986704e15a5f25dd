"""The pymunk backend's engine side: its stability limit, the bodies' load callbacks, the riser.

The scheme, the apparent-mass approximation and their errors are described in
:mod:`crosscheck.backends.pymunk.backend`; this module holds the code that pymunk calls
back at every step.  pymunk itself is imported by the backend and handed in, so that the
registry imports without it.  Angles here are pymunk's (counter-clockwise, ϑ = −φ); the
shared physics takes the clockwise φ.
"""

from __future__ import annotations

import math

import numpy as np

from ...physics import params as P
from ...physics.apparent_mass import current_apparent_mass, inertial_matrix, kirchhoff_from
from ...physics.loads import parachute_loads, projectile_loads
from ...physics.riser import damping_ratio, elastic_tension
from ...physics.wind import wind
from ..stepping import symplectic_euler_limit

LOAD_TIME = 0.5  # the loads' explicit time: the step's end less this fraction of it (midpoint)


# ----------------------------------------------------------------------------- the steps
def axial_stability_limit(p: np.ndarray) -> float:
    """The largest stable ω h of the scheme for the riser's axial mode: 2(√(1 + ζ²) − ζ),
    ζ = c/(2√(kμ)) its damping ratio (the damper acts on the step's old velocity): the
    stepping layer's :func:`~crosscheck.backends.stepping.symplectic_euler_limit`, from both
    the mode's rates (about 1/ζ for a heavy damper: h < 2μ/c)."""
    if p[P.ELASTIC] == 0.0:
        return math.inf
    return symplectic_euler_limit(damping_ratio(p))


# ----------------------------------------------------------------------------- the riser
def riser_state(s, lp: float, lb: float) -> tuple[float, float, float, float]:
    """(d, ḋ, ex, ey) of a state tuple (see :func:`read`): the riser's length |A − C|, its
    rate ê·(Ȧ − Ċ) and the unit vector ê from C to A."""
    cp, sp, cb, sb = math.cos(s[2]), math.sin(s[2]), math.cos(s[8]), math.sin(s[8])
    dx = s[6] - lb * cb - s[0] - lp * cp
    dy = s[7] - lb * sb - s[1] - lp * sp
    # Ȧ = v_b + ω_b × (−lb e_b), Ċ = v_p + ω_p × (lp e_p), ω counter-clockwise
    ddx = s[9] + lb * s[11] * sb - s[3] + lp * s[5] * sp
    ddy = s[10] - lb * s[11] * cb - s[4] - lp * s[5] * cp
    d = math.hypot(dx, dy)
    if d == 0.0:  # A on C: no direction (the closing check stops the run)
        return 0.0, 0.0, 0.0, 0.0
    ex, ey = dx / d, dy / d
    return d, ex * ddx + ey * ddy, ex, ey


def closest_approach(s0, s1, lp: float, lb: float) -> float:
    """The least |A − C| over a step, A − C taken as moving linearly from state s0 to s1:
    a step can straddle the bodies' passing through each other, which |A − C| at the two
    ends would not show."""

    def gap(s):
        return (
            s[6] - lb * math.cos(s[8]) - s[0] - lp * math.cos(s[2]),
            s[7] - lb * math.sin(s[8]) - s[1] - lp * math.sin(s[2]),
        )

    (x0, y0), (x1, y1) = gap(s0), gap(s1)
    ux, uy = x1 - x0, y1 - y0
    uu = ux * ux + uy * uy
    w = 0.0 if uu == 0.0 else min(1.0, max(0.0, -(x0 * ux + y0 * uy) / uu))
    return math.hypot(x0 + w * ux, y0 + w * uy)


class ElasticRiser:
    """The elastic riser's force for the step under way (MODEL.md §10.2), from the shared law
    :func:`~crosscheck.physics.riser.elastic_tension` at the new positions and the old
    velocities: evaluated by whichever body's callback comes first, before either velocity
    has changed, and kept for the other body and for the step's further passes."""

    def __init__(self, par, pro, p: np.ndarray):
        self.par, self.pro, self.p = par, pro, p
        self.lp, self.lb = p[P.LP], p[P.LB]
        self.terms = None  # (T, ex, ey, torque on P, torque on B) of the current step

    def new_step(self) -> None:
        self.terms = None

    def force(self) -> tuple[float, float, float, float, float]:
        """(T, ex, ey, torque on P, torque on B): the tension (N), ê, and the moments of
        +T ê at C about P's CM and of −T ê at A about B's CM (N m, counter-clockwise)."""
        if self.terms is None:
            par, pro = self.par, self.pro
            s = (*par.position, par.angle, *par.velocity, par.angular_velocity)
            s += (*pro.position, pro.angle, *pro.velocity, pro.angular_velocity)
            d, d_dot, ex, ey = riser_state(s, self.lp, self.lb)
            tension = elastic_tension(d, d_dot, self.p)
            fx, fy = tension * ex, tension * ey
            rpx, rpy = self.lp * math.cos(s[2]), self.lp * math.sin(s[2])  # C − r_p
            rbx, rby = -self.lb * math.cos(s[8]), -self.lb * math.sin(s[8])  # A − r_b
            self.terms = (tension, ex, ey, rpx * fy - rpy * fx, -(rbx * fy - rby * fx))
        return self.terms


# ----------------------------------------------------------------------------- the bodies
class ParachuteLoads:
    """P's velocity callback: the shared loads and the apparent-mass approximation.

    :meth:`prepare` sets, before each step, pymunk's mass mp + a11 and moment Jp + a66 of the
    apparent mass at the step's end, and a first guess of the end-of-step velocity.  The
    callback adds, to the shared loads at the new position and the old velocity, the
    discrete Kirchhoff momentum difference of the relative flow (see the backend's module
    docstring), the weight the folded a11 must not have, and the elastic riser's force.
    """

    def __init__(self, p: np.ndarray, t0: float, riser: ElasticRiser | None):
        self.p, self.riser = p, riser
        self.mp, self.jp, self.g = p[P.MP], p[P.JP], p[P.G]
        self.windy = p[P.WIND_PROFILE] != P.NO_WIND
        self.t = self.t_start = self.t_load = t0  # s: the step's end, start, loads' time
        self.a_f = 0.0  # the apparent mass folded into pymunk's mass for the current step
        self.end = (0.0, 0.0, 0.0)  # (a11, a22, a66) at the step's end, at its new altitude
        self.begin = (0.0, 0.0, 0.0)  # (a11, a22, a66) at the step's start, same altitude
        self.w_end = (0.0, 0.0, 0.0)  # (wx, wy, ∂wx/∂y) at the step's end
        self.w_start = None  # (wx, wy) at the step's start
        self.needs_end_velocity = False  # the step's terms depend on its end velocity
        self.start = None  # (ϑ, vx, vy, ω) at the start of the current step
        self.v_before = None  # (vx, vy) at the start of the previous step
        self.dt_before = math.nan
        self.v_end = (0.0, 0.0)  # the end-of-step velocity used by the loads
        self.v_old = (0.0, 0.0)  # velocity at the callback (start of step)
        self.force = (0.0, 0.0)  # the force applied in the callback (without gravity)
        self.cache = None  # the step's terms that do not depend on the end velocity
        self.a_set = self.a66_set = 0.0  # the apparent mass in pymunk's mass and moment

    def prepare(self, body, t: float, dt: float, s) -> None:
        """Before the step that ends at t: pymunk's mass and moment from the apparent mass
        there (at the altitude the step moves P to), and the end-of-step velocity's first
        guess, extrapolated from the last two steps.  ``s`` is the state at the step's
        start (:func:`read`)."""
        p = self.p
        y, vx, vy = s[1], s[3], s[4]
        y_new = y + dt * vy  # where the step will move P (pymunk's own position update)
        a11, a22, a66, _, _, _ = current_apparent_mass(t, y_new, p)
        self.t_start, self.t = self.t, t
        self.t_load = t - LOAD_TIME * dt
        self.end, self.a_f = (a11, a22, a66), a11
        if a11 != self.a_set or a66 != self.a66_set:  # pymunk's setters are not free
            body.mass, body.moment = self.mp + a11, self.jp + a66
            self.a_set, self.a66_set = a11, a66
        self.begin = self._start_apparent_mass(y_new)
        if self.windy:
            self.w_start = self._start_wind(y)
            wx, wy, dwx_dy, _, _ = wind(y_new, t, p)
            self.w_end = (wx, wy, dwx_dy)
        shear = self.windy and self.w_end[2] != 0.0 and (a11 != 0.0 or a22 != 0.0)
        self.needs_end_velocity = a11 != a22 or shear
        if self.v_before is None:
            self.v_end = (vx, vy)
        elif dt == self.dt_before:
            self.v_end = (2.0 * vx - self.v_before[0], 2.0 * vy - self.v_before[1])
        else:
            r = dt / self.dt_before
            self.v_end = (vx + r * (vx - self.v_before[0]), vy + r * (vy - self.v_before[1]))
        self.v_before, self.dt_before = (vx, vy), dt
        self.start = (s[2], vx, vy, s[5])
        self.cache = None

    def _start_apparent_mass(self, y: float) -> tuple[float, float, float]:
        """(a11, a22, a66) at the step's start time, at the density of its end altitude y
        (frozen within the step, as MODEL.md §2 freezes it)."""
        if self.p[P.INFLATION] == 0.0:
            return self.end
        a11, a22, a66, _, _, _ = current_apparent_mass(self.t_start, y, self.p)
        return a11, a22, a66

    def _start_wind(self, y: float) -> tuple[float, float]:
        """(wx, wy) at the step's start: P's altitude y and time there."""
        wx, wy, _, _, _ = wind(y, self.t_start, self.p)
        return wx, wy

    def _step_terms(self, body, dt: float):
        """The step's force and moment that do not depend on its end velocity, and what the
        rest needs: (fx, fy, mz, ΔM_a at the end, c, s) with c, s = cos φ, sin φ."""
        p, a_f = self.p, self.a_f
        phi = -body.angle  # the new attitude; the velocity is still the step's start's
        th0, v0x, v0y, om0 = self.start
        fx, fy, mz = parachute_loads(self.t_load, body.position.y, v0x, v0y, phi, p)
        fy += a_f * self.g  # the folded apparent mass has no weight
        (a11, a22, a66), (b11, b22, b66) = self.end, self.begin
        # the start's momentum of the relative flow beyond pymunk's a_f v:
        # M_a(t₀, ϑ₀)(v₀ − w₀) − a_f v₀; its end counterpart is subtracted in __call__
        sxx, sxy, syy = inertial_matrix(-th0, b11 - a_f, b22 - a_f)
        px, py = sxx * v0x + sxy * v0y, sxy * v0x + syy * v0y
        if self.windy:
            (w0x, w0y), (wx, wy, _) = self.w_start, self.w_end
            mxx, mxy, myy = inertial_matrix(-th0, b11, b22)
            px -= mxx * w0x + mxy * w0y
            py -= mxy * w0x + myy * w0y
            mxx, mxy, myy = inertial_matrix(phi, a11, a22)  # the end's −M_a w part
            px += mxx * wx + mxy * wy
            py += mxy * wx + myy * wy
        fx += px / dt
        fy += py / dt
        mz -= (a66 - b66) * om0 / dt  # (Jp + a66)ω changes by the moments' impulse only
        if self.riser is not None:
            tension, ex, ey, torque, _ = self.riser.force()
            fx += tension * ex
            fy += tension * ey
            mz += torque
        delta = inertial_matrix(phi, a11 - a_f, a22 - a_f)
        return fx, fy, mz, delta, math.cos(phi), math.sin(phi)

    def __call__(self, body, gravity, damping, dt):
        if self.cache is None:
            self.cache = self._step_terms(body, dt)
        fx, fy, mz, (dxx, dxy, dyy), c, s = self.cache
        if self.needs_end_velocity:
            ex, ey = self.v_end
            fx -= (dxx * ex + dxy * ey) / dt
            fy -= (dxy * ex + dyy * ey) / dt
            # −∂T_a/∂q at the step's end: the Munk moment of the relative flow and the wind
            # shear's −(uᵀ M_a ∂w/∂y) ŷ (the shared Kirchhoff terms with every rate zero)
            a11, a22, _ = self.end
            wx, wy, dwx_dy = self.w_end
            _, _, _, _, shear, munk = kirchhoff_from(
                c, s, 0.0, ex - wx, ey - wy, 0.0, a11, a22, 0.0, 0.0, 0.0, dwx_dy, 0.0, 0.0
            )
            fy += shear
            mz += munk
        self.v_old, self.force = self.start[1:3], (fx, fy)
        body.force = (fx, fy)
        body.torque = mz
        type(body).update_velocity(body, gravity, damping, dt)


class ProjectileLoads:
    """B's velocity callback: the shared aerodynamic load (weight is the space's gravity)
    and the elastic riser's force."""

    def __init__(self, p: np.ndarray, t0: float, riser: ElasticRiser | None):
        self.p, self.riser = p, riser
        self.t_load = t0  # s: the loads' time in the current step

    def __call__(self, body, gravity, damping, dt):
        vx, vy = body.velocity
        fx, fy, mz = projectile_loads(self.t_load, body.position.y, vx, vy, -body.angle, self.p)
        if self.riser is not None:
            tension, ex, ey, _, torque = self.riser.force()
            fx -= tension * ex
            fy -= tension * ey
            mz += torque
        body.force = (fx, fy)
        body.torque = mz
        type(body).update_velocity(body, gravity, damping, dt)


def build(pymunk, start, p: np.ndarray, settings):
    """(space, P, B, joint or None, P's callback, B's callback, riser or None) at deployment:
    a PinJoint for the rigid riser, none for the elastic one (its force is the callbacks')."""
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
    space.add(par, pro)
    joint = riser = None
    if p[P.ELASTIC] != 0.0:
        riser = ElasticRiser(par, pro, p)
    else:
        joint = pymunk.PinJoint(par, pro, (p[P.LP], 0.0), (-p[P.LB], 0.0))
        joint.distance = p[P.LC]
        joint.collide_bodies = False
        joint.error_bias = settings.error_bias
        space.add(joint)
    loads = ParachuteLoads(p, start.time, riser)
    par.velocity_func = loads
    pro.velocity_func = ProjectileLoads(p, start.time, riser)
    return space, par, pro, joint, loads, pro.velocity_func, riser


def advance(space, par, pro, loads: ParachuteLoads, riser, t: float, dt: float, passes: int, s):
    """The step that ends at t, of size dt, from the state ``s`` (:func:`read`), taken
    ``passes`` times from that start when its terms depend on its end velocity (each pass
    with the end velocity of the one before).  Returns the passes taken."""
    loads.prepare(par, t, dt, s)
    pro.velocity_func.t_load = loads.t_load
    if riser is not None:
        riser.new_step()
    if not loads.needs_end_velocity:
        passes = 1
    space.step(dt)
    for _ in range(passes - 1):
        loads.v_end = tuple(par.velocity)
        par.position, par.angle, par.velocity, par.angular_velocity = s[0:2], s[2], s[3:5], s[5]
        pro.position, pro.angle = s[6:8], s[8]
        pro.velocity, pro.angular_velocity = s[9:11], s[11]
        space.step(dt)
    return passes


def read(par, pro) -> tuple[float, ...]:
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
