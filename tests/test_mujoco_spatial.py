"""The ``mujoco`` backend in three dimensions (MODEL.md §11, issue 28): the free joints'
conventions, the raw contract, the apparent mass's treatment and the one-line failures.

The shared tests (test_spatial_checks, test_spatial_agreement) hold it to its rows of
crosscheck.tolerances; these check what is particular to MuJoCo's spatial model
(:mod:`crosscheck.backends.mujoco.spatial_model`).  Short descents only (to 1300 m).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from crosscheck.backends import BackendError, get_backend
from crosscheck.errors import ScenarioError
from crosscheck.physics import params as P
from crosscheck.physics.apparent_mass import apparent_mass
from crosscheck.physics.atmosphere import constant_density
from crosscheck.physics.frames import cross, rotation_matrix
from crosscheck.physics.spatial_apparent_mass import translational_tensor
from crosscheck.physics.spatial_deployment import spatial_prepare
from crosscheck.scenario import load_scenario
from crosscheck.testing import spatial_twin
from crosscheck.tolerances import SPATIAL_AGREEMENT

from .conftest import MODELS, VERIFICATION

mujoco = pytest.importorskip("mujoco")
from crosscheck.backends.mujoco import backend as mujoco_backend  # noqa: E402
from crosscheck.backends.mujoco.spatial_model import (  # noqa: E402
    SpatialMujocoModel,
    spatial_stage_forces,
)

CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
SHORT = ["simulation.stop_altitude=1300"]
TOL = SPATIAL_AGREEMENT["zhu_liu_2009_crosswind"]["mujoco"]


def tumbling():
    """The tumbling canopy of models/verification in three dimensions: no air loads, the
    apparent mass on at constant density, transverse rates on both bodies and a spin."""
    planar = load_scenario(VERIFICATION / "tumbling_apparent_mass.toml")
    return spatial_twin(planar, 0.5).replace(
        **{
            "deployment.omega_p": [2.0, -1.0, 3.0],
            "deployment.omega_b": [0.5, 1.0, -0.7],
            "deployment.vz": 10.0,
            "projectile.spin_rate": 15.0,
        }
    )


def _model(scenario, cls=SpatialMujocoModel, **settings):
    backend = get_backend("mujoco")
    s = backend.settings_for(scenario, **settings)
    start, p = spatial_prepare(scenario)
    return cls(mujoco, start, p.copy(), s, s.timestep), start, p


def _settled(model):
    model.install()
    try:
        model.settle()
    finally:
        model.uninstall()


@functools.cache
def _newton_short():
    return get_backend("newton").run(load_scenario(CROSSWIND, SHORT)).on_grid()


def _differences(tr, ref) -> dict[str, float]:
    from .test_spatial_agreement import spatial_differences

    return spatial_differences(tr.on_grid(), ref)


# ----------------------------------------------------------------------------- conventions
def test_the_free_joints_hold_the_frames_convention_and_the_tendon_is_the_riser():
    """qpos's quaternion is frames.py's (w, x, y, z), body → world; qvel's angular velocity
    is in body axes (ω = R·qvel[3:6] is MuJoCo's own world-axis body velocity); the sites are
    C and A and the tendon's length is |A − C|."""
    model, start, p = _model(tumbling())
    m, d = model.m, model.d
    mujoco.mj_forward(m, d)
    res = np.zeros(6)
    for name, q, r, omega in (
        ("parachute", start.q_p, start.r_p, start.omega_p),
        ("projectile", start.q_b, start.r_b, start.omega_b),
    ):
        i = m.body(name).id
        assert np.max(np.abs(d.xmat[i].reshape(3, 3) - rotation_matrix(q))) < 1e-15
        assert np.max(np.abs(d.xpos[i] - r)) == 0.0
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, i, res, 0)
        assert np.max(np.abs(res[:3] - omega)) < 1e-12 * np.max(np.abs(omega))
    e_p, e_b = rotation_matrix(start.q_p)[:, 0], rotation_matrix(start.q_b)[:, 0]
    assert np.allclose(d.site("confluence").xpos, start.r_p + p[P.LP] * e_p, atol=1e-12)
    assert np.allclose(d.site("attachment").xpos, start.r_b - p[P.LB] * e_b, atol=1e-12)
    assert d.ten_length[0] == pytest.approx(start.d, abs=1e-12)
    assert abs(d.ten_velocity[0] - start.d_dot) < 1e-12
    assert list(m.opt.gravity) == [0.0, -p[P.G], 0.0]  # the model's world: y up


