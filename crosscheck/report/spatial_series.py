"""A spatial run's series that the report draws and compares (MODEL.md §11.5 columns), beside
the one-number landing facts of :mod:`crosscheck.spatial_metrics`.  No I/O, no report import
(the metrics, figures and summary modules all use it).

- :func:`axis_spin`: ω·e of a body at every row (its spin about its own axis, rad/s);
- :func:`max_alpha`: the largest total angle of attack of a body and when.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def _column(data, name: str) -> np.ndarray | None:
    if name not in data:
        return None
    v = np.asarray(data[name], dtype=float)
    return v if np.isfinite(v).any() else None


def axis_spin(data: Mapping, body: str) -> np.ndarray | None:
    """ω·e of ``body`` ("p" or "b") at every row, rad/s; None without its axis and rates."""
    rates = [_column(data, f"omega_{a}_{body}") for a in "xyz"]
    axes = [_column(data, f"e{a}_{body}") for a in "xyz"]
    if any(c is None for c in rates) or any(e is None for e in axes):
        return None
    return sum(w * e for w, e in zip(rates, axes, strict=True))


def max_alpha(data: Mapping, body: str) -> tuple[float, float] | None:
    """(largest α_t of ``body``, rad; the time of it, s), or None without the angle."""
    alpha = _column(data, f"alpha_{body}")
    if alpha is None:
        return None
    i = int(np.nanargmax(alpha))
    return float(alpha[i]), float(np.asarray(data["t"], dtype=float)[i])
