"""The one event locator: the Illinois method on a bracket, over any function of time.

Plain Python and numba-compilable alike (it imports only :mod:`math`).  The iteration is
two functions, the next trial point and the bracket's update, so that a caller evaluates the
function itself: :mod:`crosscheck.integrate` compiles both with numba and evaluates its
events on DOP853's dense output (a function passed to a compiled function would keep numba
from caching the integrator), and :func:`illinois` drives them over a Python callable for
the fixed-step engines (:mod:`crosscheck.backends.stepping`), where each trial is a fresh
step of the engine from the step's start.

Order.  The Illinois method (a regula falsi whose retained end's value is halved when the
same end is kept twice) converges superlinearly, with order 3^(1/3) ≈ 1.44 per evaluation,
and never leaves its bracket; it stops when the bracket is below ``rtol``·max(1, |b|).  The
located time is then exact, to that bracket, for the function it is given: so an event is as
accurate as the solution it is found on (DOP853's 7th-order interpolant, or a fixed-step
engine's own step of length τ, which has the method's own order and no interpolation error).
"""

from __future__ import annotations

import math

MAX_ITERATIONS = 200


def illinois_point(a, b, fa, fb, rtol):
    """The next trial point inside the bracket (a, b) with values fa, fb at its ends: the
    secant's root, or the midpoint when that is not strictly inside; NaN when the bracket is
    already below ``rtol``·max(1, |b|) (located)."""
    if b - a <= rtol * max(1.0, abs(b)):
        return math.nan
    c = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
    if not (a < c < b):
        c = 0.5 * (a + b)
    return c


def illinois_update(a, b, fa, fb, side, c, fc, strict):
    """The bracket (a, b, fa, fb, side) after the value fc at the trial point c: c replaces
    the end on its side; the other end's value is halved when it is kept a second time
    (Illinois).  Before the crossing means fc > 0, or fc ≥ 0 with ``strict``."""
    before = fc >= 0.0 if strict else fc > 0.0
    if before:
        if side == -1:
            fb *= 0.5
        return c, b, fc, fb, -1
    if side == 1:
        fa *= 0.5
    return a, c, fa, fc, 1


def illinois(f, a, b, fa, fb, strict, rtol):
    """The first crossing of ``f(t)`` in (a, b] (Illinois method); returns the end b of the
    last bracket, the first point found past the crossing.

    ``a`` is before the crossing and ``b`` after it: before means f > 0 (or f ≥ 0 with
    ``strict``), after its negation; ``fa``, ``fb`` are the values there.  The iteration
    ends when b − a ≤ ``rtol``·max(1, |b|), or after :data:`MAX_ITERATIONS` evaluations.
    The compiled integrator runs the same two steps (:func:`illinois_point`,
    :func:`illinois_update`) in its own loop, on its interpolant.
    """
    side = 0
    for _ in range(MAX_ITERATIONS):
        c = illinois_point(a, b, fa, fb, rtol)
        if c != c:  # NaN: located
            break
        a, b, fa, fb, side = illinois_update(a, b, fa, fb, side, c, f(c), strict)
    return b