def test_the_rotational_armature_is_the_apparent_inertia_and_adds_no_bias_force():
    """P's rotational dofs carry (0, a66, a66) in body axes, its translational ones the
    isotropic max(a11, a22); MuJoCo's bias force is the bodies' own −ω × (I ω) without the
    armature, so the rotating I_a's term must come (and comes) through the passive force."""
    model, start, p = _model(tumbling())
    _settled(model)
    m, d = model.m, model.d
    a11, a22, a66 = apparent_mass(constant_density(p), p)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    mass = p[P.MP] + max(a11, a22)
    assert np.allclose(full[0:3, 0:3], mass * np.eye(3), rtol=1e-14, atol=0)
    inertia = np.diag([p[P.IAX_P], p[P.JP] + a66, p[P.JP] + a66])
    assert np.allclose(full[3:6, 3:6], inertia, rtol=1e-14, atol=1e-18)
    assert np.allclose(full[9:12, 9:12], np.diag([p[P.IAX_B], p[P.JB], p[P.JB]]), rtol=1e-14)
    mujoco.mj_forward(m, d)  # no callback: the bias alone
    omega = d.qvel[3:6]
    own = np.diag([p[P.IAX_P], p[P.JP], p[P.JP]]) @ omega
    assert np.allclose(d.qfrc_bias[3:6], cross(omega, own), rtol=1e-12, atol=1e-15)


def test_mujoco_constraint_leaves_out_the_velocity_product_term():
    """What the soft riser's error in three dimensions comes from (:mod:`.spatial_model`):
    at deployment (length and rate exact, so the reference acceleration is 0) MuJoCo makes
    the tendon's J·q̈ vanish, whereas the riser's true length acceleration J·q̈ + J̇·q̇ is what
    must (newton's accelerations give J·q̈ = −J̇·q̇, the joints' centripetal terms, −4.4 m/s² on
    the tumbling case)."""
    scenario = tumbling()
    model, start, _ = _model(scenario)
    _settled(model)
    m, d = model.m, model.d
    row = np.zeros(m.nv)
    adr, nnz = int(m.ten_J_rowadr[0]), int(m.ten_J_rownnz[0])
    row[m.ten_J_colind[adr : adr + nnz]] = d.ten_J[adr : adr + nnz]
    (a_p, alpha_p, a_b, alpha_b), _, _ = _newton_accelerations(scenario)
    exact = np.concatenate(
        (
            a_p,
            rotation_matrix(start.q_p).T @ alpha_p,
            a_b,
            rotation_matrix(start.q_b).T @ alpha_b,
        )
    )
    assert abs(row @ d.qacc) < 1e-3, row @ d.qacc  # (1 − d) of the free one: 2.9e-5 m/s²
    assert abs(row @ exact) > 1.0, row @ exact


def test_the_spatial_loads_are_evaluated_at_every_rk4_stage():
    """mjcb_passive is called by mj_forward and by each of RK4's three later stages, at t,
    t + h/2, t + h/2, t + h (then the settle at the step's end), each writing its dh/dt."""
    model, start, _ = _model(load_scenario(CROSSWIND, SHORT))
    times, stages = [], []

    def passive(m, d):
        times.append(d.time)
        model.passive(m, d)
        stages.append(model.stage)

    model.install()
    try:
        mujoco.set_mjcb_passive(passive)
        model.settle()
        times.clear(), stages.clear()
        model.power[:] = 0.0
        model.advance(1e-3, start.time + 1e-3)
    finally:
        model.uninstall()
    h = 1e-3
    assert np.allclose(times, start.time + np.array([h / 2, h / 2, h, h]), atol=1e-12)
    assert stages == [2, 3, 4, 1]
    assert np.all(model.power != 0.0)  # every stage's dh/dt (the drag's power)
    assert mujoco.get_mjcb_passive() is None


class NoRotationalArmature(SpatialMujocoModel):
    """A mutant: the apparent rotational inertia left out of the mass matrix."""

    ROTATION_DOFS = ()


class NoTranslationalArmature(SpatialMujocoModel):
    """A mutant: the isotropic part of M_a left out of the mass matrix."""

    TRANSLATION_DOFS = ()


