"""The key facts of one trajectory, each said for what it is.

Used by ``crosscheck run`` (its terminal lines) and by the report's summary:

- :func:`design_crossing`: where the projectile passes the scenario's design altitude
  (:func:`crosscheck.events.design_crossing`, the one implementation);
- :func:`peak_tension_kind`: whether the peak riser tension is only the value that instant
  inflation gives at the first sample (not an opening load), or the Kelvin–Voigt jump c·Δv
  of a damped riser at line stretch;
- :data:`LOAD_EVENTS`: the riser's load events a run may record besides the peak (the
  opening load with an inflation model, the snatch load of an elastic riser), and
  :func:`load_event_lines`: each as the run prints it, with what it is when that needs
  saying, or why a run has none.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "INSTANT_INFLATION",
    "KELVIN_VOIGT_JUMP",
    "LOAD_EVENTS",
    "load_event_lines",
    "peak_tension_kind",
    "peak_tension_label",
]

#: the peak tension lies at the first sample: with instant inflation, that is the jump
#: of the model's deployment, not a load the hardware would see
INSTANT_INFLATION = "instant-inflation value at deployment, not an opening load"
#: the tension's largest value is the damped riser's c·Δv at line stretch: the ideal damper
#: of the Kelvin–Voigt law at the step in ḋ, a value of the model (a real riser's first
#: instants are set by its mass and its wave speed, which the law leaves out)
KELVIN_VOIGT_JUMP = "Kelvin–Voigt jump c·Δv at line stretch, an ideal damper's model artefact"
#: event name -> what it is, for the load events that carry a ``tension`` (N) and ``t`` (s)
LOAD_EVENTS = {
    "opening_load": "opening load (the largest tension of the opening window once the snatch "
    "is over)",
    "snatch_load": "snatch load (the largest tension of the snatch, the first pulse after "
    "line stretch)",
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


def peak_tension_kind(trajectory, scenario) -> str | None:
    """What the peak riser tension of ``trajectory`` is: :data:`INSTANT_INFLATION` when it
    lies at the first sample of a scenario without an inflation model and a rigid riser,
    :data:`KELVIN_VOIGT_JUMP` when it is a damped riser's c·Δv at line stretch, "" for a
    peak later in the descent, None when the backend has no tension."""
    peak: dict[str, Any] | None = trajectory.meta.get("events", {}).get("peak_tension")
    if not peak:
        return None
    if peak.get("kelvin_voigt_jump"):
        return KELVIN_VOIGT_JUMP
    if "instant_inflation" in peak:  # the backend's own record says what the peak is
        return INSTANT_INFLATION if peak["instant_inflation"] else ""
    first = float(trajectory.t[0])
    if getattr(scenario, "inflation", None) is None and float(peak["t"]) <= first:
        return INSTANT_INFLATION
    return ""


def peak_tension_label(trajectory, scenario) -> str:
    """ "peak riser tension", with what it is when that needs saying."""
    kind = peak_tension_kind(trajectory, scenario)
    return f"peak riser tension ({kind})" if kind else "peak riser tension"


def load_event_lines(trajectory) -> list[str]:
    """One line per load event of :data:`LOAD_EVENTS` the run records, with what it is when
    that needs saying (the snatch load that is the Kelvin–Voigt jump), and the opening window
    that holds no opening peak, said without a number."""
    ev = trajectory.meta.get("events", {})
    out = []
    for event in LOAD_EVENTS:
        name = event.replace("_", " ")
        load = ev.get(event)
        if load is not None:
            if load.get("kelvin_voigt_jump"):
                name += f" ({KELVIN_VOIGT_JUMP})"
            out.append(f"{name} {load['tension']:.1f} N at t = {load['t']:.3f} s")
        elif f"no_{event}" in ev:
            none = ev[f"no_{event}"]
            out.append(
                f"{name}: none in the opening window t = {none['window_start']:.3f} … "
                f"{none['window_end']:.3f} s ({none['reason']})"
            )
    return out


def __getattr__(name: str):
    # design_crossing is crosscheck.events's (the one implementation), imported when asked
    # for, so that importing this module does not import numba
    if name == "design_crossing":
        from .events import design_crossing

        return design_crossing
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
