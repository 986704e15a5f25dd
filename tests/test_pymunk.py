"""The ``pymunk`` backend: agreement with ``lagrange``, first-order convergence, the signed
riser tension and its timing, the output grid and the stop, determinism, loud failures.

Short descents (the paper's case stopped at 1300 m, ≈ 1.1 s of descent through the
deployment transient) except one full descent at the default step.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from crosscheck.backends import BackendError, Capability, get_backend
from crosscheck.physics.deployment import deployment_state
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.tolerances import BACKEND_CHECKS

from .conftest import PAPER, VERIFICATION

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


def test_declares_attitude_tension_approximate_apparent_mass_and_drift():
    caps = get_backend("pymunk").capabilities
    for flag in (
        Capability.ATTITUDE,
        Capability.RISER_TENSION,
        Capability.APPARENT_MASS_APPROXIMATE,
        Capability.CONSTRAINT_DRIFT,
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
        [errors(_pymunk(SHORT + extra, step=h), reference_short[apparent_mass]) for h in STEPS]
    )
    lo, hi = TOL["order"]
    for which in (0, 1):  # position, tension at step midpoints
        order = np.log2(errs[:-1, which] / errs[1:, which])
        assert np.all((lo < order) & (order < hi)), (which, errs[:, which], order)


def test_apparent_mass_effect_matches_lagrange(reference_short):
    """pymunk's apparent mass is approximate but not absent: its effect on B's path and on
    the tension (AM on − AM off) is lagrange's to within 1 %, although it is as large as
    pymunk's own step error."""
    on, off = _pymunk(SHORT, step=5e-4), _pymunk(SHORT + NO_APPARENT_MASS, step=5e-4)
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
    tr = get_backend("pymunk").run(scenario, step=5e-4)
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
    h = get_backend("pymunk").Settings().step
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
    with pytest.raises(BackendError, match=f"step = {step:g} s.*smaller solver.pymunk.step"):
        _pymunk(SHORT + overrides + ["simulation.output_step=0.02"], step=step)


@pytest.mark.parametrize(
    ("setting", "value", "problem"),
    [
        ("step", 3e-3, "must divide simulation.output_step"),
        ("step", -1e-3, "must be positive"),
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
    h = get_backend("pymunk").Settings().step
    every_step = _pymunk(SHORT + ["simulation.output_step=0.001"])
    t = every_step.t
    assert 0.0 < t[-1] - t[-2] <= h * (1 + 1e-9)
    np.testing.assert_array_equal(
        every_step.data.iloc[-1][["t", "x_b", "y_b", "vx_b", "vy_b"]],
        pymunk_short.data.iloc[-1][["t", "x_b", "y_b", "vx_b", "vy_b"]],
    )
