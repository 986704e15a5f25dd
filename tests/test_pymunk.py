"""The ``pymunk`` backend: agreement with ``lagrange``, first-order convergence, the signed
riser tension and its timing, the output grid and the stop, determinism, loud failures; and
what MODEL.md §10 adds to it: the step plan (the opening window, the breakpoints, the stiff
riser's step), the discrete Kirchhoff terms of the inflation and of the wind (shown to matter
by leaving each out), the loads' time, the opening load on the fine series.

Short descents (the paper's case stopped at 1300 m, ≈ 1.1 s of descent through the
deployment transient) except one full descent at the default step.  The analytic §10 cases
(closed-form and quadrature openings, the snatch, the Galilean wind) and the agreement on the
§10 paper scenarios run in ``tests/test_extensions.py`` and ``tests/test_agreement.py`` from
pymunk's rows in ``crosscheck/tolerances.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from crosscheck.backends import BackendError, Capability, get_backend
from crosscheck.backends.pymunk import backend as backend_module
from crosscheck.backends.pymunk import bodies
from crosscheck.physics import params as P
from crosscheck.physics.deployment import deployment_state, prepare
from crosscheck.physics.riser import axial_frequency
from crosscheck.physics.wind import wind
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.tolerances import BACKEND_CHECKS, EXTENSION_AGREEMENT, extension_tolerance
from crosscheck.verification import opening

from .conftest import MODELS, PAPER, VERIFICATION

TOL = BACKEND_CHECKS["pymunk"]  # crosscheck/tolerances.py

SHORT = ["simulation.stop_altitude=1300"]
FINE = ["simulation.output_step=0.00025"]  # holds every step midpoint of 2, 1 and 0.5 ms
NO_APPARENT_MASS = [
    "parachute.apparent_mass.k11=0",
    "parachute.apparent_mass.k22=0",
    "parachute.apparent_mass.k66=0",
]
STEPS = (2e-3, 1e-3, 5e-4)


def _lagrange(overrides):
    return get_backend("lagrange").run(load_scenario(PAPER, overrides), rtol=1e-12, atol=1e-12)


def _pymunk(overrides, **settings):
    return get_backend("pymunk").run(load_scenario(PAPER, overrides), **settings)


@pytest.fixture(scope="module")
def reference_short():
    """lagrange on a grid fine enough to hold every sample and step midpoint of pymunk."""
    return {"on": _lagrange(SHORT + FINE), "off": _lagrange(SHORT + FINE + NO_APPARENT_MASS)}


@pytest.fixture(scope="module")
def pymunk_short():
    return _pymunk(SHORT)


def errors(tr, ref) -> tuple[float, float, float]:
    """(position m, step-average tension at step midpoints / peak, tension column / peak)."""
    t = tr.t
    pos = np.hypot(
        tr["x_b"] - np.interp(t, ref.t, ref["x_b"]), tr["y_b"] - np.interp(t, ref.t, ref["y_b"])
    )
    peak = ref["tension"].max()
    mid = np.abs(tr["tension_step"] - np.interp(tr["tension_step_t"], ref.t, ref["tension"]))
    col = np.abs(tr["tension"] - np.interp(t, ref.t, ref["tension"]))
    return float(pos.max()), float(mid.max() / peak), float(col.max() / peak)


def test_declares_attitude_tension_approximate_apparent_mass_drift_and_the_extensions():
    caps = get_backend("pymunk").capabilities
    for flag in (
        Capability.ATTITUDE,
        Capability.RISER_TENSION,
        Capability.APPARENT_MASS_APPROXIMATE,
        Capability.CONSTRAINT_DRIFT,
        Capability.INFLATION,
        Capability.ELASTIC_RISER,
        Capability.WIND,
    ):
        assert flag in caps
    assert caps.apparent_mass == "approximate"


def test_agrees_with_lagrange_on_the_short_descent(pymunk_short, reference_short):
    pos, mid, col = errors(pymunk_short, reference_short["on"])
    assert pos < TOL["short_position_m"]
    assert mid < TOL["short_tension_rel_peak"]
    assert col < TOL["short_tension_column_rel_peak"]
    # the check is not vacuous: the riser carries ≈ 2 kN at deployment
    assert pymunk_short["tension"][0] > 1000.0
    assert pymunk_short.t[-1] == pytest.approx(reference_short["on"].t[-1], abs=TOL["stop_time_s"])


@pytest.mark.parametrize("apparent_mass", ["off", "on"])
def test_first_order_convergence_to_lagrange(apparent_mass, reference_short):
    extra = NO_APPARENT_MASS if apparent_mass == "off" else []
    errs = np.array(
        [errors(_pymunk(SHORT + extra, step_size=h), reference_short[apparent_mass]) for h in STEPS]
    )
    lo, hi = TOL["order"]
    for which in (0, 1):  # position, tension at step midpoints
        order = np.log2(errs[:-1, which] / errs[1:, which])
        assert np.all((lo < order) & (order < hi)), (which, errs[:, which], order)


def test_apparent_mass_effect_matches_lagrange(reference_short):
    """pymunk's apparent mass is approximate but not absent: its effect on B's path and on
    the tension (AM on − AM off) is lagrange's to within 1 %, although it is as large as
    pymunk's own step error."""
    on, off = _pymunk(SHORT, step_size=5e-4), _pymunk(SHORT + NO_APPARENT_MASS, step_size=5e-4)
    ref_on, ref_off = reference_short["on"], reference_short["off"]
    n = min(len(on), len(off)) - 1  # the stops differ
    t = on.t[:n]
    for column in ("x_b", "y_b", "tension"):
        effect = np.interp(t, ref_on.t, ref_on[column]) - np.interp(t, ref_off.t, ref_off[column])
        seen = on[column][:n] - off[column][:n]
        assert np.abs(effect).max() > (1.0 if column == "tension" else 0.01)  # N, m
        assert (
            np.abs(seen - effect).max() < TOL["apparent_mass_effect_rel"] * np.abs(effect).max()
        ), column


