"""The summary of a spatial scenario (MODEL.md §11): where it lands off the line of fire, how
the canopy cones, what the spin does.

:func:`spatial_facts` adds to the report's summary (:func:`.overview.key_facts`, which gives
the landing point in x and z) the cross-range drift from the line of fire, the largest total
angle of attack of each body and the projectile's spin at the stop, each from the reference
(else the first backend that has it) with its spread across the backends that ran, from the
functions of :mod:`crosscheck.spatial_metrics` (the studies' outputs too) and
:mod:`.spatial_series`.  A planar scenario has none of these.

Nothing here branches on a backend's name: a backend without the quantity (a point mass has
no attitude) is left out of its spread.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..spatial_metrics import (
    cross_range,
    landing_point,
    line_of_fire,
    max_total_angle_of_attack,
    spin_at_stop,
)
from .overview import Fact, _span
from .runner import BackendResult
from .spatial_series import max_alpha

#: body -> its name in the summary
BODIES = {"p": "parachute", "b": "projectile"}
REV = 2.0 * math.pi  # rad per revolution


def _values(results: Mapping[str, BackendResult], reference: str, value):
    """(name, value of the reference or the first backend that has one, every backend's
    values): ``value(trajectory)`` is None where a run lacks the quantity."""
    got = {}
    for name, res in results.items():
        if res.ok:
            v = value(res.trajectory)
            if v is not None:
                got[name] = v
    if not got:
        return None, None, []
    name = reference if reference in got else next(iter(got))
    return name, got[name], list(got.values())


def spatial_facts(scenario, results: Mapping[str, BackendResult], reference: str) -> list[Fact]:
    """The spatial lines of the summary, in order; [] for a planar scenario."""
    if not scenario.simulation.spatial:
        return []
    facts: list[Fact] = []
    at = "ground" if scenario.simulation.stop_altitude == 0.0 else "stop"
    x0, z0, psi = line_of_fire(scenario)
    azimuth = math.degrees(psi)

    def output(key):
        def value(tr):
            v = spatial_outputs(tr, scenario)[key]
            return None if math.isnan(v) else v

        return value

    name, value, values = _values(results, reference, output("cross_range"))
    if name is not None:
        facts.append(
            Fact(
                "cross-range drift from the line of fire",
                f"{value:+.2f} m at the {at} ({name})",
                f"signed distance of B's CM from the line of fire d̂ = h({azimuth:g}°) "
                f"through ({x0:g}, {z0:g}) m, positive toward "
                f"h({azimuth + 90:g}°); {_span(values, 'm', 2)}",
            )
        )
    for body, label in BODIES.items():
        name, value, values = _values(results, reference, lambda tr, b=body: max_alpha(tr.data, b))
        if name is None:
            continue
        degrees = [math.degrees(v[0]) for v in values]
        facts.append(
            Fact(
                f"largest total angle of attack of the {label} (coning)",
                f"α_t = {math.degrees(value[0]):.3f}° at t = {value[1]:.3f} s ({name})",
                f"α_t = atan2(|e × û|, e·û) of the {label}'s axis, the largest of the "
                f"descent; {_span(degrees, '°', 3)}",
            )
        )

    name, value, values = _values(results, reference, output("spin_at_stop"))
    if name is not None:
        facts.append(
            Fact(
                f"spin at the {at}",
                f"ω_b·e_b = {value:.4f} rad/s ({value / REV:.3f} rev/s) ({name})",
                "the projectile's spin about its own axis at the last row; no load has a "
                f"moment about the axis, so it keeps its deployment value; "
                f"{_span(values, 'rad/s', 4)}",
            )
        )
    return facts


def reference_reasons(scenario, reference: str) -> list[str]:
    """Why ``reference`` is the reference of a spatial scenario (the spatial tiers are
    declared against :data:`crosscheck.tolerances.SPATIAL_REFERENCE`); [] in the plane."""
    from ..tolerances import SPATIAL_REFERENCE

    if not scenario.simulation.spatial:
        return []
    if reference == SPATIAL_REFERENCE:
        return [
            f"In three dimensions every backend's spatial tier "
            f"(crosscheck.tolerances.SPATIAL_AGREEMENT) is declared against {reference}: "
            "position, tension, riser length, the total angles of attack and the spin."
        ]
    return [
        f"The spatial tiers (crosscheck.tolerances.SPATIAL_AGREEMENT) are declared against "
        f"{SPATIAL_REFERENCE}, not {reference}: the verdicts below compare with {reference} "
        "against tolerances measured for another reference."
    ]


#: the studies' spatial outputs (crosscheck.sweep's names) -> (meaning, unit)
OUTPUTS: dict[str, tuple[str, str]] = {
    "landing_x": ("downrange x_b at the stop", "m"),
    "landing_z": ("cross-range z_b at the stop", "m"),
    "cross_range": ("signed distance of the stop point from the line of fire", "m"),
    "max_alpha_p": ("largest total angle of attack of the parachute", "deg"),
    "max_alpha_b": ("largest total angle of attack of the projectile", "deg"),
    "spin_at_stop": ("the projectile's spin ω_b·e_b at the last row", "rad/s"),
}


def spatial_outputs(trajectory, scenario) -> dict[str, float]:
    """The :data:`OUTPUTS` of one spatial run, from :mod:`crosscheck.spatial_metrics` (NaN
    where the run lacks the quantity: a point mass has no attitude)."""
    x, z = landing_point(trajectory)
    return {
        "landing_x": x,
        "landing_z": z,
        "cross_range": float(cross_range(x, z, scenario)),
        "max_alpha_p": max_total_angle_of_attack(trajectory, "p"),
        "max_alpha_b": max_total_angle_of_attack(trajectory, "b"),
        "spin_at_stop": spin_at_stop(trajectory),
    }


def outputs(scenario, results: Mapping[str, BackendResult]) -> dict[str, dict] | None:
    """Each run's :data:`OUTPUTS` (NaN where it lacks the quantity); None for a planar
    scenario."""
    if not scenario.simulation.spatial:
        return None
    return {n: spatial_outputs(r.trajectory, scenario) for n, r in results.items() if r.ok}
