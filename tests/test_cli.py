"""The command line: run, backends, errata, calibrate."""

from __future__ import annotations

import json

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


def test_failed_run_writes_no_table(tmp_path, capsys):
    (tmp_path / "lagrange.csv").write_text("stale")
    code = main(
        ["run", str(PAPER), "--out", str(tmp_path), "--set", "solver.lagrange.max_step=1e-16"]
    )
    err = capsys.readouterr().err
    assert code == 1 and "lagrange" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "lagrange.csv").exists()
    meta = json.loads((tmp_path / "lagrange.json").read_text())
    assert meta["status"] == "failed" and meta["error"]


def test_a_rejected_run_leaves_no_earlier_table_behind(tmp_path, capsys):
    for name in ("lagrange.csv", "lagrange.json"):
        (tmp_path / name).write_text("from an earlier run")
    code = main(["run", str(PAPER), "--out", str(tmp_path), "--set", "solver.lagrange.rtol=-1"])
    assert code == 2 and "solver.lagrange.rtol" in capsys.readouterr().err
    assert not (tmp_path / "lagrange.csv").exists()
    assert not (tmp_path / "lagrange.json").exists()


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
