"""The landing facts of a spatial descent, each one number: written once, for the studies'
outputs (:mod:`crosscheck.sweep.outputs`) and the report's summary lines both.  No I/O.

Frame (MODEL.md §11.1): x and z horizontal, y up, h(ψ) = (cos ψ, 0, sin ψ); the line of fire
is the horizontal line along d̂ = h(ψ0), ψ0 the ``[flight] azimuth_deg`` (through the launch
point, the origin), or, without ``[flight]``, the ``[deployment] azimuth_deg`` (through the
given deployment point (x, z)); ψ0 defaults to 0.

- :func:`landing_point`: B's CM (x_b, z_b) at the stop, m (the landing point when the stop
  is the ground);
- :func:`cross_range`: the signed distance of a point from the line of fire, m, positive
  along d̂ × ŷ = (−sin ψ0, 0, cos ψ0), i.e. to the right of an observer looking downrange
  (along d̂, upright along +y): with the line of fire along +x that is +z, so
  ``cross_range = z`` there and a crosswind blowing toward +z drifts the landing to
  positive cross-range;
- :func:`downrange`: the distance along d̂ from the line's origin, m;
- :func:`max_total_angle_of_attack`: the largest α_t of a body over the samples, degrees
  (α_t ≥ 0 of §11.3; NaN for a backend without attitude);
- :func:`spin_at_stop`: B's spin ω_b·e_b at the last row, rad/s (right-handed about e_b; NaN
  without attitude).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "line_of_fire",
    "cross_range",
    "downrange",
    "landing_point",
    "max_total_angle_of_attack",
    "spin_at_stop",
]

NAN = float("nan")


def line_of_fire(scenario) -> tuple[float, float, float]:
    """(x0, z0, ψ0): a point of the line of fire on the ground plane (m) and its azimuth
    (rad): the launch point (0, 0) with ``[flight]``, else the deployment's (x, z)."""
    if scenario.flight is not None:
        return 0.0, 0.0, math.radians(scenario.flight.azimuth_deg or 0.0)
    d = scenario.deployment
    return float(d.x), float(d.z or 0.0), math.radians(d.azimuth_deg or 0.0)


def cross_range(x, z, scenario):
    """Signed distance (m) of the ground point(s) (x, z) from the line of fire, positive
    along d̂ × ŷ = (−sin ψ0, 0, cos ψ0) (to the right looking downrange); scalars or arrays."""
    x0, z0, psi = line_of_fire(scenario)
    return -(np.asarray(x) - x0) * math.sin(psi) + (np.asarray(z) - z0) * math.cos(psi)


def downrange(x, z, scenario):
    """Distance (m) of the ground point(s) (x, z) along d̂ = (cos ψ0, 0, sin ψ0) from the line
    of fire's point (:func:`line_of_fire`); scalars or arrays."""
    x0, z0, psi = line_of_fire(scenario)
    return (np.asarray(x) - x0) * math.cos(psi) + (np.asarray(z) - z0) * math.sin(psi)


def landing_point(trajectory) -> tuple[float, float]:
    """(x_b, z_b) of B's CM at the stop (m), from the run's ``stop`` event; NaN where the run
    records none (z_b is 0 for a planar run, which has no third coordinate)."""
    stop = trajectory.meta.get("events", {}).get("stop", {})
    x = stop.get("x_b")
    z = stop.get("z_b", 0.0 if x is not None else None)
    return (NAN if x is None else float(x)), (NAN if z is None else float(z))


def max_total_angle_of_attack(trajectory, body: str) -> float:
    """The largest total angle of attack α_t of ``body`` ("p" or "b") over the samples,
    degrees; NaN when the run has no attitude (every ``alpha_*`` NaN)."""
    values = np.abs(np.asarray(trajectory[f"alpha_{body}"], dtype=float))
    values = values[np.isfinite(values)]
    return math.degrees(float(values.max())) if values.size else NAN


def spin_at_stop(trajectory) -> float:
    """B's spin ω_b·e_b at the last row, rad/s (world-axes ω_b and e_b, §11.5); NaN without
    attitude or angular-velocity columns."""
    if "omega_x_b" not in trajectory.columns:
        return NAN
    omega = [float(trajectory[f"omega_{a}_b"][-1]) for a in "xyz"]
    axis = [float(trajectory[f"e{a}_b"][-1]) for a in "xyz"]
    spin = sum(w * e for w, e in zip(omega, axis, strict=True))
    return spin if math.isfinite(spin) else NAN
