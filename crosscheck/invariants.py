"""Invariants computed from a trajectory, the same way for every backend: the energy balance.

The energy is the Jacobi function h of :mod:`crosscheck.physics.energy` (kinetic energy with
the apparent mass's, gravity, the elastic riser's strain; T + V in still air), and the work
W = ∫ (P_nc − ∂T/∂t + frozen-density term) dt.  A backend that integrates W as a state
(``work`` channel) gives it at its own accuracy; otherwise W is integrated here from the
samples of the same rate (Simpson's rule).  The residual h(t) − h(t_d) − W(t) is zero for the
exact solution of the model; what remains is integration and sampling error, or the effect
of an approximation (pymunk's apparent mass).  A backend without attitude (``point-mass``)
gives its own ``energy`` and ``work``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .physics import params as P
from .physics.energy import jacobi, power
from .physics.loads import parachute_loads, projectile_loads
from .physics.spatial_energy import jacobi3, power3
from .physics.spatial_loads import parachute_loads3, projectile_loads3
from .physics.switching import auto


@njit(cache=True)
def _energy_and_power(
    t, xp, yp, vxp, vyp, php, dphp, xb, yb, vxb, vyb, phb, dphb, d, d_dot, tension, p
):
    n = t.shape[0]
    h, rate = np.empty(n), np.empty(n)
    for i in range(n):
        h[i] = jacobi(
            t[i],
            xp[i],
            yp[i],
            vxp[i],
            vyp[i],
            php[i],
            dphp[i],
            xb[i],
            yb[i],
            vxb[i],
            vyb[i],
            phb[i],
            dphb[i],
            d[i],
            p,
        )
        fpx, fpy, mzp = parachute_loads(t[i], yp[i], vxp[i], vyp[i], php[i], p)
        fbx, fby, mzb = projectile_loads(t[i], yb[i], vxb[i], vyb[i], phb[i], p)
        rate[i] = power(
            t[i],
            yp[i],
            vxp[i],
            vyp[i],
            php[i],
            dphp[i],
            fpx,
            fpy,
            mzp,
            vxb[i],
            vyb[i],
            dphb[i],
            fbx,
            fby,
            mzb,
            tension[i],
            d[i],
            d_dot[i],
            p,
        )
    return h, rate


def _array(values) -> np.ndarray:
    """``values`` as a contiguous, writeable float array: the compiled function is compiled
    (and cached) for one type of array; a read-only column (pandas' copy-on-write gives
    them) would be a second type and a second compilation of 0.35 s."""
    a = np.ascontiguousarray(values, dtype=float)
    return a if a.flags.writeable else a.copy()


def energy_balance(
    columns: dict[str, np.ndarray], p: np.ndarray, scenario=None
) -> dict[str, np.ndarray]:
    """Energy h, work W and residual h − h0 − W (J) at every sample; {} without attitude
    unless the backend gave its own ``energy`` and ``work``.

    ``columns`` holds the MODEL.md §7 channels (and ``riser_length``, ``riser_rate`` for an
    elastic riser).
    """
    t = columns["t"]
    energy, work = columns.get("energy"), columns.get("work")
    if energy is None or work is None:
        if np.all(np.isnan(columns["phi_p"])):
            return {}  # no attitude, and the backend gave no balance of its own
        n = len(t)
        d = columns.get("riser_length", np.full(n, p[P.LC]))
        d_dot = columns.get("riser_rate", np.zeros(n))
        tension = columns["tension"]
        args = [
            _array(columns[c])
            for c in (
                "t",
                "x_p",
                "y_p",
                "dx_p",
                "dy_p",
                "phi_p",
                "dphi_p",
                "x_b",
                "y_b",
                "vx_b",
                "vy_b",
                "phi_b",
                "dphi_b",
            )
        ]
        h, rate = _energy_and_power(
            *args,
            _array(d),
            _array(d_dot),
            _array(np.nan_to_num(tension)),
            auto(p),
        )
        energy = h if energy is None else energy
        work = piecewise_work(rate, t) if work is None else work
    return {"energy": energy, "work": work, "energy_residual": energy - energy[0] - work}


@njit(cache=True)
def _energy_and_power3(t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, d, d_dot, tension, p):
    n = t.shape[0]
    h, rate = np.empty(n), np.empty(n)
    for i in range(n):
        h[i] = jacobi3(
            t[i], r_p[i], v_p[i], e_p[i], w_p[i], r_b[i], v_b[i], e_b[i], w_b[i], d[i], p
        )
        f_p, m_p = parachute_loads3(t[i], r_p[i], v_p[i], e_p[i], p)
        f_b, m_b = projectile_loads3(t[i], r_b[i], v_b[i], e_b[i], p)
        rate[i] = power3(
            t[i],
            r_p[i],
            v_p[i],
            e_p[i],
            w_p[i],
            f_p,
            m_p,
            v_b[i],
            w_b[i],
            f_b,
            m_b,
            tension[i],
            d[i],
            d_dot[i],
            p,
        )
    return h, rate


def _vectors(columns: dict[str, np.ndarray], *names: str) -> np.ndarray:
    """(n, 3): the columns ``names`` side by side, contiguous floats."""
    return _array(np.column_stack([columns[c] for c in names]))


def spatial_energy_balance(columns: dict[str, np.ndarray], p: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`energy_balance` of a spatial run (MODEL.md §11.7): the Jacobi function h of
    :func:`~crosscheck.physics.spatial_energy.jacobi3` and W = ∫ power3 dt (or the backend's
    own ``work``) from the MODEL.md §11.5 columns; {} without attitude unless the backend gave
    its own ``energy`` and ``work``.  W from the samples is :func:`piecewise_work`'s."""
    t = columns["t"]
    energy, work = columns.get("energy"), columns.get("work")
    if energy is None or work is None:
        if np.all(np.isnan(columns["ex_p"])):
            return {}
        n = len(t)
        d = columns.get("riser_length", np.full(n, p[P.LC]))
        d_dot = columns.get("riser_rate", np.zeros(n))
        h, rate = _energy_and_power3(
            _array(t),
            _vectors(columns, "x_p", "y_p", "z_p"),
            _vectors(columns, "vx_p", "vy_p", "vz_p"),
            _vectors(columns, "ex_p", "ey_p", "ez_p"),
            _vectors(columns, "omega_x_p", "omega_y_p", "omega_z_p"),
            _vectors(columns, "x_b", "y_b", "z_b"),
            _vectors(columns, "vx_b", "vy_b", "vz_b"),
            _vectors(columns, "ex_b", "ey_b", "ez_b"),
            _vectors(columns, "omega_x_b", "omega_y_b", "omega_z_b"),
            _array(d),
            _array(d_dot),
            _array(np.nan_to_num(columns["tension"])),
            auto(p),
        )
        energy = h if energy is None else energy
        work = piecewise_work(rate, t) if work is None else work
    return {"energy": energy, "work": work, "energy_residual": energy - energy[0] - work}


