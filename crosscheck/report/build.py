"""The whole report, written into one directory without losing anything else there.

The output directory is checked before anything runs (:mod:`.outdir`): it must be absent,
empty or an earlier report of the same scenario (``force`` for another), and writable.  The
report is written into a staging directory inside it, then moved in file by file: a reader
sees the old ``index.html`` or the new one, never a half-written one, and only the files of
the earlier report's manifest are replaced or removed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from markupsafe import Markup

from ..compare import METRICS, Comparison
from ..outputs import atomic_write_text, to_jsonable, writing
from ..physics import params as P
from ..physics.deployment import deployment_state
from ..physics.spatial_deployment import spatial_deployment_state
from ..scenario import load_scenario
from ..summary import INSTANT_INFLATION, peak_tension_kind
from ..trajectory import UNITS
from . import companions, html, metrics, modeldoc, outdir, overview, sections, spatial
from .all_figures import draw_all
from .figures import backend_styles
from .runner import BackendResult, ErrataResult, run_all
from .softness import SoftnessStudy


@dataclass(frozen=True)
class ReportOptions:
    """What ``crosscheck report`` was asked for.

    ``tolerances`` overrides entries of the declared table that judges the scenario
    (:func:`.metrics.declared_tolerances`): ``(backend, metric) -> tolerance``.
    ``softness``: a constraint-softness study to draw in the convergence section
    (:mod:`.softness`); None: the section says nothing about softness.
    """

    scenario: str
    backends: tuple[str, ...]
    overrides: tuple[str, ...] = ()
    reference: str = "lagrange"
    #: False when ``reference`` is the default, which gives way to a backend that can run
    #: the scenario where it cannot (:func:`default_reference`: a spatial scenario)
    reference_chosen: bool = True
    curves: tuple[str, ...] = ()
    convergence: bool = False
    out: str | None = None
    tolerances: Mapping[tuple[str, str], float] = field(default_factory=dict)
    jobs: int = 2
    errata: bool = True
    progress: bool | None = None
    timeout: float | None = None  # s for all the runs together; None: no limit
    force: bool = False  # replace a report of another scenario
    softness: SoftnessStudy | None = None
    #: the other scenarios of the same command, built beside this one under an index
    companions: tuple = ()


def default_reference(scenario, names) -> str | None:
    """The backend a report compares with when none was chosen and the default cannot run
    ``scenario``: for a spatial scenario :data:`crosscheck.tolerances.SPATIAL_REFERENCE` (the
    spatial tiers are measured against it) where it can; else the first of ``names`` (then
    of the registry) that can, preferring one with attitude and the exact apparent mass;
    None when none can."""
    from ..backends import REGISTRY, Capability
    from ..backends.base import required_capabilities
    from ..tolerances import SPATIAL_REFERENCE

    need = required_capabilities(scenario)
    able = [n for n in dict.fromkeys([*names, *REGISTRY]) if need in REGISTRY[n].capabilities]
    if scenario.simulation.spatial and SPATIAL_REFERENCE in able:
        return SPATIAL_REFERENCE  # the spatial tiers are declared against it
    full = Capability.ATTITUDE | Capability.APPARENT_MASS_EXACT
    return next((n for n in able if full in REGISTRY[n].capabilities), able[0] if able else None)


def with_reference(options: ReportOptions, scenario) -> ReportOptions:
    """``options`` with the default reference replaced by :func:`default_reference` where it
    cannot run ``scenario`` (a chosen ``--reference`` is kept, and shown not applicable)."""
    from ..backends import REGISTRY
    from ..backends.base import required_capabilities

    if options.reference_chosen:
        return options
    if required_capabilities(scenario) in REGISTRY[options.reference].capabilities:
        return options
    other = default_reference(scenario, options.backends)
    return options if other is None else dataclasses.replace(options, reference=other)


def default_out(scenario) -> Path:
    """Where a report goes without ``--out``: ``out/report/<scenario name>`` (untracked)."""
    return Path("out") / "report" / scenario.meta.name


STILL_AIR_TAG = "still-air"


def report_files(names, still_air: str | None = None) -> list[str]:
    """The files a report of the backends ``names`` writes (besides the manifest), with the
    still-air run of the backend ``still_air`` (a scenario with wind)."""
    files = ["index.html", "metrics.json", "metrics.csv"]
    for name in names:
        files += [f"{name}.csv", f"{name}.json"]
    if still_air is not None:
        files += [f"{still_air}-{STILL_AIR_TAG}.csv", f"{still_air}-{STILL_AIR_TAG}.json"]
    return files


@dataclass(frozen=True)
class ReportOutcome:
    out: Path
    failures: tuple[str, ...]
    wall_time: float

    @property
    def passed(self) -> bool:
        return not self.failures


def build_report(options: ReportOptions) -> ReportOutcome:
    """Run, compare, draw and write the report; returns where it is and what failed.

    A backend's failure is part of the report, never an exception.  ScenarioError (a bad
    scenario or override, including one seen only at the deployment state, such as a stop
    altitude above it) and UsageError (an ``out`` that is neither empty nor an earlier
    report) are raised before anything runs.
    """
    t0 = time.perf_counter()
    scenario = load_scenario(options.scenario, options.overrides)
    options = with_reference(options, scenario)
    # the backends would each fail on a bad deployment state: one error instead
    (spatial_deployment_state if scenario.simulation.spatial else deployment_state)(scenario)
    out = Path(options.out) if options.out else default_out(scenario)
    names = list(options.backends)
    if options.reference not in names:
        names.insert(0, options.reference)
    ident = outdir.identity(scenario, options.scenario)
    still_air = options.reference if scenario.wind is not None else None
    files = report_files(names, still_air)
    outdir.check_out(out, ident, files, options.force)
    staging, created = outdir.make_staging(out)
    try:
        results, errata = run_all(
            options.scenario,
            options.overrides,
            names,
            convergence=options.convergence,
            errata=options.errata,
            jobs=options.jobs,
            progress=options.progress,
            timeout=options.timeout,
            still_air_for=still_air,
        )
        with writing(out):
            failures = _write(options, scenario, names, results, errata, staging, t0, out)
        earlier = outdir.check_out(out, ident, files, options.force)  # it may have changed
        with writing(out):
            extra = {"source": scenario.source, "overrides": list(options.overrides)}
            outdir.install(staging, out, earlier, ident, extra)
    except BaseException:
        outdir.discard_staging(staging, out, created)
        raise
    return ReportOutcome(out, tuple(failures), time.perf_counter() - t0)


@dataclass
class Computed:
    """Everything the report shows, computed once from the runs."""

    names: list[str]
    results: dict[str, BackendResult]
    errata: ErrataResult | None
    comparisons: dict
    tolerances: dict
    verdicts: dict
    events: dict
    spread: dict
    curves: list
    convergence: dict | None
    design: metrics.DesignPoint | None
    facts: list[overview.Fact]
    agreements: list[overview.Agreement]
    attitude_note: str | None
    reference_reasons: list[str]
    failures: list[str]
    sections: sections.Sections
    tolerance_table: str
    run_times: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)


def compute(options: ReportOptions, scenario, names, results, errata) -> Computed:
    """Comparisons, verdicts, events, the design point and the summary of the runs."""
    from ..backends import REGISTRY

    ref = options.reference
    channels = metrics.compared_channels(scenario)
    comparisons = metrics.reference_comparisons(results, ref, channels)
    declared, table = metrics.declared_tolerances(scenario)
    tolerances = metrics.effective_tolerances(declared, options.tolerances)
    verdicts = metrics.verdicts(results, comparisons, ref, tolerances)
    events, spread = metrics.events_table(results, scenario.design)
    curves = [metrics.score_curve(p, results) for p in options.curves]
    conv = metrics.convergence_table(results, ref) if options.convergence else None
    design = None
    if scenario.design is not None:
        design = metrics.design_point(P.pack(scenario), scenario.design, events)
    rows = overview.agreements(
        results, comparisons, ref, tolerances, scenario if scenario.simulation.spatial else None
    )
    records = errata.records if errata is not None else None
    extended = sections.sections(scenario, results, ref)
    facts = overview.key_facts(scenario, results, ref, design)
    starts = ("landing point", "stop point")
    at = next((i + 1 for i, f in enumerate(facts) if f.label.startswith(starts)), len(facts))
    drift = overview.wind_fact(extended.wind)
    # after the landing (stop) point: a spatial run's drift, coning and spin, the wind's drift
    facts[at:at] = spatial.spatial_facts(scenario, results, ref) + ([drift] if drift else [])
    return Computed(
        names=names,
        results=results,
        errata=errata,
        comparisons=comparisons,
        tolerances=tolerances,
        verdicts=verdicts,
        events=events,
        spread=spread,
        curves=curves,
        convergence=conv,
        design=design,
        facts=facts,
        agreements=rows,
        attitude_note=overview.attitude_note(
            results, ref, {n: REGISTRY[n].capabilities for n in results}
        ),
        reference_reasons=overview.reference_reasons(ref, results, rows, records)
        + spatial.reference_reasons(scenario, ref),
        failures=_failures(verdicts, curves, errata, results, ref),
        sections=extended,
        tolerance_table=table,
        run_times=metrics.run_times(results),
    )


def _write(options, scenario, names, results, errata, tmp: Path, t0: float, out: Path):
    """Compute, draw and write the report's files into ``tmp``; returns the failures."""
    c = compute(options, scenario, names, results, errata)
    c.figures = draw_all(
        results,
        options.reference,
        c.curves,
        scenario,
        c.convergence,
        sections=c.sections,
        softness=options.softness,
    )
    _write_trajectories(results, scenario, tmp)
    doc = _doc(options, scenario, c, time.perf_counter() - t0, out)
    atomic_write_text(
        tmp / "metrics.json", json.dumps(to_jsonable(doc), indent=2, ensure_ascii=False) + "\n"
    )
    metrics.metrics_rows(c.comparisons, options.reference, c.curves).to_csv(
        tmp / "metrics.csv", index=False, float_format="%.17g"
    )
    atomic_write_text(tmp / "index.html", html.render(_context(options, scenario, c, doc, out)))
    return c.failures


