"""Tests of the Exudyn backends: ``exudyn`` (maximal coordinates, constraint) and ``exudyn-tree``.

The equations each path hands to Exudyn are checked against the hand-derived Lagrange
equations state by state; whole runs are checked against ``lagrange`` on a short descent
through the opening shock, with exact sample times, the exact stop, the riser drift, and
failures that must be loud.  The full paper descent is left to
``benchmarks/convergence_exudyn.py``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, BackendError, Capability, get_backend
from crosscheck.backends import exudyn_backend as E
from crosscheck.backends import exudyn_driver as D
from crosscheck.backends import exudyn_kernels as K
from crosscheck.backends import exudyn_tree as X
from crosscheck.backends.lagrange import accelerations as lagrange_accelerations
from crosscheck.backends.lagrange import riser_force as lagrange_riser_force
from crosscheck.physics import params as P
from crosscheck.physics.deployment import DeploymentState
from crosscheck.physics.geometry import projectile_state
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.tolerances import BACKEND_CHECKS

from .conftest import PAPER

TOL = BACKEND_CHECKS["exudyn"]  # crosscheck/tolerances.py
VARIANTS = [
    ("exudyn", ()),
    ("exudyn", (("riser", "revolute"),)),
    ("exudyn-tree", ()),
    ("exudyn-tree", (("integrator", "DOPRI5"),)),
]
IDS = ["distance", "revolute", "tree-RK44", "tree-DOPRI5"]
SHORT = ["simulation.stop_altitude=1300"]


@functools.cache
def run(name: str, settings: tuple, overrides: tuple = tuple(SHORT)):
    return get_backend(name).run(load_scenario(PAPER, list(overrides)), **dict(settings))


@pytest.fixture(scope="module")
def params(paper_short):
    return P.pack(paper_short)


def random_states(n: int, seed: int = 3):
    """(q, q̇) with arbitrary angles and rates at altitudes where the apparent mass matters."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate(
            ([rng.uniform(-1e3, 1e3), rng.uniform(0.0, 3e3)], rng.uniform(-np.pi, np.pi, 3))
        )
        dq = np.concatenate((rng.uniform(-250.0, 250.0, 2), rng.uniform(-20.0, 20.0, 3)))
        yield q, dq


def _close(a, b, scale=1.0):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) <= TOL["equations_relative"] * max(
        scale, float(np.max(np.abs(b)))
    )


# ------------------------------------------------------------------ the equations, state by state
def test_body_equations_reproduce_lagrange(params):
    """Rigid bodies + the user functions' apparent mass and forces + the distance constraint
    give lagrange's q̈ and tension: the Kirchhoff form and its signs (ϑ = −φ) are right."""
    p = params
    lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]
    for q, dq in random_states(20):
        y = np.concatenate((q, dq))
        xb, yb, vxb, vyb = projectile_state(q, dq, p)
        qb = np.array([q[0], q[1], -q[2], xb, yb, -q[4]])  # node coordinates, ϑ ccw
        vb = np.array([dq[0], dq[1], -dq[2], vxb, vyb, -dq[4]])
        mass = np.diag([p[P.MP], p[P.MP], p[P.JP], p[P.MB], p[P.MB], p[P.JB]])
        mass += K.body_apparent_mass(0.0, qb[1], qb[2], p)
        force = K.body_forces(0.0, qb, vb, p) + np.array(
            [0, -p[P.MP] * p[P.G], 0, 0, -p[P.MB] * p[P.G], 0]
        )
        # the constraint ½(|d|² − lc²) = 0, d = A − C, at acceleration level
        e = lambda th: np.array([math.cos(th), math.sin(th)])  # noqa: E731
        n = lambda th: np.array([-math.sin(th), math.cos(th)])  # noqa: E731
        c = qb[:2] + lp * e(qb[2])
        a = qb[3:5] - lb * e(qb[5])
        d = a - c
        dd = (vb[3:5] - lb * vb[5] * n(qb[5])) - (vb[:2] + lp * vb[2] * n(qb[2]))
        assert abs(np.hypot(*d) - lc) < 1e-12
        g = np.concatenate((-d, [-lp * d @ n(qb[2])], d, [-lb * d @ n(qb[5])]))
        gamma = -dd @ dd - d @ (lb * vb[5] ** 2 * e(qb[5]) + lp * vb[2] ** 2 * e(qb[2]))
        kkt = np.zeros((7, 7))
        kkt[:6, :6], kkt[:6, 6], kkt[6, :6] = mass, g, g
        # M a + ∇g μ = F: the riser's force on B is −μ d = −T e_c, so T = μ |d| = μ lc
        sol = np.linalg.solve(kkt, np.concatenate((force, [gamma])))
        acc, mu = sol[:6], sol[6]
        ddq, _, _ = lagrange_accelerations(0.0, y, p)
        assert np.abs(ddq).max() > 1.0  # a state with real dynamics
        assert _close(acc[:2], ddq[:2], 1.0)
        assert _close(acc[2], -ddq[2], 1.0)
        assert _close(-acc[5], ddq[4], 1.0)
        tension, _ = lagrange_riser_force(0.0, y, p)
        assert _close(mu * lc, tension, 1.0)