def piecewise_work(rate: np.ndarray, t: np.ndarray) -> np.ndarray:
    """∫ rate dt from t[0] at every row of a table whose spacing changes (the output grid, the
    finer rows over the opening, rows at events, a left limit an ulp before a switch):
    Simpson on each run of equally spaced rows, the trapezoid on a run of one interval, so
    that no Simpson panel spans two spacings (or a jump between rows an ulp apart)."""
    from scipy.integrate import cumulative_simpson

    t = np.asarray(t, dtype=float)
    rate = np.asarray(rate, dtype=float)
    out = np.zeros(len(t))
    if len(t) < 2:
        return out
    dt = np.diff(t)
    cuts = np.flatnonzero(~np.isclose(dt[1:], dt[:-1], rtol=1e-6, atol=0.0)) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [len(dt)]))  # interval runs [start, end): rows start..end
    for a, b in zip(starts, ends, strict=True):
        if b - a >= 2:
            seg = cumulative_simpson(rate[a : b + 1], x=t[a : b + 1])
        else:
            seg = 0.5 * (rate[a + 1 : b + 1] + rate[a:b]) * dt[a:b]
        out[a + 1 : b + 1] = out[a] + seg
    return out


def relative_energy_residual(columns: dict[str, np.ndarray]) -> float:
    """max |residual| / max(|E0|, max |W|): the energy balance as one number (0 without one)."""
    if "energy_residual" not in columns:
        return 0.0
    ref = max(abs(columns["energy"][0]), float(np.max(np.abs(columns["work"]))), 1e-300)
    return float(np.max(np.abs(columns["energy_residual"])) / ref)
