"""The hand-coded lagrange right-hand side is the symbolically derived eq. 12."""

from __future__ import annotations

import numpy as np
import sympy as sp

from crosscheck.backends.lagrange import accelerations
from crosscheck.errata import derive_equations
from crosscheck.physics import params as P
from crosscheck.physics.apparent_mass import current_apparent_mass
from crosscheck.physics.geometry import projectile_state
from crosscheck.physics.loads import parachute_loads, projectile_loads


def _numeric_derived(paper):
    eq = derive_equations()
    names = {
        str(s): s for s in set().union(eq.A.free_symbols, eq.B.free_symbols, eq.C.free_symbols)
    }
    order = sorted(names)
    f = sp.lambdify([names[n] for n in order], (eq.A, eq.B, eq.C), "numpy")
    return order, f


def test_lagrange_accelerations_equal_the_derived_equations(paper):
    order, f = _numeric_derived(paper)
    p = P.pack(paper)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = np.array([10.0, 1500.0, *rng.uniform(0.5, 1.2, 3)])
        dq = np.array([150.0, -200.0, *rng.uniform(-3, 3, 3)])
        y = np.concatenate((q, dq))
        fpx, fpy, mzp = parachute_loads(0.0, q[1], dq[0], dq[1], q[2], p)
        a11, a22, a66 = current_apparent_mass(0.0, q[1], p)[:3]
        xb, yb, vxb, vyb = projectile_state(q, dq, p)
        fbx, fby, mzb = projectile_loads(0.0, yb, vxb, vyb, q[4], p)
        fpy -= p[P.MP] * p[P.G]
        fby -= p[P.MB] * p[P.G]
        values = {
            "m_p": p[P.MP],
            "m_b": p[P.MB],
            "J_p": p[P.JP],
            "J_b": p[P.JB],
            "l_p": p[P.LP],
            "l_c": p[P.LC],
            "l_b": p[P.LB],
            "a11": a11,
            "a22": a22,
            "a66": a66,
            "x_p": q[0],
            "y_p": q[1],
            "phi_p": q[2],
            "phi_c": q[3],
            "phi_b": q[4],
            "dx_p": dq[0],
            "dy_p": dq[1],
            "dphi_p": dq[2],
            "dphi_c": dq[3],
            "dphi_b": dq[4],
        }
        A, B, C = (np.array(m, dtype=float) for m in f(*[values[n] for n in order]))
        # generalized forces by virtual work (MODEL.md §3)
        ell = p[[P.LP, P.LC, P.LB]]
        Q = np.array([fpx + fbx, fpy + fby, 0.0, 0.0, 0.0])
        for k in range(3):
            Q[2 + k] = -ell[k] * (fbx * np.sin(q[2 + k]) + fby * np.cos(q[2 + k]))
        Q[2] -= mzp
        Q[4] -= mzb
        expected = np.linalg.solve(A, B @ (dq**2) + C.ravel() + Q)
        got, _, _ = accelerations(0.0, y, p)
        assert np.allclose(got, expected, rtol=1e-10, atol=1e-9)
