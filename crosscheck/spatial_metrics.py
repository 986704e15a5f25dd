"""What a recovery engineer asks of a spatial descent (MODEL.md §11), from a run's table.

Free of I/O: every function takes the columns of §11.5 (a :class:`~crosscheck.trajectory.
Trajectory`'s ``data``, or any mapping of column name -> array) and the scenario where the line
of fire is needed, and returns numbers.

- :func:`line_of_fire`: the point and direction d̂ = h(ψ) of the line of fire (the launch point
  and ψ0 with ``[flight]``, else the deployment point and ``deployment.azimuth_deg``);
- :func:`cross_range`: the signed horizontal distance from that line, positive toward
  h(ψ + 90°) (+z for ψ = 0), m;
- :func:`axis_spin`: ω·e of a body at every row (its spin about its own axis, rad/s);
- :func:`spatial_outputs`: the landing point, the cross-range drift, the largest total angle
  of attack of each body (the coning) and the spin at the stop, the outputs ``landing_x``,
  ``landing_z``, ``cross_range``, ``max_alpha_p``, ``max_alpha_b``, ``spin_at_stop``.

A point-mass run (``t, r_b, v_b`` only) has no attitude: its angles and spin are NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

__all__ = [
    "OUTPUTS",
    "axis_spin",
    "cross_range",
    "line_of_fire",
    "max_alpha",
    "spatial_outputs",
]

#: output name -> (meaning, unit)
OUTPUTS: dict[str, tuple[str, str]] = {
    "landing_x": ("downrange x_b at the stop", "m"),
    "landing_z": ("cross-range z_b at the stop", "m"),
    "cross_range": ("signed distance of the stop point from the line of fire", "m"),
    "max_alpha_p": ("largest total angle of attack of the parachute", "rad"),
    "max_alpha_b": ("largest total angle of attack of the projectile", "rad"),
    "spin_at_stop": ("the projectile's spin ω_b·e_b at the stop", "rad/s"),
}


def _column(data, name: str) -> np.ndarray | None:
    if name not in data:
        return None
    v = np.asarray(data[name], dtype=float)
    return v if np.isfinite(v).any() else None


def line_of_fire(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(origin, d̂): a point of the line of fire (x, 0, z) and its direction h(ψ), world axes.

    With ``[flight]`` the launch point (0, h0, 0) and ψ0 = ``flight.azimuth_deg``; without, the
    deployment point and ``deployment.azimuth_deg`` (MODEL.md §11.4); both default to 0."""
    flight, dep = scenario.flight, scenario.deployment
    if flight is not None:
        origin = np.zeros(3)
        psi = flight.azimuth_deg or 0.0
    else:
        origin = np.array([dep.x, 0.0, dep.z or 0.0])
        psi = dep.azimuth_deg or 0.0
    a = math.radians(psi)
    return origin, np.array([math.cos(a), 0.0, math.sin(a)])


def cross_range(x, z, origin: np.ndarray, direction: np.ndarray):
    """The signed horizontal distance of (x, z) from the line through ``origin`` along
    ``direction`` (a horizontal unit vector d̂), positive toward d̂ × ŷ = h(ψ + 90°), m."""
    side = np.array([-direction[2], 0.0, direction[0]])  # d̂ × ŷ
    return (np.asarray(x, dtype=float) - origin[0]) * side[0] + (
        np.asarray(z, dtype=float) - origin[2]
    ) * side[2]


def axis_spin(data: Mapping, body: str) -> np.ndarray | None:
    """ω·e of ``body`` ("p" or "b") at every row, rad/s; None without its axis and rates."""
    cols = [_column(data, f"omega_{a}_{body}") for a in "xyz"]
    axes = [_column(data, f"e{a}_{body}") for a in "xyz"]
    if any(c is None for c in cols) or any(e is None for e in axes):
        return None
    return cols[0] * axes[0] + cols[1] * axes[1] + cols[2] * axes[2]


def max_alpha(data: Mapping, body: str) -> tuple[float, float] | None:
    """(largest α_t of ``body``, rad; the time of it, s), or None without the angle."""
    alpha = _column(data, f"alpha_{body}")
    if alpha is None:
        return None
    i = int(np.nanargmax(alpha))
    return float(alpha[i]), float(np.asarray(data["t"], dtype=float)[i])


def spatial_outputs(data: Mapping, scenario) -> dict[str, float]:
    """The outputs of :data:`OUTPUTS` of one spatial run (NaN where the run lacks the
    quantity: a point mass has no attitude); the stop is the table's last row."""
    origin, direction = line_of_fire(scenario)
    x = float(np.asarray(data["x_b"], dtype=float)[-1])
    z = float(np.asarray(data["z_b"], dtype=float)[-1])
    out = {
        "landing_x": x,
        "landing_z": z,
        "cross_range": float(cross_range(x, z, origin, direction)),
    }
    for body in ("p", "b"):
        peak = max_alpha(data, body)
        out[f"max_alpha_{body}"] = math.nan if peak is None else peak[0]
    spin = axis_spin(data, "b")
    out["spin_at_stop"] = math.nan if spin is None else float(spin[-1])
    return out
