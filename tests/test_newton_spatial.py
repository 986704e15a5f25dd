"""``newton`` in three dimensions (MODEL.md §11.6, §11.7): Newton–Euler with unit quaternions.

The invariants of §11.7 on the solver's own channels: the Jacobi energy balance, the planar
embedding against planar ``newton`` (no air and the spin about each axis are checked for every
spatial backend in tests/test_spatial_checks.py); and mutations of the shared physics (the
Munk moment's sign, the rotational apparent inertia, the wind's ∂w/∂t), run without numba as
the §10 mutation tests are, which the energy balance must catch.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from crosscheck.backends import Capability, get_backend
from crosscheck.backends.newton_spatial import solve_spatial, spatial_prepare_kernel
from crosscheck.errors import BackendError
from crosscheck.physics import params as P
from crosscheck.physics.deployment import prepare
from crosscheck.physics.frames import body_axis, rotation_matrix
from crosscheck.physics.spatial_body import (
    body_inertia,
    gyroscopic_moment,
    point_acceleration,
    solve3,
)
from crosscheck.physics.spatial_deployment import spatial_prepare
from crosscheck.physics.spatial_energy import jacobi3
from crosscheck.physics.spatial_wind import wind3
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import AGREEMENT

from .conftest import MODELS, ROOT, VERIFICATION

#: the spatial model's keys a planar file lacks (the crosswind case's axial inertias)
SPATIAL = (
    ("simulation.model", "spatial"),
    ("projectile.axial_inertia", 0.0324),
    ("parachute.axial_inertia", 0.002),
)
CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
# no aerodynamic loads, the apparent mass on, both bodies tumbling: its Munk moment and its
# Kirchhoff terms are conservative (constant density, still air), so T + V is conserved.  k66
# is raised so that the rotational apparent inertia a66 (1.2e-5 kg m² with the paper's k66)
# is 0.4 Jp, and a dropped I_a shows; a second of the tumbling
TUMBLING_APPARENT = VERIFICATION / "tumbling_apparent_mass.toml"
APPARENT = (
    *SPATIAL,
    ("parachute.apparent_mass.k66", 34.0),
    ("projectile.spin_rate", 25.0),
    ("deployment.omega_p", (4.0, -6.0, 5.0)),
    ("deployment.omega_b", (0.7, 0.4, -1.1)),
    ("simulation.max_time", 1.0),
)
# a gust across the line of fire in the first second of the crosswind descent, with the canopy
# inflating: ∂T/∂t of §11.7 from the filling and from the gust
GUSTY_INFLATION = (
    ("inflation.initial_area_fraction", 0.1),
    ("inflation.area_exponent", 2.0),
    ("inflation.fill_time", 0.3),
    ("wind.gust.start_time", 61.2),
    ("wind.gust.duration", 0.5),
    ("wind.gust.amplitude_x", -4.0),
    ("wind.gust.amplitude_y", 2.0),
    ("wind.gust.amplitude_z", 6.0),
)


@functools.cache
def spatial_raw(path, overrides=(), omega_p=None, **settings):
    """(RawSolution, packed parameters) of the spatial solver on a scenario (``overrides`` as
    pairs, a vector as a tuple; ``omega_p`` replaces P's angular velocity at deployment)."""
    pairs = [(key, list(v) if isinstance(v, tuple) else v) for key, v in overrides]
    scenario = load_scenario(path, pairs)
    backend = get_backend("newton")
    chosen = backend.settings_for(scenario, **settings)
    start, p = spatial_prepare(scenario)
    if omega_p is not None:
        start = dataclasses.replace(start, omega_p=np.array(omega_p, dtype=float))
    spatial_prepare_kernel(start, p, chosen)
    return solve_spatial("newton", scenario, start, p, chosen), p


def spatial_run(path, overrides=(), omega_p=None, **settings):
    """(raw channels, packed parameters): see :func:`spatial_raw`."""
    raw, p = spatial_raw(path, overrides, omega_p, **settings)
    return raw.channels, p


def axes(q: np.ndarray) -> np.ndarray:
    return np.array([body_axis(row) for row in q])


def jacobi(c, p) -> np.ndarray:
    """h of MODEL.md §11.7 at every sample."""
    e_p, e_b = axes(c["q_p"]), axes(c["q_b"])
    return np.array(
        [
            jacobi3(
                c["t"][i],
                c["r_p"][i],
                c["v_p"][i],
                e_p[i],
                c["omega_p"][i],
                c["r_b"][i],
                c["v_b"][i],
                e_b[i],
                c["omega_b"][i],
                c["riser_length"][i],
                p,
            )
            for i in range(len(c["t"]))
        ]
    )


def balance_residual(c, p) -> float:
    """max |h − h0 − W| / max(|h0|, max |W|): the residual of dh/dt = P_nc − ∂T/∂t."""
    h = jacobi(c, p)
    residual = h - h[0] - c["work"]
    return float(np.max(np.abs(residual)) / max(abs(h[0]), np.max(np.abs(c["work"]))))


def conserved_energy(c, p) -> float:
    """max |h − h0| relative to the initial kinetic energy (the potential's datum is
    arbitrary): the energy of a case without non-conservative loads."""
    h = jacobi(c, p)
    kinetic = h[0] - p[P.G] * (p[P.MP] * c["r_p"][0, 1] + p[P.MB] * c["r_b"][0, 1])
    return float(np.max(np.abs(h - h[0])) / kinetic)


# ------------------------------------------------------------------- the rigid body's physics
def _rotation(axis, angle):
    """The rotation matrix about the unit ``axis`` by ``angle`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def test_the_body_inertia_is_the_rotated_diagonal_and_its_gyroscopic_moment_euler_s():
    rng = np.random.default_rng(7)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    r = rotation_matrix(q)
    inertia = body_inertia(r[:, 0].copy(), 0.03, 0.05)
    assert np.allclose(inertia, r @ np.diag([0.03, 0.05, 0.05]) @ r.T, rtol=0, atol=1e-16)
    omega = rng.normal(size=3)
    expected = -np.cross(omega, inertia @ omega)
    got = gyroscopic_moment(omega, r[:, 0].copy(), 0.03, 0.05)
    assert np.allclose(got, expected, rtol=0, atol=1e-15)
    m = inertia + np.diag([0.2, 0.0, 0.1])
    b = rng.normal(size=3)
    assert np.allclose(solve3(m, b), np.linalg.solve(m, b), rtol=1e-13, atol=0)


def test_a_point_s_acceleration_is_the_second_derivative_of_its_path():
    """r(t) = ½ a t² + R(ω t) r0 (constant ω), and ω̇ adds α × r: against central differences."""
    a, omega, arm = np.array([0.3, -1.0, 0.2]), np.array([1.0, 2.0, -0.5]), np.array([0.3, 0, 0.1])
    speed = np.linalg.norm(omega)

    def path(t):
        return 0.5 * a * t * t + _rotation(omega / speed, speed * t) @ arm

    h = 1e-4
    numeric = (path(h) - 2 * path(0.0) + path(-h)) / (h * h)
    zero = np.zeros(3)
    assert np.allclose(point_acceleration(a, zero, omega, arm), numeric, rtol=0, atol=1e-6)
    alpha = np.array([0.5, 0.0, -2.0])
    extra = point_acceleration(a, alpha, omega, arm) - point_acceleration(a, zero, omega, arm)
    assert np.allclose(extra, np.cross(alpha, arm), rtol=0, atol=1e-15)


# ------------------------------------------------------------------------------ the backend
def test_newton_declares_the_spatial_capability():
    assert Capability.SPATIAL in get_backend("newton").capabilities


def test_the_raw_channels_follow_the_spatial_contract():
    c, p = spatial_run(CROSSWIND)
    n = len(c["t"])
    shapes = {"r_p": 3, "v_p": 3, "r_b": 3, "v_b": 3, "q_p": 4, "q_b": 4}
    shapes |= {"omega_p": 3, "omega_b": 3}
    for name, width in shapes.items():
        assert c[name].shape == (n, width), name
    for name in ("tension", "riser_length", "riser_rate", "work", "quaternion_drift"):
        assert c[name].shape == (n,), name
    assert np.allclose(np.linalg.norm(c["q_p"], axis=1), 1.0, rtol=0, atol=1e-15)
    assert c["r_b"][-1, 1] == pytest.approx(0.0, abs=1e-9)  # the stop, exactly
    assert np.allclose(np.diff(c["t"][:-1]), 0.01, rtol=0, atol=1e-12)


def test_the_rigid_riser_and_the_quaternions_keep_their_lengths():
    c, p = spatial_run(CROSSWIND)
    assert np.max(np.abs(c["riser_length"] - p[P.LC])) < 1e-9
    assert 0.0 < np.max(c["quaternion_drift"]) < 1e-11


def test_a_quaternion_drift_beyond_its_limit_fails_the_run_in_one_line():
    scenario = load_scenario(CROSSWIND, (("simulation.stop_altitude", 1300.0),))
    backend = get_backend("newton")
    chosen = backend.settings_for(scenario, max_quaternion_drift=1e-16, quaternion_gain=0.0)
    start, p = spatial_prepare(scenario)
    with pytest.raises(BackendError, match="max_quaternion_drift") as info:
        solve_spatial("newton", scenario, start, p, chosen)
    assert "\n" not in str(info.value)


def test_a_body_flying_backwards_along_its_axis_is_found():
    """α_t = π exactly (MODEL.md §11.3): the sample is found, for the run's one-line error."""
    import crosscheck.backends.newton_spatial_kernel as K

    _, p = spatial_run(CROSSWIND)
    y = np.zeros(K.N_STATE)
    y[K.Q_P], y[K.Q_B + 3] = 1.0, 1.0  # P along +x; B turned by π about z: e_b = −x̂
    y[K.R_P + 1] = y[K.R_B + 1] = 5.0
    w, _, _ = wind3(y[K.R_B : K.R_B + 3], 0.0, p)  # the crosswind: u = v − w along ±x̂
    y[K.V_P : K.V_P + 3] = y[K.V_B : K.V_B + 3] = w + np.array([30.0, 0.0, 0.0])
    ys = np.stack([y, y])
    ys[0, K.Q_B + 3], ys[0, K.Q_B] = 0.0, 1.0  # the first sample flies forwards
    assert K.backwards_at(np.zeros(2), ys, p) == 1
    assert K.backwards_at(np.zeros(1), ys[:1], p) == -1


# ------------------------------------------------------------------------------- invariants
@pytest.mark.parametrize(
    "case",
    [(CROSSWIND, ()), (CROSSWIND, GUSTY_INFLATION)],
    ids=["crosswind", "crosswind-gust-inflation"],
)
def test_the_jacobi_energy_balance_closes(case):
    """dh/dt = P_nc − ∂T/∂t of MODEL.md §11.7, with the work integrated as a state."""
    path, overrides = case
    if overrides:
        overrides = (*overrides, ("simulation.stop_altitude", 1200.0))
    c, p = spatial_run(path, overrides)
    residual = balance_residual(c, p)
    print(f"energy balance: {residual:.2g}")
    assert residual < 1e-9


def test_the_apparent_mass_terms_are_conservative_in_a_tumble():
    """No loads but the apparent mass: T + V is conserved relative to the kinetic energy."""
    c, p = spatial_run(TUMBLING_APPARENT, APPARENT)
    energy = conserved_energy(c, p)
    print(f"apparent-mass tumble: energy {energy:.2g}")
    assert np.all(c["work"] == 0.0)
    assert energy < 1e-9


PLANAR_CASES = [
    MODELS / "zhu_liu_2009.toml",
    MODELS / "zhu_liu_2009_wind.toml",
    MODELS / "zhu_liu_2009_opening.toml",
    VERIFICATION / "snatch.toml",
]


@pytest.mark.parametrize("path", PLANAR_CASES, ids=lambda path: path.stem)
def test_a_planar_case_run_spatially_reproduces_planar_newton(path):
    """MODEL.md §11.7's planar embedding, within newton's planar agreement tier."""
    raw, _ = spatial_raw(path, SPATIAL)
    c = raw.channels
    scenario = load_scenario(path)
    backend = get_backend("newton")
    chosen = backend.settings_for(scenario)
    start, p = prepare(scenario)
    backend.prepare(scenario, start, p, chosen)
    planar_raw = backend._solve(scenario, start, p, chosen)
    planar = planar_raw.channels
    n = min(len(planar["t"]), len(c["t"])) - 1  # the grid's rows (the stops differ)
    assert np.allclose(planar["t"][:n], c["t"][:n], rtol=0, atol=1e-9)
    position = max(
        np.max(np.abs(planar["x_b"][:n] - c["r_b"][:n, 0])),
        np.max(np.abs(planar["y_b"][:n] - c["r_b"][:n, 1])),
    )
    tension = np.max(np.abs(planar["tension"][:n] - c["tension"][:n])) / np.max(planar["tension"])
    length = np.max(np.abs(planar["riser_length"][:n] - c["riser_length"][:n]))
    print(f"{path.stem}: position {position:.2g} m, tension {tension:.2g}, length {length:.2g}")
    tier = AGREEMENT["newton"]
    assert position < tier["position_m"]
    assert tension < tier["tension_rel_peak"]
    assert length < tier["position_m"]
    assert np.all(c["r_b"][:, 2] == 0.0) and np.all(c["r_p"][:, 2] == 0.0)
    # the elastic riser's taut/slack switches, located as in the plane
    switches = planar_raw.events.get("riser_switches", [])
    assert [e["state"] for e in raw.events.get("riser_switches", [])] == [
        e["state"] for e in switches
    ]
    for ours, theirs in zip(raw.events.get("riser_switches", []), switches, strict=True):
        assert abs(ours["t"] - theirs["t"]) < 1e-9
    if path.stem == "snatch":
        assert switches  # the snatch goes slack


def test_backend_run_gives_the_spatial_columns_and_closes_its_balance():
    """Through ``Backend.run``: the §11.5 columns in order, then the extras; the base's energy
    balance of the solver's work and the rigid riser's drift within newton's limits."""
    from crosscheck.trajectory import SPATIAL_COLUMNS

    tr = get_backend("newton").run(load_scenario(CROSSWIND))
    columns = list(tr.data.columns)
    assert columns[: len(SPATIAL_COLUMNS)] == list(SPATIAL_COLUMNS)
    assert "quaternion_drift" in columns[len(SPATIAL_COLUMNS) :]
    inv = tr.meta["invariants"]
    print(
        f"run: energy {inv['energy_residual_relative']:.2g}, drift {inv['riser_drift_max_m']:.2g}"
    )
    assert inv["energy_residual_relative"] < 1e-9
    assert inv["riser_drift_max_m"] < 1e-9
    assert tr.meta["events"]["stop"]["reached_stop_altitude"]
    assert tr.meta["events"]["design_altitude"]["v_b"] > 0.0


# ------------------------------------------------------------------------------- mutations
MUTATION = """
import numpy as np
import crosscheck.physics.spatial_apparent_mass as SA
from crosscheck.scenario import load_scenario
from tests.test_newton_spatial import balance_residual, conserved_energy, spatial_run
{body}
print({check}(*spatial_run({case!r}, {overrides!r}, {omega_p!r})))
"""
SHORT = (("simulation.stop_altitude", 1350.0),)  # 2 s of the crosswind descent


def _mutated(body: str, overrides, omega_p=None, case=CROSSWIND, check="balance_residual"):
    """The check's figure for a run without numba with the physics changed by ``body``."""
    code = MUTATION.format(
        body=textwrap.dedent(body),
        case=str(case),
        overrides=tuple(overrides),
        omega_p=omega_p,
        check=check,
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True, cwd=ROOT
    )
    return float(out.stdout.split()[-1])


def test_the_sound_physics_passes_the_mutations_checks():
    """The mutations' yardstick: the same runs, unmutated, pass the checks they break."""
    assert conserved_energy(*spatial_run(TUMBLING_APPARENT, APPARENT)) < 1e-9
    assert balance_residual(*spatial_run(CROSSWIND, (*SHORT, *GUSTY_INFLATION[3:]))) < 1e-9


def test_the_energy_catches_a_flipped_munk_moment():
    body = """
        real = SA.munk_moment
        SA.munk_moment = lambda u, e, a11, a22: -real(u, e, a11, a22)
    """
    err = _mutated(body, APPARENT, case=TUMBLING_APPARENT, check="conserved_energy")
    print("mutated", err)
    assert err > 100 * 1e-9  # the tumble's check: 1e-9


def test_the_energy_catches_a_dropped_rotational_apparent_inertia():
    body = """
        SA.rotational_axes = lambda a66: (0.0, 0.0)
    """
    err = _mutated(body, APPARENT, case=TUMBLING_APPARENT, check="conserved_energy")
    print("mutated", err)
    assert err > 100 * 1e-9  # the tumble's check: 1e-9


def test_the_energy_balance_catches_a_dropped_gust_term():
    """∂w/∂t left out of the Kirchhoff force (not of ∂T/∂t): the balance no longer closes."""
    body = """
        real = SA.kirchhoff_from3
        def mutated(v, u, e, omega, a11, a22, a66, d11, d22, d66, dw_dy, dw_dt):
            return real(v, u, e, omega, a11, a22, a66, d11, d22, d66, dw_dy, np.zeros(3))
        SA.kirchhoff_from3 = mutated
    """
    err = _mutated(body, (*SHORT, *GUSTY_INFLATION[3:]))
    print("mutated", err)
    assert err > 100 * 1e-9  # the balance's check: 1e-9
