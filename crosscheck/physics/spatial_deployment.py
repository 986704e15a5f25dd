"""The spatial model's ballistic phase and deployment state (MODEL.md §11.4).

- Launch from (0, h0, 0) with v0 (cos θ0 h(ψ0) + sin θ0 ŷ); the ballistic phase stays a point
  mass, now in three dimensions (a crosswind takes it out of the plane of fire).
- At line stretch every axis (e_p, ê, e_b) lies along the projectile's air-relative velocity
  û_d; B's CM is at the ballistic (or given) position and P's CM lp + lc + lb behind it; B and
  A move with v_b, P and C with v_b − Δv û_d; ω_b = spin_rate e_b + omega_b, ω_p = omega_p.
- The transverse axes are those of :func:`~crosscheck.physics.frames.axis_frame` (the planar
  ones in the plane; the line of fire orients a vertical û_d).

The planar :func:`~crosscheck.physics.deployment.chain_state` is this state embedded in
z = 0 (``tests/test_spatial_physics.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..integrate import specialize
from . import params as P
from .deployment import integrate_ballistic, with_deployment
from .frames import axis_frame, horizontal, quaternion_from_matrix
from .spatial_loads import point_mass_acceleration3
from .spatial_wind import relative_velocity3

_M0, _CDA0 = P.N_PARAMS, P.N_PARAMS + 1  # the ballistic parameters follow the packed array


@dataclass(frozen=True)
class SpatialBallisticPath:
    """The closed projectile's point-mass flight from launch to deployment, in 3-D."""

    t: np.ndarray  # s
    r: np.ndarray  # (n, 3) m
    v: np.ndarray  # (n, 3) m/s


@dataclass(frozen=True)
class SpatialDeploymentState:
    """The common initial state of a spatial descent (line stretch), world axes.

    ``q_p``, ``q_b``: unit quaternions (w, x, y, z) of P and B (body → world); ``d``,
    ``d_dot`` the riser's length and rate; ``airspeed`` = |v_b − w| at B's CM.
    """

    time: float
    r_p: np.ndarray
    v_p: np.ndarray
    q_p: np.ndarray
    omega_p: np.ndarray
    r_b: np.ndarray
    v_b: np.ndarray
    q_b: np.ndarray
    omega_b: np.ndarray
    d: float
    d_dot: float
    airspeed: float

    @property
    def y_b(self) -> float:
        """B's CM altitude at deployment, m (as the planar state's ``y_b``: the density of the
        opening-load factor is taken there)."""
        return float(self.r_b[1])

    @property
    def axis(self) -> np.ndarray:
        """û_d: the common direction of every axis at deployment."""
        return (self.r_b - self.r_p) / np.linalg.norm(self.r_b - self.r_p)


@njit(cache=True)
def _ballistic_rhs3(t, y, p, out):
    a, _ = point_mass_acceleration3(t, y[0:3], y[3:6], p[_M0], p[_CDA0], p)
    out[0], out[1], out[2] = y[3], y[4], y[5]
    out[3], out[4], out[5] = a[0], a[1], a[2]


@njit(cache=True)
def _ballistic_events3(t, y, p):
    return np.array([1.0])


BALLISTIC3 = specialize(_ballistic_rhs3, _ballistic_events3)


def launch_velocity(flight, p: np.ndarray) -> np.ndarray:
    """v0 (cos θ0 h(ψ0) + sin θ0 ŷ), m/s."""
    th = math.radians(flight.launch_angle_deg)
    v = flight.launch_speed * math.cos(th) * horizontal(p[P.AZIMUTH])
    v[1] = flight.launch_speed * math.sin(th)
    return v


def spatial_ballistic_path(
    flight, p: np.ndarray, t_end: float | None = None, rtol: float = 1e-12, atol: float = 1e-9
) -> SpatialBallisticPath:
    """Integrate the ballistic phase m0 v̇ = −½ρ|u|² CD0 S0 û − m0 g ŷ, u = v − w, in 3-D."""
    pb = np.concatenate((p, [flight.mass, flight.drag_coefficient * flight.reference_area]))
    s0 = np.concatenate(([0.0, flight.launch_altitude, 0.0], launch_velocity(flight, p)))
    sol = integrate_ballistic(BALLISTIC3, s0, flight, pb, t_end, rtol, atol)
    return SpatialBallisticPath(t=sol.t, r=sol.y[:, 0:3], v=sol.y[:, 3:6])


