"""The report page: header facts, the parameter and capability tables, jinja2 rendering.

The page is self-contained: inline CSS, no scripts, no network resources; the figures are
PNG data URIs and the summary chart inline SVG, so that the one file can be mailed.  Links go
to the CSV/JSON files beside it and to docs/model.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import platform
import subprocess
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from jinja2 import Environment, FileSystemLoader, StrictUndefined, select_autoescape

from .runner import BackendResult

TEMPLATES = Path(__file__).with_name("templates")
VERSION_PACKAGES = ("numpy", "scipy", "exudyn", "pymunk", "numba", "matplotlib", "crosscheck")


def git_revision(where: Path | None = None) -> str:
    """``git rev-parse --short HEAD`` of the code's repository, "unknown" outside one.

    " (with uncommitted changes)" is appended when tracked files differ from HEAD.
    """
    where = where or Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=where,
            check=True,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        # --no-optional-locks: a report must not write to the repository's index
        dirty = subprocess.run(
            ["git", "--no-optional-locks", "status", "--porcelain", "-uno"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if not rev:
        return "unknown"
    return f"{rev} (with uncommitted changes)" if dirty.strip() else rev


def versions() -> dict[str, str]:
    """Python's version and those of the numerical packages ("not installed" if absent)."""
    out = {"python": platform.python_version()}
    for name in VERSION_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def parameter_rows(scenario) -> list[dict[str, Any]]:
    """Every scenario value with its provenance: paper / assumed / calibrated / override."""
    rows = []

    def walk(prefix: str, node: Mapping[str, Any]) -> None:
        for key, value in node.items():
            full = f"{prefix}.{key}" if prefix else key
            if isinstance(value, Mapping):
                walk(full, value)
                continue
            kind, reason = scenario.provenance.get(full, ("unmarked", ""))
            shown = ("true" if value else "false") if isinstance(value, bool) else value
            rows.append({"key": full, "value": shown, "kind": kind, "reason": reason})

    data = scenario.to_dict()
    walk("", {k: v for k, v in data.items() if k != "meta"})
    return rows


def capability_rows(
    names: Sequence[str], results: Mapping[str, BackendResult], scenario
) -> tuple[list[str], list[dict[str, Any]]]:
    """The capability matrix: flag columns (from the Capability enum) and one row a backend.

    Settings are those of the run; for a backend that failed, its settings for the scenario.
    """
    from ..backends import REGISTRY, Capability

    flags = [
        c
        for c in Capability
        if c.value
        and c not in (Capability.APPARENT_MASS_EXACT, Capability.APPARENT_MASS_APPROXIMATE)
    ]
    columns = [c.name.lower().replace("_", " ") for c in flags]
    rows = []
    for name in names:
        cls = REGISTRY[name]
        res = results[name]
        if res.ok:
            settings = res.trajectory.meta.get("settings", {})
            engine = res.trajectory.meta.get("engine", "")
        else:
            try:
                settings = dataclasses.asdict(cls().settings_for(scenario))
            except Exception as exc:  # the settings themselves may be what failed
                settings = {"error": str(exc)}
            engine = ""
        rows.append(
            {
                "name": name,
                "description": cls.description,
                "flags": [f in cls.capabilities for f in flags],
                "apparent_mass": cls.capabilities.apparent_mass,
                "integrator": cls.integrator,
                "settings": settings,
                "engine": engine,
                "status": res.status,
            }
        )
    return columns, rows


def num(value: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits; "—" for None or NaN."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "—"
        return f"{value:.{digits}g}"
    return str(value)


def ratio(value: Any) -> str:
    """A ratio ≥ 1 such as a run-time ratio: "1.83×", "227×", "7,809×"."""
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:,.0f}×" if value >= 100 else f"{value:.3g}×"


@functools.cache
def _environment() -> Environment:
    """The jinja2 environment, made once per process: it keeps the compiled template
    (compiling it takes about 0.1 s, and a sweep or a test session renders many pages)."""
    env = Environment(
        loader=FileSystemLoader(TEMPLATES),
        undefined=StrictUndefined,
        autoescape=select_autoescape(("html", "j2")),
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["num"] = num
    env.filters["ratio"] = ratio
    return env


def render(context: Mapping[str, Any]) -> str:
    """The HTML page from ``templates/report.html.j2``."""
    return _environment().get_template("report.html.j2").render(**context)
