"""Scenario files: TOML → validated, frozen dataclasses (docs/model.md, "Scenario files").

Nothing is silently defaulted except the keys documented as optional: ``stop_altitude`` = 0,
the meta text, the §10 keys ``riser.model`` (rigid), ``riser.stretch_speed`` and the gust
amplitudes (0); ``parachute.apparent_mass_weight`` is required.  ``simulation.model`` is
"planar" unless given; the spatial model's keys (MODEL.md §11.4) are errors in a planar
scenario, and in a spatial one default to 0 except the two ``axial_inertia``, which are
required.  Every number is finite and within wide physical bounds.  Every problem is a
:class:`ScenarioError` naming the file (or ``--set``), the key and the value.

Provenance: a value in a scenario file may carry a trailing comment
``# paper: <where>`` or ``# assumed: <reason>``.  :func:`load_scenario` keeps these so that
a report can show which values the paper gives and which are assumptions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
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
    """The scenario's name and provenance (``[meta]``).

    Parameters
    ----------
    name : str
        A plain slug (letters, digits, ``_``, ``-``, ``.``, not starting with ``-`` or ``.``):
        it names every file and directory
        that the scenario's runs write.
    description : str
        One line said in the report.
    source : str
        Where the case comes from (a paper, a test campaign).
    """

    name: str  # a plain slug: it names files and directories (NAME_PATTERN)
    description: str = ""
    source: str = ""


@dataclass(frozen=True)
class Environment:
    """Gravity and the atmosphere (``[environment]``).

    Parameters
    ----------
    g : float
        Gravity, m/s², downwards.
    atmosphere : str
        ``"isa"`` (the 1976 standard atmosphere's density at each altitude) or ``"constant"``.
    density : float or None
        kg/m³, only with ``atmosphere = "constant"``.
    """

    g: float
    atmosphere: str  # "isa" | "constant"
    density: float | None = None  # kg/m³, only for atmosphere = "constant"


@dataclass(frozen=True)
class Flight:
    """Phase 1, ballistic: the closed projectile as a point mass (``[flight]``, docs/model.md §5).

    The state at deployment is where this flight is at ``deploy_time``.

    Parameters
    ----------
    mass : float
        The closed projectile's mass, kg.
    reference_area : float
        Its drag reference area, m².
    drag_coefficient : float
        Its drag coefficient, constant.
    launch_speed : float
        m/s.
    launch_angle_deg : float
        The elevation, degrees (``crosscheck calibrate`` finds it from ``[design]``).
    launch_altitude : float
        m.
    deploy_time : float
        s after the launch.
    azimuth_deg : float or None
        ψ0, the line of fire's azimuth, degrees (spatial only; default 0).
    """

    mass: float
    reference_area: float
    drag_coefficient: float
    launch_speed: float
    launch_angle_deg: float
    launch_altitude: float
    deploy_time: float
    azimuth_deg: float | None = None  # ψ0, the line of fire (spatial only; default 0)


@dataclass(frozen=True)
class Deployment:
    """The projectile's CM state at deployment, given directly (``[deployment]``).

    Parameters
    ----------
    time : float
        The clock at deployment, s.
    x, y : float
        Position, m (y up).
    vx, vy : float
        Velocity, m/s.
    z, vz : float or None
        The spatial model's cross-range position (m) and velocity (m/s); default 0.
    azimuth_deg : float or None
        The line of fire's azimuth, degrees (spatial only; default 0).
    omega_p, omega_b : tuple of float or None
        The parachute's and the projectile's angular velocities at deployment, rad/s, world axes
        (spatial only; default 0; the projectile's adds to its ``spin_rate``).
    """

    time: float
    x: float
    y: float
    vx: float
    vy: float
    # the spatial model's (MODEL.md §11.4), None in a planar scenario; default 0
    z: float | None = None
    vz: float | None = None
    azimuth_deg: float | None = None  # the line of fire without [flight]
    omega_p: tuple[float, ...] | None = None  # P's angular velocity, rad/s, world axes
    omega_b: tuple[float, ...] | None = None  # B's, added to its spin


@dataclass(frozen=True)
class Projectile:
    """The projectile B after the casing drops (``[projectile]``).

    Parameters
    ----------
    mass : float
        kg.
    inertia : float
        About a transverse axis through the CM, kg m².
    attachment_offset : float
        lb: from the CM forward to the riser's attachment point A, m.
    reference_area : float
        Aerodynamic reference area, m².
    reference_length : float
        Aerodynamic reference length (the moment's), m.
    drag_coefficient : float
        Drag coefficient.
    lift_slope_per_rad : float
        Lift coefficient per radian of angle of attack.
    moment_slope_per_rad : float
        Pitching-moment coefficient per radian (negative: restoring).
    axial_inertia : float or None
        About the axis, kg m² (spatial only, required there; 0 < I_ax ≤ 2 ``inertia``).
    spin_rate : float or None
        About the axis at deployment, rad/s (spatial only; default 0).
    """

    mass: float
    inertia: float
    attachment_offset: float  # lb: attachment point A to B's CM, m
    reference_area: float
    reference_length: float
    drag_coefficient: float
    lift_slope_per_rad: float
    moment_slope_per_rad: float
    axial_inertia: float | None = None  # about the axis, kg m² (spatial only, required there)
    spin_rate: float | None = None  # about the axis at deployment, rad/s (spatial; default 0)


@dataclass(frozen=True)
class ApparentMass:
    """The canopy's apparent-mass coefficients (``[parachute.apparent_mass]``, docs/model.md §2).

    Parameters
    ----------
    k11 : float
        Along the axis.
    k22 : float
        Normal to the axis.
    k66 : float
        The apparent moment of inertia about a transverse axis.
    """

    k11: float
    k22: float
    k66: float


@dataclass(frozen=True)
class Parachute:
    """The drogue parachute P with its lines (``[parachute]``).

    Parameters
    ----------
    mass : float
        kg.
    inertia : float
        About a transverse axis through the CM, kg m².
    attachment_offset : float
        lp: from the CM to the confluence point C, m.
    reference_area : float
        The canopy's reference area S_p, m² (the full area when it inflates).
    tangential_coefficient : float
        C_T along the axis.
    normal_force_slope_per_deg : float
        C_N per degree of angle of attack.
    cp_offset : float
        Lp: the centre of pressure behind the CM, m.
    apparent_mass : ApparentMass
        The apparent-mass coefficients.
    apparent_mass_weight : bool
        The paper's eq. 24 weight term of the apparent mass (a term of the firing plane).
    axial_inertia : float or None
        About the axis, kg m² (spatial only, required there).
    """

    mass: float
    inertia: float
    attachment_offset: float  # lp: P's CM to confluence point C, m
    reference_area: float
    tangential_coefficient: float
    normal_force_slope_per_deg: float
    cp_offset: float  # Lp: centre of pressure behind the CM, m
    apparent_mass: ApparentMass
    apparent_mass_weight: bool  # the eq. 24 weight term of the apparent mass
    axial_inertia: float | None = None  # about the axis, kg m² (spatial only, required there)


@dataclass(frozen=True)
class Riser:
    """The riser: rigid (the paper's) or a tension-only Kelvin–Voigt link (``[riser]``,
    docs/model.md §10.2).

    Keys not given are None (so that a rigid riser's file, and its digest, are as before).

    Parameters
    ----------
    length : float
        lc: the rigid riser's length, the elastic riser's unstretched length, m.
    model : str or None
        ``"rigid"`` (also when None) or ``"elastic"``.
    stiffness : float or None
        k, N/m (elastic).
    damping : float or None
        c, N s/m (elastic).
    stretch_speed : float or None
        Δv at line stretch: how much slower than the projectile the canopy moves, m/s
        (elastic; default 0).
    """

    length: float  # lc; the unstretched length of an elastic riser, m
    model: str | None = None  # "rigid" (also when None) | "elastic"
    stiffness: float | None = None  # k, N/m
    damping: float | None = None  # c, N s/m
    stretch_speed: float | None = None  # Δv at line stretch, m/s (default 0)

    @property
    def elastic(self) -> bool:
        return self.model == "elastic"

    @property
    def snatch_speed(self) -> float:
        """Δv, m/s: how much slower than the projectile the canopy moves at line stretch."""
        return self.stretch_speed or 0.0


@dataclass(frozen=True)
class Inflation:
    """Canopy inflation after deployment (``[inflation]``, docs/model.md §10.1); exactly one
    of the fill keys.

    Parameters
    ----------
    initial_area_fraction : float
        s0, the area's fraction at deployment, 0 ≤ s0 < 1.
    area_exponent : float
        j ≥ 1: the area grows as the fill time's fraction to this power.
    fill_time : float or None
        t_f, s.
    fill_constant : float or None
        n, with t_f = n·d_p/v_d (d_p the canopy's diameter, v_d the speed at deployment).
    """

    initial_area_fraction: float  # s0, 0 ≤ s0 < 1
    area_exponent: float  # j ≥ 1
    fill_time: float | None = None  # t_f, s
    fill_constant: float | None = None  # n: t_f = n dp / v_d


@dataclass(frozen=True)
class Gust:
    """A 1 − cos gust on the scenario's clock (``[wind.gust]``, docs/model.md §10.3).

    Parameters
    ----------
    start_time : float
        s, on the scenario's clock.
    duration : float
        s.
    amplitude_x, amplitude_y : float or None
        The gust's peak velocity components, m/s (default 0).
    amplitude_z : float or None
        Its cross-range component, m/s (spatial only; default 0).
    """

    start_time: float  # s
    duration: float  # s
    amplitude_x: float | None = None  # m/s (default 0)
    amplitude_y: float | None = None  # m/s (default 0)
    amplitude_z: float | None = None  # m/s (spatial only; default 0)


@dataclass(frozen=True)
class Wind:
    """The horizontal wind profile and an optional gust (``[wind]``, docs/model.md §10.3).

    Parameters
    ----------
    profile : str
        ``"constant"``, ``"power"`` (speed·(y/reference_altitude)^exponent) or ``"table"``.
    speed : float or None
        m/s (constant, power).
    reference_altitude : float or None
        m (power).
    exponent : float or None
        The power law's exponent (power).
    altitudes : tuple of float or None
        m, strictly increasing (table).
    speeds : tuple of float or None
        m/s at those altitudes (table).
    gust : Gust or None
        An optional gust.
    direction_deg : float or None
        The wind blows toward h(direction), degrees (spatial only; default 0).
    """

    profile: str  # "constant" | "power" | "table"
    speed: float | None = None  # m/s (constant, power)
    reference_altitude: float | None = None  # m (power)
    exponent: float | None = None  # (power)
    altitudes: tuple[float, ...] | None = None  # m, strictly increasing (table)
    speeds: tuple[float, ...] | None = None  # m/s (table)
    gust: Gust | None = None
    direction_deg: float | None = None  # blows toward h(direction) (spatial only; default 0)


@dataclass(frozen=True)
class Design:
    """The design requirement: a speed at an altitude (``[design]``, the paper's 85 m/s at
    1000 m).

    Parameters
    ----------
    altitude : float
        m.
    speed : float
        m/s.
    """

    altitude: float  # m
    speed: float  # m/s


@dataclass(frozen=True)
class Simulation:
    """How long, how finely and in which model to run (``[simulation]``).

    Parameters
    ----------
    max_time : float
        The longest descent, s after deployment.
    output_step : float
        The output grid's step, s.
    stop_altitude : float
        The descent ends when the projectile's CM reaches it, m (default 0).
    output_grid : str or None
        ``"resolved"`` (None: the default: rows at each event and finely over the opening) or
        ``"uniform"``.
    model : str or None
        ``"planar"`` (also when None: docs/model.md §1–§10) or ``"spatial"`` (§11).
    """

    max_time: float  # longest descent, s after deployment
    output_step: float
    stop_altitude: float = 0.0
    #: "resolved" (None: the default) or "uniform": the table's rows over the opening
    #: (:func:`crosscheck.backends.base.resolved_step`)
    output_grid: str | None = None
    model: str | None = None  # "planar" (also when None: §1–§10) | "spatial" (MODEL.md §11)

    @property
    def spatial(self) -> bool:
        return self.model == "spatial"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, frozen: one per file, read by :func:`load_scenario`.

    Exactly one of ``flight`` and ``deployment`` is given.  Change a copy with :meth:`replace`.

    Parameters
    ----------
    meta, environment, projectile, parachute, riser, simulation
        The file's tables (:class:`~crosscheck.scenario.Meta`,
        :class:`~crosscheck.scenario.Environment`, ...).
    flight : Flight or None
        The ballistic phase, or None when ``deployment`` is given.
    deployment : Deployment or None
        The state at deployment, or None when ``flight`` is given.
    inflation : Inflation or None
        Canopy inflation (docs/model.md §10.1), None for a canopy open at deployment.
    wind : Wind or None
        The wind (docs/model.md §10.3), None for still air.
    design : Design or None
        The design requirement.
    solver : mapping
        Per-backend numerical settings (``[solver.NAME]``).
    source : str
        The file the scenario was read from.
    provenance : mapping
        Where each overridden value came from (the file or ``--set``).
    """

    meta: Meta
    environment: Environment
    projectile: Projectile
    parachute: Parachute
    riser: Riser
    simulation: Simulation
    flight: Flight | None = None
    deployment: Deployment | None = None
    inflation: Inflation | None = None
    wind: Wind | None = None
    design: Design | None = None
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
        """A short stable hash of the physical and numerical content.

        The [design] requirement is not part of it: it changes no trajectory.
        """
        data = self.to_dict()
        data.pop("design", None)
        text = json.dumps(data, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **overrides: Any) -> Scenario:
        """A copy with ``section.key`` overrides applied and validated again.

        Parameters
        ----------
        **overrides
            ``section.key`` names and their values, e.g.
            ``scenario.replace(**{"riser.length": 1.5})``.

        Returns
        -------
        Scenario
            The new scenario.

        Raises
        ------
        ScenarioError
            When a key is unknown or a value is wrong (one line naming both).
        """
        data = self.to_dict()
        apply_overrides(data, overrides.items(), self.source)
        return scenario_from_dict(data, self.source, self.provenance)


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if v is None:
            continue
        if isinstance(v, dict):
            v = _drop_none(v)
        elif isinstance(v, tuple):
            v = list(v)
        out[k] = v
    return out


# ----------------------------------------------------------------------------- schema
@dataclass(frozen=True)
class Num:
    """A number in [lo, hi] (open at an end where ``*_open``); ``integer`` for counts.

    Every number is finite and bounded, so that no value reaches a backend that cannot give a
    sound run: the bounds are wide physical limits, not design advice.
    """

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    why: str | None = None  # said after the range: where a bound comes from

    def problem(self, x: float) -> str | None:
        below = x < self.lo or (self.lo_open and x == self.lo)
        above = x > self.hi or (self.hi_open and x == self.hi)
        if not (below or above):
            return None
        if self.why:
            return f"{self._range_problem(below, above)} ({self.why})"
        return self._range_problem(below, above)

    def _range_problem(self, below: bool, above: bool) -> str:
        if below and self.lo == 0.0:
            return "must be positive" if self.lo_open else "must not be negative"
        if above and self.lo == 0.0 and not self.hi_open:
            return f"must not exceed {self.hi:g}"
        lo, hi = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
        return f"must lie in {lo}{self.lo:g}, {self.hi:g}{hi}"


POSITIVE_MASS = Num(0.0, 1e6, lo_open=True)  # kg
POSITIVE_INERTIA = Num(0.0, 1e6, lo_open=True)  # kg m²
POSITIVE_LENGTH = Num(0.0, 1e3, lo_open=True)  # m
POSITIVE_AREA = Num(0.0, 1e3, lo_open=True)  # m²
COEFFICIENT = Num(0.0, 100.0)
SLOPE = Num(-100.0, 100.0)
OFFSET = Num(-1e3, 1e3)  # m
SPEED = Num(-1e4, 1e4)  # m/s, a velocity component
ALTITUDE = Num(-1e4, 1e5)  # m
TIME = Num(0.0, 1e4)  # s on the scenario's clock
DURATION = Num(0.0, 1e5, lo_open=True)  # s
AZIMUTH = Num(-360.0, 360.0)  # deg: a full turn either way names every direction
RATE = Num(-1e4, 1e4)  # rad/s, an angular velocity component

# Each table: key -> (kind, rule).  kind: "float" | "floats" | "str" | "bool"; rule: a
# :class:`Num`, a tuple of allowed strings, or None.  Required unless in _OPTIONAL.
_SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "meta": {"name": ("str", "name"), "description": ("str", None), "source": ("str", None)},
    "environment": {
        "g": ("float", Num(0.0, 1e3)),
        "atmosphere": ("str", ("isa", "constant")),
        "density": ("float", Num(0.0, 1e3, lo_open=True)),
    },
    "flight": {
        "mass": ("float", POSITIVE_MASS),
        "reference_area": ("float", POSITIVE_AREA),
        "drag_coefficient": ("float", COEFFICIENT),
        "launch_speed": ("float", Num(0.0, 1e4, lo_open=True)),
        "launch_angle_deg": ("float", Num(-90.0, 90.0)),
        "launch_altitude": ("float", ALTITUDE),
        "deploy_time": ("float", Num(0.0, 1e4, lo_open=True)),
        "azimuth_deg": ("float", AZIMUTH),
    },
    "deployment": {
        "time": ("float", TIME),
        "x": ("float", Num(-1e7, 1e7)),
        "y": ("float", ALTITUDE),
        "vx": ("float", SPEED),
        "vy": ("float", SPEED),
        "z": ("float", Num(-1e7, 1e7)),
        "vz": ("float", SPEED),
        "azimuth_deg": ("float", AZIMUTH),
        "omega_p": ("floats", RATE),
        "omega_b": ("floats", RATE),
    },
    "projectile": {
        "mass": ("float", POSITIVE_MASS),
        "inertia": ("float", POSITIVE_INERTIA),
        "attachment_offset": ("float", POSITIVE_LENGTH),
        "reference_area": ("float", POSITIVE_AREA),
        "reference_length": ("float", POSITIVE_LENGTH),
        "drag_coefficient": ("float", COEFFICIENT),
        "lift_slope_per_rad": ("float", SLOPE),
        "moment_slope_per_rad": ("float", SLOPE),
        "axial_inertia": ("float", POSITIVE_INERTIA),
        "spin_rate": ("float", RATE),
    },
    "parachute": {
        "mass": ("float", POSITIVE_MASS),
        "inertia": ("float", POSITIVE_INERTIA),
        "attachment_offset": ("float", POSITIVE_LENGTH),
        "reference_area": ("float", POSITIVE_AREA),
        "tangential_coefficient": ("float", COEFFICIENT),
        # a negative slope or a centre of pressure ahead of the CM makes the canopy statically
        # unstable: it tumbles at once, which this model of a stable drogue does not cover
        "normal_force_slope_per_deg": ("float", Num(0.0, 10.0)),
        "cp_offset": ("float", Num(0.0, 1e3)),
        "apparent_mass_weight": ("bool", None),
        "axial_inertia": ("float", POSITIVE_INERTIA),
    },
    "parachute.apparent_mass": {
        "k11": ("float", COEFFICIENT),
        "k22": ("float", COEFFICIENT),
        "k66": ("float", COEFFICIENT),
    },
    "riser": {
        "length": ("float", POSITIVE_LENGTH),
        "model": ("str", ("rigid", "elastic")),
        # the range every backend is documented and tested to handle (docs/model.md, "Stiff
        # risers"): above it newton and exudyn-tree take minutes where lagrange takes seconds
        "stiffness": (
            "float",
            Num(0.0, 1e7, lo_open=True, why="the stiffest riser the backends are tested on"),
        ),
        "damping": ("float", Num(0.0, 1e7)),
        "stretch_speed": ("float", Num(0.0, 1e3)),
    },
    "inflation": {
        "initial_area_fraction": ("float", Num(0.0, 1.0, hi_open=True)),
        "area_exponent": ("float", Num(1.0, 100.0)),
        "fill_time": ("float", DURATION),
        "fill_constant": ("float", Num(0.0, 1e4, lo_open=True)),
    },
    "wind": {
        "profile": ("str", ("constant", "power", "table")),
        "speed": ("float", SPEED),
        "reference_altitude": ("float", Num(0.0, 1e5, lo_open=True)),
        "exponent": ("float", Num(0.0, 10.0)),
        "altitudes": ("floats", ALTITUDE),
        "speeds": ("floats", SPEED),
        "direction_deg": ("float", AZIMUTH),
    },
    "wind.gust": {
        "start_time": ("float", Num(0.0, 1e5)),
        "duration": ("float", DURATION),
        "amplitude_x": ("float", SPEED),
        "amplitude_y": ("float", SPEED),
        "amplitude_z": ("float", SPEED),
    },
    "design": {
        "altitude": ("float", ALTITUDE),
        "speed": ("float", Num(0.0, 1e4, lo_open=True)),
    },
    "simulation": {
        "stop_altitude": ("float", ALTITUDE),
        "max_time": ("float", DURATION),
        "output_step": ("float", Num(0.0, 1e3, lo_open=True)),
        "model": ("str", ("planar", "spatial")),
        "output_grid": ("str", ("resolved", "uniform")),
    },
}
#: the spatial model's keys (MODEL.md §11.4): an error in a planar scenario, whatever the value
_SPATIAL_KEYS = (
    ("flight", "azimuth_deg"),
    ("deployment", "z"),
    ("deployment", "vz"),
    ("deployment", "azimuth_deg"),
    ("deployment", "omega_p"),
    ("deployment", "omega_b"),
    ("projectile", "axial_inertia"),
    ("projectile", "spin_rate"),
    ("parachute", "axial_inertia"),
    ("wind", "direction_deg"),
    ("wind.gust", "amplitude_z"),
)
_OPTIONAL = {
    "meta.description",
    "meta.source",
    "environment.density",
    "simulation.stop_altitude",
    "simulation.output_grid",
    "riser.model",
    "riser.stiffness",
    "riser.damping",
    "riser.stretch_speed",
    "inflation.fill_time",
    "inflation.fill_constant",
    "wind.speed",
    "wind.reference_altitude",
    "wind.exponent",
    "wind.altitudes",
    "wind.speeds",
    "wind.gust.amplitude_x",
    "wind.gust.amplitude_y",
    "simulation.model",
    *(f"{section}.{key}" for section, key in _SPATIAL_KEYS),
}
_TOP = {
    "meta",
    "environment",
    "flight",
    "deployment",
    "projectile",
    "parachute",
    "riser",
    "simulation",
    "inflation",
    "wind",
    "design",
    "solver",
}
_WIND_KEYS = {
    "constant": ("speed",),
    "power": ("speed", "reference_altitude", "exponent"),
    "table": ("altitudes", "speeds"),
}

NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
MAX_TABLE_POINTS = 256  # a wind table's length (the packed parameters hold it)
MAX_SAMPLES = 10_000_000  # output rows one run may produce (max_time / output_step)
SAMPLES_VARIABLE = "CROSSCHECK_MAX_SAMPLES"


def max_samples() -> int:
    """The cap on max_time / output_step: :data:`MAX_SAMPLES`, or the environment's
    ``CROSSCHECK_MAX_SAMPLES`` where a user raises it on purpose."""
    raw = os.environ.get(SAMPLES_VARIABLE)
    if raw is None:
        return MAX_SAMPLES
    try:
        return max(1, int(raw))
    except ValueError:
        return MAX_SAMPLES


def _number(source: str, key: str, value: Any, rule: Num | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(source, key, value, "expected a number")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(source, key, value, "is too large") from None
    if not math.isfinite(x):
        raise ScenarioError(source, key, value, "must be finite")
    problem = rule.problem(x) if rule is not None else None
    if problem:
        raise ScenarioError(source, key, value, problem)
    return x


def _check_value(source: str, key: str, value: Any, kind: str, rule: Any) -> Any:
    if kind == "float":
        return _number(source, key, value, rule)
    if kind == "floats":
        if not isinstance(value, list) or not value:
            raise ScenarioError(source, key, value, "expected a non-empty array of numbers")
        if len(value) > MAX_TABLE_POINTS:
            raise ScenarioError(
                source, key, f"<{len(value)} values>", f"at most {MAX_TABLE_POINTS} values"
            )
        return tuple(_number(source, f"{key}[{i}]", v, rule) for i, v in enumerate(value))
    if kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(source, key, value, "expected a string")
        if rule == "name" and not NAME_PATTERN.fullmatch(value):
            raise ScenarioError(
                source,
                key,
                value,
                "must be a plain name: letters, digits, _, - and ., not "
                "starting with a dot, at most 100 characters (it names files)",
            )
        if isinstance(rule, tuple) and value not in rule:
            raise ScenarioError(source, key, value, f"must be one of {', '.join(rule)}")
        return value
    if kind == "bool" and not isinstance(value, bool):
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


def _forbid(
    source: str, table: Mapping[str, Any], section: str, keys: Iterable[str], why: str
) -> None:
    for key in keys:
        if key in table:
            raise ScenarioError(source, f"{section}.{key}", table[key], why)


def _riser(data: Mapping[str, Any], source: str) -> Riser:
    t = _table(data, "riser", source)
    if t.get("model", "rigid") == "elastic":
        for key in ("stiffness", "damping"):
            if key not in t:
                raise ScenarioError(
                    source, f"riser.{key}", _MISSING, 'required when riser.model = "elastic"'
                )
    else:
        _forbid(
            source,
            t,
            "riser",
            ("stiffness", "damping", "stretch_speed"),
            'only for riser.model = "elastic" (the rigid riser has no such property)',
        )
    return Riser(**t)


def _inflation(data: Mapping[str, Any], source: str) -> Inflation | None:
    if "inflation" not in data:
        return None
    t = _table(data, "inflation", source)
    given = [k for k in ("fill_time", "fill_constant") if k in t]
    if len(given) != 1:
        raise ScenarioError(
            source,
            "inflation.fill_time",
            t.get("fill_time", _MISSING) if given else _MISSING,
            "give exactly one of inflation.fill_time or inflation.fill_constant",
        )
    return Inflation(**t)


def _wind(data: Mapping[str, Any], source: str) -> Wind | None:
    if "wind" not in data:
        return None
    t = _table(data, "wind", source)
    wanted = _WIND_KEYS[t["profile"]]
    for key in wanted:
        if key not in t:
            raise ScenarioError(
                source, f"wind.{key}", _MISSING, f'required for profile = "{t["profile"]}"'
            )
    others = {k for v in _WIND_KEYS.values() for k in v} - set(wanted)
    _forbid(source, t, "wind", sorted(others), f'not used by profile = "{t["profile"]}"')
    if t["profile"] == "table":
        alt, spd = t["altitudes"], t["speeds"]
        if len(alt) != len(spd):
            raise ScenarioError(
                source,
                "wind.speeds",
                list(spd),
                f"has {len(spd)} values for {len(alt)} wind.altitudes",
            )
        for i in range(1, len(alt)):
            if not alt[i] > alt[i - 1]:
                raise ScenarioError(
                    source,
                    "wind.altitudes",
                    list(alt),
                    f"must be strictly increasing (value {i} is {alt[i]:g})",
                )
    gust = None
    if "gust" in data["wind"]:
        gust = Gust(**_table(data, "wind.gust", source))
    return Wind(gust=gust, **t)


def _given(data: Mapping[str, Any], section: str, key: str) -> tuple[bool, Any]:
    """(present, value) of ``section.key`` in the raw tables."""
    node: Any = data
    for part in section.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    if not isinstance(node, Mapping) or key not in node:
        return False, None
    return True, node[key]


def _check_spatial(
    data: Mapping[str, Any], source: str, projectile: Projectile, parachute: Parachute
) -> None:
    """The spatial model's rules (MODEL.md §11.4): its keys only with ``model = "spatial"``;
    there both axial inertias, 0 < I_ax ≤ 2J, and angular velocities of three components."""
    spatial = _given(data, "simulation", "model")[1] == "spatial"
    if not spatial:
        for section, key in _SPATIAL_KEYS:
            present, value = _given(data, section, key)
            if present:
                raise ScenarioError(
                    source,
                    f"{section}.{key}",
                    value,
                    'is a spatial key: it needs simulation.model = "spatial"',
                )
        return
    for section, body in (("projectile", projectile), ("parachute", parachute)):
        key = f"{section}.axial_inertia"
        if body.axial_inertia is None:
            raise ScenarioError(source, key, _MISSING, 'required when simulation.model = "spatial"')
        if body.axial_inertia > 2.0 * body.inertia:
            raise ScenarioError(
                source,
                key,
                body.axial_inertia,
                f"must not exceed 2 × {section}.inertia = {2.0 * body.inertia:g} kg m² "
                "(the rigid-body limit of an axisymmetric body)",
            )
    for key in ("omega_p", "omega_b"):
        present, value = _given(data, "deployment", key)
        if present and len(value) != 3:
            raise ScenarioError(
                source, f"deployment.{key}", value, "expected 3 components (rad/s, world axes)"
            )


def scenario_from_dict(
    data: Mapping[str, Any],
    source: str = "<dict>",
    provenance: Mapping[str, tuple[str, str]] | None = None,
) -> Scenario:
    """Validate a nested dict (as parsed from TOML) into a :class:`Scenario`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "<toml>", type(data).__name__, "expected tables")
    for key, value in data.items():
        if key not in _TOP:
            raise ScenarioError(source, key, value, "unknown table")
    meta = Meta(**_table(data, "meta", source))
    env = _table(data, "environment", source)
    if env["atmosphere"] == "constant" and "density" not in env:
        raise ScenarioError(
            source, "environment.density", _MISSING, 'required when atmosphere = "constant"'
        )
    if env["atmosphere"] == "isa" and "density" in env:
        raise ScenarioError(
            source,
            "environment.density",
            env["density"],
            'only allowed when atmosphere = "constant"',
        )
    environment = Environment(**env)
    has_flight, has_deploy = "flight" in data, "deployment" in data
    if has_flight == has_deploy:
        raise ScenarioError(
            source,
            "flight",
            _MISSING if not has_flight else "<table>",
            "give exactly one of [flight] or [deployment]",
        )
    flight = Flight(**_table(data, "flight", source)) if has_flight else None
    deployment = Deployment(**_table(data, "deployment", source)) if has_deploy else None
    projectile = Projectile(**_table(data, "projectile", source))
    am = ApparentMass(**_table(data, "parachute.apparent_mass", source))
    parachute = Parachute(apparent_mass=am, **_table(data, "parachute", source))
    riser = _riser(data, source)
    inflation = _inflation(data, source)
    wind = _wind(data, source)
    design = Design(**_table(data, "design", source)) if "design" in data else None
    simulation = Simulation(**_table(data, "simulation", source))
    _check_spatial(data, source, projectile, parachute)
    if simulation.output_step > simulation.max_time:
        raise ScenarioError(
            source,
            "simulation.output_step",
            simulation.output_step,
            "must not exceed simulation.max_time",
        )
    limit = max_samples()
    if simulation.max_time / simulation.output_step > limit:
        raise ScenarioError(
            source,
            "simulation.output_step",
            simulation.output_step,
            f"gives {simulation.max_time / simulation.output_step:.3g} samples "
            f"over simulation.max_time = {simulation.max_time:g} s, more than "
            f"the limit {limit}; raise it on purpose with {SAMPLES_VARIABLE}",
        )
    if deployment is not None and simulation.stop_altitude >= deployment.y:
        raise ScenarioError(
            source,
            "simulation.stop_altitude",
            simulation.stop_altitude,
            f"must be below the deployment altitude {deployment.y:g} m ([deployment] y)",
        )
    if (
        deployment is not None
        and deployment.vx == 0.0
        and deployment.vy == 0.0
        and not deployment.vz
        and wind is None
    ):
        raise ScenarioError(
            source,
            "deployment.vx",
            deployment.vx,
            "zero airspeed at deployment leaves the deployment angles undefined",
        )
    # With [flight], the deployment altitude and airspeed are known only after the ballistic
    # phase: physics.deployment.deployment_state checks them there, with the same errors.
    solver = data.get("solver", {})
    if not isinstance(solver, Mapping) or any(not isinstance(v, Mapping) for v in solver.values()):
        raise ScenarioError(source, "solver", solver, "expected [solver.<backend>] tables")
    frozen_solver = MappingProxyType({k: MappingProxyType(dict(v)) for k, v in solver.items()})
    return Scenario(
        meta=meta,
        environment=environment,
        projectile=projectile,
        parachute=parachute,
        riser=riser,
        simulation=simulation,
        flight=flight,
        deployment=deployment,
        inflation=inflation,
        wind=wind,
        design=design,
        solver=frozen_solver,
        source=source,
        provenance=MappingProxyType(dict(provenance or {})),
    )


# ----------------------------------------------------------------------------- overrides
def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """Parse ``section.key=value``; the value is read as TOML (number, bool, string, array)."""
    if "=" not in text:
        raise ScenarioError(source, text, _MISSING, "expected section.key=value")
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key or "." not in key:
        raise ScenarioError(source, key or text, raw, "expected section.key=value")
    if any(ord(c) < 32 for c in raw):
        raise ScenarioError(
            source, key, raw, "a value must be one line, without control characters"
        )
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word, e.g. atmosphere=constant
    except RecursionError:
        raise ScenarioError(source, key, raw[:20] + "...", "nested too deeply") from None
    return key, value


def apply_overrides(
    data: dict[str, Any], overrides: Iterable[tuple[str, Any]], source: str
) -> None:
    """Set ``section.key`` values in a nested dict; a key that does not exist is an error."""
    for key, value in overrides:
        parts = key.split(".")
        section = ".".join(parts[:-1])
        node: Any = data
        if parts[0] == "solver":
            if len(parts) != 3:
                raise ScenarioError(source, key, value, "expected solver.BACKEND.SETTING")
        elif section not in _SCHEMA or parts[-1] not in _SCHEMA[section]:
            raise ScenarioError(source, key, value, "unknown key")
        for i, part in enumerate(parts[:-1]):
            if part not in node:
                if section in ("flight", "deployment"):
                    raise ScenarioError(
                        source, key, value, f"this scenario has no [{section}] table"
                    )
                node[part] = {}
            node = node[part]
            if not isinstance(node, dict):
                where = ".".join(parts[: i + 1])
                raise ScenarioError(source, key, value, f"{where} is not a table in the scenario")
        node[parts[-1]] = value


# ----------------------------------------------------------------------------- loading
_PROVENANCE = re.compile(
    r"^\s*([A-Za-z0-9_]+)\s*=.*#\s*(paper|assumed|calibrated)\s*:\s*(.*)$", re.IGNORECASE
)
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
    """Read, override and validate a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        A scenario TOML file (see ``models/``).
    overrides : iterable of str or (str, value) pairs
        ``"section.key=value"`` strings (as ``--set`` takes them) or ``(key, value)`` pairs,
        applied before validation.

    Returns
    -------
    Scenario
        The validated, frozen scenario.

    Raises
    ------
    ScenarioError
        When the file cannot be read, is not TOML, or a key or value is wrong: one line
        naming the file, the key and the value.  A wrong value given by an override is
        reported as ``--set``'s, not the file's.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(source, "<file>", source, exc.strerror or "cannot be read") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            source, "<file>", source, f"is not UTF-8 text (byte {exc.start}); save it as UTF-8"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(
            source, "<toml>", str(exc).split(" (")[0], f"malformed TOML: {exc}"
        ) from None
    except RecursionError:
        raise ScenarioError(
            source, "<toml>", source, "arrays or tables nested too deeply"
        ) from None
    pairs = [parse_override(o) if isinstance(o, str) else o for o in overrides]
    apply_overrides(data, pairs, "--set")
    provenance = _read_provenance(text)
    for key, _ in pairs:
        provenance[key] = ("override", "set on the command line")
    try:
        return scenario_from_dict(data, source, provenance)
    except ScenarioError as exc:
        if any(exc.key == k or exc.key.startswith(k + "[") for k, _ in pairs):
            raise ScenarioError("--set", exc.key, exc.value, exc.problem) from None
        raise
