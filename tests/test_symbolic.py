"""Tests of the ``symbolic`` backend: sympy.physics.mechanics against the hand derivation.

``symbolic`` builds its equations from bodies, points and loads; ``lagrange`` codes the
derived eq. 12 by hand.  Agreement between the two is a check of both derivations.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, BackendError, Capability, get_backend
from crosscheck.backends import symbolic as S
from crosscheck.backends.lagrange import accelerations as lagrange_accelerations
from crosscheck.backends.lagrange import riser_force as lagrange_riser_force
from crosscheck.physics import params as P
from crosscheck.physics.deployment import deployment_state
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.tolerances import BACKEND_CHECKS

PAPER = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009.toml"
SHORT = ["simulation.stop_altitude=1300"]  # about 1.4 s of descent, through the opening shock
PAST_DESIGN = ["simulation.stop_altitude=990"]  # just past the 1000 m design point
# the paper's blunt body has no lift or moment: this variant exercises Fb ⊥ v and Mb too
LIFTING = ["projectile.lift_slope_per_rad=1.5", "projectile.moment_slope_per_rad=-0.4"]

TIGHT = {"rtol": 1e-12, "atol": 1e-12}  # both backends, for trajectory agreement
TOL = BACKEND_CHECKS["symbolic"]  # crosscheck/tolerances.py


@pytest.fixture(scope="module")
def short():
    return load_scenario(PAPER, SHORT)


@pytest.fixture(scope="module")
def params(short):
    return P.pack(short)


@pytest.fixture(scope="module")
def runs(short):
    """(symbolic, lagrange) on the short descent, both at tight tolerances."""
    return (
        get_backend("symbolic").run(short, **TIGHT),
        get_backend("lagrange").run(short, **TIGHT),
    )


def random_states(n: int, seed: int = 20090701) -> list[np.ndarray]:
    """(q, q̇) with arbitrary angles and rates, altitudes where the apparent mass matters."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        q = np.concatenate(
            ([rng.uniform(-1e3, 1e3), rng.uniform(0.0, 3e3)], rng.uniform(-np.pi, np.pi, 3))
        )
        dq = np.concatenate((rng.uniform(-250.0, 250.0, 2), rng.uniform(-20.0, 20.0, 3)))
        states.append(np.concatenate((q, dq)))
    return states


@pytest.mark.parametrize("overrides", [SHORT, SHORT + LIFTING], ids=["paper", "lifting"])
def test_mass_matrix_and_forcing_agree_with_hand_derivation(overrides):
    params = P.pack(load_scenario(PAPER, overrides))
    eq = S.equations()
    for y in random_states(20):
        m, f, force_b = S.mass_matrix_forcing(0.0, y, params, eq)
        qdd_ref, fbx, fby = lagrange_accelerations(0.0, y, params)
        assert np.abs(qdd_ref).max() > 1.0  # a state with real dynamics, not a trivial one
        # the kinetic energy is a positive definite quadratic form in q̇
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0.0
        residual = f - m @ qdd_ref
        assert np.abs(residual).max() <= TOL["forcing_relative"] * max(1.0, np.abs(f).max())
        qdd = np.linalg.solve(m, f)
        err = np.abs(qdd - qdd_ref).max() / max(1.0, np.abs(qdd_ref).max())
        assert err <= TOL["qdd_relative"], (y, qdd, qdd_ref)
        assert force_b == pytest.approx((fbx, fby), rel=1e-13, abs=1e-12)


def test_mass_matrix_contains_the_apparent_mass(params):
    """M[0:2, 0:2] = (mp + mb)·I + a11·e·eᵀ + a22·n·nᵀ at P's altitude (MODEL.md §2)."""
    from crosscheck.physics.apparent_mass import apparent_mass
    from crosscheck.physics.atmosphere import density

    y = random_states(1, seed=7)[0]
    m, _, _ = S.mass_matrix_forcing(0.0, y, params, S.equations())
    a11, a22, _ = apparent_mass(density(y[1], params), params)
    assert a11 > 0.01 * params[P.MP] and a22 > 0.005 * params[P.MP]  # not negligible
    phi = y[2]
    e, n = np.array([np.cos(phi), -np.sin(phi)]), np.array([np.sin(phi), np.cos(phi)])
    expected = (
        (params[P.MP] + params[P.MB]) * np.eye(2) + a11 * np.outer(e, e) + a22 * np.outer(n, n)
    )
    np.testing.assert_allclose(m[:2, :2], expected, rtol=1e-13, atol=1e-13)


