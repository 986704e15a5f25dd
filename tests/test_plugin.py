"""The pytest plugin (crosscheck/pytest_plugin.py), used as a user would use it.

A user's test suite is written into a temporary directory and run with pytester (in this
process, so that the backends' kernels are loaded once): it fails on first use and writes
its references, passes once they exist, fails with the readable table on a changed curve
(the parachute's area 1 % larger), rewrites them with ``--crosscheck-update``, and turns a
user's mistakes into one-line failures.  The runs are the paper's case stopped at 1400 m
(0.47 s of descent) with the point-mass and lagrange backends.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pandas as pd
import pytest

# pytester's in-process runs drop the modules they imported when they end: imported here first,
# crosscheck's modules (and the kernels they load) stay one set for every run of the suite
import crosscheck
import crosscheck.pytest_plugin
import crosscheck.regression.check
import crosscheck.regression.references
import crosscheck.regression.session
import crosscheck.regression.tolerance_file
from crosscheck.backends import get_backend

from .conftest import PAPER

pytest_plugins = ["pytester"]

#: the user's test module: one scenario, the area taken from the environment (to change it)
USER_TESTS = f"""
    import os

    import crosscheck

    AREA = float(os.environ.get("USER_AREA", "0.062"))


    def descent(backend):
        scenario = crosscheck.load_scenario({str(PAPER)!r})
        scenario = scenario.replace(**{{
            "simulation.stop_altitude": 1400.0,
            "parachute.reference_area": AREA,
        }})
        return crosscheck.run(scenario, backend)


    def test_lagrange(crosscheck_regression):
        crosscheck_regression.check(descent("lagrange"), "paper_case")


    def test_point_mass(crosscheck_regression):
        verdict = crosscheck_regression.check(
            descent("point-mass"), tolerances={{"v_b": 1e-6, "position": {{"max_abs": 1e-5}}}}
        )
        assert verdict is None or verdict.passed
"""


@pytest.fixture(scope="module")
def _loaded():
    """One descent of each backend, so that their modules and kernels are loaded here."""
    short = crosscheck.load_scenario(PAPER).replace(**{"simulation.stop_altitude": 1400.0})
    for backend in ("lagrange", "point-mass"):
        get_backend(backend).run(short)


@pytest.fixture
def suite(pytester, monkeypatch, _loaded):
    """The user's suite in a temporary directory, the plugin loaded from its entry point."""
    monkeypatch.delenv("USER_AREA", raising=False)
    monkeypatch.delenv("PYTEST_ADDOPTS", raising=False)
    pytester.makepyfile(test_descent=textwrap.dedent(USER_TESTS))
    return pytester


def test_a_users_suite_writes_then_passes_then_fails_on_a_changed_curve_and_updates(
    suite, monkeypatch
):
    store = suite.path / "test_descent"
    lagrange = store / "paper_case" / "lagrange.csv"
    point_mass = store / "test_point_mass" / "point-mass.csv"

    # first use: the references are written and the tests fail, saying so
    first = suite.runpytest("-p", "no:cacheprovider")
    first.assert_outcomes(failed=2)
    first.stdout.fnmatch_lines(["*no reference yet: wrote test_descent/paper_case/lagrange.csv*"])
    assert lagrange.is_file() and point_mass.is_file()
    meta = json.loads(lagrange.with_suffix(".json").read_text())
    assert meta["backend"] == "lagrange" and meta["scenario"]["source"] == str(PAPER)
    # the channels the tolerances name: the defaults (position as x_b, y_b) for lagrange, the
    # test's own for the point mass; the point mass's tension (not modelled) is left out
    assert meta["channels"] == ["x_b", "y_b", "v_b", "v_p", "tension"]
    assert list(pd.read_csv(point_mass).columns) == ["t", "v_b", "x_b", "y_b"]
    written = lagrange.read_bytes()

    # the references exist: an unchanged run passes, and nothing is rewritten
    suite.runpytest().assert_outcomes(passed=2)
    suite.runpytest("--crosscheck-update").assert_outcomes(passed=2)
    assert lagrange.read_bytes() == written

    # a changed curve fails with the table, naming the channels that moved
    monkeypatch.setenv("USER_AREA", str(0.062 * 1.01))
    changed = suite.runpytest()
    changed.assert_outcomes(failed=2)
    changed.stdout.fnmatch_lines(
        [
            "*paper_case / lagrange: FAIL, 4 of 4 checks*moved: position, v_b, v_p, tension",
            "*channel*metric*value*tolerance*",
            "*note: the scenario differs from the reference's (digest*",
            "*--crosscheck-update rewrites it*",
        ]
    )
    assert "Traceback" not in changed.stdout.str()
    assert "not checked" not in changed.stdout.str()  # x_b, y_b are checked as position
    assert lagrange.read_bytes() == written  # a failure rewrites nothing

    # --crosscheck-update rewrites them (and fails, listing what changed); then they pass
    update = suite.runpytest("--crosscheck-update")
    update.assert_outcomes(failed=2)
    update.stdout.fnmatch_lines(
        [
            "*--crosscheck-update: rewrote test_descent/paper_case/lagrange.csv:",
            "*scenario digest: * → *",
            "*tension: max |Δ| = * (* × its max_abs tolerance)",
        ]
    )
    assert lagrange.read_bytes() != written
    suite.runpytest().assert_outcomes(passed=2)


