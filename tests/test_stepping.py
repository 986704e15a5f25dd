"""The fixed-step layer of the engines (crosscheck/backends/stepping.py) and its one locator
(crosscheck/locator.py): the step plan, the located events, the step's length from both of
the riser's rates (issue 26 §1, issue 32 item 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.backends import get_backend
from crosscheck.backends import stepping as S
from crosscheck.errors import NotApplicableError
from crosscheck.locator import illinois
from crosscheck.physics import params as P
from crosscheck.physics.deployment import prepare
from crosscheck.physics.riser import axial_frequency, reduced_mass
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import AGREEMENT, EXTENSION_AGREEMENT

from .conftest import MODELS, PAPER

OPENING = MODELS / "zhu_liu_2009_opening.toml"
HEAVY_DAMPER = ["riser.damping=2000", "simulation.max_time=0.3", "simulation.output_step=0.001"]


# ------------------------------------------------------------------------------ the locator
def test_the_locator_brackets_a_crossing_to_its_tolerance_from_either_side():
    root = math.acos(0.3)

    def f(t):
        return math.cos(t) - 0.3

    b = illinois(f, 0.0, 2.0, f(0.0), f(2.0), False, 1e-14)
    assert f(b) <= 0.0 and 0.0 <= b - root <= 1e-14 * 2
    # strict: before is g ≥ 0 (a trial point on g = 0 is before), after g < 0
    b = illinois(f, 0.0, 2.0, f(0.0), f(2.0), True, 1e-14)
    assert f(b) < 0.0 and 0.0 <= b - root <= 1e-14 * 2


def test_the_locator_converges_superlinearly():
    """Illinois's order 3^(1/3) ≈ 1.44: a smooth root to 1e-14 in a dozen evaluations, where
    bisection would take 47."""
    calls = []

    def f(t):
        calls.append(t)
        return 3.0 - math.exp(t)

    b = illinois(f, 0.0, 2.0, f(0.0), f(2.0), False, 1e-14)
    assert b == pytest.approx(math.log(3.0), abs=3e-14)
    assert len(calls) - 2 <= 14


class _Oscillator:
    """A damped oscillator x'' + 2ζωx' + ω²x = 0 stepped by the classical RK4 (a real
    integrator, in the stepping layer's FixedStepEngine protocol), g = x."""

    def __init__(self, omega=3.0, zeta=0.1):
        self.a = np.array([[0.0, 1.0], [-(omega**2), -2.0 * zeta * omega]])
        self.t, self.y, self.steps = 0.0, np.array([1.0, 0.0]), 0

    def snapshot(self):
        return self.t, self.y.copy()

    def restore(self, snap):
        self.t, self.y = snap[0], snap[1].copy()

    def advance(self, h):
        a, y = self.a, self.y
        k1 = a @ y
        k2 = a @ (y + 0.5 * h * k1)
        k3 = a @ (y + 0.5 * h * k2)
        k4 = a @ (y + h * k3)
        self.y = y + h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        self.t += h
        self.steps += 1

    def probe(self):
        return S.Probe(self.t, self.y[0], self.y[1], self.y[0])

    # the table's rows (stepping.RowEngine)
    def resume(self, snap, t):
        self.restore(snap)

    def row(self, t):
        return np.array([t, *self.y])


def _first_zero(h):
    """The located first zero of x(t) of the RK4 oscillator at fixed step h."""
    engine = _Oscillator()
    while True:
        snap = engine.snapshot()
        engine.advance(h)
        if engine.probe().g <= 0.0:
            return S.locate_switch(engine, snap, h, taut=True), engine


def test_a_located_switch_has_the_engines_own_order_not_an_interpolants():
    """The switch is found on fresh steps of the engine's own method from the step's start,
    so its time converges with RK4's fourth order (a linear interpolation of g within the
    step would be second order), and the engine is left on its far side."""
    omega, zeta = 3.0, 0.1
    wd = omega * math.sqrt(1 - zeta**2)
    exact = (math.pi / 2 + math.atan(zeta / math.sqrt(1 - zeta**2))) / wd  # x = 0
    errors = []
    for h in (0.2, 0.1, 0.05):
        t, engine = _first_zero(h)
        assert engine.probe().t == t and engine.probe().g <= 0.0
        errors.append(abs(t - exact))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert min(orders) > 3.5, orders


def test_a_run_that_starts_on_the_switch_gives_its_start():
    engine = _Oscillator()
    engine.y = np.array([0.0, -1.0])  # g = 0 at the start
    snap = engine.snapshot()
    engine.advance(0.1)
    assert S.locate_switch(engine, snap, 0.1, taut=True) == 0.0