def spatial_chain_state(
    t: float,
    r_b: np.ndarray,
    v_b: np.ndarray,
    p: np.ndarray,
    omega_p: np.ndarray | None = None,
    omega_b: np.ndarray | None = None,
) -> SpatialDeploymentState:
    """The system at line stretch, straight along B's air-relative velocity (MODEL.md §11.4).

    ``omega_p``, ``omega_b``: the scenario's angular velocities at deployment (world axes,
    default 0), added to B's spin ``p[SPIN_RATE]`` about its axis.  Raises ValueError at
    zero airspeed (the axes are undefined).
    """
    r_b = np.asarray(r_b, dtype=float)
    v_b = np.asarray(v_b, dtype=float)
    u = relative_velocity3(v_b, r_b, t, p)
    airspeed = float(np.sqrt(u @ u))
    if airspeed == 0.0:
        raise ValueError("zero airspeed at deployment leaves the deployment axes undefined")
    u_hat = u / airspeed
    frame = axis_frame(u_hat, horizontal(p[P.AZIMUTH]))
    q = quaternion_from_matrix(frame)
    d = p[P.LC]
    dv = p[P.STRETCH_SPEED] if p[P.ELASTIC] != 0.0 else 0.0
    r_p = r_b - (p[P.LP] + d + p[P.LB]) * u_hat
    w_p = np.zeros(3) if omega_p is None else np.asarray(omega_p, dtype=float)
    w_b = np.zeros(3) if omega_b is None else np.asarray(omega_b, dtype=float)
    # any rates are consistent with the straight riser: C and A move apart at
    # ḋ = Δv + (ω_b × lb û − ω_p × lp û)·û = Δv, since ω × û ⟂ û
    return SpatialDeploymentState(
        time=t,
        r_p=r_p,
        v_p=v_b - dv * u_hat,
        q_p=q.copy(),
        omega_p=w_p.copy(),
        r_b=r_b.copy(),
        v_b=v_b.copy(),
        q_b=q.copy(),
        omega_b=p[P.SPIN_RATE] * u_hat + w_b,
        d=d,
        d_dot=dv,
        airspeed=airspeed,
    )


def spatial_deployment_state(scenario, p: np.ndarray | None = None) -> SpatialDeploymentState:
    """The deployment state of a spatial scenario: from [deployment], or by flying [flight].

    Raises :class:`crosscheck.scenario.ScenarioError` when the stop altitude is not below the
    deployment altitude, or at zero airspeed, as the planar
    :func:`~crosscheck.physics.deployment.deployment_state`.
    """
    from ..scenario import ScenarioError

    p = P.pack(scenario) if p is None else p
    dep = scenario.deployment
    omega_p = omega_b = None
    if dep is not None:
        t = dep.time
        r = np.array([dep.x, dep.y, dep.z or 0.0])
        v = np.array([dep.vx, dep.vy, dep.vz or 0.0])
        omega_p, omega_b = dep.omega_p, dep.omega_b
        key, value = "deployment.vx", dep.vx
    else:
        path = spatial_ballistic_path(scenario.flight, p)
        t, r, v = float(path.t[-1]), path.r[-1], path.v[-1]
        key, value = "flight.deploy_time", scenario.flight.deploy_time
    stop = scenario.simulation.stop_altitude
    if stop >= r[1]:
        where = (
            "[deployment]"
            if dep is not None
            else f"where [flight] puts the projectile at t = {t:g} s"
        )
        raise ScenarioError(
            scenario.source,
            "simulation.stop_altitude",
            stop,
            f"must be below the deployment altitude {r[1]:.6g} m ({where})",
        )
    try:
        return spatial_chain_state(t, r, v, p, omega_p, omega_b)
    except ValueError as exc:
        raise ScenarioError(scenario.source, key, value, str(exc)) from None


def spatial_prepare(scenario) -> tuple[SpatialDeploymentState, np.ndarray]:
    """The spatial deployment state and the packed parameters completed there (t_d, t_f),
    as :func:`~crosscheck.physics.deployment.prepare` for the plane."""
    p = P.pack(scenario)
    start = spatial_deployment_state(scenario, p)
    return start, with_deployment(p, scenario, start.time, start.airspeed)