def test_tree_equations_reproduce_lagrange(params):
    """Exudyn's kinematic tree plus the user functions give lagrange's q̈, tension and a zero
    transverse force at arbitrary states."""
    exu = E.import_exudyn()
    p = params
    for q, dq in random_states(8, seed=5):
        y = np.concatenate((q, dq))
        start = DeploymentState(
            time=0.0,
            q=q,
            dq=dq,
            x_b=0.0,
            y_b=0.0,
            vx=0.0,
            vy=0.0,
            d=p[P.LC],
            d_dot=0.0,
            airspeed=1.0,
        )
        model = X._TreeModel(exu, start, p)
        ss = E.simulation_settings(exu, exu.DynamicSolverType.RK44)
        ss.timeIntegration.endTime, ss.timeIntegration.numberOfSteps = 1.0, 1
        model.start_evaluator(exu, ss)
        acc = model.accelerations()
        qt = np.asarray(model.mbs.systemData.GetODE2Coordinates())
        vt = np.asarray(model.mbs.systemData.GetODE2Coordinates_t())
        _, ddq_model = X.to_model_coordinates(qt[None], acc[None])
        ddq, _, _ = lagrange_accelerations(0.0, y, p)
        assert np.abs(ddq).max() > 1.0
        assert _close(ddq_model[0], ddq)
        tension, transverse = K.tree_riser_force(0.0, qt, vt, acc, p)
        t_ref, _ = lagrange_riser_force(0.0, y, p)
        assert _close(tension, t_ref)
        assert abs(transverse) <= TOL["equations_relative"] * max(1.0, abs(t_ref))


def test_quintic_hermite_is_exact_for_quintics():
    c = np.array([0.3, -1.2, 2.0, 0.7, -0.4, 0.25])
    poly = np.polynomial.Polynomial(c)
    d1, d2 = poly.deriv(), poly.deriv(2)
    t0, h = 0.4, 0.37
    ends = [f(x) for x in (t0, t0 + h) for f in (poly, d1, d2)]
    for tau in (0.0, 0.1, 0.25, h):
        y, v, a = D.quintic_hermite(tau, h, *ends[:3], *ends[3:])
        assert (y, v, a) == pytest.approx((poly(t0 + tau), d1(t0 + tau), d2(t0 + tau)), abs=1e-12)


# ------------------------------------------------------------------ whole runs, short descent
@pytest.mark.parametrize(("name", "settings"), VARIANTS, ids=IDS)
def test_short_descent_agrees_with_lagrange(name, settings, lagrange_paper_short):
    tr, ref = run(name, settings), lagrange_paper_short
    assert len(tr.data) == len(ref.data) > 100
    pos = np.hypot(tr["x_b"] - ref["x_b"], tr["y_b"] - ref["y_b"])
    assert np.max(pos) < TOL["position_m"]
    peak = np.max(ref["tension"])
    assert np.max(np.abs(tr["tension"] - ref["tension"])) / peak < TOL["tension_rel_peak"]
    # the opening shock is in there: the tension falls to a third of its peak
    assert ref["tension"][-1] < peak / 3 and np.all(tr["tension"] > 0)
    assert tr.meta["events"]["peak_tension"]["tension"] == pytest.approx(
        peak, rel=TOL["tension_rel_peak"]
    )


