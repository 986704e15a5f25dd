"""``crosscheck report``: the content of the report, not only that the files exist.

One real report (module fixture, ≈ 30 s on two idle cores) on the paper's case stopped at
1300 m with the fast backends; pymunk is made to fail (a riser-drift bound of 1e-15 m that
its fixed-step solution breaks in the first steps), point-mass gets an impossible
tolerance, and two external curves are given, one without time overlap.
The other tests rebuild reports from that run's trajectory files with the backend runs
stubbed out, so they take a second each.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from crosscheck.cli import main
from crosscheck.compare import DEFAULT_CHANNELS
from crosscheck.report import build, html
from crosscheck.report.runner import BackendResult
from crosscheck.trajectory import Trajectory

from .conftest import PAPER

SHORT = ["--set", "simulation.stop_altitude=1300"]
VOID = {
    "area",
    "base",
    "br",
    "col",
    "embed",
    "hr",
    "img",
    "input",
    "link",
    "meta",
    "source",
    "track",
    "wbr",
}


class _Page(HTMLParser):
    """Collects references and checks that every non-void element is closed in order."""

    def __init__(self):
        super().__init__()
        self.stack, self.images, self.links, self.errors = [], [], [], []
        self.text = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src"))
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag in ("link", "script", "iframe"):
            self.errors.append(f"external resource element <{tag}>")
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def _text(path: Path) -> str:
    """The page's text, whitespace collapsed."""
    return " ".join("".join(_parse(path).text).split())


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


@pytest.fixture(scope="module")
def curves(tmp_path_factory):
    d = tmp_path_factory.mktemp("curves")
    t = np.linspace(61.0, 62.0, 11)
    pd.DataFrame({"t": t, "v_b": 300.0 - 100.0 * (t - 61.0)}).to_csv(
        d / "digitised.csv", index=False
    )
    pd.DataFrame({"t": np.linspace(0.0, 10.0, 11), "v_b": np.full(11, 85.0)}).to_csv(
        d / "elsewhere.csv", index=False
    )
    return d / "digitised.csv", d / "elsewhere.csv"


@pytest.fixture(scope="module")
def report(tmp_path_factory, curves):
    out = tmp_path_factory.mktemp("report") / "zhu"
    code = main(
        [
            "report",
            str(PAPER),
            *SHORT,
            "--set",
            "solver.pymunk.max_drift=1e-15",
            "--backends",
            "lagrange,newton,point-mass,pymunk",
            "--out",
            str(out),
            "--tolerance",
            "point-mass.position_m=1e-9",
            "--check",
            "--no-progress",
            "--reference-curve",
            str(curves[0]),
            "--reference-curve",
            str(curves[1]),
        ]
    )
    return out, code, json.loads((out / "metrics.json").read_text())


# ----------------------------------------------------------------------------- recomputation
def _metrics(a: np.ndarray, r: np.ndarray) -> dict[str, float]:
    d = a - r
    rms = np.sqrt(np.mean(d**2))
    span = np.ptp(r) if np.ptp(r) > 0 else np.max(np.abs(r))
    return {
        "max_abs": np.max(np.abs(d)),
        "rms": rms,
        "nrms": rms / span,
        "theil": rms / (np.sqrt(np.mean(a**2)) + np.sqrt(np.mean(r**2))),
    }


def _recompute(other: pd.DataFrame, ref: pd.DataFrame, channels) -> dict[str, dict]:
    """Metrics of ``other`` against ``ref`` on ref's times inside the overlap."""
    lo, hi = max(other.t.iloc[0], ref.t.iloc[0]), min(other.t.iloc[-1], ref.t.iloc[-1])
    r = ref[(ref.t >= lo) & (ref.t <= hi)]
    at = {c: np.interp(r.t, other.t, other[c]) for c in other.columns if c != "event"}
    out = {}
    for c in channels:
        if c == "position":
            dx, dy = at["x_b"] - r.x_b.to_numpy(), at["y_b"] - r.y_b.to_numpy()
            dist = np.hypot(dx, dy)
            rms = np.sqrt(np.mean(dist**2))
            xr, yr = r.x_b.to_numpy(), r.y_b.to_numpy()
            out[c] = {
                "max_abs": dist.max(),
                "rms": rms,
                "nrms": rms / np.hypot(np.ptp(xr), np.ptp(yr)),
                "theil": rms
                / (
                    np.sqrt(np.mean(xr**2 + yr**2))
                    + np.sqrt(np.mean((xr + dx) ** 2 + (yr + dy) ** 2))
                ),
            }
        else:
            out[c] = _metrics(at[c], r[c].to_numpy())
    return out


@pytest.mark.parametrize("name", ["newton", "point-mass"])
def test_metrics_json_equals_a_recomputation_from_the_trajectory_csvs(report, name):
    out, _, doc = report
    ref = pd.read_csv(out / "lagrange.csv")
    other = pd.read_csv(out / f"{name}.csv")
    got = doc["backends"][name]["metrics"]
    # every default channel that both have is compared, and nothing else
    both = [
        c
        for c in DEFAULT_CHANNELS
        if c == "position" or (other[c].notna().any() and ref[c].notna().any())
    ]
    assert sorted(got) == sorted(both)
    expected = _recompute(other.iloc[:-1], ref.iloc[:-1], both)  # stop rows excluded
    for channel, metrics in expected.items():
        for metric, value in metrics.items():
            assert got[channel][metric] == pytest.approx(value, rel=1e-9, abs=1e-15), (
                channel,
                metric,
            )
    # metrics.csv holds the same numbers
    table = pd.read_csv(out / "metrics.csv")
    rows = table[(table.kind == "backend") & (table.backend == name)].set_index("channel")
    for channel in both:
        assert rows.loc[channel, "max_abs"] == pytest.approx(
            got[channel]["max_abs"], rel=1e-12, abs=1e-300
        )


