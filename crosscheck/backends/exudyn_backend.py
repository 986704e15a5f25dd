"""``exudyn``: the two bodies in maximal coordinates, the riser as an Exudyn constraint.

MODEL.md §6.  P and B are ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` with their physical mass
and inertia; the engine applies their weight (``LoadMassProportional``).  The riser is an
``ObjectConnectorDistance`` between body markers at C and A (``riser = "distance"``, the
default) or a massless link body pinned by two ``ObjectJointRevolute2D`` (``"revolute"``).

Everything else comes from the shared physics through one ``ObjectGenericODE2`` on the two
body nodes (Kirchhoff's form of T, MODEL.md §2):
- its mass-matrix user function adds the apparent mass M_a(ϑp) = a11 e eᵀ + a22 n nᵀ to P's
  translation and a66 to its rotation, with a11, a22, a66 at the density of P's current
  altitude, treated as constants;
- its force user function returns the loads without weight (aero, apparent-mass weight), the
  velocity force −ϑ̇p (dM_a/dϑ) v_p and the Munk moment ½ v_pᵀ (dM_a/dϑ) v_p.

Exudyn's rotation coordinate ϑ is counter-clockwise, the model's φ clockwise: ϑ = −φ, so
e = (cos ϑ, sin ϑ), n = (−sin ϑ, cos ϑ), dM_a/dϑ = (a11 − a22)(e nᵀ + n eᵀ), and the Munk
moment (a11 − a22)(v·e)(v·n) is counter-clockwise (MODEL.md's (a22 − a11)(v·e)(v·n) on φ).

The integrator is Exudyn's implicit generalized-α (index 3): its explicit solvers reject
constraints.  The riser tension is the constraint's force, positive in tension (MODEL.md §4).
Sampling at exact output times, the exact stop and the failure checks (:func:`descend`) are
shared with ``exudyn-tree`` (:mod:`.exudyn_tree`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..invariants import energy_balance, relative_energy_residual
from ..physics import params as P
from ..physics.geometry import minimal_from_maximal
from ..physics.loads import parachute_nongravity, projectile_nongravity
from .base import Backend, BackendError, Capability, RawSolution, nonpositive_setting

RISERS = ("distance", "revolute")
STOP_TOLERANCE = 1e-9  # m: the last row's B altitude against stop_altitude


# ------------------------------------------------------------------ shared physics kernels
@njit(cache=True)
def parachute_apparent_mass(theta: float, y: float, p):
    """(m_xx, m_xy, m_yy, a66): M_a(ϑ) in the inertial frame (kg) and a66 (kg m²).

    ϑ is P's counter-clockwise pitch; the density is the one at P's altitude ``y``.
    """
    _, _, _, a11, a22, a66 = parachute_nongravity(0.0, 0.0, -theta, y, p)
    c, s = math.cos(theta), math.sin(theta)
    return a11 * c * c + a22 * s * s, (a11 - a22) * c * s, a11 * s * s + a22 * c * c, a66


@njit(cache=True)
def parachute_generalized_force(x_dot: float, y_dot: float, theta: float, omega: float,
                                y: float, p):
    """(Fx, Fy, Mz_ccw) on P's CM coordinates: loads without weight plus the apparent-mass terms.

    Fx, Fy, N: aero + apparent-mass weight − ϑ̇ (dM_a/dϑ) v;  Mz, N m, counter-clockwise:
    aero moment + the Munk moment (a11 − a22)(v·e)(v·n).
    """
    fx, fy, mz, a11, a22, _ = parachute_nongravity(x_dot, y_dot, -theta, y, p)
    c, s = math.cos(theta), math.sin(theta)
    ve = x_dot * c + y_dot * s
    vn = -x_dot * s + y_dot * c
    d = a11 - a22
    # (e nᵀ + n eᵀ) v = e (v·n) + n (v·e)
    fx -= omega * d * (c * vn - s * ve)
    fy -= omega * d * (s * vn + c * ve)
    return fx, fy, mz + d * ve * vn


@njit(cache=True)
def body_forces_of(xp, yp, thp, xb, yb, thb, vxp, vyp, wp, vxb, vyb, wb, p):
    """Generalized force (6,) on the node coordinates (xp, yp, ϑp, xb, yb, ϑb), weight excluded.

    Scalar arguments: the user function's lists unpack faster than they convert to arrays,
    and the Python boundary is where a run's time goes.
    """
    f = np.empty(6)
    f[0], f[1], f[2] = parachute_generalized_force(vxp, vyp, thp, wp, yp, p)
    f[3], f[4], f[5] = projectile_nongravity(vxb, vyb, -thb, yb, p)
    return f


@njit(cache=True)
def body_forces(q, v, p):
    """:func:`body_forces_of` on arrays q, v (6,)."""
    return body_forces_of(q[0], q[1], q[2], q[3], q[4], q[5], v[0], v[1], v[2], v[3], v[4],
                          v[5], p)


@njit(cache=True)
def body_jacobian(q, v, p, f_q: float, f_v: float):
    """−f_q ∂F/∂q − f_v ∂F/∂v of :func:`body_forces`, by forward differences.

    The form Exudyn's ``jacobianUserFunction`` asks for (the derivative of the left-hand side);
    the differences run on the shared load code in compiled form, one Python call in all.
    """
    f0 = body_forces(q, v, p)
    jac = np.zeros((6, 6))
    qq, vv = q.copy(), v.copy()
    for j in range(6):
        if f_q != 0.0:
            eps = 1e-7 * max(1.0, abs(q[j]))
            qq[j] = q[j] + eps
            jac[:, j] -= f_q * (body_forces(qq, v, p) - f0) / eps
            qq[j] = q[j]
        if f_v != 0.0:
            eps = 1e-7 * max(1.0, abs(v[j]))
            vv[j] = v[j] + eps
            jac[:, j] -= f_v * (body_forces(q, vv, p) - f0) / eps
            vv[j] = v[j]
    return jac


@njit(cache=True)
def body_apparent_mass(q, p):
    """The apparent-mass part (6, 6) of the mass matrix on (xp, yp, ϑp, xb, yb, ϑb)."""
    return body_apparent_mass_of(q[1], q[2], p)


@njit(cache=True)
def body_apparent_mass_of(yp: float, thp: float, p):
    """:func:`body_apparent_mass` from P's altitude and pitch."""
    m = np.zeros((6, 6))
    m[0, 0], m[0, 1], m[1, 1], m[2, 2] = parachute_apparent_mass(thp, yp, p)
    m[1, 0] = m[0, 1]
    return m


