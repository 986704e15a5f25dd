"""Is an implicit method worth it for a stiff elastic riser?  (a script, not a test)

The elastic riser's axial mode is fast (ω = √(k/μ): 160 Hz at k = 1e6 N/m on the paper's
masses) and lightly damped, so an explicit integrator's step is capped by stability, not by
accuracy.  This script integrates the same right-hand side — ``lagrange``'s hand-coded 6-DOF
equations, compiled by numba — over the first ``--span`` seconds after deployment of the
opening scenario (the snatch, the filling and the decay of the axial mode), at several
stiffnesses (the damping ratio held at the scenario's), with:

- ``DOP853 (compiled)``: crosscheck's integrator, at lagrange's default tolerances;
- scipy's ``Radau`` (implicit Runge-Kutta, order 5), ``BDF`` and ``LSODA`` (switches to
  BDF when stiff), each at rtol = 1e-8, with the same compiled right-hand side (and its
  finite-difference Jacobian: scipy's default).

It prints, side by side in one run, the wall time (best of ``--repeat``) as a ratio to the
compiled DOP853's, the steps and function evaluations, and the error of the state at the
end and of the peak tension against a tight compiled DOP853 (rtol = atol = 1e-13).

    python benchmarks/implicit.py [--stiffness 1e4,1e5,1e6,1e7] [--span 1.0] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from crosscheck.backends import lagrange as L
from crosscheck.integrate import START, solve
from crosscheck.physics import params as P
from crosscheck.physics.deployment import prepare
from crosscheck.physics.switching import configurator
from crosscheck.scenario import load_scenario

OPENING = Path(__file__).resolve().parents[1] / "models" / "zhu_liu_2009_opening.toml"
SCIPY_METHODS = ("Radau", "BDF", "LSODA")
SCIPY_RTOL = 1e-8


def scenario_at(k: float):
    base = load_scenario(OPENING)
    r = base.riser
    zeta_c = r.damping / math.sqrt(r.stiffness)  # c ∝ √k keeps the damping ratio
    return dataclasses.replace(
        base, riser=dataclasses.replace(r, stiffness=k, damping=zeta_c * math.sqrt(k))
    )


def segments(p, t0, t1):
    """The integration's restarts: the end of the filling (a breakpoint of every backend)."""
    cuts = [b for b in sorted(P.time_breakpoints(p)) if t0 < b < t1]
    return list(zip([t0, *cuts], [*cuts, t1], strict=True))


def compiled(p, y0, t0, t1, rtol, atol):
    configure = configurator(L.riser_of, L.RISER_EVENT)
    sol = solve(
        L.KERNEL,
        y0,
        t0,
        t1,
        1e-3,
        p,
        kinds=L.EVENT_KINDS,
        rtol=rtol,
        atol=atol,
        max_step=0.5,
        breakpoints=P.time_breakpoints(p),
        configure=configure,
    )
    return sol.t, sol.y, sol.n_steps, sol.n_fev


def scipy_run(method, p, y0, t0, t1):
    """scipy's ``method`` on lagrange's compiled right-hand side, restarted at the end of the
    filling; the samples on the same 1 ms grid as the compiled run, the state at t1 last."""
    configure = configurator(L.riser_of, L.RISER_EVENT)
    y = y0.copy()
    grid = t0 + 1e-3 * np.arange(int(round((t1 - t0) / 1e-3)) + 1)
    ts, ys, fev = [], [], 0
    q = p
    for a, b in segments(p, t0, t1):
        cause = START
        while a < b:
            q = configure(q, a, y, cause)
            out = np.empty_like(y)

            def f(t, yy, q=q, out=out):
                L.rhs(t, yy, q, out)
                return out.copy()

            def switch(t, yy, q=q):  # the riser going slack or taut: restart there
                return L.events(t, yy, q)[L.RISER_EVENT]

            switch.terminal = True
            switch.direction = -1  # positive while the current mode holds (lagrange.events)
            sol = solve_ivp(
                f,
                (a, b),
                y,
                method=method,
                rtol=SCIPY_RTOL,
                atol=SCIPY_RTOL,
                dense_output=True,
                events=switch if q[P.ELASTIC] != 0.0 else None,
            )
            if not sol.success:
                raise RuntimeError(f"{method}: {sol.message}")
            end = sol.t[-1]
            inside = grid[(grid >= a) & (grid < end)]
            if inside.size:
                ts.append(inside)
                ys.append(sol.sol(inside).T)
            fev += sol.nfev + sol.njev * len(y)  # a finite-difference Jacobian: n evaluations
            y, a, cause = sol.y[:, -1], end, L.RISER_EVENT
            if sol.status != 1:  # reached b
                break
    ts.append([t1])
    ys.append(y[None, :])
    return np.concatenate(ts), np.vstack(ys), y, fev


def peak_tension(t, y, p):
    return float(np.max(L.riser_forces(t, y, p)[:, 0]))


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stiffness", default="1e4,1e5,1e6,1e7")
    ap.add_argument("--span", type=float, default=1.0, help="seconds after deployment")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    defaults = L.LagrangeSettings()
    print(
        f"opening scenario, the first {args.span:g} s after deployment; lagrange's equations; "
        f"scipy methods at rtol = atol = {SCIPY_RTOL:g}; best of {args.repeat}"
    )
    head = f"{'k N/m':>8} {'method':<18} {'wall s':>9} {'÷ DOP853':>9} {'f evals':>9}"
    print(head + f" {'|Δy(end)|':>10} {'ΔT_peak/T':>10}")
    for k in (float(s) for s in args.stiffness.split(",")):
        start, p = prepare(scenario_at(k))
        y0 = L.initial_state(start, p)
        t0, t1 = start.time, start.time + args.span
        compiled(p, y0, t0, t1, defaults.rtol, defaults.atol)  # load the kernel
        ref_t, ref_y, _, _ = compiled(p, y0, t0, t1, 1e-13, 1e-13)
        ref_peak, ref_end = peak_tension(ref_t, ref_y, p), ref_y[-1]
        wall0, (t, y, _, fev) = best(
            lambda p=p, y0=y0, t0=t0, t1=t1: compiled(p, y0, t0, t1, defaults.rtol, defaults.atol),
            args.repeat,
        )
        rows = [
            (
                "DOP853 (compiled)",
                wall0,
                fev,
                np.max(np.abs(y[-1] - ref_end)),
                abs(peak_tension(t, y, p) / ref_peak - 1),
            )
        ]
        for method in SCIPY_METHODS:
            try:
                wall, (ts, ys, end, fev) = best(
                    lambda m=method, p=p, y0=y0, t0=t0, t1=t1: scipy_run(m, p, y0, t0, t1),
                    args.repeat,
                )
            except RuntimeError as exc:
                print(f"{k:8.0e} {method:<18} failed: {exc}")
                continue
            rows.append(
                (
                    method,
                    wall,
                    fev,
                    np.max(np.abs(end - ref_end)),
                    abs(peak_tension(ts, ys, p) / ref_peak - 1),
                )
            )
        for name, wall, fev, dy, dT in rows:
            cost = f"{wall:9.4f} {wall / wall0:9.1f} {fev:9d}"
            print(f"{k:8.0e} {name:<18} {cost} {dy:10.2e} {dT:10.2e}")


if __name__ == "__main__":
    main()
