"""The parachute's apparent mass in three dimensions (MODEL.md §11.2): the tensors, their
rates, the Munk moment and the relative-flow (Kirchhoff) terms.

The coefficients a11, a22, a66 and their inflation rates are :mod:`.apparent_mass`'s (the
current area, the frozen density); only their arrangement in world axes is new:

- M_a = a11·e eᵀ + a22·(I − e eᵀ): translation, along the axis e and across it;
- I_a = a66·(I − e eᵀ): rotation about the transverse axes (none about the axis);
- the entrained air's kinetic energy T_a = ½ uᵀ M_a u + ½ ω_pᵀ I_a ω_p, u = v_p − w(r_p, t).

Kirchhoff's equations of this T_a, the parachute's own inertia left to the formulation:

- translation: (mp I + M_a) v̇_p = F − Ṁ_a u + M_a (∂w/∂y ẏ_p + ∂w/∂t) − (uᵀ M_a ∂w/∂y) ŷ,
  Ṁ_a = (a11 − a22)(ė eᵀ + e ėᵀ) + ȧ11 e eᵀ + ȧ22 (I − e eᵀ), ė = ω_p × e;
- rotation: (I_p + I_a) ω̇_p = M − ω_p × (I_p ω_p) − ȧ66 ω_⊥ + a66 (e·ω_p)(ω_p × e)
  + (a11 − a22)(u·e)(e × u), ω_⊥ = ω_p − (e·ω_p) e.  The last term is the Munk moment
  −u × (M_a u); the one before it, −ω_p × (I_a ω_p), is the rotating tensor's own.

In the plane (e = (cos φ, −sin φ, 0), ω_p = −φ̇ ẑ, u_z = 0) these are §2's and §10's terms:
M_a's xy block is :func:`~crosscheck.physics.apparent_mass.inertial_matrix`, the force is
:func:`~crosscheck.physics.apparent_mass.kirchhoff_from`'s and the moment's z component its
counter-clockwise mz.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .apparent_mass import apparent_mass_at, current_apparent_mass
from .atmosphere import density, density_gradient
from .frames import cross, cross3, dot
from .spatial_wind import wind3


@njit(cache=True)
def _transverse_projector(e):
    """I − e eᵀ."""
    out = -np.outer(e, e)
    for i in range(3):
        out[i, i] += 1.0
    return out


@njit(cache=True)
def _axisymmetric(e, along: float, across: float):
    """along·e eᵀ + across·(I − e eᵀ), written element by element (one array: the tensors are
    built at every evaluation of a right-hand side)."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            ee = e[i] * e[j]
            out[i, j] = along * ee + across * ((1.0 if i == j else 0.0) - ee)
    return out


@njit(cache=True)
def translational_axes(a11: float, a22: float):
    """(along, across) of M_a = along·e eᵀ + across·(I − e eᵀ): (a11, a22), kg."""
    return a11, a22


@njit(cache=True)
def rotational_axes(a66: float):
    """(along, across) of I_a: (0, a66), kg m² (no apparent inertia about the axis)."""
    return 0.0, a66


@njit(cache=True)
def translational_tensor(e, a11: float, a22: float):
    """M_a = a11 e eᵀ + a22 (I − e eᵀ), kg, in world axes."""
    along, across = translational_axes(a11, a22)
    return _axisymmetric(e, along, across)


@njit(cache=True)
def rotational_tensor(e, a66: float):
    """I_a = a66 (I − e eᵀ), kg m², in world axes (no apparent inertia about the axis)."""
    along, across = rotational_axes(a66)
    return _axisymmetric(e, along, across)


@njit(cache=True)
def translational_rate(e, omega, a11: float, a22: float, d11: float, d22: float):
    """Ṁ_a = (a11 − a22)(ė eᵀ + e ėᵀ) + ȧ11 e eᵀ + ȧ22 (I − e eᵀ), ė = ω × e, kg/s."""
    e_dot = cross(omega, e)
    return (
        (a11 - a22) * (np.outer(e_dot, e) + np.outer(e, e_dot))
        + d11 * np.outer(e, e)
        + d22 * _transverse_projector(e)
    )


@njit(cache=True)
def rotational_rate(e, omega, a66: float, d66: float):
    """İ_a = −a66 (ė eᵀ + e ėᵀ) + ȧ66 (I − e eᵀ), ė = ω × e, kg m²/s."""
    e_dot = cross(omega, e)
    return -a66 * (np.outer(e_dot, e) + np.outer(e, e_dot)) + d66 * _transverse_projector(e)


