"""``newton``: Newton–Euler on the two bodies in maximal coordinates (MODEL.md §6, §10).

State: P's CM (xp, yp), its clockwise angle φp, B's CM (xb, yb), φb, their rates, and the
work W of the non-conservative loads (the energy balance's).  The loads, the apparent mass
and its Kirchhoff terms come from the shared physics
(:func:`~crosscheck.physics.loads.parachute_loads`,
:func:`~crosscheck.physics.apparent_mass.kirchhoff_terms`):
(mp I + M_a) v̇p = F + T ê + (Kirchhoff force), (Jp + a66) φ̈p = −(moments, counter-clockwise).

- Rigid riser: a distance constraint |A − C| = lc whose tension T is an explicit unknown,
  solved at every evaluation from the acceleration-level constraint with Baumgarte
  stabilization g̈ + 2ζω ġ + ω² g = 0, g = ½(|A − C|² − lc²).  Both bodies' accelerations
  are affine in T, so T follows from one scalar equation.
- Elastic riser: no constraint; T is the riser law of the current length d = |A − C| and
  its rate (MODEL.md §10.2), and the switching events (taut/slack) restart the integration.

A spatial scenario (``simulation.model = "spatial"``, MODEL.md §11) goes to
:mod:`.newton_spatial`: the same mechanics in three dimensions, with unit quaternions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from ..errors import BackendError
from ..integrate import RECORD, SWITCH, TERMINAL, precompile, solve, specialize
from ..physics import params as P
from ..physics.energy import PowerTerms, power_from
from ..physics.geometry import minimal_from_maximal
from ..physics.loads import parachute_dynamics, projectile_loads
from ..physics.riser import closing_on_each_other, elastic_tension, riser_event_values
from ..physics.switching import configurator
from ..tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT, QUATERNION_DRIFT_LIMIT
from .base import (
    Backend,
    BackendSettings,
    Capability,
    opening_series,
    rows_from_runs,
    solution_to_raw,
    switch_events,
)
from .newton_spatial import solve_spatial, spatial_prepare_kernel

ZETA_OMEGA, OMEGA2 = P.N_PARAMS, P.N_PARAMS + 1  # Baumgarte gains, after the packed physics
# stop, design altitude, riser taut/slack, closing, closest approach (d·ḋ from < 0 to > 0)
EVENT_KINDS = (TERMINAL, RECORD, SWITCH, TERMINAL, SWITCH)
RISER_EVENT, CLOSING_EVENT, APPROACH_EVENT = 2, 3, 4


@njit(cache=True)
def riser_geometry(y, p):
    """(d, ḋ, ex, ey): the riser's length |A − C|, its rate and the unit vector C → A."""
    lp, lb = p[P.LP], p[P.LB]
    cp, sp = math.cos(y[2]), math.sin(y[2])
    cb, sb = math.cos(y[5]), math.sin(y[5])
    dx = (y[3] - lb * cb) - (y[0] + lp * cp)
    dy = (y[4] + lb * sb) - (y[1] - lp * sp)
    # Ȧ = vb + lb φ̇b n_b, Ċ = vp − lp φ̇p n_p, n = (sin, cos), e = (cos, −sin)
    ddx = (y[9] + lb * y[11] * sb) - (y[6] - lp * y[8] * sp)
    ddy = (y[10] + lb * y[11] * cb) - (y[7] - lp * y[8] * cp)
    d = math.hypot(dx, dy)
    ex, ey = dx / d, dy / d
    return d, ex * ddx + ey * ddy, ex, ey


