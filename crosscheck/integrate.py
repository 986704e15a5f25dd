"""A compiled Dormand–Prince 8(5,3) integrator with dense output, events and restarts.

The stepping, error control and dense output follow scipy's ``DOP853`` (same Butcher tables,
:mod:`crosscheck._dop853_tables`) but the loop runs inside numba, so no Python is executed per
step.  Output is sampled on a fixed grid from the 7th-order interpolant, and events are
located on the same interpolant to ~1e-13 s by the one locator of every backend (the Illinois
method of :mod:`crosscheck.locator`, its two steps compiled here).

A backend's right-hand side ``fun(t, y, p, out)`` writes dy/dt into ``out`` (no allocation
per call) and ``events(t, y, p) -> g`` returns the event values; both are numba-jitted
functions.  The integrator takes them as first-class functions of fixed signatures
(:data:`RHS_SIGNATURE`, :data:`EVENTS_SIGNATURE`), called through their addresses: so it is
compiled once for every backend, not once per right-hand side, and numba caches it, as it
caches each right-hand side.  A process after the first loads both from the cache instead of
compiling them (the cache's place is set in :mod:`crosscheck._numba_cache`).

Events are downward crossings of g, of three kinds (``kinds``):

- ``TERMINAL``: the first crossing ends the run, with the exact state there as the last row;
- ``RECORD``: the first crossing is recorded (time and state), once over the whole run;
- ``SWITCH``: g going from ≥ 0 to < 0 ends the current segment at the crossing: the caller
  changes the switch it stands for (a riser going slack) and restarts there.  The backend
  writes g so that it is positive inside the segment.

:func:`solve` runs the segments: it restarts at time breakpoints (where the right-hand side
jumps, such as the end of the canopy's filling) and at switches, lets ``configure`` set the
parameters of each segment, returns to Python every ``CHUNK_STEPS`` steps so that Ctrl-C and
a deadline (:mod:`crosscheck.deadline`) can stop it, and joins the samples.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numba import types as nbt
from numba.core.registry import CPUDispatcher

from . import _dop853_tables as _dc
from . import deadline
from ._kernel_cache import CACHE_DIRECTORY  # noqa: F401  (numba's cache, before the kernels)
from .errors import caused_by_interrupt
from .locator import MAX_ITERATIONS as MAX_LOCATOR_ITERATIONS
from .locator import illinois_point, illinois_update

N_STAGES = 12
_A = np.ascontiguousarray(_dc.A[:N_STAGES, :N_STAGES])
_B = np.ascontiguousarray(_dc.B)
_C = np.ascontiguousarray(_dc.C[:N_STAGES])
_E3 = np.ascontiguousarray(_dc.E3)
_E5 = np.ascontiguousarray(_dc.E5)
_D = np.ascontiguousarray(_dc.D)
_A_EXTRA = np.ascontiguousarray(_dc.A[N_STAGES + 1 :])
_C_EXTRA = np.ascontiguousarray(_dc.C[N_STAGES + 1 :])

TERMINAL, RECORD, SWITCH = 0, 1, 2
LOCATOR_RTOL = 1e-14  # an event's bracket on the interpolant, relative to max(1, |t|)

STATUS_OK = 0  # reached the terminal event
STATUS_MAX_TIME = 1  # reached t_end without the terminal event
STATUS_SWITCH = 2  # a SWITCH event ended the segment (internal to :func:`solve`)
STATUS_PAUSED = 3  # CHUNK_STEPS steps taken (internal to :func:`solve`)
STATUS_STEP_TOO_SMALL = -1
STATUS_NOT_FINITE = -2
STATUS_MAX_STEPS = -3
STATUS_TOO_MANY_SWITCHES = -4
STATUS_TEXT = {
    STATUS_OK: "stopped at the terminal event",
    STATUS_MAX_TIME: "reached max_time",
    STATUS_SWITCH: "a switching event",
    STATUS_PAUSED: "paused",
    STATUS_STEP_TOO_SMALL: "step size became too small (stiff or singular dynamics)",
    STATUS_NOT_FINITE: "the state or its error estimate became NaN or infinite",
    STATUS_MAX_STEPS: "exceeded the maximum number of steps (accepted and rejected)",
    STATUS_TOO_MANY_SWITCHES: "too many switching events (chattering)",
}
START, BREAKPOINT, PAUSED = -1, -2, -3  # the causes of a restart, besides a switch event
SAMPLE_BUFFER = 100_000  # output rows one kernel call holds
SAMPLES_PER_STEP = 1000  # a step spans at most this many output steps
CHUNK_STEPS = 20_000  # steps between two returns to Python (interrupt and deadline checks)


_SIGINTS = [0]  # Ctrl-Cs seen by :func:`_counting_sigint`'s handler


def _count_and_interrupt(signum, frame):
    _SIGINTS[0] += 1
    signal.default_int_handler(signum, frame)


@contextlib.contextmanager
def _counting_sigint():
    """Python's own Ctrl-C handler, which also counts the Ctrl-Cs (in the main thread, and
    only where that handler is the one installed)."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    signal.signal(signal.SIGINT, _count_and_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _run_chunk(kernel, *args):
    """One chunk of the compiled loop; a Ctrl-C that came while it ran is a KeyboardInterrupt.

    numba hands one back wrapped in a SystemError, and one that comes while it converts the
    right-hand side into a first-class function at the call, it loses: the conversion fails
    with a TypeError of its own (``_get_wrapper_address() missing 1 required positional
    argument``).  So a failure during which a Ctrl-C came is the Ctrl-C."""
    seen = _SIGINTS[0]
    with _counting_sigint():
        try:
            return kernel.run(*args)
        except Exception as exc:
            if caused_by_interrupt(exc) or _SIGINTS[0] != seen:
                raise KeyboardInterrupt from None
            raise