@njit(cache=True)
def munk_moment(u, e, a11: float, a22: float):
    """The Munk moment −u × (M_a u) = (a11 − a22)(u·e)(e × u), N m, of the relative flow u.

    It turns the axis toward u when a11 > a22 (the drogue's k11 > k22) and away from it
    otherwise; it is ∂T_a/∂θ of a rotation of e at fixed u, and has no component along e.
    """
    k = (a11 - a22) * dot(u, e)
    out = cross(e, u)
    for i in range(3):
        out[i] = k * out[i]
    return out


@njit(cache=True)
def kirchhoff_from3(v, u, e, omega, a11, a22, a66, d11, d22, d66, dw_dy, dw_dt):
    """The apparent mass's force and moment on P from their ingredients: (force, moment).

    ``v`` is P's CM velocity (only ẏ_p enters), ``u`` = v − w, ``e`` the axis, ``omega`` the
    angular velocity (world axes); the coefficients and their inflation rates; the wind's
    gradients.  See :func:`kirchhoff_terms3`.
    """
    ue = dot(u, e)
    e_dot = cross3(omega, e)
    ed_u = dot(e_dot, u)
    we = dot(omega, e)
    munk = munk_moment(u, e, a11, a22)
    gusty = dw_dy[0] != 0.0 or dw_dy[2] != 0.0 or dot(dw_dt, dw_dt) != 0.0
    if gusty:
        acc = (  # ∂w/∂y ẏ + ∂w/∂t
            dw_dy[0] * v[1] + dw_dt[0],
            dw_dy[1] * v[1] + dw_dt[1],
            dw_dy[2] * v[1] + dw_dt[2],
        )
        acc_e = dot(acc, e)
        mu_shear = 0.0  # (M_a u)·∂w/∂y, M_a u = a11 e (e·u) + a22 (u − e (e·u))
        for i in range(3):
            mu_shear += (a11 * ue * e[i] + a22 * (u[i] - ue * e[i])) * dw_dy[i]
    force, moment = np.empty(3), np.empty(3)
    # element by element (two arrays: this runs at every evaluation of a right-hand side)
    for i in range(3):
        # −Ṁ_a u with Ṁ_a u = (a11 − a22)(ė (e·u) + e (ė·u)) + ȧ11 e (e·u) + ȧ22 (u − e (e·u))
        force[i] = -(
            (a11 - a22) * (ue * e_dot[i] + ed_u * e[i]) + d11 * ue * e[i] + d22 * (u[i] - ue * e[i])
        )
        if gusty:
            force[i] = force[i] + a11 * acc_e * e[i] + a22 * (acc[i] - acc_e * e[i])
        # the Munk moment, −ȧ66 ω_⊥ and −ω × (I_a ω) = a66 (e·ω)(ω × e)
        moment[i] = munk[i] - d66 * (omega[i] - we * e[i]) + a66 * we * e_dot[i]
    if gusty:
        force[1] -= mu_shear  # (M_a u)·∂w/∂y along ŷ
    return force, moment


@njit(cache=True)
def kirchhoff_terms3(t: float, r, v, e, omega, p):
    """The apparent mass of the parachute as a maximal-coordinate formulation needs it.

    Returns (M_a, I_a, force, moment): the tensors (world axes) to add to P's mass matrix and
    inertia, and the force and moment to add to its equations (see the module's docstring:
    the moment holds the Munk moment, the inflation's −ȧ66 ω_⊥ and the rotating I_a's
    −ω × (I_a ω); P's own −ω × (I_p ω) is the formulation's).  ``r``, ``v``: P's CM position
    and velocity; ``e`` its axis; ``omega`` its angular velocity.
    """
    w, dw_dy, dw_dt = wind3(r, t, p)
    m_axes, i_axes, force, moment = kirchhoff_terms3_from(
        v, v - w, e, omega, current_apparent_mass(t, r[1], p), dw_dy, dw_dt
    )
    m_a = _axisymmetric(e, m_axes[0], m_axes[1])
    return m_a, _axisymmetric(e, i_axes[0], i_axes[1]), force, moment


