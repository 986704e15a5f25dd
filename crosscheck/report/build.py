"""The whole report, written into one directory without losing anything else there.

The output directory is checked before anything runs (:mod:`.outdir`): it must be absent,
empty or an earlier report of the same scenario (``force`` for another), and writable.  The
report is written into a staging directory inside it, then moved in file by file: a reader
sees the old ``index.html`` or the new one, never a half-written one, and only the files of
the earlier report's manifest are replaced or removed.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from ..compare import METRICS, Comparison
from ..outputs import writing
from ..physics import params as P
from ..physics.deployment import deployment_state
from ..scenario import load_scenario
from ..tolerances import AGREEMENT
from ..trajectory import UNITS, atomic_write_text, to_jsonable
from . import html, metrics, outdir
from .figures import backend_styles, draw_all
from .runner import BackendResult, ErrataResult, run_all


@dataclass(frozen=True)
class ReportOptions:
    """What ``crosscheck report`` was asked for.

    ``tolerances`` overrides :data:`crosscheck.tolerances.AGREEMENT` entries:
    ``(backend, metric) -> tolerance``.
    """

    scenario: str
    backends: tuple[str, ...]
    overrides: tuple[str, ...] = ()
    reference: str = "lagrange"
    curves: tuple[str, ...] = ()
    convergence: bool = False
    out: str | None = None
    tolerances: Mapping[tuple[str, str], float] = field(default_factory=dict)
    jobs: int = 2
    errata: bool = True
    progress: bool | None = None
    timeout: float | None = None  # s for all the runs together; None: no limit
    force: bool = False  # replace a report of another scenario


def default_out(scenario) -> Path:
    """Where a report goes without ``--out``: ``out/report/<scenario name>`` (untracked)."""
    return Path("out") / "report" / scenario.meta.name


def report_files(names) -> list[str]:
    """The files a report of the backends ``names`` writes (besides the manifest)."""
    files = ["index.html", "metrics.json", "metrics.csv"]
    for name in names:
        files += [f"{name}.csv", f"{name}.json"]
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
    deployment_state(scenario)  # the backends would each fail on it: one error instead
    out = Path(options.out) if options.out else default_out(scenario)
    names = list(options.backends)
    if options.reference not in names:
        names.insert(0, options.reference)
    ident = outdir.identity(scenario, options.scenario)
    files = report_files(names)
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
        )
        with writing(out):
            failures = _write(options, scenario, names, results, errata, staging, t0)
        earlier = outdir.check_out(out, ident, files, options.force)  # it may have changed
        with writing(out):
            extra = {"source": scenario.source, "overrides": list(options.overrides)}
            outdir.install(staging, out, earlier, ident, extra)
    except BaseException:
        outdir.discard_staging(staging, out, created)
        raise
    return ReportOutcome(out, tuple(failures), time.perf_counter() - t0)


def _write(options, scenario, names, results, errata, tmp: Path, t0: float) -> list[str]:
    """Compare, draw and write the report's files into ``tmp``; returns the failures."""
    ref = options.reference
    comparisons = metrics.reference_comparisons(results, ref)
    tolerances = metrics.effective_tolerances(AGREEMENT, options.tolerances)
    verdicts = metrics.verdicts(results, comparisons, ref, tolerances)
    events, spread = metrics.events_table(results)
    curves = [metrics.score_curve(p, results) for p in options.curves]
    conv = metrics.convergence_table(results, ref) if options.convergence else None
    failures = _failures(verdicts, curves, errata, results, ref)
    design = metrics.design_point(P.pack(scenario), events)

    figures = draw_all(results, ref, curves, tmp, scenario, conv)
    _write_trajectories(results, scenario, tmp)
    run_times = metrics.run_times(results)
    wall = time.perf_counter() - t0
    doc = {
        "scenario": {
            "name": scenario.meta.name,
            "source": scenario.source,
            "digest": scenario.digest(),
            "overrides": list(options.overrides),
        },
        "generated": datetime.now().astimezone().isoformat(timespec="seconds"),
        "git_revision": html.git_revision(),
        "versions": html.versions(),
        "wall_time_total": wall,
        "reference_backend": ref,
        "backends": _backend_docs(results, comparisons, verdicts, events, run_times, ref),
        "tolerances": tolerances,
        "tolerance_overrides": [
            {"backend": b, "metric": m, "value": v} for (b, m), v in options.tolerances.items()
        ],
        "events_spread": spread,
        "design_point": design.as_dict(),
        "reference_curves": [_curve_doc(c) for c in curves],
        "convergence": None
        if conv is None
        else {
            n: {
                "parameter": r.parameter,
                "order": r.order,
                "points": list(r.points),
                "error": r.error,
            }
            for n, r in conv.items()
        },
        "errata": _errata_doc(errata),
        "check": {"passed": not failures, "failures": failures},
    }
    atomic_write_text(
        tmp / "metrics.json", json.dumps(to_jsonable(doc), indent=2, ensure_ascii=False) + "\n"
    )
    metrics.metrics_rows(comparisons, ref, curves).to_csv(
        tmp / "metrics.csv", index=False, float_format="%.17g"
    )
    context = _context(
        options,
        scenario,
        results,
        comparisons,
        verdicts,
        events,
        spread,
        curves,
        conv,
        errata,
        figures,
        tolerances,
        run_times,
        doc,
        names,
        design,
    )
    atomic_write_text(tmp / "index.html", html.render(context))
    return failures