def test_lateral_apparent_mass_and_munk_moment_in_an_oblique_descent():
    """An oblique start in constant air makes the canopy pitch: φp and φc follow lagrange
    closely enough that leaving out the lateral remainder of M_a (1.2e-3 rad) or the Munk
    moment (3.1e-4 rad) would fail."""
    overrides = ["deployment.vx=150", "deployment.vy=-30", "simulation.stop_altitude=300"]
    scenario = load_scenario(VERIFICATION / "steady_descent.toml", overrides)
    tr = get_backend("pymunk").run(scenario, step_size=5e-4)
    ref = get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12)
    n = min(len(tr), len(ref)) - 1
    assert np.ptp(ref["phi_p"][:n]) > 0.1  # it does turn
    for column in ("phi_p", "phi_c"):
        assert np.abs(tr[column][:n] - ref[column][:n]).max() < TOL["oblique_angle_rad"]


def test_whole_descent_at_the_default_step_meets_the_targets():
    tr = _pymunk([])
    ref = _lagrange(["simulation.output_step=0.0005"])
    pos, mid, _ = errors(tr, ref)
    assert pos < TOL["full_position_m"] and mid < TOL["full_tension_rel_peak"]
    assert tr.meta["events"]["stop"]["reached_stop_altitude"]
    assert tr.meta["events"]["design_altitude"]["t"] == pytest.approx(
        ref.meta["events"]["design_altitude"]["t"], abs=TOL["stop_time_s"]
    )


def test_signed_tension_agrees_with_the_joint_impulse(pymunk_short):
    stats = pymunk_short.meta["stats"]
    peak = np.abs(pymunk_short["tension"]).max()
    assert stats["impulse_check_max_N"] < TOL["impulse_check_rel"] * peak
    assert stats["transverse_impulse_max_N"] < TOL["impulse_check_rel"] * peak
    assert pymunk_short.meta["invariants"]["riser_drift_max_m"] < TOL["riser_drift_m"]
    assert np.abs(pymunk_short["riser_drift"]).max() < TOL["riser_drift_m"]