@njit(cache=True)
def _body_accelerations(t, y, p, tension, loads):
    """Accelerations (ẍp, ÿp, φ̈p, ẍb, ÿb, φ̈b) of both bodies for a given riser tension.

    ``loads`` is :func:`_loads`: P's loads, apparent mass, Kirchhoff and energy terms, and
    B's loads.
    """
    fp, fb = y[2], y[5]
    mp, mb, g = p[P.MP], p[P.MB], p[P.G]
    lp, lb = p[P.LP], p[P.LB]
    fpx, fpy, mzp, mxx, mxy, myy, a66, kx, ky, kz, _, _, fbx, fby, mzb = loads
    _, _, ex, ey = riser_geometry(y, p)
    # parachute translation: (mp I + Ma) a = F + T ê + Kirchhoff terms
    rx = fpx + kx + tension * ex
    ry = fpy + ky - mp * g + tension * ey
    m11, m12, m22 = mp + mxx, mxy, mp + myy
    det = m11 * m22 - m12 * m12
    axp = (m22 * rx - m12 * ry) / det
    ayp = (m11 * ry - m12 * rx) / det
    # rotations (clockwise φ): the moments are counter-clockwise
    cp, sp = math.cos(fp), math.sin(fp)
    cb, sb = math.cos(fb), math.sin(fb)
    m_riser_p = tension * lp * (cp * ey + sp * ex)  # (lp e_p) × (T ê)
    alp = (-(mzp + kz) - m_riser_p) / (p[P.JP] + a66)
    axb = (fbx - tension * ex) / mb
    ayb = (fby - mb * g - tension * ey) / mb
    m_riser_b = tension * lb * (cb * ey + sb * ex)  # (−lb e_b) × (−T ê)
    alb = (-mzb - m_riser_b) / p[P.JB]
    return axp, ayp, alp, axb, ayb, alb


