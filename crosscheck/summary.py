"""The key facts of one trajectory, each said for what it is.

Used by ``crosscheck run`` (its terminal lines) and by the report's summary:

- :func:`design_crossing`: where the projectile passes the scenario's design altitude;
- :func:`peak_tension_kind`: whether the peak riser tension is only the value that instant
  inflation gives at the first sample (not an opening load);
- :data:`LOAD_EVENTS`: the riser's load events a run may record besides the peak (the
  opening load with an inflation model, the snatch load of an elastic riser).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: the peak tension lies at the first sample: with instant inflation, that is the jump
#: of the model's deployment, not a load the hardware would see
INSTANT_INFLATION = "instant-inflation value at deployment, not an opening load"
#: event name -> what it is, for the load events that carry a ``tension`` (N) and ``t`` (s)
LOAD_EVENTS = {
    "opening_load": "opening load (the largest tension while and after the canopy fills)",
    "snatch_load": "snatch load (the first tension peak after line stretch)",
}


#: what the difference between the computed opening-load factor and Pflanz's means (said beside
#: both numbers in the report's summary and its opening section)
PFLANZ_DIFFERENCE = (
    "Pflanz's factor is that of a point mass on an inextensible riser, without the canopy's "
    "apparent mass: the difference is what it leaves out (the apparent mass and the riser's "
    "elasticity), not an error of either"
)


def recalibration_hint(scenario) -> str:
    """What to do when a run misses the design point its ``# calibrated:`` values were made
    for (a copied scenario with another mass, say): ``crosscheck calibrate FILE --write``;
    ``--set`` values are not in the file, which is what ``calibrate`` calibrates."""
    overridden = any(kind == "override" for kind, _ in scenario.provenance.values())
    if overridden:
        return (
            "if the design point should hold, write the --set values into a copy of "
            f"{scenario.source} and run `crosscheck calibrate COPY --write`"
        )
    return f"run `crosscheck calibrate {scenario.source} --write` if the design point should hold"


def design_crossing(trajectory, altitude: float) -> dict[str, float] | None:
    """``{"t", "v_b"}`` at the first downward crossing of ``altitude`` by B's CM, or None.

    The backend's own event is used when it was recorded for this altitude (located by the
    integrator); otherwise the crossing is interpolated linearly between output samples.
    """
    event = trajectory.meta.get("events", {}).get("design_altitude")
    if event and float(event.get("altitude", np.nan)) == float(altitude):
        return {"t": float(event["t"]), "v_b": float(event["v_b"])}
    t, y, v = (trajectory.data[c].to_numpy(dtype=float) for c in ("t", "y_b", "v_b"))
    above = y > altitude
    idx = np.nonzero(above[:-1] & ~above[1:])[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    w = (y[i] - altitude) / (y[i] - y[i + 1])
    return {"t": float(t[i] + w * (t[i + 1] - t[i])), "v_b": float(v[i] + w * (v[i + 1] - v[i]))}


def peak_tension_kind(trajectory, scenario) -> str | None:
    """What the peak riser tension of ``trajectory`` is: :data:`INSTANT_INFLATION` when it
    lies at the first sample of a scenario without an inflation model, "" for a peak later
    in the descent, None when the backend has no tension."""
    peak: dict[str, Any] | None = trajectory.meta.get("events", {}).get("peak_tension")
    if not peak:
        return None
    if "instant_inflation" in peak:  # the backend's own record says what the peak is
        return INSTANT_INFLATION if peak["instant_inflation"] else ""
    first = float(trajectory.data["t"].iloc[0])
    if getattr(scenario, "inflation", None) is None and float(peak["t"]) <= first:
        return INSTANT_INFLATION
    return ""


def peak_tension_label(trajectory, scenario) -> str:
    """ "peak riser tension", with what it is when that needs saying."""
    kind = peak_tension_kind(trajectory, scenario)
    return f"peak riser tension ({kind})" if kind else "peak riser tension"