def test_the_stop_lands_on_its_level_by_newton_on_the_step():
    engine = _Oscillator(zeta=0.0)
    h = 0.3
    snap = engine.snapshot()
    start = engine.probe()
    engine.advance(h)
    end = engine.probe()
    level = 0.5 * (start.y + end.y)
    iterations = S.land(engine, snap, start, end, level, "test")
    assert abs(engine.probe().y - level) <= S.STOP_TOLERANCE and 1 <= iterations <= 10


def _kept_run(h, t_end, until, spacing, p=None):
    """The RK4 oscillator stepped at h to t_end, its states kept as an engine's are."""
    engine, kept = _Oscillator(), S.Checkpoints(until, spacing, lambda t: h, p)
    states = {}
    for k in range(round(t_end / h) + 1):
        if k:
            engine.advance(h)
        states[engine.t] = engine.y.copy()
        if kept.wants(engine.t):  # a row only where the engines keep one (the first)
            row = engine.row(engine.t) if kept.wants_row() else None
            kept.add(engine.t, engine.snapshot(), row)
    return engine, kept, states


def test_kept_states_give_the_engines_own_state_at_any_time():
    """Issue 30: a row between step ends is one step of the engine's own method from the
    last kept state (not an interpolant), a row at a step end is the run's state, and
    beyond the window the engine is stepped on from a state kept every ``spacing``."""
    h = 0.1
    engine, kept, states = _kept_run(h, 2.0, until=1.0, spacing=0.5)
    assert len(kept.times) == 11 + 2  # every step end to 1.0, then 1.5 and 2.0
    rows = kept.rows_at(engine, 0.95, 0.05)
    assert len(rows) == 20 and rows[-1][0] == 0.95
    assert np.allclose(rows[1:, 0] - rows[:-1, 0], 0.05, rtol=0, atol=1e-15)
    times = sorted(states)
    for row in rows:
        t = row[0]
        before = max(x for x in times if x <= t)
        check = _Oscillator()
        check.t, check.y = before, states[before].copy()
        if t - before > S.ROW_SNAP * h:
            check.advance(t - before)
            assert np.array_equal(row[1:], check.y), t  # the engine's own step, exactly
        else:  # on a step end: that step again, from the state before
            assert row[1:] == pytest.approx(check.y, rel=1e-13, abs=1e-15), t
    omega, zeta = 3.0, 0.1
    wd = omega * math.sqrt(1 - zeta**2)

    def exact(t):
        return math.exp(-zeta * omega * t) * (
            math.cos(wd * t) + zeta * omega / wd * math.sin(wd * t)
        )

    assert max(abs(r[1] - exact(r[0])) for r in rows) < 1e-4  # RK4's error at h = 0.1
    late = kept.row_at(engine, 1.73)  # from the state kept at 1.5, in 3 equal steps
    t_kept = kept.times[-2]  # 1.5, to the clock's rounding
    assert t_kept == pytest.approx(1.5, abs=1e-12)
    check = _Oscillator()
    check.t, check.y = t_kept, states[t_kept].copy()
    for _ in range(3):
        check.advance((1.73 - t_kept) / 3)
    assert late[1:] == pytest.approx(check.y, rel=1e-14)
    run_error = max(abs(states[t][0] - exact(t)) for t in times if 1.6 < t < 1.9)
    assert abs(late[1] - exact(1.73)) < 1.5 * run_error  # as accurate as the run itself
    assert kept.row_at(engine, t_kept)[1:] == pytest.approx(states[t_kept], rel=1e-13)


def test_a_segments_start_holds_from_where_the_physics_takes_it():
    """Two states kept at the end of the filling (the run's end, the next segment's start):
    a row at t_d + t_f is the filling's (where the physics still fills, τ < t_f in floating
    point) and one at the first filled time the next segment's."""
    from crosscheck.physics.inflation import area_fraction, filled_from

    _, p = prepare(load_scenario(OPENING))
    t_d, t_f = p[P.DEPLOY_TIME], p[P.FILL_TIME]
    b, filled = t_d + t_f, filled_from(p)
    assert filled >= b and filled - t_d >= t_f and np.nextafter(filled, -np.inf) - t_d < t_f
    auto = p.copy()
    auto[P.INFLATION_PHASE] = P.AUTO
    assert area_fraction(filled, auto)[1] == 0.0 and area_fraction(b, auto)[1] > 0.0  # here
    h = 1e-3
    kept = S.Checkpoints(math.inf, 1.0, lambda t: h, p)
    engine = _Oscillator()
    before = (b - h, np.array([1.0, 0.0]))
    kept.add(b - h, before, engine.row(b - h))
    engine.restore(before)
    engine.advance(h)  # the run's step to the breakpoint: its end is the left limit
    left = engine.snapshot()
    kept.add(b, left)  # an ordinary step end: no row of its own (as the engines keep it)
    right = (b, np.array([left[1][0], -5.0]))  # the next segment's start: its own row
    kept.add(b, right, np.array([b, *right[1]]))
    assert kept.row_at(engine, b)[1:] == pytest.approx(left[1], rel=1e-12)  # the left limit
    assert kept.row_at(engine, filled)[2] == -5.0  # the right limit


