"""Tests of the ``symbolic`` backend: sympy.physics.mechanics against the hand derivation.

``symbolic`` builds its equations from bodies, points, the kinetic energy of the relative
flow and loads; ``lagrange`` codes the derived eq. 12 and the Kirchhoff form of MODEL.md §10
by hand.  Agreement between the two, state by state and over short descents, is a check of
both derivations.  The §10 verification cases (analytic opening, snatch, stiffness ladder,
Galilean wind) and the agreement on the full §10 paper scenarios run for ``symbolic`` in the
shared ``tests/test_extensions.py`` and ``tests/test_agreement.py``.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, BackendError, Capability, get_backend
from crosscheck.backends import symbolic as S
from crosscheck.backends.lagrange import accelerations as lagrange_accelerations
from crosscheck.backends.lagrange import riser_force as lagrange_riser_force
from crosscheck.physics import params as P
from crosscheck.physics.deployment import deployment_state, prepare
from crosscheck.scenario import ScenarioError, load_scenario, parse_override, scenario_from_dict
from crosscheck.tolerances import BACKEND_CHECKS, EXTENSION_VERIFICATION
from crosscheck.verification import opening, snatch

MODELS = Path(__file__).resolve().parents[1] / "models"
PAPER = MODELS / "zhu_liu_2009.toml"
SHORT = ["simulation.stop_altitude=1300"]  # about 1.4 s of descent, through the opening shock
PAST_DESIGN = ["simulation.stop_altitude=990"]  # just past the 1000 m design point
# the paper's blunt body has no lift or moment: this variant exercises Fb ⊥ v and Mb too
LIFTING = ["projectile.lift_slope_per_rad=1.5", "projectile.moment_slope_per_rad=-0.4"]
# the wind scenario's gust moved into the short descent (the paper's starts 5 s after t_d)
SHORT_GUST = ["wind.gust.start_time=61.3", "wind.gust.duration=0.5"]

# 1e6 N/m at the opening scenario's damping ratio, 10 % of critical (μ = mp mb / (mp + mb))
STIFF = ("riser.stiffness=1e6", f"riser.damping={2 * 0.1 * math.sqrt(1e6 * 0.15 * 12 / 12.15)}")

TIGHT = {"rtol": 1e-12, "atol": 1e-12}  # both backends, for trajectory agreement
TOL = BACKEND_CHECKS["symbolic"]  # crosscheck/tolerances.py


@functools.cache
def scenario(name: str, *overrides: str):
    """A scenario of ``models/`` (``all``: the opening case in the wind case's wind, its gust
    during the filling), with ``--set`` overrides."""
    if name == "all":
        data = load_scenario(MODELS / "zhu_liu_2009_opening.toml").to_dict()
        data["wind"] = load_scenario(MODELS / "zhu_liu_2009_wind.toml").to_dict()["wind"]
        data["wind"]["gust"]["start_time"] = 61.0  # the deployment: during the filling
        data["meta"]["name"] = "all_of_section_10"
        return scenario_from_dict(data, "<all>").replace(**dict(map(parse_override, overrides)))
    return load_scenario(MODELS / f"{name}.toml", list(overrides))


@functools.cache
def run(backend: str, name: str, *overrides: str, **settings):
    return get_backend(backend).run(scenario(name, *overrides), **settings)


def random_states(n: int, seed: int = 20090701, elastic: bool = False) -> list[np.ndarray]:
    """(q, q̇) with arbitrary angles and rates, altitudes where the apparent mass matters;
    with the elastic riser's d around lc (taut and slack) and its rate."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        q = np.concatenate(
            ([rng.uniform(-1e3, 1e3), rng.uniform(0.0, 3e3)], rng.uniform(-np.pi, np.pi, 3))
        )
        dq = np.concatenate((rng.uniform(-250.0, 250.0, 2), rng.uniform(-20.0, 20.0, 3)))
        if elastic:
            q, dq = np.append(q, rng.uniform(0.95, 1.05)), np.append(dq, rng.uniform(-10, 10))
        states.append(np.concatenate((q, dq)))
    return states


