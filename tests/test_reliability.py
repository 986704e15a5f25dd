"""Issue 17's catalogue, the parts that live in the scenario, the settings and the integrator:
no wrong table with exit 0, no hang, no traceback where one line is due.

The report's, run's, sweep's and regress's own items are tested beside their code
(tests/test_report.py, test_cli.py, test_sweep.py, test_regression.py, test_calibrate.py).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from crosscheck.backends import BackendError, get_backend
from crosscheck.cli import main
from crosscheck.errors import ScenarioError
from crosscheck.scenario import _SCHEMA, load_scenario

from .conftest import MODELS, PAPER, VERIFICATION

REFERENCES = PAPER.parents[1] / "reports" / "reference"

SHORT = ["simulation.stop_altitude=1300"]


def _one_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ----------------------------------------------------------------------------- 1. wrong tables
COARSE = [
    "run",
    str(PAPER),
    *("--set", "simulation.stop_altitude=1000"),
    *("--set", "solver.lagrange.rtol=0.1"),
    *("--set", "solver.lagrange.atol=0.1"),
]


def test_a_coarse_tolerance_fails_loudly_instead_of_a_wrong_table(tmp_path, capsys):
    """rtol = atol = 0.1 gave 406 m/s at 1000 m and 34.4 MN with exit 0; now exit 1, no CSV."""
    code = main([*COARSE, "--out", str(tmp_path)])
    line = _one_line(capsys)
    assert code == 1 and "energy balance" in line
    assert not (tmp_path / "lagrange.csv").exists()
    assert json.loads((tmp_path / "lagrange.json").read_text())["status"] == "failed"


def test_newton_drift_beyond_its_limit_fails(paper_short):
    """rtol = atol = 0.01 drifted the riser by 0.154 m (15 %) with only a warning."""
    with pytest.raises(BackendError, match="drifts|energy balance"):
        get_backend("newton").run(paper_short, rtol=0.01, atol=0.01)
    with pytest.raises(BackendError, match="drifts"):  # the drift check alone, on purpose
        get_backend("newton").run(paper_short, rtol=0.01, atol=0.01, max_energy_residual=1.0)


def test_a_limit_loosened_on_purpose_lets_the_run_through(tmp_path, capsys):
    """The same coarse run as above, with the energy limit raised by a setting: exit 0, the
    residual recorded in the JSON for anyone to see."""
    loosened = ["--set", "solver.lagrange.max_energy_residual=100"]
    code = main([*COARSE, *loosened, "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    meta = json.loads((tmp_path / "lagrange.json").read_text())
    assert meta["status"] == "ok" and meta["settings"]["max_energy_residual"] == 100
    assert meta["invariants"]["energy_residual_relative"] > 1e-3  # the coarse run, let through


def test_every_backend_has_an_energy_limit_and_drift_backends_a_drift_limit():
    from crosscheck.backends import REGISTRY, Capability
    from crosscheck.tolerances import DRIFT_LIMIT, ENERGY_RESIDUAL_LIMIT

    assert set(ENERGY_RESIDUAL_LIMIT) == set(REGISTRY)
    for name, cls in REGISTRY.items():
        settings = cls.Settings()
        assert settings.max_energy_residual == ENERGY_RESIDUAL_LIMIT[name]
        if Capability.CONSTRAINT_DRIFT in cls.capabilities:
            assert settings.max_drift == DRIFT_LIMIT[name]


# ----------------------------------------------------------------------------- 2. no hang
@pytest.mark.parametrize("setting", ["rtol=inf", "rtol=nan", "atol=-1", "rtol=1.5"])
def test_tolerances_outside_their_range_are_refused(setting, tmp_path, capsys):
    steady = VERIFICATION / "steady_descent.toml"
    code = main(["run", str(steady), "--set", f"solver.lagrange.{setting}", "--out", str(tmp_path)])
    assert code == 2 and "solver.lagrange" in _one_line(capsys)


@pytest.mark.parametrize(
    "override",
    [
        "riser.length=1e308",
        "simulation.output_step=1e-9",
        "simulation.max_time=1e12",
        "flight.deploy_time=1e9",
    ],
)
def test_sizes_that_would_exhaust_memory_or_hang_are_refused(override, tmp_path, capsys):
    code = main(["run", str(PAPER), "--set", override, "--out", str(tmp_path)])
    line = _one_line(capsys)
    assert code == 2 and override.split("=")[0] in line


def test_the_sample_cap_names_how_to_raise_it(tmp_path, capsys):
    main(["run", str(PAPER), "--set", "simulation.output_step=1e-5", "--out", str(tmp_path)])
    assert "CROSSCHECK_MAX_SAMPLES" in _one_line(capsys)


def test_ctrl_c_reaches_a_long_compiled_integration(paper):
    """The integrator returns to Python every CHUNK_STEPS steps: a deadline (as Ctrl-C) stops it."""
    from crosscheck import deadline

    with pytest.raises(BackendError, match="time limit"):
        with deadline.limit(0.0):
            get_backend("lagrange").run(paper)


_CTRL_C = """
import signal, sys
from pathlib import Path
# Ctrl-C as in a terminal: a test run started as a background job inherits SIGINT ignored
signal.signal(signal.SIGINT, signal.default_int_handler)
import crosscheck.integrate as I
from crosscheck.cli import main