def _blind(stage, t, qpos, qvel, qacc, *rest):
    spatial_stage_forces(stage, t, qpos, qvel, np.zeros_like(qacc), *rest)


class NoRemainder(SpatialMujocoModel):
    """A mutant: the remainder M_a − a I (and I_a's beyond the armature) dropped, as an
    acceleration estimate of zero does."""

    kernel = staticmethod(_blind)


def _newton_accelerations(scenario):
    """(a_p, α_p, a_b, α_b), the tension and newton's own pieces at deployment."""
    from crosscheck.backends import newton_spatial, newton_spatial_kernel

    start, p = spatial_prepare(scenario)
    settings = get_backend("newton").settings_for(scenario)
    y0, pp = newton_spatial.spatial_setup(start, p, settings)
    tension, acc, _ = newton_spatial_kernel.solve_tension(start.time, y0, pp)
    return [np.array(a) for a in acc], tension, (y0, pp)


@pytest.mark.parametrize("mutant", [None, NoRotationalArmature])
def test_the_apparent_rotational_inertia_is_exact(mutant):
    """At deployment every axis lies along the riser, so the riser has no moment on either
    body and P's angular acceleration is its rotational equation's alone: with the armature
    and the passive Kirchhoff moment it is newton's to round-off (a tumbling canopy whose
    gyroscopic terms are large); without the armature it is off by a66/(J + a66)."""
    scenario = tumbling()
    model, start, _ = _model(scenario, mutant or SpatialMujocoModel)
    _settled(model)
    (_, alpha_p, _, alpha_b), _, _ = _newton_accelerations(scenario)
    qacc = model.d.qacc
    got_p = rotation_matrix(start.q_p) @ qacc[3:6]
    got_b = rotation_matrix(start.q_b) @ qacc[9:12]
    error = np.max(np.abs(got_p - alpha_p)) / np.max(np.abs(alpha_p))
    assert np.max(np.abs(got_b - alpha_b)) <= 1e-12 * np.max(np.abs(alpha_b))
    if mutant is None:
        assert error < 1e-10, error  # measured 1.6e-12 (the constraint solver's tolerance 1e-12)
    else:
        assert error > 1e-3, error


def test_the_translational_remainder_is_the_fixed_point_at_a_restart():
    """P's translational equation with MuJoCo's own tension: (mp I + M_a) a_p = F + T ê − mp g
    ŷ.  MuJoCo holds mp + max(a11, a22); the rest comes with the estimated acceleration, which
    the restart's repeated first evaluation drives to its fixed point (contraction
    |a11 − a22|/(mp + a) = 0.036 per evaluation, four of them)."""
    from crosscheck.backends import newton_spatial_kernel as K

    scenario = tumbling()
    model, start, _ = _model(scenario)
    _settled(model)
    _, _, (y0, pp) = _newton_accelerations(scenario)
    e_p, e_b = rotation_matrix(start.q_p)[:, 0], rotation_matrix(start.q_b)[:, 0]
    _, _, e_c = K.riser_state(y0, pp)
    base, unit, _, _ = K._responses(start.time, y0, pp, e_p, e_b, e_c)
    exact = np.array(base[0]) + model.tension() * np.array(unit[0])
    error = np.max(np.abs(model.d.qacc[0:3] - exact)) / np.max(np.abs(exact))
    assert error < 1e-5, error  # measured 1.6e-6 ≈ 0.036⁴


def test_the_tumbling_canopy_keeps_its_momentum_with_the_estimated_remainder(monkeypatch):
    """No horizontal force acts (constant density, no air loads): the system's horizontal
    momentum mp v_p + M_a v_p + mb v_b is constant.  What moves it is the remainder's
    estimate (O(h²) per stage): measured 4.8e-8 and 2.1e-8 of |p| (x, z) over 8.5 s of
    tumbling; without the remainder (the mutant) it is not kept."""
    scenario = tumbling()
    _, p = spatial_prepare(scenario)
    a11, a22, _ = apparent_mass(constant_density(p), p)

    def drift(tr):
        n = len(tr)
        e = np.column_stack([tr[f"e{a}_p"] for a in "xyz"])
        v_p = np.column_stack([tr[f"v{a}_p"] for a in "xyz"])
        v_b = np.column_stack([tr[f"v{a}_b"] for a in "xyz"])
        m = p[P.MP] * v_p + p[P.MB] * v_b
        m += np.array([translational_tensor(e[i], a11, a22) @ v_p[i] for i in range(n)])
        scale = np.linalg.norm(m[0])
        return max(float(np.max(np.abs(m[:, k] - m[0, k]))) for k in (0, 2)) / scale

    backend = get_backend("mujoco")
    tr = backend.run(scenario)
    assert drift(tr) < 2e-7, drift(tr)
    assert tr.meta["invariants"]["energy_residual_relative"] < 1e-7  # (2.6e-8)
    assert np.max(np.abs(tr["alpha_p"])) > 0.05  # it does tumble
    monkeypatch.setattr(mujoco_backend, "SpatialMujocoModel", NoRemainder)
    mutant = backend.run(scenario, max_energy_residual=1.0)
    assert drift(mutant) > 1e-5, drift(mutant)