# configuration -> (scenario, overrides, times after deployment to evaluate at)
CONFIGURATIONS = {
    "paper": ("zhu_liu_2009", (), (0.0,)),
    "lifting": ("zhu_liu_2009", tuple(LIFTING), (0.0,)),
    # during the filling (ȧ ≠ 0) and after it
    "inflation": ("zhu_liu_2009_inflation", (), (1e-3, 2.5e-3, 0.5)),
    "elastic": ("zhu_liu_2009_opening", (), (1e-3, 0.5)),
    # the power profile (∂w/∂y) and inside the gust (∂w/∂t), 5 to 7 s after deployment
    "wind": ("zhu_liu_2009_wind", (), (0.0, 5.3, 6.0, 6.7)),
    "all": ("all", (), (1e-3, 2.5e-3, 0.7)),
}


def _config_states(config):
    name, overrides, taus = CONFIGURATIONS[config]
    start, p = prepare(scenario(name, *overrides))
    elastic = p[P.ELASTIC] != 0.0
    for i, y in enumerate(random_states(24, elastic=elastic)):
        yield start.time + taus[i % len(taus)], y, p


@pytest.mark.parametrize("config", sorted(CONFIGURATIONS))
def test_equations_agree_with_the_hand_derivation(config):
    """q̈ state by state: sympy's derivation against lagrange's eq. 12 and MODEL.md §10's
    Kirchhoff form (inflation's ∂M/∂t, the relative flow's ∂w/∂y and ∂w/∂t, the riser's d)."""
    for t, y, p in _config_states(config):
        eq = S.equations_for(p)
        m, f, force_b = S.mass_matrix_forcing(t, y, p, eq)
        qdd_ref, fbx, fby = lagrange_accelerations(t, y, p)
        assert len(qdd_ref) == eq.n
        assert np.abs(qdd_ref).max() > 1.0  # a state with real dynamics, not a trivial one
        # the kinetic energy's Hessian in q̇ is symmetric positive definite
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0.0
        residual = f - m @ qdd_ref
        assert np.abs(residual).max() <= TOL["forcing_relative"] * max(1.0, np.abs(f).max())
        qdd = np.linalg.solve(m, f)
        err = np.abs(qdd - qdd_ref).max() / max(1.0, np.abs(qdd_ref).max())
        assert err <= TOL["qdd_relative"], (t, y, qdd, qdd_ref)
        assert force_b == pytest.approx((fbx, fby), rel=1e-13, abs=1e-12)


def _worst_mismatch(config, monkeypatch, name, replacement) -> float:
    """The largest relative q̈ difference from lagrange with one input of sympy's equations
    replaced (the numbers only: lagrange and the loads keep the shared physics)."""
    monkeypatch.setattr(S, name, replacement)
    worst = 0.0
    for t, y, p in _config_states(config):
        qdd, _ = S.accelerations(t, y, p)
        ref, _, _ = lagrange_accelerations(t, y, p)
        worst = max(worst, np.abs(qdd - ref).max() / max(1.0, np.abs(ref).max()))
    return worst


def _flow_with(change):
    """``S._flow`` (P's loads, the apparent mass and the wind: the shared numbers that sympy's
    equations take) with its result passed through ``change(loads, am, w)``."""
    real = S._flow

    def flow(t, yp, vxp, vyp, phip, p, windy):
        return change(*real(t, yp, vxp, vyp, phip, p, windy))

    return flow


def _frozen_rates(loads, am, w):
    return loads, (*am[:3], 0.0, 0.0, 0.0), w


def test_the_derived_inflation_terms_are_the_ones_that_count(monkeypatch):
    """Without the rates ȧ the derived ∂M/∂t terms vanish and q̈ leaves lagrange's."""
    assert _worst_mismatch("inflation", monkeypatch, "_flow", _flow_with(_frozen_rates)) > 1e-4


@pytest.mark.parametrize("term", ["dw/dy", "dw/dt", "inertial velocity"])
def test_the_derived_wind_terms_are_the_ones_that_count(term, monkeypatch):
    """∂w/∂y or ∂w/∂t left out, or the apparent mass of the inertial velocity (w = 0 in
    T_a while the aerodynamic loads keep the air-relative one): q̈ leaves lagrange's.

    w enters sympy's equations only through T_a, so these numbers are those of a derivation
    with w independent of y (or of t), or with T_a on v_p instead of u."""

    def mutated(loads, am, w):
        wx, wy, dwx_dy, dwx_dt, dwy_dy, dwy_dt = w
        if term == "dw/dy":
            return loads, am, (wx, wy, 0.0, dwx_dt, dwy_dy, dwy_dt)
        if term == "dw/dt":
            return loads, am, (wx, wy, dwx_dy, 0.0, dwy_dy, 0.0)
        return loads, am, (0.0,) * 6

    assert _worst_mismatch("wind", monkeypatch, "_flow", _flow_with(mutated)) > 1e-6


