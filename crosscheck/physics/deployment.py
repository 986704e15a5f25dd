"""Phase 1 (ballistic) and the deployment state (MODEL.md §5, §10.2, §10.3).

:func:`prepare` is what every backend starts from: the deployment state and the packed
parameters completed at deployment (the deployment time and the inflation's fill time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..integrate import RECORD, solve, specialize
from . import params as P
from .inflation import fill_time
from .loads import point_mass_acceleration
from .wind import relative_velocity

BALLISTIC_SAMPLE = 0.05  # s between the samples of the ballistic path kept for the report
# the ballistic parameters follow the packed array: m0, CD0·S0
_M0, _CDA0 = P.N_PARAMS, P.N_PARAMS + 1


@dataclass(frozen=True)
class BallisticPath:
    """The closed projectile's point-mass flight from launch to deployment."""

    t: np.ndarray  # s
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray


@dataclass(frozen=True)
class DeploymentState:
    """The common initial state of every backend's descent (line stretch).

    ``q`` = (xp, yp, φp, φc, φb) and ``dq`` its rates; ``d``, ``d_dot`` the riser length and
    its rate (lc and 0 for the rigid riser; lc and Δv at line stretch for the elastic one).
    B's CM is at (x_b, y_b) with velocity (vx, vy); ``airspeed`` is |v_b − w| there.
    """

    time: float
    q: np.ndarray
    dq: np.ndarray
    x_b: float
    y_b: float
    vx: float
    vy: float
    d: float
    d_dot: float
    airspeed: float

    @property
    def flight_path_angle(self) -> float:
        """θ = atan2(vy, vx) of B's inertial velocity, rad."""
        return math.atan2(self.vy, self.vx)

    @property
    def state(self) -> np.ndarray:
        """(q, q̇) as one array of 10 (the rigid riser's coordinates)."""
        return np.concatenate((self.q, self.dq))

    @property
    def state_with_length(self) -> np.ndarray:
        """(q, d, q̇, ḋ) as one array of 12 (the elastic riser's six coordinates)."""
        return np.concatenate((self.q, [self.d], self.dq, [self.d_dot]))


@njit(cache=True)
def _ballistic_rhs(t, y, p, out):
    ax, ay, _ = point_mass_acceleration(t, y[1], y[2], y[3], p[_M0], p[_CDA0], p)
    out[0], out[1], out[2], out[3] = y[2], y[3], ax, ay


@njit(cache=True)
def _ballistic_events(t, y, p):
    return np.array([1.0])


BALLISTIC = specialize(_ballistic_rhs, _ballistic_events)


def integrate_ballistic(rhs, s0, flight, pb, t_end, rtol, atol):
    """The ballistic phase's solution from the launch state ``s0`` to ``t_end`` (default: the
    deployment time), sampled every :data:`BALLISTIC_SAMPLE` s with the exact end state last;
    planar (:data:`BALLISTIC`) or spatial, by ``rhs``.  A failed integration is a
    BackendError naming the time."""
    t_end = flight.deploy_time if t_end is None else t_end
    sol = solve(rhs, s0, 0.0, t_end, BALLISTIC_SAMPLE, pb, kinds=(RECORD,), rtol=rtol, atol=atol)
    if sol.failed:
        from ..errors import BackendError

        raise BackendError(
            f"ballistic phase: integration failed near t = {sol.t[-1]:.6g} s: {sol.message}"
        )
    return sol


def ballistic_path(
    flight, p: np.ndarray, t_end: float | None = None, rtol: float = 1e-12, atol: float = 1e-9
) -> BallisticPath:
    """Integrate the point-mass ballistic phase, m0 v̇ = −½ρ|u|² CD0 S0 û − m0 g ŷ, u = v − w.

    Launched at (0, launch_altitude) with launch_speed at launch_angle_deg; sampled every
    :data:`BALLISTIC_SAMPLE` s, with the exact state at ``t_end`` (the deployment) last.
    """
    pb = np.concatenate((p, [flight.mass, flight.drag_coefficient * flight.reference_area]))
    th = math.radians(flight.launch_angle_deg)
    s0 = np.array(
        [
            0.0,
            flight.launch_altitude,
            flight.launch_speed * math.cos(th),
            flight.launch_speed * math.sin(th),
        ]
    )
    sol = integrate_ballistic(BALLISTIC, s0, flight, pb, t_end, rtol, atol)
    y = sol.y
    return BallisticPath(t=sol.t, x=y[:, 0], y=y[:, 1], vx=y[:, 2], vy=y[:, 3])