def _failures(verdicts, curves, errata: ErrataResult | None, results, ref: str) -> list[str]:
    out = []
    if not results[ref].ok:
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
        if res.ok:
            res.trajectory.to_csv(outdir / f"{name}.csv")
            res.trajectory.to_json(outdir / f"{name}.json")
        else:
            record = {
                "backend": name,
                "status": "failed",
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


def _context(
    options,
    scenario,
    results,
    comparisons,
    verdicts,
    events,
    spread,
    curves,
    conv,
    errata,
    figures,
    tolerances,
    run_times,
    doc,
    names,
    design,
) -> dict[str, Any]:
    cap_columns, cap_rows = html.capability_rows(names, results, scenario)
    styles = backend_styles(names)
    errata_rows, verified = [], 0
    if errata is not None and errata.records is not None:
        errata_rows = [r for r in errata.records if r.status == "disagrees"]
        verified = sum(r.status == "verified" for r in errata.records)
    metric_tables = []
    for name, cmp in comparisons.items():
        if name == options.reference:
            continue
        if isinstance(cmp, Comparison):
            rows = [
                {
                    "channel": c,
                    "unit": UNITS.get(c if c != "position" else "x_b", ""),
                    **m.as_dict(),
                }
                for c, m in cmp.channels.items()
            ]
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
        "parameters": html.parameter_rows(scenario),
        "cap_columns": cap_columns,
        "cap_rows": cap_rows,
        "figures": figures,
        "metric_tables": metric_tables,
        "metric_names": METRICS,
        "events": events,
        "spread": spread,
        "event_fields": metrics.EVENT_FIELDS,
        "design_speed": P.DESIGN_POINT_SPEED,
        "design_altitude": P.DESIGN_POINT_ALTITUDE,
        "design_point": design,
        "invariants": metrics.invariants_table(results),
        "invariant_fields": metrics.INVARIANT_FIELDS,
        "errata": errata,
        "errata_rows": errata_rows,
        "errata_verified": verified,
        "verdicts": verdicts,
        "tolerances": tolerances,
        "verdict_metrics": {k: v[:2] for k, v in metrics.VERDICT_METRICS.items()},
        "overridden": set(options.tolerances),
        "convergence": conv,
        "curves": curves,
        "run_times": run_times,
        "failures": doc["check"]["failures"],
    }
