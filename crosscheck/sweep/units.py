"""Units of the scenario keys a sweep varies, for axis labels and tables.

The scenario schema (:mod:`crosscheck.scenario`) bounds every number but does not carry its
unit; this table does, for every numeric key (a test checks that it covers the schema).
``"1"`` marks a dimensionless key.  Solver settings have no entry: their meaning is the
backend's.
"""

from __future__ import annotations

__all__ = ["PARAMETER_UNITS", "parameter_unit", "parameter_label"]

_DIMENSIONLESS = "1"

PARAMETER_UNITS: dict[str, str] = {
    "environment.g": "m/s²",
    "environment.density": "kg/m³",
    "flight.mass": "kg",
    "flight.reference_area": "m²",
    "flight.drag_coefficient": _DIMENSIONLESS,
    "flight.launch_speed": "m/s",
    "flight.launch_angle_deg": "deg",
    "flight.launch_altitude": "m",
    "flight.azimuth_deg": "deg",
    "flight.deploy_time": "s",
    "deployment.time": "s",
    "deployment.x": "m",
    "deployment.y": "m",
    "deployment.vx": "m/s",
    "deployment.vy": "m/s",
    "deployment.z": "m",
    "deployment.vz": "m/s",
    "deployment.azimuth_deg": "deg",
    "deployment.omega_p": "rad/s",
    "deployment.omega_b": "rad/s",
    "projectile.mass": "kg",
    "projectile.inertia": "kg·m²",
    "projectile.axial_inertia": "kg·m²",
    "projectile.spin_rate": "rad/s",
    "projectile.attachment_offset": "m",
    "projectile.reference_area": "m²",
    "projectile.reference_length": "m",
    "projectile.drag_coefficient": _DIMENSIONLESS,
    "projectile.lift_slope_per_rad": "1/rad",
    "projectile.moment_slope_per_rad": "1/rad",
    "parachute.mass": "kg",
    "parachute.inertia": "kg·m²",
    "parachute.axial_inertia": "kg·m²",
    "parachute.attachment_offset": "m",
    "parachute.reference_area": "m²",
    "parachute.tangential_coefficient": _DIMENSIONLESS,
    "parachute.normal_force_slope_per_deg": "1/deg",
    "parachute.cp_offset": "m",
    "parachute.apparent_mass.k11": _DIMENSIONLESS,
    "parachute.apparent_mass.k22": _DIMENSIONLESS,
    "parachute.apparent_mass.k66": _DIMENSIONLESS,
    "riser.length": "m",
    "riser.stiffness": "N/m",
    "riser.damping": "N·s/m",
    "riser.stretch_speed": "m/s",
    "inflation.initial_area_fraction": _DIMENSIONLESS,
    "inflation.area_exponent": _DIMENSIONLESS,
    "inflation.fill_time": "s",
    "inflation.fill_constant": _DIMENSIONLESS,
    "wind.speed": "m/s",
    "wind.reference_altitude": "m",
    "wind.exponent": _DIMENSIONLESS,
    "wind.altitudes": "m",
    "wind.speeds": "m/s",
    "wind.direction_deg": "deg",
    "wind.gust.start_time": "s",
    "wind.gust.duration": "s",
    "wind.gust.amplitude_x": "m/s",
    "wind.gust.amplitude_y": "m/s",
    "wind.gust.amplitude_z": "m/s",
    "design.altitude": "m",
    "design.speed": "m/s",
    "simulation.stop_altitude": "m",
    "simulation.max_time": "s",
    "simulation.output_step": "s",
}


def parameter_unit(key: str) -> str | None:
    """The unit of scenario key ``key`` ("1": dimensionless), None when unknown."""
    return PARAMETER_UNITS.get(key)


def parameter_label(key: str) -> str:
    """``key (unit)`` for an axis; ``key (–)`` when dimensionless, ``key`` when unknown."""
    unit = parameter_unit(key)
    if unit is None:
        return key
    return f"{key} ({'–' if unit == _DIMENSIONLESS else unit})"