def _relative(path: Path, out: Path) -> str:
    """``path`` relative to the report directory ``out`` (so that it holds in any clone)."""
    try:
        return Path(os.path.relpath(path.resolve(), out.resolve())).as_posix()
    except ValueError:  # another drive
        return str(path.resolve())


def _doc(options, scenario, c: Computed, wall: float, out: Path) -> dict[str, Any]:
    """The content of metrics.json."""
    ref = options.reference
    return {
        "scenario": {
            "name": scenario.meta.name,
            "source": scenario.source,
            "file": _relative(Path(options.scenario), out),
            "digest": scenario.digest(),
            "overrides": list(options.overrides),
        },
        "generated": datetime.now().astimezone().isoformat(timespec="seconds"),
        "git_revision": html.git_revision(),
        "versions": html.versions(),
        "wall_time_total": wall,
        "reference_backend": ref,
        "reference_added": ref not in options.backends,
        "summary": {
            "facts": [dataclasses.asdict(f) for f in c.facts],
            "agreement": [dataclasses.asdict(a) for a in c.agreements],
            "attitude_note": c.attitude_note,
            "reference_reasons": c.reference_reasons,
        },
        "backends": _backend_docs(c.results, c.comparisons, c.verdicts, c.events, c.run_times, ref),
        "tolerances": c.tolerances,
        "tolerance_table": c.tolerance_table,
        "tolerance_overrides": [
            {"backend": b, "metric": m, "value": v} for (b, m), v in options.tolerances.items()
        ],
        "events_spread": c.spread,
        "design_point": None if c.design is None else c.design.as_dict(),
        "reference_curves": [_curve_doc(curve) for curve in c.curves],
        "convergence": None
        if c.convergence is None
        else {
            n: {
                "parameter": r.parameter,
                "order": r.order,
                "points": list(r.points),
                "error": r.error,
            }
            for n, r in c.convergence.items()
        },
        "errata": _errata_doc(c.errata),
        "sections": c.sections.as_dict(),
        # a spatial scenario's outputs of each run (report.spatial.OUTPUTS, the studies'
        # names and units; None where a run lacks the quantity); None in the plane
        "spatial_outputs": spatial.outputs(scenario, c.results),
        "softness": None if options.softness is None else dataclasses.asdict(options.softness),
        "check": {"passed": not c.failures, "failures": c.failures},
    }


