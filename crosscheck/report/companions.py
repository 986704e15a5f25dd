"""The other scenarios a report is built beside (``crosscheck report A.toml B.toml``), and
the one line of a summary that points to where the design loads of the same system are.

Below both :mod:`.build` (which writes the line into each report) and :mod:`.index` (which
builds the reports and their index), so that neither imports the other.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from markupsafe import Markup, escape


@dataclass(frozen=True)
class Companion:
    """Another scenario of the same command, built beside this one under the index."""

    name: str
    file: str
    inflation: bool
    elastic: bool


def companion(name: str, file: str, scenario) -> Companion:
    """A scenario of the same command, as another's report names it."""
    return Companion(name, file, scenario.inflation is not None, scenario.riser.model == "elastic")


def pointer(scenario, companions_: tuple[Companion, ...], instant: bool) -> Markup | None:
    """The summary's one line for a case whose peak tension is the instant-inflation value
    (``instant``): where the design loads of the same system are — the report of a scenario
    of the same command with an ``[inflation]`` table (linked, with the index), else such a
    scenario file beside this one (named, with the command that builds both).  None when
    the case has its own opening load or no such scenario is known."""
    if not instant or scenario.inflation is not None:
        return None
    built = [c for c in companions_ if c.inflation]
    if built:
        c = max(built, key=lambda c: c.elastic)  # the one with the snatch too, if any
        what = "with the canopy's inflation" + (" and an elastic riser" if c.elastic else "")
        loads = "opening and snatch loads" if c.elastic else "opening load"
        return Markup(
            f"This case has no opening load. The design loads of the same system {what} — "
            f'its {loads} — are in the report of <a href="../{escape(c.name)}/index.html">'
            f"{escape(c.name)}</a> (<code>{escape(c.file)}</code>), tabled beside this "
            'case\'s in <a href="../index.html">the index</a>.'
        )
    sibling = _sibling_with_inflation(Path(scenario.source), scenario.simulation.spatial)
    if sibling is None:
        return None
    file, elastic = sibling
    what = "with the canopy's inflation" + (" and an elastic riser" if elastic else "")
    return Markup(
        f"This case has no opening load. The design loads of the same system {what} come "
        f"from <code>{escape(file)}</code>: <code>crosscheck report {escape(scenario.source)} "
        f"{escape(file)}</code> builds both reports and an index that tables their loads."
    )


def _sibling_with_inflation(path: Path, spatial: bool = False) -> tuple[str, bool] | None:
    """A scenario file beside ``path`` named ``<its stem>_*.toml`` with an ``[inflation]``
    table (the one with an elastic riser first), of the same model (planar or ``spatial``):
    (its path, whether the riser is elastic)."""
    found = []
    for other in sorted(path.parent.glob(f"{path.stem}_*.toml")):
        try:
            data = tomllib.loads(other.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            continue
        simulation = data.get("simulation") if isinstance(data.get("simulation"), dict) else {}
        if (simulation.get("model") == "spatial") != spatial:
            continue  # the paper case's loads are not its crosswind twin's
        if isinstance(data.get("inflation"), dict):
            riser = data.get("riser") if isinstance(data.get("riser"), dict) else {}
            found.append((str(other), riser.get("model") == "elastic"))
    return max(found, key=lambda f: f[1]) if found else None
