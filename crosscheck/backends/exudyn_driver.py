"""The driver shared by ``exudyn`` and ``exudyn-tree``: one Exudyn system stepped to the stop.

It steps an assembled Exudyn model in chunks of whole steps, so that every output sample is
a step end (Exudyn's sensors write at the first step at or after each period, so no sensor
row is ever used), places the last step exactly on ``stop_altitude`` (the crossing step is
redone from its start with its length solved for), and turns NaN, a Newton failure, runaway
drift or energy, or an energy-balance residual past its limit into a one-line
:class:`~crosscheck.backends.base.BackendError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import params as P
from .base import BackendError

STOP_TOLERANCE = 1e-9  # m: the last row's B altitude against stop_altitude


def import_exudyn():
    """The exudyn module (imported on first use: it is heavy)."""
    import exudyn

    return exudyn


def engine_version() -> str:
    return f"exudyn {import_exudyn().__version__}"


def steps_per_output(step_size: float, output_step: float) -> int:
    """The smallest k with output_step / k ≤ step_size."""
    return max(1, math.ceil(output_step / step_size * (1.0 - 1e-12)))


def kinetic_energy_ceiling(start, p: np.ndarray, scenario) -> float:
    """A bound no physical descent reaches, J: twice the deployment kinetic energy plus the
    whole potential energy down to the stop altitude.  Aerodynamic loads only take energy out
    (the apparent-mass weight and the frozen-density work are orders of magnitude smaller)."""
    m = p[P.MP] + p[P.MB]
    kinetic = 0.5 * m * (start.vx**2 + start.vy**2)
    drop = max(start.q[1], start.y_b) - scenario.simulation.stop_altitude
    return 2.0 * (kinetic + m * p[P.G] * drop) + 1.0


@dataclass(frozen=True)
class Limits:
    """What counts as a runaway solution: checked after every step."""

    max_kinetic: float  # J
    max_drift: float = math.inf  # m, |A − C| − lc


@dataclass
class Descent:
    """Samples of one descent: ``rows`` has the time first, then the model's sample columns."""

    rows: np.ndarray
    reached_stop: bool
    stats: dict
    events: dict


class _Quiet:
    """Silence Exudyn's console output (its failure hints): our errors are one line."""

    def __init__(self, exu):
        self.config = exu.config

    def __enter__(self):
        self.saved = self.config.printToConsole
        self.config.printToConsole = False

    def __exit__(self, *exc):
        self.config.printToConsole = self.saved


def simulation_settings(exu, solver_type):
    """Settings common to both Exudyn backends: fixed steps, no files, no step adaptation
    (a reduced step would move samples off their times; a Newton failure is an error)."""
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.solverType = solver_type
    ti.verboseMode = 0
    ti.stepInformation = 0
    ti.adaptiveStep = False
    ti.automaticStepSize = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 1e30
    ss.show.statistics = False
    return ss


def _hermite_root(y0, v0, y1, v1, h, level):
    """τ ∈ [0, h] where the cubic Hermite interpolant of (y, ẏ) on a step reaches ``level``."""
    tau = h * (y0 - level) / (y0 - y1) if y0 != y1 else 0.5 * h
    for _ in range(20):
        s = tau / h
        y = (
            (2 * s**3 - 3 * s**2 + 1) * y0
            + (s**3 - 2 * s**2 + s) * h * v0
            + (3 * s**2 - 2 * s**3) * y1
            + (s**3 - s**2) * h * v1
        )
        dy = (
            (6 * s**2 - 6 * s) * y0
            + (3 * s**2 - 4 * s + 1) * h * v0
            + (6 * s - 6 * s**2) * y1
            + (3 * s**2 - 2 * s) * h * v1
        ) / h
        if dy == 0.0:
            break
        step = (y - level) / dy
        tau = min(max(tau - step, 0.0), h)
        if abs(step) < 1e-15 * h:
            break
    return tau