def _failures(verdicts, curves, errata: ErrataResult | None, results, ref: str) -> list[str]:
    out = []
    if results[ref].not_applicable:
        out.append(
            f"reference backend {ref}: not applicable ({results[ref].error}); "
            "choose another with --reference"
        )
    elif not results[ref].ok:
        out.append(f"reference backend {ref}: failed to run")
    for v in verdicts.values():
        if v.status == "failed to run":
            out.append(f"{v.backend}: failed to run: {v.note}")
        for c in v.checks:
            if c.passed:
                continue
            if c.value is None:
                out.append(f"{v.backend}: {c.metric} not evaluated ({c.note})")
            else:
                out.append(f"{v.backend}: {c.metric} = {c.value:.4g} > tolerance {c.tolerance:g}")
    for c in curves:
        if c.failed:
            reason = c.error or next(iter(c.scores.values()))
            out.append(f"reference curve {c.path}: {reason}")
    if errata is not None and errata.error:
        out.append(f"errata check failed: {errata.error}")
    return out


def _write_trajectories(results: Mapping[str, BackendResult], scenario, outdir: Path) -> None:
    for name, res in results.items():
        if res.still_air is not None:
            res.still_air.to_csv(outdir / f"{name}-{STILL_AIR_TAG}.csv")
            res.still_air.to_json(outdir / f"{name}-{STILL_AIR_TAG}.json")
        if res.ok:
            res.trajectory.to_csv(outdir / f"{name}.csv")
            res.trajectory.to_json(outdir / f"{name}.json")
        else:
            record = {
                "backend": name,
                "status": res.status,
                "error": res.error,
                "traceback": res.traceback,
                "scenario": {"name": scenario.meta.name, "source": scenario.source},
            }
            atomic_write_text(outdir / f"{name}.json", json.dumps(record, indent=2) + "\n")