def test_the_quadrature_opening_fails_without_the_derived_inflation_force(monkeypatch):
    """The analytic opening with k11 > 0 needs the ∂M/∂t force that sympy derived (the
    right-hand side put together in Python, so that the replaced ``_flow`` is the one used)."""
    monkeypatch.setattr(S, "_flow", _flow_with(_frozen_rates))
    composed = functools.partial(S._right_hand_side, compiled=False)
    monkeypatch.setattr(S, "_right_hand_side", composed)
    s = load_scenario(MODELS / "verification" / "inflation_quadrature.toml")
    tr = get_backend("symbolic").run(s, max_energy_residual=1.0)
    err = np.max(np.abs(tr["v_b"] / opening(s).speed(tr.t) - 1))
    assert err > 100 * EXTENSION_VERIFICATION["symbolic"]["quadrature_speed"]


@pytest.mark.parametrize("config", sorted(CONFIGURATIONS))
def test_the_compiled_right_hand_side_is_the_composed_one(config):
    """``eq.derivative`` (one compiled call per evaluation) gives the numbers of its parts
    called one by one from Python, to the last bit."""
    for t, y, p in list(_config_states(config))[:8]:
        eq, c = S.equations_for(p), S.constants(p)
        y = np.append(y, 0.0)  # the work
        compiled, finite = eq.derivative(t, y, p, c)
        composed, finite_too = S.composed_derivative(t, y, p, eq, c)
        assert finite and finite_too
        assert np.array_equal(compiled, composed), config


def test_the_riser_tension_is_derived_as_minus_t_on_d():
    """The force pair ±T·e(φc) at C and A does virtual work −T·δd only; B moves with d
    along e(φc), so M[d, d] = mb."""
    _, p = prepare(scenario("zhu_liu_2009_opening"))
    eq = S.equations_for(p)
    c = S.constants(p)
    am, w = (0.04, 0.01, 1e-4, 2.0, 0.5, 0.01), (3.0, -1.0, 0.01, 0.2, 0.0, 0.1)
    for y in random_states(5, seed=11, elastic=True):
        q, dq = y[:6].copy(), y[6:12].copy()
        loads = (10.0, -20.0, 0.3, -5.0, 7.0, 0.1)
        without, with_t = np.empty(42), np.empty(42)
        eq.mass_forcing(q, dq, (*loads, 0.0), am, w, c, without)
        eq.mass_forcing(q, dq, (*loads, 1.0), am, w, c, with_t)
        np.testing.assert_allclose(with_t[:36], without[:36], rtol=0, atol=0)  # M: no T
        np.testing.assert_allclose(with_t[36:] - without[36:], [0, 0, 0, 0, 0, -1], atol=1e-12)
        assert without[35] == pytest.approx(p[P.MB], rel=1e-14)


