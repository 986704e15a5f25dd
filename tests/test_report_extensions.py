"""The report's sections for docs/model.md §10: the opening, the elastic riser, the wind, and
the softness study of the convergence section.

Three real reports (module fixtures, ≈ 10–20 s each on two idle cores): the inflation, opening
(inflation and an elastic riser) and wind scenarios stopped at 1300 m, with lagrange, newton
and point-mass.  The paper's case (one module fixture) and the softness study are built
from the committed paper-case trajectories with the runs stubbed out (a second or two each).
"""

from __future__ import annotations

import json
import math
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from crosscheck.cli import main
from crosscheck.report import build
from crosscheck.report.html import num
from crosscheck.report.runner import BackendResult
from crosscheck.trajectory import Trajectory

from .conftest import MODELS, PAPER

SHORT = ["--set", "simulation.stop_altitude=1300"]
BACKENDS = "lagrange,newton,point-mass"
COMMITTED = PAPER.parents[1] / "reports" / "zhu_liu_2009"
SECTIONS = ("opening", "riser", "wind")
SECTION_FIGURES = {
    "opening": ("opening_tension",),
    "riser": ("riser",),
    "wind": ("wind_profile", "wind_drift"),
}


class _Tables(HTMLParser):
    """The page's tables, by the id of the heading above them: rows of cell texts."""

    def __init__(self):
        super().__init__()
        self.section, self.tables, self.row, self.cell = None, {}, None, None
        self.ids, self.images, self.links = set(), [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag in ("h2", "h3") and "id" in a:
            self.section = a["id"]
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag == "table":
            self.tables.setdefault(self.section, []).append([])
        elif tag == "tr":
            self.row = []
        elif tag in ("td", "th"):
            self.cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None:
            self.row.append(" ".join("".join(self.cell).split()))
            self.cell = None
        elif tag == "tr" and self.row is not None:
            self.tables[self.section][-1].append(self.row)
            self.row = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def _page(out: Path) -> _Tables:
    page = _Tables()
    page.feed((out / "index.html").read_text(encoding="utf-8"))
    page.close()
    return page


def _text(out: Path) -> str:
    class Text(HTMLParser):
        parts: list[str] = []

        def handle_data(self, data):
            self.parts.append(data)

    t = Text()
    t.parts = []
    t.feed((out / "index.html").read_text(encoding="utf-8"))
    return " ".join("".join(t.parts).split())


def _rows(page: _Tables, section: str, index: int = 0) -> dict[str, list[str]]:
    """The rows of a section's table by their first cell (the header row left out)."""
    return {r[0]: r for r in page.tables[section][index][1:]}


def _events(out: Path, name: str) -> dict:
    return json.loads((out / f"{name}.json").read_text())["events"]


def _report(tmp_path_factory, case: str):
    out = tmp_path_factory.mktemp(case) / "r"
    args = ["report", str(MODELS / f"{case}.toml"), *SHORT, "--backends", BACKENDS]
    code = main([*args, "--no-errata", "--no-progress", "--out", str(out), "--check"])
    return out, code, json.loads((out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def inflation(tmp_path_factory):
    return _report(tmp_path_factory, "zhu_liu_2009_inflation")


@pytest.fixture(scope="module")
def opening(tmp_path_factory):
    return _report(tmp_path_factory, "zhu_liu_2009_opening")


@pytest.fixture(scope="module")
def wind(tmp_path_factory):
    return _report(tmp_path_factory, "zhu_liu_2009_wind")


def _canned_results(names=("lagrange", "point-mass")):
    return {n: BackendResult(n, "ok", Trajectory.from_csv(COMMITTED / f"{n}.csv")) for n in names}


def _use_canned(monkeypatch) -> list[str]:
    """build_report on the paper's case with the runs replaced by the committed report's;
    returns the command's arguments."""
    results = _canned_results()
    monkeypatch.setattr(
        build, "run_all", lambda path, sets, names, **k: ({n: results[n] for n in names}, None)
    )
    return ["report", str(PAPER), "--backends", "lagrange,point-mass", "--no-errata"]


@pytest.fixture()
def canned(monkeypatch):
    return _use_canned(monkeypatch)


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    """The canned paper-case report, with no §10 section and no softness study: (out, exit
    status)."""
    out = tmp_path_factory.mktemp("paper") / "r"
    with pytest.MonkeyPatch.context() as monkeypatch:
        code = main([*_use_canned(monkeypatch), "--out", str(out)])
    return out, code


# ----------------------------------------------------------------------------- presence
@pytest.mark.parametrize(
    ("fixture", "present"),
    [
        ("inflation", {"opening"}),
        ("opening", {"opening", "riser"}),
        ("wind", {"wind"}),
    ],
)
def test_each_section_appears_for_its_scenario_only(fixture, present, request):
    out, code, doc = request.getfixturevalue(fixture)
    assert code == 0, doc["check"]["failures"]
    page = _page(out)
    for section in SECTIONS:
        shown = section in present
        assert (section in page.ids) == shown, section
        assert (doc["sections"][section] is not None) == shown, section
        for fig in SECTION_FIGURES[section]:
            assert (fig in page.ids) == shown, fig


def test_the_papers_case_has_none_of_them(paper_report):
    out, code = paper_report
    assert code == 0
    page = _page(out)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["sections"] == {"opening": None, "riser": None, "wind": None}
    assert doc["tolerance_table"] == "crosscheck.tolerances.AGREEMENT"
    for section in SECTIONS:
        assert section not in page.ids
        for fig in SECTION_FIGURES[section]:
            assert fig not in page.ids
    text = _text(out)
    assert "beyond the paper" not in text and "still-air" not in text
    # its peak at deployment stays the instant-inflation value, not an opening load
    assert "instant-inflation value" in text and "opening load (N)" not in text


# ----------------------------------------------------------------------------- self-contained
@pytest.mark.parametrize("fixture", ["inflation", "opening", "wind"])
def test_the_pages_stay_self_contained(fixture, request):
    """Every figure is a data: URI (PNG), no image file is written or referenced, and every
    link goes to a file beside the page (the still-air run included)."""
    import base64

    out, _, _ = request.getfixturevalue(fixture)
    page = _page(out)
    assert len(page.images) >= 11
    for src in page.images:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64", head[:40]
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.suffix.lower() in (".png", ".svg", ".jpg")]
    for ref in (h for h in page.links if not h.startswith("#")):
        assert "://" not in ref and not ref.lower().endswith((".png", ".svg", ".jpg")), ref
        if not ref.endswith(".md"):
            assert (out / ref).is_file(), ref
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["files"]) == {p.name for p in out.iterdir()}


# ----------------------------------------------------------------------------- opening
def test_the_opening_table_is_the_events(inflation):
    out, _, doc = inflation
    s = tomllib.loads((MODELS / "zhu_liu_2009_inflation.toml").read_text())["parachute"]
    drag_area = s["tangential_coefficient"] * s["reference_area"]
    rows = _rows(_page(out), "opening")
    assert set(rows) >= {"lagrange", "newton"} and "point-mass" not in rows
    for name in ("lagrange", "newton"):
        ev = _events(out, name)["opening_load"]
        row = rows[name]
        assert row[1] == num(ev["tension"], 8) and row[2] == num(ev["t"], 9)
        assert row[4] == num(ev["factor"], 6) and row[5] == num(ev["pflanz_factor"], 6)
        assert row[6] == num(ev["factor_difference"], 6)
        assert row[7] == num(ev["pflanz_peak_time"], 9)
        # what the factor means: the opening load over q_d·CTp·Sp
        assert ev["factor"] == pytest.approx(
            ev["tension"] / (ev["dynamic_pressure"] * drag_area), rel=1e-12
        )
        assert ev["factor_difference"] == pytest.approx(ev["factor"] - ev["pflanz_factor"])
        # a 3.6 ms filling falls between two 100 Hz samples: the load is found on the fine
        # series, and the table has its row (docs/model.md §7), the largest tension of the
        # table, and the page says so
        samples = pd.read_csv(out / f"{name}.csv")
        assert row[8] == "fine series (its own row)"
        at = samples[np.abs(samples.t - ev["t"]) <= 1e-12]  # the left limit and t_f itself
        at = at[at.event.fillna("").str.split(";").apply(lambda names: "opening_load" in names)]
        assert len(at) == 1
        assert at.tension.iloc[0] == pytest.approx(ev["tension"], rel=1e-15)
        assert ev["tension"] == pytest.approx(samples.tension.max(), rel=1e-15)
        assert row[10] == "opening load"  # the peak of the descent is the opening load
    spread = doc["sections"]["opening"]["spread"]["tension"]
    loads = [_events(out, n)["opening_load"]["tension"] for n in ("lagrange", "newton")]
    assert spread["spread"] == pytest.approx(max(loads) - min(loads), abs=1e-12)
    sec = doc["sections"]["opening"]
    assert sec["samples_in_fill"] == 0 and sec["fill_time"] < 0.01
    text = _text(out)
    # the lines of a resolved table hold the filling; a uniform grid's do not (issue 30)
    assert "one every 10 ms (100 Hz)" in text and "resolve the filling" in text
    assert "does not resolve it" in text
    assert "No opening load: point-mass (has no riser tension)" in text


def test_the_summary_calls_the_opening_peak_an_opening_load(inflation):
    out, _, doc = inflation
    facts = {f["label"]: f for f in doc["summary"]["facts"]}
    assert facts["peak riser tension"]["kind"] == "result"
    assert "it is the opening load" in facts["peak riser tension"]["note"]
    assert "instant-inflation" not in facts["peak riser tension"]["note"]
    assert "Pflanz's estimate" in facts["opening load"]["note"]


# ----------------------------------------------------------------------------- riser
def test_the_riser_table_and_the_events_table_are_the_events(opening):
    out, _, doc = opening
    page = _page(out)
    rows = _rows(page, "riser")
    events = _rows(page, "events")
    labels = {row[0]: row for row in page.tables["events"][0]}
    header = page.tables["events"][0][0]
    for name in ("lagrange", "newton"):
        ev = _events(out, name)
        row = rows[name]
        assert row[1] == num(ev["snatch_load"]["tension"], 8)
        assert row[2] == num(ev["snatch_load"]["t"], 9)
        assert row[3] == num(ev["opening_load"]["tension"], 8)
        assert row[4] == num(ev["opening_load"]["t"], 9)
        d = pd.read_csv(out / f"{name}.csv").riser_length
        assert row[5] == num(float(d.max()), 8)
        col = header.index(name)
        assert labels["snatch load (N)"][col] == num(ev["snatch_load"]["tension"], 8)
        assert labels["time of the opening load (s)"][col] == num(ev["opening_load"]["t"], 8)
        assert row[8] == "snatch load"  # the peak of this descent is the snatch, not the opening
    snatch = [_events(out, n)["snatch_load"]["tension"] for n in ("lagrange", "newton")]
    assert doc["events_spread"]["snatch_load"]["spread"] == pytest.approx(
        max(snatch) - min(snatch), abs=1e-12
    )
    assert events  # the events table is there
    assert "No riser: point-mass (not applicable to this scenario)" in _text(out)


def test_the_agreement_uses_the_riser_length_with_an_elastic_riser(opening, inflation):
    out, _, doc = opening
    agreement = {a["backend"]: a for a in doc["summary"]["agreement"]}
    newton = doc["backends"]["newton"]["metrics"]
    assert agreement["newton"]["riser_length_m"] == newton["riser_length"]["max_abs"]
    assert agreement["newton"]["riser_length_tolerance"] == 1e-6
    assert agreement["newton"]["tier"] == "round-off"
    assert agreement["point-mass"]["tier"] == "not applicable"
    # judged by the scenario's own table, riser length and loads included
    assert doc["tolerance_table"].endswith('EXTENSION_AGREEMENT["zhu_liu_2009_opening"]')
    checks = {c["metric"]: c for c in doc["backends"]["newton"]["verdict"]["checks"]}
    assert set(checks) == {"position_m", "tension_rel_peak", "riser_length_m", "load_rel_peak"}
    assert all(c["passed"] for c in checks.values())
    assert checks["riser_length_m"]["value"] == newton["riser_length"]["max_abs"]
    peak = _events(out, "lagrange")["peak_tension"]["tension"]
    expected = max(
        abs(_events(out, "newton")[e]["tension"] - _events(out, "lagrange")[e]["tension"]) / peak
        for e in ("snatch_load", "opening_load")
    )
    assert checks["load_rel_peak"]["value"] == pytest.approx(expected, rel=1e-12)
    page = (out / "index.html").read_text()
    assert "worst riser-length difference" in page and "worst |Δd| (m)" in page
    # a rigid riser is not compared on its length, and the chart has two strips
    _, _, rigid = inflation
    assert all(a["riser_length_m"] is None for a in rigid["summary"]["agreement"])
    assert "riser_length" not in rigid["backends"]["newton"]["metrics"]
    assert "worst riser-length difference" not in (inflation[0] / "index.html").read_text()


# ----------------------------------------------------------------------------- wind
def test_the_wind_section_and_its_still_air_counterpart(wind):
    out, _, doc = wind
    sec = doc["sections"]["wind"]
    still = Trajectory.from_csv(out / "lagrange-still-air.csv")
    with_wind = Trajectory.from_csv(out / "lagrange.csv")
    assert "wind_x" not in still.data and "wind_x" in with_wind.data
    assert still.meta["scenario"]["source"].endswith("without [wind]")
    # the numbers of the section are those of the two runs' stop rows
    x_wind, x_still = with_wind["x_b"][-1], still["x_b"][-1]
    assert sec["landing_shift"] == pytest.approx(x_wind - x_still, abs=1e-9)
    assert sec["drift_shift"] == pytest.approx(
        (x_wind - with_wind["x_b"][0]) - (x_still - still["x_b"][0]), abs=1e-9
    )
    facts = {f["label"]: f for f in doc["summary"]["facts"]}
    assert facts["drift caused by the wind"]["value"].startswith(f"Δx_b = {x_wind - x_still:+.2f}")
    # the wind the descent met is the scenario's power law at P's CM (the gust comes later)
    w = tomllib.loads((MODELS / "zhu_liu_2009_wind.toml").read_text())["wind"]
    profile = w["speed"] * (with_wind["y_p"] / w["reference_altitude"]) ** w["exponent"]
    assert np.allclose(with_wind["wind_x"], profile, rtol=1e-12, atol=0)
    seen = [
        pd.read_csv(out / f"{n}.csv").wind_x.max() for n in ("lagrange", "newton", "point-mass")
    ]
    assert sec["max_wind"] == pytest.approx(max(seen), rel=1e-12)
    assert sec["gust_crossed"] is False  # the run stops at 1300 m, 62.8 s: before the gust
    # the landing point's spread across the backends
    xs = [_events(out, n)["stop"]["x_b"] for n in ("lagrange", "newton", "point-mass")]
    assert doc["events_spread"]["x_stop"]["spread"] == pytest.approx(max(xs) - min(xs))
    rows = _rows(_page(out), "wind")
    assert rows["lagrange without wind"][1] == num(x_still, 9)
    assert rows["point-mass"][1] == num(xs[2], 9)
    text = _text(out)
    assert "without its [wind] table" in text and "ballistic phase included" in text
    assert "this descent does not meet it" in text


def test_a_wind_scenario_that_allows_no_still_air_run_says_why(wind, tmp_path, monkeypatch):
    """Without the still-air run (here: the reference gave none) the section says why and
    draws the drift of the windy runs alone."""
    out, _, _ = wind
    results = {
        n: BackendResult(n, "ok", Trajectory.from_csv(out / f"{n}.csv"))
        for n in ("lagrange", "newton")
    }
    results["lagrange"].still_air_error = "scenario: simulation.stop_altitude = 1300: above it"
    monkeypatch.setattr(build, "run_all", lambda *a, **k: (results, None))
    target = tmp_path / "w"
    args = ["report", str(MODELS / "zhu_liu_2009_wind.toml"), *SHORT, "--no-errata"]
    assert main([*args, "--backends", "lagrange,newton", "--out", str(target)]) == 0
    text = _text(target)
    assert "No still-air counterpart: scenario: simulation.stop_altitude = 1300" in text
    assert "No run without wind" in text
    doc = json.loads((target / "metrics.json").read_text())
    assert doc["sections"]["wind"]["landing_shift"] is None
    assert "drift caused by the wind" not in {f["label"] for f in doc["summary"]["facts"]}
    assert not (target / "lagrange-still-air.csv").exists()


# ----------------------------------------------------------------------------- softness
SOFTNESS = {
    "backend": "mujoco",
    "reference": "lagrange",
    "scenario": "zhu_liu_2009",
    "points": [
        {"time_constant": tc, "timestep": h, "tension_error": e, "length_drift": d}
        for h in (1e-3, 5e-4)
        for tc, e, d in ((0.02, 9e-2, 3.9e-2), (0.004, 1e-3, 2e-4), (0.002 * h / 1e-3, 1e-6, 5e-6))
    ],
}


def test_the_softness_study_is_drawn_only_when_given(canned, paper_report, tmp_path):
    study = tmp_path / "softness.json"
    study.write_text(json.dumps(SOFTNESS))
    given, (plain, code) = tmp_path / "given", paper_report
    assert main([*canned, "--softness", str(study), "--out", str(given)]) == 0
    assert code == 0
    page = _page(given)
    assert "softness" in page.ids
    rows = page.tables["softness"][0][1:]
    assert len(rows) == len(SOFTNESS["points"])
    for row, point in zip(rows, SOFTNESS["points"], strict=True):
        assert row == [num(point[k], 3) for k in point]
    doc = json.loads((given / "metrics.json").read_text())
    assert doc["softness"]["points"][0]["tension_error"] == SOFTNESS["points"][0]["tension_error"]
    assert (
        "not run (use --convergence); the constraint-softness study below" in _text(given).lower()
    )
    # without the data the section says nothing about softness
    assert "softness" not in _page(plain).ids
    assert "softness" not in _text(plain).lower()
    assert json.loads((plain / "metrics.json").read_text())["softness"] is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("reference"), "missing key 'reference'"),
        (lambda d: d["points"][0].update(timestep=0.0), "points[0].timestep = 0.0: must be > 0"),
        (lambda d: d["points"][1].update(drift=1.0), "unknown key 'drift'"),
        (lambda d: d.update(points=[]), "points: expected a non-empty list"),
    ],
)
def test_a_bad_softness_file_is_one_line_with_exit_2(change, message, tmp_path, capsys):
    data = json.loads(json.dumps(SOFTNESS))
    change(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code = main(["report", str(PAPER), "--softness", str(bad), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err and str(bad) in err
    assert not (tmp_path / "x").exists()


def test_reference_curves_may_hold_the_new_columns(tmp_path):
    from crosscheck.report.metrics import read_curve

    curve = tmp_path / "c.csv"
    t = np.linspace(61.0, 62.0, 6)
    pd.DataFrame({"t": t, "riser_length": 1.0 + 0 * t, "wind_x": 0 * t}).to_csv(curve, index=False)
    assert list(read_curve(curve).columns) == ["t", "riser_length", "wind_x"]
    assert math.isclose(read_curve(curve).riser_length.iloc[0], 1.0)


def test_the_fixed_step_engines_pass_their_declared_tiers_in_the_report(tmp_path):
    """The report judges the agreement on the output grid, as tests/test_agreement.py measures
    the declared tiers: every table holds rows at its own events and over the resolved
    opening, at times the reference's rows do not share, and interpolating one backend's
    straight lines against the other's resolved fill gave exudyn 9e-4 of the peak tension on
    the inflation case (its tier 3e-5) and mujoco 3.8e-5 (1e-5) with nothing wrong."""
    out = tmp_path / "r"
    args = ["report", str(MODELS / "zhu_liu_2009_inflation.toml"), *SHORT]
    args += ["--backends", "lagrange,exudyn,mujoco", "--no-errata", "--no-progress"]
    assert main([*args, "--out", str(out), "--check"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    for name in ("exudyn", "mujoco"):
        checks = {c["metric"]: c for c in doc["backends"][name]["verdict"]["checks"]}
        assert {"position_m", "tension_rel_peak", "load_rel_peak"} <= set(checks), name
        assert all(c["passed"] for c in checks.values()), (name, checks)
        # not vacuous: the comparison is on the grid, not on one row
        assert doc["backends"][name]["metrics"]["tension"]["n"] > 100


# ----------------------------------------------------------------------------- spatial (§12)
SPATIAL_FIGURES = ("ground_track", "altitude_range", "descent_3d", "coning", "riser_spin")


@pytest.fixture(scope="module")
def crosswind(tmp_path_factory):
    """The crosswind case stopped at 1300 m with lagrange (planar only: not applicable),
    newton (the spatial reference) and point-mass."""
    return _report(tmp_path_factory, "zhu_liu_2009_crosswind")


def _fact(doc, start: str) -> dict:
    return next(f for f in doc["summary"]["facts"] if f["label"].startswith(start))


def _spin(frame: pd.DataFrame) -> np.ndarray:
    """ω_b·e_b from the CSV's own columns."""
    return sum(frame[f"omega_{a}_b"] * frame[f"e{a}_b"] for a in "xyz").to_numpy()


def test_a_spatial_report_is_judged_against_newton_by_the_spatial_tiers(crosswind):
    from crosscheck.tolerances import SPATIAL_AGREEMENT, SPATIAL_REFERENCE

    out, code, doc = crosswind
    assert code == 0, doc["check"]["failures"]
    assert doc["reference_backend"] == SPATIAL_REFERENCE
    assert doc["tolerance_table"] == (
        'crosscheck.tolerances.SPATIAL_AGREEMENT["zhu_liu_2009_crosswind"]'
    )
    pm = doc["backends"]["point-mass"]
    declared = SPATIAL_AGREEMENT["zhu_liu_2009_crosswind"]["point-mass"]
    assert {c["metric"]: c["tolerance"] for c in pm["verdict"]["checks"]} == declared
    # the position is the 3-D distance, recomputed from the two CSVs on the shared grid
    a, r = (pd.read_csv(out / f"{n}.csv").iloc[:-1] for n in ("point-mass", "newton"))
    n = min(len(a), len(r))
    assert np.allclose(a.t[:n], r.t[:n], atol=1e-9)
    d = np.sqrt(sum((a[c][:n] - r[c][:n]) ** 2 for c in ("x_b", "y_b", "z_b")))
    assert pm["metrics"]["position"]["max_abs"] == pytest.approx(float(d.max()), rel=1e-9)
    assert "z_b" in pm["metrics"]
    row = next(x for x in doc["summary"]["agreement"] if x["backend"] == "point-mass")
    assert row["position_m"] == pytest.approx(float(d.max()), rel=1e-9)
    assert row["alpha_rad"] is None and row["spin_rel"] is None  # no attitude
    # the planar-only backend: not applicable, the reason from its capabilities
    lag = next(x for x in doc["summary"]["agreement"] if x["backend"] == "lagrange")
    assert lag["tier"] == "not applicable" and lag["note"].startswith("planar only")
    assert "SPATIAL capability" in lag["note"]
    assert doc["backends"]["lagrange"]["verdict"]["status"] == "not applicable"
    tables = _page(out).tables["agreement"][0]
    assert any("|Δα" in cell for cell in tables[0]) and any("ω" in cell for cell in tables[0])


def test_the_spatial_summary_lines_come_from_the_runs_columns(crosswind):
    out, _, doc = crosswind
    runs = {n: pd.read_csv(out / f"{n}.csv") for n in ("newton", "point-mass")}
    ref = runs["newton"]
    stop = _fact(doc, "stop point")
    x, z = ref.x_b.iloc[-1], ref.z_b.iloc[-1]
    assert stop["value"].startswith(f"x_b = {x:.2f} m, z_b = {z:.2f} m at t = ")
    zs = sorted(f"{r.z_b.iloc[-1]:.2f}" for r in runs.values())
    assert f"cross-range z_b: {len(runs)} backends within {zs[0]} … {zs[-1]} m" in stop["note"] or (
        zs[0] == zs[-1] and f"cross-range z_b: all {len(runs)} at {zs[0]} m" in stop["note"]
    )
    # the line of fire is +x through the launch point (azimuth 0): the drift is z itself
    drift = _fact(doc, "cross-range drift from the line of fire")
    assert drift["value"] == f"{z:+.2f} m at the stop (newton)"
    for body, label in (("p", "parachute"), ("b", "projectile")):
        fact = _fact(doc, f"largest total angle of attack of the {label}")
        i = int(ref[f"alpha_{body}"].idxmax())
        peak = math.degrees(ref[f"alpha_{body}"][i])
        assert fact["value"] == f"α_t = {peak:.3f}° at t = {ref.t[i]:.3f} s (newton)"
        assert "all 1 at" in fact["note"]  # the point mass has no attitude
    spin = _fact(doc, "spin at the stop")
    s = _spin(ref)[-1]
    assert spin["value"].startswith(f"ω_b·e_b = {s:.4f} rad/s ({s / (2 * math.pi):.3f} rev/s)")
    # metrics.json holds every run's spatial outputs, in SI units
    outputs = doc["spatial_outputs"]
    assert set(outputs) == {"newton", "point-mass"}
    assert outputs["newton"]["landing_z"] == pytest.approx(z, rel=1e-12)
    assert outputs["newton"]["cross_range"] == pytest.approx(z, rel=1e-12)
    assert outputs["newton"]["max_alpha_b"] == pytest.approx(math.degrees(ref.alpha_b.max()))
    assert outputs["newton"]["spin_at_stop"] == pytest.approx(_spin(ref)[-1], rel=1e-12)
    assert outputs["point-mass"]["max_alpha_p"] is None  # no attitude
    # the order: stop point, drift, coning, spin, then the wind's drift
    labels = [f["label"] for f in doc["summary"]["facts"]]
    at = labels.index(stop["label"])
    assert labels[at + 1 : at + 5] == [
        "cross-range drift from the line of fire",
        "largest total angle of attack of the parachute (coning)",
        "largest total angle of attack of the projectile (coning)",
        "spin at the stop",
    ]
    assert labels[at + 5] == "drift caused by the wind"


def test_the_spatial_figures_are_drawn_with_their_numbers(crosswind):
    out, _, _ = crosswind
    page = _page(out)
    for fig in (*SPATIAL_FIGURES, "diff_spatial"):
        assert fig in page.ids, fig
    assert "spatial" in page.ids
    assert len(page.images) == len(set(page.images))  # each figure its own image
    tables = page.tables["spatial"]
    ref = pd.read_csv(out / "newton.csv")
    # the ground track's table: each backend's stop point and distance from the line of fire
    track = next(t for t in tables if any("from the line of fire" in c for c in t[0]))
    row = next(r for r in track if "newton" in r[0])
    assert [float(v) for v in row[2:5]] == pytest.approx(
        [ref.x_b.iloc[-1], ref.z_b.iloc[-1], ref.z_b.iloc[-1]], rel=1e-8
    )
    coning = next(t for t in tables if any("largest α" in c for c in t[0]))
    row = next(r for r in coning if "newton" in r[0])
    assert float(row[1]) == pytest.approx(math.degrees(ref.alpha_p.max()), rel=1e-5)
    assert float(row[3]) == pytest.approx(math.degrees(ref.alpha_b.max()), rel=1e-5)
    spin = next(t for t in tables if any("at deployment" in c for c in t[0]))
    row = next(r for r in spin if "newton" in r[0])
    assert [float(v) for v in row[1:3]] == pytest.approx(list(_spin(ref)[[0, -1]]), rel=1e-9)
    assert not any("point-mass" in r[0] for r in coning)  # no attitude: not in the table
    text = _text(out)
    assert "Not drawn (the backend does not have the quantity): point-mass" in text
    assert "line of fire" in text


def test_the_tip_path_is_the_axis_about_its_airflow():
    from crosscheck.report.spatial_figures import tip_path

    t = np.linspace(0.0, 5.0, 51)
    a = 0.01 * t  # the axis turns away from a steady airflow along −y
    data = pd.DataFrame(
        {
            "t": t,
            "ex_p": np.sin(a),
            "ez_p": 0 * t,
            "vx_p": 0 * t,
            "vy_p": -10 + 0 * t,
            "vz_p": 0 * t,
            "wind_x": 0 * t,
            "wind_y": 0 * t,
            "wind_z": -2.0 + 0 * t,  # the air moves toward −z: the airflow leans toward +z
        }
    )
    x, z = tip_path(data, 3.0)
    assert len(x) == 31  # the first 3 s
    u = np.array([0.0, -10.0, 2.0]) / math.hypot(10.0, 2.0)
    assert x == pytest.approx(np.degrees(np.sin(a[:31]) - u[0]))
    assert z == pytest.approx(np.degrees(0.0 - u[2]))


def _spatial_results(out: Path, change=None):
    """newton's trajectory of the crosswind report, and a copy named symbolic changed by
    ``change(frame)``."""
    ref = Trajectory.from_csv(out / "newton.csv")
    frame = pd.read_csv(out / "newton.csv")
    if change is not None:
        change(frame)
    other = Trajectory(frame, {**ref.meta, "backend": "symbolic"})
    return {
        "newton": BackendResult("newton", "ok", ref),
        "symbolic": BackendResult("symbolic", "ok", other),
    }


def test_the_spatial_agreement_rows_measure_alpha_and_spin(crosswind):
    from crosscheck.scenario import load_scenario

    out, _, _ = crosswind
    scenario = load_scenario(MODELS / "zhu_liu_2009_crosswind.toml", SHORT[1:])

    def change(frame):
        frame.loc[5, "alpha_b"] += 3e-4  # rad
        frame.loc[7, "omega_x_b"] *= 1.001

    results = _spatial_results(out, change)
    path = str(MODELS / "zhu_liu_2009_crosswind.toml")
    options = build.ReportOptions(path, ("symbolic",), reference_chosen=False)
    options = build.with_reference(options, scenario)
    assert options.reference == "newton"
    c = build.compute(options, scenario, ["newton", "symbolic"], results, None)
    row = next(a for a in c.agreements if a.backend == "symbolic")
    assert row.alpha_rad == pytest.approx(3e-4, rel=1e-9)
    ref = pd.read_csv(out / "newton.csv")
    changed = ref.copy()
    changed.loc[7, "omega_x_b"] *= 1.001
    peak = np.abs(_spin(ref.iloc[:-1])).max()
    expected = np.abs(_spin(changed) - _spin(ref))[:-1].max() / peak
    assert row.spin_rel == pytest.approx(expected, rel=1e-6) and row.spin_rel > 0
    checks = {ch.metric: ch for ch in c.verdicts["symbolic"].checks}
    assert not checks["alpha_rad"].passed and not checks["spin_rel"].passed
    assert checks["position_m"].passed and checks["position_m"].value == 0.0
    assert {"ez_p", "ex_c", "ey_b", "spin_b", "spin_p", "z_b"} <= set(
        c.comparisons["symbolic"].channels
    )


def test_a_planar_report_is_unchanged(paper_report):
    """The paper case's summary and agreement rows, recomputed from the committed report's
    own trajectories, are those of the committed report (built before the spatial report
    existed), and none of the spatial lines, columns or figures appear."""
    from crosscheck.compare import DEFAULT_CHANNELS
    from crosscheck.report import metrics
    from crosscheck.scenario import load_scenario

    committed = json.loads((COMMITTED / "metrics.json").read_text())
    scenario = load_scenario(PAPER)
    names = list(committed["backends"])
    results = {
        n: BackendResult(n, "ok", Trajectory.from_csv(COMMITTED / f"{n}.csv")) for n in names
    }
    options = build.ReportOptions(str(PAPER), tuple(names))
    c = build.compute(options, scenario, names, results, None)
    assert metrics.compared_channels(scenario) == DEFAULT_CHANNELS
    assert c.tolerance_table == committed["tolerance_table"]
    assert [dataclasses_dict(f) for f in c.facts] == committed["summary"]["facts"]
    for row, old in zip(c.agreements, committed["summary"]["agreement"], strict=True):
        new = dataclasses_dict(row)
        assert {k: new[k] for k in old} == old
        assert all(new[k] is None for k in ("alpha_rad", "spin_rel", "alpha_tolerance"))
    # the page: no spatial section, figure or column; the same figures as the committed page
    out, code = paper_report
    page = _page(out)
    committed_page = _page(COMMITTED)
    figures = {i for i in page.ids if i.startswith(("fig", "diff_", "tension", "angles"))}
    assert figures == {
        i for i in committed_page.ids if i.startswith(("fig", "diff_", "tension", "angles"))
    }
    assert not {"spatial", *SPATIAL_FIGURES, "diff_spatial"} & page.ids
    assert page.tables["agreement"][0][0] == committed_page.tables["agreement"][0][0]
    assert "In three dimensions" not in _text(out)
    assert json.loads((out / "metrics.json").read_text())["spatial_outputs"] is None


def dataclasses_dict(obj) -> dict:
    import dataclasses

    return json.loads(json.dumps(dataclasses.asdict(obj), ensure_ascii=False))


def test_the_cross_range_is_the_signed_distance_from_the_line_of_fire():
    from crosscheck.scenario import load_scenario
    from crosscheck.spatial_metrics import cross_range, line_of_fire

    case = MODELS / "zhu_liu_2009_crosswind.toml"
    assert line_of_fire(load_scenario(case)) == (0.0, 0.0, 0.0)  # launched along +x
    rotated = load_scenario(case, ["flight.azimuth_deg=30.0"])
    psi = math.radians(30.0)
    d = np.array([math.cos(psi), math.sin(psi)])  # (x, z) of d̂
    side = np.array([-math.sin(psi), math.cos(psi)])  # of d̂ × ŷ = h(ψ + 90°)
    # a point 7 m along the line and 3 m to either side of it
    for sign in (1.0, -1.0):
        x, z = 7.0 * d + sign * 3.0 * side
        assert cross_range(x, z, rotated) == pytest.approx(sign * 3.0, abs=1e-12)
    # the report's ground-track table uses it: the crosswind drifts to positive cross-range
    from crosscheck.report.spatial_figures import _line

    origin, direction = _line(rotated)
    assert list(origin) == [0.0, 0.0, 0.0]
    assert direction == pytest.approx([math.cos(psi), 0.0, math.sin(psi)])