def _backend_docs(results, comparisons, verdicts, events, run_times, ref) -> dict[str, Any]:
    out = {}
    for name, res in results.items():
        cmp = comparisons.get(name)
        v = verdicts[name]
        meta = res.trajectory.meta if res.ok else {}
        out[name] = {
            "status": res.status,
            "error": res.error,
            "csv": f"{name}.csv" if res.ok else None,
            "metrics": metrics.comparison_dict(cmp) if name != ref else None,
            "comparison_error": cmp if isinstance(cmp, str) else None,
            "verdict": {
                "status": v.status,
                "note": v.note,
                "checks": [
                    {
                        "metric": c.metric,
                        "tolerance": c.tolerance,
                        "value": c.value,
                        "passed": c.passed,
                        "note": c.note,
                    }
                    for c in v.checks
                ],
            },
            "events": events.get(name),
            "invariants": meta.get("invariants"),
            "warnings": meta.get("warnings"),
            "settings": meta.get("settings"),
            "engine": meta.get("engine"),
            "run_time": run_times[name],
        }
    return out


def _curve_doc(c: metrics.CurveScore) -> dict[str, Any]:
    return {
        "file": c.path,
        "label": c.label,
        "error": c.error,
        "failed": c.failed,
        "channels": c.channels,
        "scores": {
            n: (metrics.comparison_dict(s) if isinstance(s, Comparison) else {"error": s})
            for n, s in c.scores.items()
        },
    }


def _errata_doc(errata: ErrataResult | None) -> dict[str, Any] | None:
    if errata is None:
        return None
    if errata.error:
        return {"status": "failed", "error": errata.error}
    from ..errata import errata_as_json

    return {"status": "ok", **errata_as_json(errata.records)}