def chain_state(
    t: float, x_b: float, y_b: float, vx: float, vy: float, p: np.ndarray
) -> DeploymentState:
    """The system at line stretch: straight along B's air-relative velocity (MODEL.md §5).

    All three angles equal −atan2(u) (u = v_b − w: the canopy streams downwind; in still air
    the flight-path angle), angular rates are zero, and P's CM lies lp + d + lb behind B's CM.
    Every point moves with B's velocity, except that with an elastic riser the canopy moves
    slower by the stretch speed Δv along û, so ḋ = Δv.  Raises ValueError at zero airspeed.
    """
    ux, uy = relative_velocity(vx, vy, y_b, t, p)
    airspeed = math.hypot(ux, uy)
    if airspeed == 0.0:
        raise ValueError("zero airspeed at deployment leaves the deployment angles undefined")
    phi = -math.atan2(uy, ux)
    ex, ey = ux / airspeed, uy / airspeed
    d = p[P.LC]
    dv = p[P.STRETCH_SPEED] if p[P.ELASTIC] != 0.0 else 0.0
    length = p[P.LP] + d + p[P.LB]
    xp = x_b - length * ex
    yp = y_b - length * ey
    q = np.array([xp, yp, phi, phi, phi])
    dq = np.array([vx - dv * ex, vy - dv * ey, 0.0, 0.0, 0.0])
    return DeploymentState(
        time=t, q=q, dq=dq, x_b=x_b, y_b=y_b, vx=vx, vy=vy, d=d, d_dot=dv, airspeed=airspeed
    )


def deployment_state(scenario, p: np.ndarray | None = None) -> DeploymentState:
    """The deployment state of a scenario: from [deployment], or by flying [flight].

    Raises :class:`crosscheck.scenario.ScenarioError` when the stop altitude is not below the
    deployment altitude, or at zero airspeed.
    """
    from ..scenario import ScenarioError

    p = P.pack(scenario) if p is None else p
    if scenario.deployment is not None:
        d = scenario.deployment
        t, x, y, vx, vy = d.time, d.x, d.y, d.vx, d.vy
        key = "deployment.vx"
    else:
        path = ballistic_path(scenario.flight, p)
        t, x, y, vx, vy = path.t[-1], path.x[-1], path.y[-1], path.vx[-1], path.vy[-1]
        key = "flight.deploy_time"
    stop = scenario.simulation.stop_altitude
    if stop >= y:
        where = (
            "[deployment]"
            if scenario.deployment is not None
            else (f"where [flight] puts the projectile at t = {t:g} s")
        )
        raise ScenarioError(
            scenario.source,
            "simulation.stop_altitude",
            stop,
            f"must be below the deployment altitude {y:.6g} m ({where})",
        )
    try:
        return chain_state(t, x, y, vx, vy, p)
    except ValueError as exc:
        value = (
            scenario.deployment.vx
            if scenario.deployment is not None
            else scenario.flight.deploy_time
        )
        raise ScenarioError(scenario.source, key, value, str(exc)) from None


def prepare(scenario) -> tuple[DeploymentState, np.ndarray]:
    """The deployment state and the packed parameters completed there (t_d, t_f)."""
    p = P.pack(scenario)
    start = deployment_state(scenario, p)
    return start, with_deployment(p, scenario, start.time, start.airspeed)


def with_deployment(p: np.ndarray, scenario, time: float, airspeed: float) -> np.ndarray:
    """``p`` completed at deployment: the deployment time t_d and the fill time t_f.

    ``airspeed`` is the projectile's airspeed at deployment, v_d (m/s), which sets
    t_f = n·dp/v_d for a fill constant n.
    """
    out = p.copy()
    out[P.DEPLOY_TIME] = time
    if scenario.inflation is not None:
        out[P.FILL_TIME] = fill_time(scenario, airspeed)
    return out
