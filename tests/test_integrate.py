"""The compiled DOP853 against exact solutions and scipy's DOP853, and its restarts."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from crosscheck.integrate import (
    RECORD,
    STATUS_MAX_STEPS,
    STATUS_MAX_TIME,
    STATUS_NOT_FINITE,
    STATUS_OK,
    SWITCH,
    TERMINAL,
    solve,
    specialize,
)

from .conftest import PAPER, ROOT

OSC, DEC, BOUNCE, BLOW = 0.0, 1.0, 2.0, 3.0  # p[0]: the problem (one kernel, one compile)


@njit(cache=True)
def problems(t, y, p, out):
    """p[0] picks: an oscillator (ω = p[1]), a decay (rate p[1]), a ball bouncing on a stiff
    spring (k = p[1], mode p[2]: 0 in the air, 1 in the spring), or y' = y² (blows up).
    (Element by element, as in the backends: a slice assignment compiles numba's
    shape-mismatch message, about 2 s.)"""
    if p[0] == OSC:
        out[0] = y[1]
        out[1] = -(p[1] ** 2) * y[0]
    elif p[0] == DEC:
        for i in range(y.shape[0]):
            out[i] = -p[1] * y[i] * (1.0 + 0.5 * np.sin(t))
    elif p[0] == BOUNCE:
        out[0] = y[1]
        out[1] = -9.81 + (-p[1] * y[0] if p[2] == 1.0 else 0.0)
    else:
        for i in range(y.shape[0]):
            out[i] = y[i] * y[i]


@njit(cache=True)
def problem_events(t, y, p):
    if p[0] == OSC:
        return np.array([y[0] + 0.5, y[0] - 0.2])
    if p[0] == BOUNCE:
        # SWITCH: positive inside the segment (in the air: y > 0; in the spring: y < 0)
        return np.array([1.0, y[0] if p[2] == 0.0 else -y[0]])
    return np.array([1.0, 1.0])


KERNEL = specialize(problems, problem_events)


def test_exact_solution_output_grid_and_events():
    w = 2.0
    sol = solve(
        KERNEL,
        np.array([1.0, 0.0]),
        0.0,
        10.0,
        0.05,
        np.array([OSC, w, 0.0]),
        kinds=(TERMINAL, RECORD),
        rtol=1e-12,
        atol=1e-12,
    )
    assert sol.status == STATUS_OK
    t_stop = np.arccos(-0.5) / w
    assert sol.t[-1] == pytest.approx(t_stop, abs=1e-12)
    assert sol.event_t[1] == pytest.approx(np.arccos(0.2) / w, abs=1e-12)
    # samples at exactly k·dt, then the exact stop
    k = np.arange(len(sol.t) - 1)
    assert np.array_equal(sol.t[:-1], k * 0.05)
    assert np.max(np.abs(sol.y[:, 0] - np.cos(w * sol.t))) < 1e-10
    assert sol.y[-1, 0] == pytest.approx(-0.5, abs=1e-12)


DECAY_P = np.array([DEC, 0.7, 0.0])


def _decay(**kw):
    return solve(KERNEL, np.array([1.0, 2.0]), 0.0, 5.0, 0.1, DECAY_P, kinds=(RECORD, RECORD), **kw)


def test_matches_scipy_dop853_and_reaches_t_end():
    sol = _decay(rtol=1e-10, atol=1e-12)
    assert sol.status == STATUS_MAX_TIME and sol.t[-1] == pytest.approx(5.0)

    def f(t, y):
        out = np.empty(2)
        problems(t, y, DECAY_P, out)
        return out

    ref = solve_ivp(f, (0, 5), [1.0, 2.0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=sol.t)
    assert np.max(np.abs(sol.y - ref.y.T)) < 1e-9


def test_breakpoints_and_chunks_leave_the_samples_on_the_grid(monkeypatch):
    """Restarts at breakpoints and every few steps (the interrupt checks) change nothing."""
    import crosscheck.integrate as I

    ref = _decay(rtol=1e-10, atol=1e-12)
    monkeypatch.setattr(I, "CHUNK_STEPS", 3)
    got = _decay(rtol=1e-10, atol=1e-12, breakpoints=(1.234, 2.5, 4.0))
    assert np.allclose(got.t, ref.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(got.y - ref.y)) < 1e-9
    assert len(got.t) == len(ref.t) == 51


def test_switch_events_restart_at_the_exact_crossings():
    k = 1e4

    def configure(p, t, y, cause):
        q = p.copy()
        if cause == 1:
            q[2] = 1.0 - p[2]
        return q

    h0 = 1.0
    sol = solve(
        KERNEL,
        np.array([h0, 0.0]),
        0.0,
        2.0,
        0.01,
        np.array([BOUNCE, k, 0.0]),
        kinds=(RECORD, SWITCH),
        rtol=1e-12,
        atol=1e-12,
        configure=configure,
    )
    v_hit = np.sqrt(2 * 9.81 * h0)
    t_hit = v_hit / 9.81
    assert sol.switch_t[0] == pytest.approx(t_hit, abs=1e-10)
    # in the spring the ball follows x'' = −g − k x; it leaves when x returns to 0
    omega = np.sqrt(k)
    from scipy.optimize import brentq

    def x(tau):
        return -9.81 / k * (1 - np.cos(omega * tau)) - v_hit * np.sin(omega * tau) / omega

    tau_out = brentq(x, 0.5 * np.pi / omega, 1.5 * np.pi / omega)
    assert sol.switch_t[1] == pytest.approx(t_hit + tau_out, abs=1e-10)
    assert np.all(np.diff(sol.t) > 0)


BLOW_P = np.array([BLOW, 0.0, 0.0])


def test_a_singularity_is_a_failure_not_a_hang():
    sol = solve(KERNEL, np.array([1.0]), 0.0, 2.0, 0.1, BLOW_P, kinds=(RECORD, RECORD))
    assert sol.failed and sol.status != STATUS_MAX_TIME


@pytest.mark.parametrize("tol", [np.inf, np.nan])
def test_non_finite_tolerances_end(tol):
    """A NaN or infinite tolerance (settings refuse them; the integrator must still end)."""
    sol = _decay(rtol=tol, atol=tol, max_steps=10_000)
    assert sol.n_steps + sol.n_rejected <= 10_000
    assert sol.status in (STATUS_MAX_TIME, STATUS_NOT_FINITE, STATUS_MAX_STEPS) or sol.failed


def test_rejected_steps_count_toward_the_step_limit():
    sol = solve(
        KERNEL, np.array([1.0]), 0.0, 2.0, 0.1, BLOW_P, kinds=(RECORD, RECORD), max_steps=50
    )
    assert sol.failed and sol.n_steps + sol.n_rejected <= 50 + 1


def test_the_tables_are_scipys():
    from scipy.integrate._ivp import dop853_coefficients as dc

    from crosscheck import _dop853_tables as ours

    for name in ("C", "A", "B", "E3", "E5", "D"):
        assert np.array_equal(getattr(ours, name), getattr(dc, name)), name
    assert ours.N_STAGES == dc.N_STAGES


SECOND_PROCESS = """
import sys
from numba.core import event

