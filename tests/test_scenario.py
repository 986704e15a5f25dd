"""Scenario files: loading, overrides, and a one-line error for each kind of mistake."""

from __future__ import annotations

import subprocess
import sys

import pytest

from crosscheck.cli import main
from crosscheck.scenario import ScenarioError, load_scenario

from .conftest import PAPER, VERIFICATION

BAD_CASES = {
    # name: (text edit of the paper file, key named in the message, value named)
    "unknown key": (("mass = 12.0", 'mass = 12.0\ncolour = "red"'), "projectile.colour", "red"),
    "unknown table": (("[riser]", "[weather]\nspeed = 3.0\n\n[riser]"), "weather", "speed"),
    "missing key": (("length = 1.0", ""), "riser.length", "<missing>"),
    "missing apparent-mass weight choice": (
        ("apparent_mass_weight = true", ""),
        "parachute.apparent_mass_weight",
        "<missing>",
    ),
    "wrong type": (("mass = 12.0", 'mass = "twelve"'), "projectile.mass", "twelve"),
    "non-positive mass": (("mass = 0.15", "mass = -0.15"), "parachute.mass", "-0.15"),
    "non-positive length": (("length = 1.0", "length = 0.0"), "riser.length", "0.0"),
    "non-positive area": (
        ("reference_area = 0.062", "reference_area = 0"),
        "parachute.reference_area",
        "0",
    ),
    "stop above deployment": (
        ("stop_altitude = 0.0", "stop_altitude = 5000.0"),
        "simulation.stop_altitude",
        "5000.0",
    ),
    "malformed TOML": (("[riser]", "[riser"), "<toml>", ""),
}


def _write_bad(tmp_path, edit):
    old, new = edit
    text = PAPER.read_text()
    assert old in text, old
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_paper_case_loads_with_provenance(paper):
    assert paper.projectile.mass == 12.0
    assert paper.parachute.apparent_mass.k11 == 1.1
    assert paper.provenance["parachute.reference_area"][0] == "paper"
    assert paper.provenance["riser.length"][0] == "assumed"
    assert paper.provenance["flight.launch_angle_deg"][0] == "calibrated"
    # every value of the physical tables carries its provenance
    for section in ("flight", "projectile", "parachute", "riser"):
        table = paper.to_dict()[section]
        for key in table:
            if key != "apparent_mass":
                assert f"{section}.{key}" in paper.provenance, f"{section}.{key}"


def test_scenario_is_frozen(paper):
    with pytest.raises(AttributeError):
        paper.riser.length = 2.0


def test_override_changes_value_and_revalidates():
    s = load_scenario(PAPER, ["parachute.reference_area=0.07", "riser.length=2"])
    assert s.parachute.reference_area == 0.07 and s.riser.length == 2.0
    assert s.provenance["riser.length"][0] == "override"
    with pytest.raises(ScenarioError, match="parachute.colour"):
        load_scenario(PAPER, ["parachute.colour=1"])
    with pytest.raises(ScenarioError, match="riser.length = -1"):
        load_scenario(PAPER, ["riser.length=-1"])


