"""Calibration of the launch elevation to a scenario's design point, and ``crosscheck calibrate``.

The design point is the scenario's ``[design]`` table: a speed of B's CM at an altitude (the
paper's 85 m/s at 1000 m; the paper does not give θ0).  The full simulation (ballistic phase,
deployment at ``deploy_time``, descent) is run for trial elevations, each stopped just below
the design altitude; the speed at the design altitude crossing is a smooth function of θ0
and Brent's method finds the root of v(θ0) − speed.

``--write`` records the elevation in the scenario file, with a comment that says what it was
calibrated to; it calibrates exactly what it writes: the file's own scenario (no ``--set``),
at the elevation as written (rounded to ``ANGLE_DECIMALS``), checked by reading the file back.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import (
    EXIT_FAILED,
    EXIT_OK,
    MISSING,
    BackendError,
    CrosscheckError,
    ScenarioError,
    UsageError,
)
from .options import add_overrides

__all__ = [
    "ANGLE_DECIMALS",
    "Calibration",
    "CalibrationError",
    "add_parser",
    "calibrate_launch_angle",
    "calibration_comment",
    "design_point_speed",
    "record_launch_angle",
    "run",
]

ANGLE_DECIMALS = 9  # deg, as written by --write (5e-10 deg moves v by ~1e-9 m/s)
STOP_BELOW_DESIGN = 10.0  # m: where a trial run stops, under the design altitude


class CalibrationError(CrosscheckError, RuntimeError):
    """No elevation in the bracket meets the design point, or the file cannot record it."""


@dataclass(frozen=True)
class Calibration:
    """The calibrated elevation and what the simulation gives there."""

    angle_deg: float
    altitude: float  # m, the design altitude calibrated to
    target: float  # m/s, the design speed calibrated to
    speed: float  # m/s at the design altitude, at ``angle_deg``
    residual: float  # speed − target, m/s
    crossing_time: float  # s
    deploy_time: float  # s
    deploy_altitude: float  # m
    evaluations: int


def __getattr__(name: str):
    # design_crossing is crosscheck.events's (the one implementation), imported when asked
    # for: the command line imports this module to build its parser, without numba
    if name == "design_crossing":
        from .events import design_crossing

        return design_crossing
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def design_point_speed(scenario, backend, altitude: float) -> tuple[float, float, float]:
    """(speed at ``altitude``, crossing time, deployment altitude); NaN when never crossed."""
    from .events import design_crossing

    trajectory = backend.run(scenario)
    d = design_crossing(trajectory, altitude)
    deploy = trajectory.meta["events"]["deployment"]["y_b"]
    if not d:
        return math.nan, math.nan, deploy
    return d["v_b"], d["t"], deploy


def _design(scenario, altitude: float | None, speed: float | None) -> tuple[float, float]:
    design = scenario.design
    altitude = design.altitude if altitude is None and design else altitude
    speed = design.speed if speed is None and design else speed
    if altitude is None or speed is None:
        raise ScenarioError(
            scenario.source,
            "design",
            MISSING,
            "calibration needs a design altitude and speed: add a [design] table "
            "(altitude, speed) or give both explicitly",
        )
    return float(altitude), float(speed)


def calibrate_launch_angle(
    scenario,
    backend,
    speed: float | None = None,
    bounds: tuple[float, float] = (35.0, 45.0),
    xtol: float = 1e-9,
    altitude: float | None = None,
) -> Calibration:
    """The launch elevation (deg) in ``bounds`` for which v(``altitude``) = ``speed``.

    ``altitude`` (m) and ``speed`` (m/s) default to the scenario's ``[design]`` table; a
    scenario without one needs both.  The returned elevation is rounded to
    :data:`ANGLE_DECIMALS`, and the speed and residual are those of that rounded value.
    """
    from scipy.optimize import brentq

    altitude, speed = _design(scenario, altitude, speed)
    # the backends record their design-altitude event where [design] says; a trial stops
    # STOP_BELOW_DESIGN under the design altitude, not at the scenario's stop: the descent
    # up to the crossing, and so the crossing itself, is the same either way
    stop = max(scenario.simulation.stop_altitude, altitude - STOP_BELOW_DESIGN)
    target = scenario.replace(
        **{"design.altitude": altitude, "design.speed": speed, "simulation.stop_altitude": stop}
    )
    count = 0

    def trial(angle: float):
        return target.replace(**{"flight.launch_angle_deg": float(angle)})

    def residual(angle: float) -> float:
        nonlocal count
        count += 1
        try:
            v, _, _ = design_point_speed(trial(angle), backend, altitude)
        except ScenarioError:
            return math.nan  # deployed below the stop altitude: no descent at all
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
            f"{speed:g} m/s at {altitude:g} m (speeds: {shown})"
        )
    angle = round(float(brentq(residual, *bracket, xtol=xtol, rtol=1e-14)), ANGLE_DECIMALS)
    final = trial(angle)
    v, t, alt = design_point_speed(final, backend, altitude)
    return Calibration(
        angle_deg=angle,
        altitude=altitude,
        target=speed,
        speed=v,
        residual=v - speed,
        crossing_time=t,
        deploy_time=final.flight.deploy_time,
        deploy_altitude=alt,
        evaluations=count + 1,
    )


# ----------------------------------------------------------------------------- the file
_LINE = re.compile(r"^(\s*launch_angle_deg\s*=\s*)([^#\s]+)(\s*)(#.*)?$")
_HEADER = re.compile(r"^\s*\[([^\]]+)\]")


def _angle_line(lines: list[str]) -> int | None:
    """Index of the ``launch_angle_deg = …`` line of the [flight] table, if there is one."""
    section = ""
    for i, line in enumerate(lines):
        header = _HEADER.match(line)
        if header:
            section = header.group(1).strip()
            continue
        if section == "flight" and _LINE.match(line.rstrip("\r\n")):
            return i
    return None


def calibration_comment(result: Calibration, backend_name: str) -> str:
    """The provenance comment ``--write`` puts after the value: what it was calibrated to."""
    return (
        f"# calibrated: `crosscheck calibrate --backend {backend_name}` to "
        f"{result.target:.12g} m/s at {result.altitude:.12g} m"
    )


def record_launch_angle(path: Path, angle_deg: float, comment: str) -> None:
    """Rewrite ``launch_angle_deg`` in the [flight] table of ``path``, with ``comment``.

    The file is replaced atomically; every other line is kept byte for byte.
    """
    from .outputs import atomic_write_text

    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    i = _angle_line(lines)
    if i is None:
        raise CalibrationError(f"{path}: no `launch_angle_deg = …` line in [flight] to rewrite")
    m = _LINE.match(lines[i].rstrip("\r\n"))
    ending = lines[i][len(lines[i].rstrip("\r\n")) :] or "\n"
    lines[i] = f"{m.group(1)}{angle_deg:.{ANGLE_DECIMALS}f}   {comment}{ending}"
    atomic_write_text(path, "".join(lines))


# ----------------------------------------------------------------------------- command
def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``calibrate`` with the ``crosscheck`` command line."""
    p = subparsers.add_parser(
        "calibrate",
        help="find the launch elevation that meets the design point",
        description="Find the launch elevation for which the full simulation (ballistic, "
        "deployment, descent) passes the design altitude at the design speed: the "
        "scenario's [design] table, or --altitude and --speed.",
    )
    p.add_argument("scenario", help="scenario TOML file (see models/)")
    add_overrides(p, "override a scenario key (repeatable; not with --write)")
    p.add_argument("--backend", default="lagrange")
    p.add_argument(
        "--altitude", type=float, default=None, help="design altitude, m (default: [design])"
    )
    p.add_argument(
        "--speed", type=float, default=None, help="design speed, m/s (default: [design])"
    )
    p.add_argument("--low", type=float, default=35.0, help="lowest elevation tried, deg")
    p.add_argument("--high", type=float, default=45.0, help="highest elevation tried, deg")
    p.add_argument(
        "--write", action="store_true", help="record the calibrated value in the scenario file"
    )
    p.set_defaults(handler=run)
    return p


