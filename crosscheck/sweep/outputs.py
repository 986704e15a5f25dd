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

Design loads (:mod:`crosscheck.events`, docs/model.md §10; NaN when the run has no such
event, never an error):

``opening_load`` (N)
    The opening load: the largest riser tension once the snatch (if any) is over
    (``meta["events"]["opening_load"]["tension"]``).  Only with [inflation]: with the paper's
    instant inflation the peak tension is an artefact at the first sample, not an opening.
``opening_load_factor`` (–)
    That load over q_d·CTp·Sp, q_d the dynamic pressure at deployment
    (``events["opening_load"]["factor"]``); with [inflation].
``snatch_load`` (N)
    The first tension peak after line stretch (``events["snatch_load"]["tension"]``); with
    an elastic riser (``riser.model = "elastic"``).
``t_peak_tension`` (s, on the scenario's clock)
    When the largest riser tension occurs (``events["peak_tension"]["t"]``): 61.006 s in
    the opening scenario, deployment being at 61 s.

A spatial scenario's (``simulation.model = "spatial"``, MODEL.md §11; NaN where the backend
cannot give them, e.g. the attitude of ``point-mass``), from :mod:`crosscheck.spatial_metrics`:

``landing_z`` (m)
    B's CM z at the stop: the landing point's second ground coordinate (with ``landing_x``).
``cross_range`` (m)
    The landing point's signed distance from the line of fire, positive along d̂ × ŷ (to the
    right looking downrange; +z when the line of fire is along +x).
``max_alpha_p``, ``max_alpha_b`` (degrees)
    The largest total angle of attack α_t of the parachute, of the projectile (the coning).
``spin_at_stop`` (rad/s)
    B's spin ω_b·e_b at the last row.

Each metric's ``needs`` names the scenario feature without which it is always NaN;
:func:`available` says whether a scenario has it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .. import spatial_metrics as sm
from ..calibrate import design_crossing
from ..scenario import Scenario
from ..trajectory import Trajectory