@njit(cache=True)
def body_probe(q, v, p):
    """(y_b, ẏ_b, v_b, kinetic energy without apparent mass (J), drift |A − C| − lc (m),
    whether the state is finite)."""
    lp, lb = p[P.LP], p[P.LB]
    cx = q[0] + lp * math.cos(q[2])
    cy = q[1] + lp * math.sin(q[2])
    ax = q[3] - lb * math.cos(q[5])
    ay = q[4] - lb * math.sin(q[5])
    kinetic = 0.5 * (p[P.MP] * (v[0] ** 2 + v[1] ** 2) + p[P.JP] * v[2] ** 2
                     + p[P.MB] * (v[3] ** 2 + v[4] ** 2) + p[P.JB] * v[5] ** 2)
    return (q[4], v[4], math.hypot(v[3], v[4]), kinetic,
            math.hypot(ax - cx, ay - cy) - p[P.LC], np.isfinite(q).all() and np.isfinite(v).all())


# ------------------------------------------------------------------ the shared driver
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
        y = ((2 * s**3 - 3 * s**2 + 1) * y0 + (s**3 - 2 * s**2 + s) * h * v0
             + (3 * s**2 - 2 * s**3) * y1 + (s**3 - s**2) * h * v1)
        dy = ((6 * s**2 - 6 * s) * y0 + (3 * s**2 - 4 * s + 1) * h * v0
              + (6 * s - 6 * s**2) * y1 + (3 * s**2 - 2 * s) * h * v1) / h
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
    b = (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5,
         0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5, 10 * s3 - 15 * s4 + 6 * s5,
         -4 * s3 + 7 * s4 - 3 * s5, 0.5 * s3 - s4 + 0.5 * s5)
    d1 = (-30 * s2 + 60 * s3 - 30 * s4, 1 - 18 * s2 + 32 * s3 - 15 * s4,
          s - 4.5 * s2 + 6 * s3 - 2.5 * s4, 30 * s2 - 60 * s3 + 30 * s4,
          -12 * s2 + 28 * s3 - 15 * s4, 1.5 * s2 - 4 * s3 + 2.5 * s4)
    d2 = (-60 * s + 180 * s2 - 120 * s3, -36 * s + 96 * s2 - 60 * s3,
          1 - 9 * s + 18 * s2 - 10 * s3, 60 * s - 180 * s2 + 120 * s3,
          -24 * s + 84 * s2 - 60 * s3, 3 * s - 12 * s2 + 10 * s3)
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


