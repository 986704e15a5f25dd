"""A compiled Dormand–Prince 8(5,3) integrator with dense output and event location.

The stepping, error control and dense output follow scipy's ``DOP853`` (same Butcher tables,
read from scipy at import) but the loop runs inside numba, so no Python is executed per
step.  Output is sampled on a fixed grid from the 7th-order interpolant, and events are
located on the same interpolant to ~1e-13 s.

``fun(t, y, p, out)`` writes dy/dt into ``out`` (no allocation per call) and
``events(t, y, p) -> g`` returns the event values; both are numba-jitted functions.  Event 0 is
terminal; every event is a downward crossing (g goes from > 0 to ≤ 0) and only its first
occurrence is recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dc

N_STAGES = 12
_A = np.ascontiguousarray(_dc.A[:N_STAGES, :N_STAGES])
_B = np.ascontiguousarray(_dc.B)
_C = np.ascontiguousarray(_dc.C[:N_STAGES])
_E3 = np.ascontiguousarray(_dc.E3)
_E5 = np.ascontiguousarray(_dc.E5)
_D = np.ascontiguousarray(_dc.D)
_A_EXTRA = np.ascontiguousarray(_dc.A[N_STAGES + 1 :])
_C_EXTRA = np.ascontiguousarray(_dc.C[N_STAGES + 1 :])

STATUS_OK = 0  # reached the terminal event
STATUS_MAX_TIME = 1  # reached t_end without the terminal event
STATUS_STEP_TOO_SMALL = -1
STATUS_NOT_FINITE = -2
STATUS_MAX_STEPS = -3
STATUS_TEXT = {
    STATUS_OK: "stopped at the terminal event",
    STATUS_MAX_TIME: "reached max_time",
    STATUS_STEP_TOO_SMALL: "step size became too small (stiff or singular dynamics)",
    STATUS_NOT_FINITE: "the state became NaN or infinite",
    STATUS_MAX_STEPS: "exceeded the maximum number of steps",
}


@dataclass(frozen=True)
class Solution:
    """Samples on the output grid, the exact terminal state last, and the event records."""

    t: np.ndarray
    y: np.ndarray  # (n, n_state)
    event_t: np.ndarray  # (n_events,), NaN when it did not occur
    event_y: np.ndarray  # (n_events, n_state)
    status: int
    n_steps: int
    n_rejected: int
    n_fev: int

    @property
    def message(self) -> str:
        return STATUS_TEXT[self.status]


@njit(cache=True)
def _rms_norm(x):
    return np.sqrt(np.mean(x * x))


@njit(cache=True, inline="always")
def _combine(y, h, coefficients, K, count, out):
    """out = y + h · Σ_{i < count} coefficients[i] K[i], the input of a Runge–Kutta stage."""
    for m in range(y.shape[0]):
        acc = 0.0
        for i in range(count):
            acc += coefficients[i] * K[i, m]
        out[m] = y[m] + h * acc


@njit  # not cached: numba cannot cache a function taking another jitted function
def _dense_coefficients(fun, p, t_old, h, y_old, y_new, f_new, K, F, ytmp):
    n = y_old.shape[0]
    n_extra = _A_EXTRA.shape[0]
    for j in range(n_extra):
        s = N_STAGES + 1 + j
        _combine(y_old, h, _A_EXTRA[j], K, s, ytmp)
        fun(t_old + _C_EXTRA[j] * h, ytmp, p, K[s])
    for m in range(n):
        delta = y_new[m] - y_old[m]
        F[0, m] = delta
        F[1, m] = h * K[0, m] - delta
        F[2, m] = 2.0 * delta - h * (f_new[m] + K[0, m])
    for r in range(_D.shape[0]):
        for m in range(n):
            acc = 0.0
            for i in range(K.shape[0]):
                acc += _D[r, i] * K[i, m]
            F[3 + r, m] = h * acc


@njit(cache=True)
def _interpolate(F, y_old, t_old, h, t):
    x = (t - t_old) / h
    y = np.zeros_like(y_old)
    m = F.shape[0]
    for i in range(m):
        y += F[m - 1 - i]
        if i % 2 == 0:
            y *= x
        else:
            y *= 1.0 - x
    return y + y_old


@njit  # not cached: numba cannot cache a function taking another jitted function
def _locate(events, p, F, y_old, t_old, h, k, g_old, g_new):
    """First root of event k in (t_old, t_old + h] by the Illinois method on the interpolant."""
    a, b, fa, fb = t_old, t_old + h, g_old, g_new
    side = 0
    for _ in range(200):
        if b - a <= 1e-14 * max(1.0, abs(b)):
            break
        c = (a * fb - b * fa) / (fb - fa)
        if not (a < c < b):
            c = 0.5 * (a + b)
        fc = events(c, _interpolate(F, y_old, t_old, h, c), p)[k]
        if fc > 0.0:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
    return b


@njit  # not cached: numba cannot cache a function taking another jitted function
def _integrate(
    fun, events, y0, t0, t_end, t_first, dt_out, p, rtol, atol, max_step, h_first, max_steps
):
    n = y0.shape[0]
    n_out_max = int((t_end - t_first) / dt_out) + 3
    t_out = np.empty(n_out_max)
    y_out = np.empty((n_out_max, n))
    K = np.empty((N_STAGES + 1 + _A_EXTRA.shape[0], n))
    F = np.empty((3 + _D.shape[0], n))
    ytmp = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    scale = np.empty(n)
    t, y = t0, y0.copy()
    f = np.empty(n)
    fun(t, y, p, f)
    n_fev = 1
    g_old = events(t, y, p)
    n_ev = g_old.shape[0]
    ev_t = np.full(n_ev, np.nan)
    ev_y = np.full((n_ev, n), np.nan)
    k_out = 0
    i_out = 0
    # sample at t_first if the integration starts there
    if abs(t_first - t0) <= 1e-12 * max(1.0, abs(t0)):
        t_out[0] = t0
        y_out[0] = y
        k_out = 1
        i_out = 1
    h = h_first
    if h <= 0.0:
        scale[:] = atol + np.abs(y) * rtol
        d0 = _rms_norm(y / scale)
        d1 = _rms_norm(f / scale)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h0, max_step)
    step_rejected = False
    n_steps = 0
    n_rej = 0
    status = STATUS_MAX_TIME
    while t < t_end:
        if n_steps >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if h < 1e-14 * max(1.0, abs(t)):
            status = STATUS_STEP_TOO_SMALL
            break
        h = min(h, max_step, t_end - t)
        # --- one DOP853 step, without allocations
        K[0, :] = f
        for s in range(1, N_STAGES):
            _combine(y, h, _A[s], K, s, ytmp)
            fun(t + _C[s] * h, ytmp, p, K[s])
        _combine(y, h, _B, K, N_STAGES, y_new)
        finite = np.all(np.isfinite(y_new))
        fun(t + h, y_new, p, f_new)
        K[N_STAGES, :] = f_new
        n_fev += N_STAGES
        e5 = 0.0
        e3 = 0.0
        for m in range(n):
            sc = atol + max(abs(y[m]), abs(y_new[m])) * rtol
            a5 = 0.0
            a3 = 0.0
            for i in range(N_STAGES + 1):
                a5 += _E5[i] * K[i, m]
                a3 += _E3[i] * K[i, m]
            e5 += (a5 / sc) ** 2
            e3 += (a3 / sc) ** 2
        if e5 == 0.0 and e3 == 0.0:
            err = 0.0
        else:
            err = h * e5 / np.sqrt((e5 + 0.01 * e3) * n)
        if not finite or not np.isfinite(err):
            err = np.inf
        if err >= 1.0:
            if not np.isfinite(err) and h < 1e-12:
                status = STATUS_NOT_FINITE
                break
            factor = 0.2 if not np.isfinite(err) else max(0.2, 0.9 * err ** (-1.0 / 8.0))
            h *= factor
            step_rejected = True
            n_rej += 1
            continue
        factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 8.0))
        if step_rejected:
            factor = min(1.0, factor)
        step_rejected = False
        n_steps += 1
        t_new = t + h
        g_new = events(t_new, y_new, p)
        # --- events and output in (t, t_new]
        dense_ready = False
        t_stop = np.inf
        for k in range(n_ev):
            if np.isnan(ev_t[k]) and g_old[k] > 0.0 and g_new[k] <= 0.0:
                if not dense_ready:
                    _dense_coefficients(fun, p, t, h, y, y_new, f_new, K, F, ytmp)
                    n_fev += K.shape[0] - N_STAGES - 1
                    dense_ready = True
                tk = _locate(events, p, F, y, t, h, k, g_old[k], g_new[k])
                ev_t[k] = tk
                ev_y[k] = _interpolate(F, y, t, h, tk)
                if k == 0:
                    t_stop = tk
        while k_out < n_out_max - 1:
            t_k = t_first + i_out * dt_out
            if t_k > t_new or t_k >= t_stop:
                break
            if t_k > t:
                if not dense_ready:
                    _dense_coefficients(fun, p, t, h, y, y_new, f_new, K, F, ytmp)
                    n_fev += K.shape[0] - N_STAGES - 1
                    dense_ready = True
                t_out[k_out] = t_k
                y_out[k_out] = y_new if t_k == t_new else _interpolate(F, y, t, h, t_k)
                k_out += 1
            i_out += 1
        if t_stop < np.inf:
            if k_out == 0 or t_out[k_out - 1] < t_stop:
                t_out[k_out] = t_stop
                y_out[k_out] = ev_y[0]
                k_out += 1
            status = STATUS_OK
            break
        t = t_new
        y[:] = y_new
        f[:] = f_new
        g_old = g_new
        h *= factor
    if status == STATUS_MAX_TIME and (k_out == 0 or t_out[k_out - 1] < t):
        t_out[k_out] = t
        y_out[k_out] = y
        k_out += 1
    return t_out[:k_out], y_out[:k_out], ev_t, ev_y, status, n_steps, n_rej, n_fev


def integrate(
    fun,
    events,
    y0,
    t0: float,
    t_end: float,
    dt_out: float,
    p: np.ndarray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_step: float = np.inf,
    first_step: float = 0.0,
    max_steps: int = 50_000_000,
) -> Solution:
    """Integrate y' = fun(t, y, p) from t0 until event 0 or t_end, sampling every dt_out from t0.

    Returns a :class:`Solution`; its last row is the exact terminal (or final) state.
    """
    t, y, ev_t, ev_y, status, n_steps, n_rej, n_fev = _integrate(
        fun,
        events,
        np.ascontiguousarray(y0, dtype=np.float64),
        float(t0),
        float(t_end),
        float(t0),
        float(dt_out),
        np.ascontiguousarray(p, dtype=np.float64),
        float(rtol),
        float(atol),
        float(max_step),
        float(first_step),
        int(max_steps),
    )
    return Solution(
        t=t,
        y=y,
        event_t=ev_t,
        event_y=ev_y,
        status=int(status),
        n_steps=int(n_steps),
        n_rejected=int(n_rej),
        n_fev=int(n_fev),
    )
