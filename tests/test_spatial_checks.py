"""The generic checks of the spatial model (MODEL.md §11.5, §11.7, issue 27), for every
registered backend with the SPATIAL capability: newton and symbolic are covered by the same
tests once they have it.

- the §11.5 channels in their order, in the table, the CSV and back;
- the planar embedding: a planar scenario run with ``model = "spatial"`` gives the planar
  run's x_b, y_b, tension and riser_length, with z ≡ 0 (a representative subset of models/
  and models/verification/, to keep the time modest);
- azimuth covariance: every azimuth + Δψ rotates the run about the vertical;
- Galilean in three dimensions: a constant wind across the line of fire;
- bad input: one line, exit 2, naming the key and value; nothing computed is lost when a
  spatial case fails inside a sweep.

Each check's tolerances per backend are declared below (a backend without a row takes the
``default`` one; the embedding's default is the backend's planar agreement tier,
:data:`crosscheck.tolerances.AGREEMENT`, as the issue defines it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.backends.base import required_capabilities, scenario_weight
from crosscheck.cli import main
from crosscheck.physics.frames import rotate_about_vertical
from crosscheck.scenario import load_scenario
from crosscheck.testing import rotated_about_vertical, spatial_twin
from crosscheck.tolerances import AGREEMENT
from crosscheck.trajectory import COLUMNS, SPATIAL_COLUMNS, Trajectory
from crosscheck.verification import galilean_counterpart3

from .conftest import MODELS, PAPER, VERIFICATION

SPATIAL_BACKENDS = [n for n, c in REGISTRY.items() if Capability.SPATIAL in c.capabilities]
CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
SHORT = ["simulation.stop_altitude=1300"]  # ≈ 2.5 s of descent, through the transient
#: the keys that make a planar scenario spatial (the crosswind case's axial inertias)
SPATIAL_KEYS = [
    "simulation.model=spatial",
    "projectile.axial_inertia=0.0324",
    "parachute.axial_inertia=0.002",
]

# ------------------------------------------------------------------------- the tolerances
#: planar embedding: max |Δ| of B's CM (m), of the tension relative to its peak, of the
#: riser's length (m), and max |z| of both CMs (m)
EMBEDDING = {
    # newton (measured, the worst case): 3.5e-7 m (the wind case's ballistic phase, below),
    # else 3.3e-10 m; tension 2.9e-9 of the peak (tumbling), riser 4.4e-11 m, z exactly 0
    "default": {"riser_length_m": 1e-6, "z_m": 1e-9},
    # the same formulation in both: the ballistic phase is integrated in 3-D (DOP853 on six
    # states instead of four, another error norm), which moves the deployment point by
    # 2e-10 m in still air and 3.5e-7 m in the wind case (61 s of flight, 1.9e-11 of the
    # range); the descents then agree to 1e-9 m of that offset
    "point-mass": {"position_m": 1e-6},
    # the planar tree's joints in the plane, the same steps: measured 2.7e-10 m but the wind
    # case's 3.5e-7 m (its 3-D ballistic phase, as point-mass's), 1.3e-11 of the peak
    # tension, 1.8e-12 m of riser length
    "exudyn-tree": {"position_m": 1e-6, "tension_rel_peak": 1e-9},
    # Euler-parameter bodies against the planar nodes, each generalized-α at 2.5 ms (measured,
    # the worst case): B's CM 2.9e-5 m (zhu_liu_2009_wind); z exactly 0, so z_m only sets
    # the angles' bound 1e3·z_m (φ and α_t 5.6e-5 rad, galilean_wind: the two methods'
    # truncation errors in the attitude); the riser 2.0e-6 m (snatch: ρ∞ 0.9 in space, where
    # the Euler parameters are index-3 constraints, against the plane's 0.99); the tension
    # 2.8e-3 of the weight on tumbling_apparent_mass (0.33 N, the tumbling's phase error
    # in either; ≤ 5.3e-6 of the peak on every other case), so looser than the planar tier
    "exudyn": {"tension_rel_peak": 5e-3, "riser_length_m": 1e-5, "z_m": 1e-7},
}
#: azimuth covariance: max |r_b' − R r_b| (m), |ΔT| relative to the peak, |Δα_t| (rad)
COVARIANCE = {
    # the 1e-9 m for the exact formulations; newton: 7.9e-11 m, 2.5e-12 of the peak
    "default": {"position_m": 1e-9, "tension_rel_peak": 1e-9, "alpha_rad": 1e-9},
    # rtol 1e-11 and a per-component error norm: the rotated run takes other steps
    # (measured 6.0e-10 m)
    "point-mass": {"position_m": 3e-9},
    # a fixed-step engine whose Newton iterations stop at a relative tolerance (1e-7, less
    # in the opening's short steps): the rotated run meets it with other iterates (measured
    # 2.2e-8 m, 1.1e-6 of the peak and 7.5e-7 rad on the crosswind case; 2.2e-10 m, 5.1e-6
    # of the peak on given_state_gust, whose opening's multiplier was 2.9e-4 off before the
    # tolerance followed the step)
    "exudyn": {"position_m": 1e-7, "tension_rel_peak": 3e-5, "alpha_rad": 1e-5},
}
#: Galilean: max |r_b − (r_b,still + w0 (t − t_d))| (m), |ΔT| relative to the peak
GALILEAN = {
    # as the planar check's (tolerances.EXTENSION_VERIFICATION); newton 5.4e-11 m and 1.4e-12
    # of the peak, point-mass 4.2e-10 m
    "default": {"position_m": 1e-8, "tension_rel_peak": 1e-9},
    # measured 1.1e-11 m, 4.3e-6 of the peak (the constraint's multiplier in the opening's
    # short steps, to Newton's tolerance)
    "exudyn": {"tension_rel_peak": 1e-4},
}


#: no air (MODEL.md §11.7), both bodies tumbling and B spinning: max |E − E0| relative to the
#: initial kinetic energy, and max |L − L0| / |L0| about the system's CM
NO_AIR = {
    # the 1e-9 for the exact formulations
    "default": {"energy": 1e-9, "angular_momentum": 1e-9},
    # RK44 at fixed 2.5 ms steps, its truncation error (measured 7.9e-11 and 1.1e-9; 4.9e-12
    # and 6.6e-11 at 1.25 ms)
    "exudyn-tree": {"energy": 1e-9, "angular_momentum": 1e-8},
    # generalized-α (ρ∞ = 0.9) on Euler parameters, 2.5 ms: measured 1.9e-9 and 2.0e-6
    "exudyn": {"energy": 1e-8, "angular_momentum": 1e-5},
    # MuJoCo's soft riser does work: its length error (2.3e-5 m here), which makes up for the
    # velocity-product term J̇q̇ that MuJoCo's constraint leaves out, scales as solref's τ²;
    # measured 1.3e-9 at τ = 2 ms (3.3e-10 at 1 ms, the same at half the step); the angular
    # momentum 3.1e-10 (the riser's force is central however soft)
    "mujoco": {"energy": 3e-9},
}
#: spin with every load on (MODEL.md §11.3): max |ω_b·e_b / (ω_b·e_b)0 − 1| and
#: max |Δ(ω_p·e_p)| / max |ω_p|
SPIN = {
    "default": {"spin_b": 1e-9, "spin_p": 1e-9},
    # ω·e is no coordinate of the tree (the sum of the z-y-x joints' rates on the axis) and
    # RK44 at fixed 2.5 ms steps keeps it to its truncation error, in the tumbling transient
    # after deployment (measured 7.9e-5 and 2.0e-4; 3.0e-6 and 1.0e-5 at 1.25 ms, fourth
    # order); on the crosswind case B's spin agrees with newton's to 4.7e-10
    "exudyn-tree": {"spin_b": 3e-4, "spin_p": 1e-3},
    # the method's error, not round-off (second order: B 1.3e-6 at 2.5 ms, 2.2e-7 at 1.25 ms
    # on the crosswind case); measured 2.7e-6 and 1.4e-5
    "exudyn": {"spin_b": 1e-5, "spin_p": 5e-5},
}


def tolerance(table: dict, backend: str, check: str) -> float:
    """The row of ``backend`` (else the default row) for ``check``; the embedding's position
    and tension default to the backend's planar agreement tier."""
    row = {**table["default"], **table.get(backend, {})}
    if check not in row and table is EMBEDDING:
        return AGREEMENT[backend][check]
    return row[check]


