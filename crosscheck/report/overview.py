"""The report's first screen: its answers, computed from the runs, each said for what it is.

- :func:`key_facts`: the speed at the design altitude (marked as imposed when a calibrated
  value makes the run meet it), the peak riser tension and what it is (an opening load, or
  the value that instant inflation gives at deployment), the landing point and the terminal
  speed;
- :func:`agreements`: each backend's worst position and tension difference from the
  reference (and, with an elastic riser, its worst riser-length difference) and its agreement
  tier, and :func:`agreement_chart`, the same on a log scale as an inline SVG;
- :func:`attitude_note`: whether the case exercises the attitude dynamics at all;
- :func:`reference_reasons`: why the reference backend is the reference.

Nothing here branches on a backend's name: capabilities and numbers decide.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compare import Comparison
from ..physics import params as P
from ..summary import (
    INSTANT_INFLATION,
    KELVIN_VOIGT_JUMP,
    LOAD_EVENTS,
    PFLANZ_DIFFERENCE,
    design_crossing,
    peak_tension_kind,
    recalibration_hint,
)
from .metrics import DesignPoint, terminal_speed
from .runner import BackendResult
from .sections import peak_is

#: agreement tiers by the worst position difference, m: (upper bound, name, meaning)
TIERS: tuple[tuple[float, str, str], ...] = (
    (1e-6, "round-off", "≤ 1 µm, typical of the same equations integrated to round-off"),
    (1e-3, "solver", "≤ 1 mm, typical of the integration error of different methods"),
    (0.1, "approximate", "≤ 10 cm, typical of an approximation (a fixed step, a lagged term)"),
    (math.inf, "different model", "> 10 cm, typical of a different model"),
)
#: a case "hardly exercises the attitude" below these
ATTITUDE_PATH_FRACTION = 1e-3  # landing difference of a model without attitude / path
ATTITUDE_ALPHA_DEG = 1.0  # largest angle of attack, deg
#: a calibrated run meets the design speed to this, m/s (calibrate's residual is ~1e-6)
CALIBRATION_MATCH = 1e-3
#: labels of crosscheck.tolerances.VERIFICATION's checks
VERIFICATION_LABELS = {
    "steady_speed": "steady descent, speed",
    "steady_tension": "steady descent, tension",
    "descent_speed": "vertical deceleration, speed",
    "descent_tension": "vertical deceleration, tension",
    "free_fall_position": "free fall in vacuum, position (m)",
    "free_fall_energy": "free fall in vacuum, energy",
    "tumbling_energy": "tumbling with the apparent mass, energy",
    "tumbling_momentum": "tumbling with the apparent mass, momentum",
}


def tier(position_m: float | None) -> tuple[str, str]:
    """(name, meaning) of the tier of a worst position difference (m)."""
    if position_m is None or not math.isfinite(position_m):
        return "not compared", ""
    for bound, name, meaning in TIERS:
        if position_m <= bound:
            return name, meaning
    return TIERS[-1][1], TIERS[-1][2]


# ----------------------------------------------------------------------------- facts
@dataclass(frozen=True)
class Fact:
    """One answer of the summary: what, the value (formatted), and what kind of number."""

    label: str
    value: str
    note: str = ""
    kind: str = "result"  # "result" | "imposed" | "model artefact" | "analytic" | "not reached"


def _reference_or_first(results: Mapping[str, BackendResult], reference: str, has=None):
    ok = {n: r.trajectory for n, r in results.items() if r.ok}
    if has is not None:
        ok = {n: tr for n, tr in ok.items() if has(tr)}
    if reference in ok:
        return reference, ok[reference]
    return next(iter(ok.items()), (None, None))


def _span(values: Sequence[float], unit: str, digits: int) -> str:
    lo, hi = min(values), max(values)
    if f"{lo:.{digits}f}" == f"{hi:.{digits}f}":
        return f"all {len(values)} at {lo:.{digits}f} {unit}"
    return f"{len(values)} backends within {lo:.{digits}f} … {hi:.{digits}f} {unit}"


def calibrated_keys(scenario) -> list[str]:
    """The scenario keys marked ``# calibrated:`` (and not overridden)."""
    return sorted(k for k, (kind, _) in scenario.provenance.items() if kind == "calibrated")


