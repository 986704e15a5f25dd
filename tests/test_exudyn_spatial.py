"""``exudyn`` in three dimensions (MODEL.md §11.6, issue 28): Euler-parameter rigid bodies,
the riser as a distance constraint or the shared law, loads and apparent mass through the
shared spatial physics.

The raw channels of the spatial contract, the Euler parameters' and the riser's drift, the
apparent mass's effect against newton (with it and without it), and a mutation that must
break the agreement: the rotational apparent mass dropped from the mass matrix.  The generic
checks (embedding, covariance, Galilean, channels) and the agreement with newton on the two
crosswind files run in tests/test_spatial_checks.py and tests/test_spatial_agreement.py.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from crosscheck.backends import BackendError, get_backend
from crosscheck.backends.exudyn import spatial as S
from crosscheck.physics import params as P
from crosscheck.physics.frames import body_axis, rotation_matrix
from crosscheck.physics.spatial_deployment import spatial_prepare
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.testing import spatial_twin

from .conftest import MODELS, VERIFICATION

CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
SHORT = ["simulation.stop_altitude=1300"]  # ≈ 2.5 s of descent, through the transient
NO_APPARENT_MASS = [
    "parachute.apparent_mass.k11=0",
    "parachute.apparent_mass.k22=0",
    "parachute.apparent_mass.k66=0",
]
RAW = (
    "t", "r_p", "v_p", "q_p", "omega_p", "r_b", "v_b", "q_b", "omega_b",
    "tension", "riser_length", "riser_rate", "work", "quaternion_drift",
)  # fmt: skip


def _position(a, b) -> float:
    """max |Δr_b| (m) between two runs on their common output grid (the stop rows apart)."""
    a, b = a.on_grid(), b.on_grid()
    n = min(len(a), len(b)) - 1
    assert np.allclose(a.t[:n], b.t[:n], rtol=0, atol=1e-9)
    d = np.stack([a[c][:n] - b[c][:n] for c in ("x_b", "y_b", "z_b")])
    return float(np.max(np.linalg.norm(d, axis=0)))


@functools.cache
def _run(backend: str, overrides: tuple = ()):
    return get_backend(backend).run(load_scenario(CROSSWIND, [*SHORT, *overrides]))


@pytest.fixture(scope="module")
def raw():
    """The raw solution of exudyn's spatial ``_solve`` on the short crosswind case."""
    scenario = load_scenario(CROSSWIND, SHORT)
    backend = get_backend("exudyn")
    settings = backend.settings_for(scenario)
    start, p = spatial_prepare(scenario)
    backend.prepare(scenario, start, p, settings)
    return scenario, start, p, backend._solve(scenario, start, p, settings)


def test_the_raw_channels_are_the_spatial_contract(raw):
    scenario, start, p, sol = raw
    ch = sol.channels
    assert all(k in ch for k in RAW), sorted(set(RAW) - set(ch))
    n = len(ch["t"])
    dt = scenario.simulation.output_step
    assert np.allclose(ch["t"][:-1], start.time + dt * np.arange(n - 1), rtol=0, atol=1e-9)
    for k in ("r_p", "v_p", "omega_p", "r_b", "v_b", "omega_b"):
        assert ch[k].shape == (n, 3), k
    for k in ("q_p", "q_b"):
        assert ch[k].shape == (n, 4)
        assert np.allclose(np.linalg.norm(ch[k], axis=1), 1.0, rtol=0, atol=1e-15)
    # the first row is the deployment state, in the scenario's axes (x, z not shifted)
    for k in ("r_p", "v_p", "q_p", "omega_p", "r_b", "v_b", "q_b", "omega_b"):
        assert np.allclose(ch[k][0], getattr(start, k), rtol=0, atol=1e-9), k
    # body → world (w, x, y, z): B's axis starts along the deployment direction
    assert np.allclose(rotation_matrix(ch["q_b"][0])[:, 0], start.axis, atol=1e-12)
    # B's spin about its axis: the scenario's, and constant (no load has a moment about it)
    # to the method's error: generalized-α on Euler parameters does not keep it exactly
    # (measured 1.3e-6 of itself at 2.5 ms steps, 2.2e-7 at 1.25 ms: second order)
    spin = np.array([ch["omega_b"][i] @ body_axis(ch["q_b"][i]) for i in range(n)])
    assert spin[0] == pytest.approx(p[P.SPIN_RATE], rel=1e-14)
    assert np.max(np.abs(spin - p[P.SPIN_RATE])) <= 5e-6 * p[P.SPIN_RATE]
    # the rigid riser: its length, a tension that pulls (the constraint's multiplier)
    assert np.max(np.abs(ch["riser_length"] - p[P.LC])) < 1e-8
    assert np.max(np.abs(ch["riser_rate"])) < 1e-6
    assert np.all(ch["tension"] > 0.0)
    assert sol.reached_stop and sol.rows_at is not None