@njit(cache=True)
def _loads(t, y, p):
    """P's loads, apparent mass, Kirchhoff and energy terms (12), then B's loads (3)."""
    fpx, fpy, mzp, mxx, mxy, myy, a66, kx, ky, kz, dT_dt, frozen = parachute_dynamics(
        t, y[1], y[6], y[7], y[2], y[8], p
    )
    fbx, fby, mzb = projectile_loads(t, y[4], y[9], y[10], y[5], p)
    return fpx, fpy, mzp, mxx, mxy, myy, a66, kx, ky, kz, dT_dt, frozen, fbx, fby, mzb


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
def solve_tension(t, y, p):
    """(tension, accelerations, power): the riser tension (the stabilized constraint's, or the
    elastic law's), the bodies' accelerations and the energy balance's dh/dt."""
    loads = _loads(t, y, p)
    d, d_dot, _, _ = riser_geometry(y, p)
    if p[P.ELASTIC] != 0.0:
        tension = elastic_tension(d, d_dot, p)
    else:
        zo, o2 = p[ZETA_OMEGA], p[OMEGA2]
        r0 = _constraint_residual(y, _body_accelerations(t, y, p, 0.0, loads), p, zo, o2)
        r1 = _constraint_residual(y, _body_accelerations(t, y, p, 1.0, loads), p, zo, o2)
        tension = -r0 / (r1 - r0)  # the residual is affine in T
    fpx, fpy, mzp, dT_dt, frozen = loads[0], loads[1], loads[2], loads[10], loads[11]
    fbx, fby, mzb = loads[12], loads[13], loads[14]
    dh = power_from(
        PowerTerms(
            vxp=y[6],
            vyp=y[7],
            dphip=y[8],
            fpx=fpx,
            fpy=fpy,
            mzp=mzp,
            vxb=y[9],
            vyb=y[10],
            dphib=y[11],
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
    return tension, _body_accelerations(t, y, p, tension, loads), dh


@njit(cache=True)
def rhs(t, y, p, out):
    for i in range(6):
        out[i] = y[6 + i]
    _, acc, dh = solve_tension(t, y, p)
    for i in range(6):
        out[6 + i] = acc[i]
    out[12] = dh


@njit(cache=True)
def events(t, y, p):
    g = np.empty(5)
    g[2] = g[3] = g[4] = 1.0  # the rigid riser's: never crossed
    g[0] = y[4] - p[P.STOP_ALTITUDE]
    g[1] = y[4] - p[P.DESIGN_ALTITUDE]
    if p[P.ELASTIC] != 0.0:
        d, d_dot, _, _ = riser_geometry(y, p)
        riser_event_values(g, d, d_dot, p)
        # d = |A − C| cannot go negative: bodies that pass through each other show only as a
        # minimum of d, which a step can straddle; stop at every minimum and look there
        g[4] = -d * d_dot
    return g


@njit(cache=True)
def tensions(ts, ys, p):
    out = np.empty(ys.shape[0])
    for i in range(ys.shape[0]):
        out[i], _, _ = solve_tension(ts[i], ys[i], p)
    return out


KERNEL = specialize(rhs, events)


def riser_of(y: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    d, d_dot, _, _ = riser_geometry(y, p)
    return d, d_dot


@dataclass(frozen=True)
class NewtonSettings(BackendSettings):
    """Numerical settings of ``newton``: compiled DOP853 plus Baumgarte stabilization."""

    rtol: float = 1e-11
    atol: float = 1e-11
    max_step: float = 0.5
    baumgarte_omega: float = 20.0  # rad/s, natural frequency of the drift correction
    baumgarte_zeta: float = 1.0  # critically damped
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["newton"]
    max_drift: float = DRIFT_LIMIT["newton"]  # m, | |A − C| − lc | of the rigid riser
    # the spatial model's unit quaternions (MODEL.md §11.1): the rate (1/s) at which the norm
    # is pulled back to 1, and the largest | |q| − 1 | before a run fails
    quaternion_gain: float = 20.0
    max_quaternion_drift: float = QUATERNION_DRIFT_LIMIT["newton"]

    def validate(self):
        problem = self.check_tolerances() or self.check_positive(
            "max_step", "max_drift", "max_quaternion_drift"
        )
        if problem:
            return problem
        if self.baumgarte_omega < 0 or self.baumgarte_zeta < 0:
            return "baumgarte_omega", "stabilization gains must not be negative"
        if self.baumgarte_omega > 1e4:
            return "baumgarte_omega", "must not exceed 1e4 rad/s"
        if not 0.0 <= self.quaternion_gain <= 1e4:
            return "quaternion_gain", "must lie in [0, 1e4] 1/s"
        return None


class NewtonBackend(Backend):
    name = "newton"
    description = (
        "Newton-Euler in maximal coordinates, riser tension solved explicitly (or "
        "the elastic riser's law)"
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
                0.0,
            ]
        )
        return y0, pp

    def prepare(self, scenario, start, p, settings):
        if scenario.simulation.spatial:
            spatial_prepare_kernel(start, p, settings)
            return
        y0, pp = self._setup(start, p, settings)
        precompile(KERNEL, y0, start.time, pp, EVENT_KINDS)
        tensions(np.array([start.time]), y0[None, :], pp)

    def _solve(self, scenario, start, p, settings):
        if scenario.simulation.spatial:
            return solve_spatial(self.name, scenario, start, p, settings)
        y0, pp = self._setup(start, p, settings)
        sim = scenario.simulation

        riser_mode = configurator(riser_of, RISER_EVENT)

        def configure(params, t, y, cause):
            if cause == APPROACH_EVENT:
                d, _ = riser_of(y, params)
                if closing_on_each_other(d, params):
                    raise BackendError(
                        f"the riser's length fell below 1e-3 of its unstretched length at "
                        f"t = {t:.6g} s: the bodies close on each other"
                    )
            return riser_mode(params, t, y, cause)

        def run(t_end, dt_out):
            return solve(
                KERNEL,
                y0,
                start.time,
                t_end,
                dt_out,
                pp,
                kinds=EVENT_KINDS,
                rtol=settings.rtol,
                atol=settings.atol,
                max_step=settings.max_step,
                breakpoints=P.time_breakpoints(p),
                configure=configure,
            )

        sol = run(start.time + sim.max_time, sim.output_step)
        raw = solution_to_raw(self.name, sol, closing_event=CLOSING_EVENT)
        raw.fine = opening_series(
            run,
            lambda tt, yy, pv: tensions(tt, yy, np.concatenate((pv, pp[P.N_PARAMS :]))),
            start.time,
            p,
            sim.max_time,
        )
        if p[P.ELASTIC] != 0.0:
            raw.events["riser_switches"] = switch_events(sol, p, RISER_EVENT)

        def channels_of(s):
            ys = s.y
            qq, dqq, length, rate = minimal_from_maximal(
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
            return {
                "t": s.t,
                "q": qq,
                "dq": dqq,
                "tension": tensions(s.t, ys, pp),
                "riser_length": length,
                "riser_rate": rate,
                "work": ys[:, 12],
                "x_b": ys[:, 3],
                "y_b": ys[:, 4],
                "vx_b": ys[:, 9],
                "vy_b": ys[:, 10],
            }

        raw.channels.update(channels_of(sol))
        raw.rows_at = rows_from_runs(run, channels_of)
        if "design_altitude" in raw.events:
            e = sol.event_y[1]
            raw.events["design_altitude"]["v_b"] = math.hypot(e[9], e[10])
        return raw
