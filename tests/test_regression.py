"""Regression against the committed reference curves (reports/reference/), and its failures.

- unchanged runs pass on every backend that has references;
- a 1% change of the drag area or of the riser length fails and names the channels moved;
- ``--update`` round-trips, and records the metadata;
- a bad reference (corrupt, missing, missing columns, truncated to fewer rows or a shorter
  span than its metadata records, no or too short an overlap) is a clear one-line error with
  exit status 2, never a pass; a hand-made reference without the recorded extent still works;
- the pytest-facing API fails with the same readable table.
"""

from __future__ import annotations

import functools
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from crosscheck.backends import get_backend
from crosscheck.cli import main
from crosscheck.regression.check import check_reference
from crosscheck.regression.references import (
    ReferenceStoreError,
    read_reference,
    stored_backends,
)
from crosscheck.regression.tolerance_file import parse_tolerances, read_tolerances
from crosscheck.scenario import load_scenario
from crosscheck.testing import assert_matches_reference, assert_trajectory_matches

from .conftest import PAPER, ROOT, VERIFICATION

REFERENCE = ROOT / "reports" / "reference"
SCENARIOS = {
    load_scenario(p).meta.name: p
    for p in [
        PAPER,
        *sorted(PAPER.parent.glob("zhu_liu_2009_*.toml")),
        *sorted(VERIFICATION.glob("*.toml")),
    ]
}
STORED = [(name, b) for name in SCENARIOS for b in stored_backends(REFERENCE, name)]
FAST_BACKENDS = ("lagrange", "newton", "point-mass")
AREA_1PCT = "parachute.reference_area=0.06262"  # 0.062 × 1.01
RISER_1PCT = "riser.length=1.01"  # 1.0 × 1.01


@functools.cache
def _run(name: str, backend: str, *overrides: str):
    """A run at the reference's output step (cached: each backend compiles once)."""
    step = read_reference(REFERENCE, name, backend).output_step
    scenario = load_scenario(SCENARIOS[name], [f"simulation.output_step={step!r}", *overrides])
    return get_backend(backend).run(scenario)


def _verdict(name: str, backend: str, *overrides: str):
    reference = read_reference(REFERENCE, name, backend)
    return check_reference(
        _run(name, backend, *overrides), reference, read_tolerances(REFERENCE), name
    )


# ----------------------------------------------------------------------------- committed
def test_the_paper_case_and_every_verification_case_have_references_for_the_fast_backends():
    from crosscheck.backends import REGISTRY
    from crosscheck.backends.base import required_capabilities

    for name, path in SCENARIOS.items():
        need = required_capabilities(load_scenario(path))
        applicable = {b for b in FAST_BACKENDS if need in REGISTRY[b].capabilities}
        assert applicable <= set(stored_backends(REFERENCE, name)), name
    meta = read_reference(REFERENCE, "zhu_liu_2009", "lagrange").meta
    assert meta["output_step"] == read_tolerances(REFERENCE).output_step == 0.05
    assert (
        meta["scenario"]["digest"] == load_scenario(PAPER, ["simulation.output_step=0.05"]).digest()
    )
    assert meta["engine"].startswith("numba") and meta["crosscheck_version"] and meta["date"]


@pytest.mark.parametrize(("name", "backend"), STORED, ids=[f"{n}-{b}" for n, b in STORED])
def test_unchanged_run_passes(name, backend):
    verdict = _verdict(name, backend)
    assert verdict.passed, verdict.table()
    # not vacuous: the positions, the speed, and (where modelled) the attitude and tension
    checked = {c.channel for c in verdict.checks}
    assert {"position", "x_b", "y_b", "v_b"} <= checked
    stored = read_reference(REFERENCE, name, backend).channels
    if "tension" in stored:
        assert {"tension", "phi_p", "phi_b"} <= checked
    if "z_b" in stored:  # a spatial reference: the out-of-plane position, and with an
        assert {"z_b", "z_p", "vz_b"} <= checked  # attitude, the axes and the spin's rates
        if "tension" in stored:
            assert {"ez_p", "ez_c", "ez_b", "omega_x_b", "omega_y_b", "omega_z_b"} <= checked
    assert verdict.t_end - verdict.t_start > 0.9 * (
        _run(name, backend).t[-1] - _run(name, backend).t[0]
    )