def test_mass_matrix_contains_the_current_apparent_mass():
    """M[0:2, 0:2] = (mp + mb)·I + a11·e·eᵀ + a22·n·nᵀ with the current (filling) a11, a22."""
    from crosscheck.physics.apparent_mass import current_apparent_mass

    start, p = prepare(scenario("zhu_liu_2009_inflation"))
    y = random_states(1, seed=7)[0]
    for tau in (0.3 * p[P.FILL_TIME], 0.9 * p[P.FILL_TIME], 2.0 * p[P.FILL_TIME]):
        t = start.time + tau
        m, _, _ = S.mass_matrix_forcing(t, y, p)
        a11, a22, a66, _, _, _ = current_apparent_mass(t, y[1], p)
        assert a11 > 1e-3 * p[P.MP]  # not negligible
        phi = y[2]
        e, n = np.array([np.cos(phi), -np.sin(phi)]), np.array([np.sin(phi), np.cos(phi)])
        expected = (p[P.MP] + p[P.MB]) * np.eye(2) + a11 * np.outer(e, e) + a22 * np.outer(n, n)
        np.testing.assert_allclose(m[:2, :2], expected, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("config", ["paper", "elastic"])
def test_riser_force_agrees_and_the_link_carries_no_transverse_force(config):
    """The rigid riser's tension from B's Newton equation, the elastic riser's law; in both
    the rest of B's equation vanishes (a massless link)."""
    for t, y, p in list(_config_states(config))[:10]:
        tension, transverse = S.riser_force(t, y, p)
        ref_tension, _ = lagrange_riser_force(t, y, p)
        assert tension == pytest.approx(ref_tension, rel=1e-9, abs=1e-9 * abs(ref_tension))
        assert abs(transverse) <= 1e-9 * max(1.0, abs(tension))


def test_the_derivation_is_cached_per_configuration():
    from crosscheck.backends.symbolic_model import equations

    rigid, elastic = equations(False, False), equations(True, False)
    assert equations(False, False) is rigid
    assert (rigid.n, elastic.n, equations(False, True).n, equations(True, True).n) == (5, 6, 5, 6)
    assert (rigid.derive_time > 0.0 or rigid.from_cache) and rigid.compile_time > 0.0


def test_the_derivation_is_kept_for_the_next_process(tmp_path, monkeypatch):
    """The first process derives and stores sympy's expressions, the next one loads them and
    its equations give the same numbers; an unreadable file is derived again and replaced."""
    from crosscheck import _numba_cache
    from crosscheck.backends import symbolic_model as M

    monkeypatch.setattr(_numba_cache, "cache_directory", lambda digest=None: tmp_path)
    rng = np.random.default_rng(3)
    q, dq = rng.normal(size=5), rng.normal(size=5)
    loads, am, w = tuple(rng.normal(size=7)), tuple(rng.uniform(size=6)), (0.0,) * 6
    c = (2.0, 0.1, 3.0, 0.2, 0.5, 1.0, 0.4, 9.81)

    def fresh_process():
        M.equations.cache_clear()
        eq = M.equations(False, False)
        out = np.empty(30)
        eq.mass_forcing(q, dq, loads, am, w, c, out)
        return eq, out.tolist()

    try:
        (first, a), (second, b) = fresh_process(), fresh_process()
        (stored,) = tmp_path.glob("symbolic-rigid-still-sympy*.pickle")
        stored.write_bytes(b"not a pickle")
        third, c_ = fresh_process()
    finally:
        M.equations.cache_clear()
    assert (first.from_cache, second.from_cache, third.from_cache) == (False, True, False)
    assert first.derive_time > 0.0 and second.derive_time == 0.0
    assert a == b == c_  # the same expressions, to the last bit
    assert M._load(stored) is not None  # replaced by the derivation


def _agreement(sym, lag):
    """(position m, tension of the peak, riser length m) over the common output rows."""
    sym, lag = sym.on_grid(), lag.on_grid()  # the rows of the output grid, which both have
    n = min(len(sym), len(lag)) - 1
    np.testing.assert_allclose(sym.t[:n], lag.t[:n], rtol=0, atol=1e-9)
    rows = np.r_[np.arange(n), -1]
    peak = np.max(lag["tension"])
    pos = np.hypot(sym["x_b"][rows] - lag["x_b"][rows], sym["y_b"][rows] - lag["y_b"][rows])
    ten = np.abs(sym["tension"][rows] - lag["tension"][rows]) / peak
    length = np.abs(sym["riser_length"][rows] - lag["riser_length"][rows])
    return float(pos.max()), float(ten.max()), float(length.max())


def test_short_descent_agrees_with_lagrange():
    sym, lag = (
        run("symbolic", "zhu_liu_2009", *SHORT, **TIGHT),
        run("lagrange", "zhu_liu_2009", *SHORT, **TIGHT),
    )
    assert len(sym) > 100
    assert sym.t[-1] == pytest.approx(lag.t[-1], abs=1e-9)
    assert np.max(lag["tension"]) > 10 * (12.0 + 0.15) * 9.80665  # the opening shock is in
    pos, ten, _ = _agreement(sym, lag)
    assert pos <= TOL["position_m"] and ten <= TOL["tension_relative"]
    assert sym.meta["invariants"]["transverse_force_relative"] <= TOL["transverse_relative"]


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("zhu_liu_2009_opening", ()),  # snatch then inflation, on the nylon riser
        ("zhu_liu_2009_opening", STIFF),  # a stiff riser, 100 Hz axial mode
        ("zhu_liu_2009_wind", tuple(SHORT_GUST)),  # the power profile and a gust
        ("all", ()),  # elastic riser, inflation, wind and a gust during the filling
    ],
    ids=["opening", "stiff-opening", "wind-gust", "all"],
)
def test_short_section_10_descents_agree_with_lagrange(name, overrides):
    """Over the short descent, at default settings against a tight lagrange: positions,
    tension, riser length, the snatch and opening loads (on the fine opening series), the
    riser's switches; the energy balance closes (the work is integrated with the state)."""
    sym = run("symbolic", name, *SHORT, *overrides)
    lag = run("lagrange", name, *SHORT, *overrides, **TIGHT)
    pos, ten, length = _agreement(sym, lag)
    assert pos <= TOL["position_m"] and ten <= TOL["tension_relative"]
    assert length <= TOL["riser_length_m"]
    assert sym.meta["invariants"]["energy_residual_relative"] < 1e-9
    assert sym.meta["invariants"]["transverse_force_relative"] <= TOL["transverse_relative"]
    ev, ref = sym.meta["events"], lag.meta["events"]
    peak = ref["peak_tension"]["tension"]
    for key in ("snatch_load", "opening_load", "peak_tension"):
        if key in ref:
            assert abs(ev[key]["tension"] - ref[key]["tension"]) <= TOL["load_relative"] * peak
            assert ev[key]["t"] == pytest.approx(ref[key]["t"], abs=TOL["event_time_s"])
    if "riser_switches" in ref:
        got, want = ev["riser_switches"], ref["riser_switches"]
        assert [s["state"] for s in got] == [s["state"] for s in want]
        for a, b in zip(got, want, strict=True):
            assert a["t"] == pytest.approx(b["t"], abs=TOL["switch_time_s"])
    # one segment per breakpoint and per switch
    p = prepare(scenario(name, *SHORT, *overrides))[1]
    breaks = [b for b in P.time_breakpoints(p) if b < sym.t[-1]]
    assert sym.meta["stats"]["segments"] == 1 + len(breaks) + len(ev.get("riser_switches", []))


