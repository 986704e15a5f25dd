"""The riser's load events, the same for every backend: peak, snatch and opening loads, and
the design-altitude crossing.

- ``peak_tension``: the largest tension of the descent and its time.  With the paper's
  instant inflation it falls at the first sample, t_d: an artefact of that assumption, not
  an opening load (``instant_inflation`` says so).  It bounds every load event below: where a
  load event's peak, refined between samples, lies above the largest sample, the peak
  tension is that event's (one is the other's bound).
- ``snatch_load`` (elastic riser): the largest tension of the snatch, the tension's first
  pulse from line stretch to its first trough.  With a damped riser the tension jumps to
  c·Δv at line stretch (the Kelvin–Voigt law's ideal damper at the step in ḋ); where that
  jump is the snatch's largest tension, it is the snatch load, marked ``kelvin_voigt_jump``:
  a value of the model's ideal damper, which the summary says (never a smaller number).
- ``opening_load`` (with [inflation]): the largest tension of the opening window
  (:func:`opening_window`: the fill and the axial mode's settling after it) once the snatch
  (if any) is over, with the opening-load factor peak / (q_d·CTp·Sp), q_d = ½ρ v_d² the
  dynamic pressure of the projectile's airspeed at deployment, and Pflanz's closed-form
  factor for the same ballistic parameter (:mod:`crosscheck.physics.opening`).  Where that
  largest tension is no peak (at the snatch's trough, or still rising at the window's end)
  there is no opening load: ``no_opening_load`` says why and gives the window, no number.
- :func:`design_crossing`: where B's CM first passes the design altitude going down.

A peak inside its window is taken at the vertex of the parabola through the three samples
around it (:func:`refined`), where the tension is smooth there: not across a switching
instant of the right-hand side (the fill end, a gust's edges), where the sample is the peak.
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


def refined(
    t: np.ndarray, tension: np.ndarray, i: int, kinks: tuple[float, ...] = ()
) -> tuple[float, float]:
    """(t, T) at the vertex of the parabola through samples i − 1, i, i + 1 (the sample itself
    at an end, where the three do not bracket a maximum, or where one of ``kinks``, times at
    which the tension's slope may jump, lies between the outer two: a parabola through a
    kink overshoots it)."""
    if 0 < i < len(t) - 1:
        (t0, t1, t2), (f0, f1, f2) = t[i - 1 : i + 2], tension[i - 1 : i + 2]
        smooth = not any(t0 < k < t2 for k in kinks)
        d1, d2 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
        curvature = (d2 - d1) / (t2 - t0)
        if smooth and curvature < 0.0 and f1 >= f0 and f1 >= f2:
            tv = 0.5 * (t0 + t1) - d1 / (2.0 * curvature)
            if t0 <= tv <= t2:
                return float(tv), float(f1 + d1 * (tv - t1) + curvature * (tv - t0) * (tv - t1))
    return float(t[i]), float(tension[i])


def first_peak(tension: np.ndarray) -> int:
    """Index of the first local maximum of a sampled tension: 0 when it falls from the first
    sample (the Kelvin–Voigt jump c·Δv at line stretch of a damped riser)."""
    step = np.diff(tension)
    if step.size == 0 or step[0] < 0.0:
        return 0
    rising = step > 0.0
    if not rising.any():
        return 0
    start = int(np.argmax(rising))  # the first rise
    after = np.nonzero(np.diff(tension[start:]) < 0.0)[0]
    return start + int(after[0]) if after.size else len(tension) - 1


def first_trough(tension: np.ndarray, k: int) -> int | None:
    """Index of the first local minimum after the maximum at ``k`` (None: it never rises
    again)."""
    rises = np.nonzero(np.diff(tension[k:]) > 0.0)[0]
    return k + int(rises[0]) if rises.size else None


def opening_window(p: np.ndarray) -> float:
    """How long after deployment the opening's loads last, s: five fill times or snatch
    half-periods (whichever is longer) and 20 ms more.  The backends resolve it finely and
    the opening load is searched in it: the fill, and the axial mode's settling after it."""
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
    kinks = tuple(P.time_breakpoints(p))
    i = int(np.argmax(tension))
    elastic = scenario.riser.elastic
    jump = elastic and i == 0 and p[P.RISER_C] > 0.0  # c·Δv at line stretch
    peak = {
        "t": float(t[i]),
        "tension": float(tension[i]),
        "instant_inflation": scenario.inflation is None and i == 0 and not elastic,
    }
    if jump:
        peak["kelvin_voigt_jump"] = True
    opening_from = 0  # where the opening load's search starts
    if elastic:
        k = first_peak(tension)
        tk, value = refined(t, tension, k, kinks)  # a smooth peak: the parabola through it
        out["snatch_load"] = {"t": tk, "tension": value}
        if k == 0 and p[P.RISER_C] > 0.0:
            out["snatch_load"]["kelvin_voigt_jump"] = True
        trough = first_trough(tension, k)
        opening_from = trough if trough is not None else len(tension)
    if scenario.inflation is not None:
        out.update(_opening(t, tension, opening_from, scenario, start, p))
    for event in ("snatch_load", "opening_load"):  # the largest tension bounds every load
        if event in out and out[event]["tension"] > peak["tension"]:
            peak["t"], peak["tension"] = out[event]["t"], out[event]["tension"]
    return {"peak_tension": peak, **out}