@njit(cache=True)
def kirchhoff_terms3_from(v, u, e, omega, coefficients, dw_dy, dw_dt):
    """:func:`kirchhoff_terms3` of what a formulation has already, with the tensors as their
    (along, across) pairs about the axis (:func:`translational_axes`, :func:`rotational_axes`).

    ``u`` = v − w at P's CM; ``coefficients`` = (a11, a22, a66, ȧ11, ȧ22, ȧ66)
    (:func:`~crosscheck.physics.apparent_mass.apparent_mass_at`); the wind's gradients.
    Returns ((M_a along, across), (I_a along, across), force, moment).
    """
    a11, a22, a66, d11, d22, d66 = coefficients
    force, moment = kirchhoff_from3(v, u, e, omega, a11, a22, a66, d11, d22, d66, dw_dy, dw_dt)
    return translational_axes(a11, a22), rotational_axes(a66), force, moment


@njit(cache=True)
def apparent_kinetic_energy(u, e, omega, a11: float, a22: float, a66: float) -> float:
    """T_a = ½ uᵀ M_a u + ½ ωᵀ I_a ω, J."""
    ue, we = dot(u, e), dot(omega, e)
    return 0.5 * (a11 * ue * ue + a22 * (dot(u, u) - ue * ue) + a66 * (dot(omega, omega) - we * we))


@njit(cache=True)
def apparent_time_rate(u, e, omega, a11, a22, d11, d22, d66, dw_dt) -> float:
    """∂T_a/∂t at fixed (r, v, e, ω), W: ½ uᵀ(ȧ11 e eᵀ + ȧ22 (I − e eᵀ))u + ½ ȧ66 |ω_⊥|²
    − (M_a u)·∂w/∂t (MODEL.md §11.7)."""
    ue, we = dot(u, e), dot(omega, e)
    mu_w = a11 * ue * dot(dw_dt, e) + a22 * (dot(u, dw_dt) - ue * dot(dw_dt, e))
    return (
        0.5 * (d11 * ue * ue + d22 * (dot(u, u) - ue * ue))
        + 0.5 * d66 * (dot(omega, omega) - we * we)
        - mu_w
    )


@njit(cache=True)
def apparent_energy3(t: float, r, v, e, omega, p):
    """The apparent mass's part of the energy balance at P's state, in three dimensions.

    Returns (h_a, dT_dt, frozen), J, W, W, as the planar
    :func:`~crosscheck.physics.apparent_mass.apparent_energy`:

    - h_a = ½ vᵀ M_a v − ½ wᵀ M_a w + ½ ωᵀ I_a ω, the entrained air's part of the Jacobi
      function h = Σ (v·∂T/∂v + ω·∂T/∂ω) − T + V (= T_a in still air);
    - dT_dt = ∂T_a/∂t at fixed (r, v, e, ω): :func:`apparent_time_rate`;
    - frozen = (ρ̇/ρ)·h_a, ρ̇ = ρ'(y)·ẏ: the frozen density's rate of change of h.
    """
    rho = density(r[1], p)
    w, _, dw_dt = wind3(r, t, p)
    return apparent_energy3_from(r[1], v, e, omega, rho, apparent_mass_at(t, rho, p), w, dw_dt, p)


@njit(cache=True)
def apparent_energy3_from(y: float, v, e, omega, rho: float, coefficients, w, dw_dt, p):
    """:func:`apparent_energy3` of what a formulation has already: P's altitude ``y``, the
    density ``rho`` there, the current apparent mass ``coefficients`` = (a11, a22, a66, ȧ11,
    ȧ22, ȧ66) (:func:`~crosscheck.physics.apparent_mass.apparent_mass_at`) and the wind ``w``
    and ∂w/∂t at P's CM.  Returns (h_a, dT_dt, frozen)."""
    a11, a22, a66, d11, d22, d66 = coefficients
    ve, we, oe = dot(v, e), dot(w, e), dot(omega, e)
    h_a = 0.5 * (
        a11 * (ve * ve - we * we)
        + a22 * ((dot(v, v) - ve * ve) - (dot(w, w) - we * we))
        + a66 * (dot(omega, omega) - oe * oe)
    )
    u = (v[0] - w[0], v[1] - w[1], v[2] - w[2])
    dT_dt = apparent_time_rate(u, e, omega, a11, a22, d11, d22, d66, dw_dt)
    rate = density_gradient(y, p) * v[1] / rho if rho > 0.0 else 0.0
    return h_a, dT_dt, rate * h_a
