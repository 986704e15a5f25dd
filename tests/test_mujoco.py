"""The ``mujoco`` backend: its engine conventions, the paper's case against lagrange on a short
descent, sampling and the exact stop, the loud failures, the soft constraint's behaviour.

The shared tests (test_verification, test_extensions, test_agreement) hold it to its rows of
crosscheck.tolerances; these check what is particular to MuJoCo, with the tolerances of
``BACKEND_CHECKS["mujoco"]``.  Short descents only (to 1300 m, about 1.1 s after deployment).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from crosscheck.backends import BackendError, get_backend
from crosscheck.errors import ScenarioError
from crosscheck.physics import params as P
from crosscheck.physics.deployment import prepare
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import BACKEND_CHECKS

from .conftest import PAPER, VERIFICATION

mujoco = pytest.importorskip("mujoco")
TOL = BACKEND_CHECKS["mujoco"]
SHORT = ["simulation.stop_altitude=1300"]
NO_APPARENT_MASS = [f"parachute.apparent_mass.k{i}=0" for i in (11, 22, 66)]


@functools.cache
def _run(*overrides: str, **settings):
    return get_backend("mujoco").run(load_scenario(PAPER, [*SHORT, *overrides]), **settings)


@functools.cache
def _lagrange(*overrides: str):
    return get_backend("lagrange").run(
        load_scenario(PAPER, [*SHORT, *overrides]), rtol=1e-12, atol=1e-12
    )


def _differences(tr, ref):
    n = min(len(tr), len(ref)) - 1
    assert np.allclose(tr.t[:n], ref.t[:n], rtol=0, atol=1e-9)
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    ten = np.abs(tr["tension"][:n] - ref["tension"][:n]) / np.max(ref["tension"])
    return float(pos.max()), ten


def _model(scenario, **settings):
    from crosscheck.backends.mujoco.model import MujocoModel

    backend = get_backend("mujoco")
    s = backend.settings_for(scenario, **settings)
    start, p = prepare(scenario)
    return MujocoModel(mujoco, start, p.copy(), s, s.timestep), start, p


# ----------------------------------------------------------------------------- the engine
def test_the_hinge_angle_is_the_clockwise_angle_and_the_tendon_is_the_riser():
    """A hinge about +y by φ turns the body's x axis to e(φ) = (cos φ, −sin φ) in (x, y = z);
    the tendon between C and A has the riser's length, the equality's offset is from the
    tendon's length at qpos0 (so it holds lc exactly at line stretch)."""
    model, start, p = _model(load_scenario(PAPER))
    m, d = model.m, model.d
    mujoco.mj_forward(m, d)
    for body, phi in ((1, start.q[2]), (2, start.q[4])):
        axis = d.xmat[body].reshape(3, 3)[:, 0]
        assert np.allclose(axis, (math.cos(phi), 0.0, -math.sin(phi)), atol=1e-15)
    assert m.tendon_length0[0] == pytest.approx(p[P.LP] + p[P.LB], abs=1e-15)
    # the shared deployment state has |A − C| = lc to the rounding of 18 km coordinates
    assert d.ten_length[0] == pytest.approx(p[P.LC], abs=1e-9 * p[P.LC])
    assert abs(d.efc_pos[0]) < 1e-9 and d.efc_type[0] == mujoco.mjtConstraint.mjCNSTR_EQUALITY


def test_mujoco_4_has_no_distance_equality():
    with pytest.raises(ValueError, match="unrecognized element"):
        mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><geom name='a' size='1'/><geom name='b' size='1'/>"
            "</worldbody><equality><distance geom1='a' geom2='b'/></equality></mujoco>"
        )


def test_armature_takes_effect_through_set_const_which_overwrites_its_data():
    model, _, _ = _model(load_scenario(PAPER))
    m, d = model.m, model.d
    mass = np.zeros((m.nv, m.nv))
    m.dof_armature[0] = 1.0
    mujoco.mj_forward(m, d)
    mujoco.mj_fullM(m, d, mass)
    assert mass[0, 0] == pytest.approx(m.body_mass[1])  # not yet
    qpos = d.qpos.copy()
    mujoco.mj_setConst(m, model.scratch)
    mujoco.mj_forward(m, d)
    mujoco.mj_fullM(m, d, mass)
    assert mass[0, 0] == pytest.approx(m.body_mass[1] + 1.0)
    assert np.array_equal(d.qpos, qpos)  # the run's data untouched ...
    assert not model.scratch.qpos.any()  # ... the scratch data reset to qpos0


