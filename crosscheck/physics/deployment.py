"""Phase 1 (ballistic) and the deployment state (MODEL.md §5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from . import params as P
from .atmosphere import density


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
    """The common initial state of every backend's descent.

    ``q`` = (xp, yp, φp, φc, φb) and ``dq`` its rates; B's CM is at (x_b, y_b) with (vx, vy).
    """

    time: float
    q: np.ndarray
    dq: np.ndarray
    x_b: float
    y_b: float
    vx: float
    vy: float

    @property
    def flight_path_angle(self) -> float:
        return math.atan2(self.vy, self.vx)

    @property
    def state(self) -> np.ndarray:
        """(q, q̇) as one array of 10."""
        return np.concatenate((self.q, self.dq))


def ballistic_path(
    flight,
    environment_params: np.ndarray,
    t_end: float | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-9,
) -> BallisticPath:
    """Integrate the point-mass ballistic phase: m0 v̇ = −½ρv² CD0 S0 u − m0 g ŷ."""
    p = environment_params
    k = 0.5 * flight.drag_coefficient * flight.reference_area / flight.mass
    g = p[P.G]

    def rhs(_t, s):
        v = math.hypot(s[2], s[3])
        c = k * density(s[1], p) * v
        return (s[2], s[3], -c * s[2], -c * s[3] - g)

    th = math.radians(flight.launch_angle_deg)
    s0 = (
        0.0,
        flight.launch_altitude,
        flight.launch_speed * math.cos(th),
        flight.launch_speed * math.sin(th),
    )
    t_end = flight.deploy_time if t_end is None else t_end
    sol = solve_ivp(rhs, (0.0, t_end), s0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
    t = np.linspace(0.0, t_end, max(2, int(t_end / 0.05) + 1))
    x, y, vx, vy = sol.sol(t)
    x[-1], y[-1], vx[-1], vy[-1] = sol.y[:, -1]
    return BallisticPath(t=t, x=x, y=y, vx=vx, vy=vy)


def chain_state(
    t: float, x_b: float, y_b: float, vx: float, vy: float, p: np.ndarray
) -> DeploymentState:
    """The system just after deployment: straight along the path, all points at B's velocity.

    All three angles equal −θ (θ the flight-path angle), angular rates are zero, and P's CM
    lies lp + lc + lb behind B's CM.
    """
    theta = math.atan2(vy, vx)
    phi = -theta
    length = p[P.LP] + p[P.LC] + p[P.LB]
    xp = x_b - length * math.cos(phi)
    yp = y_b + length * math.sin(phi)
    q = np.array([xp, yp, phi, phi, phi])
    dq = np.array([vx, vy, 0.0, 0.0, 0.0])
    return DeploymentState(time=t, q=q, dq=dq, x_b=x_b, y_b=y_b, vx=vx, vy=vy)


def deployment_state(scenario) -> DeploymentState:
    """The deployment state of a scenario: from [deployment], or by flying [flight].

    Raises :class:`crosscheck.scenario.ScenarioError` when the stop altitude is not below the
    deployment altitude.
    """
    from ..scenario import ScenarioError

    p = P.pack(scenario)
    if scenario.deployment is not None:
        d = scenario.deployment
        state = chain_state(d.time, d.x, d.y, d.vx, d.vy, p)
    else:
        path = ballistic_path(scenario.flight, p)
        state = chain_state(path.t[-1], path.x[-1], path.y[-1], path.vx[-1], path.vy[-1], p)
    stop = scenario.simulation.stop_altitude
    if stop >= state.y_b:
        raise ScenarioError(
            scenario.source,
            "simulation.stop_altitude",
            stop,
            f"must be below the deployment altitude {state.y_b:.6g} m",
        )
    return state
