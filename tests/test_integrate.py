"""The compiled DOP853 against exact solutions and scipy's DOP853."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from crosscheck.integrate import STATUS_MAX_TIME, STATUS_OK, integrate


@njit
def oscillator(t, y, p, out):
    out[0] = y[1]
    out[1] = -(p[0] ** 2) * y[0]


@njit
def oscillator_events(t, y, p):
    return np.array([y[0] + 0.5, y[0] - 0.2])


def test_exact_solution_output_grid_and_events():
    w = 2.0
    sol = integrate(
        oscillator,
        oscillator_events,
        np.array([1.0, 0.0]),
        0.0,
        10.0,
        0.05,
        np.array([w]),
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


def test_matches_scipy_dop853_and_reaches_t_end():
    p = np.array([0.7])
    sol = integrate(decay, never, np.array([1.0, 2.0]), 0.0, 5.0, 0.1, p, rtol=1e-10, atol=1e-12)
    assert sol.status == STATUS_MAX_TIME and sol.t[-1] == pytest.approx(5.0)

    def f(t, y):
        out = np.empty(2)
        decay(t, y, p, out)
        return out

    ref = solve_ivp(f, (0, 5), [1.0, 2.0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=sol.t)
    assert np.max(np.abs(sol.y - ref.y.T)) < 1e-9