def test_the_comparisons_are_not_vacuous(report):
    _, _, doc = report
    newton, pm = doc["backends"]["newton"]["metrics"], doc["backends"]["point-mass"]["metrics"]
    # newton has attitude and tension and agrees to ~1e-8; point-mass has neither and
    # differs from the 5-DOF model by centimetres
    assert {"tension", "phi_p", "phi_c", "phi_b", "alpha_b"} <= set(newton)
    assert 0 < newton["position"]["max_abs"] < 1e-4 and 0 < newton["tension"]["max_abs"] < 1.0
    assert "tension" not in pm and "phi_b" not in pm
    assert 1e-3 < pm["position"]["max_abs"] < 2.0


def test_the_page_is_one_self_contained_file_with_its_figures_embedded(report):
    """index.html references no image file: every figure is a data: URI (PNG), the summary
    chart inline SVG; the links go to the CSV/JSON files beside it, which exist."""
    import base64

    out, _, _ = report
    page = _parse(out / "index.html")
    assert not page.errors and not page.stack
    assert len(page.images) >= 10
    for src in page.images:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64", head[:40]
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    text = (out / "index.html").read_text()
    assert "<svg" in text  # the agreement chart
    assert not list(out.glob("*.png")) and not list(out.glob("*.svg"))
    for ref in [h for h in page.links if not h.startswith("#")]:
        assert "://" not in ref and not ref.startswith("//"), ref
        if ref.endswith(".md"):  # the model documentation in the sources
            assert (out / ref).resolve() == (PAPER.parents[1] / "docs" / "model.md").resolve()
            continue
        assert not ref.lower().endswith((".png", ".svg", ".jpg", ".gif")), ref
        assert (out / ref).is_file(), ref
    for name in ("lagrange", "newton", "point-mass"):
        assert f"{name}.csv" in page.links
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "staging left behind"
    assert not list(out.parent.glob(".zhu.*")), "temporary directory left behind"


def test_a_failed_backend_is_shown_with_its_error_and_the_others_are_reported(report):
    out, code, doc = report
    failed = doc["backends"]["pymunk"]
    assert failed["status"] == "failed" and "max_drift" in failed["error"]
    assert failed["verdict"]["status"] == "failed to run"
    assert not (out / "pymunk.csv").exists()
    assert json.loads((out / "pymunk.json").read_text())["status"] == "failed"
    for name in ("lagrange", "newton", "point-mass"):
        assert doc["backends"][name]["status"] == "ok"
        assert (out / f"{name}.csv").is_file()
        assert doc["backends"][name]["run_time"]["ratio"] >= 1.0
    text = _text(out / "index.html")
    assert "pymunk failed:" in text and failed["error"][:40] in text


def test_check_fails_on_the_broken_tolerance_and_the_failed_backend(report):
    _, code, doc = report
    assert code == 1 and doc["check"]["passed"] is False
    checks = {c["metric"]: c for c in doc["backends"]["point-mass"]["verdict"]["checks"]}
    assert checks["position_m"]["tolerance"] == 1e-9 and not checks["position_m"]["passed"]
    assert (
        checks["position_m"]["value"]
        == doc["backends"]["point-mass"]["metrics"]["position"]["max_abs"]
    )
    assert doc["backends"]["lagrange"]["verdict"]["status"] == "reference"  # not scored
    failures = " ".join(doc["check"]["failures"])
    assert "point-mass: position_m" in failures and "pymunk: failed to run" in failures


def test_reference_curves_are_scored_and_one_without_overlap_is_an_error(report, curves):
    out, _, doc = report
    good, far = doc["reference_curves"]
    assert not good["failed"] and far["failed"]
    assert all("overlap" in s["error"] for s in far["scores"].values())
    ref = pd.read_csv(out / "lagrange.csv")
    curve = pd.read_csv(curves[0])
    expected = _metrics(np.interp(curve.t, ref.t, ref.v_b), curve.v_b.to_numpy())
    for name, value in expected.items():
        assert good["scores"]["lagrange"]["v_b"][name] == pytest.approx(value, rel=1e-9)
    assert "overlap" in _text(out / "index.html")


def test_header_errata_and_tables(report):
    out, _, doc = report
    text = _text(out / "index.html")
    assert doc["git_revision"] in text and doc["versions"]["numpy"] in text
    assert doc["errata"]["status"] == "ok" and len(doc["errata"]["disagreements"]) > 0
    assert f"{len(doc['errata']['disagreements'])} of {doc['errata']['checked']}" in text
    # the parameter table carries the scenario's provenance marks
    assert "paper" in text and "assumed" in text and "calibrated" in text
    # the tolerance table is AGREEMENT's, with the override marked
    assert doc["tolerances"]["point-mass"]["position_m"] == 1e-9
    assert doc["tolerances"]["lagrange"] == {"position_m": 1e-4, "tension_rel_peak": 1e-4}
    assert "override" in text


# ----------------------------------------------------------------------------- stubbed runs
@pytest.fixture()
def stubbed(report, monkeypatch):
    """build_report with the backend runs replaced by the report's trajectory files."""
    out, _, _ = report
    results = {
        n: BackendResult(n, "ok", Trajectory.from_csv(out / f"{n}.csv"), elapsed=1.0)
        for n in ("lagrange", "point-mass")
    }
    monkeypatch.setattr(
        build, "run_all", lambda path, sets, names, **k: ({n: results[n] for n in names}, None)
    )
    monkeypatch.setattr(build, "draw_all", lambda *a, **k: [])
    return ["report", str(PAPER), *SHORT, "--backends", "lagrange,point-mass", "--no-errata"]


