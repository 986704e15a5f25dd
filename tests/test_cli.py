"""The command line: run, backends, errata, calibrate."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pandas as pd
import pytest

from crosscheck.cli import main
from crosscheck.trajectory import COLUMNS

from .conftest import PAPER, VERIFICATION


def test_run_writes_csv_with_the_model_columns_in_order_and_json(tmp_path, capsys):
    code = main(
        [
            "run",
            str(VERIFICATION / "steady_descent.toml"),
            "--backend",
            "lagrange",
            "--out",
            str(tmp_path),
            "--set",
            "simulation.output_step=0.05",
        ]
    )
    assert code == 0
    df = pd.read_csv(tmp_path / "lagrange.csv")
    assert list(df.columns[: len(COLUMNS)]) == list(COLUMNS)
    assert {"energy", "energy_residual", "transverse_force"} <= set(df.columns)
    meta = json.loads((tmp_path / "lagrange.json").read_text())
    assert meta["backend"] == "lagrange" and meta["status"] == "ok"
    assert meta["engine"].startswith("numba")
    assert meta["settings"]["rtol"] > 0 and meta["wall_time"] > 0
    assert {"deployment", "stop"} <= set(meta["events"])
    assert isinstance(meta["warnings"], list)
    assert df["t"].iloc[1] - df["t"].iloc[0] == pytest.approx(0.05)
    assert "lagrange" in capsys.readouterr().out


STEADY = [
    "run",
    str(VERIFICATION / "steady_descent.toml"),
    "--set",
    "simulation.output_step=0.05",
]


def test_failed_run_removes_the_earlier_runs_table_and_parquet(tmp_path, capsys):
    assert main([*STEADY, "--out", str(tmp_path), "--parquet"]) == 0
    assert (tmp_path / "lagrange.parquet").is_file()
    (tmp_path / "notes.txt").write_text("mine\n")
    capsys.readouterr()
    code = main([*STEADY, "--out", str(tmp_path), "--set", "solver.lagrange.max_step=1e-16"])
    err = capsys.readouterr().err
    assert code == 1 and "lagrange" in err and len(err.strip().splitlines()) == 1
    # no stale table or parquet beside the failed record; the user's file stays
    assert not (tmp_path / "lagrange.csv").exists()
    assert not (tmp_path / "lagrange.parquet").exists()
    meta = json.loads((tmp_path / "lagrange.json").read_text())
    assert meta["status"] == "failed" and meta["error"]
    assert meta["outputs"] == ["lagrange.json"]
    assert (tmp_path / "notes.txt").read_text() == "mine\n"


def test_a_table_no_run_of_crosscheck_wrote_is_never_replaced(tmp_path, capsys):
    (tmp_path / "lagrange.csv").write_text("my own table\n")
    code = main([*STEADY, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "lagrange.csv exists and no earlier crosscheck run wrote it" in err and "--tag" in err
    assert (tmp_path / "lagrange.csv").read_text() == "my own table\n"
    assert not (tmp_path / "lagrange.json").exists()
    # a record that is not ours vouches for nothing
    (tmp_path / "lagrange.json").write_text("{}")
    assert main([*STEADY, "--out", str(tmp_path)]) == 2
    assert (tmp_path / "lagrange.csv").read_text() == "my own table\n"
    # on purpose
    assert main([*STEADY, "--out", str(tmp_path), "--force"]) == 0
    assert json.loads((tmp_path / "lagrange.json").read_text())["status"] == "ok"


def test_a_rejected_run_deletes_nothing(tmp_path, capsys):
    assert main([*STEADY, "--out", str(tmp_path)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    for bad in ("solver.lagrange.rtol=-1", "simulation.stop_altitude=1e5", "nosuch.key=1"):
        code = main([*STEADY, "--out", str(tmp_path), "--set", bad])
        assert code == 2 and bad.split("=")[0] in capsys.readouterr().err
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_the_json_records_the_scenario_file_and_every_override(tmp_path):
    sets = ["simulation.output_step=0.05", "parachute.reference_area=0.07"]
    args = ["run", str(VERIFICATION / "steady_descent.toml"), "--out", str(tmp_path)]
    for s in sets:
        args += ["--set", s]
    assert main([*args, "--tag", "area-0.07"]) == 0
    meta = json.loads((tmp_path / "lagrange-area-0.07.json").read_text())
    assert meta["scenario"]["overrides"] == sets
    assert meta["run"]["overrides"] == sets and meta["run"]["tag"] == "area-0.07"
    assert meta["run"]["file"] == str((VERIFICATION / "steady_descent.toml").resolve())
    assert meta["outputs"] == ["lagrange-area-0.07.csv", "lagrange-area-0.07.json"]
    # a run with another tag keeps its own files; the first is untouched
    first = (tmp_path / "lagrange-area-0.07.csv").read_bytes()
    assert main([*args[:4], "--set", sets[0], "--tag", "base"]) == 0
    assert (tmp_path / "lagrange-area-0.07.csv").read_bytes() == first
    assert (tmp_path / "lagrange-base.csv").is_file()
    assert not (tmp_path / "lagrange.csv").exists()


def test_a_tag_that_is_not_a_plain_name_is_refused(tmp_path, capsys):
    for tag in ("../x", "a/b", ".hidden", ""):
        assert main([*STEADY, "--out", str(tmp_path), "--tag", tag]) == 2
        assert "--tag" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_run_prints_the_computing_and_the_preparation_time(tmp_path, capsys):
    assert main([*STEADY, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    meta = json.loads((tmp_path / "lagrange.json").read_text())
    assert f"computing {meta['wall_time']:.3f} s (wall_time)" in out
    assert f"preparation {meta['prepare_time']:.3f} s (prepare_time" in out


def test_an_output_name_that_is_a_directory_is_refused_before_running(
    tmp_path, capsys, monkeypatch
):
    (tmp_path / "lagrange.csv").mkdir()
    monkeypatch.setattr("crosscheck.backends.lagrange.LagrangeBackend.run", _never)
    assert main([*STEADY, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lagrange.csv is a directory" in err
    assert (tmp_path / "lagrange.csv").is_dir()


def _never(*a, **k):
    raise AssertionError("ran although the output cannot be written")


def test_an_out_that_cannot_be_written_is_refused_before_running(tmp_path, capsys, monkeypatch):
    import errno
    import tempfile

    def read_only(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr("crosscheck.backends.lagrange.LagrangeBackend.run", _never)
    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    assert main([*STEADY, "--out", str(tmp_path / "ro")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "Read-only file system" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_out_directory_is_refused_before_running(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("crosscheck.backends.lagrange.LagrangeBackend.run", _never)
    (tmp_path / "ro").mkdir(mode=0o555)
    assert main([*STEADY, "--out", str(tmp_path / "ro")]) == 2
    assert "cannot be written" in capsys.readouterr().err


def test_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    from crosscheck.trajectory import Trajectory

    def full(self, path):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Trajectory, "to_csv", full)
    assert main([*STEADY, "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err and "lagrange.csv" in err
    assert "No space left on device" in err and "Traceback" not in err
    assert not (tmp_path / "lagrange.json").exists()  # no record vouching for a lost table


class _Waiting:
    """A backend that computes until its deadline stops it (it never finishes by itself)."""

    name = "waiting"

    def settings_for(self, scenario):
        return None

    def run(self, scenario):
        from crosscheck import deadline

        guard = time.monotonic() + 120  # fail the test rather than hang it
        while time.monotonic() < guard:
            deadline.check()
            time.sleep(0.005)
        raise AssertionError("the time limit did not stop the run")


def test_run_timeout_fails_the_run_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("crosscheck.cli._backend", lambda name: _Waiting())
    code = main([*STEADY, "--out", str(tmp_path), "--timeout", "0.2"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "time limit of 0.2 s" in err
    meta = json.loads((tmp_path / "waiting.json").read_text())
    assert meta["status"] == "failed" and meta["run"]["timeout"] == 0.2
    assert not (tmp_path / "waiting.csv").exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_a_bad_timeout_is_a_usage_error(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*STEADY, "--out", str(tmp_path), "--timeout", value])
    assert exc.value.code == 2 and "--timeout" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_version(capsys):
    from importlib import metadata

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"crosscheck {metadata.version('crosscheck')}"


def test_an_unexpected_error_is_one_line_naming_the_command_and_the_log(
    tmp_path, capsys, monkeypatch
):
    from crosscheck import cli

    def broken(args):
        raise ValueError("something no one expected\nover two lines")

    monkeypatch.setenv("CROSSCHECK_LOG_DIR", str(tmp_path / "logs"))
    monkeypatch.delenv("CROSSCHECK_DEBUG", raising=False)
    monkeypatch.setitem(cli.COMMANDS, "backends", broken)
    assert main(["backends"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("error: crosscheck backends failed unexpectedly (ValueError: ")
    log = Path(err.rsplit("the full trace is in ", 1)[1].strip())
    assert log.parent == tmp_path / "logs"
    text = log.read_text()
    assert "Traceback" in text and "something no one expected" in text and "backends" in text


def test_errors_crosscheck_raises_keep_their_own_message_and_status(capsys, monkeypatch):
    from crosscheck import cli
    from crosscheck.errors import BackendError, OutputError, UsageError

    for exc, code in ((UsageError("u"), 2), (BackendError("b"), 1), (OutputError("o"), 1)):

        def raising(args, exc=exc):
            raise exc

        monkeypatch.setitem(cli.COMMANDS, "backends", raising)
        assert main(["backends"]) == code
        assert capsys.readouterr().err == f"error: {exc}\n"


def test_an_unusable_out_directory_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code = main(["run", str(PAPER), "--out", str(tmp_path / "file" / "sub")])
    err = capsys.readouterr().err
    assert code == 2 and "--out" in err and "Traceback" not in err


def test_written_files_are_readable_by_others(tmp_path):
    assert main(["run", str(VERIFICATION / "steady_descent.toml"), "--out", str(tmp_path)]) == 0
    for name in ("lagrange.csv", "lagrange.json"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644


def test_unknown_backend_is_a_usage_error(tmp_path, capsys):
    code = main(["run", str(PAPER), "--backend", "nope", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "'nope'" in err and "lagrange" in err


def test_backends_lists_registry_with_capabilities(capsys):
    from crosscheck.backends import REGISTRY

    assert main(["backends"]) == 0
    out = capsys.readouterr().out
    for name in REGISTRY:
        assert name in out
    assert "apparent mass: exact" in out and "apparent mass: none" in out


def test_errata_json_has_the_notes_and_the_verified_entries(capsys):
    assert main(["errata", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    records, verified = doc["disagreements"], doc["verified"]
    assert records and all(
        set(r)
        == {"equation", "matrix", "row", "column", "label", "printed", "derived", "kind", "note"}
        for r in records
    )
    assert {r["kind"] for r in records} == {"sign", "misplaced", "typo"}
    # the notes say what is wrong: a misplaced entry names where it belongs
    notes = {r["label"]: r["note"] for r in records if r["equation"] == "12"}
    assert "B(4,5)" in notes["B(3,5)"] and "B(3,5)" in notes["B(4,5)"]
    assert all(set(v) == {"equation", "matrix", "row", "column", "label"} for v in verified)
    assert {"A(1,1)", "C(3)"} <= {v["label"] for v in verified if v["equation"] == "12"}
    assert doc["checked"] == len(records) + len(verified)
    assert main(["errata"]) == 0
    assert "verified" in capsys.readouterr().out


def test_calibrate_reproduces_the_recorded_elevation(capsys, paper):
    recorded = paper.flight.launch_angle_deg
    code = main(["calibrate", str(PAPER), "--low", "39.5", "--high", "40.5"])
    out = capsys.readouterr().out
    assert code == 0
    angle = float(out.split("launch_angle_deg = ")[1].split()[0])
    assert angle == pytest.approx(recorded, abs=1e-5)
    assert 35.0 <= angle <= 45.0
    residual = float(out.split("residual ")[1].split()[0])
    assert abs(residual) < 1e-6


def test_help_everywhere(capsys):
    for cmd in ([], ["run"], ["backends"], ["errata"], ["calibrate"]):
        with pytest.raises(SystemExit) as exc:
            main([*cmd, "--help"])
        assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_the_public_api_survives_the_submodule_of_the_same_name():
    import crosscheck
    import crosscheck.compare  # noqa: F401  (the submodule; must not shadow the function)

    s = crosscheck.load_scenario(
        crosscheck.__path__[0] + "/../models/verification/steady_descent.toml"
    )
    a, b = crosscheck.run(s, "lagrange"), crosscheck.run(s, "newton")
    assert callable(crosscheck.compare)
    assert crosscheck.compare(a, b).channels["position"].max_abs < 1e-6
    assert "lagrange" in crosscheck.backend_names() and crosscheck.__version__
