"""``symbolic`` in three dimensions (MODEL.md §11.6): Kane's equations in minimal coordinates.

The planar embedding against planar ``symbolic`` (rigid riser, wind, elastic riser with
inflation); no air with spin and transverse rates (energy and angular momentum about the
system's CM); the spin about each axis with every load on; the refusal near the attitude
angles' singularity; the derivation's cache; and, once ``newton`` is spatial, newton against
symbolic on the crosswind case.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from crosscheck.backends import get_backend
from crosscheck.backends.base import required_capabilities
from crosscheck.errors import BackendError
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import AGREEMENT

from .conftest import MODELS, PAPER, ROOT, VERIFICATION

CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
TUMBLING = VERIFICATION / "tumbling_apparent_mass.toml"
#: the keys that make a planar scenario spatial (the axial inertias the crosswind case's)
SPATIAL = (
    "simulation.model=spatial",
    "parachute.axial_inertia=0.002",
    "projectile.axial_inertia=0.0324",
)
#: a slow deployment (10 m/s, 5 m/s up): the bodies' kinetic energy does not dwarf the air's
SLOW = ("deployment.vx=10", "deployment.vy=5")
NO_AIR = (
    "parachute.apparent_mass.k11=0",
    "parachute.apparent_mass.k22=0",
    "parachute.apparent_mass.k66=0",
)


def _columns(trajectory) -> dict[str, np.ndarray]:
    """The numeric columns (not the event names)."""
    data = trajectory.data
    return {k: np.asarray(data[k], dtype=float) for k in data if data[k].dtype.kind in "fiu"}


# ----------------------------------------------------------------------------- planar embedding
@pytest.mark.parametrize(
    ("path", "extra"),
    [
        (PAPER, ()),
        (MODELS / "zhu_liu_2009_wind.toml", ()),
        (MODELS / "zhu_liu_2009_opening.toml", ("simulation.max_time=3",)),
    ],
    ids=["paper", "wind", "opening"],
)
def test_the_planar_case_made_spatial_is_the_planar_run(path, extra):
    """MODEL.md §11.7: x_b, y_b, tension and riser_length as planar symbolic's, within its
    planar agreement tier, and z ≡ 0 (the rigid riser's 11 coordinates, the wind's relative
    flow, the elastic riser's 12 with the inflation's rates)."""
    backend = get_backend("symbolic")
    planar = _columns(backend.run(load_scenario(path, extra)).on_grid())
    spatial = _columns(backend.run(load_scenario(path, (*extra, *SPATIAL))).on_grid())
    assert len(planar["t"]) == len(spatial["t"]) > 100
    np.testing.assert_allclose(spatial["t"], planar["t"], rtol=0, atol=1e-6)  # the stop event
    tier = AGREEMENT["symbolic"]
    for name in ("x_b", "y_b", "riser_length"):
        assert np.max(np.abs(spatial[name] - planar[name])) < tier["position_m"], name
    peak = np.max(np.abs(planar["tension"]))
    assert np.max(np.abs(spatial["tension"] - planar["tension"])) < tier["tension_rel_peak"] * peak
    for name in ("z_p", "z_b", "vz_p", "vz_b", "ez_p", "ez_c", "ez_b"):
        assert np.max(np.abs(spatial[name])) <= 1e-12, name


# ----------------------------------------------------------------------------- invariants
def _inertia(axis: np.ndarray, axial: float, transverse: float) -> np.ndarray:
    """I = I_ax e eᵀ + J (I − e eᵀ) per row, world axes."""
    outer = np.einsum("ni,nj->nij", axis, axis)
    return axial * outer + transverse * (np.eye(3) - outer)


ELASTIC = ("riser.model=elastic", "riser.stiffness=1e4", "riser.damping=0", "riser.stretch_speed=2")


@pytest.mark.parametrize("riser", [(), ELASTIC], ids=["rigid", "elastic"])
def test_no_air_with_spin_and_transverse_rates_conserves_energy_and_angular_momentum(riser):
    """No aerodynamic loads, no apparent mass, the bodies spinning and tumbling out of the
    plane: the energy (relative to the initial kinetic energy) and the angular momentum about
    the system's CM (relative to its initial size) are conserved to 1e-9 (MODEL.md §11.7);
    with the rigid riser's 11 coordinates and the undamped elastic riser's 12 (its strain
    energy in the balance, taut and slack)."""
    s = load_scenario(
        TUMBLING,
        (
            *SPATIAL,
            *NO_AIR,
            *riser,
            "deployment.vz=5",
            "deployment.omega_p=[0.5, -0.4, 2.0]",
            "deployment.omega_b=[0.3, 0.2, -1.0]",
            "projectile.spin_rate=20",
        ),
    )
    c = _columns(get_backend("symbolic").run(s))
    stretch = np.maximum(c["riser_length"] - s.riser.length, 0.0)
    strain = 0.5 * (s.riser.stiffness or 0.0) * stretch**2
    if riser:
        assert np.max(stretch) > 1e-3 and np.min(stretch) == 0.0  # taut and slack
    assert np.max(np.abs(c["z_b"])) > 1.0  # out of the plane, and tumbling:
    assert np.ptp(c["ez_p"]) > 0.1 and np.ptp(c["ez_c"]) > 0.1
    mp, mb, g = s.parachute.mass, s.projectile.mass, s.environment.g
    bodies = []
    for k, m, axial, transverse in (
        ("p", mp, s.parachute.axial_inertia, s.parachute.inertia),
        ("b", mb, s.projectile.axial_inertia, s.projectile.inertia),
    ):
        r = np.stack([c[f"x_{k}"], c[f"y_{k}"], c[f"z_{k}"]], axis=1)
        v = np.stack([c[f"vx_{k}"], c[f"vy_{k}"], c[f"vz_{k}"]], axis=1)
        e = np.stack([c[f"ex_{k}"], c[f"ey_{k}"], c[f"ez_{k}"]], axis=1)
        w = np.stack([c[f"omega_{a}_{k}"] for a in "xyz"], axis=1)
        spin_momentum = np.einsum("nij,nj->ni", _inertia(e, axial, transverse), w)
        bodies.append((m, r, v, w, spin_momentum))
    total = mp + mb
    r_cm = sum(m * r for m, r, _, _, _ in bodies) / total
    v_cm = sum(m * v for m, _, v, _, _ in bodies) / total
    momentum = sum(m * np.cross(r - r_cm, v - v_cm) + h for m, r, v, _, h in bodies)
    kinetic = sum(
        0.5 * m * np.sum(v * v, axis=1) + 0.5 * np.sum(w * h, axis=1) for m, _, v, w, h in bodies
    )
    energy = kinetic + g * sum(m * r[:, 1] for m, r, _, _, _ in bodies) + strain
    assert np.max(np.abs(energy - energy[0])) < 1e-9 * kinetic[0]
    size = np.linalg.norm(momentum[0])
    assert size > 0.1
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) < 1e-9 * size


def test_the_entrained_air_conserves_energy_and_horizontal_momentum_in_three_dimensions():
    """No aerodynamic loads, the apparent mass on at constant density, the canopy tumbling out
    of the plane: the Jacobi energy T + T_a + V (``energy``, the shared jacobi3 of the
    columns) is conserved to 1e-9 of the initial kinetic energy, and the horizontal momentum
    of bodies and air, mp·v_p + M_a·v_p + mb·v_b (x and z), to 1e-9 of its size: the air's
    inertia (M_a, I_a through the partial velocities) and its Kirchhoff terms are one
    conservative whole."""
    from crosscheck.physics import params as P
    from crosscheck.physics.apparent_mass import apparent_mass
    from crosscheck.physics.atmosphere import density

    s = load_scenario(
        TUMBLING,
        (*SPATIAL, *SLOW, "deployment.vz=-4", "deployment.omega_p=[1.0, 2.0, -4.0]"),
    )
    tr = get_backend("symbolic").run(s)
    c = _columns(tr)
    assert np.ptp(c["ez_p"]) > 0.1  # the canopy's axis leaves the plane
    p = P.pack(s)
    a11, a22, _ = apparent_mass(density(0.0, p), p)
    e = np.stack([c["ex_p"], c["ey_p"], c["ez_p"]], axis=1)
    v_p = np.stack([c["vx_p"], c["vy_p"], c["vz_p"]], axis=1)
    v_b = np.stack([c["vx_b"], c["vy_b"], c["vz_b"]], axis=1)
    along = np.sum(e * v_p, axis=1)[:, None]
    air = a11 * along * e + a22 * (v_p - along * e)  # M_a v_p, still air
    momentum = s.parachute.mass * v_p + air + s.projectile.mass * v_b
    kinetic = 0.5 * (
        s.parachute.mass * np.sum(v_p**2, axis=1) + s.projectile.mass * np.sum(v_b**2, axis=1)
    )
    assert np.max(np.abs(c["energy"] - c["energy"][0])) < 1e-9 * kinetic[0]
    for k in (0, 2):
        size = np.max(np.abs(momentum[:, k]))
        assert size > 1.0
        assert np.max(np.abs(momentum[:, k] - momentum[0, k])) < 1e-9 * size, k


def test_the_spin_about_each_axis_is_constant_with_every_load_on():
    """MODEL.md §11.3: no load has a moment about a body's axis, so ω·e is constant: ω_b·e_b
    relative to itself, ω_p·e_p relative to max |ω_p|, to 1e-9, with every load on (the
    paper's coefficients, a lift and a moment on B, the apparent mass, a sheared crosswind
    and a gust across it) and a transverse rate given to each body."""
    s = load_scenario(
        TUMBLING,
        (
            *SPATIAL,
            "parachute.tangential_coefficient=0.71",
            "parachute.normal_force_slope_per_deg=0.013",
            "projectile.drag_coefficient=0.8",
            "projectile.lift_slope_per_rad=2.0",
            "projectile.moment_slope_per_rad=-0.5",
            "projectile.spin_rate=18.85",
            "wind.profile=power",
            "wind.speed=8",
            "wind.reference_altitude=10",
            "wind.exponent=0.143",
            "wind.direction_deg=90",
            "wind.gust.start_time=1",
            "wind.gust.duration=2",
            "wind.gust.amplitude_x=0",
            "wind.gust.amplitude_y=0",
            "wind.gust.amplitude_z=5",
            "deployment.omega_p=[0.2, 1.0, -3.0]",
            "deployment.omega_b=[0.1, -0.5, 2.0]",
        ),
    )
    c = _columns(get_backend("symbolic").run(s))
    for k in ("p", "b"):
        e = np.stack([c[f"ex_{k}"], c[f"ey_{k}"], c[f"ez_{k}"]], axis=1)
        w = np.stack([c[f"omega_{a}_{k}"] for a in "xyz"], axis=1)
        spin = np.sum(e * w, axis=1)
        scale = abs(spin[0]) if k == "b" else np.max(np.linalg.norm(w, axis=1))
        assert scale > 0.1
        assert np.ptp(np.linalg.norm(w - spin[:, None] * e, axis=1)) > 0.1  # it tumbles
        assert np.max(np.abs(spin - spin[0])) < 1e-9 * scale, k


# ----------------------------------------------------------------------------- the singularity
@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (("deployment.omega_b=[0, -30, 0]",), ("the parachute's axis", "t = 2.7")),
        (("deployment.vx=5", "deployment.vy=0", "deployment.vz=40"), ("projectile", "t = 0 s")),
    ],
    ids=["swung-there", "deployed-there"],
)
def test_the_run_refuses_to_approach_the_angles_singularity_in_one_line(extra, words):
    """An axis coming within 10° of the horizontal normal to the line of fire (where the
    body-fixed angles are singular): one line naming the body and the time, no traceback."""
    s = load_scenario(TUMBLING, (*SPATIAL, *extra))
    with pytest.raises(BackendError) as info:
        get_backend("symbolic").run(s)
    text = str(info.value)
    assert "\n" not in text and "singular" in text and "within" in text, text
    for word in words:
        assert word in text, text


def test_the_crosswind_case_stays_far_from_the_singularity():
    """Every axis of the paper's crosswind case stays within 20° of the vertical plane of the
    line of fire (the refusal is 80°)."""
    c = _columns(get_backend("symbolic").run(load_scenario(CROSSWIND)))
    for name in ("ez_p", "ez_c", "ez_b"):
        assert 0.01 < np.max(np.abs(c[name])) < np.sin(np.radians(20.0)), name


# ----------------------------------------------------------------------------- the cache
def test_a_second_process_loads_the_derivation_instead_of_deriving_it():
    """Once derived (here), a fresh process finds the expressions in the cache: its
    derivation is replaced by one that raises, and the equations still load, marked
    ``from_cache``; and the cached file is what this process stored."""
    from crosscheck.backends.symbolic_spatial_model import derived_path, spatial_equations

    spatial_equations(False)
    assert derived_path(False).is_file()
    code = (
        "import crosscheck.backends.symbolic_spatial_model as m\n"
        "def refuse(*a):\n"
        "    raise SystemExit('derived again')\n"
        "m._derive = refuse\n"
        "eq = m.spatial_equations(False)\n"
        "assert eq.from_cache and eq.derive_time == 0.0 and eq.n == 11\n"
        "print('from cache')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0 and "from cache" in done.stdout, done.stderr


# ----------------------------------------------------------------------------- newton
@pytest.mark.parametrize("path", [CROSSWIND, MODELS / "zhu_liu_2009_crosswind_opening.toml"])
def test_newton_against_symbolic_on_the_crosswind_case(path):
    """The two exact formulations, maximal and minimal coordinates, on the crosswind case
    (and its variant with the elastic riser and the inflation): 1e-6 m and 1e-6 of the peak
    tension over the whole descent (runs as soon as newton has the SPATIAL capability)."""
    newton = get_backend("newton")
    s = load_scenario(path)
    if required_capabilities(s) not in newton.capabilities:
        pytest.skip("newton cannot run this spatial case yet")
    a = _columns(newton.run(s).on_grid())
    b = _columns(get_backend("symbolic").run(s).on_grid())
    assert len(a["t"]) == len(b["t"])
    np.testing.assert_allclose(a["t"], b["t"], rtol=0, atol=1e-9)
    for name in ("x_b", "y_b", "z_b", "x_p", "y_p", "z_p"):
        assert np.max(np.abs(a[name] - b[name])) < 1e-6, name
    peak = np.max(np.abs(b["tension"]))
    assert np.max(np.abs(a["tension"] - b["tension"])) < 1e-6 * peak