def test_a_pushing_riser_gives_negative_tension_like_lagrange():
    """No canopy drag, a draggy projectile below: B decelerates, the riser pushes P.

    The joint's impulse is unsigned; the sign comes from P's velocity change.
    """
    overrides = ["parachute.tangential_coefficient=0", "simulation.stop_altitude=300"]
    scenario = load_scenario(VERIFICATION / "steady_descent.toml", overrides)
    tr = get_backend("pymunk").run(scenario)
    ref = get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12)
    assert ref["tension"].max() < -0.2  # compressed throughout
    n = min(len(tr), len(ref)) - 1
    assert np.abs(tr["tension"][:n] - ref["tension"][:n]).max() < TOL["slack_tension_N"]
    assert tr.meta["invariants"]["slack_samples"] > 0
    assert any("slack riser" in w for w in tr.meta["warnings"])


def test_output_grid_the_stop_and_the_step_midpoints(pymunk_short):
    scenario = load_scenario(PAPER, SHORT)
    start, dt = deployment_state(scenario), scenario.simulation.output_step
    t, y = pymunk_short.t, pymunk_short["y_b"]
    n = len(t)
    np.testing.assert_array_equal(t[:-1], start.time + np.arange(n - 1) * dt)
    assert 0.0 < t[-1] - t[-2] <= dt
    assert y[-1] == pytest.approx(1300.0, abs=1e-9)
    assert np.all(y[:-1] > 1300.0)  # never a sample past the stop
    assert y[0] == start.y_b and pymunk_short["x_b"][0] == start.x_b
    h = get_backend("pymunk").Settings().step_size
    mids = pymunk_short["tension_step_t"]
    assert mids[0] == pytest.approx(start.time + h / 2, abs=1e-12)
    np.testing.assert_allclose(mids[1:-1], t[1:-1] - h / 2, rtol=0, atol=1e-9)
    assert t[-1] - h <= mids[-1] <= t[-1]


def test_same_scenario_and_settings_give_the_same_numbers(pymunk_short):
    again = _pymunk(SHORT)
    pd.testing.assert_frame_equal(pymunk_short.data, again.data, check_exact=True)
    assert pymunk_short.meta["stats"] == again.meta["stats"]


@pytest.mark.parametrize(
    ("overrides", "step"),
    [
        ([], 5e-3),  # beyond the stability limit at deployment: the riser stretches
        ([], 4e-3),  # just beyond it: the tension oscillates from step to step
        # ten times the paper's apparent mass stiffens the pitch mode past the default step
        (
            [
                "parachute.apparent_mass.k11=11",
                "parachute.apparent_mass.k22=3",
                "parachute.apparent_mass.k66=3.4",
            ],
            1e-3,
        ),
    ],
)
def test_an_unstable_step_fails_loudly_and_names_the_step(overrides, step):
    with pytest.raises(BackendError, match=f"step = {step:g} s.*smaller solver.pymunk.step_size"):
        _pymunk(SHORT + overrides + ["simulation.output_step=0.02"], step_size=step)


@pytest.mark.parametrize(
    ("setting", "value", "problem"),
    [
        ("step_size", 3e-3, "must divide simulation.output_step"),
        ("step_size", -1e-3, "must be positive"),
        ("error_bias", 1.0, r"must be in \[0, 1\)"),
        ("apparent_mass_passes", 0, "at least 1"),
    ],
)
def test_bad_settings_are_errors_naming_the_key(setting, value, problem):
    with pytest.raises(ScenarioError, match=f"solver.pymunk.{setting}.*{problem}"):
        _pymunk(SHORT, **{setting: value})


def test_the_stop_is_interpolated_within_its_step_whatever_the_output_step(pymunk_short):
    """With a sample at every step, the stop row comes at most one step after the last
    sample, and it is the same state as with the coarser output grid."""
    h = get_backend("pymunk").Settings().step_size
    every_step = _pymunk(SHORT + ["simulation.output_step=0.001"])
    t = every_step.t
    assert 0.0 < t[-1] - t[-2] <= h * (1 + 1e-9)
    np.testing.assert_array_equal(
        every_step.data.iloc[-1][["t", "x_b", "y_b", "vx_b", "vy_b"]],
        pymunk_short.data.iloc[-1][["t", "x_b", "y_b", "vx_b", "vy_b"]],
    )


