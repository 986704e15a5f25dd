"""Interpolation within a fixed step, for the drivers of the fixed-step engines (Exudyn,
MuJoCo) and their stepping layer: the stop altitude's first guess, the design crossing, the
closest approach and samples inside a step."""

from __future__ import annotations


def cubic_hermite(tau, h, y0, v0, y1, v1):
    """(y, ẏ) at τ ∈ [0, h] of the cubic Hermite interpolant of values and rates."""
    s = tau / h
    y = (
        (2 * s**3 - 3 * s**2 + 1) * y0
        + (s**3 - 2 * s**2 + s) * h * v0
        + (3 * s**2 - 2 * s**3) * y1
        + (s**3 - s**2) * h * v1
    )
    dy = (
        (6 * s**2 - 6 * s) * y0
        + (3 * s**2 - 4 * s + 1) * h * v0
        + (6 * s - 6 * s**2) * y1
        + (3 * s**2 - 2 * s) * h * v1
    ) / h
    return y, dy


def quintic_hermite(tau: float, h: float, y0, v0, a0, y1, v1, a1):
    """(y, ẏ, ÿ) at τ ∈ [0, h] of the quintic matching value, rate and acceleration at both ends.

    Errors O(h⁶), O(h⁵), O(h⁴): below those of the integrators it serves (DOPRI5).
    """
    s = tau / h
    s2, s3, s4, s5 = s * s, s**3, s**4, s**5
    b = (
        1 - 10 * s3 + 15 * s4 - 6 * s5,
        s - 6 * s3 + 8 * s4 - 3 * s5,
        0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
        10 * s3 - 15 * s4 + 6 * s5,
        -4 * s3 + 7 * s4 - 3 * s5,
        0.5 * s3 - s4 + 0.5 * s5,
    )
    d1 = (
        -30 * s2 + 60 * s3 - 30 * s4,
        1 - 18 * s2 + 32 * s3 - 15 * s4,
        s - 4.5 * s2 + 6 * s3 - 2.5 * s4,
        30 * s2 - 60 * s3 + 30 * s4,
        -12 * s2 + 28 * s3 - 15 * s4,
        1.5 * s2 - 4 * s3 + 2.5 * s4,
    )
    d2 = (
        -60 * s + 180 * s2 - 120 * s3,
        -36 * s + 96 * s2 - 60 * s3,
        1 - 9 * s + 18 * s2 - 10 * s3,
        60 * s - 180 * s2 + 120 * s3,
        -24 * s + 84 * s2 - 60 * s3,
        3 * s - 12 * s2 + 10 * s3,
    )
    terms = (y0, h * v0, h * h * a0, y1, h * v1, h * h * a1)
    y = sum(c * x for c, x in zip(b, terms, strict=True))
    v = sum(c * x for c, x in zip(d1, terms, strict=True)) / h
    a = sum(c * x for c, x in zip(d2, terms, strict=True)) / (h * h)
    return y, v, a