def test_tolerances_from_a_file_and_a_channel_added_since(suite, monkeypatch):
    """``--crosscheck-tolerances FILE`` replaces the defaults; a reference that lacks a
    channel the tolerances now name fails (and says how to rewrite it)."""
    suite.makefile(".toml", loose="[default]\nv_b = { max_abs = 1.0 }\n")
    suite.runpytest("-k", "lagrange", "--crosscheck-tolerances", "loose.toml")
    meta = json.loads((suite.path / "test_descent/paper_case/lagrange.json").read_text())
    assert meta["channels"] == ["v_b"]
    # a 1 % larger area moves v_b 0.45 m/s: within this file's 1 m/s
    monkeypatch.setenv("USER_AREA", str(0.062 * 1.01))
    loose = suite.runpytest("-k", "lagrange", "--crosscheck-tolerances", "loose.toml")
    loose.assert_outcomes(passed=1)
    # the default tolerances name position and tension too, which this reference lacks
    monkeypatch.delenv("USER_AREA")
    strict = suite.runpytest("-k", "lagrange")
    strict.assert_outcomes(failed=1)
    strict.stdout.fnmatch_lines(
        ["*lagrange.csv lacks the channels x_b, y_b, v_p, tension that the tolerances name*"]
    )


MISTAKES = {
    "not_a_trajectory": (
        "crosscheck_regression.check(descent('point-mass').to_frame(), 'x')",
        "*crosscheck_regression.check: expected a crosscheck.Trajectory (what crosscheck.run "
        "returns), got DataFrame",
    ),
    "a_path_for_a_name": (
        "crosscheck_regression.check(descent('point-mass'), '../elsewhere')",
        "*name = '../elsewhere': expected a plain file name (a folder of test_mistake)",
    ),
    "an_unknown_channel": (
        "crosscheck_regression.check(descent('point-mass'), 'x', tolerances={'vb': 1e-3})",
        "*crosscheck_regression: crosscheck_regression.check(tolerances=...): vb = *: "
        "unknown channel",
    ),
    "an_unknown_metric": (
        "crosscheck_regression.check(descent('point-mass'), 'x', tolerances={'v_b': {'max': 1}})",
        "*v_b.max = 1: unknown metric (known: *",
    ),
    "a_channel_the_run_lacks": (
        "crosscheck_regression.check(descent('point-mass'), 'x', tolerances={'z_b': 1.0})",
        "*: the tolerances name only z_b, of the other model: this planar run has none",
    ),
}


@pytest.mark.parametrize("mistake", MISTAKES)
def test_a_users_mistake_is_one_line(pytester, mistake, _loaded):
    call, line = MISTAKES[mistake]
    pytester.makepyfile(
        test_mistake=textwrap.dedent(USER_TESTS.split("def test_lagrange")[0])
        + f"\n\ndef test_it(crosscheck_regression):\n    {call}\n"
    )
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines([line])
    text = result.stdout.str()
    assert "Traceback" not in text and "During handling" not in text
    failure = text.split("_ test_it _")[1].split("=====")[0].strip().strip("_").strip()
    assert len(failure.splitlines()) == 1, failure
    assert not (pytester.path / "test_mistake").exists()  # nothing written


def test_a_corrupt_reference_is_one_line_and_update_replaces_it(suite):
    suite.runpytest("-k", "point_mass")
    csv = suite.path / "test_descent/test_point_mass/point-mass.csv"
    csv.write_text("\n".join(csv.read_text().splitlines()[:-5]) + "\n")  # truncated
    broken = suite.runpytest("-k", "point_mass")
    broken.assert_outcomes(failed=1)
    broken.stdout.fnmatch_lines(
        [
            "crosscheck_regression: test_descent/test_point_mass/point-mass.csv: corrupt CSV "
            "(truncated or altered: *) (rewrite it with --crosscheck-update)"
        ]
    )
    fixed = suite.runpytest("-k", "point_mass", "--crosscheck-update")
    fixed.assert_outcomes(failed=1)
    fixed.stdout.fnmatch_lines(["*rewrote*", "*replaced an unusable reference: *corrupt CSV*"])
    suite.runpytest("-k", "point_mass").assert_outcomes(passed=1)


def test_loading_the_plugin_imports_nothing_heavy():
    """pytest loads the plugin at every start: it must not bring numpy, pandas or numba."""
    code = (
        "import sys, crosscheck.pytest_plugin; "
        "print(sorted(m for m in ('numpy', 'pandas', 'numba', 'scipy', 'crosscheck.trajectory', "
        "'crosscheck.regression.check') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_entry_point_names_the_plugin():
    from importlib.metadata import entry_points

    found = {e.name: e.value for e in entry_points(group="pytest11")}
    assert found.get("crosscheck") == "crosscheck.pytest_plugin"


def test_a_parametrized_tests_own_name_is_its_folder(pytester, _loaded):
    """Without a name the test's is used: a parametrized test's id, with a path's '/' made
    '_', so that each case keeps its own reference."""
    header = textwrap.dedent(USER_TESTS.split("def test_lagrange")[0])
    pytester.makepyfile(
        test_ids="import pytest\n"
        + header
        + textwrap.dedent(
            """
            @pytest.mark.parametrize("backend", ["point-mass", "lagrange"], ids=["a/b", "c"])
            def test_it(crosscheck_regression, backend):
                crosscheck_regression.check(descent(backend))
            """
        )
    )
    pytester.runpytest().assert_outcomes(failed=2)
    assert (pytester.path / "test_ids" / "test_it[a_b]" / "point-mass.csv").is_file()
    assert (pytester.path / "test_ids" / "test_it[c]" / "lagrange.csv").is_file()
    pytester.runpytest().assert_outcomes(passed=2)