def test_a_solver_table_for_an_unknown_backend_is_an_error(tmp_path, capsys):
    code = main(["run", str(PAPER), "--set", "solver.pymunck.step=0.001", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "solver.pymunck" in err and "unknown backend" in err
    assert len(err.strip().splitlines()) == 1


def test_solver_table_overrides_backend_settings(paper):
    from crosscheck.backends import get_backend

    backend = get_backend("lagrange")
    s = load_scenario(PAPER, ["solver.lagrange.rtol=1e-8"])
    assert backend.settings_for(s).rtol == 1e-8
    assert backend.settings_for(paper).rtol == backend.Settings().rtol
    with pytest.raises(ScenarioError, match="solver.lagrange.bogus"):
        backend.settings_for(load_scenario(PAPER, ["solver.lagrange.bogus=1"]))


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_scenario_one_line_error(case, tmp_path, capsys):
    edit, key, value = BAD_CASES[case]
    path = _write_bad(tmp_path, edit)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert str(path) in lines[0] and key in lines[0] and value in lines[0]
    assert not (tmp_path / "out" / "lagrange.csv").exists()


def test_bad_override_on_command_line(tmp_path, capsys):
    """An error in a --set value names --set, not the file (which holds a good value)."""
    code = main(["run", str(PAPER), "--set", "projectile.mass=0", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "projectile.mass = 0" in err and len(err.strip().splitlines()) == 1
    assert err.startswith("error: --set:") and PAPER.name not in err


def test_a_bad_value_in_the_file_names_the_file(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text(PAPER.read_text().replace("mass = 12.0", "mass = 0.0", 1))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "mine.toml" in err and "--set" not in err and "projectile.mass" in err


@pytest.mark.parametrize(
    "where", ["--set", "table"], ids=["--set", "the file's [solver.newton] table"]
)
def test_a_typo_in_another_backends_settings_is_refused(where, tmp_path, capsys):
    """solver.newton.rtl (a typo) was accepted with exit 0 when lagrange ran: every
    [solver.NAME] is checked against NAME's settings, whichever backend runs."""
    if where == "--set":
        argv = ["run", str(PAPER), "--set", "solver.newton.rtl=1e-6"]
    else:
        path = tmp_path / "s.toml"
        path.write_text(PAPER.read_text() + "\n[solver.newton]\nrtl = 1e-6\n")
        argv = ["run", str(path)]
    assert main([*argv, "--backend", "lagrange", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "solver.newton.rtl" in err and "unknown setting" in err and "rtol" in err
    assert not (tmp_path / "o" / "lagrange.csv").exists()


def test_console_script_prints_no_traceback(tmp_path):
    path = _write_bad(tmp_path, BAD_CASES["non-positive mass"][0])
    proc = subprocess.run(
        [sys.executable, "-m", "crosscheck.cli", "run", str(path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "parachute.mass = -0.15" in proc.stderr


@pytest.mark.parametrize("path", sorted(VERIFICATION.glob("*.toml")), ids=lambda p: p.stem)
def test_verification_cases_load(path):
    s = load_scenario(path)
    assert s.deployment is not None or s.flight is not None
    assert s.meta.name == path.stem


# MODEL.md §10's tables: each mistake named in issues 11–13 is one line, exit 2, naming the key
INFLATION = PAPER.parent / "zhu_liu_2009_inflation.toml"
OPENING = PAPER.parent / "zhu_liu_2009_opening.toml"
WIND = PAPER.parent / "zhu_liu_2009_wind.toml"
EXTENSION_MISTAKES = {
    # name: (file, text edit, a word the message must hold)
    "both fill keys": (
        INFLATION,
        ("fill_constant = 4.0", "fill_constant = 4.0\nfill_time = 0.01"),
        "give exactly one of inflation.fill_time or inflation.fill_constant",
    ),
    "neither fill key": (
        INFLATION,
        ("fill_constant = 4.0", ""),
        "inflation.fill_time = <missing>: give exactly one of",
    ),
    "area exponent below 1": (
        INFLATION,
        ("area_exponent = 2.0", "area_exponent = 0.5"),
        "inflation.area_exponent",
    ),
    "initial fraction 1": (
        INFLATION,
        ("initial_area_fraction = 0.0", "initial_area_fraction = 1.0"),
        "inflation.initial_area_fraction",
    ),
    "initial fraction negative": (
        INFLATION,
        ("initial_area_fraction = 0.0", "initial_area_fraction = -0.1"),
        "inflation.initial_area_fraction",
    ),
    "non-positive fill time": (
        INFLATION,
        ("fill_constant = 4.0", "fill_time = 0.0"),
        "inflation.fill_time",
    ),
    "non-positive stiffness": (
        OPENING,
        ("stiffness = 5.0e4", "stiffness = 0.0"),
        "riser.stiffness",
    ),
    "negative damping": (OPENING, ("damping = 17.0", "damping = -1.0"), "riser.damping"),
    "negative stretch speed": (
        OPENING,
        ("stretch_speed = 10.0", "stretch_speed = -1.0"),
        "riser.stretch_speed",
    ),
    "stretch speed, rigid riser": (
        OPENING,
        ('model = "elastic"', 'model = "rigid"'),
        'riser.stretch_speed = 10.0: only for riser.model = "elastic"',
    ),
    "stiffness, rigid riser": (
        OPENING,
        ('model = "elastic"', 'model = "rigid"'),
        'riser.stiffness = 50000.0: only for riser.model = "elastic"',
    ),
    "unknown profile": (WIND, ('profile = "power"', 'profile = "log"'), "wind.profile"),
    "power law without reference altitude": (
        WIND,
        ("reference_altitude = 10.0", ""),
        "wind.reference_altitude",
    ),
    "table altitudes not increasing": (
        WIND,
        (
            'profile = "power"',
            'profile = "table"\naltitudes = [0.0, 500.0, 400.0]\nspeeds = [1.0, 2.0, 3.0]',
        ),
        "wind.altitudes",
    ),
    "table lengths differ": (
        WIND,
        (
            'profile = "power"',
            'profile = "table"\naltitudes = [0.0, 500.0]\nspeeds = [1.0, 2.0, 3.0]',
        ),
        "wind.speeds = [1.0, 2.0, 3.0]: has 3 values for 2 wind.altitudes",
    ),
    "gust duration 0": (WIND, ("duration = 2.0", "duration = 0.0"), "wind.gust.duration"),
}


@pytest.mark.parametrize("case", sorted(EXTENSION_MISTAKES))
def test_section_10_mistakes_are_one_line(case, tmp_path, capsys):
    path, (old, new), word = EXTENSION_MISTAKES[case]
    text = path.read_text()
    assert old in text, old
    if case == "stretch speed, rigid riser":
        text = text.replace("stiffness = 5.0e4", "").replace("damping = 17.0", "")
    if case == "stiffness, rigid riser":
        text = text.replace("stretch_speed = 10.0", "").replace("damping = 17.0", "")
    if case.startswith("table"):
        text = text.replace("speed = 8.0", "").replace("reference_altitude = 10.0", "")
        text = text.replace("exponent = 0.143", "")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert word in err, err
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())