def quintic_hermite(tau: float, h: float, y0, v0, a0, y1, v1, a1):
    """(y, ẏ, ÿ) at τ ∈ [0, h] of the quintic matching value, rate and acceleration at both ends.

    Errors O(h⁶), O(h⁵), O(h⁴): below those of the integrators it serves (DOPRI5).
    """
    s = tau / h
    s2, s3, s4, s5 = s * s, s**3, s**4, s**5
    b = (
        1 - 10 * s3 + 15 * s4 - 6 * s5,
        s - 6 * s3 + 8 * s4 - 3 * s5,
        0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
        10 * s3 - 15 * s4 + 6 * s5,
        -4 * s3 + 7 * s4 - 3 * s5,
        0.5 * s3 - s4 + 0.5 * s5,
    )
    d1 = (
        -30 * s2 + 60 * s3 - 30 * s4,
        1 - 18 * s2 + 32 * s3 - 15 * s4,
        s - 4.5 * s2 + 6 * s3 - 2.5 * s4,
        30 * s2 - 60 * s3 + 30 * s4,
        -12 * s2 + 28 * s3 - 15 * s4,
        1.5 * s2 - 4 * s3 + 2.5 * s4,
    )
    d2 = (
        -60 * s + 180 * s2 - 120 * s3,
        -36 * s + 96 * s2 - 60 * s3,
        1 - 9 * s + 18 * s2 - 10 * s3,
        60 * s - 180 * s2 + 120 * s3,
        -24 * s + 84 * s2 - 60 * s3,
        3 * s - 12 * s2 + 10 * s3,
    )
    terms = (y0, h * v0, h * h * a0, y1, h * v1, h * h * a1)
    y = sum(c * x for c, x in zip(b, terms, strict=True))
    v = sum(c * x for c, x in zip(d1, terms, strict=True)) / h
    a = sum(c * x for c, x in zip(d2, terms, strict=True)) / (h * h)
    return y, v, a


