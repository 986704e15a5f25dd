"""``point-mass`` in three dimensions (MODEL.md §11.6): the combined point mass mp + mb at the
system's CM under the summed drag ½ρ|u|²(CTp S(τ) + CDb Sb) along −û, u = v − w(r, t)
(:func:`~crosscheck.physics.spatial_loads.point_mass_acceleration3`) and its weight.

As in the plane (:mod:`.point_mass`), B's CM is placed ahead of the combined CM along its
air-relative velocity at the distance the straight chain puts it, mp/(mp + mb)·(lp + lc + lb),
and P's CM behind it; both move with the CM's velocity.  The raw channels are ``t``, ``r_b``,
``v_b``, ``r_p``, ``v_p`` and the point mass's own ``energy`` and ``work``
(:mod:`.spatial_columns`); no attitude, no tension.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..integrate import RECORD, TERMINAL, precompile, solve, specialize
from ..physics import params as P
from ..physics.frames import norm
from ..physics.loads import drag_area
from ..physics.spatial_loads import point_mass_acceleration3
from ..physics.spatial_wind import relative_velocity3
from ..physics.switching import configurator
from .base import rows_from_runs, solution_to_raw

EVENT_KINDS = (TERMINAL, RECORD)  # stop, design altitude (B's CM)


@njit(cache=True)
def rhs3(t, y, p, out):
    """State (r, v, W): the combined CM (world axes) and the work W of the drag, J."""
    a, power = point_mass_acceleration3(t, y[0:3], y[3:6], p[P.MP] + p[P.MB], drag_area(t, p), p)
    out[0], out[1], out[2] = y[3], y[4], y[5]
    out[3], out[4], out[5] = a[0], a[1], a[2]
    out[6] = power


@njit(cache=True)
def _ahead(t, y, p):
    """B's CM offset from the combined CM: along the unit air-relative velocity, at the
    straight chain's distance (0 where the CM is at rest relative to the air)."""
    u = relative_velocity3(y[3:6], y[0:3], t, p)
    speed = norm(u)
    if speed == 0.0:
        return u * 0.0
    return p[P.MP] / (p[P.MP] + p[P.MB]) * (p[P.LP] + p[P.LC] + p[P.LB]) * u / speed


@njit(cache=True)
def offsets(ts, ys, p):
    """(n, 3): :func:`_ahead` at every sample."""
    out = np.zeros((ys.shape[0], 3))
    for i in range(ys.shape[0]):
        out[i] = _ahead(ts[i], ys[i], p)
    return out


@njit(cache=True)
def events3(t, y, p):
    yb = y[1] + _ahead(t, y, p)[1]
    return np.array([yb - p[P.STOP_ALTITUDE], yb - p[P.DESIGN_ALTITUDE]])


KERNEL3 = specialize(rhs3, events3)


def initial_state(start, p: np.ndarray) -> np.ndarray:
    """The combined CM's position and velocity at deployment, and W = 0.  With a stretch
    speed P moves slower than B; the point mass, which has no riser, takes B's velocity as
    the planar one does."""
    mp, mb = p[P.MP], p[P.MB]
    r = (mp * np.asarray(start.r_p) + mb * np.asarray(start.r_b)) / (mp + mb)
    return np.concatenate((r, np.asarray(start.v_b, dtype=float), [0.0]))


def precompile3(start, p: np.ndarray) -> None:
    precompile(KERNEL3, initial_state(start, p), start.time, p, EVENT_KINDS)


def solve3(name: str, scenario, start, p: np.ndarray, settings):
    """The spatial point-mass descent as a :class:`~crosscheck.backends.base.RawSolution`."""
    mp, mb = p[P.MP], p[P.MB]
    m = mp + mb
    y0 = initial_state(start, p)
    sim = scenario.simulation

    def run(t_end, dt_out):
        return solve(
            KERNEL3,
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
        r, v = ys[:, 0:3], ys[:, 3:6]
        ahead = offsets(s.t, np.ascontiguousarray(ys), p)
        behind = -mb / mp * ahead if mp > 0.0 else ahead * 0.0
        speed2 = np.einsum("ij,ij->i", v, v)
        return {
            # the point mass's own energy balance: E = ½ m |v|² + m g y, W = ∫ drag·v dt
            "energy": 0.5 * m * speed2 + m * p[P.G] * r[:, 1],
            "work": ys[:, 6],
            "t": s.t,
            "r_b": r + ahead,
            "v_b": v.copy(),
            "r_p": r + behind,
            "v_p": v.copy(),
        }

    sol = run(start.time + sim.max_time, sim.output_step)
    raw = solution_to_raw(name, sol)
    raw.channels.update(channels_of(sol))
    raw.rows_at = rows_from_runs(run, channels_of)
    if "design_altitude" in raw.events:
        e = sol.event_y[1]
        raw.events["design_altitude"]["v_b"] = math.sqrt(e[3] ** 2 + e[4] ** 2 + e[5] ** 2)
    return raw
