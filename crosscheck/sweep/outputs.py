"""Design outputs of one descent: the numbers a sensitivity sweep studies.

Each metric reduces a :class:`~crosscheck.trajectory.Trajectory` to one float (NaN when the
run cannot give it, e.g. no tension from a backend without the riser, or no crossing of
the design altitude in a descent that stops above it).  Definitions:

``v_design`` (m/s)
    Speed of B's CM where it first crosses the scenario's design altitude (its ``[design]``
    table: 1000 m in the paper's case, whose requirement is 85 m/s there).  Only for a
    scenario with ``[design]``; NaN in a case whose descent stops above that altitude.
``peak_tension`` (N)
    Largest riser tension over the descent samples (``meta["events"]["peak_tension"]``).
``t_steady`` (s after deployment)
    Time to reach near-steady descent: the first time after which |dv_b/dt| stays below
    ``STEADY_FRACTION`` · g (5 % of g, 0.49 m/s²) until the stop.  dv_b/dt comes from central
    differences of v_b on the output samples, and the time is interpolated linearly where
    |dv_b/dt| last falls through the threshold.  5 % rather than 1 %: in the ISA atmosphere
    the terminal speed itself changes with altitude, by v²/(2H) ≈ 1.7 % of g at 59 m/s near
    the ground (H ≈ 10 km, the density's scale height), so a 1 % criterion is never met by a
    descent that is steady in every practical sense.  NaN when the stop comes first.
``descent_range`` (m)
    Horizontal distance covered under the parachute: B's CM x at the stop minus B's CM x at
    deployment (about 551 m in the paper's case).  Not the report's landing range: that is
    ``landing_x``.
``landing_x`` (m)
    B's CM x at the stop, in the scenario's frame: the range from the launch point in a
    scenario with ``[flight]`` (about 19 km in the paper's case), the landing point when the
    stop is the ground.
``peak_alpha_deg`` (degrees)
    Largest |α_b|, the projectile's angle of attack (MODEL.md §1), over the descent.

Extras (not in the default set): ``v_stop`` (m/s), B's speed at the stop (the landing speed
when the stop is the ground); ``peak_alpha_p_deg`` (degrees), the parachute's largest |α_p|.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..calibrate import design_crossing
from ..scenario import Scenario
from ..trajectory import Trajectory

__all__ = [
    "Metric",
    "METRICS",
    "DEFAULT_METRICS",
    "NEEDS_DESIGN",
    "STEADY_FRACTION",
    "default_metrics",
    "design_outputs",
    "time_to_steady",
]

STEADY_FRACTION = 0.05  # near-steady descent: |dv_b/dt| < 5 % of g from then on
NAN = float("nan")


@dataclass(frozen=True)
class Metric:
    name: str
    label: str
    unit: str
    compute: Callable[[Trajectory, Scenario], float]  # (run, the case's scenario) -> value


def _event(tr: Trajectory, event: str, key: str) -> float:
    value = tr.meta.get("events", {}).get(event, {}).get(key)
    return NAN if value is None else float(value)


def time_to_steady(t: np.ndarray, v: np.ndarray, t0: float, threshold: float) -> float:
    """Seconds after ``t0`` from which |dv/dt| < ``threshold`` (m/s²) to the last sample.

    0 when it holds from the first sample, NaN when it does not hold at the last sample.
    """
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    # the exact stop row can coincide with a grid sample: drop repeated times
    keep = np.concatenate(([True], np.diff(t) > 1e-9))
    t, v = t[keep], v[keep]
    if t.size < 3 or not threshold > 0:
        return NAN
    a = np.abs(np.gradient(v, t))
    above = np.nonzero(a >= threshold)[0]
    if above.size == 0:
        return 0.0
    k = int(above[-1])
    if k == t.size - 1:
        return NAN
    w = (a[k] - threshold) / (a[k] - a[k + 1])
    return float(t[k] + w * (t[k + 1] - t[k]) - t0)


def _t_steady(tr: Trajectory, scenario: Scenario) -> float:
    threshold = STEADY_FRACTION * scenario.environment.g
    return time_to_steady(tr.t, tr["v_b"], _event(tr, "deployment", "t"), threshold)


def _v_design(tr: Trajectory, scenario: Scenario) -> float:
    if scenario.design is None:
        return NAN
    return design_crossing(tr, scenario.design.altitude).get("v_b", NAN)


def _peak_abs_deg(values: np.ndarray) -> float:
    values = np.abs(np.asarray(values, dtype=float))
    values = values[np.isfinite(values)]
    return math.degrees(float(values.max())) if values.size else NAN


METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        Metric("v_design", "speed at the design altitude", "m/s", _v_design),
        Metric(
            "peak_tension",
            "peak riser tension",
            "N",
            lambda tr, sc: _event(tr, "peak_tension", "tension"),
        ),
        Metric("t_steady", "time to near-steady descent", "s", _t_steady),
        Metric(
            "descent_range",
            "distance under the parachute",
            "m",
            lambda tr, sc: _event(tr, "stop", "x_b") - _event(tr, "deployment", "x_b"),
        ),
        Metric("landing_x", "x_b at the stop", "m", lambda tr, sc: _event(tr, "stop", "x_b")),
        Metric(
            "peak_alpha_deg",
            "peak |α_b| of the projectile",
            "deg",
            lambda tr, sc: _peak_abs_deg(tr["alpha_b"]),
        ),
        Metric("v_stop", "speed at the stop", "m/s", lambda tr, sc: _event(tr, "stop", "v_b")),
        Metric(
            "peak_alpha_p_deg",
            "peak |α_p| of the parachute",
            "deg",
            lambda tr, sc: _peak_abs_deg(tr["alpha_p"]),
        ),
    )
}
DEFAULT_METRICS: tuple[str, ...] = (
    "v_design",
    "peak_tension",
    "t_steady",
    "descent_range",
    "landing_x",
    "peak_alpha_deg",
)
NEEDS_DESIGN = frozenset({"v_design"})  # metrics of a scenario with a [design] table


def default_metrics(scenario: Scenario) -> tuple[str, ...]:
    """:data:`DEFAULT_METRICS`, without ``v_design`` for a scenario that has no [design]."""
    if scenario.design is not None:
        return DEFAULT_METRICS
    return tuple(m for m in DEFAULT_METRICS if m not in NEEDS_DESIGN)


def design_outputs(
    tr: Trajectory, scenario: Scenario, names: Sequence[str] = DEFAULT_METRICS
) -> dict[str, float]:
    """The named metrics of one run of ``scenario`` (the case's own, overrides applied)."""
    return {name: METRICS[name].compute(tr, scenario) for name in names}