def test_a_linear_crossing_is_the_straight_lines_root():
    assert S.linear_crossing(61.0, 1e-3, 2.0, -6.0) == pytest.approx(61.00025, abs=1e-13)


# ---------------------------------------------------------------------------- the step plan
def test_the_plan_steps_whole_intervals_to_the_clocks_rounding():
    """At t ≈ 93 s an output interval t0 + (j+1)·dt − (t0 + j·dt) is 0.01 + 3e-15 s: it still
    takes its 4 planned steps of 2.5 ms, not 5 (the rounding of the clock, not a longer
    interval)."""
    scenario = load_scenario(PAPER)
    start, p = prepare(scenario)
    plan = S.StepPlan(start.time, scenario.simulation, S.Resolution(coarse=2.5e-3), p, False)
    k = plan.kinds
    whole = (k[:-1] & S.SAMPLE != 0) & (k[1:] & S.SAMPLE != 0) & ((k[:-1] | k[1:]) & S.BREAK == 0)
    assert whole.sum() > 50000 and set(plan.steps[whole].tolist()) == {4}


def test_a_split_plan_keeps_its_steps_and_splits_the_one_a_breakpoint_falls_in():
    scenario = load_scenario(MODELS / "zhu_liu_2009_wind.toml", ["wind.gust.start_time=66.0004"])
    start, p = prepare(scenario)
    plan = S.StepPlan(
        start.time, scenario.simulation, S.Resolution(coarse=1e-3), p, False, split_breakpoints=True
    )
    steps = []
    for step in plan:
        steps.append(step)
        if step.t > 66.01:
            break
    ends = np.array([s.t for s in steps])
    gust = int(np.argmin(np.abs(ends - 66.0004)))
    assert ends[gust] == pytest.approx(66.0004, abs=1e-12) and steps[gust].at_break
    assert steps[gust].dt + steps[gust + 1].dt == pytest.approx(1e-3, rel=1e-9)
    others = [s.dt for i, s in enumerate(steps) if i not in (gust, gust + 1)]
    assert np.allclose(others, 1e-3, rtol=1e-9)
    samples = [s for s in steps if s.sample > 0]
    assert all(s.t == start.time + s.sample * scenario.simulation.output_step for s in samples)


# -------------------------------------------------------------------------- the step's length
def test_rk4s_reach_on_its_axes():
    assert S.RK4.reach(math.pi / 2) == 2.0 * math.sqrt(2.0)
    assert S.RK4.reach(math.pi) == pytest.approx(2.785293563405, rel=1e-9)
    assert S.RK4.reach(2 * math.pi / 3) == pytest.approx(2.6225, rel=1e-3)  # inside the disk


def _rk4_radius(p, h):
    """The spectral radius of RK4's amplification matrix for the riser's axial mode at step
    h: μẍ + cẋ + kx = 0 as a first-order system."""
    mu = reduced_mass(p)
    a = np.array([[0.0, 1.0], [-p[P.RISER_K] / mu, -p[P.RISER_C] / mu]]) * h
    m = np.eye(2) + a + a @ a / 2 + a @ a @ a / 6 + a @ a @ a @ a / 24
    return max(abs(np.linalg.eigvals(m)))


@pytest.mark.parametrize("damping", [0.0, 17.0, 100.0, 2000.0, 2e4])
def test_the_rk4_step_is_stable_for_both_rates_of_the_damped_riser(damping):
    """The chosen step (fraction 1: the limit itself) keeps RK4's amplification of the axial
    mode within the unit circle, whatever the damping; 5 % longer is beyond it once the
    damper sets the limit (above critical damping).  The step follows √(k/μ) undamped and
    c/μ for a heavy damper."""
    _, p = prepare(load_scenario(OPENING, [f"riser.damping={damping}"]))
    h = S.stable_step(p, S.RK4, 1.0)
    assert _rk4_radius(p, h) <= 1.0 + 1e-9
    omega = axial_frequency(p)
    if damping == 0.0:
        assert h == 2.0 * math.sqrt(2.0) / omega
    if damping >= 2000.0:
        assert _rk4_radius(p, 1.05 * h) > 1.0
        assert h * damping / reduced_mass(p) == pytest.approx(2.785, rel=0.01)


def test_semi_implicit_euler_keeps_its_closed_form_limit():
    _, p = prepare(load_scenario(OPENING, ["riser.damping=2000"]))
    zeta = 2000.0 / (2 * math.sqrt(p[P.RISER_K] * reduced_mass(p)))
    h = S.stable_step(p, S.SYMPLECTIC_EULER, 1.0)
    assert h * axial_frequency(p) == pytest.approx(2 * (math.sqrt(1 + zeta**2) - zeta))


