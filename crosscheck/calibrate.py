"""Calibration of the launch elevation to the paper's design point (85 m/s at 1000 m).

The paper does not give θ0.  The full simulation (ballistic phase, deployment at
``deploy_time``, descent) is run for trial elevations; the speed of B's CM at its 1000 m
crossing is a smooth function of θ0 and Brent's method finds the root of v(θ0) − 85 m/s.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from .physics import params as P
from .scenario import ScenarioError


class CalibrationError(RuntimeError):
    """No elevation in the bracket meets the design point."""


@dataclass(frozen=True)
class Calibration:
    angle_deg: float
    speed: float  # m/s at 1000 m
    residual: float  # speed − target, m/s
    crossing_time: float
    deploy_time: float
    deploy_altitude: float
    evaluations: int


def design_point_speed(scenario, backend) -> tuple[float, float, float]:
    """(speed at 1000 m, crossing time, deployment altitude); NaN speed when never crossed."""
    trajectory = backend.run(scenario)
    ev = trajectory.meta["events"]
    d = ev.get("design_altitude")
    if not d:
        return float("nan"), float("nan"), ev["deployment"]["y_b"]
    return d["v_b"], d["t"], ev["deployment"]["y_b"]


def calibrate_launch_angle(
    scenario,
    backend,
    speed: float = P.DESIGN_POINT_SPEED,
    bounds: tuple[float, float] = (35.0, 45.0),
    xtol: float = 1e-9,
) -> Calibration:
    """The launch elevation (deg) in ``bounds`` for which v(1000 m) = ``speed``."""
    count = 0

    def residual(angle: float) -> float:
        nonlocal count
        count += 1
        try:
            trial = scenario.replace(**{"flight.launch_angle_deg": float(angle)})
            v, _, _ = design_point_speed(trial, backend)
        except ScenarioError:
            return float("nan")  # deployed below the stop altitude: no descent at all
        return v - speed

    grid = np.linspace(bounds[0], bounds[1], 11)
    values = [residual(a) for a in grid]
    bracket = None
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb <= 0:
            bracket = (a, b)
            break
    if bracket is None:
        shown = ", ".join(f"{a:.1f}°: {v + speed:.2f}" for a, v in zip(grid, values, strict=True))
        raise CalibrationError(
            f"no elevation in {bounds[0]:g}…{bounds[1]:g}° gives "
            f"{speed:g} m/s at 1000 m (speeds: {shown})"
        )
    angle = brentq(residual, *bracket, xtol=xtol, rtol=1e-14)
    final = scenario.replace(**{"flight.launch_angle_deg": float(angle)})
    v, t, alt = design_point_speed(final, backend)
    return Calibration(
        angle_deg=float(angle),
        speed=v,
        residual=v - speed,
        crossing_time=t,
        deploy_time=final.flight.deploy_time,
        deploy_altitude=alt,
        evaluations=count + 1,
    )


_LINE = re.compile(r"^(\s*launch_angle_deg\s*=\s*)([^#\s]+)(\s*)(#.*)?$")


def record_launch_angle(path: Path, angle_deg: float) -> None:
    """Rewrite ``launch_angle_deg`` in the [flight] table, marking it as calibrated."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    section = ""
    for i, line in enumerate(lines):
        header = re.match(r"^\s*\[([^\]]+)\]", line)
        if header:
            section = header.group(1).strip()
            continue
        m = _LINE.match(line.rstrip("\n"))
        if section == "flight" and m:
            comment = (
                "# calibrated: `crosscheck calibrate` to 85 m/s at 1000 m (not given in the paper)"
            )
            lines[i] = f"{m.group(1)}{angle_deg:.9f}   {comment}\n"
            path.write_text("".join(lines), encoding="utf-8")
            return
    raise CalibrationError(f"{path}: no launch_angle_deg in [flight]")