def _check_design(scenario, altitude: float, speed: float) -> None:
    """A bad --altitude / --speed is the option's mistake, in the schema's wording."""
    try:
        scenario.replace(**{"design.altitude": altitude, "design.speed": speed})
    except ScenarioError as exc:
        option = "--altitude" if exc.key == "design.altitude" else "--speed"
        raise UsageError(f"{option} = {exc.value!r}: {exc.problem}") from None


def run(args: argparse.Namespace) -> int:
    """Handler of ``crosscheck calibrate``; user mistakes raise ScenarioError / UsageError."""
    from .backends import UnknownBackendError, get_backend
    from .scenario import load_scenario

    path = Path(args.scenario)
    if args.write and args.overrides:
        raise UsageError(
            f"--write records the elevation in {path}, but --set changes the scenario it "
            "would be calibrated on (the file would then give another speed): drop --set, "
            "or put the values in the file first"
        )
    for option, value in (("--low", args.low), ("--high", args.high)):
        if not (math.isfinite(value) and -90.0 <= value <= 90.0):
            raise UsageError(f"{option} = {value!r}: must be an elevation in [-90, 90] deg")
    if not args.low < args.high:
        raise UsageError(f"--low = {args.low!r}, --high = {args.high!r}: need --low < --high")
    try:
        backend = get_backend(args.backend)
    except UnknownBackendError as exc:
        raise UsageError(f"--backend = {args.backend!r}: {exc}") from None
    scenario = load_scenario(path, args.overrides)
    if scenario.flight is None:
        raise ScenarioError(
            scenario.source, "flight", MISSING, "calibration needs a [flight] table"
        )
    if scenario.design is None and (args.altitude is None or args.speed is None):
        raise UsageError(
            f"{path} has no [design] table: give --altitude and --speed (m, m/s) to calibrate to"
        )
    altitude, speed = _design(scenario, args.altitude, args.speed)
    _check_design(scenario, altitude, speed)  # before any run
    if args.write:
        try:
            lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        except OSError as exc:
            raise UsageError(f"--write: {path}: {exc.strerror or exc}") from None
        if _angle_line(lines) is None:
            raise UsageError(f"--write: {path} has no `launch_angle_deg = …` line in [flight]")
    try:
        result = calibrate_launch_angle(
            scenario, backend, speed=speed, altitude=altitude, bounds=(args.low, args.high)
        )
    except (CalibrationError, BackendError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"launch_angle_deg = {result.angle_deg:.{ANGLE_DECIMALS}f}")
    print(
        f"speed at {altitude:g} m = {result.speed:.6f} m/s (target {speed:g}, residual "
        f"{result.residual:+.3e} m/s), crossing at t = {result.crossing_time:.3f} s"
    )
    print(
        f"deployment at t = {result.deploy_time:g} s, altitude {result.deploy_altitude:.1f} m; "
        f"{result.evaluations} simulations"
    )
    if args.write:
        return _write(path, scenario, result, backend.name)
    return EXIT_OK


