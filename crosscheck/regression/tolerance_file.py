"""The one tolerance file of a reference directory: ``DIR/tolerances.toml``.

A check passes when ``metric(run − reference) ≤ tolerance``, the metric being one of
:data:`crosscheck.compare.METRICS` (``max_abs`` in the channel's SI unit, ``rms`` likewise,
``nrms`` and ``theil`` dimensionless).  Layout::

    [settings]
    output_step = 0.05        # s; sample step of the references that --update writes
    min_overlap = 0.9         # least fraction of a reference's time span the run must cover

    [default]                 # every backend, every scenario
    y_b = { max_abs = 1e-4 }  # channel = { metric = tolerance, ... }

    [backend.pymunk]          # overrides for one backend
    tension = { max_abs = 1e-3 }

    [scenario.zhu_liu_2009]                 # overrides for one scenario (by meta.name)
    [scenario.zhu_liu_2009.backend.pymunk]  # ... and one backend in it

Later tables win, metric by metric: default < backend < scenario < scenario.backend.
``channel = false`` drops a channel from the checks of that table's scope.  Unknown tables,
channels and metrics and negative tolerances are errors that name the key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..compare import METRICS
from ..trajectory import COLUMNS, UNITS
from .references import ReferenceStoreError

TOLERANCE_FILE = "tolerances.toml"
#: every channel a tolerance may name: the MODEL.md §7 columns, the extras, and |Δr_b|
KNOWN_CHANNELS: frozenset[str] = frozenset(COLUMNS[1:]) | frozenset(UNITS) - {"t"} | {"position"}
DEFAULT_MIN_OVERLAP = 0.9

Tolerances = Mapping[str, Mapping[str, float]]  # channel -> metric -> tolerance


@dataclass(frozen=True)
class ToleranceTable:
    """The parsed tolerance file; :meth:`resolve` gives one (scenario, backend)'s tolerances."""

    source: str
    output_step: float | None = None
    min_overlap: float = DEFAULT_MIN_OVERLAP
    default: Mapping[str, Any] = field(default_factory=dict)
    backend: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    scenario: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def resolve(self, scenario: str, backend: str) -> Tolerances:
        """channel → metric → tolerance for ``backend`` on the scenario named ``scenario``."""
        merged: dict[str, dict[str, float]] = {}
        scen = self.scenario.get(scenario, {})
        layers = (
            self.default,
            self.backend.get(backend, {}),
            scen.get("channels", {}),
            scen.get("backend", {}).get(backend, {}),
        )
        for layer in layers:
            for channel, metrics in layer.items():
                if metrics is False:
                    merged.pop(channel, None)
                else:
                    merged.setdefault(channel, {}).update(metrics)
        return MappingProxyType({c: MappingProxyType(m) for c, m in merged.items() if m})


def read_tolerances(directory: str | Path) -> ToleranceTable:
    """Read and validate ``directory/tolerances.toml``; :class:`ReferenceStoreError` if bad."""
    return read_tolerance_file(
        Path(directory) / TOLERANCE_FILE,
        "tolerance file not found (every reference directory needs one)",
    )


def read_tolerance_file(
    path: str | Path, missing: str = "tolerance file not found"
) -> ToleranceTable:
    """Read and validate a tolerance file at ``path`` (the layout of ``tolerances.toml``;
    ``missing`` says what an absent file is); :class:`ReferenceStoreError` if bad."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReferenceStoreError(f"{path}: {missing}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReferenceStoreError(f"{path}: cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ReferenceStoreError(f"{path}: malformed TOML ({exc})") from None
    return parse_tolerances(data, str(path))


def parse_tolerances(data: Mapping[str, Any], source: str = "<dict>") -> ToleranceTable:
    """Validate the nested dict of a tolerance file (as parsed from TOML)."""
    _only(data, {"settings", "default", "backend", "scenario"}, source, "")
    settings = _table(data.get("settings", {}), source, "settings")
    _only(settings, {"output_step", "min_overlap"}, source, "settings.")
    output_step = settings.get("output_step")
    if output_step is not None:
        output_step = _number(output_step, source, "settings.output_step", positive=True)
    min_overlap = _number(
        settings.get("min_overlap", DEFAULT_MIN_OVERLAP), source, "settings.min_overlap"
    )
    if not 0 < min_overlap <= 1:
        _fail(source, "settings.min_overlap", min_overlap, "must be in (0, 1]")
    backends = {
        name: _channels(t, source, f"backend.{name}")
        for name, t in _table(data.get("backend", {}), source, "backend").items()
    }
    scenarios = {}
    for name, table in _table(data.get("scenario", {}), source, "scenario").items():
        table = _table(table, source, f"scenario.{name}")
        per_backend = _table(table.get("backend", {}), source, f"scenario.{name}.backend")
        channels = {k: v for k, v in table.items() if k != "backend"}
        scenarios[name] = {
            "channels": _channels(channels, source, f"scenario.{name}"),
            "backend": {
                b: _channels(t, source, f"scenario.{name}.backend.{b}")
                for b, t in per_backend.items()
            },
        }
    return ToleranceTable(
        source=source,
        output_step=output_step,
        min_overlap=min_overlap,
        default=_channels(data.get("default", {}), source, "default"),
        backend=backends,
        scenario=scenarios,
    )


def normalise(
    tolerances: Mapping[str, float | Mapping[str, float]], source: str = "tolerances"
) -> Tolerances:
    """Validate a tolerance mapping given in code; a bare number means ``max_abs``."""
    spelled = {
        c: ({"max_abs": m} if isinstance(m, int | float) and not isinstance(m, bool) else m)
        for c, m in tolerances.items()
    }
    return MappingProxyType(
        {c: MappingProxyType(m) for c, m in _channels(spelled, source, "").items() if m}
    )


# ----------------------------------------------------------------------------- validation
def _channels(table: Any, source: str, where: str) -> dict[str, Any]:
    table = _table(table, source, where)
    out: dict[str, Any] = {}
    prefix = f"{where}." if where else ""
    for channel, metrics in table.items():
        key = prefix + channel
        if channel not in KNOWN_CHANNELS:
            _fail(source, key, metrics, "unknown channel")
        if metrics is False:
            out[channel] = False
            continue
        metrics = _table(metrics, source, key)
        checked = {}
        for metric, value in metrics.items():
            if metric not in METRICS:
                _fail(
                    source,
                    f"{key}.{metric}",
                    value,
                    f"unknown metric (known: {', '.join(METRICS)})",
                )
            checked[metric] = _number(value, source, f"{key}.{metric}")
        out[channel] = checked
    return out


def _table(value: Any, source: str, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        _fail(source, where, value, "expected a table")
    return value


def _number(value: Any, source: str, key: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        _fail(source, key, value, "expected a finite number")
    if value < 0 or (positive and value == 0):
        _fail(source, key, value, "must be positive" if positive else "must not be negative")
    return float(value)


def _only(table: Mapping[str, Any], allowed: set[str], source: str, prefix: str) -> None:
    for key, value in table.items():
        if key not in allowed:
            _fail(source, prefix + key, value, f"unknown key (known: {', '.join(sorted(allowed))})")


def _fail(source: str, key: str, value: Any, problem: str):
    shown = "<table>" if isinstance(value, Mapping) else repr(value)
    raise ReferenceStoreError(f"{source}: {key} = {shown}: {problem}")
