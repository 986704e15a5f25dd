"""The compiled DOP853 against exact solutions and scipy's DOP853, and its restarts."""

from __future__ import annotations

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


@njit
def oscillator(t, y, p, out):
    out[0] = y[1]
    out[1] = -(p[0] ** 2) * y[0]


@njit
def oscillator_events(t, y, p):
    return np.array([y[0] + 0.5, y[0] - 0.2])


OSCILLATOR = specialize(oscillator, oscillator_events, cache=False)


def test_exact_solution_output_grid_and_events():
    w = 2.0
    sol = solve(
        OSCILLATOR,
        np.array([1.0, 0.0]),
        0.0,
        10.0,
        0.05,
        np.array([w]),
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


@njit
def decay(t, y, p, out):
    out[:] = -p[0] * y * (1.0 + 0.5 * np.sin(t))


@njit
def never(t, y, p):
    return np.array([1.0])


DECAY = specialize(decay, never, cache=False)


def test_matches_scipy_dop853_and_reaches_t_end():
    p = np.array([0.7])
    sol = solve(
        DECAY, np.array([1.0, 2.0]), 0.0, 5.0, 0.1, p, kinds=(RECORD,), rtol=1e-10, atol=1e-12
    )
    assert sol.status == STATUS_MAX_TIME and sol.t[-1] == pytest.approx(5.0)

    def f(t, y):
        out = np.empty(2)
        decay(t, y, p, out)
        return out

    ref = solve_ivp(f, (0, 5), [1.0, 2.0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=sol.t)
    assert np.max(np.abs(sol.y - ref.y.T)) < 1e-9


def test_breakpoints_and_chunks_leave_the_samples_on_the_grid(monkeypatch):
    """Restarts at breakpoints and every few steps (the interrupt checks) change nothing."""
    import crosscheck.integrate as I

    p = np.array([0.7])
    y0 = np.array([1.0, 2.0])
    ref = solve(DECAY, y0, 0.0, 5.0, 0.1, p, kinds=(RECORD,), rtol=1e-10, atol=1e-12)
    monkeypatch.setattr(I, "CHUNK_STEPS", 3)
    got = solve(
        DECAY,
        y0,
        0.0,
        5.0,
        0.1,
        p,
        kinds=(RECORD,),
        rtol=1e-10,
        atol=1e-12,
        breakpoints=(1.234, 2.5, 4.0),
    )
    assert np.allclose(got.t, ref.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(got.y - ref.y)) < 1e-9
    assert len(got.t) == len(ref.t) == 51


@njit
def bouncing(t, y, p, out):
    """A ball under gravity that is pushed by a stiff spring below y = 0 (mode p[1])."""
    out[0] = y[1]
    out[1] = -9.81 + (-p[0] * y[0] if p[1] == 1.0 else 0.0)


@njit
def bouncing_events(t, y, p):
    # SWITCH: positive inside the segment (in the air: y > 0; in the spring: y < 0)
    return np.array([1.0, y[0] if p[1] == 0.0 else -y[0]])


BOUNCING = specialize(bouncing, bouncing_events, cache=False)


def test_switch_events_restart_at_the_exact_crossings():
    k = 1e4

    def configure(p, t, y, cause):
        q = p.copy()
        if cause == 1:
            q[1] = 1.0 - p[1]
        return q

    h0 = 1.0
    sol = solve(
        BOUNCING,
        np.array([h0, 0.0]),
        0.0,
        2.0,
        0.01,
        np.array([k, 0.0]),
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
    # x(τ) = −g/k (1 − cos ωτ) − v sin(ωτ)/ω; solve x = 0 for the first τ > 0
    from scipy.optimize import brentq

    def x(tau):
        return -9.81 / k * (1 - np.cos(omega * tau)) - v_hit * np.sin(omega * tau) / omega

    tau_out = brentq(x, 0.5 * np.pi / omega, 1.5 * np.pi / omega)
    assert sol.switch_t[1] == pytest.approx(t_hit + tau_out, abs=1e-10)
    assert np.all(np.diff(sol.t) > 0)


@njit
def blows_up(t, y, p, out):
    out[0] = y[0] * y[0]


NONLINEAR = specialize(blows_up, never, cache=False)


def test_a_singularity_is_a_failure_not_a_hang():
    sol = solve(NONLINEAR, np.array([1.0]), 0.0, 2.0, 0.1, np.zeros(1), kinds=(RECORD,))
    assert sol.failed and sol.status != STATUS_MAX_TIME


@pytest.mark.parametrize("tol", [np.inf, np.nan])
def test_non_finite_tolerances_end(tol):
    """A NaN or infinite tolerance (settings refuse them; the integrator must still end)."""
    sol = solve(
        DECAY,
        np.array([1.0, 2.0]),
        0.0,
        5.0,
        0.1,
        np.array([0.7]),
        kinds=(RECORD,),
        rtol=tol,
        atol=tol,
        max_steps=10_000,
    )
    assert sol.n_steps + sol.n_rejected <= 10_000
    assert sol.status in (STATUS_MAX_TIME, STATUS_NOT_FINITE, STATUS_MAX_STEPS) or sol.failed


def test_rejected_steps_count_toward_the_step_limit():
    sol = solve(
        NONLINEAR, np.array([1.0]), 0.0, 2.0, 0.1, np.zeros(1), kinds=(RECORD,), max_steps=50
    )
    assert sol.failed and sol.n_steps + sol.n_rejected <= 50 + 1


def test_the_tables_are_scipys():
    from scipy.integrate._ivp import dop853_coefficients as dc

    from crosscheck import _dop853_tables as ours

    for name in ("C", "A", "B", "E3", "E5", "D"):
        assert np.array_equal(getattr(ours, name), getattr(dc, name)), name
    assert ours.N_STAGES == dc.N_STAGES