# ----------------------------------------------------------------------------- catches changes
PAPER_BACKENDS = stored_backends(REFERENCE, "zhu_liu_2009")


@pytest.mark.parametrize("backend", PAPER_BACKENDS)
def test_one_percent_drag_area_fails_and_names_the_channels(backend):
    verdict = _verdict("zhu_liu_2009", backend, AREA_1PCT)
    assert not verdict.passed
    # the canopy's drag sets the descent speed: speed and position move, by far
    assert {"position", "y_b", "v_b"} <= set(verdict.failed_channels)
    v_b = next(c for c in verdict.checks if c.channel == "v_b" and c.metric == "max_abs")
    assert v_b.ratio > 1000
    assert "digest" in " ".join(verdict.notes)  # and it says the scenario is not the same


@pytest.mark.parametrize("backend", PAPER_BACKENDS)
def test_one_percent_riser_length_fails_and_names_the_channels(backend):
    verdict = _verdict("zhu_liu_2009", backend, RISER_1PCT)
    assert not verdict.passed
    # the canopy hangs 1 cm further from the projectile: P's position moves at least
    assert "y_p" in verdict.failed_channels
    if "tension" in read_reference(REFERENCE, "zhu_liu_2009", backend).channels:
        # and in the multibody backends the projectile's path and the tension move too
        assert {"position", "tension"} <= set(verdict.failed_channels)


SPATIAL = "zhu_liu_2009_crosswind"


@pytest.mark.parametrize("name", [SPATIAL, f"{SPATIAL}_opening"])
def test_the_spatial_cases_have_references_of_two_formulations(name):
    """newton (Newton–Euler, quaternions) and symbolic (Kane, minimal coordinates), each with
    the spatial channels: a change to the shared spatial physics moves both."""
    assert {"newton", "symbolic"} <= set(stored_backends(REFERENCE, name))
    for backend in ("newton", "symbolic"):
        channels = read_reference(REFERENCE, name, backend).channels
        assert {"z_b", "ez_b", "omega_x_b"} <= set(channels), backend


def test_one_percent_more_spin_fails_on_the_spin_and_the_projectiles_axis():
    verdict = _verdict(SPATIAL, "newton", "projectile.spin_rate=19.0385")  # 18.85 × 1.01
    assert not verdict.passed
    assert {"omega_x_b", "omega_y_b", "omega_z_b", "ez_b"} <= set(verdict.failed_channels)
    # the trajectory hardly moves: without the spatial channels the change would pass
    assert not {"position", "x_b", "y_b", "z_b", "tension"} & set(verdict.failed_channels)


def test_a_crosswind_one_degree_off_fails_on_the_cross_range():
    verdict = _verdict(SPATIAL, "point-mass", "wind.direction_deg=91.0")
    assert not verdict.passed
    assert {"position", "z_b", "vz_b"} <= set(verdict.failed_channels)


def test_the_command_prints_the_table_and_exits_1_on_a_change(capsys):
    code = main(
        [
            "regress",
            str(PAPER),
            "--reference",
            str(REFERENCE),
            "--backends",
            "lagrange",
            "--set",
            AREA_1PCT,
        ]
    )
    out = capsys.readouterr().out
    assert code == 1
    assert "zhu_liu_2009 / lagrange: FAIL" in out
    row = next(line.split() for line in out.splitlines() if line.split()[:1] == ["v_b"])
    assert row[1] == "max_abs" and row[-1] == "FAIL" and float(row[2]) > 0.1
    assert float(row[3]) == 1e-5 and 61 < float(row[-2]) < 82  # tolerance, t of the worst
    assert "regress: 0 passed, 1 failed" in out