@dataclass(slots=True)
class _Step:
    """A step end as the driver keeps it."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray | None
    y: float  # B's CM altitude, m
    vy: float  # its rate, m/s
    speed: float  # B's CM speed, m/s


def descend(
    name: str,
    model,
    exu,
    ss,
    solver_class,
    t0: float,
    simulation,
    step_size: float,
    limits: Limits,
    adaptive: bool = False,
) -> Descent:
    """Run ``model`` from ``t0`` to the stop altitude or ``max_time``, sampling every output step.

    ``model`` has ``mbs``, ``probe(q, v) -> (y_b, ẏ_b, v_b, kinetic energy, drift, finite)``,
    ``sample(q, v) -> row`` (reads what else it needs from the current state) and, for
    ``adaptive`` step sizes, ``sample_state(t, q, v, a) -> row``.

    Fixed steps: the step is output_step / k, so every sample is a step end; a step end that
    misses its sample time (by more than 10⁻³ of a step) is an error.  Adaptive steps (DOPRI5):
    a sample inside a step is the quintic Hermite interpolant of its two ends.  The stop is
    exact: the crossing step is repeated from its start with the length τ found by Newton's
    method on y_b(τ) = stop.  NaN, a failed solver, a runaway kinetic energy or riser drift
    raise :class:`BackendError`; so does a run that never reached its first step.
    """
    mbs, sd = model.mbs, model.mbs.systemData
    dt = simulation.output_step
    k_out = steps_per_output(step_size, dt)
    h = step_size if adaptive else dt / k_out
    n_steps = max(1, math.floor(simulation.max_time / h * (1.0 + 1e-12)))
    ti = ss.timeIntegration
    ti.startTime, ti.endTime, ti.numberOfSteps = t0, t0 + n_steps * h, n_steps
    ti.automaticStepSize = adaptive
    stop, design = simulation.stop_altitude, P.DESIGN_POINT_ALTITUDE
    # a fixed step's end is its sample (Exudyn's clock is off by rounding only); an adaptive
    # step's end counts as a sample only where it lands on it, else the sample is interpolated
    tol_t = 1e-10 * max(1.0, abs(t0)) if adaptive else 1e-3 * h
    rows: list[np.ndarray] = []
    st = {
        "next": 0,
        "prev": None,
        "fail": None,
        "cross": None,
        "design": None,
        "steps": 0,
        "offset": 0.0,
        "drift": 0.0,
    }

    def emit_between(a: _Step, b: _Step, t_until: float) -> None:
        """Interpolated samples strictly inside (a.t, t_until)."""
        while True:
            tk = t0 + st["next"] * dt
            if tk >= t_until - tol_t:
                return
            tau, span = tk - a.t, b.t - a.t
            q, v, acc = quintic_hermite(tau, span, a.q, a.v, a.a, b.q, b.v, b.a)
            rows.append(np.concatenate(([tk], model.sample_state(tk, q, v, acc))))
            st["next"] += 1

    def post(mbs_, t):
        # called after every step: keep it lean (it runs as often as the user functions)
        q, v = sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t()
        y, vy, speed, kinetic, drift, finite = model.probe(q, v)
        if not finite:
            st["fail"] = (t, "NaN: the state is not finite (the solution diverged)")
        elif kinetic > limits.max_kinetic:
            st["fail"] = (
                t,
                f"runaway solution: kinetic energy {kinetic:.3g} J exceeds "
                f"{limits.max_kinetic:.3g} J (step too large?)",
            )
        elif abs(drift) > limits.max_drift:
            st["fail"] = (t, f"riser drift {drift:.3g} m exceeds max_drift {limits.max_drift:g} m")
        if st["fail"]:
            return False
        if abs(drift) > st["drift"]:
            st["drift"] = abs(drift)
        here = _Step(t, q, v, sd.GetODE2Coordinates_tt() if adaptive else None, y, vy, speed)
        prev = st["prev"]
        if prev is not None:
            if t <= prev.t:
                return True
            st["steps"] += 1
            if y <= stop:
                st["cross"] = here
                return False
            if st["design"] is None and prev.y > design >= y:
                tau = _hermite_root(prev.y, prev.vy, y, vy, t - prev.t, design)
                w = tau / (t - prev.t)
                st["design"] = {"t": prev.t + tau, "v_b": (1 - w) * prev.speed + w * speed}
            if adaptive:
                emit_between(prev, here, t)
        t_next = t0 + st["next"] * dt
        if abs(t - t_next) <= tol_t:
            st["offset"] = max(st["offset"], abs(t - t_next))
            rows.append(np.concatenate(((t_next,), model.sample(t_next, q, v))))
            st["next"] += 1
        st["prev"] = here
        return True

    stats = {"step_size": h, "adaptive": adaptive}
    with _Quiet(exu):
        mbs.SetPostStepUserFunction(post)
        solver = solver_class()
        why = ""
        try:
            ok = solver.SolveSystem(mbs, ss)
        except Exception as err:  # noqa: BLE001 - Exudyn raises several types
            ok, why = False, (str(err).strip().splitlines() or [""])[-1]
        finally:
            mbs.SetPostStepUserFunction(0)
        stats.update(_solver_stats(solver))
        if st["fail"]:
            t, problem = st["fail"]
            raise BackendError(f"{name}: {problem} at t = {t:.6g} s")
        if not ok and st["cross"] is None:
            reason = _failure_reason(solver, why, mbs)
            hint = " (try a smaller step_size)" if reason.startswith("Newton") else ""
            raise BackendError(
                f"{name}: {reason} at t = {solver.it.currentTime:.6g} s with step {h:.3g} s{hint}"
            )
        if st["prev"] is None or not rows or rows[0][0] != t0:
            raise BackendError(f"{name}: no sample at the deployment time {t0:.6g} s")
        last = st["prev"]
        expected = math.floor((last.t - t0) / dt + 1e-6) + 1
        if len(rows) != expected:
            raise BackendError(
                f"{name}: {len(rows)} samples up to t = {last.t:.6g} s, expected "
                f"{expected}: a step end missed its sample time"
            )
        t_max = t0 + simulation.max_time
        if st["cross"] is None and last.t < t_max - tol_t:
            # the remainder of max_time, shorter than a step
            extra = _step_from(model, exu, ss, solver_class, last, t_max - last.t, name)
            if extra.y <= stop:
                st["cross"] = extra
            else:
                if adaptive:
                    emit_between(last, extra, extra.t)
                last = extra
        reached = st["cross"] is not None
        if reached:
            final, iterations = _stop_step(
                model, exu, ss, solver_class, last, st["cross"], stop, name
            )
            stats["stop_iterations"] = iterations
            if adaptive:
                emit_between(last, final, final.t)
        else:
            final = last
        k = round((final.t - t0) / dt)
        on_sample = k == st["next"] and abs(final.t - t0 - k * dt) <= tol_t
        if on_sample or abs(rows[-1][0] - final.t) > tol_t:
            rows.append(
                np.concatenate(
                    (
                        [t0 + k * dt if on_sample else final.t],
                        model.sample(final.t, final.q, final.v),
                    )
                )
            )
    stats.update(steps=st["steps"], max_sample_time_offset=st["offset"], max_step_drift=st["drift"])
    events = {"design_altitude": st["design"]} if st["design"] else {}
    return Descent(rows=np.array(rows), reached_stop=reached, stats=stats, events=events)


def _failure_reason(solver, why: str, mbs=None) -> str:
    """One line on why an Exudyn solve failed, NaN first (it also makes Newton fail)."""
    conv = solver.conv
    state_finite = True
    if mbs is not None:
        sd = mbs.systemData
        state_finite = all(
            np.isfinite(np.asarray(x)).all()
            for x in (
                sd.GetODE2Coordinates(),
                sd.GetODE2Coordinates_t(),
                sd.GetODE2Coordinates_tt(),
            )
        )
    if not state_finite or not math.isfinite(getattr(conv, "residual", 0.0)):
        return "NaN: the state or the residual is not finite (the loads or the solution)"
    if getattr(conv, "linearSolverFailed", False):
        return "the linear solver failed (singular system)"
    if getattr(conv, "massMatrixNotInvertible", False):
        return "the mass matrix is not invertible"
    if solver.it.newtonStepsCount and not getattr(conv, "newtonConverged", True):
        return "Newton's method did not converge"
    return f"the solver failed{': ' + why if why else ''}"


def _solver_stats(solver) -> dict:
    it = solver.it
    out = {"solver_steps": int(it.currentStepIndex)}
    if it.newtonStepsCount:
        out.update(newton_iterations=int(it.newtonStepsCount), jacobians=int(it.newtonJacobiCount))
    if it.rejectedAutomaticStepSizeSteps:
        out["rejected_steps"] = int(it.rejectedAutomaticStepSizeSteps)
    return out


def _step_from(model, exu, ss, solver_class, prev: _Step, tau: float, name: str) -> _Step:
    """One step of length τ from the state ``prev`` (a fresh start of the solver there)."""
    sd, cfg = model.mbs.systemData, exu.ConfigurationType.Initial
    ti = ss.timeIntegration
    ti.automaticStepSize = False
    sd.SetODE2Coordinates(prev.q, configuration=cfg)
    sd.SetODE2Coordinates_t(prev.v, configuration=cfg)
    ti.startTime, ti.endTime, ti.numberOfSteps = prev.t, prev.t + tau, 1
    solver = solver_class()
    try:
        ok = solver.SolveSystem(model.mbs, ss)
    except Exception:  # noqa: BLE001 - Exudyn raises several types
        ok = False
    q = np.asarray(sd.GetODE2Coordinates())
    v = np.asarray(sd.GetODE2Coordinates_t())
    if not ok or not (np.isfinite(q).all() and np.isfinite(v).all()):
        raise BackendError(
            f"{name}: {_failure_reason(solver, '', model.mbs)} in the step of "
            f"{tau:.3g} s from t = {prev.t:.6g} s"
        )
    y, vy, speed = model.probe(q, v)[:3]
    return _Step(prev.t + tau, q, v, np.asarray(sd.GetODE2Coordinates_tt()), y, vy, speed)


def _stop_step(
    model, exu, ss, solver_class, prev: _Step, cross: _Step, stop: float, name: str
) -> tuple[_Step, int]:
    """The stop state: the crossing step repeated from its start with length τ, y_b(τ) = stop.

    τ starts at the root of the step's cubic Hermite interpolant and follows Newton's method
    with dy_b/dτ = ẏ_b(τ); it converges in one to three repeats.
    """
    h = cross.t - prev.t
    tau = _hermite_root(prev.y, prev.vy, cross.y, cross.vy, h, stop)
    end = cross
    for iteration in range(1, 11):
        tau = min(max(tau, 1e-6 * h), 1.5 * h)
        end = _step_from(model, exu, ss, solver_class, prev, tau, name)
        if abs(end.y - stop) <= STOP_TOLERANCE:
            return end, iteration
        if end.vy >= 0.0 or not math.isfinite(end.y):
            break
        tau -= (end.y - stop) / end.vy
    raise BackendError(
        f"{name}: could not place the last step on the stop altitude "
        f"{stop:g} m (B's CM at {end.y:.9g} m)"
    )
