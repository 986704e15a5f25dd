"""Work–precision study: each backend at several tolerances or step sizes.

The varied setting comes from the backend's ``Settings`` fields, never from its name:

- a fixed step (the field its ``Settings.step_field`` names) is varied by :data:`STEP_FACTORS`
  around the scenario's value, each level rounded to output_step / k so that every sample
  is a step end;
- otherwise a relative tolerance ``rtol`` takes the values :data:`RTOL_LEVELS`, with
  ``atol`` scaled along (the ratio atol/rtol of the scenario's settings is kept).

The error of a level is max |r_b − r_b,ref| (B's CM against the reference backend at its
own settings).  The observed order (:func:`observed_order`) comes from the differences
between successive levels of the same backend, so that it measures the order even where a
modelling difference keeps the error against the reference from falling.  For a fixed step
it is the order of the method; for a tolerance, 1 means the error is proportional to rtol.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

STEP_FACTORS: tuple[float, ...] = (2.0, 1.0, 0.5, 0.25)
RTOL_LEVELS: tuple[float, ...] = (1e-4, 1e-6, 1e-8, 1e-10)


@dataclass(frozen=True)
class ConvergencePoint:
    """One level of the sweep: the setting, its wall time (s) and B's path (or the error)."""

    parameter: str
    value: float
    settings: dict[str, Any]
    wall_time: float = math.nan
    samples: pd.DataFrame | None = None
    error: str | None = None

    def done(self, wall_time: float, samples: pd.DataFrame) -> ConvergencePoint:
        return replace(self, wall_time=float(wall_time), samples=samples)

    def failed(self, error: str) -> ConvergencePoint:
        return replace(self, error=error, samples=None, wall_time=math.nan)


def sweep_levels(backend, scenario) -> list[ConvergencePoint]:
    """The levels of ``backend``'s sweep on ``scenario``; [] when it has no such setting."""
    settings = backend.settings_for(scenario)
    names = {f.name for f in dataclasses.fields(settings)}
    step_field = type(settings).step_field
    if step_field is not None:
        out_step = scenario.simulation.output_step
        levels = []
        for factor in STEP_FACTORS:
            k = max(1, round(out_step / (getattr(settings, step_field) * factor)))
            h = out_step / k
            if all(abs(h - p.value) > 1e-15 for p in levels):
                levels.append(ConvergencePoint(step_field, h, {step_field: h}))
        return levels
    if "rtol" in names:
        ratio = settings.atol / settings.rtol if "atol" in names else None
        return [
            ConvergencePoint(
                "rtol", r, {"rtol": r} if ratio is None else {"rtol": r, "atol": r * ratio}
            )
            for r in RTOL_LEVELS
        ]
    return []


def position_difference(a: pd.DataFrame, b: pd.DataFrame) -> float:
    """max |r_b,a − r_b,b| (m) on ``b``'s sample times inside the overlap (stops excluded)."""
    from ..compare import compare_frames

    cmp = compare_frames(a.iloc[:-1], b.iloc[:-1], channels=["position"])
    return cmp.metric("position", "max_abs")


def observed_order(points: list[ConvergencePoint]) -> float | None:
    """Least-squares slope of log d_k against log s_k; None with fewer than two d_k.

    d_k = max |r_b,k − r_b,k+1| is the distance between successive levels (settings s_k
    in decreasing order).  For a constant ratio s_k+1/s_k (as the levels are made) and
    an error C·s^p, d_k = C(1 − ratio^p)·s_k^p: the slope is p, free of any error that
    does not depend on the setting (such as a modelling difference from the reference).
    """
    ok = sorted((p for p in points if p.samples is not None), key=lambda p: -p.value)
    xs, ys = [], []
    for coarse, fine in zip(ok, ok[1:], strict=False):
        try:
            d = position_difference(coarse.samples, fine.samples)
        except ValueError:
            continue
        if d > 0 and math.isfinite(d):
            xs.append(math.log(coarse.value))
            ys.append(math.log(d))
    if len(xs) < 2:
        return None
    return float(np.polyfit(xs, ys, 1)[0])