def key_facts(
    scenario, results: Mapping[str, BackendResult], reference: str, design: DesignPoint | None
) -> list[Fact]:
    """The summary's answers, from the reference backend (else the first that ran)."""
    facts: list[Fact] = []
    name, tr = _reference_or_first(results, reference)
    if tr is None:
        return facts
    ok = {n: r.trajectory for n, r in results.items() if r.ok}
    by = f" ({name})"
    if scenario.design is not None:
        h, v = scenario.design.altitude, scenario.design.speed
        d = design_crossing(tr, h)
        calibrated = calibrated_keys(scenario)
        if d is None:
            stop = scenario.simulation.stop_altitude
            why = f"the run stops at {stop:g} m" if stop >= h else "the run never descends to it"
            facts.append(Fact(f"speed at {h:g} m", "not reached", why, "not reached"))
        else:
            speeds = [c["v_b"] for c in (design_crossing(t, h) for t in ok.values()) if c]
            value = f"{d['v_b']:.3f} m/s at t = {d['t']:.3f} s{by}"
            note = f"design speed {v:g} m/s; {_span(speeds, 'm/s', 3)}"
            keys = ", ".join(calibrated)
            label = f"speed at the design altitude {h:g} m"
            miss = d["v_b"] - v
            if calibrated and abs(miss) <= CALIBRATION_MATCH:
                text = (
                    f"{keys} is calibrated so that the run meets {v:g} m/s here: not a "
                    f"validation result; {note}"
                )
                facts.append(Fact(label, value, text, "imposed"))
            elif calibrated:
                text = (
                    f"{keys} is marked calibrated, but this run misses {v:g} m/s by "
                    f"{miss:+.3g} m/s: the calibration was made for another model or other "
                    f"settings ({recalibration_hint(scenario)}); {note}"
                )
                facts.append(Fact(label, value, text))
            else:
                facts.append(Fact(label, value, note))
        if design is not None:
            facts.append(
                Fact(
                    f"terminal speed at {h:g} m",
                    f"{design.terminal_speed:.1f} m/s",
                    f"analytic steady vertical descent: {design.conclusion}",
                    "analytic",
                )
            )
    tname, ttr = _reference_or_first(results, reference, has=lambda t: "peak_tension" in t.events)
    if ttr is not None:
        pk = ttr.events["peak_tension"]
        kind = peak_tension_kind(ttr, scenario)
        peaks = [
            t.events["peak_tension"]["tension"] for t in ok.values() if "peak_tension" in t.events
        ]
        spread = _span(peaks, "N", 1)
        value = f"{pk['tension']:.1f} N at t = {pk['t']:.3f} s ({tname})"
        if kind == INSTANT_INFLATION:
            facts.append(
                Fact(
                    "peak riser tension",
                    value,
                    "at the first sample: the instant-inflation value (the canopy is taken as "
                    "fully open at deployment), an artefact of that assumption and not an "
                    f"opening load; {spread}",
                    "model artefact",
                )
            )
        else:
            same = [e.replace("_", " ") for e in peak_is(ttr, scenario)]
            note = f"it is the {' and the '.join(same)}; {spread}" if same else spread
            facts.append(Fact("peak riser tension", value, note))
    for event, meaning in LOAD_EVENTS.items():
        lname, ltr = _reference_or_first(results, reference, has=lambda t, e=event: e in t.events)
        if ltr is None:
            continue
        load = ltr.events[event]
        loads = [t.events[event]["tension"] for t in ok.values() if event in t.events]
        note = f"{meaning}: the {KELVIN_VOIGT_JUMP}" if load.get("kelvin_voigt_jump") else meaning
        if load.get("factor") is not None:
            note += f"; opening-load factor {load['factor']:.3g}"
            if load.get("pflanz_factor") is not None:
                note += f" (Pflanz's estimate {load['pflanz_factor']:.3g}: {PFLANZ_DIFFERENCE})"
        facts.append(
            Fact(
                event.replace("_", " "),
                f"{load['tension']:.1f} N at t = {load['t']:.3f} s ({lname})",
                f"{note}; {_span(loads, 'N', 1)}",
            )
        )
    stop = scenario.simulation.stop_altitude
    ev = tr.events["stop"]
    xs = [t.events["stop"]["x_b"] for t in ok.values()]
    place = "landing point" if stop == 0.0 else f"stop point (y_b = {stop:g} m, not the ground)"
    if "z_b" in ev:  # a spatial run's: downrange and cross-range, each with its spread
        zs = [t.events["stop"]["z_b"] for t in ok.values() if "z_b" in t.events["stop"]]
        facts.append(
            Fact(
                place,
                f"x_b = {ev['x_b']:.2f} m, z_b = {ev['z_b']:.2f} m at t = {ev['t']:.3f} s{by}",
                f"downrange x_b: {_span(xs, 'm', 2)}; cross-range z_b: {_span(zs, 'm', 2)}",
            )
        )
    else:
        facts.append(
            Fact(
                place,
                f"x_b = {ev['x_b']:.2f} m at t = {ev['t']:.3f} s{by}",
                _span(xs, "m", 2),
            )
        )
    p = P.pack(scenario)
    vt = terminal_speed(p, stop)
    v_end = ev["v_b"]
    state = (
        "reached"
        if abs(v_end - vt) <= 0.01 * vt
        else "still decelerating at the stop"
        if v_end > vt
        else "below it at the stop"
    )
    facts.append(
        Fact(
            f"terminal speed at {stop:g} m",
            f"{vt:.2f} m/s",
            f"analytic steady vertical descent; the speed at the stop is {v_end:.2f} m/s{by}: "
            f"{state}",
            "analytic",
        )
    )
    return facts


