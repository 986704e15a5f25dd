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
from crosscheck.physics.frames import body_axis, quaternion_rate, rotation_matrix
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
    m both); the apparent mass moves the run by 0.034 m."""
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
    # the limit is enforced: a drift beyond it (1e-16, below round-off) is one line
    with pytest.raises(BackendError, match="max_quaternion_drift 1e-16") as info:
        get_backend("exudyn").run(scenario, max_quaternion_drift=1e-16)
    assert "\n" not in str(info.value)


def test_exudyn_euler_parameters_are_the_frames_quaternions_and_g_maps_rates():
    """Exudyn's Euler parameters are physics.frames' unit quaternions (body → world), and
    ω = G ψ̇ inverts frames.quaternion_rate: the mapping the kernels rest on."""
    from exudyn.rigidBodyUtilities import EulerParameters2G, EulerParameters2RotationMatrix

    from crosscheck.backends.exudyn.spatial_kernels import ep_g
    from crosscheck.physics.frames import quaternion_rate

    rng = np.random.default_rng(28)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        omega = rng.normal(size=3)
        assert np.allclose(EulerParameters2RotationMatrix(q), rotation_matrix(q), atol=1e-15)
        assert np.allclose(EulerParameters2G(q), ep_g(q), atol=1e-15)
        assert np.allclose(ep_g(q) @ quaternion_rate(q, omega), omega, atol=1e-14)


def test_the_generic_object_holds_the_apparent_mass_energy_and_the_loads_power():
    """On the node coordinates, ½ q̇ᵀ M q̇ of the apparent-mass matrix is T_a of the physics
    (at u = v_p, still air), and q̇·F is the power of the loads and Kirchhoff terms on both
    bodies (forces on the CMs, moments on the angular velocities)."""
    from crosscheck.backends.exudyn import spatial_kernels as K
    from crosscheck.physics.apparent_mass import current_apparent_mass
    from crosscheck.physics.spatial_apparent_mass import (
        apparent_kinetic_energy,
        kirchhoff_terms3,
    )
    from crosscheck.physics.spatial_loads import parachute_loads3, projectile_loads3

    scenario = load_scenario(MODELS / "zhu_liu_2009.toml", SHORT).replace(
        **{
            "simulation.model": "spatial",
            "projectile.axial_inertia": 0.0324,
            "parachute.axial_inertia": 0.002,
        }
    )
    start, p = spatial_prepare(scenario)
    rng = np.random.default_rng(7)
    q, v = S.node_state(start, np.zeros(3))
    for body in (0, 7):  # tilt both bodies and give them rates
        turn = rng.normal(size=4) * 0.3
        q[body + 3 : body + 7] = (q[body + 3 : body + 7] + turn) / np.linalg.norm(
            q[body + 3 : body + 7] + turn
        )
    omega_p, omega_b = rng.normal(size=3), rng.normal(size=3)
    v = np.concatenate(
        (start.v_p, quaternion_rate(q[3:7], omega_p), start.v_b, quaternion_rate(q[10:14], omega_b))
    )
    t = start.time + 0.3
    m = K.spatial_apparent_mass(t, q, p)
    a11, a22, a66, *_ = current_apparent_mass(t, q[1], p)
    e_p, e_b = body_axis(q[3:7]), body_axis(q[10:14])
    expected = apparent_kinetic_energy(v[0:3], e_p, omega_p, a11, a22, a66)
    assert 0.5 * v @ m @ v == pytest.approx(expected, rel=1e-12)
    f = K.spatial_forces(t, q, v, p)
    f_p, m_p = parachute_loads3(t, q[0:3], v[0:3], e_p, p)
    _, _, k_f, k_m = kirchhoff_terms3(t, q[0:3], v[0:3], e_p, omega_p, p)
    f_b, m_b = projectile_loads3(t, q[7:10], v[7:10], e_b, p)
    power = (f_p + k_f) @ v[0:3] + (m_p + k_m) @ omega_p + f_b @ v[7:10] + m_b @ omega_b
    assert f @ v == pytest.approx(power, rel=1e-12)


def test_the_elastic_riser_is_the_shared_law_on_a_spring_damper_in_space():
    """The crosswind opening case (elastic riser, inflation) to 1300 m: the tension is the
    tension-only law at the sampled (d, ḋ), and the run follows newton (measured 2.0e-5 m and
    1.3e-5 of the peak; the full descent is the agreement test's)."""
    from crosscheck.physics.riser import elastic_tension

    scenario = load_scenario(MODELS / "zhu_liu_2009_crosswind_opening.toml", SHORT)
    backend = get_backend("exudyn")
    settings = backend.settings_for(scenario)
    start, p = spatial_prepare(scenario)
    backend.prepare(scenario, start, p, settings)
    ch = backend._solve(scenario, start, p, settings).channels
    pairs = zip(ch["riser_length"], ch["riser_rate"], strict=True)
    law = [elastic_tension(d, rate, p) for d, rate in pairs]
    # (to the digits the positions keep: x and z are stepped from B's deployment point)
    assert np.allclose(ch["tension"], law, rtol=1e-9, atol=1e-9)
    assert np.max(ch["riser_length"]) > p[P.LC] + 1e-3  # it does stretch
    ex, nw = backend.run(scenario), get_backend("newton").run(scenario)
    assert _position(ex, nw) <= 1e-4
    a, b = ex.on_grid(), nw.on_grid()
    n = min(len(a), len(b)) - 1
    dT = np.max(np.abs(a["tension"][:n] - b["tension"][:n])) / np.max(b["tension"])
    assert dT <= 1e-4, dT


def test_bodies_closing_on_each_other_in_space_is_one_line_at_newtons_time():
    """The snatch case in space, run past the slack onset until the bodies meet (MODEL.md
    §10.2: at τ = π/ω + lc/Δv = 212 ms): the three-component closest approach of the driver
    finds it, in one line, where newton does."""
    scenario = spatial_twin(load_scenario(VERIFICATION / "snatch.toml")).replace(
        **{"simulation.max_time": 1.0}
    )
    times = []
    for name in ("exudyn", "newton"):
        with pytest.raises(BackendError, match="close on each other") as info:
            get_backend(name).run(scenario)
        assert "\n" not in str(info.value)
        times.append(float(str(info.value).split("t = ")[1].split(" s")[0]))
    assert times[0] == pytest.approx(times[1], abs=1e-3), times