def descend(name: str, model, exu, ss, solver_class, t0: float, simulation, step_size: float,
            limits: Limits, adaptive: bool = False) -> Descent:
    """Run ``model`` from ``t0`` to the stop altitude or ``max_time``, sampling every output step.

    ``model`` has ``mbs``, ``probe(q, v) -> (y_b, ẏ_b, v_b, kinetic energy, drift, finite)``,
    ``sample(q, v) -> row`` (reads what else it needs from the current state) and, for
    ``adaptive`` step sizes, ``sample_state(q, v, a) -> row``.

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
    st = {"next": 0, "prev": None, "fail": None, "cross": None, "design": None, "steps": 0,
          "offset": 0.0, "drift": 0.0}

    def emit_between(a: _Step, b: _Step, t_until: float) -> None:
        """Interpolated samples strictly inside (a.t, t_until)."""
        while True:
            tk = t0 + st["next"] * dt
            if tk >= t_until - tol_t:
                return
            tau, span = tk - a.t, b.t - a.t
            q, v, acc = quintic_hermite(tau, span, a.q, a.v, a.a, b.q, b.v, b.a)
            rows.append(np.concatenate(([tk], model.sample_state(q, v, acc))))
            st["next"] += 1

    def post(mbs_, t):
        # called after every step: keep it lean (it runs as often as the user functions)
        q, v = sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t()
        y, vy, speed, kinetic, drift, finite = model.probe(q, v)
        if not finite:
            st["fail"] = (t, "NaN: the state is not finite (the solution diverged)")
        elif kinetic > limits.max_kinetic:
            st["fail"] = (t, f"runaway solution: kinetic energy {kinetic:.3g} J exceeds "
                             f"{limits.max_kinetic:.3g} J (step too large?)")
        elif abs(drift) > limits.max_drift:
            st["fail"] = (t, f"riser drift {drift:.3g} m exceeds max_drift "
                             f"{limits.max_drift:g} m")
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
            rows.append(np.concatenate(((t_next,), model.sample(q, v))))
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
            raise BackendError(f"{name}: {reason} at t = {solver.it.currentTime:.6g} s with "
                               f"step {h:.3g} s{hint}")
        if st["prev"] is None or not rows or rows[0][0] != t0:
            raise BackendError(f"{name}: no sample at the deployment time {t0:.6g} s")
        last = st["prev"]
        expected = math.floor((last.t - t0) / dt + 1e-6) + 1
        if len(rows) != expected:
            raise BackendError(f"{name}: {len(rows)} samples up to t = {last.t:.6g} s, expected "
                               f"{expected}: a step end missed its sample time")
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
            final, iterations = _stop_step(model, exu, ss, solver_class, last, st["cross"],
                                           stop, name)
            stats["stop_iterations"] = iterations
            if adaptive:
                emit_between(last, final, final.t)
        else:
            final = last
        k = round((final.t - t0) / dt)
        on_sample = k == st["next"] and abs(final.t - t0 - k * dt) <= tol_t
        if on_sample or abs(rows[-1][0] - final.t) > tol_t:
            rows.append(np.concatenate(([t0 + k * dt if on_sample else final.t],
                                        model.sample(final.q, final.v))))
    stats.update(steps=st["steps"], max_sample_time_offset=st["offset"],
                 max_step_drift=st["drift"])
    events = {"design_altitude": st["design"]} if st["design"] else {}
    return Descent(rows=np.array(rows), reached_stop=reached, stats=stats, events=events)


def check_energy_balance(backend: Backend, raw: RawSolution, p: np.ndarray, limit: float) -> None:
    """Raise :class:`BackendError` when the samples break the energy balance (relative > limit).

    An explicit step beyond its stability limit can blow up in the light parachute's pitch and
    settle again, leaving a smooth-looking but wrong table; the balance E − E0 − W of the
    shared invariants catches it (about 1e-8 to 1e-6 for a sound run, 1e-2 and more here).
    """
    columns = backend._columns(raw, p)
    columns.update(energy_balance(columns, p))
    residual = relative_energy_residual(columns)
    if not residual <= limit:
        raise BackendError(f"{backend.name}: the energy balance fails (relative residual "
                           f"{residual:.2g} > max_energy_residual {limit:g}): the integration "
                           "is unstable or too coarse; try a smaller step_size")


def _failure_reason(solver, why: str, mbs=None) -> str:
    """One line on why an Exudyn solve failed, NaN first (it also makes Newton fail)."""
    conv = solver.conv
    state_finite = True
    if mbs is not None:
        sd = mbs.systemData
        state_finite = all(np.isfinite(np.asarray(x)).all() for x in (
            sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE2Coordinates_tt()))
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
        out.update(newton_iterations=int(it.newtonStepsCount),
                   jacobians=int(it.newtonJacobiCount))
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
        raise BackendError(f"{name}: {_failure_reason(solver, '', model.mbs)} in the step of "
                           f"{tau:.3g} s from t = {prev.t:.6g} s")
    y, vy, speed = model.probe(q, v)[:3]
    return _Step(prev.t + tau, q, v, np.asarray(sd.GetODE2Coordinates_tt()), y, vy, speed)


def _stop_step(model, exu, ss, solver_class, prev: _Step, cross: _Step, stop: float,
               name: str) -> tuple[_Step, int]:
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
    raise BackendError(f"{name}: could not place the last step on the stop altitude "
                       f"{stop:g} m (B's CM at {end.y:.9g} m)")


# ------------------------------------------------------------------ settings and backend
@dataclass(frozen=True)
class ExudynSettings:
    """Numerical settings of ``exudyn`` (generalized-α, Newton).

    ``step_size`` is the largest step (s); the step used is output_step / k with k the
    smallest whole number that does not exceed it, so that every sample is a step end.
    Defaults, on the paper case: 2.5 ms keeps B's position within 2e-4 m of lagrange (the
    method is second order) and a factor 2 from the step at which Newton fails in the
    deployment shock (5 ms); with the Jacobian renewed every step (by compiled differences of
    the shared loads) one Newton iteration per step meets the relative tolerance 1e-6, which
    is what makes the run cheap: the time goes into the Python user-function calls.
    """

    step_size: float = 2.5e-3
    spectral_radius: float = 0.9  # ρ∞ of generalized-α; < 1 for the index-3 constraint
    riser: str = "distance"  # "distance" (ObjectConnectorDistance) | "revolute" (massless link)
    newton_relative_tolerance: float = 1e-6
    newton_absolute_tolerance: float = 1e-10
    newton_max_iterations: int = 25
    jacobian_every_step: bool = True  # False: Exudyn's modified Newton keeps a Jacobian longer
    max_drift: float = 1e-6  # m; a riser drift beyond this is a failure
    max_energy_residual: float = 1e-4  # relative energy-balance residual beyond which it fails

    def validate(self):
        problem = nonpositive_setting(self, (
            "step_size", "newton_relative_tolerance", "newton_absolute_tolerance",
            "max_drift", "max_energy_residual"))
        if problem:
            return problem
        if not 0.0 <= self.spectral_radius < 1.0:
            return "spectral_radius", "must lie in [0, 1) for the index-3 riser constraint"
        if self.riser not in RISERS:
            return "riser", f"must be one of {', '.join(RISERS)}"
        if self.newton_max_iterations < 1:
            return "newton_max_iterations", "must be at least 1"
        return None


class _BodyModel:
    """The assembled maximal-coordinate system and how to read it (see :func:`descend`)."""

    def __init__(self, exu, start, p: np.ndarray, settings: ExudynSettings):
        from exudyn.itemInterface import (
            LoadMassProportional,
            MarkerBodyMass,
            MarkerBodyPosition,
            NodeRigidBody2D,
            ObjectConnectorDistance,
            ObjectGenericODE2,
            ObjectJointRevolute2D,
            ObjectRigidBody2D,
            SensorObject,
        )

        self.exu, self.p = exu, p
        self.revolute = settings.riser == "revolute"
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        q, dq = start.q, start.dq
        lp, lc, lb = p[P.LP], p[P.LC], p[P.LB]

        def node(x, y, phi, vx, vy, dphi):
            # reference 0: the node's coordinates are absolute (ϑ = −φ)
            return mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0],
                                               initialCoordinates=[x, y, -phi],
                                               initialVelocities=[vx, vy, -dphi]))

        n_p = node(q[0], q[1], q[2], dq[0], dq[1], dq[2])
        n_b = node(start.x_b, start.y_b, q[4], start.vx, start.vy, dq[4])
        o_p = mbs.AddObject(ObjectRigidBody2D(mass=p[P.MP], inertia=p[P.JP], nodeNumber=n_p))
        o_b = mbs.AddObject(ObjectRigidBody2D(mass=p[P.MB], inertia=p[P.JB], nodeNumber=n_b))
        gravity = [0.0, -p[P.G], 0.0]
        for body in (o_p, o_b):
            mbs.AddLoad(LoadMassProportional(
                markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=body)), loadVector=gravity))
        m_c = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_p, localPosition=[lp, 0.0, 0.0]))
        m_a = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_b, localPosition=[-lb, 0.0, 0.0]))
        if self.revolute:
            xc, yc = q[0] + lp * math.cos(q[2]), q[1] - lp * math.sin(q[2])
            n_l = node(xc, yc, q[3], dq[0] - lp * dq[2] * math.sin(q[2]),
                       dq[1] - lp * dq[2] * math.cos(q[2]), dq[3])
            # a massless link: the KKT matrix stays regular because both ends are pinned
            o_l = mbs.AddObject(ObjectRigidBody2D(mass=0.0, inertia=0.0, nodeNumber=n_l))
            m_l0 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_l, localPosition=[0, 0, 0]))
            m_l1 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_l, localPosition=[lc, 0, 0]))
            mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_c, m_l0]))
            self.riser = mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_l1, m_a]))
        else:
            self.riser = mbs.AddObject(ObjectConnectorDistance(markerNumbers=[m_c, m_a],
                                                               distance=lc))

        def forces(mbs, t, item, qq, vv):
            return body_forces_of(*qq, *vv, p)

        def mass(mbs, t, item, qq, vv):
            return body_apparent_mass_of(qq[1], qq[2], p)

        def jacobian(mbs, t, item, qq, vv, f_q, f_v):
            return body_jacobian(np.asarray(qq), np.asarray(vv), p, f_q, f_v)

        mbs.AddObject(ObjectGenericODE2(nodeNumbers=[n_p, n_b], massMatrix=np.zeros((6, 6)),
                                        forceUserFunction=forces, massMatrixUserFunction=mass,
                                        jacobianUserFunction=jacobian))
        # the riser's force sensor, read at each sample's own step end (not at Exudyn's
        # sensor write times, which are the first step at or after each period)
        self.sensor = mbs.AddSensor(SensorObject(
            objectNumber=self.riser, outputVariableType=exu.OutputVariableType.Force,
            storeInternal=False, writeToFile=False))
        mbs.Assemble()

    def probe(self, q, v):
        return body_probe(q, v, self.p)

    def sample(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One raw row: node coordinates, velocities and the riser tension (N)."""
        force = self.mbs.GetSensorValues(self.sensor)
        if self.revolute:
            # the joint's force on the link is +T e_c, e_c along the link (node angle ϑc)
            th = q[8]
            tension = force[0] * math.cos(th) + force[1] * math.sin(th)
        else:
            tension = float(force)
        return np.concatenate((q[:6], v[:6], [tension]))