__all__ = [
    "Metric",
    "METRICS",
    "DEFAULT_METRICS",
    "MONTECARLO_METRICS",
    "NEEDS_DESIGN",
    "SPATIAL_METRICS",
    "STEADY_FRACTION",
    "default_metrics",
    "montecarlo_metrics",
    "available",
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
    #: "design", "inflation", "elastic riser": NaN in a scenario without it; "spatial":
    #: refused for a planar scenario (:func:`~.session.check_names`)
    needs: str = ""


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
    d = design_crossing(tr, scenario.design.altitude)
    return d["v_b"] if d else NAN


def _peak_abs_deg(values: np.ndarray) -> float:
    values = np.abs(np.asarray(values, dtype=float))
    values = values[np.isfinite(values)]
    return math.degrees(float(values.max())) if values.size else NAN


METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        Metric("v_design", "speed at the design altitude", "m/s", _v_design, "design"),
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
        Metric(
            "opening_load",
            "opening load (peak tension after the snatch)",
            "N",
            lambda tr, sc: _event(tr, "opening_load", "tension"),
            "inflation",
        ),
        Metric(
            "opening_load_factor",
            "opening-load factor T/(q_d·CTp·Sp)",
            "1",
            lambda tr, sc: _event(tr, "opening_load", "factor"),
            "inflation",
        ),
        Metric(
            "snatch_load",
            "snatch load (the largest tension of the snatch, line stretch to its first trough)",
            "N",
            lambda tr, sc: _event(tr, "snatch_load", "tension"),
            "elastic riser",
        ),
        Metric(
            "t_peak_tension",
            "time of the peak riser tension",
            "s",
            lambda tr, sc: _event(tr, "peak_tension", "t"),
        ),
        Metric(
            "landing_z",
            "z_b at the stop",
            "m",
            lambda tr, sc: sm.landing_point(tr)[1],
            "spatial",
        ),
        Metric(
            "cross_range",
            "landing distance from the line of fire (+ to the right looking downrange)",
            "m",
            lambda tr, sc: float(sm.cross_range(*sm.landing_point(tr), sc)),
            "spatial",
        ),
        Metric(
            "max_alpha_p",
            "largest total angle of attack α_t of the parachute",
            "deg",
            lambda tr, sc: sm.max_total_angle_of_attack(tr, "p"),
            "spatial",
        ),
        Metric(
            "max_alpha_b",
            "largest total angle of attack α_t of the projectile",
            "deg",
            lambda tr, sc: sm.max_total_angle_of_attack(tr, "b"),
            "spatial",
        ),
        Metric(
            "spin_at_stop",
            "spin ω_b·e_b of the projectile at the stop",
            "rad/s",
            lambda tr, sc: sm.spin_at_stop(tr),
            "spatial",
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
#: the outputs every study of a spatial scenario adds to its planar defaults (the landing
#: point with ``landing_x``, the drift off the line of fire, the coning, the spin); its
#: ``max_alpha_b`` replaces ``peak_alpha_deg``, which is the same number there (α_t ≥ 0)
SPATIAL_METRICS: tuple[str, ...] = (
    "landing_z",
    "cross_range",
    "max_alpha_p",
    "max_alpha_b",
    "spin_at_stop",
)
#: a Monte Carlo study's outputs (those the scenario can give): the design loads, the landing
#: range, the speed at the design altitude and the peak angle of attack
MONTECARLO_METRICS: tuple[str, ...] = (
    "opening_load",
    "snatch_load",
    "peak_tension",
    "landing_x",
    "v_design",
    "peak_alpha_deg",
)


def available(metric: str, scenario: Scenario) -> bool:
    """Whether ``scenario`` has what ``metric`` needs (else it is NaN in every run)."""
    needs = METRICS[metric].needs
    if needs == "design":
        return scenario.design is not None
    if needs == "inflation":
        return scenario.inflation is not None
    if needs == "elastic riser":
        return bool(scenario.riser.elastic)
    if needs == "spatial":
        return bool(scenario.simulation.spatial)
    return True


def _with_spatial(names: Iterable[str], scenario: Scenario) -> tuple[str, ...]:
    """``names``, and for a spatial scenario :data:`SPATIAL_METRICS` after ``landing_x`` (at
    the end without it) in place of ``peak_alpha_deg``; a planar scenario's unchanged."""
    names = list(names)
    if not scenario.simulation.spatial:
        return tuple(names)
    names = [m for m in names if m != "peak_alpha_deg"]
    at = names.index("landing_x") + 1 if "landing_x" in names else len(names)
    return tuple(names[:at] + list(SPATIAL_METRICS) + names[at:])


def default_metrics(scenario: Scenario) -> tuple[str, ...]:
    """:data:`DEFAULT_METRICS`, without ``v_design`` for a scenario that has no [design], with
    :data:`SPATIAL_METRICS` for a spatial one (:func:`_with_spatial`)."""
    if scenario.design is not None:
        return _with_spatial(DEFAULT_METRICS, scenario)
    return _with_spatial((m for m in DEFAULT_METRICS if m not in NEEDS_DESIGN), scenario)


def montecarlo_metrics(scenario: Scenario) -> tuple[str, ...]:
    """:data:`MONTECARLO_METRICS` that ``scenario`` can give; ``peak_tension`` only where
    there is no opening load (with instant inflation it is the deployment artefact, but the
    only load there is); with :data:`SPATIAL_METRICS` for a spatial scenario."""
    names = [m for m in MONTECARLO_METRICS if available(m, scenario)]
    if "opening_load" in names:
        names.remove("peak_tension")
    return _with_spatial(names, scenario)


def design_outputs(
    tr: Trajectory, scenario: Scenario, names: Sequence[str] = DEFAULT_METRICS
) -> dict[str, float]:
    """The named metrics of one run of ``scenario`` (the case's own, overrides applied)."""
    return {name: METRICS[name].compute(tr, scenario) for name in names}
