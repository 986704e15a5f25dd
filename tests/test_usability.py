"""What a new user meets: the compiled cache across installs, the first report's index of
design loads, and the messages of issue 30's smaller items."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "crosscheck"

# ----------------------------------------------------------------------------- the cache

#: one small cached kernel, called in a fresh process: where the cache is, and whether the
#: kernel was compiled (a miss) or loaded (a hit)
_PROBE = """
import json
import crosscheck
from crosscheck import _numba_cache
from crosscheck.physics.atmosphere import isa_density

isa_density(1000.0)
stats = isa_density.stats
print(json.dumps({
    "package": crosscheck.__file__,
    "cache": str(_numba_cache.cache_directory()),
    "hits": sum(stats.cache_hits.values()),
    "misses": sum(stats.cache_misses.values()),
}))
"""


def _probe(copy: Path, cache_home: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(cache_home), PYTHONPATH=str(copy))
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], cwd=copy, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _cache_files(cache_home: Path) -> dict[str, int]:
    return {
        str(p.relative_to(cache_home)): p.stat().st_mtime_ns
        for p in cache_home.rglob("*")
        if p.suffix in (".nbi", ".nbc")
    }


def test_two_installs_of_the_same_source_share_the_compiled_kernels(tmp_path):
    """A reinstall (or the checkout beside the installed package) is another copy of the
    same source in another directory: both find the one cache in the user's cache directory,
    and the second process loads what the first compiled, writing nothing new."""
    copies = [tmp_path / name for name in ("site-packages", "checkout")]
    for copy in copies:
        shutil.copytree(PACKAGE, copy / "crosscheck", ignore=shutil.ignore_patterns("__pycache__"))
    home = tmp_path / "cache"
    first = _probe(copies[0], home)
    after_first = _cache_files(home)
    second = _probe(copies[1], home)
    assert Path(first["package"]).is_relative_to(copies[0])
    assert Path(second["package"]).is_relative_to(copies[1])
    assert first["cache"] == second["cache"]
    assert Path(first["cache"]).is_relative_to(home / "crosscheck")
    assert first["misses"] >= 1  # compiled into the fresh cache
    assert second["misses"] == 0 and second["hits"] >= 1
    assert after_first and _cache_files(home) == after_first  # nothing written again


def test_numba_cache_dir_still_wins(tmp_path, monkeypatch):
    from crosscheck import _numba_cache

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home"))
    digest = _numba_cache.source_digest()
    assert _numba_cache.cache_directory() == tmp_path / "numba" / f"crosscheck-{digest}"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert _numba_cache.cache_directory() == tmp_path / "home" / "crosscheck" / f"numba-{digest}"


def test_kernels_are_filed_by_their_place_in_the_package(tmp_path):
    from crosscheck import _numba_cache

    root = tmp_path / "cache"
    module = _numba_cache.PACKAGE / "physics" / "atmosphere.py"
    assert _numba_cache.kernel_directory(module, root) == root / "crosscheck" / "physics"
    generated = root / "symbolic-rigid-still.py"
    assert _numba_cache.kernel_directory(generated, root) == root / "generated"
    assert _numba_cache.kernel_directory(tmp_path / "elsewhere.py", root) is None


def test_symbolic_writes_its_module_into_the_same_cache():
    from crosscheck import _numba_cache
    from crosscheck.backends import symbolic_model

    path = symbolic_model._cache_file(False, False, "1.0")
    assert path.parent == _numba_cache.cache_directory()
    assert _numba_cache.kernel_directory(path.with_suffix(".py"), path.parent) is not None


# ----------------------------------------------------------------------------- the first report
MODELS = ROOT / "models"
PAPER = MODELS / "zhu_liu_2009.toml"
OPENING = MODELS / "zhu_liu_2009_opening.toml"
#: both cases through the snatch and the opening (61.0–61.2 s) and on to 1300 m, two backends
QUICK = ["--set", "simulation.stop_altitude=1300", "--backends", "lagrange,newton", "--no-errata"]


@pytest.fixture(scope="module")
def first_reports(tmp_path_factory):
    from crosscheck.cli import main

    root = tmp_path_factory.mktemp("reports") / "report"
    code = main(["report", str(PAPER), str(OPENING), *QUICK, "--out", str(root), "--no-progress"])
    return root, code


def _facts(out: Path) -> dict[str, dict]:
    doc = json.loads((out / "metrics.json").read_text())
    return {f["label"]: f for f in doc["summary"]["facts"]}


def test_one_command_builds_both_reports_and_an_index_of_their_design_loads(first_reports):
    from crosscheck.report.index import MARK
    from crosscheck.summary import INSTANT_INFLATION

    root, code = first_reports
    assert code == 0
    page = (root / "index.html").read_text()
    assert MARK in page
    for name in ("zhu_liu_2009", "zhu_liu_2009_opening"):
        assert f'href="{name}/index.html"' in page
        assert (root / name / "index.html").is_file()
    opening = _facts(root / "zhu_liu_2009_opening")
    for label in ("opening load", "snatch load", "peak riser tension"):
        assert opening[label]["value"] in page  # the report's own numbers, in the one table
    assert "opening-load factor" in page
    paper = _facts(root / "zhu_liu_2009")
    assert paper["peak riser tension"]["value"] in page
    assert INSTANT_INFLATION in page  # the paper case's peak, said for what it is
    assert "no [inflation] table" in page and "a rigid riser: no line stretch" in page


def test_the_paper_case_points_to_the_opening_case_loads(first_reports, tmp_path):
    from crosscheck.report.companions import pointer
    from crosscheck.scenario import load_scenario

    root, _ = first_reports
    page = (root / "zhu_liu_2009" / "index.html").read_text()
    summary = page[page.index('id="summary"') : page.index('id="agreement"')]
    assert 'href="../zhu_liu_2009_opening/index.html"' in summary
    assert 'href="../index.html"' in summary
    opening = (root / "zhu_liu_2009_opening" / "index.html").read_text()
    assert "This case has no opening load" not in opening
    # a single report of the paper case names the scenario file and the command
    alone = str(pointer(load_scenario(PAPER), (), instant=True))
    assert "zhu_liu_2009_opening.toml" in alone and "crosscheck report" in alone
    # a copy with no sibling says nothing
    copy = tmp_path / "mine.toml"
    shutil.copy(PAPER, copy)
    assert pointer(load_scenario(copy), (), instant=True) is None


def test_an_index_the_command_did_not_write_is_never_replaced(tmp_path, capsys):
    from crosscheck.cli import main

    (tmp_path / "index.html").write_text("my notes")
    code = main(["report", str(PAPER), str(OPENING), *QUICK, "--out", str(tmp_path)])
    assert code == 2
    assert "index.html" in capsys.readouterr().err
    assert (tmp_path / "index.html").read_text() == "my notes"
    assert not (tmp_path / "zhu_liu_2009").exists()  # refused before anything ran


def test_the_report_embeds_the_model_sections_it_cites(first_reports):
    root, _ = first_reports
    page = (root / "zhu_liu_2009_opening" / "index.html").read_text()
    assert 'href="#model-10.1"' in page and 'id="model-10.1"' in page
    assert 'href="#model-10.2"' in page and 'id="model-10.2"' in page
    assert 'id="model"' in page
    assert 'model.md"' not in page  # no link to the file itself (it breaks in a mailed page)
    paper = (root / "zhu_liu_2009" / "index.html").read_text()
    assert 'id="model-11"' in paper and 'href="#model-11"' in paper  # the errata it cites
    assert 'id="model-10"' not in paper  # only the sections this report cites


def test_the_opening_load_factor_is_explained_beside_pflanz(first_reports):
    root, _ = first_reports
    note = _facts(root / "zhu_liu_2009_opening")["opening load"]["note"]
    assert "Pflanz's estimate" in note
    assert "the apparent mass and the riser's elasticity" in note


# ----------------------------------------------------------------------------- messages
def test_a_missed_calibration_says_how_to_calibrate_again(tmp_path):
    from crosscheck.report.overview import key_facts
    from crosscheck.report.runner import BackendResult
    from crosscheck.scenario import load_scenario
    from crosscheck.trajectory import Trajectory

    committed = ROOT / "reports" / "zhu_liu_2009"
    results = {
        "lagrange": BackendResult("lagrange", "ok", Trajectory.from_csv(committed / "lagrange.csv"))
    }
    copy = tmp_path / "heavier.toml"
    copy.write_text(PAPER.read_text().replace("\nspeed = 85.0", "\nspeed = 90.0", 1))
    assert load_scenario(copy).design.speed == 90.0
    facts = key_facts(load_scenario(copy), results, "lagrange", None)
    fact = next(f for f in facts if f.label.startswith("speed at the design altitude"))
    assert "misses 90 m/s" in fact.note
    assert f"run `crosscheck calibrate {copy} --write` if the design point should hold" in fact.note
    overridden = load_scenario(PAPER, ["design.speed=90"])
    fact = next(f for f in key_facts(overridden, results, "lagrange", None) if "design" in f.label)
    assert "write the --set values into a copy" in fact.note


def test_regress_says_an_engine_change_once_and_which_backends_it_skipped(tmp_path, capsys):
    from crosscheck.backends import REGISTRY
    from crosscheck.cli import main

    reference = ROOT / "reports" / "reference"
    shutil.copy(reference / "tolerances.toml", tmp_path)
    names = ("steady_descent", "free_fall_vacuum")
    for name in names:
        (tmp_path / name).mkdir()
        shutil.copy(reference / name / "lagrange.csv", tmp_path / name)
        meta = json.loads((reference / name / "lagrange.json").read_text())
        meta["engine"] = "numba 0.0.1"  # written with another engine version
        (tmp_path / name / "lagrange.json").write_text(json.dumps(meta))
    files = [str(ROOT / "models" / "verification" / f"{n}.toml") for n in names]
    assert main(["regress", *files, "--reference", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count("engine numba 0.0.1 →") == 1
    assert "since the 2 references were written" in out
    others = [b for b in REGISTRY if b != "lagrange"]
    for b in others:
        assert f"skipped, no reference: {b} (all 2 scenarios)" in out


def test_csv_times_on_the_output_grid_carry_no_float_noise(tmp_path):
    import numpy as np
    import pandas as pd

    from crosscheck.trajectory import COLUMNS, Trajectory

    t = 61.0 + np.arange(400) * 0.01  # t0 + k·h: 61.009999999999998, ...
    t = np.append(t, 64.99123456789)  # an event's time, off the grid
    frame = pd.DataFrame({c: np.linspace(0.0, 1.0, t.size) for c in COLUMNS})
    frame["t"] = t
    path = Trajectory(frame, {}).to_csv(tmp_path / "run.csv")
    written = [line.split(",", 1)[0] for line in path.read_text().splitlines()[1:]]
    assert written[1] == "61.01" and written[-2] == "64.99"
    assert all(len(w.split(".")[1]) == 2 for w in written[:-1])
    assert written[-1] == repr(64.99123456789)  # kept exactly
    back = pd.read_csv(path)["t"].to_numpy()
    assert np.max(np.abs(back - t)) < 1e-9
