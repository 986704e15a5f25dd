"""``exudyn-tree`` in three dimensions (MODEL.md §11.6, issue 28): the kinematic tree with each
ball joint as three revolute joints.

The chain's kinematics (which map the shared loads onto the joints) against Exudyn's own
sensors of the same tree; the raw channels of the spatial contract; agreement with newton on
a short crosswind descent; the one-line refusal near the joints' singularity, at deployment
and during a run; the crosswind case's margin from it.  The generic checks (embedding,
covariance, Galilean, channels) are tests/test_spatial_checks.py's, the agreement over the
whole descents tests/test_spatial_agreement.py's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.backends import get_backend
from crosscheck.errors import BackendError
from crosscheck.scenario import load_scenario

from .conftest import MODELS, VERIFICATION

CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
SHORT = ("simulation.stop_altitude=1300",)  # ≈ 2.5 s of descent, through the transient
TUMBLING = VERIFICATION / "tumbling_apparent_mass.toml"
SPATIAL = (
    "simulation.model=spatial",
    "parachute.axial_inertia=0.002",
    "projectile.axial_inertia=0.0324",
)


def _model(scenario):
    """The assembled spatial tree of ``scenario`` at its deployment state."""
    import exudyn as exu

    from crosscheck.backends.exudyn.tree_spatial import SpatialTreeModel
    from crosscheck.physics.spatial_deployment import spatial_prepare

    start, p = spatial_prepare(scenario)
    return exu, SpatialTreeModel(exu, start, p), start, p


@pytest.mark.parametrize("case", ["zhu_liu_2009_crosswind", "zhu_liu_2009_crosswind_opening"])
def test_the_chains_kinematics_are_exudyns_own(case):
    """At a state far from the deployment's alignment (every angle and rate of order one),
    the rotation, origin, angular velocity and origin velocity that the kernels compute for
    P's link, the riser's frame and B's link are those Exudyn's SensorKinematicTree reads
    from the tree it integrates (the joints' convention, the offsets, the line of fire's
    rotation), and B's CM velocity is their J_v·q̇."""
    from exudyn.itemInterface import SensorKinematicTree

    from crosscheck.backends.exudyn import tree_spatial_kernels as K

    scenario = load_scenario(MODELS / f"{case}.toml", ("flight.azimuth_deg=25",))
    exu, model, _, p = _model(scenario)
    rng = np.random.default_rng(7)
    n = model.n
    q = model.q0 + rng.uniform(-0.8, 0.8, n)
    v = rng.uniform(-2.0, 2.0, n)
    links = (K.P_LINK, K.RISER_LINK, n - 1)
    kinds = ("Position", "RotationMatrix", "AngularVelocity", "Velocity")
    sensors = {
        (link, kind): model.mbs.AddSensor(
            SensorKinematicTree(
                objectNumber=model.tree,
                linkNumber=link,
                localPosition=[0.0, 0.0, 0.0],
                outputVariableType=getattr(exu.OutputVariableType, kind),
                storeInternal=True,
            )
        )
        for link in links
        for kind in kinds
    }
    model.mbs.Assemble()
    current = exu.ConfigurationType.Current
    model.mbs.systemData.SetODE2Coordinates(q.tolist(), configuration=current)
    model.mbs.systemData.SetODE2Coordinates_t(v.tolist(), configuration=current)
    rot, origin, omega, vel, _, _, _ = K.kinematics(q, v, *model.chain)
    mine = {"Position": origin, "RotationMatrix": rot, "AngularVelocity": omega, "Velocity": vel}
    for (link, kind), sensor in sensors.items():
        theirs = np.asarray(model.mbs.GetSensorValues(sensor))
        np.testing.assert_allclose(mine[kind][link].ravel(), theirs, rtol=1e-13, atol=1e-10)
    state = K.bodies(q, v, p, *model.chain)
    np.testing.assert_allclose(state[16] @ v, state[7], rtol=0, atol=1e-10)  # J_vb q̇ = v_b
    assert np.max(np.abs(rot[n - 1] - np.eye(3))) > 0.5  # the state is far from the identity