# ----------------------------------------------------------------------------- --update
def _store(tmp_path, *scenarios: str):
    root = tmp_path / "ref"
    root.mkdir()
    shutil.copy(REFERENCE / "tolerances.toml", root)
    for name in scenarios:
        shutil.copytree(REFERENCE / name, root / name)
    return root


def test_update_round_trips(tmp_path, capsys):
    root = _store(tmp_path)
    args = [str(PAPER), "--reference", str(root), "--backends", "lagrange"]
    assert main(["regress", *args, "--update"]) == 0
    assert "new reference" in capsys.readouterr().out
    assert main(["regress", *args]) == 0
    assert "zhu_liu_2009 / lagrange: pass" in capsys.readouterr().out
    # update from a changed model: it says what moved and by how much, then that passes...
    assert main(["regress", *args, "--update", "--set", RISER_1PCT]) == 0
    out = capsys.readouterr().out
    assert "scenario digest:" in out
    y_p = next(line for line in out.splitlines() if line.strip().startswith("y_p: max |Δ|"))
    assert 0.005 < float(y_p.split("=")[1].split()[0]) < 0.02  # ~1 cm
    assert main(["regress", *args, "--set", RISER_1PCT]) == 0
    capsys.readouterr()
    # ... and the unchanged model no longer does
    assert main(["regress", *args]) == 1
    meta = json.loads((root / "zhu_liu_2009" / "lagrange.json").read_text())
    assert (
        meta["scenario"]["digest"]
        == load_scenario(PAPER, ["simulation.output_step=0.05", RISER_1PCT]).digest()
    )
    assert meta["backend"] == "lagrange" and meta["output_step"] == 0.05
    assert {"engine", "crosscheck_version", "date", "channels"} <= set(meta)