def _needs(backend: str, scenario) -> None:
    need = required_capabilities(scenario)
    if need not in REGISTRY[backend].capabilities:
        pytest.skip(f"{backend} cannot represent {scenario.meta.name} (not applicable)")


def _gridded(tr: Trajectory) -> Trajectory:
    return tr.on_grid(tr.meta["output"]["output_step"])


def _common(a: Trajectory, b: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the rows of the output grid that both tables have (the stop row apart)."""
    ta, tb = np.round(a.t[:-1], 9), np.round(b.t[:-1], 9)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    assert len(common) > 10, "the runs share too few rows"
    return ia, ib


def _peak(tr: Trajectory) -> float:
    return max(float(np.max(np.abs(tr["tension"]))), 1e-300)


@pytest.fixture(scope="module")
def crosswind_runs():
    """Each spatial backend on the crosswind case, stopped at 1300 m."""
    s = load_scenario(CROSSWIND, SHORT)
    return {b: get_backend(b).run(s) for b in SPATIAL_BACKENDS}


def test_point_mass_is_spatial_and_the_planar_formulations_are_not():
    """MODEL.md §11.6: lagrange (eq. 12) and pymunk (a 2-D engine) are planar."""
    assert "point-mass" in SPATIAL_BACKENDS
    assert "lagrange" not in SPATIAL_BACKENDS and "pymunk" not in SPATIAL_BACKENDS


# ------------------------------------------------------------------------- channel order
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_spatial_run_writes_the_channels_of_section_11_5_in_order(
    backend, crosswind_runs, tmp_path
):
    tr = crosswind_runs[backend]
    caps = REGISTRY[backend].capabilities
    assert tr.meta["model"] == "spatial" and tr.model == "spatial"
    assert tr.columns[: len(SPATIAL_COLUMNS)] == list(SPATIAL_COLUMNS)
    planar_only = set(COLUMNS) - set(SPATIAL_COLUMNS)  # dx_p, dphi_*, theta_*: not written
    assert not planar_only & set(tr.columns)
    assert "z_b" in tr.meta["events"]["stop"]
    # what the backend claims is finite, what it lacks is empty
    attitude = [c for c in SPATIAL_COLUMNS if c.startswith(("phi_", "alpha_", "e", "omega_"))]
    for c in ("x_b", "y_b", "z_b", "vx_b", "vy_b", "vz_b", "v_b", "x_p", "z_p", "v_p"):
        assert np.isfinite(tr[c]).all(), c
    for c in attitude:
        assert np.isfinite(tr[c]).all() == (Capability.ATTITUDE in caps), c
    assert np.isfinite(tr["tension"]).all() == (Capability.RISER_TENSION in caps)
    # v_b is B's inertial speed, as in §7; the crosswind carries the bodies off the plane
    v = np.sqrt(tr["vx_b"] ** 2 + tr["vy_b"] ** 2 + tr["vz_b"] ** 2)
    assert np.allclose(tr["v_b"], v, rtol=1e-14, atol=0)
    assert np.all(np.abs(tr["z_b"]) > 100.0)
    if Capability.ATTITUDE in caps:
        for body in ("p", "c", "b"):
            e = np.column_stack([tr[f"e{a}_{body}"] for a in "xyz"])
            assert np.allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-12)
            assert np.allclose(tr[f"phi_{body}"], np.arctan2(-e[:, 1], e[:, 0]), atol=1e-15)
        for body in ("p", "b"):
            alpha = tr[f"alpha_{body}"]
            assert np.all((alpha >= 0.0) & (alpha <= math.pi)), body
    # the CSV holds the same order and reads back as a spatial table, with or without JSON
    path = tr.to_csv(tmp_path / f"{backend}.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[: len(SPATIAL_COLUMNS)] == list(SPATIAL_COLUMNS)
    back = Trajectory.from_csv(path, meta={})
    assert back.model == "spatial" and back.columns == tr.columns


# ------------------------------------------------------------------------- planar embedding
EMBEDDED = {
    # (file, overrides): every planar scenario of models/ and models/verification/ (MODEL.md
    # §11.7); the paper's case and its variants stopped near the design altitude
    "zhu_liu_2009": (PAPER, ["simulation.stop_altitude=1000"]),
    "zhu_liu_2009_wind": (MODELS / "zhu_liu_2009_wind.toml", ["simulation.stop_altitude=1000"]),
    "zhu_liu_2009_inflation": (MODELS / "zhu_liu_2009_inflation.toml", SHORT),
    "zhu_liu_2009_opening": (MODELS / "zhu_liu_2009_opening.toml", SHORT),
    **{p.stem: (p, []) for p in sorted(VERIFICATION.glob("*.toml"))},
}


def test_the_embedding_covers_every_planar_scenario():
    planar = {
        p.stem
        for p in [*MODELS.glob("*.toml"), *VERIFICATION.glob("*.toml")]
        if not load_scenario(p).simulation.spatial
    }
    assert planar == set(EMBEDDED)


@pytest.mark.parametrize("case", sorted(EMBEDDED))
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_planar_scenario_run_as_spatial_reproduces_the_planar_run(backend, case):
    """MODEL.md §11.7: x_b, y_b, tension and riser_length of the planar run, z ≡ 0."""
    path, overrides = EMBEDDED[case]
    planar = load_scenario(path, overrides)
    _needs(backend, planar)
    twin = spatial_twin(planar)
    b = get_backend(backend)
    flat, spatial = _gridded(b.run(planar)), _gridded(b.run(twin))
    i, j = _common(flat, spatial)
    position = np.hypot(flat["x_b"][i] - spatial["x_b"][j], flat["y_b"][i] - spatial["y_b"][j])
    assert position.max() <= tolerance(EMBEDDING, backend, "position_m"), position.max()
    assert abs(spatial.t[-1] - flat.t[-1]) < 1e-6  # the same stop
    z = max(np.max(np.abs(spatial["z_b"])), np.max(np.abs(spatial["z_p"])))
    assert z <= tolerance(EMBEDDING, backend, "z_m"), z
    assert np.max(np.abs(spatial["vz_b"])) <= tolerance(EMBEDDING, backend, "z_m")
    if Capability.RISER_TENSION in b.capabilities:
        # relative to the peak, or to the weight where the tension is round-off (in vacuum
        # the riser carries nothing, and 1e-12 N against 3e-12 N is no disagreement)
        scale = max(_peak(flat), scenario_weight(planar))
        dT = np.max(np.abs(flat["tension"][i] - spatial["tension"][j])) / scale
        assert dT <= tolerance(EMBEDDING, backend, "tension_rel_peak"), dT
        dd = np.max(np.abs(flat["riser_length"][i] - spatial["riser_length"][j]))
        assert dd <= tolerance(EMBEDDING, backend, "riser_length_m"), dd
    if Capability.ATTITUDE in b.capabilities:  # the planar angles, and |α| as α_t
        for c in ("phi_p", "phi_c", "phi_b"):
            d = np.angle(np.exp(1j * (flat[c][i] - spatial[c][j])))
            assert np.max(np.abs(d)) <= 1e3 * tolerance(EMBEDDING, backend, "z_m"), c
        for c in ("alpha_p", "alpha_b"):
            d = np.abs(np.abs(flat[c][i]) - spatial[c][j])
            assert np.max(d) <= 1e3 * tolerance(EMBEDDING, backend, "z_m"), c
    for name in ("design_altitude",):  # the same events
        if name in flat.events:
            assert abs(flat.events[name]["t"] - spatial.events[name]["t"]) < 1e-6


# ------------------------------------------------------------------------- azimuth covariance
def _given_spatial_case():
    """A spatial descent with every azimuth in play: a given deployment state off the plane,
    angular velocities, spin, a wind whose direction is not the line of fire and a gust
    with a cross component (constant density: the check is geometric)."""
    planar = load_scenario(VERIFICATION / "galilean_wind.toml")
    return spatial_twin(planar).replace(
        **{
            "deployment.z": 40.0,
            "deployment.vz": -25.0,
            "deployment.azimuth_deg": 10.0,
            "deployment.omega_p": [0.3, -0.2, 0.5],
            "deployment.omega_b": [0.1, 0.4, -0.2],
            "projectile.spin_rate": 12.0,
            "wind.direction_deg": 70.0,
            "wind.gust.start_time": 61.2,
            "wind.gust.duration": 0.5,
            "wind.gust.amplitude_x": 3.0,
            "wind.gust.amplitude_y": -1.0,
            "wind.gust.amplitude_z": 2.0,
        }
    )


def given_at_deployment(scenario):
    """``scenario`` with its [flight] replaced by the [deployment] state it reaches (B's CM
    at t_d, the line of fire kept): the descent alone.  The ballistic phase's covariance is
    the integrator's (its error norm is per component, so a rotated flight is another
    sequence of steps: 1.4e-7 m after 61 s), checked apart in test_spatial_scenario.py."""
    from crosscheck.physics.spatial_deployment import spatial_deployment_state
    from crosscheck.scenario import scenario_from_dict

    start = spatial_deployment_state(scenario)
    data = scenario.to_dict()
    flight = data.pop("flight")
    (x, y, z), (vx, vy, vz) = start.r_b.tolist(), start.v_b.tolist()
    data["deployment"] = {"time": start.time, "x": x, "y": y, "z": z, "vx": vx, "vy": vy}
    data["deployment"].update(vz=vz, azimuth_deg=flight.get("azimuth_deg", 0.0))
    return scenario_from_dict(data, scenario.source)


COVARIANT = {
    "crosswind": lambda: given_at_deployment(load_scenario(CROSSWIND, SHORT)),
    "given_state_gust": _given_spatial_case,
}


@pytest.mark.parametrize("case", sorted(COVARIANT))
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_rotating_every_azimuth_rotates_the_run(backend, case):
    """MODEL.md §11.7: Δψ added to every azimuth rotates the run about the vertical."""
    scenario = COVARIANT[case]()
    _needs(backend, scenario)
    dpsi = 37.0
    b = get_backend(backend)
    base, turned = (
        _gridded(b.run(scenario)),
        _gridded(b.run(rotated_about_vertical(scenario, dpsi))),
    )
    i, j = _common(base, turned)
    worst = 0.0
    for body in ("b", "p"):
        r = np.column_stack([base[f"{c}_{body}"][i] for c in "xyz"])
        expected = rotate_about_vertical(r, math.radians(dpsi))
        got = np.column_stack([turned[f"{c}_{body}"][j] for c in "xyz"])
        worst = max(worst, float(np.max(np.linalg.norm(got - expected, axis=1))))
    assert worst <= tolerance(COVARIANCE, backend, "position_m"), worst
    if Capability.RISER_TENSION in b.capabilities:
        dT = np.max(np.abs(base["tension"][i] - turned["tension"][j])) / _peak(base)
        assert dT <= tolerance(COVARIANCE, backend, "tension_rel_peak"), dT
    if Capability.ATTITUDE in b.capabilities:
        for c in ("alpha_p", "alpha_b"):
            d = np.max(np.abs(base[c][i] - turned[c][j]))
            assert d <= tolerance(COVARIANCE, backend, "alpha_rad"), (c, d)
    # the rotation is not the identity: the run did turn
    assert np.max(np.abs(base["z_b"][i] - turned["z_b"][j])) > 1.0


# ------------------------------------------------------------------------- Galilean in 3-D
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_constant_crosswind_is_the_still_air_run_carried_by_the_wind(backend):
    """MODEL.md §11.7, §10.3: a constant wind at 90° to the line of fire; the still-air run
    from the deployment velocity minus w0, carried by w0 (t − t_d), with the same tension."""
    planar = load_scenario(VERIFICATION / "galilean_wind.toml")
    windy = spatial_twin(planar).replace(**{"wind.direction_deg": 90.0})
    _needs(backend, windy)
    still, w0 = galilean_counterpart3(windy)
    assert w0[0] == pytest.approx(0.0, abs=1e-12) and w0[2] == pytest.approx(12.0)
    b = get_backend(backend)
    a, s = _gridded(b.run(windy)), _gridded(b.run(still))
    i, j = _common(a, s)
    t_d = float(windy.deployment.time)
    worst = 0.0
    for body in ("b", "p"):
        r = np.column_stack([a[f"{c}_{body}"][i] for c in "xyz"])
        carried = np.column_stack([s[f"{c}_{body}"][j] for c in "xyz"])
        carried = carried + np.outer(s.t[j] - t_d, w0)
        worst = max(worst, float(np.max(np.linalg.norm(r - carried, axis=1))))
    assert worst <= tolerance(GALILEAN, backend, "position_m"), worst
    assert np.max(np.abs(s["z_b"])) > 5.0  # the two runs differ: across the line of fire
    if Capability.RISER_TENSION in b.capabilities:
        dT = np.max(np.abs(a["tension"][i] - s["tension"][j])) / _peak(s)
        assert dT <= tolerance(GALILEAN, backend, "tension_rel_peak"), dT


# ------------------------------------------------------------------------- bad input
BAD = [
    ("projectile.axial_inertia", "0.0", "must be positive"),
    ("parachute.axial_inertia", "-0.001", "must be positive"),
    ("flight.azimuth_deg", "nan", "must be finite"),
    ("projectile.spin_rate", "inf", "must be finite"),
    ("wind.direction_deg", "-inf", "must be finite"),
]


# ------------------------------------------------------------- no air; the spin about an axis
# no air: spinning and tumbling at deployment (free_fall_vacuum, a second of it)
TUMBLING = [
    "projectile.spin_rate=25",
    "deployment.omega_p=[1.5, -2.0, 3.0]",
    "deployment.omega_b=[0.7, 0.4, -1.1]",
    "simulation.max_time=1.0",
]
# every load of §11.3 on: the Galilean case's bodies, opening and wind, the wind across the
# line of fire, the projectile's lift and moment too, and P tumbling (its spin is not 0)
EVERY_LOAD = [
    "wind.direction_deg=90",
    "projectile.lift_slope_per_rad=2.0",
    "projectile.moment_slope_per_rad=-0.5",
    "projectile.spin_rate=18.85",
    "deployment.omega_p=[0.8, -0.5, 1.2]",
    "deployment.omega_b=[0.3, 0.2, -0.4]",
    "simulation.output_step=0.01",
]


def _axes(tr: Trajectory, body: str) -> np.ndarray:
    return np.stack([tr[f"e{a}_{body}"] for a in "xyz"], axis=1)


def _vectors(tr: Trajectory, body: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, angular velocity) of a body's CM, world axes, every row."""
    r = np.stack([tr[f"x_{body}"], tr[f"y_{body}"], tr[f"z_{body}"]], axis=1)
    v = np.stack([tr[f"vx_{body}"], tr[f"vy_{body}"], tr[f"vz_{body}"]], axis=1)
    w = np.stack([tr[f"omega_{a}_{body}"] for a in "xyz"], axis=1)
    return r, v, w