def test_stop_state_and_output_grid():
    short = scenario("zhu_liu_2009", *SHORT)
    sym = run("symbolic", "zhu_liu_2009", *SHORT, **TIGHT)
    start = deployment_state(short)
    dt = short.simulation.output_step
    t = sym.t
    assert sym.meta["events"]["stop"]["reached_stop_altitude"]
    assert abs(sym["y_b"][-1] - short.simulation.stop_altitude) <= TOL["stop_altitude_m"]
    assert np.all(sym["y_b"][:-1] > short.simulation.stop_altitude)
    np.testing.assert_array_equal(t[:-1], start.time + np.arange(len(t) - 1) * dt)
    assert 0.0 < t[-1] - t[-2] <= dt
    np.testing.assert_array_equal(sym["x_p"][0], start.q[0])  # the exact deployment state


def test_design_point_event_is_exact():
    sym = run("symbolic", "zhu_liu_2009", *PAST_DESIGN)
    lag = run("lagrange", "zhu_liu_2009", *PAST_DESIGN, **TIGHT)
    ev, ref = sym.meta["events"]["design_altitude"], lag.meta["events"]["design_altitude"]
    assert ev["t"] == pytest.approx(ref["t"], abs=TOL["event_time_s"])
    assert ev["v_b"] == pytest.approx(ref["v_b"], abs=TOL["event_speed"])
    grid = sym.on_grid()  # the event has a row of its own; between two samples of the grid
    i = int(np.argmax(grid["y_b"] <= 1000.0))  # first sample at or below 1000 m
    assert grid.t[i - 1] < ev["t"] <= grid.t[i]
    assert ev["t"] in sym.t  # and its own row in the table


