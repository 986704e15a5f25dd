"""The spatial model's scenario keys (MODEL.md §11.4), their packing, the refusal of a bad
one in one line with exit status 2, and the refusal of a spatial scenario by every backend
that lacks the SPATIAL capability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.cli import main
from crosscheck.physics import frames as F
from crosscheck.physics import params as P
from crosscheck.physics.spatial_deployment import spatial_deployment_state, spatial_prepare
from crosscheck.scenario import ScenarioError, load_scenario, scenario_from_dict

from .conftest import MODELS, PAPER, VERIFICATION

WIND = MODELS / "zhu_liu_2009_wind.toml"
CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
CROSSWIND_OPENING = MODELS / "zhu_liu_2009_crosswind_opening.toml"
#: the committed spatial scenarios
SPATIAL_MODELS = {"zhu_liu_2009_crosswind", "zhu_liu_2009_crosswind_opening"}
#: the paper's case made spatial: the keys of MODEL.md §11.4 after the line each follows
SPATIAL_EDITS = (
    ("deploy_time = 61.0", "azimuth_deg = 30.0"),
    ("moment_slope_per_rad = 0.0", "axial_inertia = 0.0324\nspin_rate = 20.0"),
    ("apparent_mass_weight = true", "axial_inertia = 0.004"),
    ("output_step = 0.01", 'model = "spatial"'),
)


def _spatial_text(path=PAPER, edits=SPATIAL_EDITS) -> str:
    text = path.read_text()
    for anchor, added in edits:
        assert anchor in text, anchor
        text = text.replace(anchor, f"{anchor.split('#')[0].rstrip()}\n{added}", 1)
    return text


def _write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_line_exit_2(path, tmp_path, capsys, *words):
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


# ----------------------------------------------------------------------------- planar untouched
@pytest.mark.parametrize(
    "path",
    sorted(MODELS.glob("*.toml")) + sorted(VERIFICATION.glob("*.toml")),
    ids=lambda p: p.stem,
)
def test_every_planar_scenario_is_unchanged(path):
    """No committed scenario but the spatial ones is spatial; a planar one's dict (and so its
    digest) has none of the new keys, and the packed spatial slots are zero: the planar physics
    reads exactly what it read."""
    s = load_scenario(path)
    if path.stem in SPATIAL_MODELS:
        assert s.simulation.spatial
        return
    assert not s.simulation.spatial and s.simulation.model is None
    data = s.to_dict()
    assert "model" not in data["simulation"]
    for section, key in (
        ("flight", "azimuth_deg"),
        ("deployment", "z"),
        ("deployment", "vz"),
        ("projectile", "axial_inertia"),
        ("parachute", "axial_inertia"),
        ("wind", "direction_deg"),
    ):
        assert key not in data.get(section, {})
    if "wind" in data and "gust" in data["wind"]:
        assert "amplitude_z" not in data["wind"]["gust"]
    p = P.pack(s)
    assert not p[P.SPATIAL :].any()


# ----------------------------------------------------------------------------- spatial keys
def test_the_crosswind_case_is_the_paper_case_made_spatial(paper):
    """models/zhu_liu_2009_crosswind.toml: the paper's case with a power wind across the line
    of fire, a spinning projectile and no apparent-mass weight (docs/model.md §12)."""
    s = load_scenario(CROSSWIND)
    assert s.simulation.spatial and not s.parachute.apparent_mass_weight
    assert s.wind.profile == "power" and s.wind.direction_deg - (s.flight.azimuth_deg or 0) == 90
    assert 2 * math.pi <= s.projectile.spin_rate <= 5 * 2 * math.pi  # a few rev/s
    for key in ("projectile.axial_inertia", "projectile.spin_rate", "parachute.axial_inertia"):
        assert s.provenance[key][0] == "assumed" and s.provenance[key][1], key
    same = ("projectile", "parachute", "flight", "environment", "riser")
    for section in same:
        mine, theirs = s.to_dict()[section], paper.to_dict()[section]
        for key in set(mine) - {"axial_inertia", "spin_rate", "azimuth_deg"}:
            if key != "apparent_mass_weight":
                assert mine[key] == theirs[key], f"{section}.{key}"
    start, p = spatial_prepare(s)
    assert start.r_b[2] > 100.0  # the crosswind has carried the shell off the plane of fire
    assert p[P.DEPLOY_TIME] == start.time == 61.0 and p[P.SPATIAL] == 1.0
    assert p[P.WIND_DIRECTION] == math.radians(90.0) and p[P.AM_WEIGHT] == 0.0
    assert np.allclose(start.omega_b @ F.body_axis(start.q_b), s.projectile.spin_rate)


def test_the_crosswind_opening_case_is_the_crosswind_case_with_the_opening():
    """models/zhu_liu_2009_crosswind_opening.toml: the crosswind case's every table, and the
    elastic riser and inflation of zhu_liu_2009_opening.toml, each value with its reason."""
    s = load_scenario(CROSSWIND_OPENING)
    crosswind = load_scenario(CROSSWIND).to_dict()
    opening = load_scenario(MODELS / "zhu_liu_2009_opening.toml").to_dict()
    data = s.to_dict()
    assert s.simulation.spatial and s.riser.elastic and s.inflation is not None
    for section in ("environment", "flight", "projectile", "parachute", "wind", "design"):
        assert data[section] == crosswind[section], section
    assert data["simulation"] == crosswind["simulation"]
    assert data["riser"] == opening["riser"] and data["inflation"] == opening["inflation"]
    for key in data["riser"]:
        assert s.provenance[f"riser.{key}"][1], key
    for key in data["inflation"]:
        assert s.provenance[f"inflation.{key}"][1], key


def test_a_spatial_scenario_loads_and_packs_its_keys(tmp_path):
    text = _spatial_text(WIND) + "\n"
    text = text.replace("exponent = 0.143", "exponent = 0.143\ndirection_deg = 90.0", 1)
    text = text.replace("amplitude_y = 3.0", "amplitude_y = 3.0\namplitude_z = -4.0", 1)
    s = load_scenario(_write(tmp_path, text))
    assert s.simulation.spatial and s.simulation.model == "spatial"
    assert s.flight.azimuth_deg == 30.0 and s.projectile.spin_rate == 20.0
    assert s.wind.direction_deg == 90.0 and s.wind.gust.amplitude_z == -4.0
    p = P.pack(s)
    assert p[P.SPATIAL] == 1.0
    assert p[P.AZIMUTH] == math.radians(30.0) and p[P.WIND_DIRECTION] == math.radians(90.0)
    assert (p[P.IAX_P], p[P.IAX_B], p[P.SPIN_RATE], p[P.GUST_AZ]) == (0.004, 0.0324, 20.0, -4.0)
    # the round trip through the dict keeps every key (sweeps and --set rebuild scenarios)
    again = s.replace(**{"projectile.spin_rate": 5.0})
    assert again.projectile.spin_rate == 5.0 and again.simulation.spatial
    assert again.wind.gust.amplitude_z == -4.0 and again.flight.azimuth_deg == 30.0
    assert s.digest() != load_scenario(PAPER).digest()


def _given_state(tmp_path, vx, vy, vz, azimuth=None, extra=""):
    """A spatial scenario with a given deployment state (no [flight])."""
    text = _spatial_text(edits=SPATIAL_EDITS[1:])
    start, end = text.index("[flight]"), text.index("[projectile]")
    lines = [
        "[deployment]",
        "time = 61.0",
        "x = 10000.0",
        "y = 5000.0",
        f"vx = {vx}",
        f"vy = {vy}",
        f"vz = {vz}",
        "z = 12.0",
    ]
    if azimuth is not None:
        lines.append(f"azimuth_deg = {azimuth}")
    text = text[:start] + "\n".join(lines) + "\n" + extra + "\n" + text[end:]
    return _write(tmp_path, text)


def test_a_given_spatial_deployment_state_with_angular_velocities(tmp_path):
    path = _given_state(tmp_path, 150.0, -40.0, 20.0, extra="omega_p = [0.1, 0.2, 0.3]\n")
    s = load_scenario(path)
    assert s.deployment.omega_p == (0.1, 0.2, 0.3) and s.deployment.z == 12.0
    start = spatial_deployment_state(s)
    u = np.array([150.0, -40.0, 20.0]) / np.linalg.norm([150.0, -40.0, 20.0])
    assert np.allclose(F.body_axis(start.q_b), u, atol=1e-15)
    assert np.allclose(start.omega_b, 20.0 * u, atol=1e-14)  # the spin about e_b
    assert np.allclose(start.omega_p, [0.1, 0.2, 0.3], atol=0)
    assert np.allclose(start.r_b - start.r_p, (0.3 + 1.0 + 0.1) * u, atol=1e-12)


@pytest.mark.parametrize("vy", [-60.0, 60.0])
def test_a_vertical_deployment_velocity_is_oriented_by_the_line_of_fire(vy, tmp_path):
    """MODEL.md §11.4: a vertical û_d is oriented by d̂ × ŷ, d̂ = h(deployment azimuth); it is
    accepted (only zero airspeed, which leaves the axes undefined, is refused)."""
    s = load_scenario(_given_state(tmp_path, 0.0, vy, 0.0, azimuth=40.0))
    start = spatial_deployment_state(s)
    frame = F.rotation_matrix(start.q_b)
    assert np.allclose(frame[:, 0], [0.0, math.copysign(1.0, vy), 0.0], atol=1e-15)
    d = F.horizontal(math.radians(40.0))
    assert np.allclose(frame[:, 2], np.cross(d, [0.0, 1.0, 0.0]), atol=1e-15)


def test_zero_airspeed_at_a_spatial_deployment_is_refused(tmp_path, capsys):
    path = _given_state(tmp_path, 0.0, 0.0, 0.0)
    _one_line_exit_2(path, tmp_path, capsys, "deployment.vx", "zero airspeed")
    # a velocity across the plane alone is an airspeed
    s = load_scenario(_given_state(tmp_path, 0.0, 0.0, 7.0))
    assert np.allclose(F.body_axis(spatial_deployment_state(s).q_b), [0.0, 0.0, 1.0])


def test_the_launch_azimuth_rotates_the_ballistic_phase(paper):
    """Without wind the launch azimuth ψ0 rotates the ballistic flight about the vertical."""
    data = paper.to_dict()
    data["simulation"]["model"] = "spatial"
    data["projectile"]["axial_inertia"] = 0.0324
    data["parachute"]["axial_inertia"] = 0.004
    level = spatial_deployment_state(scenario_from_dict(data))
    data["flight"]["azimuth_deg"] = -35.0
    turned = spatial_deployment_state(scenario_from_dict(data))
    dpsi = math.radians(-35.0)
    assert np.allclose(turned.r_b, F.rotate_about_vertical(level.r_b, dpsi), atol=1e-6, rtol=0)
    assert np.allclose(turned.v_b, F.rotate_about_vertical(level.v_b, dpsi), atol=1e-8, rtol=0)
    assert level.r_b[2] == 0.0 and abs(turned.r_b[2]) > 1e3


# ----------------------------------------------------------------------------- bad input
PLANAR_WITH_SPATIAL_KEY = {
    "flight.azimuth_deg": (PAPER, "deploy_time = 61.0", "azimuth_deg = 0.0"),
    "projectile.axial_inertia": (PAPER, "moment_slope_per_rad = 0.0", "axial_inertia = 0.03"),
    "projectile.spin_rate": (PAPER, "moment_slope_per_rad = 0.0", "spin_rate = 0.0"),
    "parachute.axial_inertia": (PAPER, "apparent_mass_weight = true", "axial_inertia = 0.004"),
    "wind.direction_deg": (WIND, "exponent = 0.143", "direction_deg = 90.0"),
    "wind.gust.amplitude_z": (WIND, "amplitude_y = 3.0", "amplitude_z = 1.0"),
}


@pytest.mark.parametrize("key", sorted(PLANAR_WITH_SPATIAL_KEY))
def test_a_spatial_key_in_a_planar_scenario_is_one_line(key, tmp_path, capsys):
    path, anchor, added = PLANAR_WITH_SPATIAL_KEY[key]
    bad = _write(tmp_path, _spatial_text(path, ((anchor, added),)))
    _one_line_exit_2(bad, tmp_path, capsys, key, 'needs simulation.model = "spatial"')


@pytest.mark.parametrize("key", ["z", "vz", "azimuth_deg", "omega_p", "omega_b"])
def test_a_spatial_deployment_key_in_a_planar_scenario_is_one_line(key, tmp_path, capsys):
    data = load_scenario(VERIFICATION / "galilean_wind.toml").to_dict()
    assert "deployment" in data
    data["deployment"][key] = [0.0, 0.0, 0.0] if key.startswith("omega") else 0.0
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, "case.toml")
    assert f"deployment.{key}" in str(info.value)
    assert 'needs simulation.model = "spatial"' in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("section", ["projectile", "parachute"])
def test_a_spatial_scenario_without_an_axial_inertia_names_the_key(section, tmp_path, capsys):
    text = _spatial_text()
    anchor = "axial_inertia = 0.0324" if section == "projectile" else "axial_inertia = 0.004"
    bad = _write(tmp_path, text.replace(anchor, "", 1))
    _one_line_exit_2(
        bad,
        tmp_path,
        capsys,
        f"{section}.axial_inertia = <missing>",
        'simulation.model = "spatial"',
    )


@pytest.mark.parametrize(
    ("key", "value", "word"),
    [
        ("projectile.axial_inertia", "0.0", "must be positive"),
        ("projectile.axial_inertia", "-0.01", "must be positive"),
        ("parachute.axial_inertia", "0.0", "must be positive"),
        ("parachute.axial_inertia", "0.007", "must not exceed 2 × parachute.inertia"),
        ("projectile.axial_inertia", "0.2", "must not exceed 2 × projectile.inertia"),
        ("flight.azimuth_deg", "inf", "must be finite"),
        ("flight.azimuth_deg", "nan", "must be finite"),
        ("projectile.spin_rate", "-inf", "must be finite"),
        ("projectile.spin_rate", "nan", "must be finite"),
        ("wind.direction_deg", "inf", "must be finite"),
        ("wind.gust.amplitude_z", "nan", "must be finite"),
        ("simulation.model", '"3d"', "must be one of planar, spatial"),
    ],
)
def test_bad_spatial_values_are_one_line(key, value, word, tmp_path, capsys):
    text = _spatial_text(WIND)
    text = text.replace("exponent = 0.143", "exponent = 0.143\ndirection_deg = 0.0", 1)
    text = text.replace("amplitude_y = 3.0", "amplitude_y = 3.0\namplitude_z = 0.0", 1)
    path = _write(tmp_path, text)
    load_scenario(path)  # the base case is sound
    assert main(["run", str(path), "--set", f"{key}={value}", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert key in err and word in err, err


def test_an_angular_velocity_has_three_components(tmp_path, capsys):
    path = _given_state(tmp_path, 150.0, -40.0, 0.0, extra="omega_b = [1.0, 2.0]\n")
    _one_line_exit_2(path, tmp_path, capsys, "deployment.omega_b", "expected 3 components")


# ----------------------------------------------------------------------------- capability
def test_every_backend_without_the_spatial_capability_refuses_in_one_line(tmp_path):
    """Every backend without SPATIAL (lagrange and pymunk by design, MODEL.md §11.6) refuses a
    spatial scenario before anything runs, through the capability path (NotApplicableError:
    the report shows it as not applicable), naming itself and the SPATIAL capability."""
    from crosscheck.backends import REGISTRY, Capability
    from crosscheck.errors import NotApplicableError

    s = load_scenario(_write(tmp_path, _spatial_text()))
    planar_only = [n for n, cls in REGISTRY.items() if Capability.SPATIAL not in cls.capabilities]
    assert {"lagrange", "pymunk"} <= set(planar_only)
    assert "point-mass" not in planar_only  # MODEL.md §11.6: the point mass in 3-D
    for name in planar_only:
        with pytest.raises(NotApplicableError) as info:
            REGISTRY[name]().run(s)
        message = str(info.value)
        assert message.startswith(f"{name}: ") and "SPATIAL capability" in message, message
        assert "\n" not in message
    # a planar scenario needs no SPATIAL capability
    from crosscheck.backends.base import required_capabilities

    assert Capability.SPATIAL in required_capabilities(s)
    assert Capability.SPATIAL not in required_capabilities(load_scenario(PAPER))


@pytest.mark.parametrize("backend", ["lagrange", "pymunk"])
def test_a_planar_backend_refuses_a_spatial_run_in_one_line_from_the_cli(backend, tmp_path, capsys):
    path = _write(tmp_path, _spatial_text())
    # exit 1, as any backend that cannot run a scenario (2 is a bad scenario or usage)
    assert main(["run", str(path), "--backend", backend, "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"error: {backend}: ") and "SPATIAL" in err, err


def test_the_report_shows_a_spatial_scenario_as_not_applicable(tmp_path):
    from crosscheck.report.runner import NOT_APPLICABLE, _run_backend

    path = _write(tmp_path, _spatial_text())
    result = _run_backend(str(path), [], "lagrange", False)
    assert result.status == NOT_APPLICABLE and "SPATIAL" in result.error


def test_regress_skips_a_scenario_no_backend_can_run(tmp_path, capsys):
    """A spatial scenario no backend can run (here an elastic riser, which point-mass lacks,
    before newton and symbolic have SPATIAL) with no references is said and skipped, not a
    usage error; a planar scenario without references still is one.  The crosswind case is
    checked against its point-mass reference, and the planar backends, which cannot run it,
    are not listed as lacking a reference."""
    from crosscheck.backends import REGISTRY, Capability
    from crosscheck.backends.base import required_capabilities

    reference = str(MODELS.parent / "reports" / "reference")
    edits = (*SPATIAL_EDITS, ("length = 1.0", 'model = "elastic"\nstiffness = 5e4\ndamping = 20.0'))
    text = _spatial_text(edits=edits).replace('name = "zhu_liu_2009"', 'name = "x0"')
    elastic = _write(tmp_path, text, "elastic.toml")
    need = required_capabilities(load_scenario(elastic))
    if not any(need in cls.capabilities for cls in REGISTRY.values()):
        assert main(["regress", str(elastic), "--reference", reference]) == 0
        out = capsys.readouterr().out
        assert "x0: skipped, no backend can run it" in out
        assert "regress: 0 passed, 0 failed" in out
    assert main(["regress", str(CROSSWIND), "--reference", reference]) == 0
    out = capsys.readouterr().out
    assert "zhu_liu_2009_crosswind / point-mass: pass" in out
    planar_only = [n for n, c in REGISTRY.items() if Capability.SPATIAL not in c.capabilities]
    for name in planar_only:
        assert f"no reference: {name} " not in out, out
    planar = _write(tmp_path, PAPER.read_text().replace('name = "zhu_liu_2009"', 'name = "x1"'))
    assert main(["regress", str(planar), "--reference", reference]) == 2
    assert "no references for scenario 'x1'" in capsys.readouterr().err