def _write(path: Path, scenario, result: Calibration, backend_name: str) -> int:
    """Record the elevation, then read the file back: it must be the scenario calibrated."""
    from .outputs import atomic_write_text
    from .scenario import load_scenario

    original = path.read_text(encoding="utf-8")
    problem = "it reads back as another scenario"
    expected = scenario.replace(**{"flight.launch_angle_deg": result.angle_deg})
    try:
        record_launch_angle(path, result.angle_deg, calibration_comment(result, backend_name))
        written = load_scenario(path)
    except (OSError, CalibrationError, ScenarioError) as exc:
        written, problem = None, str(exc)
    if written is None or written.digest() != expected.digest():
        try:  # a write that failed (a full disk) left the file as it was: nothing to restore
            if path.read_text(encoding="utf-8") != original:
                atomic_write_text(path, original)
        except OSError as exc:
            print(
                f"error: --write: {path} could not be restored ({exc.strerror or exc}): {problem}",
                file=sys.stderr,
            )
            return EXIT_FAILED
        print(f"error: --write: {path} restored unchanged: {problem}", file=sys.stderr)
        return EXIT_FAILED
    print(f"recorded in {path}: {calibration_comment(result, backend_name)}")
    design = scenario.design
    if design and (design.altitude, design.speed) != (result.altitude, result.target):
        print(
            f"  note: the file's [design] table still says {design.speed:g} m/s at "
            f"{design.altitude:g} m"
        )
    return EXIT_OK
