"""Reliability, round 3 (issue 32): one command at a time in a directory, user files checked
before anything runs, the stiffness range the backends are tested to, SIGTERM during a
report, ``regress --update --set`` recorded, Dask workers that outlive a killed sweep, and
full disks under ``regress --update`` and ``calibrate --write``.

The real processes run the vertical no-apparent-mass verification case (≈ 0.03 s a run).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from crosscheck.cli import main
from crosscheck.locks import LOCK_NAME, hold, holder_of

from .conftest import MODELS, PAPER, ROOT, VERIFICATION

VERTICAL = VERIFICATION / "no_apparent_mass.toml"
AREA = "parachute.reference_area"
REFERENCE = ROOT / "reports" / "reference"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
POLL = 0.02  # s between two looks at a file or a process
BOUND = 3000  # looks (60 s): only guards against a hang, never a measure of speed

needs_proc = pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")


def _crosscheck(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "crosscheck.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        **kw,
    )


def _wait_for(condition, what: str):
    for _ in range(BOUND):
        value = condition()
        if value:
            return value
        time.sleep(POLL)
    raise AssertionError(f"never happened: {what}")


def _one_line(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], err
    return lines[0]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


HOLDER = """
import sys, time
from crosscheck.locks import hold
with hold(sys.argv[1], name=sys.argv[2] or None):
    print("held", flush=True)
    time.sleep(600)
"""


@pytest.fixture
def holder():
    """A real process that holds a directory's lock: ``start(dir, name=None) -> Popen``."""
    procs = []

    def start(directory, name=None):
        proc = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(directory), name or ""],
            stdout=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        procs.append(proc)
        assert proc.stdout.readline().strip() == "held"
        return proc

    yield start
    for proc in procs:
        proc.kill()
        proc.wait()


# ----------------------------------------------------------------------------- bug 1: locks
MC = ["sweep", VERTICAL, "--method", "montecarlo", "--vary", f"{AREA}=normal(0.062,0.002)"]
MC += ["--workers", "1", "--no-plots"]


@needs_proc
def test_a_second_montecarlo_study_into_the_same_out_is_refused_naming_the_first(tmp_path):
    """Issue 32's case: two studies (seeds 11 and 12) started into one fresh --out.  The
    second is refused in one line that names the first's pid (exit 2), and the first's
    tables hold its own draws only."""
    out = tmp_path / "mc"
    first = _crosscheck(*MC, "--samples", "40", "--seed", "11", "--out", out)
    try:
        lock = out / LOCK_NAME
        _wait_for(lambda: holder_of(lock).get("pid") == first.pid, "the first study's lock")
        # the first study is stopped while the second tries: it holds the lock however fast
        # or slow the machine is (no race between the two)
        os.kill(first.pid, signal.SIGSTOP)
        try:
            second = _crosscheck(*MC, "--samples", "40", "--seed", "12", "--out", out)
            _, err = second.communicate()
        finally:
            os.kill(first.pid, signal.SIGCONT)
        assert second.returncode == 2, err
        line = _one_line(err, f"--out {out}", "in use", f"pid {first.pid}", "sweep")
        assert "--seed 11" in line  # the holder's command line
        _, err = first.communicate()
        assert first.returncode == 0, err
    finally:
        first.kill()
        first.wait()
    results = pd.read_parquet(out / "results.parquet")
    design = pd.read_parquet(out / "design.parquet")
    assert len(results) == len(design) == 41  # the draws and the nominal case, each once
    merged = results.merge(design, on="case", suffixes=("", "_design"))
    assert (merged[AREA] == merged[f"{AREA}_design"]).all()  # every row is seed 11's draw
    assert json.loads((out / "sweep.json").read_text())["identity"]["seed"] == 11
    assert not (out / LOCK_NAME).exists()  # a normal end leaves no lock behind


