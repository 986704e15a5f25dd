"""Several scenarios in one ``crosscheck report``, and the index page of their design loads.

``crosscheck report A.toml B.toml ...`` writes each scenario's report into
``DIR/<scenario name>`` (``DIR``: ``--out``, default ``out/report``) and ``DIR/index.html``:
one table with each report's verdict, the speed at the design altitude and the design loads —
the peak riser tension and what it is, the opening load (with an inflation model) and the
snatch load (with an elastic riser) — each linked to its report.  The numbers are those of
each report's summary (its ``metrics.json``), never computed again.

Every scenario is read and every output directory checked before anything runs; a report
that was built is kept when a later one fails.  ``DIR/index.html`` is replaced only when an
earlier index wrote it (:data:`MARK`), never a user's file or a report's own page.

A scenario whose peak tension is the instant-inflation value (no ``[inflation]`` table)
has no opening load; :func:`~.companions.pointer` gives its summary the one line that says where the
design loads of the same system are.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from markupsafe import Markup

from .companions import Companion, companion

#: the mark of an index page this module wrote (only such a page is replaced)
MARK = '<meta name="generator" content="crosscheck report index">'
DEFAULT_ROOT = Path("out") / "report"


@dataclass(frozen=True)
class Planned:
    file: str
    scenario: Any  # crosscheck.scenario.Scenario

    @property
    def name(self) -> str:
        return self.scenario.meta.name


def plan(files, overrides) -> list[Planned]:
    """Each scenario read and validated (ScenarioError for the first bad one); UsageError
    when two have the same name (their reports would share a directory)."""
    from ..errors import UsageError
    from ..physics.deployment import deployment_state
    from ..scenario import load_scenario

    planned, seen = [], {}
    for file in files:
        scenario = load_scenario(file, overrides)
        deployment_state(scenario)  # its mistake before any report runs
        name = scenario.meta.name
        if name in seen:
            raise UsageError(
                f"{file}: meta.name = {name!r} is also the name of {seen[name]}: their "
                f"reports would share DIR/{name}; give each scenario its own name"
            )
        seen[name] = file
        planned.append(Planned(file, scenario))
    return planned


def companions(planned: list[Planned], own: Planned) -> tuple[Companion, ...]:
    """The other scenarios of the same command, as ``own``'s report names them."""
    return tuple(companion(p.name, p.file, p.scenario) for p in planned if p is not own)


def check_index(root: Path) -> None:
    """Refuse (UsageError) a ``root/index.html`` that an index of this module did not write."""
    from ..errors import UsageError

    index = root / "index.html"
    if not index.exists() and not index.is_symlink():
        return
    try:
        ours = index.is_file() and MARK in index.read_text(encoding="utf-8", errors="replace")
    except OSError:
        ours = False
    if not ours:
        raise UsageError(
            f"--out {root}: holds index.html, which no crosscheck report index wrote; "
            "refusing to replace it, choose another directory"
        )


def build_reports(options, files, root: Path | None) -> tuple[list, Path]:
    """Build the report of each scenario file into ``root/<name>``, then the index; returns
    the outcomes (:class:`~.build.ReportOutcome`) and the index's path.  ``options``: a
    :class:`~.build.ReportOptions` whose ``scenario`` and ``out`` are replaced per file."""
    from . import outdir
    from .build import build_report, report_files, with_reference

    root = DEFAULT_ROOT if root is None else root
    outdir.refuse_current_directory(root)
    planned = plan(files, options.overrides)
    check_index(root)
    for p in planned:  # every directory checked before the first report runs
        chosen = with_reference(options, p.scenario)
        names = list(dict.fromkeys([chosen.reference, *options.backends]))
        still_air = chosen.reference if p.scenario.wind is not None else None
        out = root / p.name
        outdir.check_out(
            out, outdir.identity(p.scenario, p.file), report_files(names, still_air), options.force
        )
    t0 = time.perf_counter()
    outcomes = []
    for p in planned:
        each = dataclasses.replace(
            options, scenario=p.file, out=str(root / p.name), companions=companions(planned, p)
        )
        outcomes.append(build_report(each))
    index = write_index(root, planned, time.perf_counter() - t0)
    return outcomes, index


# ----------------------------------------------------------------------------- the page
def _fact(facts: list[dict], start: str) -> dict | None:
    return next((f for f in facts if f["label"].startswith(start)), None)


def entry(root: Path, planned: Planned) -> dict[str, Any]:
    """One row of the index, from the report's metrics.json."""
    from ..summary import INSTANT_INFLATION

    out = root / planned.name
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    facts = doc["summary"]["facts"]
    scenario = planned.scenario
    peak = _fact(facts, "peak riser tension")
    if peak is not None:
        first = peak["note"].split(";")[0]
        what = INSTANT_INFLATION if peak["kind"] == "model artefact" else first
        peak = {"value": peak["value"], "what": what, "kind": peak["kind"]}
    opening = _fact(facts, "opening load")
    snatch = _fact(facts, "snatch load")
    factor = None
    if opening is not None and "opening-load factor" in opening["note"]:
        factor = opening["note"].split("opening-load factor", 1)[1].split("(")[0].strip()
    return {
        "name": planned.name,
        "href": f"{planned.name}/index.html",
        "file": planned.file,
        "description": scenario.meta.description,
        "passed": doc["check"]["passed"],
        "failures": len(doc["check"]["failures"]),
        "design": _design(facts),
        "peak": peak,
        "opening": None if opening is None else {"value": opening["value"], "factor": factor},
        "snatch": None if snatch is None else {"value": snatch["value"]},
        "no_opening": None
        if scenario.inflation is not None
        else "no [inflation] table: the canopy is taken as open at deployment",
        "no_snatch": None
        if scenario.riser.model == "elastic"
        else "a rigid riser: no line stretch, no snatch",
        "wall_time": doc["wall_time_total"],
        "generated": doc["generated"],
    }


def _design(facts: list[dict]) -> dict | None:
    """The speed at the design altitude: its value and what it is ("imposed" by a
    calibration, a "result", or "not reached" and why)."""
    fact = _fact(facts, "speed at")
    if fact is None:
        return None
    kind = "imposed by calibration" if fact["kind"] == "imposed" else fact["kind"]
    value = fact["note"] if fact["kind"] == "not reached" else fact["value"]
    label = fact["label"].replace("speed at the design altitude", "at")
    return {"value": value, "kind": kind, "css": fact["kind"].replace(" ", "-"), "at": label}


def write_index(root: Path, planned: list[Planned], wall: float) -> Path:
    """Write ``root/index.html`` (atomically) from the reports' metrics.json."""
    from ..outputs import atomic_write_text
    from . import html

    rows = [entry(root, p) for p in planned]
    page = (
        html._environment()
        .get_template("index.html.j2")
        .render(
            mark=Markup(MARK),
            rows=rows,
            generated=datetime.now().astimezone().isoformat(timespec="seconds"),
            versions=html.versions(),
            revision=html.git_revision(),
            wall=wall,
        )
    )
    index = root / "index.html"
    atomic_write_text(index, page)
    return index