MAX_SWITCHES = 100_000


@dataclass(frozen=True)
class Solution:
    """Samples on the output grid, the exact terminal state last, and the event records.

    ``switch_t`` lists the times of the switching events; ``status`` is STATUS_OK,
    STATUS_MAX_TIME or a failure (negative).
    """

    t: np.ndarray
    y: np.ndarray  # (n, n_state)
    event_t: np.ndarray  # (n_events,), NaN when it did not occur (or not a RECORD/TERMINAL)
    event_y: np.ndarray  # (n_events, n_state)
    status: int
    n_steps: int
    n_rejected: int
    n_fev: int
    switch_t: np.ndarray
    switch_event: np.ndarray

    @property
    def message(self) -> str:
        return STATUS_TEXT[self.status]

    @property
    def failed(self) -> bool:
        return self.status < 0


# ---------------------------------------------------------------------------------- helpers
@njit(cache=True)
def _rms_norm(x):
    """√(mean of x²), as a loop (the order of np.mean's sum): no temporary array, and no
    compiled mean."""
    acc = 0.0
    for m in range(x.shape[0]):
        acc += x[m] * x[m]
    return math.sqrt(acc / x.shape[0])


@njit(cache=True)
def _combine(y, h, coefficients, K, count, out):
    """out = y + h · Σ_{i < count} coefficients[i] K[i], the input of a Runge–Kutta stage."""
    for m in range(y.shape[0]):
        acc = 0.0
        for i in range(count):
            acc += coefficients[i] * K[i, m]
        out[m] = y[m] + h * acc


@njit(cache=True)
def _copy(src, dst):
    """dst[:] = src, as a loop: a slice assignment compiles numba's shape-mismatch message
    (string formatting), a few seconds of every first compile."""
    for m in range(src.shape[0]):
        dst[m] = src[m]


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


# ------------------------------------------------------------------------------- the kernel
_F, _V = nbt.float64, nbt.float64[::1]
RHS_SIGNATURE = nbt.void(_F, _V, _V, _V)  # fun(t, y, p, out)
EVENTS_SIGNATURE = _V(_F, _V, _V)  # events(t, y, p) -> g
_INTEGRATE_ARGS = (
    nbt.FunctionType(RHS_SIGNATURE),
    nbt.FunctionType(EVENTS_SIGNATURE),
    _V,  # y0
    _F,  # t0
    _F,  # t_end
    _F,  # grid0
    nbt.int64,  # i_next
    _F,  # dt_out
    _V,  # p
    _F,  # rtol
    _F,  # atol
    _F,  # max_step
    _F,  # h_first
    nbt.int64,  # max_steps
    nbt.int64,  # chunk
    nbt.int64[::1],  # kinds
    _V,  # ev_t
    nbt.float64[:, ::1],  # ev_y
)