def wind_fact(wind) -> Fact | None:
    """The wind's drift at the stop, from the wind section (:class:`~.sections.Wind`): the
    stop point with the wind minus without it; None where there is no still-air run."""
    if wind is None or wind.landing_shift is None:
        return None
    cross = wind.cross_shift  # a spatial run's drift across the line of fire
    shift = f"Δx_b = {wind.landing_shift:+.2f} m"
    across = ""
    if cross is not None:
        shift += f", Δz_b = {cross:+.2f} m"
        across = "Δz_b across the plane of fire; "
    return Fact(
        "drift caused by the wind",
        f"{shift} at the stop ({wind.still_air_backend})",
        f"{across}the stop point with the wind minus that of the same scenario without its [wind] "
        "table (ballistic phase included); measured from each run's own deployment point, "
        f"the descent travels {wind.drift_shift:+.2f} m further with the wind (over "
        f"{wind.descent_times[0]:.3f} s of descent instead of {wind.descent_times[1]:.3f} s)",
    )


# ----------------------------------------------------------------------------- agreement
@dataclass(frozen=True)
class Agreement:
    """A backend's worst differences from the reference and its tier.

    ``riser_length_m``: the worst |d − d_ref| (m) where the riser is elastic (its length is
    then a coordinate of the motion), else None; the tier is then that of the larger of it
    and ``position_m``, both lengths.
    """

    backend: str
    position_m: float | None
    tension_rel: float | None
    tier: str
    meaning: str
    position_tolerance: float | None = None
    tension_tolerance: float | None = None
    note: str = ""
    riser_length_m: float | None = None
    riser_length_tolerance: float | None = None
    #: a spatial run's worst |Δα_t| of either body (rad) and worst |Δ(ω_b·e_b)| / max spin
    #: (the metrics ``alpha_rad``, ``spin_rel`` of SPATIAL_AGREEMENT); None in the plane
    alpha_rad: float | None = None
    alpha_tolerance: float | None = None
    spin_rel: float | None = None
    spin_tolerance: float | None = None


def capability_reason(name: str, scenario) -> str | None:
    """Why backend ``name`` cannot run ``scenario``, from its capability flags: "planar
    only" when it lacks SPATIAL, and the flags it lacks; None when it has them all (or is not
    registered)."""
    from ..backends import REGISTRY, Capability
    from ..backends.base import required_capabilities

    if name not in REGISTRY:
        return None
    have = REGISTRY[name].capabilities
    missing = [f for f in Capability if f.value and f in required_capabilities(scenario)]
    missing = [f for f in missing if f not in have]
    if not missing:
        return None
    text = f"it lacks the {', '.join(f.name for f in missing)} capability"
    if Capability.SPATIAL in missing:
        text = f"planar only: {text}, so it cannot represent a three-dimensional descent"
    return text