@pytest.fixture(scope="module")
def short_runs():
    """exudyn-tree and newton on the crosswind case, stopped at 1300 m."""
    s = load_scenario(CROSSWIND, SHORT)
    return get_backend("exudyn-tree").run(s), get_backend("newton").run(s)


def test_a_spatial_run_gives_the_raw_channels_of_the_contract():
    """The raw channels of a spatial _solve: sampled on the output grid, world-axis vectors,
    unit quaternions body → world whose axes are the bodies', the riser's length and rate,
    the work, and the tree's own transverse force (which vanishes for a massless riser)."""
    from crosscheck.physics.frames import rotation_matrix
    from crosscheck.physics.spatial_deployment import spatial_prepare

    backend = get_backend("exudyn-tree")
    s = load_scenario(CROSSWIND, SHORT)
    start, p = spatial_prepare(s)
    settings = backend.settings_for(s)
    backend.prepare(s, start, p, settings)
    raw = backend._solve(s, start, p, settings)
    ch = raw.channels
    t = ch["t"]
    m = len(t)
    assert m > 100 and raw.reached_stop
    np.testing.assert_allclose(np.diff(t[:-1]), s.simulation.output_step, rtol=0, atol=1e-9)
    for key in ("r_p", "v_p", "r_b", "v_b", "omega_p", "omega_b"):
        assert ch[key].shape == (m, 3), key
    for key in ("q_p", "q_b"):
        assert ch[key].shape == (m, 4)
        np.testing.assert_allclose(np.linalg.norm(ch[key], axis=1), 1.0, rtol=0, atol=1e-14)
    for key in ("tension", "riser_length", "riser_rate", "work", "transverse_force"):
        assert ch[key].shape == (m,), key
    np.testing.assert_allclose(ch["r_b"][0], start.r_b, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ch["v_p"][0], start.v_p, rtol=0, atol=1e-9)
    # the riser's geometry from the quaternions: |A − C| = lc, the body axes as the state's
    e = {k: np.array([rotation_matrix(x)[:, 0] for x in ch[f"q_{k}"]]) for k in "pb"}
    chord = (ch["r_b"] - s.projectile.attachment_offset * e["b"]) - (
        ch["r_p"] + s.parachute.attachment_offset * e["p"]
    )
    np.testing.assert_allclose(np.linalg.norm(chord, axis=1), s.riser.length, atol=1e-12)
    np.testing.assert_allclose(ch["riser_length"], s.riser.length, rtol=0, atol=0)
    assert np.max(np.abs(ch["r_b"][:, 2])) > 0.1  # the crosswind takes it out of the plane
    assert np.max(ch["transverse_force"]) < 1e-9 * np.max(ch["tension"])


def test_a_short_crosswind_descent_agrees_with_newton(short_runs):
    """Through the deployment transient: B's position to 1e-8 m and P's to 1e-6 m, the
    tension to 1e-8 of its peak, the spin to 1e-8 (measured 3.7e-9 m, 1.8e-7 m, 3.1e-9,
    4.7e-10), the angles of attack within the declared 1e-4 rad (measured 1.1e-5: P's fast
    pitch mode, whose RK44 phase error the tier of tests/test_spatial_agreement.py states)."""
    tree, newton = (r.on_grid() for r in short_runs)
    n = min(len(tree), len(newton)) - 1
    assert n > 100
    for body in "pb":
        d = np.stack([tree[f"{c}_{body}"][:n] - newton[f"{c}_{body}"][:n] for c in "xyz"])
        assert np.max(np.linalg.norm(d, axis=0)) < (1e-6 if body == "p" else 1e-8), body
    peak = np.max(np.abs(newton["tension"]))
    assert np.max(np.abs(tree["tension"][:n] - newton["tension"][:n])) < 1e-8 * peak
    for name in ("alpha_p", "alpha_b"):
        assert np.max(np.abs(tree[name][:n] - newton[name][:n])) < 1e-4, name
    spin = [sum(r[f"omega_{a}_b"][:n] * r[f"e{a}_b"][:n] for a in "xyz") for r in (tree, newton)]
    assert np.max(np.abs(spin[0] - spin[1])) < 1e-8 * np.max(np.abs(spin[1]))