ready, real, paused = Path(sys.argv[1]), I._run_chunk, []
def watched(kernel, *args):
    out = real(kernel, *args)
    if out[2] == I.STATUS_PAUSED:  # a chunk of the long integration ended: it is compiled
        paused.append(1)
        if len(paused) == 3:
            ready.write_text("ready")  # the test sends Ctrl-C now, while later chunks run
    return out
I._run_chunk = watched
sys.exit(main(sys.argv[2:]))
"""


def test_a_real_ctrl_c_stops_a_compiled_integration_with_one_line(tmp_path):
    """SIGINT from outside while the compiled kernel runs (a paper descent at 1 µs steps: 2e7
    steps in 1000 chunks): exit 130, "interrupted", no table.  The signal is sent once three
    chunks have ended, so the kernel is compiled (numba swallows a Ctrl-C that comes while it
    compiles); a loop that never returned to Python would never say so and run to the end."""
    import signal
    import time

    ready = tmp_path / "ready"
    argv = ["run", str(PAPER), "--set", "solver.lagrange.max_step=1e-6", "--out", str(tmp_path)]
    proc = subprocess.Popen(
        [sys.executable, "-c", _CTRL_C, str(ready), *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    guard = time.monotonic() + 600  # fail the test rather than hang it
    while not ready.exists() and proc.poll() is None and time.monotonic() < guard:
        time.sleep(0.01)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert ready.exists(), "the integration never returned to Python between chunks"
    assert proc.returncode == 130, err
    assert err.strip() == "interrupted" and not (tmp_path / "lagrange.csv").exists()


def test_a_long_compiled_integration_returns_to_python_every_chunk(paper_short, monkeypatch):
    """What makes Ctrl-C and --timeout reach a compiled loop: one return to Python (a deadline
    check, where Python's signal handling runs too) per CHUNK_STEPS steps, counted, not timed."""
    from crosscheck import deadline, integrate

    calls = []
    check = deadline.check
    monkeypatch.setattr(deadline, "check", lambda: calls.append(1) or check())
    monkeypatch.setattr(integrate, "CHUNK_STEPS", 500)
    trajectory = get_backend("lagrange").run(paper_short, max_step=2e-4)
    steps = trajectory.meta["stats"]["steps"] + trajectory.meta["stats"]["rejected_steps"]
    assert steps > 5000 and len(calls) >= steps // 500


# ----------------------------------------------------------------------------- 3. names
@pytest.mark.parametrize(
    "name", ["../victim", "/abs/victim", "", ".hidden", "a\x00b", "a/b", "x" * 101]
)
def test_a_name_is_a_plain_slug(name, tmp_path):
    text = PAPER.read_text().replace('name = "zhu_liu_2009"', f"name = {json.dumps(name)}")
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match="meta.name"):
        load_scenario(path)


@pytest.mark.parametrize("command", ["report", "regress", "sweep"])
def test_an_empty_name_is_refused_before_any_command_writes(command, tmp_path, capsys):
    """``name = ""`` once sent a report into reports/ itself: now every command refuses the
    file in one line and writes nothing."""
    path = tmp_path / "s.toml"
    path.write_text(PAPER.read_text().replace('name = "zhu_liu_2009"', 'name = ""'))
    out, store = tmp_path / "out", tmp_path / "reference"
    store.mkdir()
    shutil.copy(REFERENCES / "tolerances.toml", store)
    extra = {
        "report": ["--out", str(out)],
        "regress": ["--reference", str(store), "--update"],
        "sweep": ["--vary", "riser.length=1,1.2", "--out", str(out)],
    }[command]
    assert main([command, str(path), *extra]) == 2
    assert "meta.name" in _one_line(capsys)
    assert not out.exists() and [p.name for p in store.iterdir()] == ["tolerances.toml"]