def test_check_exit_status_follows_the_declared_tolerances(stubbed, tmp_path):
    assert main([*stubbed, "--out", str(tmp_path / "a"), "--check"]) == 0
    broken = [*stubbed, "--out", str(tmp_path / "b"), "--tolerance", "point-mass.position_m=1e-6"]
    assert main([*broken, "--check"]) == 1
    assert main(broken) == 0  # without --check the report is written, status 0
    doc = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert doc["check"]["failures"] == [
        f"point-mass: position_m = "
        f"{doc['backends']['point-mass']['metrics']['position']['max_abs']:.4g}"
        f" > tolerance 1e-06"
    ]


def test_the_report_is_replaced_atomically(stubbed, tmp_path, monkeypatch):
    out = tmp_path / "r"
    assert main([*stubbed, "--out", str(out)]) == 0
    before = (out / "index.html").read_text()

    def broken(context):
        raise RuntimeError("disk full")

    monkeypatch.setattr(html, "render", broken)
    monkeypatch.setenv("CROSSCHECK_LOG_DIR", str(tmp_path / "logs"))
    monkeypatch.delenv("CROSSCHECK_DEBUG", raising=False)
    files = sorted(p.name for p in out.iterdir())
    assert main([*stubbed, "--out", str(out)]) == 1  # an unexpected error: one line, logged
    assert (out / "index.html").read_text() == before
    assert sorted(p.name for p in out.iterdir()) == files  # no staging directory left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs", "r"]


