"""``lagrange``: the paper's 5-DOF Lagrange equations, eq. 12 as derived (MODEL.md §2).

A(q) q̈ = B(q) q̇² + C(q, q̇) + Q, with q = (xp, yp, φp, φc, φb).  A is the paper's (it is
right); B and C are the derived ones (``crosscheck errata`` lists where the printed ones
differ).  The right-hand side and the integrator are compiled with numba.  The riser tension
is recovered from B's Newton equation (MODEL.md §4), and the transverse component of that
equation, which must vanish for a massless link, is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from ..integrate import STATUS_MAX_TIME, STATUS_OK, STATUS_TEXT, integrate
from ..physics import params as P
from ..physics.geometry import projectile_state
from ..physics.loads import parachute_nongravity, projectile_nongravity
from .base import Backend, BackendError, Capability, RawSolution, nonpositive_setting


@njit(cache=True)
def _solve_spd(A, b):
    """Solve A x = b in place (b ← x) for a small symmetric positive-definite A (Cholesky)."""
    n = b.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= A[i, k] * A[j, k]
            A[i, j] = v / d
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= A[i, k] * b[k]
        b[i] = v / A[i, i]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for k in range(i + 1, n):
            v -= A[k, i] * b[k]
        b[i] = v / A[i, i]


@njit(cache=True)
def accelerations_into(y, p, A, rhs):
    """q̈ into ``rhs`` (5,) for state y = (q, q̇), using ``A`` (5, 5) as work space.

    Returns the non-riser force on B, (Fx, Fy), for the tension recovery.
    """
    mp, mb, g = p[P.MP], p[P.MB], p[P.G]
    ell = (p[P.LP], p[P.LC], p[P.LB])
    phi = (y[2], y[3], y[4])
    dphi = (y[7], y[8], y[9])
    sin = (math.sin(phi[0]), math.sin(phi[1]), math.sin(phi[2]))
    cos = (math.cos(phi[0]), math.cos(phi[1]), math.cos(phi[2]))
    vx, vy = y[5], y[6]
    # loads (shared physics)
    fpx, fpy, mzp, a11, a22, a66 = parachute_nongravity(vx, vy, phi[0], y[1], p)
    fpy -= mp * g
    # B's CM (eqs. 15, 20) as in geometry.projectile_state, but reusing the sines and cosines
    # of this hot path
    yb = y[1] - ell[0] * sin[0] - ell[1] * sin[1] - ell[2] * sin[2]
    vxb = vx - dphi[0] * ell[0] * sin[0] - dphi[1] * ell[1] * sin[1] - dphi[2] * ell[2] * sin[2]
    vyb = vy - dphi[0] * ell[0] * cos[0] - dphi[1] * ell[1] * cos[1] - dphi[2] * ell[2] * cos[2]
    fbx, fby, mzb = projectile_nongravity(vxb, vyb, phi[2], yb, p)
    fby -= mb * g
    # mass matrix A (eq. 12 as printed: correct)
    cp, sp = cos[0], sin[0]
    A[0, 0] = mp + mb + a11 * cp * cp + a22 * sp * sp
    A[0, 1] = A[1, 0] = (a22 - a11) * cp * sp
    A[1, 1] = mp + mb + a11 * sp * sp + a22 * cp * cp
    for k in range(3):
        A[0, 2 + k] = A[2 + k, 0] = -mb * ell[k] * sin[k]
        A[1, 2 + k] = A[2 + k, 1] = -mb * ell[k] * cos[k]
        for j in range(3):
            # cos(φj − φk) = cos φj cos φk + sin φj sin φk
            A[2 + j, 2 + k] = mb * ell[j] * ell[k] * (cos[j] * cos[k] + sin[j] * sin[k])
    A[2, 2] += p[P.JP] + a66
    A[4, 4] += p[P.JB]
    # B q̇² + C (derived)
    for i in range(5):
        rhs[i] = 0.0
    for k in range(3):
        w2 = dphi[k] * dphi[k]
        rhs[0] += mb * ell[k] * w2 * cos[k]
        rhs[1] -= mb * ell[k] * w2 * sin[k]
        for j in range(3):
            # sin(φj − φk) = sin φj cos φk − cos φj sin φk
            rhs[2 + j] -= mb * ell[j] * ell[k] * w2 * (sin[j] * cos[k] - cos[j] * sin[k])
    s2, c2 = 2.0 * sp * cp, cp * cp - sp * sp
    dam = a22 - a11
    rhs[0] -= dam * dphi[0] * (vx * s2 + vy * c2)
    rhs[1] -= dam * dphi[0] * (vx * c2 - vy * s2)
    rhs[2] += dam * (vx * cp - vy * sp) * (vx * sp + vy * cp)
    # generalized forces Q = Jpᵀ Fp + Jbᵀ Fb − Mzp ∂φp/∂q − Mzb ∂φb/∂q (eq. 24 generalized)
    rhs[0] += fpx + fbx
    rhs[1] += fpy + fby
    for k in range(3):
        rhs[2 + k] -= ell[k] * (fbx * sin[k] + fby * cos[k])  # ∂rb/∂φk = −lk n(φk)
    rhs[2] -= mzp
    rhs[4] -= mzb
    _solve_spd(A, rhs)
    return fbx, fby


@njit(cache=True)
def accelerations(y, p):
    """q̈ (5,) and the total non-riser force on B (Fx, Fy) for state y = (q, q̇)."""
    ddq = np.empty(5)
    fbx, fby = accelerations_into(y, p, np.empty((5, 5)), ddq)
    return ddq, fbx, fby


@njit(cache=True)
def rhs(t, y, p, out):
    """(q̇, q̈) into ``out`` for the integrator."""
    for i in range(5):
        out[i] = y[5 + i]
    accelerations_into(y, p, np.empty((5, 5)), out[5:])


@njit(cache=True)
def events(t, y, p):
    """g0: B's CM above the stop altitude; g1: above the design-point altitude."""
    xb, yb, _, _ = projectile_state(y[:5], y[5:10], p)
    return np.array([yb - p[P.STOP_ALTITUDE], yb - p[P.DESIGN_ALTITUDE]])