def _opening(t, tension, first: int, scenario, start, p) -> dict[str, Any]:
    """``opening_load``: the largest tension of the opening window from sample ``first`` on
    (the snatch's first trough; the first sample without a snatch), when it is a peak there;
    else ``no_opening_load``: the window and why it holds no opening peak."""
    t0, t1 = float(p[P.DEPLOY_TIME]), float(p[P.DEPLOY_TIME] + opening_window(p))
    last = int(np.searchsorted(t, t1, side="right")) - 1  # the window's last sample
    after = "the snatch" if scenario.riser.elastic else "deployment"
    why = None
    if first > last:
        why = "the snatch's first pulse lasts past the opening window"
    else:
        j = first + int(np.argmax(tension[first : last + 1]))
        if j == first:
            why = f"the tension has no peak in the opening window after {after}"
        elif j == len(t) - 1 or tension[j + 1] > tension[j]:
            why = "the tension still rises at the end of the opening window"
    if why is not None:
        return {"no_opening_load": {"window_start": t0, "window_end": t1, "reason": why}}
    return {
        "opening_load": {
            "t": float(t[j]),
            "tension": float(tension[j]),
            **opening_factors(float(tension[j]), scenario, start, p),
        }
    }


def opening_factors(peak: float, scenario, start, p: np.ndarray) -> dict[str, float]:
    """The opening-load factor of ``peak`` and Pflanz's estimate for the same opening
    (:func:`crosscheck.physics.opening.opening_factors` at the deployment state)."""
    return _opening_factors(peak, density(start.y_b, p), start.airspeed, start.time, p)


def crossing(t: np.ndarray, y: np.ndarray, v: np.ndarray, level: float) -> dict[str, float] | None:
    """``{"t", "v_b"}`` at the first downward crossing of ``level`` by the samples ``y``,
    linearly interpolated between the two samples around it (and ``v`` with it); None when
    there is none."""
    above = y > level
    idx = np.nonzero(above[:-1] & ~above[1:])[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    w = (y[i] - level) / (y[i] - y[i + 1])
    return {"t": float(t[i] + w * (t[i + 1] - t[i])), "v_b": float(v[i] + w * (v[i + 1] - v[i]))}


def design_crossing(trajectory, altitude: float) -> dict[str, float] | None:
    """``{"t", "v_b"}`` (s, m/s) where B's CM first crosses ``altitude`` (m) going down, or
    None when the descent never does.

    The backend's own ``design_altitude`` event (located by its integrator) is used when it
    was recorded for this altitude; otherwise the output samples are interpolated linearly
    (:func:`crossing`).
    """
    event = (trajectory.meta.get("events") or {}).get("design_altitude")
    if event and float(event.get("altitude", np.nan)) == float(altitude):
        return {"t": float(event["t"]), "v_b": float(event["v_b"])}
    t, y, v = (np.asarray(trajectory[c], dtype=float) for c in ("t", "y_b", "v_b"))
    return crossing(t, y, v, altitude)