@pytest.mark.parametrize(("name", "settings"), VARIANTS, ids=IDS)
def test_samples_at_exact_times_and_exact_stop(name, settings, paper_short, lagrange_paper_short):
    tr = run(name, settings)
    t, dt = tr.t, paper_short.simulation.output_step
    k = np.arange(len(t) - 1)
    assert np.max(np.abs(t[:-1] - (t[0] + k * dt))) <= TOL["sample_time_s"]
    assert t[-2] < t[-1] <= t[-2] + dt
    assert tr["y_b"][-1] == pytest.approx(1300.0, abs=TOL["stop_altitude_m"])
    assert tr["y_b"][-2] > 1300.0
    assert t[-1] == pytest.approx(lagrange_paper_short.t[-1], abs=TOL["stop_time_s"])
    assert tr.meta["events"]["stop"]["reached_stop_altitude"] is True
    assert tr.meta["wall_time"] > 0 and tr.meta["engine"].startswith("exudyn ")


@pytest.mark.parametrize(("name", "settings"), VARIANTS[:2], ids=IDS[:2])
def test_riser_drift_is_reported_and_small(name, settings):
    assert Capability.CONSTRAINT_DRIFT in REGISTRY[name].capabilities
    tr = run(name, settings)
    drift = np.abs(tr["riser_drift"])
    assert np.isfinite(drift).all() and drift.max() < TOL["drift_m"]
    assert tr.meta["invariants"]["riser_drift_max_m"] == pytest.approx(drift.max())


def test_tree_reports_a_vanishing_transverse_force():
    tr = run("exudyn-tree", ())
    assert tr.meta["invariants"]["transverse_force_relative"] < TOL["equations_relative"]


@pytest.mark.parametrize("name", ["exudyn", "exudyn-tree"])
def test_design_point_crossing_agrees_with_lagrange(name):
    past = ("simulation.stop_altitude=990",)
    tr = run(name, (), past)
    ref = get_backend("lagrange").run(load_scenario(PAPER, list(past)), rtol=1e-12, atol=1e-12)
    ev, ev_ref = tr.meta["events"]["design_altitude"], ref.meta["events"]["design_altitude"]
    assert ev["t"] == pytest.approx(ev_ref["t"], abs=TOL["design_time_s"])
    assert ev["v_b"] == pytest.approx(ev_ref["v_b"], abs=TOL["design_speed"])


@pytest.mark.parametrize(("name", "settings"), VARIANTS[::2], ids=IDS[::2])
def test_max_time_ends_exactly_on_time(name, settings):
    tr = run(name, settings, ("simulation.max_time=0.555",))
    assert tr.t[-1] == pytest.approx(tr.t[0] + 0.555, abs=1e-12)
    assert tr.t[-2] == pytest.approx(tr.t[0] + 0.55, abs=1e-12)
    assert tr.meta["events"]["stop"]["reached_stop_altitude"] is False
    assert any("max_time" in w for w in tr.meta["warnings"])


# ------------------------------------------------------------------ failures are loud
def _one_line(exc_info) -> str:
    text = str(exc_info.value)
    assert "\n" not in text
    return text


def test_newton_failure_is_a_backend_error(paper_short):
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn").run(paper_short, step_size=0.01)
    assert "Newton" in _one_line(exc)


def test_explicit_instability_is_a_backend_error(paper_short):
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn-tree").run(paper_short, step_size=5e-3)
    assert "energy" in _one_line(exc) or "runaway" in _one_line(exc)


def test_nan_in_the_loads_is_a_backend_error(paper_short, monkeypatch):
    real = E.body_forces_of

    def poisoned(*args):
        f = real(*args)
        return f * np.nan if args[5] < 1400.0 else f  # B below 1400 m

    monkeypatch.setattr(E, "body_forces_of", poisoned)
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn").run(paper_short)
    assert "NaN" in _one_line(exc) or "not finite" in _one_line(exc)


def test_runaway_drift_is_a_backend_error(paper_short):
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn").run(paper_short, max_drift=1e-15)
    assert "drift" in _one_line(exc)


@pytest.mark.parametrize(
    ("name", "key", "value"),
    [
        ("exudyn", "spectral_radius", 1.0),
        ("exudyn", "riser", "rope"),
        ("exudyn", "step_size", 0.0),
        ("exudyn-tree", "integrator", "Euler"),
        ("exudyn-tree", "step_size", -1e-3),
    ],
)
def test_bad_settings_name_the_key(name, key, value, paper_short):
    with pytest.raises(ScenarioError, match=f"solver.{name}.{key}"):
        get_backend(name).settings_for(paper_short, **{key: value})