@njit(cache=True)
def riser_force(y, p):
    """(tension, transverse) from B's Newton equation: mb a_b − F_b = −T e(φc) + 0·n(φc)."""
    ddq, fbx, fby = accelerations(y, p)
    q, dq = y[:5], y[5:10]
    lp, lc, lb, mb = p[P.LP], p[P.LC], p[P.LB], p[P.MB]
    ell = (lp, lc, lb)
    ax, ay = ddq[0], ddq[1]
    for k in range(3):
        s, c = math.sin(q[2 + k]), math.cos(q[2 + k])
        # r̈b = r̈p − Σ lk φ̈k n(φk) − Σ lk φ̇k² e(φk)
        ax -= ell[k] * (ddq[2 + k] * s + dq[2 + k] ** 2 * c)
        ay -= ell[k] * (ddq[2 + k] * c - dq[2 + k] ** 2 * s)
    rx, ry = mb * ax - fbx, mb * ay - fby
    sc, cc = math.sin(q[3]), math.cos(q[3])
    return -(rx * cc - ry * sc), rx * sc + ry * cc


@njit(cache=True)
def riser_forces(ys, p):
    n = ys.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0], out[i, 1] = riser_force(ys[i], p)
    return out


@dataclass(frozen=True)
class LagrangeSettings:
    """Numerical settings of ``lagrange`` (compiled DOP853)."""

    rtol: float = 1e-11
    atol: float = 1e-11
    max_step: float = 0.5  # s; keeps the step from skipping a short transient

    def validate(self):
        return nonpositive_setting(self, ("rtol", "atol", "max_step"))


def warm_up(fun, event_fun, y0, t0, p):
    """Compile the integrator for ``fun`` (a very short run), so wall times exclude it."""
    integrate(fun, event_fun, y0, t0, t0 + 1e-9, 1.0, p)


def solution_to_raw(name, sol, channels, stats_extra=None):
    """Common conversion of an :class:`~crosscheck.integrate.Solution`; loud on failure."""
    if sol.status not in (STATUS_OK, STATUS_MAX_TIME):
        t_fail = sol.t[-1] if len(sol.t) else float("nan")
        raise BackendError(
            f"{name}: integration failed near t = {t_fail:.6g} s: {STATUS_TEXT[sol.status]}"
        )
    stats = {
        "steps": sol.n_steps,
        "rejected_steps": sol.n_rejected,
        "function_evaluations": sol.n_fev,
        **(stats_extra or {}),
    }
    events = {}
    if np.isfinite(sol.event_t[1]):
        events["design_altitude"] = {"t": float(sol.event_t[1])}
    return RawSolution(
        channels=channels, reached_stop=sol.status == STATUS_OK, stats=stats, events=events
    )


class LagrangeBackend(Backend):
    name = "lagrange"
    description = "5-DOF Lagrange equations (eq. 12 as derived), numba-compiled RHS and DOP853"
    capabilities = (
        Capability.ATTITUDE
        | Capability.RISER_TENSION
        | Capability.APPARENT_MASS_EXACT
        | Capability.TRANSVERSE_FORCE
    )
    integrator = "DOP853 (compiled, adaptive, 7th-order dense output)"
    Settings = LagrangeSettings

    def engine_version(self) -> str:
        return f"numba {numba.__version__}"

    def prepare(self, scenario, start, p, settings):
        warm_up(rhs, events, start.state, start.time, p)
        riser_forces(start.state[None, :], p)

    def _solve(self, scenario, start, p, settings):
        sim = scenario.simulation
        sol = integrate(
            rhs,
            events,
            start.state,
            start.time,
            start.time + sim.max_time,
            sim.output_step,
            p,
            rtol=settings.rtol,
            atol=settings.atol,
            max_step=settings.max_step,
        )
        forces = riser_forces(sol.y, p)
        raw = solution_to_raw(
            self.name,
            sol,
            {
                "t": sol.t,
                "q": sol.y[:, :5],
                "dq": sol.y[:, 5:10],
                "tension": forces[:, 0],
                "transverse_force": forces[:, 1],
            },
        )
        if "design_altitude" in raw.events:
            i = 1
            _, _, vx, vy = projectile_state(sol.event_y[i, :5], sol.event_y[i, 5:], p)
            raw.events["design_altitude"]["v_b"] = math.hypot(vx, vy)
        return raw