# ----------------------------------------------------------------------------- MODEL.md §10
def _plan(path, overrides=(), **settings):
    scenario = load_scenario(path, list(overrides))
    start, p = prepare(scenario)
    plan = backend_module.plan_steps(scenario, start, p, backend_module.PymunkSettings(**settings))
    return plan, start, p


def test_the_opening_window_is_stepped_finer_with_a_step_end_at_the_fill_time():
    plan, start, p = _plan(MODELS / "zhu_liu_2009_inflation.toml")
    t_fill = start.time + p[P.FILL_TIME]  # 3.6 ms after deployment, off the 1 ms grid
    h_window, h_after = plan.step_sizes()
    assert h_after == pytest.approx(1e-3) and h_window <= p[P.FILL_TIME] / 300
    steps = []
    for t, dt, _, _, _ in plan:
        steps.append((t, dt))
        if t > start.time + 0.05:
            break
    ends = np.array([t for t, _ in steps])
    assert np.min(np.abs(ends - t_fill)) == 0.0  # a step ends exactly at τ = t_f
    sizes = np.array([dt for _, dt in steps])
    window_end = start.time + plan.window_intervals * plan.output_step
    assert window_end >= start.time + 5 * p[P.FILL_TIME] + 0.02  # events.opening_window
    inside = ends <= window_end + 1e-12
    assert np.all(sizes[inside] <= h_window * (1 + 1e-9))  # split, never lengthened, at t_f
    assert np.all(sizes[ends > window_end + 1e-9] == h_after)


@pytest.mark.parametrize(("start_time", "split"), [(66.0, False), (66.0004, True)])
def test_a_gust_starts_and_ends_on_a_step_end(start_time, split):
    """On the 1 ms grid the gust's times already are step ends; off it a step is split."""
    plan, _, _ = _plan(MODELS / "zhu_liu_2009_wind.toml", [f"wind.gust.start_time={start_time}"])
    gust = (start_time, start_time + 2.0)
    ends, sizes = [], []
    for t, dt, _, _, _ in plan:
        ends.append(t)
        sizes.append(dt)
        if t > gust[1] + 0.01:
            break
    ends = np.array(ends)
    for b in gust:
        assert np.min(np.abs(ends - b)) < 1e-12
    assert (np.min(sizes) < 0.9e-3) == split


def test_a_stiff_riser_gets_a_stable_step_from_its_stiffness():
    """ω h after the opening window below half the explicit scheme's stability limit
    2(√(1 + ζ²) − ζ), and ω h ≤ opening_axial_phase inside it, for 5e4 to 1e7 N/m (the
    schema's range)."""
    settings = backend_module.PymunkSettings()
    mu = 0.15 * 12.0 / 12.15
    for k in (5e4, 1e6, 1e7):
        c = 2 * 0.1 * math.sqrt(k * mu)  # damping ratio 0.1
        plan, _, p = _plan(
            MODELS / "zhu_liu_2009_opening.toml", [f"riser.stiffness={k}", f"riser.damping={c}"]
        )
        omega, limit = axial_frequency(p), bodies.axial_stability_limit(p)
        assert omega == pytest.approx(math.sqrt(k / mu))
        assert limit == pytest.approx(2 * (math.sqrt(1.01) - 0.1))
        h_window, h_after = plan.step_sizes()
        assert omega * h_after <= settings.axial_fraction * limit
        assert omega * h_window <= settings.opening_axial_phase * (1 + 1e-9)
    assert h_after < 1.2e-4  # 1e7 N/m: 111 µs, the cost grows as √k


STIFF = ["simulation.max_time=0.1", "simulation.output_step=0.001"]