def test_a_lock_left_by_a_killed_holder_is_taken_over(tmp_path, holder, capsys):
    """flock: the kernel releases the lock of a process killed with SIGKILL; its file, left
    behind, is taken over by the next command, which removes it at its end."""
    out = tmp_path / "mc"
    proc = holder(out)
    assert holder_of(out / LOCK_NAME)["pid"] == proc.pid
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (out / LOCK_NAME).exists()  # left behind, held by nobody
    code = main([*map(str, MC), "--samples", "4", "--seed", "11", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert (out / "results.parquet").is_file() and not (out / LOCK_NAME).exists()


def test_a_record_naming_a_live_pid_is_no_lock(tmp_path):
    """What holds a directory is the flock, not the pid written in the file: a record whose
    pid is alive (or reused by an unrelated process) does not keep the directory."""
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": os.getppid(), "command": "old"}))
    with hold(tmp_path):
        assert holder_of(tmp_path / LOCK_NAME)["pid"] == os.getpid()
    assert not (tmp_path / LOCK_NAME).exists()


def _tolerances(tmp_path) -> Path:
    root = tmp_path / "ref"
    root.mkdir()
    shutil.copy(REFERENCE / "tolerances.toml", root)
    return root


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    """A directory (with a tolerance file, for regress) held by one real process, and its
    run name ``lagrange`` by another: (directory, {"dir": pid, "run": pid})."""
    where = tmp_path_factory.mktemp("held")
    shutil.copy(REFERENCE / "tolerances.toml", where)
    procs = {}
    for key, name in (("dir", ""), ("run", "lagrange")):
        procs[key] = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(where), name],
            stdout=subprocess.PIPE,
            text=True,
            env=ENV,
        )
    try:
        for proc in procs.values():
            assert proc.stdout.readline().strip() == "held"
        yield where, {key: proc.pid for key, proc in procs.items()}
    finally:
        for proc in procs.values():
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("command", ["sweep", "montecarlo", "report", "regress", "run"])
def test_every_writing_command_is_refused_in_a_held_directory(command, held, capsys):
    """Each command that writes a directory, while another holds it: one line naming the
    holder's pid, exit 2, nothing written (and the holder's lock still there)."""
    where, pids = held
    argv = {
        "sweep": ["sweep", VERTICAL, "--vary", f"{AREA}=0.06,0.062", "--workers", "1"],
        "montecarlo": [*MC, "--samples", "4"],
        "report": ["report", VERTICAL, "--backends", "lagrange", "--no-errata"],
        "regress": ["regress", VERTICAL, "--update", "--backends", "lagrange"],
        "run": ["run", VERTICAL],
    }[command]
    option = "--reference" if command == "regress" else "--out"
    pid = pids["run" if command == "run" else "dir"]
    before = sorted(p.name for p in where.iterdir())
    assert main([*map(str, argv), option, str(where)]) == 2
    _one_line(capsys.readouterr().err, f"{option} {where}", "in use", f"pid {pid}")
    assert sorted(p.name for p in where.iterdir()) == before