@pytest.mark.parametrize("mutant", [NoTranslationalArmature, NoRemainder])
def test_dropping_part_of_the_apparent_mass_breaks_the_agreement_with_newton(mutant, monkeypatch):
    """The crosswind case against newton (1300 m): within the declared tier as built
    (2.2e-6 m); not so without the isotropic armature (3.3e-2 m) or the remainder
    (1.2e-3 m), so the agreement test can fail on the apparent mass."""
    scenario = load_scenario(CROSSWIND, SHORT)
    backend = get_backend("mujoco")
    good = _differences(backend.run(scenario), _newton_short())
    assert good["position_m"] <= TOL["position_m"], good
    monkeypatch.setattr(mujoco_backend, "SpatialMujocoModel", mutant)
    bad = _differences(backend.run(scenario, max_energy_residual=1.0), _newton_short())
    assert bad["position_m"] > 10.0 * TOL["position_m"], bad


# ----------------------------------------------------------------------------- the raw contract
def test_a_spatial_solve_returns_the_raw_channels_of_the_contract():
    """``_solve`` of a spatial scenario: t, r/v/q/ω of both bodies (world axes, unit
    quaternions), tension, riser length and rate, work and the quaternion drift; samples on
    the output grid, the last on the stop altitude exactly."""
    scenario = load_scenario(CROSSWIND, SHORT)
    backend = get_backend("mujoco")
    settings = backend.settings_for(scenario)
    start, p = spatial_prepare(scenario)
    backend.prepare(scenario, start, p, settings)
    raw = backend._solve(scenario, start, p, settings)
    ch = raw.channels
    n = len(ch["t"])
    for key in ("r_p", "v_p", "omega_p", "r_b", "v_b", "omega_b"):
        assert ch[key].shape == (n, 3), key
    for key in ("q_p", "q_b"):
        assert ch[key].shape == (n, 4)
        assert np.allclose(np.linalg.norm(ch[key], axis=1), 1.0, rtol=0, atol=1e-15)
    for key in ("tension", "riser_length", "riser_rate", "work", "quaternion_drift"):
        assert ch[key].shape == (n,), key
    assert np.max(ch["quaternion_drift"]) < 1e-14  # MuJoCo keeps the quaternions unit
    dt = scenario.simulation.output_step
    assert np.allclose(np.diff(ch["t"][:-1]), dt, rtol=0, atol=1e-9)
    assert ch["r_b"][-1, 1] == pytest.approx(1300.0, abs=1e-9)
    assert raw.reached_stop and raw.stats["quaternion_drift_max"] < 1e-14
    # the spin: B's ω·e_b is the deployment's spin_rate (no roll moment), P's stays 0
    e_b = np.array([rotation_matrix(q)[:, 0] for q in ch["q_b"]])
    spin = np.sum(ch["omega_b"] * e_b, axis=1)
    assert np.max(np.abs(spin - scenario.projectile.spin_rate)) < 1e-10
    assert np.all(ch["tension"] > 0.0)
    assert np.max(np.abs(ch["riser_length"] - p[P.LC])) < 1e-4


def test_the_table_has_the_quaternion_drift_and_the_riser_drift():
    tr = get_backend("mujoco").run(load_scenario(CROSSWIND, SHORT))
    assert "quaternion_drift" in tr.columns and "riser_drift" in tr.columns
    assert np.max(tr["quaternion_drift"]) < 1e-14
    assert 1e-7 < np.max(np.abs(tr["riser_drift"])) < 2e-5  # the soft constraint (5.5e-6 m)
    assert tr.meta["model"] == "spatial"