def test_the_euler_parameters_and_the_riser_do_not_drift(raw):
    """The Euler parameters' norm is the body's algebraic constraint: it holds to Newton's
    tolerance (measured 1.7e-13); the distance constraint likewise (measured 1.4e-10 m)."""
    *_, sol = raw
    assert sol.stats["quaternion_drift_max"] <= 1e-10
    assert np.max(sol.channels["quaternion_drift"]) <= 1e-10
    assert sol.stats["max_step_drift"] <= 1e-8
    tr = _run("exudyn")
    assert tr.meta["invariants"]["riser_drift_max_m"] <= 1e-8
    assert tr.meta["invariants"]["energy_residual_relative"] <= 1e-5


def test_the_apparent_mass_acts_and_agrees_with_newton():
    """With and without the apparent mass, exudyn follows newton to 1e-4 m (measured 3.2e-5
    m both); the apparent mass moves the run by far more than that."""
    with_am = _position(_run("exudyn"), _run("newton"))
    without = _position(
        _run("exudyn", tuple(NO_APPARENT_MASS)), _run("newton", tuple(NO_APPARENT_MASS))
    )
    effect = _position(_run("newton"), _run("newton", tuple(NO_APPARENT_MASS)))
    assert with_am <= 1e-4 and without <= 1e-4, (with_am, without)
    assert effect >= 100.0 * max(with_am, without), effect


def _tumbling():
    """The tumbling verification case in space: no aerodynamic loads, the apparent mass on at
    constant density with a66 ≈ J_p (k66 = 100), P tumbling at 5 rad/s out of the plane."""
    planar = load_scenario(VERIFICATION / "tumbling_apparent_mass.toml")
    return spatial_twin(planar).replace(
        **{
            "deployment.omega_p": [0.0, 3.0, 4.0],
            "deployment.omega_b": [0.5, -1.0, 0.0],
            "parachute.apparent_mass.k66": 100.0,
            "simulation.max_time": 2.0,
        }
    )


def _axis_error(a, b) -> float:
    """max |Δe_p| between two runs on their common grid."""
    a, b = a.on_grid(), b.on_grid()
    n = min(len(a), len(b)) - 1
    return max(float(np.max(np.abs(a[f"e{c}_p"][:n] - b[f"e{c}_p"][:n]))) for c in "xyz")


def test_dropping_the_rotational_apparent_mass_breaks_the_agreement(monkeypatch):
    """A mutation the checks must see: Gᵀ I_a G left out of the mass matrix (the Kirchhoff
    terms kept).  On the tumbling case exudyn follows newton's axis to 8.4e-3 (the method's
    phase error at 5 rad/s, second order) with the energy balanced to 7.8e-9; the mutant is
    0.17 off and 6.1e-7 out of balance (measured)."""
    scenario = _tumbling()
    newton = get_backend("newton").run(scenario)
    good = get_backend("exudyn").run(scenario)
    real = S.spatial_apparent_mass

    def without_rotation(t, q, p):
        m = real(t, q, p)
        m[3:7, 3:7] = 0.0
        return m

    monkeypatch.setattr(S, "spatial_apparent_mass", without_rotation)
    mutant = get_backend("exudyn").run(scenario, max_energy_residual=1.0)
    assert _axis_error(good, newton) <= 2e-2
    assert _axis_error(mutant, newton) >= 10.0 * _axis_error(good, newton)
    residual = "energy_residual_relative"
    assert good.meta["invariants"][residual] <= 5e-8
    assert mutant.meta["invariants"][residual] >= 10.0 * good.meta["invariants"][residual]


def test_a_planar_only_riser_and_a_bad_limit_are_one_line():
    scenario = load_scenario(CROSSWIND, SHORT)
    with pytest.raises(BackendError) as info:
        get_backend("exudyn").run(scenario, riser="revolute")
    assert "\n" not in str(info.value) and 'riser = "revolute"' in str(info.value)
    with pytest.raises(ScenarioError, match="solver.exudyn.max_quaternion_drift"):
        get_backend("exudyn").settings_for(scenario, max_quaternion_drift=0.0)
