"""What both of ``symbolic``'s models use: the dense solve of M·a = f and the segments of
an integration between switching instants with their sampling (:mod:`.symbolic` in the
plane, :mod:`.symbolic_spatial` in three dimensions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True)
def _accelerations(mf, n):
    """q̈ from ``mf``: M (n × n, row by row), then f, by Gaussian elimination with partial
    pivoting (LAPACK's dgesv does the same; numba's binding of it takes 4.6 s to compile,
    this 0.3 s); all NaN where M or f is not finite, or M singular."""
    x = np.full(n, np.nan)
    if not np.isfinite(mf).all():
        return x
    a = mf[: n * n].copy().reshape((n, n))
    b = mf[n * n :].copy()
    for k in range(n):
        pivot = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[pivot, k]):
                pivot = i
        if a[pivot, k] == 0.0:
            return x
        if pivot != k:
            for j in range(k, n):
                a[k, j], a[pivot, j] = a[pivot, j], a[k, j]
            b[k], b[pivot] = b[pivot], b[k]
        for i in range(k + 1, n):
            factor = a[i, k] / a[k, k]
            for j in range(k + 1, n):
                a[i, j] -= factor * a[k, j]
            b[i] -= factor * b[k]
    for i in range(n - 1, -1, -1):
        total = b[i]
        for j in range(i + 1, n):
            total -= a[i, j] * x[j]
        x[i] = total / a[i, i]
    return x


@dataclass
class _Segment:
    """One integration between switching instants: [t0, t1] with its dense output."""

    t0: float
    t1: float
    sol: object  # scipy OdeSolution
    p: np.ndarray


def sample(segments: list[_Segment], ts: np.ndarray) -> np.ndarray:
    """The states at the times ``ts`` from the segments' dense output, right-continuous: a
    time where one segment ends and the next begins takes the next one's."""
    starts = np.array([s.t0 for s in segments])
    which = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(segments) - 1)
    out = np.empty((len(ts), segments[0].sol(segments[0].t0).shape[0]))
    for k in np.unique(which):
        rows = which == k
        seg = segments[k]
        out[rows] = seg.sol(np.clip(ts[rows], seg.t0, seg.t1)).T
    return out