def test_the_design_altitude_and_the_stop_are_newton_s():
    """The stepping layer's events on the free joints' state: the design altitude's crossing
    (the step's Hermite interpolant) and the stop (the last step's length solved for),
    against newton's located events (measured 2.1e-8 s, 2.6e-7 m/s, 2.1e-8 s)."""
    scenario = load_scenario(CROSSWIND, ["simulation.stop_altitude=990"])
    a, b = get_backend("mujoco").run(scenario), get_backend("newton").run(scenario)
    design, ref = a.meta["events"]["design_altitude"], b.meta["events"]["design_altitude"]
    assert abs(design["t"] - ref["t"]) < 1e-6 and abs(design["v_b"] - ref["v_b"]) < 1e-5
    stop, ref = a.meta["events"]["stop"], b.meta["events"]["stop"]
    assert abs(stop["t"] - ref["t"]) < 1e-6 and stop["y_b"] == pytest.approx(990.0, abs=1e-9)


def test_the_elastic_riser_switches_where_the_planar_run_does():
    """The snatch case run as spatial: the same taut/slack switches as the planar model's,
    located by the one stepping layer on the free joints' state."""
    planar = load_scenario(VERIFICATION / "snatch.toml")
    backend = get_backend("mujoco")
    flat, spatial = backend.run(planar), backend.run(spatial_twin(planar))
    a, b = flat.meta["events"]["riser_switches"], spatial.meta["events"]["riser_switches"]
    assert len(a) == len(b) >= 1
    for x, y in zip(a, b, strict=True):
        assert x["state"] == y["state"] and abs(x["t"] - y["t"]) < 1e-9, (x, y)


def test_an_elastic_snatch_out_of_the_plane_is_newton_s():
    """The elastic riser has no soft constraint (the shared law on the tendon's length and
    rate): the snatch out of the plane with both bodies tumbling has newton's slack switch,
    position and tension (measured 4.6e-11 s, 4.8e-12 m, 1.2e-8 of the peak)."""
    planar = load_scenario(VERIFICATION / "snatch.toml")
    scenario = spatial_twin(planar).replace(
        **{
            "deployment.vz": 20.0,
            "deployment.omega_p": [1.0, 0.5, -2.0],
            "deployment.omega_b": [0.3, -0.2, 0.4],
            "projectile.spin_rate": 10.0,
        }
    )
    a, b = get_backend("mujoco").run(scenario), get_backend("newton").run(scenario)
    ours, ref = a.meta["events"]["riser_switches"], b.meta["events"]["riser_switches"]
    assert [x["state"] for x in ours] == [x["state"] for x in ref] and ref
    assert max(abs(x["t"] - y["t"]) for x, y in zip(ours, ref, strict=True)) < 1e-9
    a, b = a.on_grid(), b.on_grid()
    n = min(len(a), len(b)) - 1
    d = np.stack([a[c][:n] - b[c][:n] for c in ("x_b", "y_b", "z_b")])
    assert np.max(np.linalg.norm(d, axis=0)) < 1e-9
    assert np.max(np.abs(a["tension"][:n] - b["tension"][:n])) < 1e-6 * np.max(b["tension"])
    assert np.max(np.abs(a["z_b"])) > 1.0  # out of the plane


# ----------------------------------------------------------------------------- one-line errors
def _one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_a_quaternion_drift_beyond_its_limit_is_one_line():
    with pytest.raises(BackendError) as exc:
        get_backend("mujoco").run(load_scenario(CROSSWIND, SHORT), max_quaternion_drift=1e-300)
    text = _one_line(exc)
    assert text.startswith("mujoco:") and "max_quaternion_drift" in text


def test_a_riser_drift_beyond_max_drift_is_one_line_in_three_dimensions():
    with pytest.raises(BackendError) as exc:
        get_backend("mujoco").run(load_scenario(CROSSWIND, SHORT), max_drift=1e-9)
    text = _one_line(exc)
    assert "max_drift" in text and "solver.mujoco" in text


@pytest.mark.parametrize("value", ["0", "-0.001", "nan"])
def test_a_bad_quaternion_limit_is_one_line(value):
    scenario = load_scenario(CROSSWIND, [*SHORT, f"solver.mujoco.max_quaternion_drift={value}"])
    with pytest.raises(ScenarioError) as exc:
        get_backend("mujoco").run(scenario)
    text = _one_line(exc)
    assert "max_quaternion_drift" in text and value in text.lower()
