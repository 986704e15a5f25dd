"""Scenario files: TOML → validated, frozen dataclasses (shared/MODEL.md §9).

Nothing is silently defaulted except the keys MODEL.md documents as optional
(``stop_altitude`` = 0, ``apparent_mass_weight``, meta text).  Every problem is a
:class:`ScenarioError` naming the file, the key and the value.

Provenance: a value in a scenario file may carry a trailing comment
``# paper: <where>`` or ``# assumed: <reason>``.  :func:`load_scenario` keeps these so that
a report can show which values the paper gives and which are assumptions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .errors import MISSING, ScenarioError

__all__ = [
    "ScenarioError",
    "Scenario",
    "load_scenario",
    "scenario_from_dict",
    "parse_override",
    "apply_overrides",
]


_MISSING = MISSING


# ----------------------------------------------------------------------------- dataclasses
@dataclass(frozen=True)
class Meta:
    name: str
    description: str = ""
    source: str = ""


@dataclass(frozen=True)
class Environment:
    g: float
    atmosphere: str  # "isa" | "constant"
    density: float | None = None  # kg/m³, only for atmosphere = "constant"


@dataclass(frozen=True)
class Flight:
    """Phase 1, ballistic: the closed projectile as a point mass (MODEL.md §5)."""

    mass: float
    reference_area: float
    drag_coefficient: float
    launch_speed: float
    launch_angle_deg: float
    launch_altitude: float
    deploy_time: float


@dataclass(frozen=True)
class Deployment:
    """The projectile CM state at deployment, given directly."""

    time: float
    x: float
    y: float
    vx: float
    vy: float


@dataclass(frozen=True)
class Projectile:
    mass: float
    inertia: float
    attachment_offset: float  # lb: attachment point A to B's CM, m
    reference_area: float
    reference_length: float
    drag_coefficient: float
    lift_slope_per_rad: float
    moment_slope_per_rad: float


@dataclass(frozen=True)
class ApparentMass:
    k11: float
    k22: float
    k66: float


@dataclass(frozen=True)
class Parachute:
    mass: float
    inertia: float
    attachment_offset: float  # lp: P's CM to confluence point C, m
    reference_area: float
    tangential_coefficient: float
    normal_force_slope_per_deg: float
    cp_offset: float  # Lp: centre of pressure behind the CM, m
    apparent_mass: ApparentMass
    apparent_mass_weight: bool  # the eq. 24 weight term of the apparent mass


@dataclass(frozen=True)
class Riser:
    length: float


@dataclass(frozen=True)
class Simulation:
    max_time: float  # longest descent, s after deployment
    output_step: float
    stop_altitude: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``solver`` holds per-backend numerical overrides."""

    meta: Meta
    environment: Environment
    projectile: Projectile
    parachute: Parachute
    riser: Riser
    simulation: Simulation
    flight: Flight | None = None
    deployment: Deployment | None = None
    solver: Mapping[str, Mapping[str, Any]] = field(default_factory=lambda: MappingProxyType({}))
    source: str = "<dict>"
    provenance: Mapping[str, tuple[str, str]] = field(
        default_factory=lambda: MappingProxyType({}), compare=False
    )

    def to_dict(self) -> dict[str, Any]:
        """The scenario as the nested dict a TOML file would hold (no provenance)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name in ("source", "provenance"):
                continue
            value = getattr(self, f.name)
            if value is None:
                continue
            if f.name == "solver":
                if value:
                    out["solver"] = {k: dict(v) for k, v in value.items()}
                continue
            out[f.name] = _drop_none(dataclasses.asdict(value))
        return out

    def digest(self) -> str:
        """A short stable hash of the physical and numerical content."""
        text = json.dumps(self.to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **overrides: Any) -> Scenario:
        """A copy with ``section.key`` overrides applied and validated again."""
        data = self.to_dict()
        apply_overrides(data, overrides.items(), self.source)
        return scenario_from_dict(data, self.source, self.provenance)



def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: _drop_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


# ----------------------------------------------------------------------------- schema
# Each table: key -> (kind, rule).  kind: "float" | "str" | "bool"; rule: "positive",
# "nonnegative", "any", or a tuple of allowed strings.  Required unless listed in _OPTIONAL.
_SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "meta": {"name": ("str", "any"), "description": ("str", "any"), "source": ("str", "any")},
    "environment": {
        "g": ("float", "nonnegative"),
        "atmosphere": ("str", ("isa", "constant")),
        "density": ("float", "positive"),
    },
    "flight": {
        "mass": ("float", "positive"),
        "reference_area": ("float", "positive"),
        "drag_coefficient": ("float", "nonnegative"),
        "launch_speed": ("float", "positive"),
        "launch_angle_deg": ("float", "any"),
        "launch_altitude": ("float", "any"),
        "deploy_time": ("float", "positive"),
    },
    "deployment": {
        "time": ("float", "nonnegative"),
        "x": ("float", "any"),
        "y": ("float", "any"),
        "vx": ("float", "any"),
        "vy": ("float", "any"),
    },
    "projectile": {
        "mass": ("float", "positive"),
        "inertia": ("float", "positive"),
        "attachment_offset": ("float", "positive"),
        "reference_area": ("float", "positive"),
        "reference_length": ("float", "positive"),
        "drag_coefficient": ("float", "nonnegative"),
        "lift_slope_per_rad": ("float", "any"),
        "moment_slope_per_rad": ("float", "any"),
    },
    "parachute": {
        "mass": ("float", "positive"),
        "inertia": ("float", "positive"),
        "attachment_offset": ("float", "positive"),
        "reference_area": ("float", "positive"),
        "tangential_coefficient": ("float", "nonnegative"),
        "normal_force_slope_per_deg": ("float", "any"),
        "cp_offset": ("float", "any"),
        "apparent_mass_weight": ("bool", "any"),
    },
    "parachute.apparent_mass": {
        "k11": ("float", "nonnegative"),
        "k22": ("float", "nonnegative"),
        "k66": ("float", "nonnegative"),
    },
    "riser": {"length": ("float", "positive")},
    "simulation": {
        "stop_altitude": ("float", "any"),
        "max_time": ("float", "positive"),
        "output_step": ("float", "positive"),
    },
}
_OPTIONAL = {
    "meta.description",
    "meta.source",
    "environment.density",
    "simulation.stop_altitude",
}
_TOP = {"meta", "environment", "flight", "deployment", "projectile", "parachute", "riser",
        "simulation", "solver"}


def _check_value(source: str, key: str, value: Any, kind: str, rule: Any) -> Any:
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(source, key, value, "expected a number")
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(source, key, value, "must be finite")
        if rule == "positive" and value <= 0:
            raise ScenarioError(source, key, value, "must be positive")
        if rule == "nonnegative" and value < 0:
            raise ScenarioError(source, key, value, "must not be negative")
    elif kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(source, key, value, "expected a string")
        if isinstance(rule, tuple) and value not in rule:
            raise ScenarioError(source, key, value, f"must be one of {', '.join(rule)}")
    elif kind == "bool" and not isinstance(value, bool):
        raise ScenarioError(source, key, value, "expected true or false")
    return value


def _table(data: Mapping[str, Any], section: str, source: str) -> dict[str, Any]:
    """Validate one table against the schema; returns the checked values."""
    node: Any = data
    for part in section.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ScenarioError(source, section, _MISSING, "missing table")
        node = node[part]
    if not isinstance(node, Mapping):
        raise ScenarioError(source, section, node, "expected a table")
    schema = _SCHEMA[section]
    nested = {k.split(".")[-1] for k in _SCHEMA if k.startswith(section + ".")}
    out: dict[str, Any] = {}
    for key, value in node.items():
        full = f"{section}.{key}"
        if key in nested:
            continue
        if key not in schema:
            raise ScenarioError(source, full, value, "unknown key")
        out[key] = _check_value(source, full, value, *schema[key])
    for key in schema:
        full = f"{section}.{key}"
        if key not in out and full not in _OPTIONAL:
            raise ScenarioError(source, full, _MISSING, "missing required key")
    return out


def scenario_from_dict(
    data: Mapping[str, Any],
    source: str = "<dict>",
    provenance: Mapping[str, tuple[str, str]] | None = None,
) -> Scenario:
    """Validate a nested dict (as parsed from TOML) into a :class:`Scenario`."""
    for key, value in data.items():
        if key not in _TOP:
            raise ScenarioError(source, key, value, "unknown table")
    meta = Meta(**_table(data, "meta", source))
    env = _table(data, "environment", source)
    if env["atmosphere"] == "constant" and "density" not in env:
        raise ScenarioError(source, "environment.density", _MISSING,
                            "required when atmosphere = \"constant\"")
    if env["atmosphere"] == "isa" and "density" in env:
        raise ScenarioError(source, "environment.density", env["density"],
                            "only allowed when atmosphere = \"constant\"")
    environment = Environment(**env)
    has_flight, has_deploy = "flight" in data, "deployment" in data
    if has_flight == has_deploy:
        raise ScenarioError(source, "flight", _MISSING if not has_flight else "<table>",
                            "give exactly one of [flight] or [deployment]")
    flight = Flight(**_table(data, "flight", source)) if has_flight else None
    deployment = Deployment(**_table(data, "deployment", source)) if has_deploy else None
    projectile = Projectile(**_table(data, "projectile", source))
    am = ApparentMass(**_table(data, "parachute.apparent_mass", source))
    parachute = Parachute(apparent_mass=am, **_table(data, "parachute", source))
    riser = Riser(**_table(data, "riser", source))
    simulation = Simulation(**_table(data, "simulation", source))
    if simulation.output_step > simulation.max_time:
        raise ScenarioError(source, "simulation.output_step", simulation.output_step,
                            "must not exceed simulation.max_time")
    if deployment is not None and simulation.stop_altitude >= deployment.y:
        raise ScenarioError(source, "simulation.stop_altitude", simulation.stop_altitude,
                            f"must be below the deployment altitude {deployment.y:g} m")
    # With [flight], the deployment altitude is known only after the ballistic phase:
    # physics.deployment.deployment_state checks it there, with the same error.
    solver = data.get("solver", {})
    if not isinstance(solver, Mapping) or any(not isinstance(v, Mapping) for v in solver.values()):
        raise ScenarioError(source, "solver", solver, "expected [solver.<backend>] tables")
    frozen_solver = MappingProxyType({k: MappingProxyType(dict(v)) for k, v in solver.items()})
    return Scenario(
        meta=meta, environment=environment, projectile=projectile, parachute=parachute,
        riser=riser, simulation=simulation, flight=flight, deployment=deployment,
        solver=frozen_solver, source=source,
        provenance=MappingProxyType(dict(provenance or {})),
    )


# ----------------------------------------------------------------------------- overrides
def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """Parse ``section.key=value``; the value is read as TOML (number, bool, string)."""
    if "=" not in text:
        raise ScenarioError(source, text, _MISSING, "expected section.key=value")
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key or "." not in key:
        raise ScenarioError(source, key or text, raw, "expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word, e.g. atmosphere=constant
    return key, value


def apply_overrides(data: dict[str, Any], overrides: Iterable[tuple[str, Any]],
                    source: str) -> None:
    """Set ``section.key`` values in a nested dict; a key that does not exist is an error."""
    for key, value in overrides:
        parts = key.split(".")
        section = ".".join(parts[:-1])
        node = data
        if parts[0] == "solver":
            for part in parts[:-1]:
                node = node.setdefault(part, {})
        else:
            if section not in _SCHEMA or parts[-1] not in _SCHEMA[section]:
                raise ScenarioError(source, key, value, "unknown key")
            for part in parts[:-1]:
                if part not in node:
                    if section in ("flight", "deployment"):
                        raise ScenarioError(source, key, value,
                                            f"this scenario has no [{section}] table")
                    node[part] = {}
                node = node[part]
        node[parts[-1]] = value


# ----------------------------------------------------------------------------- loading
_PROVENANCE = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=.*#\s*(paper|assumed|calibrated)\s*:\s*(.*)$",
                         re.IGNORECASE)
_HEADER = re.compile(r"^\s*\[([A-Za-z0-9_.]+)\]")


def _read_provenance(text: str) -> dict[str, tuple[str, str]]:
    """``section.key`` -> (kind, reason) from trailing ``# paper:`` / ``# assumed:`` comments."""
    section, out = "", {}
    for line in text.splitlines():
        header = _HEADER.match(line)
        if header:
            section = header.group(1)
            continue
        m = _PROVENANCE.match(line)
        if m:
            out[f"{section}.{m.group(1)}"] = (m.group(2).lower(), m.group(3).strip())
    return out


def load_scenario(path: str | Path, overrides: Iterable[str | tuple[str, Any]] = ()) -> Scenario:
    """Read, override (``section.key=value`` strings or pairs) and validate a scenario file."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(source, "<file>", source, exc.strerror or "cannot be read") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "<toml>", str(exc).split(" (")[0], f"malformed TOML: {exc}") \
            from None
    pairs = [parse_override(o) if isinstance(o, str) else o for o in overrides]
    apply_overrides(data, pairs, "--set")
    provenance = _read_provenance(text)
    for key, _ in pairs:
        provenance[key] = ("override", "set on the command line")
    return scenario_from_dict(data, source, provenance)