# ------------------------------------------------------------- issue 32 item 3: the engines
@pytest.fixture(scope="module")
def heavy_damper_reference():
    return get_backend("lagrange").run(load_scenario(OPENING, HEAVY_DAMPER))


@pytest.mark.parametrize("name", ["mujoco", "exudyn-tree"])
def test_a_heavily_damped_riser_runs_and_agrees_with_lagrange(name, heavy_damper_reference):
    """riser.damping = 2000 on the opening scenario (h·c/μ was 4.5 for mujoco, beyond RK4's
    2.785: "diverged"; exudyn-tree "runaway solution"): the step now follows the damper's
    rate too, the run finishes, and its peak tension (c·Δv at deployment, 20 kN) and B's
    position agree with lagrange within the engine's extension tier."""
    ref = heavy_damper_reference.on_grid()  # the output grid, the rows the engine has
    tr = get_backend(name).run(load_scenario(OPENING, HEAVY_DAMPER)).on_grid()
    tol = EXTENSION_AGREEMENT["zhu_liu_2009_opening"][name]["tension_rel_peak"]
    peak = np.max(ref["tension"])
    assert peak > 1.5e4
    assert abs(np.max(tr["tension"]) - peak) <= tol * peak
    n = min(len(tr), len(ref))
    position = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    assert position.max() <= EXTENSION_AGREEMENT["zhu_liu_2009_opening"][name]["position_m"]


@pytest.mark.parametrize("name", ["mujoco", "exudyn-tree", "pymunk"])
def test_a_riser_beyond_an_explicit_engines_reach_is_refused_in_one_line(name):
    """riser.damping = 1e7 (the schema's maximum) would need steps of 2e-8 s: refused up
    front, naming the damping and the engine's least step."""
    scenario = load_scenario(OPENING, ["riser.damping=1e7", "simulation.max_time=0.05"])
    with pytest.raises(NotApplicableError) as info:
        get_backend(name).run(scenario)
    message = str(info.value)
    assert "\n" not in message and "riser.damping = 1e+07" in message and "1e-06 s" in message


# ----------------------------------------------- a lightly damped riser over many periods
# issue 28: on the opening case with the riser's damping ratio 0.06 (its axial mode rings for
# 2μ/c ≈ 30 ms after each shock, some 240 periods of 10.8 ms in the 2.6 s run) every
# fixed-step engine resolves the mode over the whole taut spell (the opening window and the
# transient after it, stepping.riser_transient_end): the tension over the run within the
# engine's planar tier (tolerances.AGREEMENT), and after the first second, 90 periods in, no
# drift in phase (measured in brackets)
LIGHTLY_DAMPED_RATIO = 0.06
LIGHT_LATE = {
    "exudyn": 1e-5,  # (3.1e-7; over the whole run 1.9e-5)
    "exudyn-tree": 1e-6,  # (2.9e-8; 3.4e-6)
    "mujoco": 1e-6,  # (3.5e-9; 1.6e-5)
    # first order (1.6e-4; 7.0e-4: before issue 28, with the mode resolved over the opening
    # window only, 3.0e-3, beyond its tier)
    "pymunk": 5e-4,
}


@pytest.fixture(scope="module")
def lightly_damped():
    """The opening case with ζ = 0.06, to 2.6 s after deployment, and lagrange's tight run."""
    base = load_scenario(OPENING)
    _, p = prepare(base)
    damping = 2.0 * LIGHTLY_DAMPED_RATIO * math.sqrt(p[P.RISER_K] * reduced_mass(p))
    s = load_scenario(OPENING, [f"riser.damping={damping!r}", "simulation.max_time=2.6"])
    periods = 2.6 * axial_frequency(p) / (2.0 * math.pi)
    assert periods >= 200
    return s, get_backend("lagrange").run(s, rtol=1e-11, atol=1e-11).on_grid()


@pytest.mark.parametrize("name", sorted(LIGHT_LATE))
def test_a_lightly_damped_riser_keeps_its_phase_over_hundreds_of_periods(name, lightly_damped):
    s, ref = lightly_damped
    tr = get_backend(name).run(s).on_grid()
    n = min(len(tr), len(ref)) - 1
    assert np.allclose(tr.t[:n], ref.t[:n], rtol=0, atol=1e-9)
    peak = np.max(ref["tension"])
    error = np.abs(tr["tension"][:n] - ref["tension"][:n]) / peak
    late = ref.t[:n] - ref.t[0] > 1.0
    print(f"{name}: tension {error.max():.2g} of the peak, after 1 s {error[late].max():.2g}")
    assert error.max() <= AGREEMENT[name]["tension_rel_peak"]
    assert error[late].max() <= LIGHT_LATE[name]