compiled = []


class Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)

    def on_end(self, ev):
        pass


event.register("numba:compile", Count())
from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario

scenario = load_scenario(sys.argv[1], ["simulation.stop_altitude=1300"])
get_backend("point-mass").run(scenario)  # its kernel, after the ballistic phase's
print(len(compiled), compiled.count("_integrate"), ",".join(sorted(set(compiled))) or "-")
"""


def test_a_process_after_the_first_compiles_nothing():
    """The first process loads its kernels (the ballistic phase's and point-mass's) from the
    package's cache, or compiles and caches them; the next one compiles nothing.  numba
    reports a compilation as a 'numba:compile' event, and a kernel loaded from the cache as
    none.  (The integrator compiles once for every kernel: its further compiles are
    disabled, so a second one would fail the run.)"""
    runs = [
        subprocess.run(
            [sys.executable, "-c", SECOND_PROCESS, str(PAPER)],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            env={k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"},
        ).stdout.split()
        for _ in range(2)
    ]
    assert int(runs[0][1]) <= 1, runs[0]  # the integrator at most once
    assert runs[1] == ["0", "0", "-"], f"compiled in the second process: {runs[1][2]}"


def test_what_the_cache_holds_does_not_change_the_source_digest():
    """``symbolic`` writes generated modules into the cache directory, which for an installed
    package is inside it (``__pycache__``): the digest, and so the cache, must not move."""
    from crosscheck import _numba_cache

    before = _numba_cache.source_digest()
    directory = _numba_cache.PACKAGE / "__pycache__" / f"numba-{before}"
    directory.mkdir(parents=True, exist_ok=True)
    probe = directory / f"probe-{os.getpid()}.py"
    probe.write_text("X = 1\n")
    try:
        assert _numba_cache.source_digest() == before
    finally:
        probe.unlink()