def test_update_of_an_unchanged_model_reports_no_change(tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    args = [str(VERIFICATION / "steady_descent.toml"), "--reference", str(root)]
    assert main(["regress", *args, "--update", "--backends", "lagrange"]) == 0
    capsys.readouterr()  # the stored reference may come from an older revision
    assert main(["regress", *args, "--update", "--backends", "lagrange"]) == 0
    assert "curves unchanged" in capsys.readouterr().out
    assert main(["regress", *args]) == 0  # every stored backend


# ----------------------------------------------------------------------------- bad references
def _corrupt_csv(folder):
    (folder / "lagrange.csv").write_bytes(b"t,x_b\n0,\x00\x81garbage,,,\n1,2,3,4,5\n")


def _non_numeric(folder):
    lines = (folder / "lagrange.csv").read_text().splitlines()
    fields = lines[4].split(",")
    fields[1] = "fast"  # x_b of one row
    lines[4] = ",".join(fields)
    (folder / "lagrange.csv").write_text("\n".join(lines) + "\n")


def _truncated(folder):
    text = (folder / "lagrange.csv").read_text()
    (folder / "lagrange.csv").write_text(text[: len(text) // 2].rsplit(",", 3)[0] + "\n")


def _corrupt_json(folder):
    (folder / "lagrange.json").write_text('{"channels": ["x_b",')


def _drop_csv(folder):
    (folder / "lagrange.csv").unlink()


def _drop_json(folder):
    (folder / "lagrange.json").unlink()


def _drop_column(folder):
    pd.read_csv(folder / "lagrange.csv").drop(columns="tension").to_csv(
        folder / "lagrange.csv", index=False
    )


def _shift(seconds):
    """A whole, consistent reference at other times (its metadata moved with it)."""

    def mutate(folder):
        df = pd.read_csv(folder / "lagrange.csv")
        df["t"] += seconds
        df.to_csv(folder / "lagrange.csv", index=False)
        meta = json.loads((folder / "lagrange.json").read_text())
        meta["t_start"], meta["t_end"] = float(df["t"].iloc[0]), float(df["t"].iloc[-1])
        (folder / "lagrange.json").write_text(json.dumps(meta))

    return mutate


def _keep_rows(rows: slice):
    """Whole rows cut off: a well-formed CSV, but not the one the metadata describes."""

    def mutate(folder):
        lines = (folder / "lagrange.csv").read_text().splitlines()
        (folder / "lagrange.csv").write_text("\n".join([lines[0], *lines[1:][rows]]) + "\n")

    return mutate


def _shift_last_row(folder):
    """Same rows, but the last time moved by 1e-6 s (above the 1e-9 relative tolerance)."""
    df = pd.read_csv(folder / "lagrange.csv")
    df.loc[df.index[-1], "t"] += 1e-6
    df.to_csv(folder / "lagrange.csv", index=False)


BAD = {
    "corrupt csv": (_corrupt_csv, "lagrange.csv: corrupt"),
    "non-numeric value": (_non_numeric, "lagrange.csv: corrupt CSV (non-numeric"),
    "truncated csv": (_truncated, "lagrange.csv: corrupt"),
    "first 8 rows only": (
        _keep_rows(slice(None, 8)),
        "lagrange.csv: corrupt CSV (truncated "
        "or altered: 8 rows, t = 0 … 0.35 s; the metadata records 139 rows",
    ),
    "last 8 rows only": (
        _keep_rows(slice(-8, None)),
        "lagrange.csv: corrupt CSV (truncated "
        "or altered: 8 rows, t = 6.55 … 6.88283 s; the metadata records 139",
    ),
    "last row altered": (_shift_last_row, "the metadata records 139 rows, t = 0 … 6.88283 s"),
    "corrupt json": (_corrupt_json, "lagrange.json: corrupt JSON"),
    "missing csv": (_drop_csv, "lagrange.csv: reference curve not found"),
    "missing json": (_drop_json, "lagrange.json: reference metadata not found"),
    "missing column": (_drop_column, "missing columns: tension"),
    "no overlap": (_shift(100.0), "time overlap too short"),
    "short overlap": (_shift(5.0), "of the reference span, less than the required 90%"),
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_reference_is_a_one_line_error_never_a_pass(case, tmp_path, capsys):
    mutate, message = BAD[case]
    root = _store(tmp_path, "steady_descent")
    mutate(root / "steady_descent")
    code = main(
        [
            "regress",
            str(VERIFICATION / "steady_descent.toml"),
            "--reference",
            str(root),
            "--backends",
            "lagrange",
        ]
    )
    captured = capsys.readouterr()
    assert code == 2
    assert len(captured.err.strip().splitlines()) == 1 and message in captured.err
    assert "pass" not in captured.out


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (None, "tolerance file not found"),
        ("[default]\nv_b = { max_abs = ", "malformed TOML"),
        ("[default]\nv_bb = { max_abs = 1 }", "default.v_bb = <table>: unknown channel"),
        ("[default]\nv_b = { maxabs = 1 }", "default.v_b.maxabs = 1: unknown metric"),
        ("[default]\nv_b = { max_abs = -1 }", "must not be negative"),
        ("[defaults]\nv_b = { max_abs = 1 }", "defaults = <table>: unknown key"),
        ("[default]\nphi_p = { max_abs = 1 }", "none of its channels"),
    ],
)
def test_a_bad_tolerance_file_is_a_one_line_error(text, message, tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    if text is None:
        (root / "tolerances.toml").unlink()
    else:
        (root / "tolerances.toml").write_text(text)
        if message == "none of its channels":  # a valid file that checks nothing here
            meta = json.loads((root / "steady_descent" / "lagrange.json").read_text())
            meta["channels"] = ["v_b"]
            (root / "steady_descent" / "lagrange.json").write_text(json.dumps(meta))
    code = main(
        [
            "regress",
            str(VERIFICATION / "steady_descent.toml"),
            "--reference",
            str(root),
            "--backends",
            "lagrange",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err


def test_no_references_and_unknown_backend_are_usage_errors(tmp_path, capsys):
    root = _store(tmp_path)
    assert main(["regress", str(PAPER), "--reference", str(root)]) == 2
    assert "no references for scenario 'zhu_liu_2009'" in capsys.readouterr().err
    assert main(["regress", str(PAPER), "--reference", str(REFERENCE), "--backends", "nope"]) == 2
    assert "unknown backend 'nope'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- tolerance file
def test_tolerances_resolve_default_backend_scenario_and_drop():
    table = parse_tolerances(
        {
            "default": {"v_b": {"max_abs": 1.0}, "tension": {"max_abs": 2.0}},
            "backend": {"b": {"tension": {"max_abs": 3.0, "nrms": 0.1}}},
            "scenario": {"s": {"v_b": {"rms": 0.5}, "backend": {"b": {"v_b": False}}}},
        }
    )
    assert table.resolve("other", "a") == {"v_b": {"max_abs": 1.0}, "tension": {"max_abs": 2.0}}
    assert table.resolve("other", "b")["tension"] == {"max_abs": 3.0, "nrms": 0.1}
    assert table.resolve("s", "a")["v_b"] == {"max_abs": 1.0, "rms": 0.5}
    assert "v_b" not in table.resolve("s", "b")
    committed = read_tolerances(REFERENCE)
    assert committed.resolve("zhu_liu_2009", "pymunk")["tension"] == {"max_abs": 3e-4, "nrms": 3e-8}
    assert committed.resolve("steady_descent", "lagrange")["tension"] == {"max_abs": 1e-4}


# ----------------------------------------------------------------------------- pytest API
def test_assert_trajectory_matches_fails_with_the_readable_table():
    reference = read_reference(REFERENCE, "zhu_liu_2009", "lagrange").frame
    tolerances = {"position": 1e-4, "v_b": {"max_abs": 1e-5, "rms": 1e-6}, "tension": 1e-4}
    verdict = assert_trajectory_matches(_run("zhu_liu_2009", "lagrange"), reference, tolerances)
    assert verdict.passed and len(verdict.checks) == 4
    with pytest.raises(AssertionError) as info:
        assert_trajectory_matches(
            _run("zhu_liu_2009", "lagrange", AREA_1PCT), reference, tolerances
        )
    text = str(info.value)
    assert "FAIL, 4 of 4 checks" in text and "moved: position, v_b, tension" in text
    header = text.splitlines()[1].split()
    assert header[:4] == ["channel", "metric", "value", "tolerance"] and "t_worst" in header


def test_a_digitised_curve_is_compared_on_its_own_points(tmp_path):
    """30 points of v_b over part of the descent, as read off a figure (±0.05 m/s)."""
    run = _run("zhu_liu_2009", "lagrange")
    t = np.linspace(64.0, 76.0, 30)
    rng = np.random.default_rng(7)
    v = np.interp(t, run.t, run["v_b"]) + rng.uniform(-0.05, 0.05, t.size)
    path = tmp_path / "figure.csv"
    pd.DataFrame({"t": t, "v_b": v}).to_csv(path, index=False)
    verdict = assert_trajectory_matches(run, path, {"v_b": 0.1})
    assert verdict.checks[0].value < 0.05 and verdict.t_start == 64.0
    with pytest.raises(AssertionError, match="v_b"):  # a 1% larger canopy: 0.6 m/s slower
        assert_trajectory_matches(_run("zhu_liu_2009", "lagrange", AREA_1PCT), path, {"v_b": 0.1})
    late = pd.DataFrame({"t": t + 16.0, "v_b": v})  # 80…92 s: the run ends at 81.5 s
    with pytest.raises(AssertionError, match="cannot compare: .*time overlap too short"):
        assert_trajectory_matches(run, late, {"v_b": 0.1})
    with pytest.raises(AssertionError, match="cannot compare: .*missing columns: tension"):
        assert_trajectory_matches(run, path, {"tension": 1.0})
    with pytest.raises(AssertionError, match="cannot compare: .*not found"):
        assert_trajectory_matches(run, tmp_path / "nope.csv", {"v_b": 0.1})


def test_assert_matches_reference_uses_the_store_at_any_output_step():
    scenario = load_scenario(VERIFICATION / "steady_descent.toml")  # 0.01 s, the file's own
    run = get_backend("lagrange").run(scenario)
    verdict = assert_matches_reference(run, REFERENCE)
    assert verdict.passed and len(verdict.checks) >= 10
    slower = get_backend("lagrange").run(scenario.replace(**{"parachute.reference_area": 0.06262}))
    with pytest.raises(AssertionError, match="steady_descent / lagrange: FAIL"):
        assert_matches_reference(slower, REFERENCE)


def test_regression_result_types_have_names_of_their_own():
    # issue 10: report.metrics has a Check and a Verdict of its own; these must not collide
    import crosscheck.regression.check as check

    assert {"ChannelCheck", "RegressionVerdict"} <= set(check.__all__)
    assert not hasattr(check, "Check") and not hasattr(check, "Verdict")
    verdict = assert_trajectory_matches(
        _run("zhu_liu_2009", "lagrange"), _run("zhu_liu_2009", "lagrange"), {"v_b": 0.0}
    )
    assert isinstance(verdict, check.RegressionVerdict)
    assert isinstance(verdict.checks[0], check.ChannelCheck)


def test_read_reference_rejects_a_mislabelled_backend(tmp_path):
    root = _store(tmp_path, "steady_descent")
    shutil.copy(root / "steady_descent" / "newton.json", root / "steady_descent" / "lagrange.json")
    with pytest.raises(ReferenceStoreError, match="written for backend 'newton'"):
        read_reference(root, "steady_descent", "lagrange")


def test_the_recorded_extent_is_checked_only_when_recorded(tmp_path, capsys):
    """An intact reference passes; without rows/t_start/t_end (made by hand) nothing is checked."""
    root = _store(tmp_path, "steady_descent")
    args = [
        "regress",
        str(VERIFICATION / "steady_descent.toml"),
        "--reference",
        str(root),
        "--backends",
        "lagrange",
    ]
    assert main(args) == 0
    assert "steady_descent / lagrange: pass" in capsys.readouterr().out
    folder = root / "steady_descent"
    reference = read_reference(root, "steady_descent", "lagrange")
    # rounding of t far below 1e-9 of the span is accepted
    df = pd.read_csv(folder / "lagrange.csv")
    df.loc[df.index[-1], "t"] *= 1 + 1e-12
    df.to_csv(folder / "lagrange.csv", index=False)
    assert len(read_reference(root, "steady_descent", "lagrange").frame) == 139
    # a hand-made reference: only the channels, and a CSV of part of the descent
    (folder / "lagrange.json").write_text(json.dumps({"channels": ["v_b", "y_b"]}))
    reference.frame[["t", "v_b", "y_b"]].iloc[:100].to_csv(folder / "lagrange.csv", index=False)
    hand_made = read_reference(root, "steady_descent", "lagrange")
    assert len(hand_made.frame) == 100 and hand_made.channels == ["v_b", "y_b"]
    assert main(args) == 0
    assert "steady_descent / lagrange: pass" in capsys.readouterr().out
    # --update does not overwrite it unless told to
    assert main([*args, "--update"]) == 2
    assert "not written by crosscheck" in capsys.readouterr().err
    assert len(read_reference(root, "steady_descent", "lagrange").frame) == 100
    assert main([*args, "--update", "--force"]) == 0
    assert len(read_reference(root, "steady_descent", "lagrange").frame) == 139
    capsys.readouterr()
    (folder / "lagrange.json").write_text(json.dumps({"channels": ["v_b", "y_b"]}))
    reference.frame[["t", "v_b", "y_b"]].iloc[:100].to_csv(folder / "lagrange.csv", index=False)
    # keys of the wrong type are an error of the metadata file
    (folder / "lagrange.json").write_text(json.dumps({"channels": ["v_b"], "rows": "139"}))
    with pytest.raises(ReferenceStoreError, match=r"lagrange\.json: rows = '139'"):
        read_reference(root, "steady_descent", "lagrange")


# ----------------------------------------------------------------------------- issue 16, 17
STEADY = VERIFICATION / "steady_descent.toml"


def _regress(root, *extra):
    return main(["regress", str(STEADY), "--reference", str(root), *extra])


def test_backends_are_comma_separated_and_the_old_form_is_refused(tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    assert _regress(root, "--backends", "lagrange,newton") == 0
    out = capsys.readouterr().out
    assert "steady_descent / lagrange: pass" in out and "steady_descent / newton: pass" in out
    assert "regress: 2 passed" in out
    # the space-separated form took 'newton' for a scenario file
    assert _regress(root, "--backends", "lagrange", "newton") == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "comma-separated" in err and "--backends lagrange,newton" in err
    assert main(["regress", str(STEADY), "newton", "--reference", str(root)]) == 2
    assert "'newton' is a backend name, not a scenario file" in capsys.readouterr().err
    assert _regress(root, "--backends", "lagrange,,newton") == 2
    assert "an empty name" in capsys.readouterr().err


@pytest.mark.parametrize("damage", [_drop_json, _corrupt_json])
def test_update_does_not_bypass_force_for_an_unreadable_reference(damage, tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    folder = root / "steady_descent"
    (folder / "lagrange.json").write_text(json.dumps({"channels": ["v_b"]}))  # hand-made
    damage(folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert _regress(root, "--backends", "lagrange", "--update") == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "add --force" in err
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert _regress(root, "--backends", "lagrange", "--update", "--force") == 0
    assert "replaced an unusable reference" in capsys.readouterr().out


def test_a_truncated_reference_without_its_extent_keys_is_refused(tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    folder = root / "steady_descent"
    _keep_rows(slice(None, 100))(folder)
    meta = json.loads((folder / "lagrange.json").read_text())
    for key in ("rows", "t_start", "t_end"):
        del meta[key]
    (folder / "lagrange.json").write_text(json.dumps(meta))
    assert _regress(root, "--backends", "lagrange") == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "written by crosscheck but without rows, t_start, t_end" in err


def test_a_reference_output_step_that_gives_no_valid_run_is_the_references_error(tmp_path, capsys):
    root = _store(tmp_path, "steady_descent")
    side = root / "steady_descent" / "lagrange.json"
    meta = json.loads(side.read_text())
    meta["output_step"] = 1e-12
    side.write_text(json.dumps(meta))
    assert _regress(root, "--backends", "lagrange") == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "lagrange.json: output_step = 1e-12" in err and "--set" not in err


@pytest.mark.parametrize("name", ["../victim", "/tmp/victim", "", "a/../../victim"])
def test_a_name_that_leads_outside_the_store_is_refused(name, tmp_path):
    import dataclasses

    from crosscheck.regression.references import scenario_directory, write_reference

    root = _store(tmp_path, "steady_descent")
    with pytest.raises(ReferenceStoreError, match="scenario name"):
        scenario_directory(root, name)
    with pytest.raises(ReferenceStoreError, match="scenario name"):
        stored_backends(root, name)
    # names are slugs once loaded; a scenario object built around that still cannot escape
    scenario = load_scenario(STEADY)
    bad = dataclasses.replace(scenario, meta=dataclasses.replace(scenario.meta, name=name))
    with pytest.raises(ReferenceStoreError, match="scenario name"):
        write_reference(root, bad, _run("steady_descent", "lagrange"), ["v_b"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref"]


def test_a_symlinked_scenario_folder_that_leads_outside_is_refused(tmp_path, capsys):
    root = _store(tmp_path)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (root / "steady_descent").symlink_to(outside)
    assert _regress(root, "--backends", "lagrange", "--update") == 2
    assert "would lie outside" in capsys.readouterr().err
    assert list(outside.iterdir()) == []