def test_an_out_directory_that_is_not_a_report_is_refused_before_anything_runs(
    stubbed, tmp_path, monkeypatch, capsys
):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "important.txt").write_text("keep\n")
    (tmp_path / "f").write_text("keep\n")
    (tmp_path / "fake").mkdir()  # a metrics.json and index.html that are not ours
    (tmp_path / "fake" / "metrics.json").write_text("{}")
    (tmp_path / "fake" / "index.html").write_text("<html></html>")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    good_run_all = build.run_all

    def no_run(*a, **k):
        raise AssertionError("ran although --out is refused")

    monkeypatch.setattr(build, "run_all", no_run)
    for target in ("d", "f", "fake"):
        assert main([*stubbed, "--out", str(tmp_path / target)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: --out ")
        assert str(tmp_path / target) in err and "refusing" in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert (tmp_path / "d" / "important.txt").read_text() == "keep\n"

    # an empty directory and an earlier report are (re)placed
    monkeypatch.setattr(build, "run_all", good_run_all)
    (tmp_path / "e").mkdir()
    assert main([*stubbed, "--out", str(tmp_path / "e")]) == 0
    assert main([*stubbed, "--out", str(tmp_path / "e")]) == 0
    assert (tmp_path / "e" / "index.html").is_file()

    # a file put into the report directory while the backends ran is kept
    def run_and_write(*a, **k):
        (tmp_path / "e" / "notes.txt").write_text("keep\n")
        return good_run_all(*a, **k)

    monkeypatch.setattr(build, "run_all", run_and_write)
    assert main([*stubbed, "--out", str(tmp_path / "e")]) == 0
    assert (tmp_path / "e" / "notes.txt").read_text() == "keep\n"

    # a directory that stops being a report while the backends ran is not replaced
    def run_and_break(*a, **k):
        (tmp_path / "e" / "manifest.json").unlink()
        (tmp_path / "e" / "metrics.json").unlink()
        return good_run_all(*a, **k)

    monkeypatch.setattr(build, "run_all", run_and_break)
    assert main([*stubbed, "--out", str(tmp_path / "e")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert (tmp_path / "e" / "notes.txt").read_text() == "keep\n"
    assert not [p for p in (tmp_path / "e").iterdir() if p.name.startswith(".")]
    assert not list(tmp_path.glob(".e.*")), "temporary directory left behind"


def test_a_stop_altitude_above_the_deployment_is_a_usage_error(tmp_path, monkeypatch, capsys):
    def no_run(*a, **k):
        raise AssertionError("ran although the scenario is wrong")

    monkeypatch.setattr(build, "run_all", no_run)
    code = main(
        [
            "report",
            str(PAPER),
            "--set",
            "simulation.stop_altitude=5000",
            "--backends",
            "lagrange,point-mass",
            "--no-errata",
            "--no-progress",
            "--out",
            str(tmp_path / "x"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "simulation.stop_altitude" in err and "deployment altitude" in err
    assert list(tmp_path.iterdir()) == []


def _isa_density(h: float) -> float:
    """ISA 1976 troposphere, written out independently of crosscheck.physics.atmosphere."""
    t = 288.15 - 0.0065 * h
    pressure = 101325.0 * (t / 288.15) ** (9.80665 / (287.05287 * 0.0065))
    return pressure / (287.05287 * t)


def test_the_design_point_is_set_against_the_terminal_speed_at_1000_m(report):
    out, _, doc = report
    s = tomllib.loads(PAPER.read_text())
    pr, ch = s["parachute"], s["projectile"]
    rho = _isa_density(1000.0)
    assert rho == pytest.approx(1.1117, abs=1e-4)  # the ISA table
    weight = (pr["mass"] + ch["mass"]) * s["environment"]["g"]
    parachute = pr["tangential_coefficient"] * pr["reference_area"]
    both = math.sqrt(
        weight / (0.5 * rho * (parachute + ch["drag_coefficient"] * ch["reference_area"]))
    )
    alone = math.sqrt(weight / (0.5 * rho * parachute))
    dp = doc["design_point"]
    assert dp["terminal_speed"] == pytest.approx(both, rel=1e-12)
    assert dp["terminal_speed_parachute_only"] == pytest.approx(alone, rel=1e-12)
    assert 60.0 < dp["terminal_speed"] < 62.0  # the model's §8: about 61 m/s
    assert 68.0 < dp["terminal_speed_parachute_only"] < 70.0  # about 69 m/s
    assert dp["speed"] == 85.0 and dp["altitude"] == 1000.0
    assert dp["conclusion"].startswith("85 m/s exceeds the terminal speed")
    assert "still decelerating" in dp["conclusion"]
    # stopped at 1300 m: no backend reaches the design altitude
    assert dp["backend_speeds"] == {n: None for n in ("lagrange", "newton", "point-mass")}
    text = _text(out / "index.html")
    assert dp["conclusion"] in text
    assert f"{both:.4g}" in text and f"{alone:.4g}" in text
    assert "not reached (stopped at 1300 m)" in text


def test_the_conclusion_follows_the_numbers():
    from crosscheck.report.metrics import DesignPoint

    reached = DesignPoint(1000.0, 85.0, 1.11, 61.0, 69.8, {"a": 85.02, "b": 84.99, "c": None})
    assert "met only while still decelerating" in reached.conclusion
    assert "cross 1000 m at 84.99–85.02 m/s, above the terminal speed" in reached.conclusion
    assert "unless the projectile's drag" in DesignPoint(1000.0, 65.0, 1.11, 61.0, 69.8).conclusion
    slow = DesignPoint(1000.0, 55.0, 1.11, 61.0, 69.8, {"a": 55.0})
    assert "does not exceed" in slow.conclusion and "not above" in slow.conclusion


def test_a_failed_reference_or_no_backend_at_all_still_gives_a_report(
    report, tmp_path, monkeypatch
):
    out, _, _ = report
    pm = BackendResult("point-mass", "ok", Trajectory.from_csv(out / "point-mass.csv"))
    cases = {
        "ref": {"lagrange": BackendResult("lagrange", "failed", error="boom"), "point-mass": pm},
        "none": {
            "lagrange": BackendResult("lagrange", "failed", error="boom"),
            "point-mass": BackendResult("point-mass", "failed", error="bang"),
        },
    }
    for label, results in cases.items():
        monkeypatch.setattr(build, "run_all", lambda *a, r=results, **k: (r, None))
        target = tmp_path / label
        code = main(
            [
                "report",
                str(PAPER),
                *SHORT,
                "--backends",
                "lagrange,point-mass",
                "--no-errata",
                "--out",
                str(target),
                "--check",
            ]
        )
        assert code == 1
        doc = json.loads((target / "metrics.json").read_text())
        assert "reference backend lagrange: failed to run" in doc["check"]["failures"]
        page = _parse(target / "index.html")
        assert not page.errors
        assert all(src.startswith("data:image/png;base64,") for src in page.images)
    # with the reference gone the point-mass run is still drawn, but cannot be judged
    doc = json.loads((tmp_path / "ref" / "metrics.json").read_text())
    assert doc["backends"]["point-mass"]["verdict"]["status"] == "fail"
    assert 'id="fig4_speed"' in (tmp_path / "ref" / "index.html").read_text()
    assert 'id="fig4_speed"' not in (tmp_path / "none" / "index.html").read_text()


def test_a_run_past_the_timeout_is_failed_and_stopped(tmp_path, monkeypatch):
    """A task that waits by design (never a slow backend, so that nothing depends on the
    machine's load) is recorded as timed out, the report is written, and no worker process
    is left behind."""
    import multiprocessing

    from crosscheck.report import runner

    from .report_tasks import WAITING, waiting_or_canned

    monkeypatch.setattr(runner, "_run_backend", waiting_or_canned)
    out = tmp_path / "to"
    code = main(
        [
            "report",
            str(PAPER),
            "--backends",
            f"point-mass,{WAITING}",
            "--reference",
            "point-mass",
            "--no-errata",
            "--no-progress",
            "--timeout",
            "1",
            "--out",
            str(out),
            "--check",
        ]
    )
    assert code == 1
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["backends"][WAITING]["status"] == "failed"
    assert "did not finish within 1 s" in doc["backends"][WAITING]["error"]
    # the canned task returns at once, unless the machine is too loaded to start its
    # worker within the limit: either way it is recorded, never lost
    pm = doc["backends"]["point-mass"]
    assert pm["status"] == "ok" or "did not finish within 1 s" in pm["error"]
    assert not multiprocessing.active_children()


@pytest.mark.parametrize(
    "bad",
    [
        ["--tolerance", "newton.speed=1"],
        ["--tolerance", "nosuch.position_m=1"],
        ["--tolerance", "newton.position_m=x"],
        ["--backends", "lagrange,nosuch"],
        ["--reference-backend", "nosuch"],
        ["--timeout", "0"],
    ],
)
def test_usage_mistakes_exit_2_before_anything_runs(bad, tmp_path, capsys):
    assert main(["report", str(PAPER), "--out", str(tmp_path / "x"), *bad]) == 2
    assert "error:" in capsys.readouterr().err and not (tmp_path / "x").exists()


# ----------------------------------------------------------------------------- convergence
def test_sweep_levels_come_from_the_settings_fields():
    from crosscheck.backends import get_backend
    from crosscheck.report.convergence import RTOL_LEVELS, sweep_levels
    from crosscheck.scenario import load_scenario

    scenario = load_scenario(PAPER)
    lag = sweep_levels(get_backend("lagrange"), scenario)
    assert [p.value for p in lag] == list(RTOL_LEVELS)
    assert all(p.settings["atol"] == pytest.approx(p.settings["rtol"]) for p in lag)
    steps = [p.value for p in sweep_levels(get_backend("pymunk"), scenario)]
    out = scenario.simulation.output_step
    assert steps == sorted(steps, reverse=True) and len(steps) == 4
    for h in steps:  # every level ends a step on each output sample
        assert out / h == pytest.approx(round(out / h), abs=1e-9)


def test_observed_order_ignores_an_error_that_does_not_depend_on_the_step():
    from crosscheck.report.convergence import ConvergencePoint, observed_order

    t = np.linspace(61.0, 62.0, 50)
    points = []
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        # a second-order error plus a fixed 0.3 m modelling difference
        frame = pd.DataFrame({"t": t, "x_b": t + 0.3 + 40.0 * h**2, "y_b": 0.0 * t})
        points.append(ConvergencePoint("step", h, {"step": h}).done(1.0, frame))
    assert observed_order(points) == pytest.approx(2.0, abs=1e-6)
    # a failed level: one ratio of 4 among those left, biased by (1 − 4⁻²)/(1 − 2⁻²) only
    assert observed_order([points[0], points[1].failed("diverged"), *points[2:]]) == pytest.approx(
        2.0, abs=0.2
    )
    assert observed_order([points[0], points[1], points[2].failed("diverged")]) is None


# ----------------------------------------------------------------------------- the directory
COMMITTED = PAPER.parents[1] / "reports" / "zhu_liu_2009"


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_a_copied_scenario_is_refused_and_the_committed_report_is_untouched(
    stubbed, tmp_path, monkeypatch, capsys
):
    """A copy of the paper's scenario keeps name = "zhu_liu_2009": it must not replace the
    committed report (a legacy report, without a manifest), nor a copy of it."""
    import shutil

    copy = tmp_path / "my_case.toml"
    copy.write_text(PAPER.read_text().replace("reference_area = 0.062", "reference_area = 0.07"))

    def nothing(*a, **k):
        raise AssertionError("went on although --out holds another scenario")

    monkeypatch.setattr(build, "run_all", nothing)
    monkeypatch.setattr(build.outdir, "make_staging", nothing)
    committed = _tree(COMMITTED)
    for target in (COMMITTED, tmp_path / "committed"):
        if target != COMMITTED:
            shutil.copytree(COMMITTED, target)
        before = _tree(target)
        for scenario in (copy, PAPER):  # another file; the same file with other --set values
            code = main(["report", str(scenario), *SHORT, "--no-errata", "--out", str(target)])
            err = capsys.readouterr().err
            assert code == 2 and err.count("\n") == 1, err
            assert "holds the report of" in err and "zhu_liu_2009.toml" in err
            assert "--force" in err
        assert _tree(target) == before
    assert _tree(COMMITTED) == committed


def test_force_replaces_a_report_of_another_scenario_and_keeps_a_users_files(
    stubbed, tmp_path, capsys
):
    import shutil

    target = tmp_path / "committed"
    shutil.copytree(COMMITTED, target)
    # made the report of an earlier version: no manifest, its figures PNG files beside it
    (target / "manifest.json").unlink(missing_ok=True)
    page = (target / "index.html").read_text()
    (target / "index.html").write_text(page.replace("</body>", '<img src="fig4.png"></body>'))
    (target / "fig4.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (target / "thesis.tex").write_text("\\chapter{mine}\n")
    assert main([*stubbed, "--out", str(target)]) == 2  # another digest (--set)
    assert main([*stubbed, "--out", str(target), "--force"]) == 0
    assert (target / "thesis.tex").read_text() == "\\chapter{mine}\n"
    # the earlier report's files are gone, as far as the new one does not rewrite them
    assert not list(target.glob("*.png")) and not (target / "exudyn.csv").exists()
    manifest = json.loads((target / "manifest.json").read_text())
    assert "thesis.tex" not in manifest["files"]
    assert set(manifest["files"]) == {p.name for p in target.iterdir()} - {"thesis.tex"}
    # the manifest records the scenario file relative to the report and its digest
    assert (target / manifest["scenario"]["file"]).resolve() == PAPER.resolve()
    assert (
        manifest["scenario"]["digest"]
        == json.loads((target / "metrics.json").read_text())["scenario"]["digest"]
    )
    # rebuilt from the same scenario: no --force needed, the user's file still kept
    assert main([*stubbed, "--out", str(target)]) == 0
    assert (target / "thesis.tex").read_text() == "\\chapter{mine}\n"


def test_a_name_the_report_would_write_that_the_earlier_report_did_not_is_refused(
    stubbed, tmp_path, capsys
):
    out = tmp_path / "r"
    assert main([*stubbed, "--out", str(out), "--backends", "lagrange"]) == 0
    (out / "point-mass.csv").write_text("my own point-mass run\n")
    capsys.readouterr()
    assert main([*stubbed, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "point-mass.csv, which the earlier report did not" in err
    assert (out / "point-mass.csv").read_text() == "my own point-mass run\n"
    (out / "point-mass.csv").unlink()
    (out / "lagrange.json").unlink()
    (out / "lagrange.json").mkdir()
    assert main([*stubbed, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lagrange.json is a directory" in err
    assert (out / "lagrange.json").is_dir()


def test_the_default_output_is_untracked(stubbed, tmp_path, monkeypatch):
    import shutil
    import subprocess

    monkeypatch.chdir(tmp_path)
    assert main(stubbed) == 0
    assert (tmp_path / "out" / "report" / "zhu_liu_2009" / "index.html").is_file()
    root = PAPER.parents[1]
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    ignored = subprocess.run(
        ["git", "-C", str(root), "check-ignore", "-q", "out/report/zhu_liu_2009/index.html"]
    )
    assert ignored.returncode == 0, "out/ must be ignored by git"


@pytest.mark.parametrize("target", [".", "..", ""])
def test_out_dot_is_refused_before_anything_runs(target, stubbed, tmp_path, monkeypatch, capsys):
    here = tmp_path / "a" / "b"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)

    def nothing(*a, **k):
        raise AssertionError("ran although --out is the current directory")

    monkeypatch.setattr(build, "run_all", nothing)
    assert main([*stubbed, "--out", target]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "current directory" in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b"]


def test_staging_left_by_a_killed_report_is_removed(stubbed, tmp_path, monkeypatch):
    out = tmp_path / "zhu"
    assert main([*stubbed, "--out", str(out)]) == 0
    dead = out / ".crosscheck-staging-999999999-abc123"  # no such process
    dead.mkdir()
    (dead / "index.html").write_text("half")
    alive = out / f".crosscheck-staging-{os.getppid()}-def456"  # a running process's
    alive.mkdir()
    legacy = tmp_path / ".zhu.k3j5a9b1.tmp"  # an older version's sibling
    legacy.mkdir()
    (legacy / "fig4_speed.png").write_bytes(b"\x89PNG")
    mine = tmp_path / ".zhu.notes"  # not ours
    mine.mkdir()
    (mine / "a.txt").write_text("keep")
    assert main([*stubbed, "--out", str(out)]) == 0
    assert not dead.exists() and not legacy.exists()
    assert alive.is_dir() and (mine / "a.txt").read_text() == "keep"


# ----------------------------------------------------------------------------- the summary
def test_the_summary_says_what_each_number_is(report):
    out, _, doc = report
    facts = {f["label"]: f for f in doc["summary"]["facts"]}
    # stopped at 1300 m: the design altitude is not reached, and it says why
    assert facts["speed at 1000 m"]["kind"] == "not reached"
    assert "stops at 1300 m" in facts["speed at 1000 m"]["note"]
    # the peak tension lies at deployment: the instant-inflation value, not an opening load
    peak = facts["peak riser tension"]
    assert peak["kind"] == "model artefact" and "instant-inflation" in peak["note"]
    assert "not an opening load" in peak["note"]
    assert f"{doc['backends']['lagrange']['events']['peak_tension']:.1f} N" in peak["value"]
    assert "stop point (y_b = 1300 m, not the ground)" in facts
    assert "terminal speed at 1300 m" in facts and "still decelerating" in str(facts)
    text = _text(out / "index.html")
    assert text.index("Summary") < text.index("1. Parameters")
    assert "instant-inflation value" in text and "not scored against itself" in text


def test_the_agreement_tiers_and_chart_come_from_the_metrics(report):
    out, _, doc = report
    rows = {a["backend"]: a for a in doc["summary"]["agreement"]}
    assert "lagrange" not in rows  # the reference is not scored against itself
    newton = doc["backends"]["newton"]["metrics"]
    assert rows["newton"]["position_m"] == newton["position"]["max_abs"]
    assert rows["newton"]["tier"] == "round-off" and rows["newton"]["position_tolerance"] == 1e-4
    assert rows["point-mass"]["tension_rel"] is None and rows["point-mass"]["tier"] in (
        "approximate",
        "different model",
    )
    assert rows["pymunk"]["tier"] == "failed to run"
    page = (out / "index.html").read_text()
    chart = page[page.index("<svg") : page.index("</svg>")]
    assert chart.count("<circle") == 3  # newton (position, tension), point-mass (position)


def test_a_case_that_hardly_exercises_the_attitude_says_so(report):
    out, _, doc = report
    note = doc["summary"]["attitude_note"]
    assert note.startswith("This case hardly exercises the attitude dynamics")
    assert "point-mass, which has no attitude, stops" in note
    assert note in _text(out / "index.html")


def test_why_the_reference_is_the_reference(report):
    out, _, doc = report
    reasons = " ".join(doc["summary"]["reference_reasons"])
    assert "eq. 12 as derived" in reasons and "tests/test_verification.py" in reasons
    assert f"{len(doc['errata']['disagreements'])} of {doc['errata']['checked']}" in reasons
    assert "closest independent formulation, newton" in reasons
    assert "docs/model.md" in _text(out / "index.html")


def test_angles_are_in_degrees_in_the_tables(report):
    out, _, doc = report
    from crosscheck.report.html import num

    rad = doc["backends"]["newton"]["metrics"]["phi_b"]["max_abs"]
    page = (out / "index.html").read_text()
    shown = f'<code>phi_b</code></td><td>deg</td><td class="n">{num(math.degrees(rad))}</td>'
    assert shown in page
    assert "Angles in degrees" in _text(out / "index.html")


def _canned(names=("lagrange", "point-mass")):
    """Full descents from the committed paper-case report (they reach 1000 m)."""
    return {n: BackendResult(n, "ok", Trajectory.from_csv(COMMITTED / f"{n}.csv")) for n in names}


def test_a_calibrated_design_speed_is_marked_as_imposed():
    from crosscheck.report.overview import key_facts
    from crosscheck.scenario import load_scenario

    results = _canned()
    calibrated = key_facts(load_scenario(PAPER), results, "lagrange", None)
    fact = next(f for f in calibrated if f.label.startswith("speed at the design altitude"))
    assert fact.kind == "imposed" and "flight.launch_angle_deg is calibrated" in fact.note
    assert fact.value.startswith("85.000 m/s")
    # set by hand, the same angle is no longer a calibration: the speed is a result
    angle = load_scenario(PAPER).flight.launch_angle_deg
    chosen = load_scenario(PAPER, [f"flight.launch_angle_deg={angle}"])
    fact = next(f for f in key_facts(chosen, results, "lagrange", None) if "design" in f.label)
    assert fact.kind == "result" and "calibrat" not in fact.note
    # a calibration the run does not meet (another design speed) is not called imposed
    other = load_scenario(PAPER, ["design.speed=90"])
    fact = next(f for f in key_facts(other, results, "lagrange", None) if "design" in f.label)
    assert fact.kind == "result" and "marked calibrated, but this run misses 90 m/s" in fact.note


def test_a_backend_that_cannot_represent_the_scenario_is_not_applicable(
    report, tmp_path, monkeypatch, capsys
):
    out, _, _ = report
    results = {
        "lagrange": BackendResult("lagrange", "ok", Trajectory.from_csv(out / "lagrange.csv")),
        "pymunk": BackendResult(
            "pymunk", "not applicable", error="pymunk: cannot represent an elastic riser"
        ),
    }
    monkeypatch.setattr(build, "run_all", lambda *a, **k: (results, None))
    target = tmp_path / "r"
    args = ["report", str(PAPER), *SHORT, "--backends", "lagrange,pymunk", "--no-errata"]
    assert main([*args, "--out", str(target), "--check"]) == 0  # not a failure
    doc = json.loads((target / "metrics.json").read_text())
    assert doc["backends"]["pymunk"]["verdict"]["status"] == "not applicable"
    assert doc["check"]["failures"] == []
    assert json.loads((target / "pymunk.json").read_text())["status"] == "not applicable"
    text = _text(target / "index.html")
    assert "pymunk is not applicable to this scenario (not a failure)" in text
    assert "every applicable backend ran" in text


def test_a_scenario_without_a_design_table_gets_no_design_point(stubbed, tmp_path):
    text = PAPER.read_text()
    start = text.index("[design]")
    end = text.index("[simulation]")
    plain = tmp_path / "no_design.toml"
    plain.write_text(text[:start] + text[end:])
    out = tmp_path / "r"
    assert main(["report", str(plain), *stubbed[2:], "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["design_point"] is None
    assert all("design" not in f["label"] for f in doc["summary"]["facts"])
    assert all("v_design" not in row for row in (b["events"] for b in doc["backends"].values()))
    page = (out / "index.html").read_text()
    # the parameter table shows the file's own comments ("calibrate to 85 m/s at 1000 m")
    page = page[: page.index('id="parameters"')] + page[page.index('id="capabilities"') :]
    assert "design point" not in page and "85 m/s" not in page and "1000 m" not in page


def test_no_report_calls_a_design_point_the_papers(report):
    out, _, _ = report
    assert "paper's design point" not in (out / "index.html").read_text()


@pytest.fixture(scope="module")
def full_descent(tmp_path_factory):
    """Real figures from canned runs (lagrange, newton, point-mass) of the whole descent, with
    a curve file named with $\\frac$ (mathtext); every figure is drawn again as saved, to
    measure its texts.  Returns (out, exit status, the figures' axes found outside their
    PNG, the angle axes' labels, the number of figures)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from crosscheck.report import figures

    results = _canned(("lagrange", "newton", "point-mass"))
    outside, angle_labels, seen = [], [], []
    real = figures._legend_and_png

    def checked(fig):
        uri = real(fig)  # saved: the constrained layout is final
        canvas = FigureCanvasAgg(fig)  # the same layout, drawn again to measure the texts
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        for ax in fig.axes:
            # what is drawn of the axes: its labels, title and the tick labels in view
            e = ax.get_tightbbox(renderer)
            inside = e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1
            inside = inside and e.y0 >= box.y0 - 1 and e.y1 <= box.y1 + 1
            if not inside:
                outside.append(f"{ax.get_ylabel()!r} / {ax.get_title()!r}: {e} outside {box}")
            label = ax.get_ylabel()
            if any(a in label for a in ("alpha", "varphi", "angle")) or "\n" in label:
                angle_labels.append(label)
        seen.append(fig)
        return uri

    d = tmp_path_factory.mktemp("full")
    curve = d / "$\\frac$ digitised.csv"
    t = np.linspace(62.0, 70.0, 9)
    pd.DataFrame({"t": t, "v_b": 100.0 + 0.0 * t}).to_csv(curve, index=False)
    out = d / "r"
    args = ["report", str(PAPER), "--backends", "lagrange,newton,point-mass", "--no-errata"]
    with pytest.MonkeyPatch.context() as monkeypatch:
        monkeypatch.setattr(
            build, "run_all", lambda path, sets, names, **k: ({n: results[n] for n in names}, None)
        )
        monkeypatch.setattr(figures, "_legend_and_png", checked)
        code = main([*args, "--reference-curve", str(curve), "--out", str(out)])
    return out, code, outside, angle_labels, len(seen)


def test_figures_of_a_full_descent_with_a_mathtext_file_name(full_descent):
    """A curve file named with $\\frac$ (mathtext) draws, and the design-altitude crossings
    are listed under the speed figure."""
    out, code, _, _, _ = full_descent
    assert code == 0
    page = _parse(out / "index.html")
    assert not page.errors and len(page.images) >= 9
    from crosscheck.report.html import num

    html_text = (out / "index.html").read_text()
    for name in ("lagrange", "newton", "point-mass"):
        crossing = Trajectory.from_csv(COMMITTED / f"{name}.csv").meta["events"]["design_altitude"]
        row = f'{name}</span></td><td class="n">{num(crossing["t"], 9)}</td>'
        assert row + f'<td class="n">{num(crossing["v_b"], 9)}</td>' in html_text
    assert "$\\frac$ digitised" in _text(out / "index.html")


def test_figures_share_one_mathtext_parser_and_draw_the_same_pixels(monkeypatch):
    """A second figure parses none of the labels the first one parsed, and its PNG is byte
    for byte matplotlib's own canvas's (whose renderer has a parser of its own)."""
    import base64

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.mathtext import MathTextParser

    from crosscheck.report import figures

    def figure():
        fig = Figure(figsize=(4, 3), dpi=figures.DPI, layout="constrained")
        ax = fig.subplots()
        ax.plot([0, 1], [0, 1], label=figures.SYMBOLS["phi_p"])
        ax.set_ylabel(figures.LABELS["phi_b"])
        ax.set_title(figures.SYMBOLS["position"])
        return fig

    cache = MathTextParser._parse_cached
    figures._legend_and_png(figure())
    misses = cache.cache_info().misses
    ours = figures._legend_and_png(figure())
    assert cache.cache_info().misses == misses  # every string came from the shared cache

    monkeypatch.setattr(figures._Canvas, "get_renderer", FigureCanvasAgg.get_renderer)
    plain = figures._legend_and_png(figure())
    assert cache.cache_info().misses > misses  # a renderer's own parser parsed them again
    png = base64.b64decode(ours.split(",", 1)[1])
    assert png.startswith(b"\x89PNG") and len(png) > 1000
    assert png == base64.b64decode(plain.split(",", 1)[1])


def test_the_reference_is_added_and_said_so(stubbed, tmp_path, capsys):
    out = tmp_path / "r"
    args = [a if a != "lagrange,point-mass" else "point-mass" for a in stubbed]
    assert main([*args, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "note: the reference backend lagrange is not in --backends: it is added" in err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["reference_added"] is True and doc["backends"]["lagrange"]["status"] == "ok"
    assert "was added as the reference" in _text(out / "index.html")
    assert main([*stubbed, "--out", str(out)]) == 0
    assert "note:" not in capsys.readouterr().err


def test_load_events_of_a_run_are_shown_for_what_they_are():
    """An opening load (inflation) appears in the summary and the events table, and a peak
    the run marks as not instant is not called the instant-inflation value."""
    import copy

    from crosscheck.report.metrics import event_fields, events_table
    from crosscheck.report.overview import key_facts
    from crosscheck.scenario import load_scenario

    results = _canned(("lagrange",))
    tr = results["lagrange"].trajectory
    meta = copy.deepcopy(tr.meta)
    meta["events"]["peak_tension"]["instant_inflation"] = False
    meta["events"]["opening_load"] = {"t": 61.3, "tension": 1234.5, "factor": 1.4}
    results["lagrange"] = BackendResult("lagrange", "ok", Trajectory(tr.data, meta))
    facts = {f.label: f for f in key_facts(load_scenario(PAPER), results, "lagrange", None)}
    assert facts["opening load"].value == "1234.5 N at t = 61.300 s (lagrange)"
    assert "opening-load factor 1.4" in facts["opening load"].note
    assert facts["peak riser tension"].kind == "result"
    rows, _ = events_table(results)
    assert rows["lagrange"]["opening_load"] == 1234.5 and rows["lagrange"]["t_opening_load"] == 61.3
    assert "opening_load" in event_fields(loads=["opening_load"])
    assert "opening_load" not in event_fields()


def test_an_out_that_cannot_be_written_is_refused_before_anything_runs(
    stubbed, tmp_path, monkeypatch, capsys
):
    import errno
    import tempfile

    def read_only(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    def nothing(*a, **k):
        raise AssertionError("ran although --out cannot be written")

    monkeypatch.setattr(build, "run_all", nothing)
    monkeypatch.setattr(tempfile, "mkdtemp", read_only)
    assert main([*stubbed, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "Read-only file system" in err
    assert not (tmp_path / "r").exists()


def test_a_full_disk_while_writing_is_one_line_and_the_earlier_report_stays(
    stubbed, tmp_path, monkeypatch, capsys
):
    import errno

    out = tmp_path / "r"
    assert main([*stubbed, "--out", str(out)]) == 0
    before = _tree(out)

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(build, "atomic_write_text", full)
    capsys.readouterr()
    assert main([*stubbed, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert _tree(out) == before
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_another_reference_is_what_everything_is_compared_with(stubbed, tmp_path):
    """--reference point-mass: the metrics are point-mass's differences from the others,
    lagrange is scored (against point-mass) and point-mass is not scored against itself."""
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    assert main([*stubbed, "--out", str(out_a)]) == 0
    assert main([*stubbed, "--reference", "point-mass", "--out", str(out_b)]) == 0
    a = json.loads((out_a / "metrics.json").read_text())
    b = json.loads((out_b / "metrics.json").read_text())
    assert a["reference_backend"] == "lagrange" and b["reference_backend"] == "point-mass"
    assert a["backends"]["lagrange"]["verdict"]["status"] == "reference"
    assert b["backends"]["point-mass"]["verdict"]["status"] == "reference"
    assert b["backends"]["lagrange"]["verdict"]["status"] != "reference"
    # the same two trajectories, the difference seen from the other side
    pos_a = a["backends"]["point-mass"]["metrics"]["position"]["max_abs"]
    pos_b = b["backends"]["lagrange"]["metrics"]["position"]["max_abs"]
    assert pos_a > 0 and pos_b == pytest.approx(pos_a, rel=1e-6)


def test_no_label_of_any_figure_is_clipped_and_angles_are_in_degrees(full_descent):
    """Every axis label, title and tick label of every figure lies inside its PNG (α_p's label
    was cut off once); the angle figures are drawn and their axes say degrees."""
    out, code, outside, angle_labels, drawn = full_descent
    assert code == 0 and drawn >= 9
    assert not outside, outside
    html_text = (out / "index.html").read_text()
    for figure_id in ("angles_of_attack", "diff_angles", "fig4_speed", "tension"):
        assert f'id="{figure_id}"' in html_text, figure_id
    assert angle_labels and all("deg" in label for label in angle_labels), angle_labels


def test_a_descent_to_the_ground_is_summarised_by_its_landing_point():
    """Stopped at 0 m the summary says "landing point", with x_b, the time and the spread
    across backends (stopped above the ground it says "stop point": tested above)."""
    from crosscheck.report.overview import key_facts
    from crosscheck.scenario import load_scenario

    results = _canned()
    facts = {f.label: f for f in key_facts(load_scenario(PAPER), results, "lagrange", None)}
    landing = facts["landing point"]
    stop = results["lagrange"].trajectory.meta["events"]["stop"]
    assert landing.kind == "result" and landing.value.startswith(f"x_b = {stop['x_b']:.2f} m")
    assert f"t = {stop['t']:.3f} s" in landing.value and "2 backends within" in landing.note
    assert "terminal speed at 0 m" in facts
