"""The riser as a massless link with a ball joint at each end (MODEL.md §11.1, §10.2, §4).

C = r_p + lp e_p on P and A = r_b − lb e_b on B; the riser pulls along ê = (A − C)/|A − C|,
+T ê on P at C and −T ê on B at A, and transmits no moment (the joints are balls).  Its law
is :mod:`.riser`'s: rigid (|A − C| = lc, T the constraint force) or the tension-only
Kelvin–Voigt law of the elastic riser, T = 0 when slack.  No I/O here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import params as P
from .frames import cross, cross3, dot, norm
from .riser import elastic_tension


@njit(cache=True)
def riser_geometry(r_p, e_p, v_p, omega_p, r_b, e_b, v_b, omega_b, p):
    """(d, ḋ, ê): the riser's length |A − C|, its rate and its direction C → A.

    Positions, axes, CM velocities and angular velocities of P and B in world axes; the
    joints' velocities are v_C = v_p + ω_p × lp e_p and v_A = v_b − ω_b × lb e_b.
    """
    lp, lb = p[P.LP], p[P.LB]
    # element by element (one array: this runs at every evaluation of a right-hand side)
    chord = np.empty(3)  # a − c, a = r_b − lb e_b, c = r_p + lp e_p
    for i in range(3):
        chord[i] = (r_b[i] - lb * e_b[i]) - (r_p[i] + lp * e_p[i])
    d = norm(chord)
    w_c, w_a = cross3(omega_p, e_p), cross3(omega_b, e_b)
    rate = 0.0  # (v_a − v_c)·ê, v_c = v_p + lp ω_p × e_p, v_a = v_b − lb ω_b × e_b
    for i in range(3):
        chord[i] = chord[i] / d
        rate += ((v_b[i] - lb * w_a[i]) - (v_p[i] + lp * w_c[i])) * chord[i]
    return d, rate, chord


@njit(cache=True)
def riser_pull(tension: float, e_c, e_p, e_b, p):
    """The riser's loads for a tension T: (F_p, M_p, F_b, M_b), forces and moments about each
    CM in world axes.  +T ê at C = r_p + lp e_p; −T ê at A = r_b − lb e_b.  Neither moment
    has a component along its body's axis (the lever arm is along it)."""
    f_p = tension * e_c
    f_b = -f_p
    m_p, m_b = cross(e_p, f_p), cross(e_b, f_b)
    lp, lb = p[P.LP], -p[P.LB]
    for i in range(3):
        m_p[i], m_b[i] = lp * m_p[i], lb * m_b[i]
    return f_p, m_p, f_b, m_b


@njit(cache=True)
def elastic_riser_loads(r_p, e_p, v_p, omega_p, r_b, e_b, v_b, omega_b, p):
    """The elastic riser's tension and loads: (T, d, ḋ, F_p, M_p, F_b, M_b).

    T is :func:`~crosscheck.physics.riser.elastic_tension` of (d, ḋ): tension-only, 0 when
    slack, and following ``p[RISER_MODE]`` as in the plane.
    """
    d, d_dot, e_c = riser_geometry(r_p, e_p, v_p, omega_p, r_b, e_b, v_b, omega_b, p)
    tension = elastic_tension(d, d_dot, p)
    f_p, m_p, f_b, m_b = riser_pull(tension, e_c, e_p, e_b, p)
    return tension, d, d_dot, f_p, m_p, f_b, m_b


@njit(cache=True)
def tension_from_projectile3(mb: float, a_b, f_b, e_c):
    """(tension, transverse) from B's Newton equation mb a_b = F_b − T ê + R, in N and a
    3-vector N.

    ``a_b`` is B's CM acceleration, ``f_b`` every force on B but the riser's (weight
    included).  ``transverse`` = R = (mb a_b − F_b) − ((mb a_b − F_b)·ê) ê must vanish for a
    massless riser between ball joints: it is reported as a check.  In the plane it is
    :func:`~crosscheck.physics.riser.tension_from_projectile`'s transverse times n(φc).
    """
    residual = mb * a_b - f_b
    along = dot(residual, e_c)
    return -along, residual - along * e_c