def _stiff(k=1e6):
    mu = 0.15 * 12.0 / 12.15
    c = 2 * 0.1 * math.sqrt(k * mu)
    return load_scenario(
        MODELS / "zhu_liu_2009_opening.toml", STIFF + [f"riser.stiffness={k}", f"riser.damping={c}"]
    )


def test_a_1e6_riser_runs_stable_and_follows_lagrange():
    """1e6 N/m (ω = 2600 rad/s): the 1 ms default step would be unstable (ω h = 2.6 > 1.81);
    the plan's 0.33 ms is not.  A coarser opening window than the default keeps this short."""
    scenario = _stiff()
    ref = get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12).on_grid()
    tr = get_backend("pymunk").run(scenario, opening_axial_phase=0.05).on_grid()
    assert tr.meta["stats"]["step_size"] == pytest.approx(1e-3 / 3)
    n = min(len(tr), len(ref))
    after = tr.t[:n] > tr.meta["stats"]["opening_window_end"]
    error = np.abs(tr["tension"][:n] - ref["tension"][:n])[after].max() / ref["tension"].max()
    assert error < TOL["stiff_tension_rel_peak"]
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    assert pos.max() < TOL["stiff_position_m"]


def test_without_the_stability_cap_the_stiff_riser_fails_loudly(monkeypatch):
    monkeypatch.setattr(backend_module, "axial_stability_limit", lambda p: math.inf)
    with pytest.raises(BackendError, match="pymunk: "):
        get_backend("pymunk").run(
            _stiff().replace(**{"simulation.max_time": 0.3}), opening_axial_phase=0.05
        )


def test_the_closest_approach_within_a_step_is_seen():
    """The bodies pass through each other within a step: |A − C| is 0.01 m at both ends,
    0 in between."""
    lp, lb = 0.3, 0.1
    # P's CM at the origin (C at x = 0.3), B along +x with its attachment 0.01 m beyond C,
    # then 0.01 m before it: A − C goes from +0.01 to −0.01 along x
    s0 = (0.0, 0.0, 0.0, 0, 0, 0, lp + 0.01 + lb, 0.0, 0.0, 0, 0, 0)
    s1 = (0.0, 0.0, 0.0, 0, 0, 0, lp - 0.01 + lb, 0.0, 0.0, 0, 0, 0)
    assert bodies.closest_approach(s0, s1, lp, lb) == pytest.approx(0.0, abs=1e-15)
    assert bodies.riser_state(s1, lp, lb)[0] == pytest.approx(0.01)


def _closed_form_error(case):
    scenario = load_scenario(VERIFICATION / f"{case}.toml")
    tr = get_backend("pymunk").run(scenario, max_energy_residual=1.0)
    an = opening(scenario)
    ref = an.tension(tr.t)
    speed = np.max(np.abs(tr["v_b"] / an.speed(tr.t) - 1))
    return speed, np.max(np.abs(tr["tension"] - ref)) / ref.max()


def test_the_momentum_difference_carries_the_growing_apparent_mass(monkeypatch):
    """The quadrature opening (k11 > 0): with a11, a22, a66 of the step's start taken at its
    end (∂M_a/∂t left out of the discrete Kirchhoff form) it fails by far."""
    speed, tension = _closed_form_error("inflation_quadrature")
    assert tension < extension_tolerance("pymunk", "quadrature_tension")
    monkeypatch.setattr(bodies.ParachuteLoads, "_start_apparent_mass", lambda self, y: self.end)
    speed_wrong, tension_wrong = _closed_form_error("inflation_quadrature")
    assert speed_wrong > 30 * extension_tolerance("pymunk", "quadrature_speed")
    assert tension_wrong > 100 * extension_tolerance("pymunk", "quadrature_tension")


def test_the_loads_time_is_the_step_midpoint(monkeypatch):
    """The canopy's growing area at the step's midpoint (where the step-average tension is
    attributed); at its end, the closed-form opening is 9 (speed) and 40 (tension) times
    less accurate."""
    speed, tension = _closed_form_error("inflation_closed_form")
    monkeypatch.setattr(bodies, "LOAD_TIME", 0.0)
    speed_end, tension_end = _closed_form_error("inflation_closed_form")
    assert speed_end > 5 * speed and tension_end > 20 * tension