def _inertia(e: np.ndarray, axial: float, transverse: float) -> np.ndarray:
    """I = I_ax e eᵀ + J (I − e eᵀ) at every row (n, 3, 3)."""
    outer = e[:, :, None] * e[:, None, :]
    return axial * outer + transverse * (np.eye(3) - outer)


def _no_air_invariants(tr: Trajectory, s) -> tuple[float, float]:
    """(energy, angular momentum) changes of a run without air (the apparent mass is 0)."""
    g, total, L = s.environment.g, 0.0, 0.0
    masses = {"p": s.parachute, "b": s.projectile}
    r_cm = sum(m.mass * _vectors(tr, b)[0] for b, m in masses.items()) / sum(
        m.mass for m in masses.values()
    )
    v_cm = sum(m.mass * _vectors(tr, b)[1] for b, m in masses.items()) / sum(
        m.mass for m in masses.values()
    )
    kinetic = 0.0
    for b, body in masses.items():
        r, v, w = _vectors(tr, b)
        inertia = _inertia(_axes(tr, b), body.axial_inertia, body.inertia)
        spin = np.einsum("nij,nj->ni", inertia, w)
        k = 0.5 * body.mass * np.sum(v * v, axis=1) + 0.5 * np.sum(w * spin, axis=1)
        kinetic = kinetic + k
        total = total + k + body.mass * g * r[:, 1]
        L = L + body.mass * np.cross(r - r_cm, v - v_cm) + spin
    energy = float(np.max(np.abs(total - total[0])) / kinetic[0])
    momentum = float(np.max(np.linalg.norm(L - L[0], axis=1)) / np.linalg.norm(L[0]))
    return energy, momentum


