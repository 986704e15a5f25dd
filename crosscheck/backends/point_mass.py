"""``point-mass``: the paper's simplified Newton model (its literature [2, 4]).

The whole system is one point mass mp + mb at the combined CM, with the summed drag of both
bodies, ½ρ|u|²(CTp S(τ) + CDb Sb) along −û, ρ at the CM and u the CM's velocity relative to
the air (:func:`~crosscheck.physics.loads.point_mass_acceleration`,
:func:`~crosscheck.physics.loads.drag_area`).  No attitude, no tension, no apparent mass,
and no riser: an elastic-riser scenario is not applicable.  For the output, B's CM is placed
ahead of the combined CM along its velocity relative to the air, at the distance the
straight chain puts it (mp/(mp+mb)·(lp + lc + lb)), and P's CM behind it.  A spatial scenario
runs the same model in three dimensions (:mod:`.point_mass_spatial`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from ..integrate import RECORD, TERMINAL, precompile, solve, specialize
from ..physics import params as P
from ..physics.loads import drag_area, point_mass_acceleration
from ..physics.switching import configurator
from ..physics.wind import relative_velocity
from ..tolerances import ENERGY_RESIDUAL_LIMIT
from .base import Backend, BackendSettings, Capability, rows_from_runs, solution_to_raw
from .point_mass_spatial import precompile3, solve3

EVENT_KINDS = (TERMINAL, RECORD)  # stop, design altitude (B's CM)


@njit(cache=True)
def rhs(t, y, p, out):
    """State (x, y, vx, vy, W): the combined CM and the work W of the drag, J."""
    m = p[P.MP] + p[P.MB]
    ax, ay, dw = point_mass_acceleration(t, y[1], y[2], y[3], m, drag_area(t, p), p)
    out[0], out[1], out[2], out[3], out[4] = y[2], y[3], ax, ay, dw


@njit(cache=True)
def _offset(t, y, p):
    """B's CM offset ahead of the combined CM along the velocity relative to the air (the
    chain streams downwind of the projectile, as at deployment)."""
    ux, uy = relative_velocity(y[2], y[3], y[1], t, p)
    u = math.hypot(ux, uy)
    if u == 0.0:
        return 0.0, 0.0
    d = p[P.MP] / (p[P.MP] + p[P.MB]) * (p[P.LP] + p[P.LC] + p[P.LB])
    return d * ux / u, d * uy / u


@njit(cache=True)
def _directions(ts, ys, p):
    """The unit air-relative velocity (n, 2) at every sample."""
    out = np.zeros((ys.shape[0], 2))
    d = p[P.MP] / (p[P.MP] + p[P.MB]) * (p[P.LP] + p[P.LC] + p[P.LB])
    for i in range(ys.shape[0]):
        ox, oy = _offset(ts[i], ys[i], p)
        out[i, 0], out[i, 1] = ox / d, oy / d
    return out


@njit(cache=True)
def events(t, y, p):
    yb = y[1] + _offset(t, y, p)[1]
    return np.array([yb - p[P.STOP_ALTITUDE], yb - p[P.DESIGN_ALTITUDE]])


KERNEL = specialize(rhs, events)


@dataclass(frozen=True)
class PointMassSettings(BackendSettings):
    """Numerical settings of ``point-mass`` (compiled DOP853)."""

    rtol: float = 1e-11
    atol: float = 1e-11
    max_energy_residual: float = ENERGY_RESIDUAL_LIMIT["point-mass"]

    def validate(self):
        return self.check_tolerances()


class PointMassBackend(Backend):
    name = "point-mass"
    description = "the paper's simplified Newton model: one point mass, summed drag"
    capabilities = Capability.INFLATION | Capability.WIND | Capability.SPATIAL
    integrator = "DOP853 (compiled)"
    Settings = PointMassSettings

    def engine_version(self) -> str:
        return f"numba {numba.__version__}"

    @staticmethod
    def _initial(start, p):
        """The combined CM's position and velocity at deployment."""
        mp, mb = p[P.MP], p[P.MB]
        xc = (mp * start.q[0] + mb * start.x_b) / (mp + mb)
        yc = (mp * start.q[1] + mb * start.y_b) / (mp + mb)
        return np.array([xc, yc, start.vx, start.vy, 0.0])

    def prepare(self, scenario, start, p, settings):
        if scenario.simulation.spatial:
            precompile3(start, p)
            return
        precompile(KERNEL, self._initial(start, p), start.time, p, EVENT_KINDS)

    def _solve(self, scenario, start, p, settings):
        if scenario.simulation.spatial:
            return solve3(self.name, scenario, start, p, settings)
        mp, mb = p[P.MP], p[P.MB]
        m = mp + mb
        y0 = self._initial(start, p)
        sim = scenario.simulation

        def run(t_end, dt_out):
            return solve(
                KERNEL,
                y0,
                start.time,
                t_end,
                dt_out,
                p,
                kinds=EVENT_KINDS,
                rtol=settings.rtol,
                atol=settings.atol,
                breakpoints=P.time_breakpoints(p),
                configure=configurator(None, -1),
            )

        def channels_of(s):
            ys = s.y
            v = np.hypot(ys[:, 2], ys[:, 3])
            e = _directions(s.t, ys, p)
            ux, uy = e[:, 0], e[:, 1]
            ahead = mp / m * (p[P.LP] + p[P.LC] + p[P.LB])
            behind = mb / m * (p[P.LP] + p[P.LC] + p[P.LB])
            theta = np.arctan2(ys[:, 3], ys[:, 2])
            return {
                # the point mass's own energy balance: E = ½ m v² + m g y, W = ∫ drag·v dt
                "energy": 0.5 * m * v * v + m * p[P.G] * ys[:, 1],
                "work": ys[:, 4],
                "t": s.t,
                "x_b": ys[:, 0] + ahead * ux,
                "y_b": ys[:, 1] + ahead * uy,
                "x_p": ys[:, 0] - behind * ux,
                "y_p": ys[:, 1] - behind * uy,
                "dx_p": ys[:, 2],
                "dy_p": ys[:, 3],
                "vx_b": ys[:, 2],
                "vy_b": ys[:, 3],
                "v_b": v,
                "v_p": v,
                "theta_b": theta,
                "theta_p": theta,
            }

        sol = run(start.time + sim.max_time, sim.output_step)
        raw = solution_to_raw(self.name, sol)
        raw.channels.update(channels_of(sol))
        raw.rows_at = rows_from_runs(run, channels_of)
        if "design_altitude" in raw.events:
            e = sol.event_y[1]
            raw.events["design_altitude"]["v_b"] = math.hypot(e[2], e[3])
        return raw