def test_the_loads_are_evaluated_at_every_rk4_stage():
    """mjcb_passive is called once by mj_forward and once by each of RK4's three later stages,
    at the stage times t, t + h/2, t + h/2, t + h."""
    model, start, _ = _model(load_scenario(PAPER))
    times = []
    model.install()
    try:
        mujoco.set_mjcb_passive(lambda m, d: (times.append(d.time), model.passive(m, d)))
        model.settle()
        times.clear()
        model.advance(1e-3, start.time + 1e-3)
    finally:
        model.uninstall()
    h = 1e-3
    # three RK4 stages, then the settle at the step's end
    assert np.allclose(times, start.time + np.array([h / 2, h / 2, h, h]), atol=1e-12)
    assert mujoco.get_mjcb_passive() is None


# ----------------------------------------------------------------------------- the paper's case
def test_the_paper_case_without_apparent_mass_within_1e_3():
    """Issue 14: apparent mass off, at the defaults: position within 1e-3 m, tension within
    1e-3 of its peak (the short descent through the deployment transient)."""
    pos, ten = _differences(_run(*NO_APPARENT_MASS), _lagrange(*NO_APPARENT_MASS))
    assert pos < TOL["no_apparent_mass_position_m"] <= 1e-3
    assert ten.max() < TOL["no_apparent_mass_tension_rel_peak"] <= 1e-3


def test_the_paper_case_with_apparent_mass():
    tr, ref = _run(), _lagrange()
    pos, ten = _differences(tr, ref)
    assert pos < TOL["short_position_m"]
    assert ten.max() < TOL["short_tension_rel_peak"]
    # the error is the impedance's, at deployment: the constraint starts at rest and gives
    # d of the hard force; a few time constants later the tension is right
    assert ten[0] == pytest.approx(1.0 - tr.meta["settings"]["solimp"], rel=1e-3)
    assert ten[tr.t[: len(ten)] - tr.t[0] > 0.1].max() < TOL["late_tension_rel_peak"]
    assert tr.meta["invariants"]["riser_drift_max_m"] < TOL["drift_m"]
    assert tr.meta["invariants"]["energy_residual_relative"] < TOL["energy_residual"]


def test_samples_on_the_grid_and_the_stop_exact():
    tr, ref = _run(), _lagrange()
    dt = 0.01
    k = np.round((tr.t[:-1] - tr.t[0]) / dt)
    assert np.all(np.diff(k) == 1)
    assert np.max(np.abs(tr.t[:-1] - (tr.t[0] + k * dt))) < TOL["sample_time_s"]
    assert tr["y_b"][-1] == pytest.approx(1300.0, abs=TOL["stop_altitude_m"])
    assert np.all(tr["y_b"][:-1] > 1300.0)
    assert tr.t[-1] == pytest.approx(ref.t[-1], abs=TOL["stop_time_s"])
    assert tr.meta["events"]["stop"]["reached_stop_altitude"]


def test_the_tension_is_positive_and_minus_the_constraint_force():
    """efc_force of the equality row is negative in tension: the tension column is > 0."""
    tr = _run()
    assert np.all(tr["tension"] > 0.0)
    assert tr.meta["invariants"]["slack_samples"] == 0


# ----------------------------------------------------------------------------- softness
def test_the_soft_constraint_gives_d_of_the_first_tension_and_drifts_as_tau_squared():
    """What MuJoCo's softness does to the riser: at deployment the constraint is at rest and
    delivers d of the hard force (1 − d low), and the riser stretches by about
    (1 − d)·a_u·τ², a_u = T/μ' the unconstrained relative acceleration (μ' the chain's
    reduced mass along the riser).  MuJoCo's defaults (τ = 0.02 s, d = 0.9) stretch it by half
    a metre here (the issue's prototype, a simpler case, saw 3.9 cm and 9 %)."""
    from crosscheck.physics.apparent_mass import current_apparent_mass

    ref = _lagrange()
    s = load_scenario(PAPER, SHORT)
    start, p = prepare(s)
    a11 = current_apparent_mass(start.time, start.q[1], p)[0]
    a_u = ref["tension"][0] * (1.0 / (p[P.MP] + a11) + 1.0 / p[P.MB])
    for tau, d in ((0.002, 0.9999), (0.02, 0.9)):
        tr = _run(solref_timeconst=tau, solimp=d, max_drift=1.0, max_energy_residual=1.0)
        _, ten = _differences(tr, ref)
        assert ten[0] == pytest.approx(1.0 - d, rel=1e-3)
        ratio = tr.meta["invariants"]["riser_drift_max_m"] / ((1.0 - d) * a_u * tau**2)
        assert 0.8 < ratio < 1.0, (tau, d, ratio)


