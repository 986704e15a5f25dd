"""MODEL.md §10 (inflation, elastic riser, wind) against its analytic cases, for every backend.

The checks come from ``crosscheck.tolerances.EXTENSION_VERIFICATION`` and the capability
flags: a backend that lacks a capability must refuse the scenario with one line, and one
that declares no tolerance for a check is skipped there.  The mutation tests at the end run
the integrator without numba, with one term of the shared physics altered, to show that
these checks fail when a term is missing or has the wrong sign.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.backends.base import required_capabilities
from crosscheck.errors import NotApplicableError
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import EXTENSION_VERIFICATION, extension_tolerance
from crosscheck.verification import galilean_counterpart, opening, rigid_counterpart, snatch

from .conftest import ROOT
from .conftest import VERIFICATION as CASES

BACKENDS = sorted(REGISTRY)


@functools.cache
def scenario(case: str):
    return load_scenario(CASES / f"{case}.toml")


@functools.cache
def run_case(backend: str, case: str, **settings):
    return get_backend(backend).run(scenario(case), **settings)


def _tol(backend, check):
    tol = extension_tolerance(backend, check)
    if tol is None:
        pytest.skip(f"{backend} declares no tolerance for {check}")
    return tol


def _applicable(backend, case):
    s = scenario(case)
    missing = required_capabilities(s) & ~REGISTRY[backend].capabilities
    if missing:
        with pytest.raises(NotApplicableError) as info:
            get_backend(backend).run(s)
        assert "\n" not in str(info.value) and "not applicable" in str(info.value)
        pytest.skip(f"{backend} cannot represent {case} (refused with one line)")


def test_every_backend_has_a_row():
    assert set(EXTENSION_VERIFICATION) == set(REGISTRY)


# ----------------------------------------------------------------------------- inflation
@pytest.mark.parametrize("backend", BACKENDS)
def test_closed_form_opening(backend):
    """k11 = 0: Pflanz's closed form, speed and tension (MODEL.md §10.1)."""
    _applicable(backend, "inflation_closed_form")
    tol_v = _tol(backend, "opening_speed")
    tr = run_case(backend, "inflation_closed_form")
    an = opening(scenario("inflation_closed_form"))
    assert np.max(np.abs(tr["v_b"] / an.speed(tr.t) - 1)) < tol_v
    if Capability.RISER_TENSION in REGISTRY[backend].capabilities:
        ref = an.tension(tr.t)
        assert np.max(np.abs(tr["tension"] - ref)) / ref.max() < _tol(backend, "opening_tension")


@pytest.mark.parametrize("backend", BACKENDS)
def test_quadrature_opening(backend):
    """k11 > 0: the axial apparent mass grows with the canopy (∂M/∂t): the quadrature."""
    _applicable(backend, "inflation_quadrature")
    tol_v = _tol(backend, "quadrature_speed")
    tr = run_case(backend, "inflation_quadrature")
    an = opening(scenario("inflation_quadrature"))
    assert np.max(np.abs(tr["v_b"] / an.speed(tr.t) - 1)) < tol_v
    ref = an.tension(tr.t)
    assert np.max(np.abs(tr["tension"] - ref)) / ref.max() < _tol(backend, "quadrature_tension")


@pytest.mark.parametrize("backend", BACKENDS)
def test_inflation_energy_balance_has_its_sink(backend):
    """The inflation's own sink closes the balance (MODEL.md §10.1)."""
    _applicable(backend, "inflation_quadrature")
    if Capability.ATTITUDE not in REGISTRY[backend].capabilities:
        pytest.skip("no attitude: the point mass's balance has no apparent mass")
    tol = _tol(backend, "quadrature_speed")  # a backend that claims the case closes its balance
    tr = run_case(backend, "inflation_quadrature")
    assert tr.meta["invariants"]["energy_residual_relative"] < max(1e-7, 10 * tol)