# ----------------------------------------------------------------------------- the singularity
@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (
            ("deployment.vx=5", "deployment.vy=0", "deployment.vz=40"),
            ("the parachute's axis", "b_p", "within 7.13°", "t = 0 s"),
        ),
        (("deployment.omega_b=[0, -30, 0]",), ("the projectile's axis", "b_b", "t = 1.53")),
    ],
    ids=["deployed-there", "swung-there"],
)
def test_the_run_refuses_to_approach_the_joints_singularity_in_one_line(extra, words):
    """An angle of a z-y-x triple coming within 10° of ±90° (the joints' singularity): one
    line naming the angle and the time, no traceback; at deployment (P's axis 82.9° out of
    the vertical plane of the line of fire) and during a run (B spun about the vertical until
    its axis stands square to the riser)."""
    s = load_scenario(TUMBLING, (*SPATIAL, *extra))
    with pytest.raises(BackendError) as info:
        get_backend("exudyn-tree").run(s)
    text = str(info.value)
    assert "\n" not in text and "singular" in text and "exudyn-tree:" in text, text
    for word in words:
        assert word in text, text


def test_an_angle_just_inside_the_margin_runs():
    """The refusal is where it is declared: P's axis deployed 75° out of the vertical plane of
    the line of fire (within 80°) runs."""
    tilt = math.radians(75.0)
    s = load_scenario(
        TUMBLING,
        (
            *SPATIAL,
            f"deployment.vx={40 * math.cos(tilt)}",
            "deployment.vy=0",
            f"deployment.vz={40 * math.sin(tilt)}",
            "simulation.max_time=0.05",
        ),
    )
    tr = get_backend("exudyn-tree").run(s)
    assert np.degrees(np.arcsin(abs(tr["ez_p"][0]))) == pytest.approx(75.0, abs=1e-9)


def test_the_crosswind_descents_stay_far_from_the_singularity(short_runs):
    """The crosswind case's middle angles: P's axis within 6° of the vertical plane of the
    line of fire, the riser within 1° of P's axis and B's within 1° of the riser (the
    refusal is at 80°; over the whole descent 5.6°, 0.16°, 0.51°), as the run's statistic
    and as the angles between the table's axes bound them."""
    tree = short_runs[0]
    tilt = tree.meta["stats"]["max_tilt_deg"]
    assert 0.1 < tilt["b_p"] < 6.0 and tilt["b_c"] < 1.0 and tilt["b_b"] < 1.0, tilt
    axes = {k: np.stack([tree[f"e{a}_{k}"] for a in "xyz"], axis=1) for k in "pcb"}

    def angle(a, b):
        return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))

    assert np.degrees(np.max(np.arcsin(np.abs(axes["p"][:, 2])))) == pytest.approx(
        tilt["b_p"], abs=1e-6
    )
    assert tilt["b_c"] <= np.max(angle(axes["p"], axes["c"])) + 1e-9 < 1.0
    assert tilt["b_b"] <= np.max(angle(axes["c"], axes["b"])) + 1e-9 < 1.0


def test_a_tilt_during_the_run_is_refused_with_its_time():
    """The step's probe refuses a state beyond the margin (the driver checks every step end):
    the riser 81° off P's axis at t = 61.5 s."""
    from crosscheck.backends.exudyn import tree_spatial_kernels as K

    _, model, start, _ = _model(load_scenario(CROSSWIND))
    q = model.q0.copy()
    model.probe(61.5, q, model.v0)  # the deployment state passes
    q[K.RISER_TILT] = math.radians(81.0)
    with pytest.raises(BackendError, match=r"the riser .*b_c.* within 9° of 90° at t = 61.5 s"):
        model.probe(61.5, q, model.v0)
