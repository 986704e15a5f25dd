"""Tests of the Exudyn backends: ``exudyn`` (maximal coordinates, constraint) and ``exudyn-tree``.

The equations each path hands to Exudyn are checked against the hand-derived Lagrange
equations state by state (with MODEL.md §10: during the filling, in a gust, with the elastic
riser); whole runs are checked against ``lagrange`` on short descents through the opening
shock, with exact sample times, the exact stop, the riser drift, the step plan's breakpoints,
the located riser switches, a stiff riser, and failures that must be loud.  The analytic §10
cases run in ``tests/test_extensions.py``; the full descents are left to
``benchmarks/convergence_exudyn.py`` and ``benchmarks/extensions_exudyn.py``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, BackendError, Capability, get_backend
from crosscheck.backends import stepping as S
from crosscheck.backends.exudyn import backend as E
from crosscheck.backends.exudyn import kernels as K
from crosscheck.backends.exudyn import tree as X
from crosscheck.backends.interpolation import quintic_hermite
from crosscheck.backends.lagrange import accelerations as lagrange_accelerations
from crosscheck.backends.lagrange import accelerations_into
from crosscheck.backends.lagrange import riser_force as lagrange_riser_force
from crosscheck.physics import params as P
from crosscheck.physics.deployment import DeploymentState, prepare
from crosscheck.physics.geometry import projectile_state
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.tolerances import BACKEND_CHECKS, EXTENSION_AGREEMENT

from .conftest import MODELS, PAPER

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


# ------------------------------------------------------------------ MODEL.md §10, state by state
EXTENDED = {  # scenario -> (the time after deployment at which to look, s; its overrides)
    "inflation": ("zhu_liu_2009_inflation", lambda p: 0.5 * p[P.FILL_TIME]),  # filling
    "gust": ("zhu_liu_2009_wind", lambda p: p[P.GUST_START] - p[P.DEPLOY_TIME] + 0.3),
    "opening": ("zhu_liu_2009_opening", lambda p: 0.3 * p[P.FILL_TIME]),  # elastic, filling
}


def _extended(case: str):
    """(t, p) of an extended paper scenario at the time its §10 terms act."""
    name, when = EXTENDED[case]
    _, p = prepare(load_scenario(MODELS / f"{name}.toml"))
    return p[P.DEPLOY_TIME] + when(p), p


def elastic_states(n: int, seed: int = 7):
    """(q, q̇) of six coordinates with a stretched or slack riser (d, ḋ last)."""
    for q, dq in random_states(n, seed):
        rng = np.random.default_rng(seed + int(1e3 * abs(q[0])) % 1000)
        yield np.append(q, rng.uniform(0.99, 1.05)), np.append(dq, rng.uniform(-5.0, 5.0))


def _start(q, dq, p, t):
    """A DeploymentState at an arbitrary (q, q̇) of 5 or 6 coordinates."""
    xb, yb, vxb, vyb = projectile_state(q, dq, p)
    d, d_dot = (q[5], dq[5]) if len(q) == 6 else (p[P.LC], 0.0)
    return DeploymentState(
        time=t, q=q[:5], dq=dq[:5], x_b=xb, y_b=yb, vx=vxb, vy=vyb, d=d, d_dot=d_dot, airspeed=1.0
    )


def _exudyn_accelerations(model, t):
    """q̈ = M⁻¹ f of an assembled model at time t (Exudyn's own mass matrix and right-hand side,
    every user function and connector included)."""
    exu = E.import_exudyn()
    ss = E.simulation_settings(exu, exu.DynamicSolverType.RK44)
    ti = ss.timeIntegration
    ti.startTime, ti.endTime, ti.numberOfSteps = t, t + 1.0, 1
    ev = exu.MainSolverExplicit()
    ev.InitializeSolver(model.mbs, ss)
    ev.ComputeMassMatrix(model.mbs)
    ev.ComputeODE2RHS(model.mbs)
    return np.linalg.solve(np.asarray(ev.GetSystemMassMatrix()), np.asarray(ev.GetSystemResidual()))


@pytest.mark.parametrize("case", ["inflation", "gust", "opening"])
def test_extended_body_equations_reproduce_lagrange(case):
    """The two bodies with the user functions (and the spring-damper connector of the elastic
    riser, its law's sign) give lagrange's accelerations during the filling and in a gust:
    the current apparent mass, ∂M/∂t, the wind's terms, all at Exudyn's time t."""
    exu = E.import_exudyn()
    t, p = _extended(case)
    elastic = p[P.ELASTIC] != 0.0
    n = 6 if elastic else 5
    states = elastic_states(6) if elastic else random_states(6, seed=11)
    for q, dq in states:
        y = np.concatenate((q, dq))
        if elastic:
            model = E._BodyModel(exu, _start(q, dq, p, t), p, E.ExudynSettings())
            acc = _exudyn_accelerations(model, t)
        else:  # the constraint: the KKT system of the rigid test, at time t
            acc = _constrained_body_accelerations(t, q, dq, p)
        ddq, _, _ = lagrange_accelerations(t, y, p)
        J, gamma = np.empty((2, n)), np.empty(2)
        accelerations_into(t, y, p, np.empty((n, n)), np.empty(n), J, gamma)
        ab = J @ ddq + gamma  # B's CM acceleration
        assert np.abs(ddq).max() > 1.0
        assert _close(acc[:2], ddq[:2], 1.0) and _close(acc[2], -ddq[2], 1.0)
        assert _close(acc[3:5], ab, 1.0) and _close(-acc[5], ddq[4], 1.0)
        if elastic:  # the sample's tension is the law at its state
            tension, _ = lagrange_riser_force(t, y, p)
            row = model.sample(t, *E._node_state(_start(q, dq, p, t)))
            assert row[model.tension_column] == pytest.approx(tension, rel=1e-9, abs=1e-9)


def _constrained_body_accelerations(t, q, dq, p):
    """Node accelerations of the rigid riser's bodies from the user functions' mass and force
    and the distance constraint (as :func:`test_body_equations_reproduce_lagrange`)."""
    lp, lb = p[P.LP], p[P.LB]
    xb, yb, vxb, vyb = projectile_state(q, dq, p)
    qb = np.array([q[0], q[1], -q[2], xb, yb, -q[4]])
    vb = np.array([dq[0], dq[1], -dq[2], vxb, vyb, -dq[4]])
    mass = np.diag([p[P.MP], p[P.MP], p[P.JP], p[P.MB], p[P.MB], p[P.JB]])
    mass += K.body_apparent_mass(t, qb[1], qb[2], p)
    force = K.body_forces(t, qb, vb, p) + np.array(
        [0, -p[P.MP] * p[P.G], 0, 0, -p[P.MB] * p[P.G], 0]
    )
    e = lambda th: np.array([math.cos(th), math.sin(th)])  # noqa: E731
    n = lambda th: np.array([-math.sin(th), math.cos(th)])  # noqa: E731
    d = (qb[3:5] - lb * e(qb[5])) - (qb[:2] + lp * e(qb[2]))
    dd = (vb[3:5] - lb * vb[5] * n(qb[5])) - (vb[:2] + lp * vb[2] * n(qb[2]))
    g = np.concatenate((-d, [-lp * d @ n(qb[2])], d, [-lb * d @ n(qb[5])]))
    gamma = -dd @ dd - d @ (lb * vb[5] ** 2 * e(qb[5]) + lp * vb[2] ** 2 * e(qb[2]))
    kkt = np.zeros((7, 7))
    kkt[:6, :6], kkt[:6, 6], kkt[6, :6] = mass, g, g
    return np.linalg.solve(kkt, np.concatenate((force, [gamma])))[:6]


@pytest.mark.parametrize("case", ["inflation", "gust", "opening"])
def test_extended_tree_equations_reproduce_lagrange(case):
    """The kinematic tree (with the prismatic joint d of the elastic riser) and the user
    functions give lagrange's q̈ and tension during the filling and in a gust."""
    exu = E.import_exudyn()
    t, p = _extended(case)
    elastic = p[P.ELASTIC] != 0.0
    states = elastic_states(4, seed=5) if elastic else random_states(4, seed=5)
    for q, dq in states:
        y = np.concatenate((q, dq))
        model = X._TreeModel(exu, _start(q, dq, p, t), p)
        acc = _exudyn_accelerations(model, t)
        qt, vt = (np.array(x) for x in X.joint_state(_start(q, dq, p, t), elastic))
        _, ddq_model = X.to_model_coordinates(qt[None], acc[None])
        ddq, _, _ = lagrange_accelerations(t, y, p)
        assert np.abs(ddq).max() > 1.0
        assert _close(ddq_model[0], ddq)
        tension, transverse = K.tree_riser_force(t, qt, vt, acc, p)
        t_ref, _ = lagrange_riser_force(t, y, p)
        assert _close(tension, t_ref, 1.0)
        assert abs(transverse) <= TOL["equations_relative"] * max(1.0, abs(t_ref))


def test_quintic_hermite_is_exact_for_quintics():
    c = np.array([0.3, -1.2, 2.0, 0.7, -0.4, 0.25])
    poly = np.polynomial.Polynomial(c)
    d1, d2 = poly.deriv(), poly.deriv(2)
    t0, h = 0.4, 0.37
    ends = [f(x) for x in (t0, t0 + h) for f in (poly, d1, d2)]
    for tau in (0.0, 0.1, 0.25, h):
        y, v, a = quintic_hermite(tau, h, *ends[:3], *ends[3:])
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


# ------------------------------------------------------------------ MODEL.md §10, short descents
SHORT_EXTENDED = {  # case -> (scenario, overrides): through the opening (or a gust), briefly
    "inflation": ("zhu_liu_2009_inflation", ("simulation.stop_altitude=1400",)),
    "opening": ("zhu_liu_2009_opening", ("simulation.stop_altitude=1400",)),
    "gust": (
        "zhu_liu_2009_wind",
        (
            "simulation.stop_altitude=1300",
            "wind.gust.start_time=61.3",
            "wind.gust.duration=0.4",
        ),
    ),
}
EXTENDED_VARIANTS = [
    (case, name, settings)
    for case in SHORT_EXTENDED
    for name, settings in (("exudyn", ()), ("exudyn-tree", ()))
] + [("opening", "exudyn-tree", (("integrator", "DOPRI5"),))]


def _extended_short(case: str):
    name, overrides = SHORT_EXTENDED[case]
    return load_scenario(MODELS / f"{name}.toml", list(overrides))


@functools.cache
def extended_run(case: str, name: str, settings: tuple = ()):
    return get_backend(name).run(_extended_short(case), **dict(settings))


@functools.cache
def extended_reference(case: str):
    return get_backend("lagrange").run(_extended_short(case), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("case", "name", "settings"), EXTENDED_VARIANTS)
def test_extended_short_descent_agrees_with_lagrange(case, name, settings):
    """Inflation, the elastic riser's snatch, a gust: positions, tension, riser length and the
    snatch and opening loads (on the fine series over the opening) against lagrange."""
    # the output grid: the rows the two tables share (both hold event rows besides)
    tr, ref = extended_run(case, name, settings).on_grid(), extended_reference(case).on_grid()
    n = len(ref.data) - 1
    assert len(tr.data) == len(ref.data) and np.allclose(tr.t[:n], ref.t[:n], rtol=0, atol=1e-12)
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    assert pos.max() < TOL["extended_position_m"]
    peak = ref.meta["events"]["peak_tension"]["tension"]
    assert np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / peak < TOL["extended_tension"]
    assert np.max(np.abs(tr["riser_length"][:n] - ref["riser_length"][:n])) < TOL["riser_length_m"]
    for event in ("snatch_load", "opening_load"):
        if event in ref.meta["events"]:
            a, b = tr.meta["events"][event], ref.meta["events"][event]
            assert abs(a["tension"] - b["tension"]) / peak < TOL["extended_tension"], event
            assert a["t"] == pytest.approx(b["t"], abs=TOL["load_time_s"]), event
    assert tr.meta["invariants"]["energy_residual_relative"] < TOL["extended_energy"]
    assert tr["y_b"][-1] == pytest.approx(ref["y_b"][-1], abs=TOL["stop_altitude_m"])


def test_the_step_plan_ends_steps_on_breakpoints_samples_and_the_fine_series():
    """τ = t_f and a gust's start and end are step ends, no run of equal steps crosses them, and
    the fine series over the opening is on the adaptive backends' grid."""
    for case in ("inflation", "gust"):
        s = _extended_short(case)
        start, p = prepare(s)
        resolution = S.Resolution.of(start.time, p, s.simulation, 2.5e-3, 2.5e-5, 40.0, 9.0)
        plan = S.StepPlan(start.time, s.simulation, resolution, p, adaptive=False)
        breaks = P.time_breakpoints(p)
        assert breaks
        for b in breaks:
            i = int(np.argmin(np.abs(plan.times - b)))
            assert plan.times[i] == b and plan.kinds[i] & S.BREAK
            # a run that starts before the breakpoint ends at it
            starts = np.nonzero(plan.times < b)[0]
            assert all(plan.times[plan.run_end[j]] <= b for j in starts)
        k = np.arange(round(s.simulation.max_time / s.simulation.output_step) + 1)
        samples = start.time + k * s.simulation.output_step
        i = np.searchsorted(plan.times, samples - 1e-9)
        assert np.allclose(plan.times[i], samples, rtol=0, atol=1e-12)
        # steps: equal within an interval, no longer than the resolution
        h = np.diff(plan.times) / plan.steps
        assert np.all(h <= plan._steps_at(plan.times[:-1]) * (1 + 1e-9))
        fine = S.fine_times(start.time, p, s.simulation.max_time)
        if fine is not None:
            merged = plan.kinds & S.FINE != 0
            assert merged.sum() == len(fine)
            assert np.isin(fine, plan.times[merged]).mean() > 0.99  # the rest merged into a mark


@pytest.mark.parametrize("name", ["exudyn", "exudyn-tree"])
def test_the_snatch_switches_are_located_inside_a_step(name):
    """The undamped snatch goes slack at π/ω: the switch is located inside its step (not on a
    step end), reported in riser_switches, and the tension is exactly 0 afterwards."""
    from crosscheck.verification import snatch

    s = load_scenario(MODELS / "verification" / "snatch.toml", ["simulation.max_time=0.02"])
    tr = get_backend(name).run(s)
    an = snatch(s)
    switches = tr.meta["events"]["riser_switches"]
    assert [sw["state"] for sw in switches] == ["slack"]
    t_half = switches[0]["t"] - tr.t[0]
    assert t_half == pytest.approx(an.half_period, rel=TOL[f"{name}_half_period"])
    assert tr.meta["stats"]["riser_switches"] == 1
    grid = (t_half / s.simulation.output_step) % 1.0
    assert 1e-6 < grid < 1 - 1e-6  # between two samples, so located inside a step
    after = tr.t > tr.t[0] + t_half
    assert after.any() and np.all(tr["tension"][after] == 0.0)
    assert np.all(tr["tension"][~after] >= 0.0)


@pytest.mark.parametrize("name", ["exudyn", "exudyn-tree"])
def test_a_stiff_riser_stays_stable_and_accurate(name):
    """k = 1e6 N/m (an axial mode at 414 Hz, snapping slack and taut during the opening):
    stable at the default settings and within the declared tolerance of lagrange."""
    s = load_scenario(
        MODELS / "zhu_liu_2009_opening.toml",
        ["simulation.stop_altitude=1480", "riser.stiffness=1e6"],
    )
    tr = get_backend(name).run(s).on_grid()
    # the output grid: the rows the two tables share
    ref = get_backend("lagrange").run(s, rtol=1e-12, atol=1e-12).on_grid()
    n = len(ref.data) - 1
    peak = ref.meta["events"]["peak_tension"]["tension"]
    assert np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / peak < TOL["stiff_tension"]
    switches, ref_switches = (x.meta["events"]["riser_switches"] for x in (tr, ref))
    assert len(switches) == len(ref_switches) > 0
    for a, b in zip(switches, ref_switches, strict=True):
        assert a["state"] == b["state"]
        assert a["t"] == pytest.approx(b["t"], abs=TOL["switch_time_s"])


def test_a_run_after_a_switch_just_before_a_mark_steps_to_the_mark():
    """A run that starts (after a located switch) closer to the next mark than the clock's
    tolerance but further than half MARK_TOLERANCE of a step from it takes one step to that
    mark, so that the plan's step ends are marks again; nearer, it is on the mark."""
    s = _extended_short("opening")
    start, p = prepare(s)
    resolution = S.Resolution.of(start.time, p, s.simulation, 2.5e-3, 2.5e-5, 40.0, 9.0)
    plan = S.StepPlan(start.time, s.simulation, resolution, p, adaptive=False)
    i = len(plan.times) // 2
    h = (plan.times[i + 1] - plan.times[i]) / plan.steps[i]
    planned = (float(plan.times[plan.run_end[i]]), int(plan.steps[i] * (plan.run_end[i] - i)))
    tol = 10.0 * S.MARK_TOLERANCE * h  # the clock's tolerance, here larger than a mark's
    assert plan.next_run(float(plan.times[i]), tol) == planned
    assert plan.next_run(plan.times[i] - 0.4 * S.MARK_TOLERANCE * h, tol) == planned
    assert plan.next_run(plan.times[i] + 0.4 * S.MARK_TOLERANCE * h, tol) == planned
    assert plan.next_run(plan.times[i] - 0.6 * S.MARK_TOLERANCE * h, tol) == (plan.times[i], 1)


def test_a_very_stiff_riser_switch_next_to_a_mark():
    """k = 1e7 N/m: the riser goes taut at 61.0086894 s, 5.5e-9 s before a fine-series mark
    (less than the clock's tolerance, more than 1e-3 of the 2.7 µs step): the run from the
    switch used to take the plan's steps from that mark, and its first step end missed it.
    The descent runs and agrees with lagrange, switch by switch."""
    base = load_scenario(MODELS / "zhu_liu_2009_opening.toml", ["simulation.stop_altitude=1480"])
    r, k = base.riser, 1e7
    s = base.replace(
        **{"riser.stiffness": k, "riser.damping": r.damping / math.sqrt(r.stiffness) * math.sqrt(k)}
    )
    tr = get_backend("exudyn").run(s).on_grid()
    # the output grid: the rows the two tables share
    ref = get_backend("lagrange").run(s, rtol=1e-12, atol=1e-12).on_grid()
    n = len(ref.data) - 1
    assert len(tr.data) == len(ref.data)
    limits = EXTENSION_AGREEMENT["zhu_liu_2009_opening"]["exudyn"]
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    assert pos.max() < limits["position_m"]
    peak = ref.meta["events"]["peak_tension"]["tension"]
    tension = np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / peak
    assert tension < TOL["very_stiff_tension"]
    switches, ref_switches = (x.meta["events"]["riser_switches"] for x in (tr, ref))
    assert len(switches) == len(ref_switches) > 8  # through the taut switch at 61.0086891 s
    for a, b in zip(switches, ref_switches, strict=True):
        assert a["state"] == b["state"]
        assert a["t"] == pytest.approx(b["t"], abs=TOL["switch_time_s"])


def test_user_functions_get_the_scenario_clock(monkeypatch):
    """Exudyn's time in every user function is the scenario's clock: from t_d on, through the
    filling's end t_d + t_f (a step end), never past the last step."""
    seen = []
    real_f, real_m = X.tree_forces_of, X.tree_apparent_mass

    def forces(t, *args):
        seen.append(t)
        return real_f(t, *args)

    def mass(n, t, *args):
        seen.append(t)
        return real_m(n, t, *args)

    monkeypatch.setattr(X, "tree_forces_of", forces)
    monkeypatch.setattr(X, "tree_apparent_mass", mass)
    s = _extended_short("inflation").replace(**{"simulation.max_time": 0.01})
    start, p = prepare(s)
    tr = get_backend("exudyn-tree").run(s)
    t_f = p[P.DEPLOY_TIME] + p[P.FILL_TIME]
    assert min(seen) == start.time and max(seen) <= tr.t[-1] + 1e-12
    assert np.min(np.abs(np.array(seen) - t_f)) < 1e-12  # a step ends on τ = t_f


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


def test_an_elastic_riser_refuses_the_revolute_link():
    s = _extended_short("opening")
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn").run(s, riser="revolute")
    assert "revolute" in _one_line(exc)


def test_nan_in_the_riser_law_is_a_backend_error(monkeypatch):
    real = E.riser_law
    monkeypatch.setattr(E, "riser_law", lambda dl, rate, p: real(dl, rate, p) * np.nan)
    with pytest.raises(BackendError) as exc:
        get_backend("exudyn").run(_extended_short("opening"))
    assert "NaN" in _one_line(exc) or "not finite" in _one_line(exc)


@pytest.mark.parametrize(
    ("name", "key", "value"),
    [
        ("exudyn", "spectral_radius", 1.0),
        ("exudyn", "riser", "rope"),
        ("exudyn", "step_size", 0.0),
        ("exudyn", "elastic_spectral_radius", 1.5),
        ("exudyn", "opening_step", 0.0),
        ("exudyn", "riser_phase_error", -0.1),
        ("exudyn-tree", "integrator", "Euler"),
        ("exudyn-tree", "step_size", -1e-3),
        ("exudyn-tree", "stability_fraction", 1.0),
        ("exudyn-tree", "riser_steps_per_period", 0.0),
    ],
)
def test_bad_settings_name_the_key(name, key, value, paper_short):
    with pytest.raises(ScenarioError, match=f"solver.{name}.{key}"):
        get_backend(name).settings_for(paper_short, **{key: value})