@njit(cache=True)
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


_illinois_point = njit(cache=True)(illinois_point)
_illinois_update = njit(cache=True)(illinois_update)


@njit(cache=True)
def _locate(events, p, F, y_old, t_old, h, k, g_old, g_new, strict):
    """The first crossing of event k in (t_old, t_old + h] by the Illinois method on the
    interpolant (:mod:`crosscheck.locator`): g > 0 → g ≤ 0, or with ``strict`` g ≥ 0 → g < 0."""
    a, b, fa, fb = t_old, t_old + h, g_old, g_new
    side = 0
    for _ in range(MAX_LOCATOR_ITERATIONS):
        c = _illinois_point(a, b, fa, fb, LOCATOR_RTOL)
        if np.isnan(c):
            break
        fc = events(c, _interpolate(F, y_old, t_old, h, c), p)[k]
        a, b, fa, fb, side = _illinois_update(a, b, fa, fb, side, c, fc, strict)
    return b


@njit(cache=True)
def _integrate(
    fun,
    events,
    y0,
    t0,
    t_end,
    grid0,
    i_next,
    dt_out,
    p,
    rtol,
    atol,
    max_step,
    h_first,
    max_steps,
    chunk,
    kinds,
    ev_t,
    ev_y,
):
    """One segment from (t0, y0) to t_end, a terminal event, a switch or ``chunk`` steps.

    Samples at grid0 + i·dt_out for i ≥ i_next with times in [t0, end of segment) (and t0
    itself when it is on the grid); a terminal event adds the exact stop state.  ``ev_t`` and
    ``ev_y`` (RECORD and TERMINAL events) are updated in place.
    """
    n = y0.shape[0]
    # the samples of a call are buffered; the call pauses before the buffer can overflow
    n_out_max = min(int((t_end - t0) / dt_out) + 3, SAMPLE_BUFFER)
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
    k_out = 0
    if i_next < 0:
        i_next = 0
    # a sample at the segment's start when it lies on the grid
    t_k = grid0 + i_next * dt_out
    while t_k < t0 - 1e-12 * max(1.0, abs(t0)):
        i_next += 1
        t_k = grid0 + i_next * dt_out
    if abs(t_k - t0) <= 1e-12 * max(1.0, abs(t0)):
        t_out[0] = t0
        _copy(y, y_out[0])
        k_out = 1
        i_next += 1
    h = h_first
    if not np.isfinite(h) or h <= 0.0:
        for m in range(n):
            scale[m] = atol + abs(y[m]) * rtol
        d0 = _rms_norm(y / scale)
        d1 = _rms_norm(f / scale)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5 or not np.isfinite(d0 / d1)) else 0.01 * d0 / d1
        h = min(h0, max_step)
    step_rejected = False
    n_steps = 0
    n_rej = 0
    status = STATUS_MAX_TIME
    switch_k = -1
    tried = 0
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if tried >= chunk or (
            n_out_max == SAMPLE_BUFFER and k_out + SAMPLES_PER_STEP + 2 > n_out_max
        ):
            status = STATUS_PAUSED
            break
        if not (h >= 1e-14 * max(1.0, abs(t))):  # also catches a NaN step
            status = STATUS_STEP_TOO_SMALL if np.isfinite(h) else STATUS_NOT_FINITE
            break
        tried += 1
        h = min(h, max_step, t_end - t, SAMPLES_PER_STEP * dt_out)
        # --- one DOP853 step, without allocations
        _copy(f, K[0])
        for s in range(1, N_STAGES):
            _combine(y, h, _A[s], K, s, ytmp)
            fun(t + _C[s] * h, ytmp, p, K[s])
        _combine(y, h, _B, K, N_STAGES, y_new)
        finite = np.all(np.isfinite(y_new))
        fun(t + h, y_new, p, f_new)
        _copy(f_new, K[N_STAGES])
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
        if not finite or not np.all(np.isfinite(f_new)) or not np.isfinite(err):
            err = np.inf
        if not (err < 1.0):
            if not np.isfinite(err) and h < 1e-12 * max(1.0, abs(t)):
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
        # --- events in (t, t_new]: the earliest terminal or switching one ends the segment
        dense_ready = False
        t_stop = np.inf
        for k in range(n_ev):
            kind = kinds[k]
            if kind == 2:
                crossed = g_old[k] >= 0.0 and g_new[k] < 0.0
            else:
                crossed = np.isnan(ev_t[k]) and g_old[k] > 0.0 and g_new[k] <= 0.0
            if not crossed:
                continue
            if not dense_ready:
                _dense_coefficients(fun, p, t, h, y, y_new, f_new, K, F, ytmp)
                n_fev += K.shape[0] - N_STAGES - 1
                dense_ready = True
            tk = _locate(events, p, F, y, t, h, k, g_old[k], g_new[k], kind == 2)
            if kind == 1:
                ev_t[k] = tk
                _copy(_interpolate(F, y, t, h, tk), ev_y[k])
            elif tk < t_stop:
                t_stop = tk
                switch_k = k
        # --- samples in (t, min(t_new, t_stop)); at t_new only when the segment goes on
        while k_out < n_out_max - 1:
            t_k = grid0 + i_next * dt_out
            if t_k > t_new or t_k >= t_stop or (t_k >= t_end and t_new >= t_end):
                break
            if t_k > t:
                if t_k == t_new:
                    _copy(y_new, y_out[k_out])
                else:
                    if not dense_ready:
                        _dense_coefficients(fun, p, t, h, y, y_new, f_new, K, F, ytmp)
                        n_fev += K.shape[0] - N_STAGES - 1
                        dense_ready = True
                    _copy(_interpolate(F, y, t, h, t_k), y_out[k_out])
                t_out[k_out] = t_k
                k_out += 1
            i_next += 1
        if t_stop < np.inf:
            y_stop = _interpolate(F, y, t, h, t_stop)
            if kinds[switch_k] == 0:
                ev_t[switch_k] = t_stop
                _copy(y_stop, ev_y[switch_k])
                t_out[k_out] = t_stop
                _copy(y_stop, y_out[k_out])
                k_out += 1
                status = STATUS_OK
            else:
                status = STATUS_SWITCH
            t = t_stop
            _copy(y_stop, y)
            break
        t = t_new
        _copy(y_new, y)
        _copy(f_new, f)
        g_old = g_new
        h *= factor
    return (t_out[:k_out], y_out[:k_out], status, t, y, h, n_steps, n_rej, n_fev, switch_k, i_next)


