"""The riser's load events, the same for every backend: peak, opening and snatch loads.

- ``peak_tension``: the largest tension of the descent and its time.  With the paper's
  instant inflation it falls at the first sample, t_d: an artefact of that assumption, not
  an opening load (``instant_inflation`` says so).
- ``opening_load`` (with [inflation]): the largest tension once the snatch (if any) is over,
  with the opening-load factor peak / (q_d·CTp·Sp), q_d = ½ρ v_d² the dynamic pressure of
  the projectile's airspeed at deployment, and Pflanz's closed-form factor for the same
  ballistic parameter (:mod:`crosscheck.physics.opening`).
- ``snatch_load`` (elastic riser): the first peak of the tension after line stretch, at the
  vertex of the parabola through the three samples around it.

Peaks are found on the samples, joined with the backend's finer series of the opening window
where it gives one (:attr:`crosscheck.backends.base.RawSolution.fine`): an opening that lasts
a few milliseconds falls between two samples of a 100 Hz output.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .physics import params as P
from .physics.atmosphere import density
from .physics.opening import opening_factors as _opening_factors
from .physics.riser import axial_mode


def refined(t: np.ndarray, tension: np.ndarray, i: int) -> tuple[float, float]:
    """(t, T) at the vertex of the parabola through samples i − 1, i, i + 1 (the sample itself
    at an end or where the three do not bracket a maximum)."""
    if 0 < i < len(t) - 1:
        (t0, t1, t2), (f0, f1, f2) = t[i - 1 : i + 2], tension[i - 1 : i + 2]
        d1, d2 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
        curvature = (d2 - d1) / (t2 - t0)
        if curvature < 0.0 and f1 >= f0 and f1 >= f2:
            tv = 0.5 * (t0 + t1) - d1 / (2.0 * curvature)
            if t0 <= tv <= t2:
                return float(tv), float(f1 + d1 * (tv - t1) + curvature * (tv - t0) * (tv - t1))
    return float(t[i]), float(tension[i])


def first_peak(tension: np.ndarray) -> int:
    """Index of the first local maximum of a sampled tension (0 when it falls from the start)."""
    rising = np.diff(tension) > 0.0
    if not rising.any():
        return 0
    start = int(np.argmax(rising))  # the first rise
    after = np.nonzero(np.diff(tension[start:]) < 0.0)[0]
    return start + int(after[0]) if after.size else len(tension) - 1


def opening_window(p: np.ndarray) -> float:
    """How long after deployment the opening's loads last, s: five fill times or snatch
    half-periods (whichever is longer) and 20 ms more; where backends resolve them finely."""
    fill = p[P.FILL_TIME] if p[P.INFLATION] != 0.0 else 0.0
    snatch = axial_mode(p).half_period if p[P.ELASTIC] != 0.0 else 0.0
    return 5.0 * max(fill, snatch) + 0.02


def merged(t: np.ndarray, tension: np.ndarray, fine: dict | None) -> tuple[np.ndarray, np.ndarray]:
    """The samples joined with a finer series (times sorted, duplicates once)."""
    if not fine:
        return t, tension
    tt = np.concatenate((t, fine["t"]))
    vv = np.concatenate((tension, fine["tension"]))
    order = np.argsort(tt, kind="stable")
    tt, vv = tt[order], vv[order]
    keep = np.concatenate(([True], np.diff(tt) > 0.0))
    return tt[keep], vv[keep]


def load_events(
    t: np.ndarray, tension: np.ndarray, scenario, start, p: np.ndarray, fine: dict | None = None
) -> dict[str, Any]:
    """The load events of one run's tension samples (see the module docstring)."""
    out: dict[str, Any] = {}
    t, tension = merged(t, tension, fine)
    i = int(np.argmax(tension))
    out["peak_tension"] = {
        "t": float(t[i]),
        "tension": float(tension[i]),
        "instant_inflation": scenario.inflation is None and i == 0,
    }
    opening_from = 0
    if scenario.riser.elastic:
        k = first_peak(tension)
        tk, value = refined(t, tension, k)  # a smooth peak: the parabola through it
        out["snatch_load"] = {"t": tk, "tension": value}
        # the opening load is the largest tension after the snatch's first trough
        falls = np.nonzero(np.diff(tension[k:]) > 0.0)[0]
        opening_from = k + int(falls[0]) if falls.size else k
    if scenario.inflation is not None:
        j = opening_from + int(np.argmax(tension[opening_from:]))
        out["opening_load"] = {
            "t": float(t[j]),
            "tension": float(tension[j]),
            **opening_factors(float(tension[j]), scenario, start, p),
        }
    return out


def opening_factors(peak: float, scenario, start, p: np.ndarray) -> dict[str, float]:
    """The opening-load factor of ``peak`` and Pflanz's estimate for the same opening
    (:func:`crosscheck.physics.opening.opening_factors` at the deployment state)."""
    return _opening_factors(peak, density(start.y_b, p), start.airspeed, start.time, p)