@pytest.mark.parametrize(
    "parts", [("..", "victim"), ("/abs",), ("",), ("a\x00b",), ("a", "..", "..", "b")]
)
def test_paths_built_from_input_stay_inside_their_directory(parts, tmp_path):
    from crosscheck.paths import PathError, child

    with pytest.raises(PathError, match="scenario name"):
        child(tmp_path, *parts, what="scenario name")


def test_a_symlink_out_of_the_directory_is_not_inside(tmp_path):
    from crosscheck.paths import PathError, child, is_inside

    (tmp_path / "root").mkdir()
    (tmp_path / "root" / "link").symlink_to(tmp_path)
    assert child(tmp_path / "root", "a", "b") == tmp_path / "root" / "a" / "b"
    assert not is_inside(tmp_path / "root", tmp_path / "root")
    with pytest.raises(PathError, match="outside"):
        child(tmp_path / "root", "link", "x")


# ----------------------------------------------------------------------------- 7. one line
@pytest.mark.parametrize(
    "content",
    [b"\xff\xfe[\x00m\x00", '[meta]\nname = "é"'.encode("utf-16"), b'[meta]\nname = "\xc3\x28"'],
)
def test_a_file_that_is_not_utf8_is_one_line(content, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "UTF-8" in _one_line(capsys)


def test_arrays_nested_thousands_deep_are_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(PAPER.read_text() + "\n[extra]\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys)
    assert (
        main(
            [
                "run",
                str(PAPER),
                "--set",
                "riser.length=" + "[" * 5000 + "]" * 5000,
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    _one_line(capsys)


BIG = "9" * 400


@pytest.mark.parametrize(
    "override",
    [f"riser.length={BIG}", f"solver.lagrange.rtol={BIG}", f"solver.pymunk.iterations={BIG}"],
)
def test_a_400_digit_integer_is_one_line(override, tmp_path, capsys):
    assert main(["run", str(PAPER), "--set", override, "--out", str(tmp_path)]) == 2
    line = _one_line(capsys)
    assert override.split("=")[0] in line and len(line) < 400


def test_a_400_digit_integer_in_the_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(PAPER.read_text().replace("length = 1.0 ", f"length = {BIG} ", 1))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "riser.length" in _one_line(capsys)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("solver.pymunk.iterations=nan", "iterations"),
        ("solver.pymunk.iterations=1.9", "iterations"),  # integers must be integers, not truncated
        ("solver.exudyn.newton_max_iterations=inf", "newton_max_iterations"),
        ("solver.symbolic.rtol=0.1", None),
        ("solver.newton.baumgarte_omega=0", None),
    ],
)
def test_settings_that_gave_tracebacks(override, key, tmp_path, capsys):
    backend = override.split(".")[1]
    args = ["run", str(PAPER), "--backend", backend, "--set", override, "--out", str(tmp_path)]
    for extra in SHORT:
        args += ["--set", extra]
    code = main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if key is not None:
        assert code == 2 and key in err and len(err.strip().splitlines()) == 1
    else:
        assert code in (0, 1) and len(err.strip().splitlines()) <= 1


def test_set_into_a_key_the_file_gives_as_a_scalar(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        PAPER.read_text().replace("[riser]\nlength = 1.0", "riser_x = 1\n[riser]\nlength = 1.0")
    )
    text = PAPER.read_text()
    i = text.index("[riser]")
    path.write_text(text[:i] + "riser = 5\n" + text[i:].replace("[riser]\n", "[riser_old]\n"))
    assert main(["run", str(path), "--set", "riser.length=2", "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys)


def test_garbage_after_a_newline_in_set_is_refused(tmp_path, capsys):
    assert main(["run", str(PAPER), "--set", "riser.length=1\nx = 2", "--out", str(tmp_path)]) == 2
    assert "one line" in _one_line(capsys)


def test_the_console_script_never_shows_a_traceback(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "crosscheck.cli",
            "run",
            str(PAPER),
            "--set",
            f"simulation.max_time={BIG}",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1


# ----------------------------------------------------------------------------- the property test
BAD_VALUES = {
    "nan": "nan",
    "+inf": "inf",
    "-inf": "-inf",
    "zero": "0",
    "negative": "-1",
    "huge": "1e308",
    "400 digits": BIG,
    "string": '"text"',
    "array": "[1, 2]",
}


def _scalar_keys(path):
    s = load_scenario(path)
    data = s.to_dict()
    keys = []
    for section, schema in _SCHEMA.items():
        node = data
        for part in section.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            continue
        keys += [
            f"{section}.{k}"
            for k, (kind, _) in schema.items()
            if kind in ("float", "bool", "str") and k in node and section != "meta"
        ]
    return keys


CASES = [
    (p, k)
    for p in (
        PAPER,
        MODELS / "zhu_liu_2009_opening.toml",
        MODELS / "zhu_liu_2009_wind.toml",
        VERIFICATION / "snatch.toml",
    )
    for k in _scalar_keys(p)
] + [  # fill_time (the paper's scenarios give fill_constant)
    (VERIFICATION / "inflation_closed_form.toml", k)
    for k in _scalar_keys(VERIFICATION / "inflation_closed_form.toml")
    if k.startswith("inflation.")
]


@pytest.mark.parametrize(
    ("path", "key"), sorted(set(CASES)), ids=lambda x: x if isinstance(x, str) else x.stem
)
def test_every_scalar_key_gives_one_line_or_a_sound_run(path, key, tmp_path, capsys):
    """NaN, ±inf, 0, negative, 1e308, 400 digits, a string, an array: exit 2 with one line
    naming the key (or, for a deployment below the stop, its table), or exit 0 with a finite
    table.  One physical end is a failure by design (MODEL.md §10.2): an elastic riser whose
    bodies close on each other (no canopy drag, say) is a one-line BackendError, exit 1."""
    long = load_scenario(path).simulation.max_time > 1.0
    short = ["--set", "simulation.max_time=0.5"] if long and key != "simulation.max_time" else []
    for label, value in BAD_VALUES.items():
        out = tmp_path / label.replace(" ", "_")
        code = main(["run", str(path), *short, "--set", f"{key}={value}", "--out", str(out)])
        err = capsys.readouterr().err
        assert "Traceback" not in err, (key, value)
        lines = err.strip().splitlines()
        if code == 2:
            section = key.split(".")[0]
            named = key in lines[0] or f"[{section}]" in lines[0]
            assert len(lines) == 1 and named, (key, value, err)
        elif code == 1:
            assert len(lines) == 1 and "close on each other" in lines[0], (key, value, err)
        else:
            assert code == 0, (key, value, err)
            csv = next(out.glob("*.csv"))
            import pandas as pd

            frame = pd.read_csv(csv)
            columns = ["t", "x_b", "y_b", "v_b", "tension"]
            assert np.isfinite(frame[columns].to_numpy()).all(), (key, value)
            assert math.isfinite(frame["t"].iloc[-1])


def test_a_killed_write_leaves_no_temporary_file_for_long(tmp_path):
    """A write killed half-way leaves .NAME.<pid>.<x>.tmp; the next write removes it (only
    ours: a file of a live process, or another name, stays)."""
    from crosscheck.outputs import atomic_write_text

    target = tmp_path / "lagrange.json"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    stale = tmp_path / f".lagrange.json.{dead}.abc123.tmp"
    live = tmp_path / f".lagrange.json.{os.getpid()}.def456.tmp"
    mine = tmp_path / ".lagrange.json.notes.tmp"
    for f in (stale, live, mine):
        f.write_text("x")
    atomic_write_text(target, "{}")
    assert target.read_text() == "{}" and not stale.exists() and live.exists() and mine.exists()


def test_a_ctrl_c_that_numba_loses_at_the_call_is_still_an_interrupt():
    """A Ctrl-C that comes while numba converts the right-hand side at the kernel's call is
    lost there: the conversion fails with a TypeError of its own, the interrupt nowhere in
    its chain.  A failure during which a Ctrl-C came is the Ctrl-C; one without is itself."""
    import os
    import signal
    import threading
    import time

    import crosscheck.integrate as I

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    lost = "_get_wrapper_address() missing 1 required positional argument: 'sig'"

    class Losing:
        """Stands for numba's call: takes a real SIGINT, swallows it, fails otherwise."""

        def __init__(self, interrupted):
            self.interrupted = interrupted

        def run(self, *args):
            if self.interrupted:
                try:
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(1.0)  # the handler raises at once
                except KeyboardInterrupt:
                    pass
            raise TypeError(lost)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            I._run_chunk(Losing(True))
        with pytest.raises(TypeError, match="missing 1 required"):
            I._run_chunk(Losing(False))
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, previous)
