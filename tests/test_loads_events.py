"""The riser's load events (issue 32 items 2 and 5, and the bound between the refined peak and
the largest tension) and the one design-altitude crossing (issue 26 §1)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from crosscheck import calibrate, events, summary
from crosscheck.backends import base, get_backend
from crosscheck.physics.deployment import prepare
from crosscheck.scenario import load_scenario
from crosscheck.trajectory import COLUMNS, Trajectory

from .conftest import MODELS

OPENING = MODELS / "zhu_liu_2009_opening.toml"
#: the opening scenario stopped ≈ 100 m after deployment (about 0.4 s: the opening and more)
SHORT = ["simulation.stop_altitude=1400"]


def _run(*overrides: str):
    scenario = load_scenario(OPENING, [*SHORT, *overrides])
    return scenario, get_backend("lagrange").run(scenario)


def _window(scenario) -> tuple[float, float]:
    start, p = prepare(scenario)
    return start.time, start.time + events.opening_window(p)


# ----------------------------------------------------------------------------- snatch load
@pytest.mark.parametrize(("damping", "jump"), [(500.0, 5000.0), (2000.0, 20000.0)])
def test_a_damped_risers_snatch_load_is_the_largest_tension_of_the_snatch(damping, jump):
    """At line stretch the Kelvin–Voigt law's damper gives T = c·Δv (Δv = 10 m/s): the largest
    tension of the snatch and of the descent.  It is the snatch load (not the later, smaller
    peak at the fill's end: 3269.5 N and 3732.2 N before), said for what it is."""
    scenario, tr = _run(f"riser.damping={damping}")
    ev = tr.meta["events"]
    assert tr["tension"][0] == pytest.approx(jump, rel=1e-12)  # c·Δv
    assert ev["snatch_load"]["tension"] == pytest.approx(jump, rel=1e-12)
    assert ev["snatch_load"]["t"] == tr.t[0] and ev["snatch_load"]["kelvin_voigt_jump"]
    assert ev["snatch_load"]["tension"] == ev["peak_tension"]["tension"] == tr["tension"].max()
    assert summary.peak_tension_kind(tr, scenario) == summary.KELVIN_VOIGT_JUMP
    lines = summary.load_event_lines(tr)
    assert any(
        ln.startswith("snatch load (Kelvin–Voigt jump") and f"{jump:.1f} N" in ln for ln in lines
    )
    # the opening load is still found after the snatch: the fill's end, inside the window
    t0, t1 = _window(scenario)
    assert t0 < ev["opening_load"]["t"] <= t1
    assert ev["opening_load"]["t"] == pytest.approx(t0 + ev["opening_load"]["fill_time"], abs=1e-9)


def test_the_first_peak_may_be_the_first_sample():
    """A tension that falls from its first sample peaks there (the old rule skipped it and
    took the next maximum); one that rises first peaks where it first falls."""
    assert events.first_peak(np.array([5.0, 3.0, 1.0, 2.0, 0.5])) == 0
    assert events.first_peak(np.array([1.0, 3.0, 2.0, 4.0, 0.5])) == 1
    assert events.first_peak(np.array([0.0, 0.0, 2.0, 1.0])) == 2
    assert events.first_trough(np.array([5.0, 3.0, 1.0, 2.0, 0.5]), 0) == 2
    assert events.first_trough(np.array([5.0, 3.0, 1.0]), 0) is None


# ----------------------------------------------------------------------------- opening load
def test_a_soft_risers_opening_load_lies_in_the_opening_window():
    """riser.stiffness = 10: the fill takes 3.6 ms, and the opening load is the peak the
    inflating canopy pulls on the soft riser 33 ms after deployment, not a tension found 20 s
    later just before landing (90.8 N at t = 81.226 s before)."""
    scenario = load_scenario(OPENING, ["riser.stiffness=10"])  # the whole descent
    tr = get_backend("lagrange").run(scenario)
    ev = tr.meta["events"]
    t0, t1 = _window(scenario)
    assert t0 < ev["opening_load"]["t"] <= t1
    assert ev["opening_load"]["tension"] == pytest.approx(1242.0, rel=1e-3)
    assert ev["opening_load"]["tension"] <= ev["peak_tension"]["tension"]
    in_window = (tr.t >= t0) & (tr.t <= t1)
    assert ev["opening_load"]["tension"] >= tr["tension"][in_window][1:].max()


def _synthetic(scenario, shape) -> tuple[np.ndarray, np.ndarray, object, np.ndarray]:
    """A tension ``shape(τ)`` sampled every 0.1 ms over 0.3 s after deployment."""
    start, p = prepare(scenario)
    t = start.time + np.arange(0.0, 0.3, 1e-4)
    return t, shape(t - start.time), start, p


@pytest.mark.parametrize(
    ("case", "shape", "reason"),
    [
        (
            "rising",
            lambda tau: 500.0 * np.exp(-(((tau - 0.002) / 0.001) ** 2)) + 1e3 * tau,
            "still rises at the end",
        ),
        ("falling", lambda tau: 100.0 * np.exp(-tau / 0.01), "snatch's first pulse lasts past"),
    ],
)
def test_an_opening_window_without_an_opening_peak_says_so(case, shape, reason):
    """A tension with no peak in the opening window after the snatch (still rising at its end,
    or the snatch's pulse never ending) has no opening load: the record says why and gives
    the window, and the run's lines say so, without a number (before: the last sample)."""
    scenario = load_scenario(OPENING, ["riser.stiffness=1e4"])  # window: 5 half-periods
    t, tension, start, p = _synthetic(scenario, shape)
    ev = events.load_events(t, tension, scenario, start, p)
    assert "opening_load" not in ev
    none = ev["no_opening_load"]
    assert reason in none["reason"]
    assert none["window_start"] == start.time
    assert none["window_end"] == pytest.approx(start.time + events.opening_window(p))
    assert none["window_end"] < t[-1]  # the window is shorter than the series
    tr = Trajectory(pd.DataFrame({c: [0.0, 1.0] for c in COLUMNS}), {"events": ev})
    (line,) = [ln for ln in summary.load_event_lines(tr) if ln.startswith("opening load")]
    assert "none in the opening window" in line and " N " not in line


def test_an_opening_peak_in_the_window_is_found_and_a_later_one_is_not():
    """Of two peaks, the one inside the opening window is the opening load, though a later
    one outside it is larger."""
    scenario = load_scenario(OPENING, ["riser.stiffness=1e4"])
    start, p = prepare(scenario)
    end = events.opening_window(p)

    def shape(tau):
        snatch = 500.0 * np.exp(-(((tau - 0.002) / 0.001) ** 2))
        opening = 300.0 * np.exp(-(((tau - 0.5 * end) / 0.005) ** 2))
        late = 900.0 * np.exp(-(((tau - 0.25) / 0.01) ** 2))
        return snatch + opening + late

    t, tension, start, p = _synthetic(scenario, shape)
    ev = events.load_events(t, tension, scenario, start, p)
    assert ev["opening_load"]["t"] == pytest.approx(start.time + 0.5 * end, abs=2e-4)
    assert ev["opening_load"]["tension"] == pytest.approx(300.0, rel=1e-3)
    assert ev["snatch_load"]["tension"] == pytest.approx(500.0, rel=1e-3)


# ----------------------------------------------------------------------------- the bound
def test_the_refined_snatch_load_and_the_largest_tension_agree():
    """The opening scenario's snatch is its largest tension: the peak tension is the snatch
    load's refined value and time, not the sample below it (3268.4285 N beside a snatch load
    of 3268.4394 N before)."""
    _, tr = _run()
    ev = tr.meta["events"]
    snatch, peak = ev["snatch_load"], ev["peak_tension"]
    assert peak["tension"] == snatch["tension"] and peak["t"] == snatch["t"]
    for event in ("snatch_load", "opening_load"):
        assert ev[event]["tension"] <= peak["tension"]


def test_a_peak_is_not_refined_across_a_kink():
    """The parabola through three samples overshoots a kink (the fill's end, where ds/dt
    jumps): there the sample is the peak."""
    t = np.array([0.0, 1.0, 2.0])
    tension = np.array([0.0, 10.0, 8.0])
    tv, value = events.refined(t, tension, 1)
    assert value > 10.0  # smooth: the vertex above the sample
    assert events.refined(t, tension, 1, kinks=(1.0,)) == (1.0, 10.0)


# ----------------------------------------------------------------------------- design crossing
def _trajectory(y, v, meta=None) -> Trajectory:
    n = len(y)
    data = pd.DataFrame({c: np.zeros(n) for c in COLUMNS})
    data["t"], data["y_b"], data["v_b"] = np.arange(n, dtype=float), y, v
    return Trajectory(data, meta or {"events": {}})


def test_the_design_crossing_is_one_function_with_one_convention():
    """The run's summary, the calibration and the sweep's metric share one design crossing,
    and the backends' record shares its interpolation: {"t", "v_b"}, or None when the descent
    never crosses (the calibration's was {} before)."""
    assert summary.design_crossing is events.design_crossing
    assert calibrate.design_crossing is events.design_crossing
    assert base.crossing is events.crossing
    tr = _trajectory([1100.0, 1020.0, 980.0, 900.0], [90.0, 88.0, 86.0, 84.0])
    assert events.design_crossing(tr, 1000.0) == {"t": 1.5, "v_b": 87.0}
    assert events.design_crossing(tr, 800.0) is None
    assert events.crossing(tr.t, tr["y_b"], tr["v_b"], 800.0) is None
    # the backend's located event, when it was recorded for this altitude
    tr.meta["events"]["design_altitude"] = {"altitude": 1000.0, "t": 1.49, "v_b": 87.1}
    assert events.design_crossing(tr, 1000.0) == {"t": 1.49, "v_b": 87.1}
    assert events.design_crossing(tr, 1050.0) == {"t": 0.625, "v_b": 88.75}


def test_the_reports_opening_section_says_why_a_run_has_no_opening_load():
    """A run whose opening window holds no peak is listed under the opening section with
    that reason and the window, not as a backend without a riser tension."""
    from crosscheck.report.runner import BackendResult
    from crosscheck.report.sections import opening

    scenario = load_scenario(OPENING, ["riser.stiffness=1e4"])
    t, tension, start, p = _synthetic(scenario, lambda tau: 100.0 * np.exp(-tau / 0.01))
    ev = events.load_events(t, tension, scenario, start, p)
    assert "opening_load" not in ev
    tr = Trajectory(pd.DataFrame({c: [0.0, 1.0] for c in COLUMNS}), {"events": ev})
    section = opening(scenario, {"lagrange": BackendResult("lagrange", "ok", trajectory=tr)})
    ((name, why),) = section.absent
    assert name == "lagrange" and "no opening peak in the opening window" in why
    assert "snatch's first pulse lasts past" in why and "riser tension" not in why
