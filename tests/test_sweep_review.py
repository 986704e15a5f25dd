"""The sweep's wings and what the reviews found in it (issues 26 §3, 30 §4, §6, §7, 32 §4 and
a smaller item): no import circle in ``crosscheck/sweep``; a percentile's interval that holds
its estimate, or says that it is not estimable and at which n it becomes so; a standard
deviation's interval with its nominal coverage at small n; a grid or one-at-a-time level
outside a key's domain refused before anything runs; the progress of a study; the tables a
person reads.
"""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from crosscheck.cli import main
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.sweep import make_design
from crosscheck.sweep.montecarlo.statistics import (
    PERCENTILES,
    describe,
    estimable,
    estimable_from,
)

from .conftest import MODELS, ROOT

OPENING = MODELS / "zhu_liu_2009_opening.toml"
SWEEP = ROOT / "crosscheck" / "sweep"


# ----------------------------------------------------------------------------- layout
def _imports(path: Path) -> set[str]:
    """The sweep modules ``path`` imports (top-level or inside a function), as dotted names
    relative to crosscheck.sweep."""
    here = path.relative_to(SWEEP).with_suffix("").parts
    package = list(here[:-1]) if here[-1] != "__init__" else list(here[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            if node.level - 1 > len(package):
                continue  # above crosscheck.sweep
            mod = [*base, *(node.module.split(".") if node.module else [])]
            names = [mod + [a.name] for a in node.names] if not node.module else [mod]
            for n in names:
                out.add(".".join(n))
    return out


def test_the_sweep_has_no_import_circle_and_monte_carlo_is_its_own_package():
    files = {".".join(p.relative_to(SWEEP).with_suffix("").parts): p for p in SWEEP.rglob("*.py")}
    files = {k.removesuffix(".__init__"): v for k, v in files.items()}
    graph = {k: {m for m in _imports(p) if m in files and m != k} for k, p in files.items()}
    graph = {k: v - {"__init__"} for k, v in graph.items()}
    # a depth-first search for a back edge
    state: dict[str, int] = {}

    def visit(node, trail):
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                raise AssertionError(" -> ".join([*trail, node, nxt]))
            if nxt not in state:
                visit(nxt, [*trail, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    top = {p.name for p in SWEEP.glob("*.py")}
    assert not {n for n in top if n.startswith("mc")} and "distributions.py" not in top
    wing = {p.name for p in (SWEEP / "montecarlo").glob("*.py")}
    assert {"distributions.py", "draws.py", "statistics.py", "plots.py", "summary.py"} <= wing
    assert "study.py" in wing


# ----------------------------------------------------------------------------- intervals
@pytest.mark.parametrize("interval", ["order", "bootstrap"])
def test_an_interval_holds_its_estimate_or_the_percentile_is_not_estimable(interval):
    rng = np.random.default_rng(7)
    for n in [*range(2, 40), 60, 150, 400]:
        x = rng.normal(2500.0, 80.0, n)
        for r in describe(x, PERCENTILES, interval, rng=np.random.default_rng(n)):
            est, lo, hi = r["estimate"], r["lower"], r["upper"]
            if math.isnan(est):
                assert interval == "order" and r["percentile"] == r["percentile"], (n, r)
                assert n < estimable_from(r["percentile"] / 100.0), (n, r)
                assert math.isnan(lo) and math.isnan(hi)
            elif not (math.isnan(lo) or math.isnan(hi)):
                assert lo <= est <= hi, (n, r)


def test_where_a_percentile_becomes_estimable():
    # the review's cases: p99.865 at n ≤ 18, p99 at n = 2
    assert estimable_from(0.99865) == 19 and estimable_from(0.99) == 3
    assert not estimable(18, 0.99865) and estimable(19, 0.99865)
    assert estimable_from(0.5) == 2 and estimable_from(0.9) == 2
    for q in (0.5, 0.9, 0.99, 0.99865, 0.01):
        first = estimable_from(q)
        assert all(estimable(n, q) == (n >= first) for n in range(2, 3000)), q
    rows = {r["statistic"]: r for r in describe(np.random.default_rng(1).normal(size=15))}
    assert math.isnan(rows["p99.865"]["estimate"]) and math.isfinite(rows["p99"]["estimate"])


def test_the_standard_deviations_interval_is_the_chi_square_one():
    x = np.random.default_rng(3).normal(0.0, 80.0, 20)
    s = float(x.std(ddof=1))
    row = next(r for r in describe(x) if r["statistic"] == "sd")
    assert row["method"] == "chi-square"
    assert row["lower"] == pytest.approx(s * math.sqrt(19 / stats.chi2.ppf(0.975, 19)))
    assert row["upper"] == pytest.approx(s * math.sqrt(19 / stats.chi2.ppf(0.025, 19)))


def test_a_study_too_small_for_a_percentile_says_so(tmp_path, capsys):
    """The review's 15-case study printed ``2536.44 [2537.04, inf]``: now the percentile is
    not estimable at n = 15, on the command line and on the page, with the n it needs."""
    vertical = MODELS / "verification" / "no_apparent_mass.toml"
    argv = ["sweep", str(vertical), "--method", "montecarlo", "--samples", "15"]
    argv += ["--vary", "parachute.reference_area=normal(0.062,0.002)", "--metrics", "v_stop"]
    assert main([*argv, "--workers", "1", "--no-plots", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "p99.865 not estimable at n = 15 (needs n ≥ 19)" in out, out
    page = (tmp_path / "summary.html").read_text()
    assert "not estimable at n = 15 (needs n ≥ 19)" in page
    assert "chi-square" in page


# ----------------------------------------------------------------------------- domain
@pytest.fixture(scope="module")
def opening():
    return load_scenario(OPENING)


@pytest.mark.parametrize("method", ["grid", "oat"])
def test_a_level_outside_a_keys_domain_is_refused_up_front(opening, method):
    with pytest.raises(ScenarioError) as err:
        make_design(opening, ["inflation.fill_constant=0:10:3"], method)
    text = str(err.value)
    assert "inflation.fill_constant" in text and "0:10:3" in text and "level 0" in text
    assert "(case 1)" in text and "\n" not in text
    # levels inside the domain pass, and a distribution's draws go through the same check
    make_design(opening, ["inflation.fill_constant=5:10:3"], method)
    with pytest.raises(ScenarioError, match="draws .* where the scenario's key"):
        make_design(opening, ["inflation.fill_constant=normal(1,5)"], "montecarlo", 200)


def test_the_command_refuses_it_with_exit_2_before_writing(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["sweep", str(OPENING), "--vary", "inflation.fill_constant=0:10:3"]
    assert main([*argv, "--out", str(out), "--workers", "1", "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inflation.fill_constant" in err[0] and "level 0" in err[0]
    assert not (out / "sweep.json").exists() and not (out / "results.parquet").exists()


def test_one_domain_check_serves_every_design(opening, monkeypatch):
    import crosscheck.sweep.design as design

    calls = []
    real = design.check_domain
    monkeypatch.setattr(design, "check_domain", lambda *a, **k: calls.append(a[0].method))
    import crosscheck.sweep.montecarlo.draws as draws
    import crosscheck.sweep.study as study

    monkeypatch.setattr(study, "check_domain", design.check_domain)
    monkeypatch.setattr(draws, "check_domain", design.check_domain)
    make_design(opening, ["inflation.fill_constant=0:10:3"], "grid")
    make_design(opening, ["inflation.fill_constant=normal(1,5)"], "montecarlo", 20)
    assert calls == ["grid", "montecarlo"] and real is not None


# ----------------------------------------------------------------------------- progress
class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_off_a_terminal_a_line_every_tenth_or_every_30_seconds():
    import io

    from crosscheck.sweep.progress import LINE_EVERY, Progress

    stream, clock = io.StringIO(), _Clock()
    bar = Progress(200, desc="sweep", stream=stream, clock=clock)  # a StringIO: no terminal
    assert bar.mode == "lines"
    for _ in range(200):
        bar.update(1)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10 and lines[0].startswith("sweep: 20/200 runs (10 %)")
    assert lines[-1].startswith("sweep: 200/200 runs (100 %)")
    # a slow study: a line after 30 s without a tenth
    stream, clock = io.StringIO(), _Clock()
    bar = Progress(1000, stream=stream, clock=clock)
    bar.update(1)
    clock.now = LINE_EVERY + 1
    bar.update(1, failed=1)
    bar.close()  # nothing new since the last line: no repeat
    bar.close()
    lines = stream.getvalue().splitlines()
    assert lines == ["sweep: 2/1000 runs (0 %), 1 failed, 31 s"], lines
    stream, clock = io.StringIO(), _Clock()
    bar = Progress(1000, stream=stream, clock=clock)
    bar.update(3)
    bar.set_note("p99 of v_stop: half-width 3% (target 2%)")
    bar.close()  # the last count, with the note
    assert stream.getvalue().splitlines() == [
        "sweep: 3/1000 runs (0 %), 0 failed, 1 s; p99 of v_stop: half-width 3% (target 2%)"
    ]


def test_a_slow_backend_gets_the_expected_time_before_the_start():
    from crosscheck.sweep.progress import expected_time

    assert expected_time(["lagrange"], 1000, 2) is None
    line = expected_time(["lagrange", "mujoco"], 1000, 2)
    assert line.startswith("expected time: about 35 min (1000 cases × 4.2 s a case on 2 ")
    assert "mujoco ~4 s a run" in line


VERTICAL = MODELS / "verification" / "no_apparent_mass.toml"
AREA_NORMAL = "parachute.reference_area=normal(0.062,0.002)"


def test_a_study_until_accurate_shows_one_bar_with_its_target(tmp_path, capsys, monkeypatch):
    """Three batches of 10 under --until, off a terminal: every progress line is the study's
    (none a batch's own), and the last says the half-width, its target, the cases so far and
    the ceiling of draws; the last line of the command says what its two counts are."""
    import crosscheck.sweep.progress as progress

    # the expected-time line, through the real command (no backend is slow: make one so)
    monkeypatch.setitem(progress.SECONDS_PER_RUN, "lagrange", 2.0)
    argv = ["sweep", str(VERTICAL), "--method", "montecarlo", "--vary", AREA_NORMAL]
    argv += ["--metrics", "v_stop", "--until", "v_stop:99:0.4%", "--batch", "15"]
    argv += ["--samples", "200", "--workers", "1", "--no-plots", "--out", str(tmp_path)]
    assert main(argv) == 0
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert any(
        line.startswith("expected time: about 7 min (201 cases × 2 s a case on 1 worker;")
        for line in err
    ), err
    bars = [line for line in err if re.match(r"[a-z]+: \d+/\d+ runs", line)]
    assert bars and all(line.startswith("montecarlo: ") for line in bars), err
    assert all("/201 runs" in line for line in bars), bars  # the ceiling: 200 draws and case 0
    assert "(target 0.4%)" in bars[-1] and "of at most 200" in bars[-1], bars[-1]
    assert "not met" in captured.out
    # met before the end of its batch: the last line says what its two counts are
    argv = ["sweep", str(VERTICAL), "--method", "montecarlo", "--vary", AREA_NORMAL]
    argv += ["--metrics", "v_stop", "--until", "v_stop:50:1%", "--batch", "25"]
    argv += ["--samples", "200", "--workers", "1", "--no-plots", "--out", str(tmp_path / "b")]
    assert main(argv) == 0
    captured = capsys.readouterr()
    stop = json_stop(tmp_path / "b")
    assert stop["met"] and stop["cases"] % 25, stop  # the batch ran past the stopping point
    past = 25 * (stop["cases"] // 25 + 1) - stop["cases"]
    assert f"{stop['cases'] + 1} runs in the statistics (" in captured.out, captured.out
    assert f"this session computed {stop['cases'] + 1 + past} runs ({past} past the " in (
        captured.out
    )
    assert "kept in parts/ for a later --resume" in captured.out
    bars = [line for line in captured.err.splitlines() if line.startswith("montecarlo: ")]
    assert f"--until v_stop:50:1% met at {stop['cases']} cases" in bars[-1], bars


def json_stop(directory):
    import json

    return json.loads((directory / "sweep.json").read_text())["montecarlo"]["stop"]


# ----------------------------------------------------------------------------- readable
def test_a_sweep_writes_tables_a_person_reads(tmp_path, capsys):
    import pandas as pd

    from .conftest import PAPER

    argv = ["sweep", str(PAPER), "--set", "simulation.stop_altitude=1300", "--workers", "1"]
    argv += ["--vary", "riser.length=1.0,1.2", "--vary", "parachute.reference_area=±10%"]
    argv += ["--no-plots", "--out", str(tmp_path)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "7 cases (2 × 3 = 6 grid points, plus the nominal case)" in err, err
    frame = pd.read_parquet(tmp_path / "results.parquet")
    text = pd.read_csv(tmp_path / "results.csv")
    assert list(text.columns) == list(frame.columns) and len(text) == len(frame) == 7
    np.testing.assert_array_equal(text["peak_tension"], frame["peak_tension"])  # round trip
    page = (tmp_path / "summary.html").read_text()
    assert "2 × 3 = 6 grid points, plus the nominal case" in page
    assert '<table class="sortable">' in page and "table.sortable" in page and "http" not in page
    numbers = page[page.index("The numbers") :]
    for value in frame["peak_tension"]:
        assert f'data-v="{float(value)!r}"' in numbers
    assert "instant-inflation value at the first sample" in page
    sweep_json = __import__("json").loads((tmp_path / "sweep.json").read_text())
    assert "results.csv" in sweep_json["files"]  # the sweep's own file: --resume may rewrite it


def test_heat_map_cells_carry_their_values(tmp_path, monkeypatch):
    import pandas as pd

    import crosscheck.sweep.plots as plots
    from crosscheck.sweep.design import build_design
    from crosscheck.sweep.spec import parse_spec, resolve

    scenario = load_scenario(MODELS / "zhu_liu_2009.toml")
    specs = ["riser.length=1.0,1.2,1.4", "parachute.reference_area=0.05,0.06"]
    design = build_design("grid", [resolve(parse_spec(s), scenario) for s in specs])
    # cells that differ in the fourth decimal of 18624: each must read apart from the others
    values = 18624.0 + 0.05 * np.arange(len(design.cases), dtype=float)
    results = pd.DataFrame(
        {"case": design.cases.index, "backend": "lagrange", "peak_tension": values}
    ).assign(status="ok")
    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig) or path)
    plots.heatmap(design, results, "lagrange", ["peak_tension"], tmp_path)
    texts = [t.get_text() for t in drawn[0].axes[0].texts]
    assert len(set(texts)) == len(texts) == 6, texts
    np.testing.assert_allclose(sorted(map(float, texts)), values[1:], atol=0.006)
