"""A constraint-softness study for the convergence section: a soft-constraint engine's riser
against the reference, over the constraint's time constant and the time step.

The report computes no such study itself.  A benchmark does (the MuJoCo one is
``benchmarks/mujoco_softness.py``) and hands its data over, either as a JSON file
(``crosscheck report ... --softness FILE.json``) or as ``ReportOptions.softness``.  Without
it the convergence section says nothing about softness.

The data, a mapping (the JSON file holds one object)::

    {
      "backend": "mujoco",            # the soft-constraint backend studied
      "reference": "lagrange",        # what its errors are measured against
      "scenario": "zhu_liu_2009",     # the scenario's meta.name
      "points": [                     # one per (time constant, time step) run
        {"time_constant": 0.002,      # s: the constraint's time constant (MuJoCo: solref[0])
         "timestep": 0.001,           # s: the integration step
         "tension_error": 1.2e-6,     # max |T − T_ref| / max T_ref over the descent
         "length_drift": 5.4e-6},     # m: max | |A − C| − l_c |
        ...
      ]
    }

Every key is required, every number finite, the times positive and the errors ≥ 0; an
unknown key is an error, so that a misspelt one is not silently dropped.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SoftnessError

POINT_KEYS = {
    "time_constant": "s",
    "timestep": "s",
    "tension_error": "–",
    "length_drift": "m",
}
STUDY_KEYS = ("backend", "reference", "scenario", "points")


@dataclass(frozen=True)
class SoftnessPoint:
    """One run of the study (see the module docstring for the units)."""

    time_constant: float
    timestep: float
    tension_error: float
    length_drift: float


@dataclass(frozen=True)
class SoftnessStudy:
    """The whole study: which backend against which reference, on which scenario."""

    backend: str
    reference: str
    scenario: str
    points: tuple[SoftnessPoint, ...]

    @property
    def timesteps(self) -> list[float]:
        """The distinct time steps, largest first."""
        return sorted({p.timestep for p in self.points}, reverse=True)


def _number(where: str, value: Any, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SoftnessError(f"{where}: expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or (x <= 0 if positive else x < 0):
        raise SoftnessError(f"{where} = {value!r}: must be {'> 0' if positive else '≥ 0'}")
    return x


def _keys(where: str, data: Any, keys) -> None:
    if not isinstance(data, Mapping):
        raise SoftnessError(f"{where}: expected an object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(keys))
    missing = [k for k in keys if k not in data]
    if unknown:
        raise SoftnessError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(keys)})")
    if missing:
        raise SoftnessError(f"{where}: missing key {missing[0]!r}")


def softness_study(data: Mapping[str, Any]) -> SoftnessStudy:
    """Validate the study's data (the mapping of the module docstring)."""
    _keys("softness", data, STUDY_KEYS)
    for key in ("backend", "reference", "scenario"):
        if not isinstance(data[key], str) or not data[key]:
            raise SoftnessError(f"softness.{key}: expected a name, got {data[key]!r}")
    if not isinstance(data["points"], list | tuple) or not data["points"]:
        raise SoftnessError("softness.points: expected a non-empty list")
    points = []
    for i, raw in enumerate(data["points"]):
        where = f"softness.points[{i}]"
        _keys(where, raw, tuple(POINT_KEYS))
        points.append(
            SoftnessPoint(
                **{
                    k: _number(f"{where}.{k}", raw[k], positive=k in ("time_constant", "timestep"))
                    for k in POINT_KEYS
                }
            )
        )
    return SoftnessStudy(data["backend"], data["reference"], data["scenario"], tuple(points))


def read_softness(path: str | Path) -> SoftnessStudy:
    """The study from a JSON file; :class:`SoftnessError` naming the file and the key."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SoftnessError(f"{path}: cannot be read as JSON ({exc})") from None
    try:
        return softness_study(data)
    except SoftnessError as exc:
        raise SoftnessError(f"{path}: {exc}") from None
