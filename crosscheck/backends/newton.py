"""``newton``: Newton–Euler on the two bodies in maximal coordinates (MODEL.md §6).

State: P's CM (xp, yp), its clockwise angle φp, B's CM (xb, yb), φb, and their rates.  The
riser is a distance constraint |A − C| = lc whose tension T is an explicit unknown, solved at
every evaluation from the acceleration-level constraint with Baumgarte stabilization
g̈ + 2ζω ġ + ω² g = 0, g = ½(|A − C|² − lc²).  Both bodies' accelerations are affine in T,
so T follows from one scalar equation.  The apparent mass enters through Kirchhoff's form:
(mp I + M_a(φp)) v̇p = F − φ̇p M_a'(φp) vp, and the Munk moment in the φp equation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from ..integrate import integrate
from ..physics import params as P
from ..physics.geometry import minimal_from_maximal
from ..physics.loads import parachute_nongravity, projectile_nongravity
from .base import Backend, Capability, nonpositive_setting
from .lagrange import solution_to_raw, warm_up


@njit(cache=True)
def _body_accelerations(y, p, tension):
    """Accelerations (ẍp, ÿp, φ̈p, ẍb, ÿb, φ̈b) of both bodies for a given riser tension."""
    xp, yp, fp, xb, yb, fb = y[0], y[1], y[2], y[3], y[4], y[5]
    vxp, vyp, wp, vxb, vyb = y[6], y[7], y[8], y[9], y[10]
    mp, mb, g = p[P.MP], p[P.MB], p[P.G]
    lp, lb = p[P.LP], p[P.LB]
    cp, sp = math.cos(fp), math.sin(fp)
    cb, sb = math.cos(fb), math.sin(fb)
    # riser direction from C to A
    dx = (xb - lb * cb) - (xp + lp * cp)
    dy = (yb + lb * sb) - (yp - lp * sp)
    dl = math.hypot(dx, dy)
    ex, ey = dx / dl, dy / dl
    fpx, fpy, mzp, a11, a22, a66 = parachute_nongravity(vxp, vyp, fp, yp, p)
    fbx, fby, mzb = projectile_nongravity(vxb, vyb, fb, yb, p)
    dam = a22 - a11
    # parachute translation: (mp I + Ma) a = F + T e − φ̇ Ma' v
    s2, c2 = 2.0 * sp * cp, cp * cp - sp * sp
    rx = fpx + tension * ex - wp * dam * (vxp * s2 + vyp * c2)
    ry = fpy - mp * g + tension * ey - wp * dam * (vxp * c2 - vyp * s2)
    m11 = mp + a11 * cp * cp + a22 * sp * sp
    m12 = dam * cp * sp
    m22 = mp + a11 * sp * sp + a22 * cp * cp
    det = m11 * m22 - m12 * m12
    axp = (m22 * rx - m12 * ry) / det
    ayp = (m11 * ry - m12 * rx) / det
    # parachute rotation (clockwise φ): moments are counter-clockwise
    ve, vn = vxp * cp - vyp * sp, vxp * sp + vyp * cp
    m_riser_p = tension * lp * (cp * ey + sp * ex)  # (lp e_p) × (T ê)
    alp = (-mzp - m_riser_p + dam * ve * vn) / (p[P.JP] + a66)
    # projectile
    axb = (fbx - tension * ex) / mb
    ayb = (fby - mb * g - tension * ey) / mb
    m_riser_b = tension * lb * (cb * ey + sb * ex)  # (−lb e_b) × (−T ê)
    alb = (-mzb - m_riser_b) / p[P.JB]
    return axp, ayp, alp, axb, ayb, alb


@njit(cache=True)
def _constraint_residual(y, acc, p, zeta_omega2, omega2):
    """g̈ + 2ζω ġ + ω² g for the given accelerations."""
    xp, yp, fp, xb, yb, fb = y[0], y[1], y[2], y[3], y[4], y[5]
    vxp, vyp, wp, vxb, vyb, wb = y[6], y[7], y[8], y[9], y[10], y[11]
    lp, lb, lc = p[P.LP], p[P.LB], p[P.LC]
    cp, sp = math.cos(fp), math.sin(fp)
    cb, sb = math.cos(fb), math.sin(fb)
    dx = (xb - lb * cb) - (xp + lp * cp)
    dy = (yb + lb * sb) - (yp - lp * sp)
    # Ȧ = vb + lb φ̇b n_b, Ċ = vp − lp φ̇p n_p, n = (sin, cos), e = (cos, −sin)
    ddx = (vxb + lb * wb * sb) - (vxp - lp * wp * sp)
    ddy = (vyb + lb * wb * cb) - (vyp - lp * wp * cp)
    axp, ayp, alp, axb, ayb, alb = acc
    # Ä = ab + lb φ̈b n_b + lb φ̇b² e_b, C̈ = ap − lp φ̈p n_p − lp φ̇p² e_p
    dddx = (axb + lb * alb * sb + lb * wb * wb * cb) - (axp - lp * alp * sp - lp * wp * wp * cp)
    dddy = (ayb + lb * alb * cb - lb * wb * wb * sb) - (ayp - lp * alp * cp + lp * wp * wp * sp)
    g = 0.5 * (dx * dx + dy * dy - lc * lc)
    gd = dx * ddx + dy * ddy
    gdd = ddx * ddx + ddy * ddy + dx * dddx + dy * dddy
    return gdd + zeta_omega2 * gd + omega2 * g


@njit(cache=True)
def solve_tension(y, p):
    """The riser tension that satisfies the stabilized acceleration constraint, and the accels."""
    zo, o2 = p[P.N_PARAMS], p[P.N_PARAMS + 1]
    acc0 = _body_accelerations(y, p, 0.0)
    acc1 = _body_accelerations(y, p, 1.0)
    r0 = _constraint_residual(y, acc0, p, zo, o2)
    r1 = _constraint_residual(y, acc1, p, zo, o2)
    tension = -r0 / (r1 - r0)  # the residual is affine in T
    return tension, _body_accelerations(y, p, tension)


@njit(cache=True)
def rhs(t, y, p, out):
    for i in range(6):
        out[i] = y[6 + i]
    _, acc = solve_tension(y, p)
    for i in range(6):
        out[6 + i] = acc[i]


@njit(cache=True)
def events(t, y, p):
    return np.array([y[4] - p[P.STOP_ALTITUDE], y[4] - p[P.DESIGN_ALTITUDE]])


@njit(cache=True)
def tensions(ys, p):
    out = np.empty(ys.shape[0])
    for i in range(ys.shape[0]):
        out[i], _ = solve_tension(ys[i], p)
    return out


@dataclass(frozen=True)
class NewtonSettings:
    """Numerical settings of ``newton``: compiled DOP853 plus Baumgarte stabilization."""

    rtol: float = 1e-11
    atol: float = 1e-11
    max_step: float = 0.5
    baumgarte_omega: float = 20.0  # rad/s, natural frequency of the drift correction
    baumgarte_zeta: float = 1.0  # critically damped

    def validate(self):
        problem = nonpositive_setting(self, ("rtol", "atol", "max_step"))
        if problem:
            return problem
        if self.baumgarte_omega < 0 or self.baumgarte_zeta < 0:
            return "baumgarte_omega", "stabilization gains must not be negative"
        return None


class NewtonBackend(Backend):
    name = "newton"
    description = "Newton-Euler in maximal coordinates, riser tension solved explicitly"
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.CONSTRAINT_DRIFT
    )
    integrator = "DOP853 (compiled) with Baumgarte-stabilized acceleration constraint"
    Settings = NewtonSettings

    def engine_version(self) -> str:
        return f"numba {numba.__version__}"

    @staticmethod
    def _setup(start, p, settings):
        """The maximal-coordinate initial state and the parameters with the Baumgarte gains."""
        pp = np.concatenate(
            (
                p,
                [
                    2.0 * settings.baumgarte_zeta * settings.baumgarte_omega,
                    settings.baumgarte_omega**2,
                ],
            )
        )
        q, dq = start.q, start.dq
        y0 = np.array(
            [
                q[0],
                q[1],
                q[2],
                start.x_b,
                start.y_b,
                q[4],
                dq[0],
                dq[1],
                dq[2],
                start.vx,
                start.vy,
                dq[4],
            ]
        )
        return y0, pp

    def prepare(self, scenario, start, p, settings):
        y0, pp = self._setup(start, p, settings)
        warm_up(rhs, events, y0, start.time, pp)
        tensions(y0[None, :], pp)

    def _solve(self, scenario, start, p, settings):
        y0, pp = self._setup(start, p, settings)
        sim = scenario.simulation
        sol = integrate(
            rhs,
            events,
            y0,
            start.time,
            start.time + sim.max_time,
            sim.output_step,
            pp,
            rtol=settings.rtol,
            atol=settings.atol,
            max_step=settings.max_step,
        )
        ys = sol.y
        qq, dqq, drift = minimal_from_maximal(
            ys[:, 0:2],
            ys[:, 2],
            ys[:, 3:5],
            ys[:, 5],
            ys[:, 6:8],
            ys[:, 8],
            ys[:, 9:11],
            ys[:, 11],
            p,
        )
        raw = solution_to_raw(
            self.name,
            sol,
            {
                "t": sol.t,
                "q": qq,
                "dq": dqq,
                "tension": tensions(ys, pp),
                "riser_drift": drift,
                "x_b": ys[:, 3],
                "y_b": ys[:, 4],
                "vx_b": ys[:, 9],
                "vy_b": ys[:, 10],
            },
        )
        if "design_altitude" in raw.events:
            e = sol.event_y[1]
            raw.events["design_altitude"]["v_b"] = math.hypot(e[9], e[10])
        return raw