def agreements(
    results: Mapping[str, BackendResult],
    comparisons: Mapping[str, Comparison | str],
    reference: str,
    tolerances: Mapping[str, Mapping[str, float]],
    scenario=None,
) -> list[Agreement]:
    """Every backend but the reference, in the order of ``results``; a backend that is not
    applicable says why from its capabilities where ``scenario`` is given
    (:func:`capability_reason`)."""
    ref = results.get(reference)
    peak = None
    if ref is not None and ref.ok and "tension" in ref.trajectory.data:
        t = ref.trajectory["tension"]
        peak = float(np.nanmax(t)) if np.isfinite(t).any() else None
    out = []
    for name, res in results.items():
        if name == reference:
            continue
        declared = tolerances.get(name, {})
        tol = (declared.get("position_m"), declared.get("tension_rel_peak"))
        length_tol = {"riser_length_tolerance": declared.get("riser_length_m")}
        length_tol.update(
            alpha_tolerance=declared.get("alpha_rad"), spin_tolerance=declared.get("spin_rel")
        )
        if not res.ok:
            state = res.status if res.not_applicable else "failed to run"
            why = res.error or ""
            if res.not_applicable and scenario is not None:
                why = capability_reason(name, scenario) or why
            out.append(Agreement(name, None, None, state, "", *tol, why, **length_tol))
            continue
        cmp = comparisons.get(name)
        if not isinstance(cmp, Comparison):
            out.append(
                Agreement(name, None, None, "not compared", "", *tol, str(cmp), **length_tol)
            )
            continue
        pos = cmp.metric("position", "max_abs") if "position" in cmp.channels else None
        ten = None
        if "tension" in cmp.channels and peak:
            ten = cmp.metric("tension", "max_abs") / peak
        length = None
        if "riser_length" in cmp.channels:
            length = cmp.metric("riser_length", "max_abs")
        worst = pos if length is None or pos is None else max(pos, length)
        name_t, meaning = tier(worst)
        note = "" if ten is not None else "no tension"
        if length is not None and pos is not None and length > pos:
            note = "tier set by the riser length"
        spatial = _spatial_differences(cmp, ref, res) if "z_b" in cmp.channels else {}
        out.append(
            Agreement(name, pos, ten, name_t, meaning, *tol, note, length, **length_tol, **spatial)
        )
    return out


def _spatial_differences(cmp: Comparison, ref: BackendResult, res: BackendResult) -> dict:
    """A spatial comparison's ``alpha_rad`` and ``spin_rel`` (the metrics of the verdicts,
    :data:`.metrics.VERDICT_METRICS`), each None where a run lacks the quantity."""
    from .metrics import VERDICT_METRICS

    out = {}
    for field_name, metric in (("alpha_rad", "alpha_rad"), ("spin_rel", "spin_rel")):
        try:
            out[field_name] = VERDICT_METRICS[metric][2](cmp, ref.trajectory, res.trajectory)
        except KeyError:  # a point mass has no attitude, a still projectile no spin
            out[field_name] = None
    return out


def _superscript(n: int) -> str:
    table = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
    return "10" + str(n).translate(table)