# ----------------------------------------------------------------------------- failures
def test_a_drift_beyond_max_drift_is_one_line():
    with pytest.raises(BackendError) as info:
        _run(max_drift=1e-7)
    assert "\n" not in str(info.value) and "drifts" in str(info.value)
    assert mujoco.get_mjcb_passive() is None  # the callback is removed on failure too


def test_an_energy_residual_beyond_its_limit_is_one_line():
    with pytest.raises(BackendError) as info:
        _run(max_energy_residual=1e-12)
    assert "\n" not in str(info.value) and "energy balance" in str(info.value)


def test_a_diverging_run_is_one_line():
    """Explicit Euler at 10 ms on the canopy's stiff pitch mode (ω ≈ 700 rad/s) diverges."""
    with pytest.raises(BackendError) as info:
        _run(integrator="Euler", timestep=0.01, solref_timeconst=0.02)
    msg = str(info.value)
    assert "\n" not in msg and ("diverged" in msg or "not finite" in msg or "drifts" in msg)


@pytest.mark.parametrize(
    ("setting", "value", "words"),
    [
        ("solref_timeconst", 1e-3, "2·timestep"),
        ("solimp", 0.99999, "MuJoCo's range"),
        ("integrator", "RK45", "one of"),
    ],
)
def test_bad_settings_are_one_line(setting, value, words):
    with pytest.raises(ScenarioError) as info:
        get_backend("mujoco").settings_for(load_scenario(PAPER), **{setting: value})
    assert "\n" not in str(info.value) and words in str(info.value)


def test_a_stiff_riser_gets_a_step_that_resolves_it():
    """The step is at most max_riser_phase_step/ω for the elastic riser's axial mode."""
    from crosscheck.backends.mujoco.backend import largest_step

    s = load_scenario(VERIFICATION / "stiffness_ladder.toml", ["riser.stiffness=1e6"])
    _, p = prepare(s)
    settings = get_backend("mujoco").settings_for(s)
    mu = p[P.MP] * p[P.MB] / (p[P.MP] + p[P.MB])
    assert largest_step(p, settings) == pytest.approx(0.2 / math.sqrt(1e6 / mu))


def test_the_deadline_stops_the_step_loop_with_one_line():
    with pytest.raises(BackendError) as info:
        get_backend("mujoco").run(load_scenario(PAPER, SHORT), timeout=1e-9)
    assert "\n" not in str(info.value) and "time limit" in str(info.value)
    assert mujoco.get_mjcb_passive() is None
    # and the next run takes the callback again (the lock was released)
    tr = get_backend("mujoco").run(load_scenario(PAPER, [*SHORT, "simulation.max_time=0.05"]))
    assert tr.t[-1] == pytest.approx(tr.t[0] + 0.05)


def test_the_approximate_apparent_mass_meets_the_analytic_deceleration():
    """The shared test skips an approximate apparent mass on vertical_deceleration (where the
    answer depends on a11): the armature plus the estimated remainder meets it all the same."""
    from crosscheck.verification import vertical_descent

    s = load_scenario(VERIFICATION / "vertical_deceleration.toml")
    tr = get_backend("mujoco").run(s)
    an = vertical_descent(s)
    err = np.max(np.abs(tr["v_b"] - an.speed(tr.t)) / an.speed(tr.t))
    assert err < TOL["apparent_mass_descent_speed"]
    no_am = vertical_descent(s, with_apparent_mass=False)  # and a11 matters here
    assert np.max(np.abs(no_am.speed(tr.t) / an.speed(tr.t) - 1)) > 1e3 * err