# ----------------------------------------------------------------------------- elastic riser
@pytest.mark.parametrize("backend", BACKENDS)
def test_undamped_snatch(backend):
    """T = Δv√(kμ) sin ωτ for half a period, then slack with T = 0 exactly (MODEL.md §10.2)."""
    _applicable(backend, "snatch")
    tol = _tol(backend, "snatch_peak")
    tr = run_case(backend, "snatch")
    an = snatch(scenario("snatch"))
    assert np.max(np.abs(tr["tension"] - an.tension(tr.t))) / an.peak < tol
    assert abs(tr.meta["events"]["snatch_load"]["tension"] / an.peak - 1) < max(tol, 1e-7)
    slack = tr.t > tr.t[0] + an.half_period * (1 + 1e-6)
    assert slack.any() and np.all(tr["tension"][slack] == 0.0)  # not slightly negative
    switches = tr.meta["events"].get("riser_switches")
    if switches is not None:
        first = next(s for s in switches if s["state"] == "slack")
        t_half = first["t"] - tr.t[0]
        assert abs(t_half / an.half_period - 1) < _tol(backend, "snatch_half_period")
    # slack, the bodies close at Δv: d = lc − Δv (τ − π/ω)
    d_ref = scenario("snatch").riser.length - an.dv * (tr.t[slack] - tr.t[0] - an.half_period)
    assert np.max(np.abs(tr["riser_length"][slack] - d_ref)) < 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_stiff_riser_tends_to_the_rigid_one(backend):
    """With the damping ratio fixed, T_elastic → T_rigid as 1/k (four decades)."""
    _applicable(backend, "stiffness_ladder")
    tol = _tol(backend, "ladder_rigid_tension")
    s = scenario("stiffness_ladder")
    rigid = get_backend(backend).run(rigid_counterpart(s)).on_grid()
    mu = s.parachute.mass * s.projectile.mass / (s.parachute.mass + s.projectile.mass)
    errors = []
    for k in (1e3, 1e4, 1e5, 1e6, 1e7):
        omega = math.sqrt(k / mu)
        tr = (
            get_backend(backend)
            .run(s.replace(**{"riser.stiffness": k, "riser.damping": 2 * 0.5 * math.sqrt(k * mu)}))
            .on_grid()
        )  # the output grid, which the rigid run's rows are
        n = min(len(tr), len(rigid)) - 1
        late = tr.t[:n] - tr.t[0] > 10 / (0.5 * omega)
        diff = np.abs(tr["tension"][:n] - rigid["tension"][:n])[late]
        errors.append(diff.max() / rigid["tension"].max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 5), errors  # about 10 per decade: O(1/k)
    assert errors[-1] < tol, errors


def test_a_closing_riser_is_a_backend_error():
    """d → 0 (the bodies close on each other): one line, never a NaN table."""
    from crosscheck.errors import BackendError

    s = scenario("snatch").replace(**{"simulation.max_time": 0.5})
    for backend in BACKENDS:
        if Capability.ELASTIC_RISER not in REGISTRY[backend].capabilities:
            continue
        with pytest.raises(BackendError) as info:
            get_backend(backend).run(s)
        assert "\n" not in str(info.value) and "close on each other" in str(info.value)


# ----------------------------------------------------------------------------- wind
@pytest.mark.parametrize("backend", BACKENDS)
def test_galilean_invariance(backend):
    """A constant wind: relative to the air, the still-air motion (MODEL.md §10.3)."""
    _applicable(backend, "galilean_wind")
    tol = _tol(backend, "galilean_position_m")
    s = scenario("galilean_wind")
    still, w0 = galilean_counterpart(s)
    # the output grid: the rows both tables have (their event rows differ)
    windy = run_case(backend, "galilean_wind").on_grid()
    calm = get_backend(backend).run(still).on_grid()
    n = min(len(windy), len(calm)) - 1
    t = windy.t[:n]
    assert np.allclose(t, calm.t[:n], rtol=0, atol=1e-9)
    dx = windy["x_b"][:n] - (calm["x_b"][:n] + w0 * (t - t[0]))
    dy = windy["y_b"][:n] - calm["y_b"][:n]
    assert np.max(np.hypot(dx, dy)) < tol
    assert np.allclose(windy["wind_x"], w0) and np.allclose(windy["wind_y"], 0.0)
    if Capability.ATTITUDE in REGISTRY[backend].capabilities:
        # the angles of attack are air-relative: the same in both runs
        assert np.max(np.abs(windy["alpha_b"][:n] - calm["alpha_b"][:n])) < 1e-6
    if Capability.RISER_TENSION in REGISTRY[backend].capabilities:
        ten = np.abs(windy["tension"][:n] - calm["tension"][:n]) / calm["tension"].max()
        assert ten.max() < _tol(backend, "galilean_tension")