def test_runs_of_other_backends_into_one_directory_are_not_held_by_each_other(
    tmp_path, holder, capsys
):
    """``run`` holds its output name, not the directory: a script that runs every backend
    into out/ at once still works."""
    holder(tmp_path, "newton")
    assert main(["run", str(VERTICAL), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "lagrange.csv").is_file()
    assert not (tmp_path / ".crosscheck-lagrange.lock").exists()


def test_a_reports_directory_holding_only_a_lock_file_counts_as_empty(tmp_path):
    """The lock file is crosscheck's own: it neither makes a directory "not empty" to a
    report nor enters its manifest."""
    from crosscheck.report.outdir import check_out, identity
    from crosscheck.scenario import load_scenario

    (tmp_path / LOCK_NAME).write_text("")
    (tmp_path / ".crosscheck-run-x.lock").write_text("")
    ident = identity(load_scenario(VERTICAL), VERTICAL)
    assert check_out(tmp_path, ident, ["index.html"]) is None
    (tmp_path / "thesis.tex").write_text("mine")  # a user's file still makes it foreign
    with pytest.raises(Exception, match="not empty"):
        check_out(tmp_path, ident, ["index.html"])


# ----------------------------------------------------------------------------- bug 6: files
@pytest.fixture
def nothing_runs(monkeypatch):
    """The report's backends may not run: a check that comes too late fails loudly."""

    def ran(*a, **k):
        raise AssertionError("the backends ran before the file was checked")

    monkeypatch.setattr("crosscheck.report.build.run_all", ran)


@pytest.mark.parametrize(
    "content, words",
    [
        (None, "cannot be read"),  # missing
        ("", "cannot be read"),  # empty
        ("time,v_b\n0,1\n1,2\n", "no 't' column"),
        ("t,vb\n0,1\n1,2\n", "not trajectory channels (docs/model.md): vb"),  # misspelt
        ("t,v_b\n", "at least two finite times"),  # a header only
        ("t,v_b\n1,1\n0,2\n", "increasing strictly"),
        ("t,v_b\n0,\n1,\n", "no finite value"),
        ("t,v_b\n0,fast\n1,2\n", "non-numeric"),
    ],
)
def test_a_bad_reference_curve_is_one_line_before_anything_runs(
    content, words, tmp_path, capsys, nothing_runs
):
    curve = tmp_path / "curve.csv"
    if content is not None:
        curve.write_text(content)
    out = tmp_path / "r"
    argv = ["report", str(VERTICAL), "--backends", "lagrange", "--no-errata", "--out", str(out)]
    assert main([*argv, "--reference-curve", str(curve)]) == 2
    _one_line(capsys.readouterr().err, "--reference-curve", str(curve), words)
    assert not out.exists()


@pytest.mark.parametrize("content", [None, "", "{", '{"points": 3}'])
def test_a_bad_softness_file_is_one_line_before_anything_runs(
    content, tmp_path, capsys, nothing_runs
):
    path = tmp_path / "softness.json"
    if content is not None:
        path.write_text(content)
    argv = ["report", str(VERTICAL), "--backends", "lagrange", "--no-errata"]
    assert main([*argv, "--out", str(tmp_path / "r"), "--softness", str(path)]) == 2
    _one_line(capsys.readouterr().err, "--softness", str(path))


@pytest.mark.parametrize("content", [None, "", "[default\n", "[default]\nv_b = { max_abs = -1 }\n"])
def test_a_bad_tolerance_file_is_one_line_before_anything_runs(
    content, tmp_path, capsys, monkeypatch
):
    from crosscheck.regression import session

    monkeypatch.setattr(session, "_execute", lambda *a: pytest.fail("a backend ran"))
    root = tmp_path / "ref"
    root.mkdir()
    if content is not None:
        (root / "tolerances.toml").write_text(content)
    argv = ["regress", str(VERTICAL), "--reference", str(root), "--update"]
    assert main([*argv, "--backends", "lagrange"]) == 2
    _one_line(capsys.readouterr().err, "tolerances.toml")


def test_a_resumed_study_with_a_corrupt_design_is_one_line_before_any_case(tmp_path, capsys):
    out = tmp_path / "mc"
    argv = [*map(str, MC), "--samples", "4", "--seed", "3", "--out", str(out)]
    assert main(argv) == 0
    (out / "design.parquet").write_bytes(b"not parquet")
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    _one_line(capsys.readouterr().err, "design.parquet")


# ----------------------------------------------------------------------------- bug 7: range
def test_the_stiffness_range_is_the_tested_one(tmp_path, capsys):
    """The schema accepts what every backend is documented and tested to handle, 1e7 N/m
    (docs/model.md, "Stiff risers"), and refuses more in one line naming its limit."""
    from crosscheck.scenario import load_scenario

    opening = MODELS / "zhu_liu_2009_opening.toml"
    assert load_scenario(opening, ["riser.stiffness=1e7"]).riser.stiffness == 1e7
    for value in ("1.0000001e7", "1e9"):
        assert main(["run", str(opening), "--set", f"riser.stiffness={value}"]) == 2
        _one_line(
            capsys.readouterr().err,
            "riser.stiffness",
            "must not exceed 1e+07",
            "the stiffest riser the backends are tested on",
        )


def test_newton_runs_the_stiffest_accepted_riser():
    """At the schema's limit newton finishes the opening (the issue's 1e9 did not in 300 s)
    and its peak tension agrees with lagrange's."""
    from crosscheck.backends import get_backend
    from crosscheck.scenario import load_scenario

    k = 1e7
    # the opening scenario's damping ratio (0.1) kept: c ∝ √k
    c = 17.0 * (k / 5e4) ** 0.5
    sets = ["simulation.stop_altitude=1480", f"riser.stiffness={k}", f"riser.damping={c}"]
    s = load_scenario(MODELS / "zhu_liu_2009_opening.toml", sets)
    newton, lagrange = (get_backend(n).run(s) for n in ("newton", "lagrange"))
    a, b = (r.meta["events"]["peak_tension"]["tension"] for r in (newton, lagrange))
    assert abs(a - b) <= 1e-6 * b  # measured: 5e-9 of the 23.1 kN peak


# ----------------------------------------------------------------------------- SIGTERM
@needs_proc
def test_sigterm_during_a_report_leaves_no_staging_directory(tmp_path):
    """As Ctrl-C: the workers end, the staging directory and the lock go, exit 143, one line;
    an earlier report in the directory stays as it was."""
    out = tmp_path / "r"
    argv = ["report", PAPER, "--backends", "lagrange,newton", "--no-errata", "--no-progress"]
    argv += ["--out", out]
    proc = _crosscheck(*argv, start_new_session=True)
    try:
        _wait_for(lambda: list(out.glob(".crosscheck-staging-*")), "the staging directory")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines()[-1] == "terminated", err
    assert "Traceback" not in err
    assert not out.exists() or not list(out.iterdir())  # created by it: removed, empty


# ----------------------------------------------------------------------------- regress --set
def test_regress_update_records_its_set_and_regress_checks_it(tmp_path, capsys, monkeypatch):
    """The overrides of ``--update --set`` are recorded; a regress in which they are not in
    effect is one FAIL line that says so (exit 1), without a run; the same values, written
    otherwise, pass; further --set values are what-ifs."""
    from crosscheck.regression import session

    root = _tolerances(tmp_path)
    base = ["regress", str(VERTICAL), "--reference", str(root), "--backends", "lagrange"]
    assert main([*base, "--update", "--set", f"{AREA}=0.07"]) == 0
    meta = json.loads((root / "no_apparent_mass" / "lagrange.json").read_text())
    assert meta["scenario"]["overrides"] == [f"{AREA}=0.07"]
    capsys.readouterr()
    with monkeypatch.context() as m:
        m.setattr(session, "_execute", lambda *a: pytest.fail("a run of another scenario"))
        assert main(base) == 1  # without the --set: the reference is of another scenario
        out = capsys.readouterr().out.splitlines()
        assert len(out) == 2 and out[1] == "regress: 0 passed, 1 failed", out
        for words in ("no_apparent_mass / lagrange: FAIL", f"written with --set {AREA}=0.07"):
            assert words in out[0], out
        assert "(it gives none)" in out[0] and "--update" in out[0]
        assert main([*base, "--set", f"{AREA}=0.06"]) == 1
        assert f"(it gives --set {AREA}=0.06)" in capsys.readouterr().out
    assert main([*base, "--set", f"{AREA} = 7e-2"]) == 0  # the same value, written otherwise
    # a what-if on top of the recorded --set runs and is compared, as against any reference
    capsys.readouterr()
    assert main([*base, "--set", f"{AREA}=0.07", "--set", "projectile.mass=13"]) == 1
    out = capsys.readouterr().out
    assert "max_abs" in out and "not in effect" not in out  # the table of the what-if


# ----------------------------------------------------------------------------- Dask watchdog
def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


@needs_proc
def test_dask_workers_end_when_the_sweep_is_killed(tmp_path):
    """kill -9 on a sweep on a LocalCluster: its worker processes end by themselves."""
    pytest.importorskip("dask.distributed")
    out = tmp_path / "dask"
    argv = [*MC, "--samples", "2000", "--seed", "1", "--executor", "dask", "--out", out]
    sweep = _crosscheck(*argv)
    workers: list[int] = []
    try:
        _wait_for(lambda: list(out.glob("parts/part-*.parquet")), "a first part: workers run")
        workers = [p for p in _children(sweep.pid) if _alive(p)]
        assert workers, "no worker process found"
        sweep.send_signal(signal.SIGKILL)
        sweep.wait()
        _wait_for(lambda: not any(_alive(p) for p in workers), "the workers' end")
    finally:
        sweep.kill()
        sweep.wait()
        for p in workers:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


# ----------------------------------------------------------------------------- full disks
def _full_disk(monkeypatch, under: Path):
    """Every file crosscheck replaces under ``under`` fails as on a full disk."""
    replace = os.replace

    def full(src, dst, *a, **k):
        if Path(dst).resolve().is_relative_to(under.resolve()):
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        return replace(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", full)


def test_a_full_disk_under_regress_update_is_one_line_and_keeps_the_old_reference(
    tmp_path, capsys, monkeypatch
):
    root = _tolerances(tmp_path)
    argv = ["regress", str(VERTICAL), "--reference", str(root), "--backends", "lagrange"]
    assert main([*argv, "--update"]) == 0
    folder = root / "no_apparent_mass"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    capsys.readouterr()
    _full_disk(monkeypatch, root)
    assert main([*argv, "--update", "--set", f"{AREA}=0.07"]) == 1
    err = capsys.readouterr().err
    _one_line(err, "cannot write", "lagrange", "No space left on device")
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert not (root / LOCK_NAME).exists()
    monkeypatch.undo()
    assert main(argv) == 0  # the old reference is whole


def test_a_full_disk_under_calibrate_write_is_one_line_and_the_file_untouched(
    tmp_path, capsys, monkeypatch
):
    scenario = tmp_path / "paper.toml"
    shutil.copy(PAPER, scenario)
    before = scenario.read_bytes()
    _full_disk(monkeypatch, tmp_path)
    argv = ["calibrate", str(scenario), "--backend", "point-mass", "--write"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    _one_line(err, "--write", str(scenario), "No space left on device")
    assert scenario.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["paper.toml"]  # no temporary file left