_compiled = False


def _load_integrator() -> None:
    """Compile (or load from the cache) the one integrator, and allow no other signature:
    a call with jitted functions then converts them to first-class functions instead of
    compiling a copy for their own types."""
    global _compiled
    if not _compiled and isinstance(_integrate, CPUDispatcher):
        _integrate.compile(_INTEGRATE_ARGS)
        _integrate.disable_compile()
    _compiled = True


@dataclass(frozen=True)
class Kernel:
    """A right-hand side and its events, ready for the shared integrator (see
    :func:`specialize`)."""

    name: str
    fun: Callable
    events: Callable

    def run(self, *args):
        """One call of the compiled integrator (``_integrate``'s arguments after the pair)."""
        _load_integrator()
        for f, signature in ((self.fun, RHS_SIGNATURE), (self.events, EVENTS_SIGNATURE)):
            if isinstance(f, CPUDispatcher) and signature.args not in f.overloads:
                f.compile(signature)
        return _integrate(self.fun, self.events, *args)


def specialize(fun, events) -> Kernel:
    """The kernel of ``fun`` and ``events``: numba-jitted functions of the signatures
    :data:`RHS_SIGNATURE` and :data:`EVENTS_SIGNATURE`, compiled (or loaded from numba's
    cache, when they are jitted with ``cache=True``) at the first run."""
    name = getattr(fun, "py_func", fun)  # a plain function with NUMBA_DISABLE_JIT
    return Kernel(name=f"{name.__module__}.{name.__qualname__}", fun=fun, events=events)


