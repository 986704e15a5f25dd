"""``crosscheck calibrate``: the scenario's [design] point, and ``--write`` writing only what
it calibrated (issues 16 and 17 §5).

Each calibration runs the full paper case about 20 times with lagrange, in a bracket of a
few degrees around the recorded elevation.
"""

from __future__ import annotations

import re

import pytest

from crosscheck.backends import get_backend
from crosscheck.calibrate import design_crossing
from crosscheck.cli import main
from crosscheck.scenario import load_scenario

from .conftest import PAPER

BRACKET = ["--low", "38", "--high", "41"]


@pytest.fixture
def copy(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(PAPER.read_text(encoding="utf-8"), encoding="utf-8")
    return path


def _without_design(path):
    text = re.sub(r"\[design\]\n(?:[^\[\n][^\n]*\n)+", "", path.read_text(encoding="utf-8"))
    path.write_text(text, encoding="utf-8")
    assert load_scenario(path).design is None


def _speed_at(path, altitude):
    """What the file itself gives at ``altitude``, m/s."""
    trajectory = get_backend("lagrange").run(load_scenario(path))
    return design_crossing(trajectory, altitude)["v_b"]


def test_write_with_set_is_refused_and_the_file_untouched(copy, capsys):
    before = copy.read_bytes()
    code = main(["calibrate", str(copy), "--set", "flight.mass=52", "--write", *BRACKET])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--write" in err and "--set" in err and copy.read_bytes() == before


def test_write_records_what_was_calibrated_and_the_file_gives_it(copy, capsys):
    assert main(["calibrate", str(copy), "--speed", "90", "--write", *BRACKET]) == 0
    out = capsys.readouterr().out
    assert "speed at 1000 m = 90.000000" in out
    assert "note: the file's [design] table still says 85 m/s at 1000 m" in out
    line = next(s for s in copy.read_text().splitlines() if s.startswith("launch_angle_deg"))
    assert "to 90 m/s at 1000 m" in line and "85" not in line.split("#", 1)[1]
    # the provenance says calibrated, and the file itself gives the calibrated speed
    assert load_scenario(copy).provenance["flight.launch_angle_deg"][0] == "calibrated"
    assert _speed_at(copy, 1000.0) == pytest.approx(90.0, abs=1e-6)
    # nothing else in the file changed
    old, new = PAPER.read_text().splitlines(), copy.read_text().splitlines()
    assert [a for a, b in zip(old, new, strict=True) if a != b] == [
        s for s in old if s.startswith("launch_angle_deg")
    ]


def test_the_design_table_sets_altitude_and_speed(copy, capsys):
    text = copy.read_text().replace("altitude = 1000.0 ", "altitude = 1200.0 ")
    copy.write_text(text.replace("speed = 85.0 ", "speed = 100.0 "))
    assert load_scenario(copy).design.altitude == 1200.0
    assert main(["calibrate", str(copy), "--write", *BRACKET]) == 0
    out = capsys.readouterr().out
    assert "speed at 1200 m = 100.000000 m/s (target 100" in out
    assert "to 100 m/s at 1200 m" in copy.read_text() and "note:" not in out
    assert _speed_at(copy, 1200.0) == pytest.approx(100.0, abs=1e-6)


def test_a_scenario_without_design_needs_altitude_and_speed(copy, capsys):
    _without_design(copy)
    for extra in ([], ["--speed", "85"], ["--altitude", "1000"]):
        assert main(["calibrate", str(copy), *extra, *BRACKET]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1
        assert "no [design] table: give --altitude and --speed" in err
    assert main(["calibrate", str(copy), "--altitude", "1000", "--speed", "85", *BRACKET]) == 0
    recorded = load_scenario(PAPER).flight.launch_angle_deg
    angle = float(capsys.readouterr().out.split("launch_angle_deg = ")[1].split()[0])
    assert angle == pytest.approx(recorded, abs=1e-6)


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--speed", "-5"], "--speed = -5.0: must be positive"),
        (["--speed", "nan"], "--speed = nan"),
        (["--altitude", "1e9"], "--altitude = 1000000000.0: must lie in"),
        (["--low", "41", "--high", "38"], "need --low < --high"),
        (["--low", "-100"], "--low = -100.0: must be an elevation"),
        (["--backend", "nope"], "--backend = 'nope'"),
    ],
)
def test_option_mistakes_are_one_line(extra, words, copy, capsys):
    assert main(["calibrate", str(copy), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and words in err
