"""Sweep parameters on the command line: ``KEY=SPEC`` → :class:`ParameterSpec` → :class:`Parameter`.

``KEY`` is any scenario key (``parachute.reference_area``, ``solver.lagrange.rtol``, ...).
``SPEC`` is one of

- a list, ``0.05,0.06,0.07`` (values read as TOML scalars; one value is a fixed override);
- a range, ``0.05:0.08:7`` (start:stop:count, both ends included, evenly spaced);
- a relative band around the scenario's own (nominal) value, ``±10%`` or ``+-10%``;
  ``±10%:5`` gives 5 levels for a grid or one-at-a-time sweep (default 3: low, nominal, high);
- a distribution, ``normal(0.062,0.002)``, for a Monte Carlo study: recognised here by its
  form ``NAME(...)``, parsed and checked by the study (:mod:`.montecarlo.distributions`).

For Morris and Sobol a parameter needs bounds: a list gives [min, max], a range
[start, stop], a band nominal·(1 ∓ fraction).  A Monte Carlo study needs a distribution; a
band stands for the uniform distribution over those bounds (:mod:`.montecarlo.draws`).
Every mistake is a :class:`ScenarioError` with source ``--vary`` (one line, exit status 2 on
the command line).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ..scenario import Scenario, ScenarioError
from .limits import CASES_VARIABLE, MAX_CASES, too_many

__all__ = ["ParameterSpec", "Parameter", "parse_spec", "parse_specs", "resolve", "nominal_value"]

SOURCE = "--vary"
DEFAULT_BAND_LEVELS = 3
_COUNT = re.compile(r"[0-9]{1,30}")  # ASCII digits only: '²'.isdigit() is True
_DISTRIBUTION = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*\s*\(")  # NAME(...)
_BAND = re.compile(
    r"^(?:±|\+-|\+/-)\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*%"
    r"(?:\s*:\s*(\S+))?$"
)


@dataclass(frozen=True)
class ParameterSpec:
    """A parsed ``KEY=SPEC``, before the scenario supplies the nominal value."""

    key: str
    kind: str  # "list" | "range" | "band" | "distribution"
    text: str  # the SPEC as given
    values: tuple[Any, ...] = ()  # list: the values; range: the evenly spaced values
    fraction: float = 0.0  # band: 0.10 for ±10 %
    levels: int = DEFAULT_BAND_LEVELS  # band: levels on a grid / one-at-a-time axis


@dataclass(frozen=True)
class Parameter:
    """A sweep parameter resolved against the scenario.

    ``levels`` are the values a grid or one-at-a-time sweep visits; ``bounds`` the
    (low, high) interval Morris and Sobol sample (None when the spec gives a single value or
    non-numeric values).  ``distribution`` is what a Monte Carlo study draws from (a
    :class:`~.montecarlo.distributions.Distribution`), set by the study's design
    (:func:`~.montecarlo.draws.build_montecarlo`); None in every other design.
    """

    key: str
    spec: ParameterSpec
    nominal: Any
    levels: tuple[Any, ...]
    bounds: tuple[float, float] | None
    distribution: Any = None

    @property
    def numeric(self) -> bool:
        return all(_is_number(v) for v in self.levels)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fail(key: str, spec: str, problem: str) -> ScenarioError:
    return ScenarioError(SOURCE, key, spec, problem)


def _scalar(raw: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw  # a bare word, e.g. atmosphere=constant
    except RecursionError:  # [[[[...]]]] nested thousands deep
        return raw


def _finite(value: Any) -> bool:
    """A number that is a finite float (a 400-digit integer is not: float() overflows)."""
    try:
        return _is_number(value) and math.isfinite(float(value))
    except OverflowError:
        return False


def _number(key: str, spec: str, raw: str, what: str) -> float:
    value = _scalar(raw.strip())
    if not _finite(value):
        raise _fail(key, spec, f"{what} {_short(raw.strip())!r} is not a finite number")
    return float(value)


def _short(text: str) -> str:
    return text if len(text) <= 30 else text[:27] + "..."


def _count(key: str, spec: str, raw: str, what: str) -> int:
    """A level count: ASCII digits, ≥ 2, and within the case limit (checked before any list
    of that length is built)."""
    raw = raw.strip()
    if not _COUNT.fullmatch(raw) or int(raw) < 2:
        raise _fail(key, spec, f"{what} must be an integer ≥ 2")
    problem = too_many("levels", int(raw), MAX_CASES, CASES_VARIABLE)
    if problem:
        raise _fail(key, spec, f"{what} {problem}")
    return int(raw)


def _tidy(x: float) -> float:
    """Round away the last-bit noise of an evenly spaced value (0.060000000000000005 → 0.06)."""
    return float(f"{x:.15g}")


def parse_spec(text: str) -> ParameterSpec:
    """Parse one ``KEY=SPEC`` (see the module docstring)."""
    if "=" not in text:
        raise _fail(text, "", "expected KEY=SPEC, e.g. parachute.reference_area=±10%")
    key, spec = (s.strip() for s in text.split("=", 1))
    if not key or "." not in key:
        raise _fail(key or text, spec, "expected a scenario key section.key before '='")
    if not spec:
        raise _fail(key, spec, "empty SPEC (a list a,b,c, a range start:stop:count or ±N%)")
    if _DISTRIBUTION.match(spec):
        return ParameterSpec(key, "distribution", spec)
    if spec[0] in "±+":
        m = _BAND.match(spec)
        if not m:
            raise _fail(
                key,
                spec,
                "expected a relative band like ±10% or +-10% (optionally ±10%:5 for 5 levels)",
            )
        percent = float(m.group(1))
        if not 0 < percent < 1e6:
            raise _fail(key, spec, "the band must be a positive percentage")
        levels = DEFAULT_BAND_LEVELS
        if m.group(2) is not None:
            levels = _count(key, spec, m.group(2), "the number of band levels")
        return ParameterSpec(key, "band", spec, fraction=percent / 100.0, levels=levels)
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise _fail(key, spec, "expected a range start:stop:count, e.g. 0.05:0.08:7")
        start = _number(key, spec, parts[0], "start")
        stop = _number(key, spec, parts[1], "stop")
        n = _count(key, spec, parts[2], "the range count")
        if start == stop:
            raise _fail(key, spec, "the range start and stop must differ")
        values = tuple(_tidy(start + (stop - start) * i / (n - 1)) for i in range(n))
        return ParameterSpec(key, "range", spec, values=values)
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise _fail(key, spec, "empty item in the list")
    values = tuple(_scalar(s) for s in items)
    if len(set(map(repr, values))) != len(values):
        raise _fail(key, spec, "repeated value in the list")
    for v in values:
        if _is_number(v) and not _finite(v):
            raise _fail(key, spec, f"list value {_short(repr(v))} is not a finite number")
    return ParameterSpec(key, "list", spec, values=values)


def parse_specs(texts: Iterable[str]) -> list[ParameterSpec]:
    """Parse every ``--vary``; a key given twice is an error."""
    specs = [parse_spec(t) for t in texts]
    seen: set[str] = set()
    for s in specs:
        if s.key in seen:
            raise _fail(s.key, s.text, "this key is varied twice")
        seen.add(s.key)
    if not specs:
        raise _fail("<none>", "", "give at least one --vary KEY=SPEC")
    return specs


def nominal_value(scenario: Scenario, key: str, text: str = "") -> Any:
    """The scenario's own value of ``key``; for ``solver.<backend>.<setting>`` the backend's
    documented default when the scenario does not set it."""
    parts = key.split(".")
    if parts[0] == "solver":
        from ..backends import REGISTRY

        if len(parts) != 3:
            raise _fail(key, text, "expected solver.<backend>.<setting>")
        backend, setting = parts[1], parts[2]
        if backend not in REGISTRY:
            raise _fail(key, text, f"unknown backend {backend!r} (known: {', '.join(REGISTRY)})")
        table = scenario.solver.get(backend, {})
        if setting in table:
            return table[setting]
        defaults = REGISTRY[backend].Settings()
        if not hasattr(defaults, setting):
            raise _fail(key, text, f"unknown setting of {backend}")
        return getattr(defaults, setting)
    node: Any = scenario.to_dict()
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            raise _fail(key, text, "no such key in this scenario")
        node = node[part]
    if isinstance(node, dict):
        raise _fail(key, text, "is a table, not a value")
    return node


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    return "number" if _is_number(value) else "string"


def resolve(spec: ParameterSpec, scenario: Scenario) -> Parameter:
    """Attach the nominal value and derive the grid levels and the sampling bounds."""
    nominal = nominal_value(scenario, spec.key, spec.text)
    if spec.kind == "distribution":
        if not _is_number(nominal):
            raise _fail(
                spec.key,
                spec.text,
                f"a distribution needs a numeric key, the scenario has {nominal!r}",
            )
        return Parameter(spec.key, spec, nominal, (), None)
    if spec.kind == "band":
        if not _is_number(nominal):
            raise _fail(
                spec.key,
                spec.text,
                f"a relative band needs a numeric value, the scenario has {nominal!r}",
            )
        if nominal == 0:
            raise _fail(
                spec.key,
                spec.text,
                "a relative band needs a nonzero nominal value; give a list or a range",
            )
        f, n = spec.fraction, spec.levels
        levels = tuple(_tidy(nominal * (1 + f * (2 * i / (n - 1) - 1))) for i in range(n))
        _distinct(spec, levels)
        lo, hi = sorted((_tidy(nominal * (1 - f)), _tidy(nominal * (1 + f))))
        return Parameter(spec.key, spec, nominal, levels, (lo, hi))
    values = spec.values
    for v in values:
        # one column per parameter: every level must be of the nominal value's kind
        if _kind(v) != _kind(nominal):
            raise _fail(
                spec.key,
                spec.text,
                f"{v!r} is not a {_kind(nominal)} like the scenario's value {nominal!r}",
            )
    if _is_number(nominal) and not isinstance(nominal, int):
        values = tuple(float(v) if _is_number(v) else v for v in values)
    _distinct(spec, values)
    numeric = [float(v) for v in values if _is_number(v)]
    bounds = None
    if len(numeric) == len(values) and len(set(numeric)) >= 2:
        bounds = (min(numeric), max(numeric))
    return Parameter(spec.key, spec, nominal, tuple(values), bounds)


def _distinct(spec: ParameterSpec, levels: tuple[Any, ...]) -> None:
    """Refuse levels that coincide once read as the scenario's type (``1,1.0`` for a float
    key, or a band so narrow that its levels round to one value): each would be a
    duplicate case."""
    seen: set[Any] = set()
    for v in levels:
        if v in seen:
            raise _fail(
                spec.key,
                spec.text,
                f"gives the level {v!r} twice (every level must be a distinct value)",
            )
        seen.add(v)