def solve(
    kernel: Kernel,
    y0,
    t0: float,
    t_end: float,
    dt_out: float,
    p: np.ndarray,
    *,
    kinds: Sequence[int],
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_step: float = np.inf,
    first_step: float = 0.0,
    max_steps: int = 50_000_000,
    breakpoints: Sequence[float] = (),
    configure: Callable[[np.ndarray, float, np.ndarray, int], np.ndarray] | None = None,
) -> Solution:
    """Integrate y' = fun(t, y, p) from t0 to a terminal event or t_end, sampling every dt_out
    from t0; the last row is the exact terminal (or final) state.

    ``breakpoints`` are times in (t0, t_end) where the right-hand side jumps: a segment ends
    there and the next one starts afresh.  ``configure(p, t, y, cause)`` returns the
    parameters for the segment that starts at (t, y): ``cause`` is −1 at the start, −2 at a
    breakpoint, or the index of the SWITCH event that ended the previous segment.
    """
    kinds_a = np.asarray(kinds, dtype=np.int64)
    y = np.ascontiguousarray(y0, dtype=np.float64)
    n_ev = len(kinds_a)
    ev_t = np.full(n_ev, np.nan)
    ev_y = np.full((n_ev, y.shape[0]), np.nan)
    stops = [b for b in sorted(breakpoints) if t0 < b < t_end] + [float(t_end)]
    pieces_t, pieces_y, switch_t, switch_k = [], [], [], []
    n_steps = n_rej = n_fev = 0
    t, h, i_next, cause = float(t0), float(first_step), 0, START
    params = np.ascontiguousarray(p, dtype=np.float64)
    status = STATUS_MAX_TIME
    for seg_end in stops:
        while t < seg_end:
            if cause != PAUSED and configure is not None:
                params = np.ascontiguousarray(configure(params, t, y, cause), dtype=np.float64)
            deadline.check()
            ts, ys, status, t, y, h, ns, nr, nf, k, i_next = _run_chunk(
                kernel,
                y,
                t,
                float(seg_end),
                float(t0),
                i_next,
                float(dt_out),
                params,
                float(rtol),
                float(atol),
                float(max_step),
                h,
                max_steps - n_steps - n_rej,
                CHUNK_STEPS,
                kinds_a,
                ev_t,
                ev_y,
            )
            n_steps, n_rej, n_fev = n_steps + ns, n_rej + nr, n_fev + nf
            pieces_t.append(ts)
            pieces_y.append(ys)
            if status == STATUS_SWITCH:
                switch_t.append(t)
                switch_k.append(k)
                cause = int(k)
                if len(switch_t) > MAX_SWITCHES:
                    status = STATUS_TOO_MANY_SWITCHES
                    break
                continue
            if status == STATUS_PAUSED:
                cause = PAUSED
                continue
            break
        if status != STATUS_MAX_TIME:
            break
        cause = BREAKPOINT
    t_all = np.concatenate(pieces_t) if pieces_t else np.empty(0)
    y_all = np.concatenate(pieces_y) if pieces_y else np.empty((0, y.shape[0]))
    if status == STATUS_MAX_TIME and (len(t_all) == 0 or t_all[-1] < t):
        t_all = np.append(t_all, t)
        y_all = np.vstack((y_all, y[None, :]))
    elif status < 0 and (len(t_all) == 0 or t_all[-1] < t):
        t_all = np.append(t_all, t)  # where it failed, for the message
        y_all = np.vstack((y_all, y[None, :]))
    return Solution(
        t=t_all,
        y=y_all,
        event_t=ev_t,
        event_y=ev_y,
        status=int(status),
        n_steps=int(n_steps),
        n_rejected=int(n_rej),
        n_fev=int(n_fev),
        switch_t=np.asarray(switch_t),
        switch_event=np.asarray(switch_k, dtype=int),
    )


def precompile(kernel: Kernel, y0, t0: float, p: np.ndarray, kinds: Sequence[int]) -> None:
    """Load (or compile) ``kernel`` with a very short run, so that wall times exclude it."""
    solve(kernel, y0, t0, t0 + 1e-9, 1.0, p, kinds=kinds)