def test_the_opening_load_is_located_on_the_fine_steps():
    """The paper's 3.6 ms opening: the peak (the jump at t_f) from the fine series of the
    step midpoints, close to lagrange's and between the 100 Hz samples."""
    scenario = load_scenario(MODELS / "zhu_liu_2009_inflation.toml", SHORT)
    tr = get_backend("pymunk").run(scenario)
    ref = get_backend("lagrange").run(scenario, rtol=1e-12, atol=1e-12)
    a, b = tr.meta["events"]["opening_load"], ref.meta["events"]["opening_load"]
    peak = ref.meta["events"]["peak_tension"]["tension"]
    tol = EXTENSION_AGREEMENT["zhu_liu_2009_inflation"]["pymunk"]["load_rel_peak"]
    assert abs(a["tension"] - b["tension"]) / peak < tol
    assert abs(a["t"] - b["t"]) < 1e-4
    assert a["tension"] > 1.5 * tr["tension"][1]  # no 100 Hz sample comes near it
    assert 0 < a["t"] - tr.t[0] <= a["fill_time"]


GUST = [
    "wind.gust.start_time=61.3",
    "wind.gust.duration=0.2",
    "wind.gust.amplitude_x=-20",
    "wind.gust.amplitude_y=10",
    *SHORT,
]
CALM = ["wind.gust.amplitude_x=0", "wind.gust.amplitude_y=0"]


@pytest.fixture(scope="module")
def gust_effect_lagrange():
    """lagrange's effect of a strong gust just after deployment (gust − calm) on the tension."""
    path = MODELS / "zhu_liu_2009_wind.toml"
    runs = [_lagrange_at(path, GUST + extra) for extra in ([], CALM)]
    return runs


def _lagrange_at(path, overrides):
    return get_backend("lagrange").run(load_scenario(path, overrides), rtol=1e-12, atol=1e-12)


def _gust_effect_error(ref, **settings):
    path = MODELS / "zhu_liu_2009_wind.toml"
    gust, calm = (
        get_backend("pymunk").run(load_scenario(path, GUST + extra), **settings)
        for extra in ([], CALM)
    )
    n = min(len(gust), len(calm), len(ref[0]), len(ref[1])) - 1
    effect = ref[0]["tension"][:n] - ref[1]["tension"][:n]
    seen = gust["tension"][:n] - calm["tension"][:n]
    return np.abs(seen - effect).max() / np.abs(effect).max()


def test_the_gust_effect_on_the_tension_follows_lagrange(gust_effect_lagrange):
    """The gust's effect on the riser tension (gust − calm, which cancels the step error of
    the deployment) is lagrange's."""
    assert _gust_effect_error(gust_effect_lagrange) < TOL["gust_tension_effect_rel"]


def _no_time_derivative_of_the_wind(monkeypatch):
    """The start's wind taken at the step's end time: ∂w/∂t leaves the momentum difference."""
    monkeypatch.setattr(
        bodies.ParachuteLoads, "_start_wind", lambda self, y: wind(y, self.t, self.p)[:2]
    )


def _inertial_velocity(monkeypatch):
    """The apparent mass of v instead of the relative u = v − w: no wind in its momentum,
    its Munk moment or its shear term (the loads keep the relative velocity)."""
    monkeypatch.setattr(bodies, "wind", lambda y, t, p: (0.0, 0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize("mutation", [_no_time_derivative_of_the_wind, _inertial_velocity])
def test_the_gust_effect_needs_the_wind_terms_of_the_relative_flow(
    mutation, gust_effect_lagrange, monkeypatch
):
    """Leave out ∂w/∂t (1.0e-2 of the effect) or use the inertial velocity (5.7e-2): the
    gust's effect on the tension is no longer lagrange's."""
    mutation(monkeypatch)
    assert _gust_effect_error(gust_effect_lagrange) > 4 * TOL["gust_tension_effect_rel"]