def agreement_chart(rows: Sequence[Agreement], styles: Mapping[str, Mapping[str, Any]]) -> str:
    """Log-scale strips (worst position difference, m; worst tension difference / peak;
    with an elastic riser, worst riser-length difference, m), one row per backend: a dot for
    the value, a bar for the declared tolerance.  Inline SVG, no script."""
    length = any(r.riser_length_m is not None for r in rows)
    keys = [("position_m", "position_tolerance"), ("tension_rel", "tension_tolerance")]
    if length:
        keys.append(("riser_length_m", "riser_length_tolerance"))
    for key, tol_key in (("alpha_rad", "alpha_tolerance"), ("spin_rel", "spin_tolerance")):
        if any(getattr(r, key) is not None for r in rows):  # a spatial scenario's
            keys.append((key, tol_key))
    values = [getattr(r, k) for r in rows for k, _ in keys]
    values = [v for v in values if v and v > 0]
    values += [getattr(r, t) for r in rows for _, t in keys if getattr(r, t)]
    if not values:
        return ""
    lo = max(-16, math.floor(math.log10(min(values))))
    hi = min(4, math.ceil(math.log10(max(values))))
    if hi <= lo:
        hi = lo + 1
    label_w, gap, row_h, top, axis_h = 120, 40, 22, 24, 30
    strip_w = {2: 330, 3: 300, 4: 250}.get(len(keys), 200)
    titles = {
        "position_m": "worst position difference |Δr_b| (m)",
        "tension_rel": "worst tension difference / peak tension",
        "riser_length_m": "worst riser-length difference |Δd| (m)",
        "alpha_rad": "worst |Δα_t| of either body (rad)",
        "spin_rel": "worst spin difference / max spin",
    }
    strips = tuple(
        (label_w + i * (strip_w + gap), titles[key], key, tol_key)
        for i, (key, tol_key) in enumerate(keys)
    )
    width = label_w + len(strips) * (strip_w + gap) - gap + 10
    height = top + row_h * len(rows) + axis_h

    def x_of(x0: float, value: float) -> float:
        frac = (math.log10(value) - lo) / (hi - lo)
        return x0 + 8 + (strip_w - 16) * min(max(frac, 0.0), 1.0)

    e = html.escape
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" role="img" aria-label="agreement with the '
        f'reference, log scale" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" '
        f'font-size="11">'
    ]
    for x0, title, _, _ in strips:
        parts.append(f'<text x="{x0 + strip_w / 2}" y="14" text-anchor="middle">{e(title)}</text>')
        for k in range(lo, hi + 1):
            x = x_of(x0, 10.0**k)
            y1 = top + row_h * len(rows)
            parts.append(
                f'<line x1="{x:.1f}" y1="{top - 4}" x2="{x:.1f}" y2="{y1}" stroke="#ddd"/>'
            )
            every = max(1, (hi - lo) // 6) if strip_w >= 300 else max(1, -(-(hi - lo) // 4))
            if (k - lo) % every == 0:
                parts.append(
                    f'<text x="{x:.1f}" y="{y1 + 14}" text-anchor="middle">{_superscript(k)}</text>'
                )
    for i, r in enumerate(rows):
        y = top + row_h * i + row_h / 2
        color = e(str(styles.get(r.backend, {}).get("color", "#444")))
        parts.append(f'<text x="{label_w - 8}" y="{y + 4}" text-anchor="end">{e(r.backend)}</text>')
        for x0, _, key, tol_key in strips:
            parts.append(f'<line x1="{x0}" y1="{y}" x2="{x0 + strip_w}" y2="{y}" stroke="#eee"/>')
            tol = getattr(r, tol_key)
            if tol:
                xt = x_of(x0, tol)
                parts.append(
                    f'<line x1="{xt:.1f}" y1="{y - 7}" x2="{xt:.1f}" y2="{y + 7}" '
                    f'stroke="#8a1010" stroke-width="2"><title>declared tolerance {tol:g}'
                    "</title></line>"
                )
            value = getattr(r, key)
            if value is not None and value > 0:
                xv = x_of(x0, value)
                parts.append(
                    f'<circle cx="{xv:.1f}" cy="{y}" r="5" fill="{color}"><title>'
                    f"{e(r.backend)}: {value:.3g}</title></circle>"
                )
            elif value is not None:
                parts.append(f'<text x="{x0 + 8}" y="{y + 4}">0 (identical)</text>')
            else:
                parts.append(f'<text x="{x0 + 8}" y="{y + 4}" fill="#888">—</text>')
    parts.append("</svg>")
    return "".join(parts)


# ----------------------------------------------------------------------------- attitude
def attitude_note(
    results: Mapping[str, BackendResult], reference: str, capabilities: Mapping[str, Any]
) -> str | None:
    """A sentence when the case hardly exercises the attitude dynamics, else None.

    ``capabilities``: backend name -> its Capability flags.  The evidence: a backend without
    attitude lands within :data:`ATTITUDE_PATH_FRACTION` of the descent path from the
    reference, or every angle of attack stays below :data:`ATTITUDE_ALPHA_DEG`.
    """
    from ..backends import Capability

    ref = results.get(reference)
    if ref is None or not ref.ok:
        return None
    rd = ref.trajectory.data
    path = float(np.sum(np.hypot(np.diff(rd["x_b"]), np.diff(rd["y_b"]))))
    evidence = []
    hardly = False
    for name, res in results.items():
        if not res.ok or Capability.ATTITUDE in capabilities[name] or name == reference:
            continue
        d = res.trajectory.data
        miss = math.hypot(
            d["x_b"].iloc[-1] - rd["x_b"].iloc[-1], d["y_b"].iloc[-1] - rd["y_b"].iloc[-1]
        )
        if path > 0:
            evidence.append(
                f"{name}, which has no attitude, stops {miss:.2f} m from {reference} "
                f"({100 * miss / path:.2g} % of its {path:.0f} m descent path)"
            )
            hardly |= miss / path < ATTITUDE_PATH_FRACTION
    alphas = {}
    for name, res in results.items():
        if res.ok and Capability.ATTITUDE in capabilities[name]:
            for c in ("alpha_p", "alpha_b"):
                v = res.trajectory.data[c].to_numpy(dtype=float)
                if np.isfinite(v).any():
                    alphas[c] = max(alphas.get(c, 0.0), float(np.nanmax(np.abs(np.degrees(v)))))
    if alphas:
        worst = max(alphas.values())
        evidence.append(
            "the angles of attack stay within "
            + " and ".join(f"{a:.2g}° ({c.replace('alpha_', 'α_')})" for c, a in alphas.items())
        )
        hardly |= worst < ATTITUDE_ALPHA_DEG
    if not hardly:
        return None
    return (
        "This case hardly exercises the attitude dynamics: "
        + "; ".join(evidence)
        + ". Agreement on the trajectory says little about the attitude terms here; the "
        "angle and tension differences do."
    )


# ----------------------------------------------------------------------------- reference
def reference_reasons(
    reference: str,
    results: Mapping[str, BackendResult],
    rows: Sequence[Agreement],
    errata_records,
) -> list[str]:
    """Why ``reference`` is the reference: what it is, what it has, how it is verified, and
    which independent formulation agrees with it most closely."""
    from ..backends import REGISTRY, Capability
    from ..tolerances import VERIFICATION

    cls = REGISTRY[reference]
    caps = cls.capabilities
    lines = [f"{reference}: {cls.description}."]
    full = Capability.ATTITUDE in caps and Capability.RISER_TENSION in caps
    exact = caps.apparent_mass == "exact"
    drift = Capability.CONSTRAINT_DRIFT in caps
    if full and exact and not drift:
        lines.append(
            "It has every channel (the three angles and the riser tension) with the exact "
            "apparent mass and no constraint drift, so that every other backend can be "
            "compared with it on every channel it has."
        )
    else:
        lacks = [
            w
            for w, missing in (
                ("the attitude", Capability.ATTITUDE not in caps),
                ("the riser tension", Capability.RISER_TENSION not in caps),
                ("the exact apparent mass", not exact),
            )
            if missing
        ]
        if lacks:
            lines.append(
                f"It lacks {', '.join(lacks)}: the other backends are not compared with it there."
            )
        if drift:
            lines.append("Its riser length drifts (maximal coordinates); the drift is reported.")
    if errata_records:
        bad = sum(r.status == "disagrees" for r in errata_records)
        lines.append(
            "Every backend implements the kinetic energy of docs/model.md; the symbolic check "
            f"of this report (§8) derives eq. 12 from it and finds {bad} of "
            f"{len(errata_records)} printed entries wrong, so the derived equations, not "
            "the printed ones, are the reference's."
        )
    checks = VERIFICATION.get(reference, {})
    if checks:
        listed = "; ".join(f"{VERIFICATION_LABELS.get(k, k)} {v:g}" for k, v in checks.items())
        lines.append(
            "It is verified against analytic solutions by the test suite "
            "(tests/test_verification.py), to the tolerances of "
            f"crosscheck.tolerances.VERIFICATION (relative unless a unit is given): {listed}."
        )
    compared = [r for r in rows if r.position_m is not None]
    if compared:
        best = min(compared, key=lambda r: r.position_m)
        text = (
            f"The closest independent formulation, {best.backend} "
            f"({REGISTRY[best.backend].description}), agrees with it to "
            f"{best.position_m:.2g} m in position"
        )
        if best.tension_rel is not None:
            text += f" and {best.tension_rel:.2g} of the peak tension"
        lines.append(text + ".")
    return lines