#: channels shown in degrees in the metric tables (metrics.json stays in radians)
ANGLE_CHANNELS = frozenset(("phi_p", "phi_c", "phi_b", "theta_b", "theta_p", "alpha_b", "alpha_p"))


def _metric_row(channel: str, m) -> dict[str, Any]:
    row = {"channel": channel, "unit": UNITS.get(channel if channel != "position" else "x_b", "")}
    row.update(m.as_dict())
    if channel in ANGLE_CHANNELS:  # nrms and Theil's U are ratios: the same in degrees
        row.update(unit="deg", max_abs=math.degrees(m.max_abs), rms=math.degrees(m.rms))
    return row


def _context(options, scenario, c: Computed, doc, out: Path) -> dict[str, Any]:
    names, results = c.names, c.results
    cap_columns, cap_rows = html.capability_rows(names, results, scenario)
    styles = backend_styles(names)
    errata_rows, verified = [], 0
    if c.errata is not None and c.errata.records is not None:
        errata_rows = [r for r in c.errata.records if r.status == "disagrees"]
        verified = sum(r.status == "verified" for r in c.errata.records)
    metric_tables = []
    for name, cmp in c.comparisons.items():
        if name == options.reference:
            continue
        if isinstance(cmp, Comparison):
            rows = [_metric_row(ch, m) for ch, m in cmp.channels.items()]
            metric_tables.append(
                {"backend": name, "rows": rows, "error": None, "span": (cmp.t_start, cmp.t_end)}
            )
        else:
            metric_tables.append({"backend": name, "rows": [], "error": cmp, "span": None})
    return {
        "doc": doc,
        "scenario": scenario,
        "options": options,
        "names": names,
        "results": results,
        "styles": styles,
        "reference": options.reference,
        "reference_added": doc["reference_added"],
        "reference_reasons": c.reference_reasons,
        "facts": c.facts,
        "agreements": c.agreements,
        "agreement_chart": Markup(overview.agreement_chart(c.agreements, styles)),
        "tiers": overview.TIERS,
        "attitude_note": c.attitude_note,
        # the sections it cites, embedded: a link would break in a mailed page
        "model_doc": modeldoc.embedded(modeldoc.cited(scenario)),
        "design_loads": companions.pointer(
            scenario, options.companions, bool(_instant_peaks(results, scenario))
        ),
        "parameters": html.parameter_rows(scenario),
        "cap_columns": cap_columns,
        "cap_rows": cap_rows,
        "figures": c.figures,
        "metric_tables": metric_tables,
        "metric_names": METRICS,
        "events": c.events,
        "spread": c.spread,
        "event_fields": metrics.event_fields(
            scenario.design,
            scenario.simulation.stop_altitude,
            metrics.load_events_present(results),
        ),
        "design": scenario.design,
        "design_point": c.design,
        "calibrated": overview.calibrated_keys(scenario),
        "instant_peak": _instant_peaks(results, scenario),
        "invariants": metrics.invariants_table(results),
        "invariant_fields": metrics.INVARIANT_FIELDS,
        "errata": c.errata,
        "errata_rows": errata_rows,
        "errata_verified": verified,
        "verdicts": c.verdicts,
        "tolerances": c.tolerances,
        "tolerance_table": c.tolerance_table,
        "verdict_metrics": {
            k: v[:2]
            for k, v in metrics.VERDICT_METRICS.items()
            if any(k in row for row in c.tolerances.values())
        },
        "sections": c.sections,
        "softness": options.softness,
        "still_air_file": f"{options.reference}-{STILL_AIR_TAG}.csv",
        "overridden": set(options.tolerances),
        "convergence": c.convergence,
        "curves": c.curves,
        "run_times": c.run_times,
        "failures": doc["check"]["failures"],
    }


def _instant_peaks(results, scenario) -> list[str]:
    """The backends whose peak tension is the instant-inflation value at deployment."""
    return [
        n
        for n, r in results.items()
        if r.ok and peak_tension_kind(r.trajectory, scenario) == INSTANT_INFLATION
    ]