# ----------------------------------------------------------------------------- mutations
MUTATION = """
import numpy as np
import crosscheck.physics.loads as L
from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario
real = L.kirchhoff_from
def mutated(c, s, vy, ux, uy, dphi, a11, a22, d11, d22, d66, dwx_dy, dwx_dt, dwy_dt):
{body}
L.kirchhoff_from = mutated
s = load_scenario({case!r}, {overrides!r})
tr = get_backend("lagrange").run(s, max_energy_residual=1.0)
{check}
"""
OPENING_CHECK = """
from crosscheck.verification import opening
an = opening(s)
print(np.max(np.abs(tr["v_b"] / an.speed(tr.t) - 1)))
"""
ENERGY_CHECK = """print(tr.meta["invariants"]["energy_residual_relative"])"""


def _mutated(body: str, case: str, check: str, overrides: tuple[str, ...] = ()) -> float:
    code = MUTATION.format(
        body=textwrap.indent(body, "    "), case=str(case), check=check, overrides=list(overrides)
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True, cwd=ROOT
    )
    return float(out.stdout.split()[-1])


@pytest.mark.parametrize("how", ["left out", "wrong sign"])
def test_the_quadrature_case_catches_a_wrong_inflation_force(how):
    factor = 0.0 if how == "left out" else -1.0
    body = (
        f"return real(c, s, vy, ux, uy, dphi, a11, a22, {factor} * d11, {factor} * d22, "
        f"{factor} * d66, dwx_dy, dwx_dt, dwy_dt)"
    )
    err = _mutated(body, CASES / "inflation_quadrature.toml", OPENING_CHECK)
    assert err > 100 * extension_tolerance("lagrange", "quadrature_speed")


def test_the_energy_balance_catches_a_dropped_gust_term():
    """∂w/∂t left out of the Kirchhoff force: the Jacobi-function balance no longer closes."""
    body = "return real(c, s, vy, ux, uy, dphi, a11, a22, d11, d22, d66, dwx_dy, 0.0, 0.0)"
    wind = ROOT / "models" / "zhu_liu_2009_wind.toml"
    short = (
        "simulation.stop_altitude=1300",
        "wind.gust.start_time=61.5",
        "wind.gust.duration=0.5",
    )  # the gust within a short descent
    err = _mutated(body, wind, ENERGY_CHECK, short)
    assert err > 1e-6  # the sound run closes to about 1e-14


def test_the_energy_balance_catches_apparent_mass_on_the_inertial_velocity():
    """The Kirchhoff terms of the inertial velocity v instead of the relative u = v − w."""
    body = textwrap.dedent("""
        import crosscheck.physics.wind as W
        return real(c, s, vy, ux + W_x, uy, dphi, a11, a22, d11, d22, d66, dwx_dy, dwx_dt, dwy_dt)
    """)
    # with a constant wind w0 along x, v = u + (w0, 0)
    body = body.replace("W_x", "12.0").replace("import crosscheck.physics.wind as W\n", "")
    # the first 50 m: the residual peaks in the opening transient (2.0e-5, as to 1300 m)
    err = _mutated(
        body, CASES / "galilean_wind.toml", ENERGY_CHECK, ("simulation.stop_altitude=1450",)
    )
    assert err > 1e-6