def test_a_closing_riser_is_one_line():
    """The snatch case run on until the slack riser's bodies meet: d → 0 is an event."""
    s = load_scenario(MODELS / "verification" / "snatch.toml", ["simulation.max_time=0.5"])
    with pytest.raises(BackendError) as info:
        get_backend("symbolic").run(s)
    message = str(info.value)
    assert "\n" not in message and message.startswith("symbolic:")
    assert "close on each other" in message
    # slack after half a period π/ω, then closing at Δv until d = 1e-3·lc
    an = snatch(s)
    t_closing = an.half_period + (1 - 1e-3) * s.riser.length / an.dv
    assert float(message.split("t = ")[1].split()[0]) == pytest.approx(t_closing, abs=1e-6)


def test_declared_interface():
    backend = get_backend("symbolic")
    assert REGISTRY["symbolic"] is S.SymbolicBackend
    for flag in (
        Capability.ATTITUDE,
        Capability.RISER_TENSION,
        Capability.APPARENT_MASS_EXACT,
        Capability.TRANSVERSE_FORCE,
        Capability.INFLATION,
        Capability.ELASTIC_RISER,
        Capability.WIND,
    ):
        assert flag in backend.capabilities
    assert backend.capabilities.apparent_mass == "exact"
    assert backend.engine_version().startswith("sympy ")
    defaults = S.SymbolicSettings()
    assert (defaults.rtol, defaults.atol) == (1e-11, 1e-11)


def test_bad_settings_are_scenario_errors():
    short = scenario("zhu_liu_2009", *SHORT)
    with pytest.raises(ScenarioError):
        get_backend("symbolic").run(short, rtol=0.0)
    with pytest.raises(ScenarioError):
        get_backend("symbolic").run(short, tolerance=1e-9)


def test_nan_loads_are_a_backend_error(monkeypatch):
    real = S._projectile

    def nan_loads(*args):
        return (float("nan"),) * 3, real(*args)[1]

    monkeypatch.setattr(S, "_projectile", nan_loads)
    with pytest.raises(BackendError) as info:
        get_backend("symbolic").run(scenario("zhu_liu_2009", *SHORT))
    assert "\n" not in str(info.value) and "symbolic" in str(info.value)


def test_the_compiled_solve_equals_numpys_and_flags_what_it_cannot_solve():
    """S._accelerations solves M·q̈ = f by elimination with partial pivoting, as LAPACK does;
    a singular M or a NaN gives NaN, which the right-hand side reports as a BackendError."""
    rng = np.random.default_rng(5)
    for n in (5, 6) * 50:
        b = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-2, 2, size=n)
        m, f = b @ b.T + 1e-3 * np.eye(n), rng.normal(size=n)  # a mass matrix: SPD
        got = S._accelerations(np.r_[m.ravel(), f], n)
        ref = np.linalg.solve(m, f)
        assert np.abs(got - ref).max() <= 1e-9 * np.abs(ref).max(), n
    assert np.isnan(S._accelerations(np.r_[np.zeros(25), np.ones(5)], 5)).all()
    assert np.isnan(S._accelerations(np.r_[np.eye(5).ravel(), [1.0, np.nan, 0, 0, 0]], 5)).all()


def test_equations_that_cannot_be_written_are_compiled_in_memory(tmp_path):
    """Where the generated module cannot be written (here its directory is a file, which
    even root cannot write into), it is built in memory, uncached, and gives the same
    numbers as the cached one."""
    import sympy as sp

    from crosscheck.backends import symbolic_model as M

    derived = M._load(M._cache_file(False, False, sp.__version__))
    if derived is None:  # no stored derivation in this cache yet
        M.equations(False, False)
        derived = M._load(M._cache_file(False, False, sp.__version__))
    source = M._source(derived, False, False)
    (tmp_path / "file").write_text("")
    module = M._compiled(tmp_path / "file" / "generated.py", source)
    assert module.CACHE is False and not (tmp_path / "file").is_dir()
    q, dq, c = np.linspace(0.1, 0.5, 5), np.linspace(-1.0, 1.0, 5), (1.0,) * M.N_CONSTANTS
    loads, am, w = (1.0,) * 7, (0.1, 0.2, 0.01, 0.0, 0.0, 0.0), (0.0,) * 6
    ours, cached = np.empty(30), np.empty(30)
    module.mass_forcing(q, dq, loads, am, w, c, ours)
    M.equations(False, False).mass_forcing(q, dq, loads, am, w, c, cached)
    assert np.array_equal(ours, cached)