def test_riser_force_agrees_and_the_link_carries_no_transverse_force(params):
    for y in random_states(10, seed=3):
        tension, transverse = S.riser_force(0.0, y, params)
        ref_tension, _ = lagrange_riser_force(0.0, y, params)
        assert tension == pytest.approx(ref_tension, rel=1e-9, abs=1e-9 * abs(ref_tension))
        assert abs(transverse) <= 1e-9 * max(1.0, abs(tension))


def test_short_descent_agrees_with_lagrange(runs):
    sym, lag = runs
    n = min(len(sym), len(lag)) - 1  # common output-grid rows; the stop rows follow
    assert n > 100
    np.testing.assert_array_equal(sym.t[:n], lag.t[:n])
    assert sym.t[-1] == pytest.approx(lag.t[-1], abs=1e-9)
    rows = np.r_[np.arange(n), -1]
    peak = np.max(lag["tension"])
    assert peak > 10 * (12.0 + 0.15) * 9.80665  # the opening shock is in the run
    for col in ("x_b", "y_b"):
        assert np.abs(sym[col][rows] - lag[col][rows]).max() <= TOL["position_m"], col
    assert np.abs(sym["tension"][rows] - lag["tension"][rows]).max() <= (
        TOL["tension_relative"] * peak
    )
    assert sym.meta["invariants"]["transverse_force_relative"] <= TOL["transverse_relative"]


def test_stop_state_and_output_grid(short, runs):
    sym, _ = runs
    start = deployment_state(short)
    dt = short.simulation.output_step
    t = sym.t
    assert sym.meta["events"]["stop"]["reached_stop_altitude"]
    assert abs(sym["y_b"][-1] - short.simulation.stop_altitude) <= TOL["stop_altitude_m"]
    assert np.all(sym["y_b"][:-1] > short.simulation.stop_altitude)
    np.testing.assert_array_equal(t[:-1], start.time + np.arange(len(t) - 1) * dt)
    assert 0.0 < t[-1] - t[-2] <= dt
    np.testing.assert_array_equal(sym["x_p"][0], start.q[0])  # the exact deployment state


def test_design_point_event_is_exact():
    scenario = load_scenario(PAPER, PAST_DESIGN)
    sym = get_backend("symbolic").run(scenario, rtol=1e-11, atol=1e-11)
    lag = get_backend("lagrange").run(scenario, **TIGHT)
    ev, ref = sym.meta["events"]["design_altitude"], lag.meta["events"]["design_altitude"]
    assert ev["t"] == pytest.approx(ref["t"], abs=TOL["event_time_s"])
    assert ev["v_b"] == pytest.approx(ref["v_b"], abs=TOL["event_speed"])
    i = int(np.argmax(sym["y_b"] <= 1000.0))  # first sample at or below 1000 m
    assert sym.t[i - 1] < ev["t"] <= sym.t[i]


def test_declared_interface():
    backend = get_backend("symbolic")
    assert REGISTRY["symbolic"] is S.SymbolicBackend
    for flag in (
        Capability.ATTITUDE,
        Capability.RISER_TENSION,
        Capability.APPARENT_MASS_EXACT,
        Capability.TRANSVERSE_FORCE,
    ):
        assert flag in backend.capabilities
    assert backend.capabilities.apparent_mass == "exact"
    assert backend.engine_version().startswith("sympy ")
    defaults = S.SymbolicSettings()
    assert (defaults.rtol, defaults.atol) == (1e-10, 1e-10)


def test_bad_settings_are_scenario_errors(short):
    with pytest.raises(ScenarioError):
        get_backend("symbolic").run(short, rtol=0.0)
    with pytest.raises(ScenarioError):
        get_backend("symbolic").run(short, tolerance=1e-9)


def test_nan_loads_are_a_backend_error(short, monkeypatch):
    def nan_loads(t, y, vx, vy, phi, p):
        return (float("nan"),) * 3

    monkeypatch.setattr(S, "projectile_loads", nan_loads)
    with pytest.raises(BackendError) as info:
        get_backend("symbolic").run(short)
    assert "\n" not in str(info.value) and "symbolic" in str(info.value)