def _spins(tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """(ω_p·e_p, ω_b·e_b) at every row."""
    return tuple(np.sum(_vectors(tr, b)[2] * _axes(tr, b), axis=1) for b in "pb")


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_no_air_conserves_energy_and_angular_momentum_while_tumbling(backend):
    """MODEL.md §11.7: spinning and tumbling without air, energy relative to the initial
    kinetic energy and angular momentum about the system's CM, each backend to its tier."""
    if Capability.ATTITUDE not in REGISTRY[backend].capabilities:
        pytest.skip(f"{backend} has no attitude (not applicable)")
    s = load_scenario(VERIFICATION / "free_fall_vacuum.toml", [*SPATIAL_KEYS, *TUMBLING])
    _needs(backend, s)
    tr = get_backend(backend).run(s)
    energy, momentum = _no_air_invariants(tr, s)
    print(f"{backend} no air: energy {energy:.2g}, angular momentum {momentum:.2g}")
    assert energy <= tolerance(NO_AIR, backend, "energy"), energy
    assert momentum <= tolerance(NO_AIR, backend, "angular_momentum"), momentum
    # the tumbling is real: P's axis turns through large angles
    e_p = _axes(tr, "p")
    assert np.min(e_p @ e_p[0]) < 0.0


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_each_body_keeps_its_spin_about_its_axis_with_every_load_on(backend):
    """MODEL.md §11.3: no load and no ball joint has a moment about a body's axis, so ω·e of
    each body is constant: B's relative to itself, P's relative to max |ω_p|."""
    if Capability.ATTITUDE not in REGISTRY[backend].capabilities:
        pytest.skip(f"{backend} has no attitude (not applicable)")
    s = load_scenario(VERIFICATION / "galilean_wind.toml", [*SPATIAL_KEYS, *EVERY_LOAD])
    _needs(backend, s)
    tr = get_backend(backend).run(s)
    spin_p, spin_b = _spins(tr)
    b = float(np.max(np.abs(spin_b / spin_b[0] - 1.0)))
    omega_p = np.linalg.norm(_vectors(tr, "p")[2], axis=1)
    p = float(np.max(np.abs(spin_p - spin_p[0])) / np.max(omega_p))
    print(f"{backend} spin: B {b:.2g} (relative to itself), P {p:.2g} (relative to max |ω_p|)")
    assert b <= tolerance(SPIN, backend, "spin_b"), b
    assert p <= tolerance(SPIN, backend, "spin_p"), p
    assert abs(spin_p[0]) > 0.1 and abs(spin_b[0]) > 10.0  # both do spin about their axes
    assert np.max(np.abs(tr["z_b"])) > 1.0  # and the crosswind takes the run out of the plane


@pytest.mark.parametrize(("key", "value", "word"), BAD)
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_bad_spatial_input_is_one_line_and_exit_2_with_a_spatial_backend(
    backend, key, value, word, tmp_path, capsys
):
    """Issue 27's bad input, with a backend that would run the scenario: one line, exit 2,
    naming the key and the value, before anything runs."""
    args = ["run", str(CROSSWIND), "--backend", backend, "--out", str(tmp_path / "o")]
    assert main([*args, "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert key in err and value in err.lower() and word in err, err


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_spatial_key_in_a_planar_scenario_is_one_line_for_a_spatial_backend(
    backend, tmp_path, capsys
):
    args = ["run", str(PAPER), "--backend", backend, "--out", str(tmp_path / "o")]
    assert main([*args, "--set", "flight.azimuth_deg=15"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "flight.azimuth_deg" in err, err
    assert 'needs simulation.model = "spatial"' in err, err


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_vertical_deployment_velocity_runs_and_zero_airspeed_is_one_line(
    backend, tmp_path, capsys
):
    """§11.4 orients a vertical deployment velocity by the line of fire: it runs (and stays
    vertical, in still air); only zero airspeed, which no axis can follow, is refused."""
    planar = load_scenario(VERIFICATION / "steady_descent.toml")
    _needs(backend, spatial_twin(planar))
    vertical = spatial_twin(planar).replace(
        **{"deployment.vx": 0.0, "deployment.vy": -30.0, "deployment.azimuth_deg": 25.0}
    )
    tr = get_backend(backend).run(vertical)
    assert np.max(np.abs(tr["x_b"] - tr["x_b"][0])) < 1e-9
    assert np.max(np.abs(tr["z_b"])) < 1e-9
    path = tmp_path / "still.toml"
    text = (VERIFICATION / "steady_descent.toml").read_text()
    path.write_text(text)
    args = ["run", str(path), "--backend", backend, "--out", str(tmp_path / "o")]
    overrides = [
        "simulation.model=spatial",
        f"projectile.axial_inertia={planar.projectile.inertia}",
        f"parachute.axial_inertia={planar.parachute.inertia}",
        "deployment.vx=0",
        "deployment.vy=0",
    ]
    assert main([*args, *(x for o in overrides for x in ("--set", o))]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "zero airspeed" in err, err


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_spatial_case_failing_inside_a_sweep_loses_nothing_computed(backend, tmp_path):
    """A spatial case that fails (an energy-balance limit no run can meet) is a failed row with
    its one-line error; the other cases' rows are all there, with their numbers."""
    from crosscheck.sweep import make_design, open_executor, run_study

    scenario = load_scenario(CROSSWIND, SHORT)
    key = f"solver.{backend}.max_energy_residual"
    design = make_design(scenario, ["projectile.spin_rate=5,20", f"{key}=1e-300,1"], "oat")
    with open_executor("processes", workers=1) as pool:
        study = run_study(scenario, design, tmp_path, pool, backends=(backend,), progress=False)
    res = study.results.set_index("case")
    assert len(res) == len(design.cases)
    bad = res[res[key] == 1e-300]
    good = res.drop(bad.index)
    assert len(bad) >= 1 and (bad["status"] == "failed").all()
    for error in bad["error"]:
        assert "energy balance" in error and "\n" not in error, error
    assert len(good) >= 2 and (good["status"] == "ok").all()
    for c in ("descent_range", "landing_x"):
        assert good[c].notna().all(), c
    assert study.run.failed == len(bad)


# ------------------------------------------------------------------------- comparison
@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_a_spatial_and_a_planar_run_compare_on_the_columns_they_share(backend, crosswind_runs):
    """The planar paper case against its crosswind twin: the shared channels are compared
    (``position`` in the plane), the planar-only (θ) and spatial-only ones are left out."""
    from crosscheck.compare import compare

    planar = get_backend(backend).run(load_scenario(PAPER, SHORT))
    c = compare(crosswind_runs[backend], planar)
    assert {"position", "x_b", "y_b", "v_b", "v_p"} <= set(c.channels)
    assert "theta_b" not in c.channels and "z_b" not in c.channels
    spatial = crosswind_runs[backend]
    t_other, t_ref = spatial.t[:-1], planar.t[:-1]  # the stop rows apart, on the overlap
    on = (t_ref >= t_other[0]) & (t_ref <= t_other[-1])
    dx = np.interp(t_ref[on], t_other, spatial["x_b"][:-1]) - planar["x_b"][:-1][on]
    assert c.channels["x_b"].max_abs == pytest.approx(np.max(np.abs(dx)), rel=1e-9)


def test_position_is_the_distance_in_three_dimensions_between_two_spatial_tables():
    import pandas as pd

    from crosscheck.compare import compare_frames

    t = np.linspace(0.0, 1.0, 11)
    ref = pd.DataFrame({"t": t, "x_b": t, "y_b": -t, "z_b": 0.0 * t})
    other = ref.assign(x_b=t + 3.0, z_b=4.0 + 0.0 * t)
    assert compare_frames(other, ref, channels=["position"]).metric(
        "position", "max_abs"
    ) == pytest.approx(5.0)
    flat = ref.drop(columns="z_b")  # against a planar table: the plane's distance
    assert compare_frames(other, flat, channels=["position"]).metric(
        "position", "max_abs"
    ) == pytest.approx(3.0)


# ------------------------------------------------------------------------- the base's columns
def test_the_spatial_columns_and_energy_of_a_planar_run_are_the_planar_ones():
    """A planar run's states written as a spatial backend's raw channels (quaternions of the
    planar angles, ω = −φ̇ ẑ) give, through the base's spatial path, the planar angles, |α|,
    the riser's length and the planar Jacobi energy; the work integrated from the rows closes
    the balance as the planar run's own integrated work does, to the sampling's accuracy."""
    from crosscheck.backends.spatial_columns import spatial_columns
    from crosscheck.invariants import spatial_energy_balance
    from crosscheck.physics.frames import planar_quaternion
    from crosscheck.physics.spatial_deployment import spatial_prepare

    planar = load_scenario(PAPER, SHORT)
    a = get_backend("newton").run(planar)
    n = len(a)
    zero = np.zeros(n)

    def vec(x, y):
        return np.column_stack((a[x], a[y], zero))

    channels = {
        "t": a.t,
        "r_p": vec("x_p", "y_p"),
        "v_p": vec("dx_p", "dy_p"),
        "r_b": vec("x_b", "y_b"),
        "v_b": vec("vx_b", "vy_b"),
        "q_p": np.array([planar_quaternion(phi) for phi in a["phi_p"]]),
        "q_b": np.array([planar_quaternion(phi) for phi in a["phi_b"]]),
        "omega_p": np.column_stack((zero, zero, -a["dphi_p"])),
        "omega_b": np.column_stack((zero, zero, -a["dphi_b"])),
        "tension": a["tension"],
        "quaternion_drift": zero,  # an extra: kept after the §11.5 columns
    }
    twin = spatial_twin(planar)
    _, p = spatial_prepare(twin)
    columns = spatial_columns(channels, p, twin, riser=True, drift=True)
    assert list(columns)[: len(SPATIAL_COLUMNS)] == list(SPATIAL_COLUMNS)
    assert "quaternion_drift" in list(columns)[len(SPATIAL_COLUMNS) :]
    for c in ("phi_p", "phi_c", "phi_b"):
        assert np.max(np.abs(np.angle(np.exp(1j * (columns[c] - a[c]))))) < 1e-12, c
    for c in ("alpha_p", "alpha_b"):
        assert np.max(np.abs(columns[c] - np.abs(a[c]))) < 1e-12, c
    assert np.max(np.abs(columns["riser_length"] - 1.0)) < 1e-9
    assert np.max(np.abs(columns["riser_drift"])) < 1e-9
    balance = spatial_energy_balance(columns, p)
    scale = abs(a["energy"][0])
    assert np.max(np.abs(balance["energy"] - a["energy"])) < 1e-12 * scale
    # the work from the rows (Simpson per run of equal spacing) against the planar run's
    # integrated work: its residual is the sampling's, far below any backend's limit
    residual = np.max(np.abs(balance["energy_residual"])) / scale
    assert residual < 1e-7, residual


def test_the_work_from_the_rows_is_integrated_piecewise():
    """Simpson on each run of equal spacing, the trapezoid on a lone interval: exact for a
    cubic on any such table, whose rows an ulp apart (a left limit) break no panel."""
    from crosscheck.invariants import piecewise_work

    t = np.concatenate((np.arange(0.0, 1.0, 0.1), np.arange(1.0, 1.2, 0.004), [1.2, 1.23]))
    t = np.insert(t, 14, np.nextafter(t[14], -np.inf))  # a left limit one ulp before a row
    t = np.unique(t)
    rate = 3.0 * t**2
    work = piecewise_work(rate, t)
    assert np.max(np.abs(work - t**3)) < 1e-4  # the trapezoid's lone intervals
    smooth = piecewise_work(3.0 * np.arange(0.0, 1.0001, 0.1) ** 2, np.arange(0.0, 1.0001, 0.1))
    assert np.max(np.abs(smooth - np.arange(0.0, 1.0001, 0.1) ** 3)) < 1e-13


# ------------------------------------------------------------------------- the commands
def test_run_and_report_on_the_crosswind_case(tmp_path, capsys):
    """``crosscheck run`` with each spatial backend and ``crosscheck report`` with every
    registered one: the spatial backends run and are compared (with z_b, and with a spatial
    reference backend by default), the planar ones are shown as not applicable."""
    import json

    short = ["--set", "simulation.stop_altitude=1300"]
    for backend in SPATIAL_BACKENDS:
        out = tmp_path / "run"
        assert main(["run", str(CROSSWIND), *short, "--backend", backend, "--out", str(out)]) == 0
        assert "z_b = " in capsys.readouterr().out
        header = (out / f"{backend}.csv").read_text().splitlines()[0].split(",")
        assert header[: len(SPATIAL_COLUMNS)] == list(SPATIAL_COLUMNS)
        assert json.loads((out / f"{backend}.json").read_text())["model"] == "spatial"
    report = tmp_path / "report"
    args = ["report", str(CROSSWIND), *short, "--out", str(report), "--jobs", "1"]
    assert main([*args, "--no-errata", "--no-progress", "--check"]) == 0
    doc = json.loads((report / "metrics.json").read_text())
    assert doc["reference_backend"] in SPATIAL_BACKENDS
    for name, entry in doc["backends"].items():
        if name in SPATIAL_BACKENDS:
            assert entry["status"] == "ok", (name, entry["error"])
            if name != doc["reference_backend"]:
                assert "z_b" in entry["metrics"] and "position" in entry["metrics"]
        else:
            assert entry["status"] == "not applicable", name


def test_run_without_a_backend_takes_newton_for_a_spatial_scenario(tmp_path, capsys):
    """``crosscheck run`` defaults to lagrange, which cannot run the spatial model: a spatial
    scenario gets newton instead of a 'not applicable'; a planar one still gets lagrange; the
    stop altitude is checked against the spatial deployment before anything runs."""
    short = ["--set", "simulation.stop_altitude=1450"]
    assert main(["run", str(CROSSWIND), *short, "--out", str(tmp_path / "s")]) == 0
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == ["newton.csv", "newton.json"]
    assert main(["run", str(PAPER), *short, "--out", str(tmp_path / "p")]) == 0
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == ["lagrange.csv", "lagrange.json"]
    capsys.readouterr()
    high = ["--set", "simulation.stop_altitude=5000"]
    assert main(["run", str(CROSSWIND), *high, "--out", str(tmp_path / "h")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "simulation.stop_altitude = 5000" in err, err
    assert not (tmp_path / "h").exists() or not any((tmp_path / "h").iterdir())


def test_a_sweep_of_a_spatial_scenario_with_no_spatial_backend_is_one_line(tmp_path, capsys):
    """Without a backend that runs it, every case would be "not applicable": said before
    anything runs, with the backends that can (``sweep`` defaults to lagrange)."""
    args = ["sweep", str(CROSSWIND), "--vary", "projectile.spin_rate=5,20"]
    assert main([*args, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "none runs a spatial scenario" in err, err
    for name in SPATIAL_BACKENDS:
        assert name in err


@pytest.mark.parametrize("backend", SPATIAL_BACKENDS)
def test_the_wind_columns_are_the_wind_at_the_canopy(backend, crosswind_runs):
    """wind_x, wind_y, wind_z: w(r_p, t) of physics.spatial_wind, across the line of fire."""
    from crosscheck.physics import params as P
    from crosscheck.physics.spatial_wind import wind3

    tr = crosswind_runs[backend]
    p = P.pack(load_scenario(CROSSWIND))
    for i in (0, len(tr) // 2, len(tr) - 1):
        r = np.array([tr["x_p"][i], tr["y_p"][i], tr["z_p"][i]])
        w, _, _ = wind3(r, float(tr.t[i]), p)
        assert [tr["wind_x"][i], tr["wind_y"][i], tr["wind_z"][i]] == list(w)
    assert np.all(tr["wind_z"] > 0.0) and np.max(np.abs(tr["wind_x"])) < 1e-12


def test_a_report_points_to_the_opening_case_of_its_own_model():
    """The paper case's summary names zhu_liu_2009_opening.toml, not its crosswind twin's
    opening; the crosswind case's names zhu_liu_2009_crosswind_opening.toml."""
    from crosscheck.report.companions import pointer

    paper = str(pointer(load_scenario(PAPER), (), instant=True))
    assert "zhu_liu_2009_opening.toml" in paper and "crosswind" not in paper
    crosswind = str(pointer(load_scenario(CROSSWIND), (), instant=True))
    assert "zhu_liu_2009_crosswind_opening.toml" in crosswind