class ExudynBackend(Backend):
    name = "exudyn"
    description = ("Exudyn rigid bodies in maximal coordinates, riser as a distance constraint "
                   "(or a massless link with two revolute joints), generalized-α")
    capabilities = (Capability.ATTITUDE | Capability.RISER_TENSION
                    | Capability.APPARENT_MASS_EXACT | Capability.CONSTRAINT_DRIFT)
    integrator = ("Exudyn generalized-α (implicit, index 3, fixed step; Newton with the "
                  "Jacobian renewed every step)")
    Settings = ExudynSettings

    def engine_version(self) -> str:
        return engine_version()

    def prepare(self, scenario, start, p, settings):
        import_exudyn()
        q = np.concatenate((start.q[:2], [-start.q[2]], [start.x_b, start.y_b, -start.q[4]]))
        v = np.concatenate((start.dq[:2], [-start.dq[2]], [start.vx, start.vy, -start.dq[4]]))
        body_forces(q, v, p)
        body_apparent_mass(q, p)
        body_jacobian(q, v, p, 1.0, 1.0)
        body_probe(q, v, p)

    def _solve(self, scenario, start, p, settings) -> RawSolution:
        exu = import_exudyn()
        model = _BodyModel(exu, start, p, settings)
        ss = simulation_settings(exu, exu.DynamicSolverType.GeneralizedAlpha)
        newton = ss.timeIntegration.newton
        newton.relativeTolerance = settings.newton_relative_tolerance
        newton.absoluteTolerance = settings.newton_absolute_tolerance
        newton.maxIterations = settings.newton_max_iterations
        newton.modifiedNewtonJacUpdatePerStep = settings.jacobian_every_step
        ss.timeIntegration.generalizedAlpha.spectralRadius = settings.spectral_radius
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        limits = Limits(max_drift=settings.max_drift,
                        max_kinetic=kinetic_energy_ceiling(start, p, scenario))
        run = descend(self.name, model, exu, ss, exu.MainSolverImplicitSecondOrder,
                      start.time, scenario.simulation, settings.step_size, limits)
        rows = run.rows
        vp, vb = rows[:, 7:9], rows[:, 10:12]
        q, dq, drift = minimal_from_maximal(rows[:, 1:3], -rows[:, 3], rows[:, 4:6], -rows[:, 6],
                                            vp, -rows[:, 9], vb, -rows[:, 12], p)
        channels = {"t": rows[:, 0], "q": q, "dq": dq, "tension": rows[:, 13],
                    "riser_drift": drift, "x_b": rows[:, 4], "y_b": rows[:, 5],
                    "vx_b": vb[:, 0], "vy_b": vb[:, 1]}
        raw = RawSolution(channels=channels, reached_stop=run.reached_stop, stats=run.stats,
                          events=run.events)
        check_energy_balance(self, raw, p, settings.max_energy_residual)
        return raw
