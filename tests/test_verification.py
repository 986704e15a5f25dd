"""Every backend against the analytic verification cases, with tolerances from one table.

The checks a backend is held to come from ``crosscheck.tolerances.VERIFICATION`` and its
capability flags; no test branches on a backend's name.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import VERIFICATION, verification_tolerance
from crosscheck.verification import free_fall, vertical_descent

from .conftest import VERIFICATION as CASES

BACKENDS = sorted(REGISTRY)


@functools.cache
def run_case(backend: str, case: str):
    return get_backend(backend).run(load_scenario(CASES / f"{case}.toml"))


def _tol(backend, check):
    tol = verification_tolerance(backend, check)
    if tol is None:
        pytest.skip(f"{backend} declares no tolerance for {check}")
    return tol


def test_every_backend_declares_verification_tolerances():
    assert set(VERIFICATION) == set(REGISTRY)


@pytest.mark.parametrize("backend", BACKENDS)
def test_steady_vertical_descent(backend):
    tr = run_case(backend, "steady_descent")
    an = vertical_descent(load_scenario(CASES / "steady_descent.toml"))
    assert np.max(np.abs(tr["v_b"] / an.terminal_speed - 1)) < _tol(backend, "steady_speed")
    assert tr["y_b"][-1] == pytest.approx(0.0, abs=1e-6)
    if Capability.RISER_TENSION in REGISTRY[backend].capabilities:
        t_ref = an.tension(tr.t)
        err = np.max(np.abs(tr["tension"] - t_ref)) / np.max(t_ref)
        assert err < _tol(backend, "steady_tension")


@pytest.mark.parametrize("case", ["vertical_deceleration", "no_apparent_mass"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_vertical_deceleration(backend, case):
    caps = REGISTRY[backend].capabilities
    scenario = load_scenario(CASES / f"{case}.toml")
    has_am = scenario.parachute.apparent_mass.k11 > 0
    if has_am and caps.apparent_mass != "exact":
        pytest.skip(f"{backend}: apparent mass is {caps.apparent_mass}, the answer is exact")
    tr = run_case(backend, case)
    an = vertical_descent(scenario)
    err = np.max(np.abs(tr["v_b"] - an.speed(tr.t)) / an.speed(tr.t))
    assert err < _tol(backend, "descent_speed")
    # the deceleration is large at first: the apparent mass changes the answer measurably
    if has_am:
        no_am = vertical_descent(scenario, with_apparent_mass=False)
        assert np.max(np.abs(no_am.speed(tr.t) - an.speed(tr.t)) / an.speed(tr.t)) > 1e-4
    if Capability.RISER_TENSION in caps:
        t_ref = an.tension(tr.t)
        err = np.max(np.abs(tr["tension"] - t_ref)) / np.max(np.abs(t_ref))
        assert err < _tol(backend, "descent_tension")


@pytest.mark.parametrize("backend", BACKENDS)
def test_free_fall_in_vacuum(backend):
    scenario = load_scenario(CASES / "free_fall_vacuum.toml")
    tr = run_case(backend, "free_fall_vacuum")
    mp, mb = scenario.parachute.mass, scenario.projectile.mass
    x_cm = (mp * tr["x_p"] + mb * tr["x_b"]) / (mp + mb)
    y_cm = (mp * tr["y_p"] + mb * tr["y_b"]) / (mp + mb)
    xb0, yb0 = free_fall(scenario, tr.t)
    start_cm = (
        (mp * tr["x_p"][0] + mb * tr["x_b"][0]) / (mp + mb) - tr["x_b"][0],
        (mp * tr["y_p"][0] + mb * tr["y_b"][0]) / (mp + mb) - tr["y_b"][0],
    )
    err = np.hypot(x_cm - (xb0 + start_cm[0]), y_cm - (yb0 + start_cm[1]))
    assert np.max(err) < _tol(backend, "free_fall_position")
    if "energy" in tr.data:
        energy = tr["energy"]
        assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < _tol(
            backend, "free_fall_energy"
        )
    # the whole descent is there: stop at the ground at the parabola's time
    t_ground = tr.t[0] + (30.0 + np.sqrt(30.0**2 + 2 * 9.80665 * 400.0)) / 9.80665
    assert tr.t[-1] == pytest.approx(t_ground, abs=1e-3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tumbling_with_apparent_mass_conserves_energy_and_momentum(backend):
    """No aerodynamic loads, apparent mass on: the parachute swings through more than a
    radian, and only the conservative apparent-mass terms act.  A wrong sign of the Munk
    moment breaks the energy balance (≈3e-4), one of −φ̇ M_a' v the momentum (≈3e-4)."""
    from crosscheck.physics import params as P
    from crosscheck.verification import momentum_x

    if Capability.ATTITUDE not in REGISTRY[backend].capabilities:
        pytest.skip(f"{backend} has no attitude")
    scenario = load_scenario(CASES / "tumbling_apparent_mass.toml")
    tr = run_case(backend, "tumbling_apparent_mass")
    assert np.ptp(tr["phi_p"]) > 1.0  # the case is not trivial
    energy = tr["energy"]
    err_e = np.max(np.abs(energy - energy[0])) / abs(energy[0])
    assert err_e < _tol(backend, "tumbling_energy")
    px = momentum_x({c: tr[c] for c in tr.data.columns}, P.pack(scenario))
    assert np.max(np.abs(px - px[0])) / abs(px[0]) < _tol(backend, "tumbling_momentum")
