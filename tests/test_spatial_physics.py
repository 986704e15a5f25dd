"""The spatial physics (MODEL.md §11) against the planar kernels in the plane, and checks of
its own that can fail: the Munk moment's closed form and its energy origin, the tensors'
rates against finite differences, azimuth covariance, no moment about a body's axis, the
tension-only elastic riser and the massless riser's zero transverse force.

"In the plane" means z = 0, u_z = 0, rotation about the plane's normal only: the spatial
kernels then give the planar kernels' numbers.  The wind is equal to the last bit (the same
operations); the loads, the apparent mass and the riser to a few ulp (the vector forms
compute α_t = atan2(|e × û|, e·û) and project on e instead of wrapping an angle and using
n(φ), so the last bits differ): within 16 ulp of each quantity's scale.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from crosscheck.physics import apparent_mass as am
from crosscheck.physics import frames as F
from crosscheck.physics import loads as L
from crosscheck.physics import params as P
from crosscheck.physics import riser as R
from crosscheck.physics import spatial_apparent_mass as SA
from crosscheck.physics import spatial_loads as SL
from crosscheck.physics import spatial_riser as SR
from crosscheck.physics import spatial_wind as SW
from crosscheck.physics.deployment import chain_state
from crosscheck.physics.spatial_deployment import spatial_chain_state

# the package exports the function wind(), which hides the module of the same name
W = importlib.import_module("crosscheck.physics.wind")

ULP = 16 * np.finfo(float).eps
N_STATES = 200


def _close(spatial, planar, scale=None):
    """|spatial − planar| within 16 ulp of the scale (the largest magnitude by default)."""
    spatial, planar = np.asarray(spatial, float), np.asarray(planar, float)
    scale = max(np.max(np.abs(planar)), np.max(np.abs(spatial)), 1e-300) if scale is None else scale
    assert np.all(np.abs(spatial - planar) <= ULP * scale), (spatial, planar)


@pytest.fixture(scope="module")
def base(paper):
    return P.pack(paper)


def _everything_on(base: np.ndarray, t_d: float = 61.0) -> np.ndarray:
    """The paper's parameters with every extension and coefficient on: projectile lift and
    moment, inflation (filling at the sampled times), a power wind with shear and a gust."""
    p = base.copy()
    p[P.CLB_PER_RAD], p[P.CMB_PER_RAD] = 0.4, -0.2
    p[P.DEPLOY_TIME] = t_d
    p[P.INFLATION], p[P.S0], p[P.AREA_EXPONENT], p[P.FILL_TIME] = 1.0, 0.05, 2.0, 5.0
    p[P.INFLATION_PHASE] = P.AUTO
    p[P.WIND_PROFILE], p[P.WIND_SPEED] = P.POWER, 12.0
    p[P.WIND_REF_ALTITUDE], p[P.WIND_EXPONENT] = 10.0, 1.0 / 7.0
    p[P.GUST], p[P.GUST_START], p[P.GUST_DURATION] = 1.0, 61.0, 4.0
    p[P.GUST_AX], p[P.GUST_AY] = 5.0, -2.0
    return p


@pytest.fixture(scope="module")
def full(base):
    return _everything_on(base)


def _planar_states(seed: int, n: int = N_STATES):
    """(t, y, vx, vy, φ, φ̇) samples over the opening, the gust and beyond."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            61.0 + rng.uniform(0.0, 8.0),
            rng.uniform(200.0, 6000.0),
            rng.uniform(-150.0, 250.0),
            rng.uniform(-250.0, 50.0),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-5.0, 5.0),
        )


# ----------------------------------------------------------------------------- planar embedding
def _load_scales(t, y, vx, vy, p):
    """The largest loads the state's dynamic pressure can give (α = π): the scale of the
    loads' rounding.  The planar kernels wrap −φ − atan2(u) into (−π, π], which rounds α to
    an absolute ulp of π whatever its size, so the normal force and lift agree to a few ulp
    of their value at α = π, not of their (possibly tiny) value.  Near α = π the vector
    forms' direction û − e(e·û) is a difference of nearly opposite unit vectors, rounded to
    an ulp of 1, which κ = α/sin α multiplies: the caller scales by κ."""
    from crosscheck.physics.atmosphere import density
    from crosscheck.physics.inflation import area_fraction

    ux, uy = W.relative_velocity(vx, vy, y, t, p)
    q = L.dynamic_pressure(density(y, p), ux * ux + uy * uy)
    area = area_fraction(t, p)[0] * p[P.SP]
    chute = q * area * (p[P.CTP] + 180.0 * p[P.CNP_PER_DEG])
    shell = q * p[P.SB] * (p[P.CDB] + math.pi * abs(p[P.CLB_PER_RAD]))
    chute = max(chute, am.current_apparent_mass(t, y, p)[0] * p[P.G] * 2.0)
    return chute, shell, q * p[P.SB] * p[P.DB] * math.pi * abs(p[P.CMB_PER_RAD])


@pytest.mark.parametrize("which", ["paper", "everything_on"])
def test_the_spatial_loads_in_the_plane_are_the_planar_loads(which, base, full):
    p = base if which == "paper" else full
    for t, y, vx, vy, phi, _ in _planar_states(1):
        r, v, e = F.vec(3.0, y, 0.0), F.vec(vx, vy, 0.0), F.planar_axis(phi)
        chute, shell, shell_moment = _load_scales(t, y, vx, vy, p)
        ux, uy = W.relative_velocity(vx, vy, y, t, p)
        kappa = max(1.0, SL.total_angle_of_attack(F.vec(ux, uy, 0.0), e)[1])
        chute, shell, shell_moment = kappa * chute, kappa * shell, kappa * shell_moment
        force, moment = SL.parachute_loads3(t, r, v, e, p)
        planar = L.parachute_loads(t, y, vx, vy, phi, p)
        _close(force[:2], planar[:2], scale=chute)
        _close(moment[2], planar[2], scale=chute * p[P.CP_OFFSET])
        assert force[2] == 0.0 and moment[0] == 0.0 and moment[1] == 0.0
        force, moment = SL.projectile_loads3(t, r, v, e, p)
        planar = L.projectile_loads(t, y, vx, vy, phi, p)
        _close(force[:2], planar[:2], scale=shell)
        _close(moment[2], planar[2], scale=max(shell_moment, 1e-300))
        assert force[2] == 0.0 and moment[0] == 0.0 and moment[1] == 0.0


@pytest.mark.parametrize("which", ["paper", "everything_on"])
def test_the_spatial_point_mass_law_in_the_plane_is_the_planar_one(which, base, full):
    p = base if which == "paper" else full
    for t, y, vx, vy, _, _ in _planar_states(14):
        a, power = SL.point_mass_acceleration3(
            t, F.vec(0.0, y, 0.0), F.vec(vx, vy, 0.0), 12.15, 0.05, p
        )
        ax, ay, planar_power = L.point_mass_acceleration(t, y, vx, vy, 12.15, 0.05, p)
        _close(a[:2], [ax, ay])
        assert a[2] == 0.0
        _close(power, planar_power)


def test_the_spatial_apparent_mass_in_the_plane_is_the_planar_one(full):
    for t, y, vx, vy, phi, dphi in _planar_states(2):
        r, v, e = F.vec(0.0, y, 0.0), F.vec(vx, vy, 0.0), F.planar_axis(phi)
        omega = F.vec(0.0, 0.0, -dphi)  # the counter-clockwise rate is −φ̇
        m_a, i_a, force, moment = SA.kirchhoff_terms3(t, r, v, e, omega, full)
        mxx, mxy, myy, a66, fx, fy, mz = am.kirchhoff_terms(t, y, vx, vy, phi, dphi, full)
        a11, a22, _, _, _, _ = am.current_apparent_mass(t, y, full)
        _close([m_a[0, 0], m_a[0, 1], m_a[1, 1], m_a[2, 2]], [mxx, mxy, myy, a22])
        _close(m_a[1, 0], m_a[0, 1], scale=a11)
        assert m_a[0, 2] == m_a[1, 2] == 0.0
        _close(i_a[2, 2], a66)
        assert i_a[0, 0] + i_a[1, 1] == pytest.approx(a66, rel=1e-15)  # I − e eᵀ: trace 2
        _close([force[0], force[1]], [fx, fy])
        assert force[2] == 0.0
        _close(moment[2], mz, scale=max(abs(mz), abs(fx), abs(fy)))
        assert moment[0] == 0.0 and moment[1] == 0.0


def test_the_spatial_wind_in_the_plane_is_the_planar_wind_to_the_last_bit(full):
    for t, y, *_ in _planar_states(3):
        w, dw_dy, dw_dt = SW.wind3(F.vec(7.0, y, -2.0), t, full)
        wx, wy, dwx_dy, dwx_dt, dwy_dt = W.wind(y, t, full)
        assert (w[0], w[1], w[2]) == (wx, wy, 0.0)
        assert (dw_dy[0], dw_dy[1], dw_dy[2]) == (dwx_dy, 0.0, 0.0)
        assert (dw_dt[0], dw_dt[1], dw_dt[2]) == (dwx_dt, dwy_dt, 0.0)


def test_the_ball_joint_riser_in_the_plane_is_the_planar_riser(base):
    from crosscheck.physics.geometry import minimal_from_maximal

    p = base.copy()
    p[P.ELASTIC], p[P.RISER_K], p[P.RISER_C], p[P.RISER_MODE] = 1.0, 2e4, 30.0, P.AUTO
    rng = np.random.default_rng(4)
    for _ in range(N_STATES):
        rp, rb = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        phi_p, phi_b, dphi_p, dphi_b = rng.uniform(-3, 3, 4)
        vp, vb = rng.uniform(-50, 50, 2), rng.uniform(-50, 50, 2)
        _, dq, length, rate = minimal_from_maximal(
            rp[None], np.array([phi_p]), rb[None], np.array([phi_b]),
            vp[None], np.array([dphi_p]), vb[None], np.array([dphi_b]), p,
        )  # fmt: skip
        chord = (rb - p[P.LB] * F.planar_axis(phi_b)[:2]) - (
            rp + p[P.LP] * F.planar_axis(phi_p)[:2]
        )
        phi_c = -math.atan2(chord[1], chord[0])
        tension, d, d_dot, f_p, m_p, f_b, m_b = SR.elastic_riser_loads(
            F.vec(*rp, 0.0), F.planar_axis(phi_p), F.vec(*vp, 0.0), F.vec(0.0, 0.0, -dphi_p),
            F.vec(*rb, 0.0), F.planar_axis(phi_b), F.vec(*vb, 0.0), F.vec(0.0, 0.0, -dphi_b), p,
        )  # fmt: skip
        _close(d, length[0])
        _close(d_dot, rate[0], scale=100.0)  # the speeds and lever-arm speeds, m/s
        assert tension == R.elastic_tension(d, d_dot, p)
        _close(f_p[:2], tension * F.planar_axis(phi_c)[:2], scale=max(abs(tension), 1.0))
        assert f_p[2] == 0.0 and np.all(f_b == -f_p)
        # the planar moment of a pull +T e(φc) at C about P's CM: lp e(φp) × T e(φc), ccw
        planar_mp = p[P.LP] * tension * math.sin(phi_p - phi_c)
        _close(m_p[2], planar_mp, scale=max(abs(tension), 1.0))
        # and of −T e(φc) at A about B's CM: (−lb e(φb)) × (−T e(φc))
        planar_mb = p[P.LB] * tension * math.sin(phi_b - phi_c)
        _close(m_b[2], planar_mb, scale=max(abs(tension), 1.0))
        # the rigid riser's tension from B's Newton equation
        a_b, f_bx = rng.uniform(-100, 100, 2), rng.uniform(-500, 500, 2)
        planar = R.tension_from_projectile(12.0, *a_b, *f_bx, phi_c)
        t3, transverse = SR.tension_from_projectile3(
            12.0, F.vec(*a_b, 0.0), F.vec(*f_bx, 0.0), F.planar_axis(phi_c)
        )
        scale = np.max(np.abs(12.0 * a_b - f_bx))
        _close(t3, planar[0], scale=scale)
        _close(transverse[:2], planar[1] * F.planar_normal(phi_c)[:2], scale=scale)


@pytest.mark.parametrize("wind", [False, True])
def test_the_spatial_deployment_state_in_the_plane_is_the_planar_one(wind, base, full):
    p = full if wind else base
    for t, y, vx, vy, _, _ in _planar_states(5, 50):
        vx = abs(vx) + 40.0  # downrange through the air: the body z-axis is +z, as in the plane
        planar = chain_state(t, 100.0, y, vx, vy, p)
        s = spatial_chain_state(t, F.vec(100.0, y, 0.0), F.vec(vx, vy, 0.0), p)
        _close(s.r_p[:2], planar.q[:2])
        _close(s.v_p[:2], planar.dq[:2])
        assert s.r_p[2] == 0.0 and s.v_p[2] == 0.0
        assert s.airspeed == pytest.approx(planar.airspeed, rel=4 * ULP)
        phi = planar.q[2]
        for q in (s.q_p, s.q_b):
            _close(q, F.planar_quaternion(phi), scale=1.0)
            _close(F.body_axis(q), F.planar_axis(phi), scale=1.0)
            _close(F.rotation_matrix(q)[:, 1], F.planar_normal(phi), scale=1.0)
        assert np.all(s.omega_p == 0.0) and np.all(s.omega_b == 0.0)


def test_the_spatial_ballistic_phase_in_the_plane_is_the_planar_one(paper, base):
    from crosscheck.physics.deployment import ballistic_path
    from crosscheck.physics.spatial_deployment import spatial_ballistic_path

    planar = ballistic_path(paper.flight, base)
    spatial = spatial_ballistic_path(paper.flight, base)
    assert spatial.t[-1] == planar.t[-1]
    assert np.all(spatial.r[:, 2] == 0.0) and np.all(spatial.v[:, 2] == 0.0)
    # the same integrator on 6 states instead of 4: its error norm, and so its steps, differ
    end = np.array([planar.x[-1], planar.y[-1]])
    assert np.max(np.abs(spatial.r[-1, :2] - end)) < 1e-6  # m, after 61 s and 13 km
    assert np.max(np.abs(spatial.v[-1, :2] - [planar.vx[-1], planar.vy[-1]])) < 1e-8


def test_the_spatial_apparent_energy_in_the_plane_is_the_planar_one(full):
    for t, y, vx, vy, phi, dphi in _planar_states(12):
        r, v, e = F.vec(0.0, y, 0.0), F.vec(vx, vy, 0.0), F.planar_axis(phi)
        spatial = SA.apparent_energy3(t, r, v, e, F.vec(0.0, 0.0, -dphi), full)
        planar = am.apparent_energy(t, y, vx, vy, phi, dphi, full)
        scale = am.current_apparent_mass(t, y, full)[0] * (vx * vx + vy * vy + 1e3)
        for a, b in zip(spatial, planar, strict=True):
            _close(a, b, scale=scale)


def test_the_apparent_energy_rate_is_the_time_derivative_at_a_fixed_state(full):
    """∂T_a/∂t of the inflation and the gust, at fixed (r, v, e, ω), against a central
    difference of T_a(t) = ½ uᵀ M_a u + ½ ωᵀ I_a ω with u = v − w(r, t)."""
    p = full.copy()
    p[P.GUST_AZ], p[P.WIND_DIRECTION] = 2.5, 0.8
    rng = np.random.default_rng(13)
    h = 1e-6
    for _ in range(40):
        t = 61.0 + rng.uniform(0.2, 3.8)  # filling and inside the gust
        r = F.vec(0.0, rng.uniform(300.0, 4000.0), 0.0)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        v, omega = rng.normal(size=3) * 60.0, rng.normal(size=3) * 3.0

        def energy(tt, r=r, v=v, e=e, omega=omega):
            a11, a22, a66, _, _, _ = am.current_apparent_mass(tt, r[1], p)
            return SA.apparent_kinetic_energy(v - SW.wind3(r, tt, p)[0], e, omega, a11, a22, a66)

        _, dT_dt, _ = SA.apparent_energy3(t, r, v, e, omega, p)
        fd = (energy(t + h) - energy(t - h)) / (2 * h)
        assert dT_dt == pytest.approx(fd, rel=1e-6, abs=1e-6 * energy(t))


def test_the_spatial_energy_balance_in_the_plane_is_the_planar_one(full):
    from crosscheck.physics import energy as E
    from crosscheck.physics import spatial_energy as SE

    p = full.copy()
    p[P.ELASTIC], p[P.RISER_K], p[P.RISER_C], p[P.RISER_MODE] = 1.0, 2e4, 30.0, P.AUTO
    p[P.IAX_P], p[P.IAX_B] = 0.002, 0.03  # unused in the plane: no spin
    rng = np.random.default_rng(16)
    for t, y, vx, vy, phi, dphi in _planar_states(17, 50):
        xb, yb, vxb, vyb, phib, dphib, d, d_dot = rng.uniform(-3, 3, 8)
        yb += y - 1.5
        d = 1.0 + 0.01 * d
        loads = rng.normal(size=6) * 100.0
        h = SE.jacobi3(
            t, F.vec(0.0, y, 0.0), F.vec(vx, vy, 0.0), F.planar_axis(phi),
            F.vec(0.0, 0.0, -dphi), F.vec(xb, yb, 0.0), F.vec(vxb, vyb, 0.0),
            F.planar_axis(phib), F.vec(0.0, 0.0, -dphib), d, p,
        )  # fmt: skip
        planar = E.jacobi(t, 0.0, y, vx, vy, phi, dphi, xb, yb, vxb, vyb, phib, dphib, d, p)
        _close(h, planar)
        tension = R.elastic_tension(d, d_dot, p)
        rate = SE.power3(
            t, F.vec(0.0, y, 0.0), F.vec(vx, vy, 0.0), F.planar_axis(phi),
            F.vec(0.0, 0.0, -dphi), F.vec(*loads[:2], 0.0), F.vec(0.0, 0.0, loads[2]),
            F.vec(vxb, vyb, 0.0), F.vec(0.0, 0.0, -dphib), F.vec(*loads[3:5], 0.0),
            F.vec(0.0, 0.0, loads[5]), tension, d, d_dot, p,
        )  # fmt: skip
        planar = E.power(
            t, y, vx, vy, phi, dphi, *loads[:3], vxb, vyb, dphib, *loads[3:], tension, d, d_dot, p
        )
        _close(rate, planar, scale=np.abs(loads).max() * 300.0 + abs(planar))


def test_a_spinning_body_keeps_its_rotational_energy_split():
    """½ωᵀIω of the axisymmetric inertia: the spin's ½ I_ax (ω·e)² plus the transverse
    ½ J |ω_⊥|², against the body-axes diag(I_ax, J, J) of a random orientation."""
    from crosscheck.physics import spatial_energy as SE

    rng = np.random.default_rng(18)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        rot = F.rotation_matrix(q)
        omega = rng.normal(size=3) * 10.0
        inertia = rot @ np.diag([0.03, 0.058, 0.058]) @ rot.T
        expected = 0.5 * omega @ inertia @ omega
        assert SE.rotational_energy(omega, F.body_axis(q), 0.03, 0.058) == pytest.approx(
            expected, rel=1e-13
        )


# ----------------------------------------------------------------------------- Munk moment
def test_the_munk_moment_has_its_closed_form_sign_and_magnitude():
    """e = x̂, u = U (cos α, sin α, 0): −u × (M_a u) = (a11 − a22) U² cos α sin α ẑ, which turns
    the axis toward the flow when a11 > a22 (the drogue's k11 = 1.1 > k22 = 0.3)."""
    a11, a22, speed = 1.1, 0.3, 80.0
    for alpha in (0.1, 0.7, 2.0, -0.4):
        u = speed * F.vec(math.cos(alpha), math.sin(alpha), 0.0)
        m = SA.munk_moment(u, F.vec(1.0, 0.0, 0.0), a11, a22)
        closed = (a11 - a22) * speed**2 * math.cos(alpha) * math.sin(alpha)
        assert m[2] == pytest.approx(closed, rel=1e-14) and m[0] == m[1] == 0.0
        mu = SA.translational_tensor(F.vec(1.0, 0.0, 0.0), a11, a22) @ u
        assert np.allclose(m, -np.cross(u, mu), rtol=1e-14, atol=0.0)
    # toward the flow: positive about +z for a flow above the axis (α > 0, |α| < π/2)
    u = F.vec(1.0, 0.2, 0.0)
    assert SA.munk_moment(u, F.vec(1.0, 0.0, 0.0), a11, a22)[2] > 0.0
    assert SA.munk_moment(u, F.vec(1.0, 0.0, 0.0), a22, a11)[2] < 0.0


def _rotate(v, axis, angle):
    """Rodrigues: v rotated by ``angle`` about the unit ``axis``."""
    axis = axis / np.linalg.norm(axis)
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)


def test_the_munk_moment_is_the_energy_gradient_of_a_rotation():
    """Lagrange's ∂T_a/∂θ for a rotation of e by θ about each world axis, at fixed u, is the
    Munk moment's component about that axis (an independent check of its sign)."""
    rng = np.random.default_rng(6)
    for _ in range(50):
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        u = rng.normal(size=3) * 60.0
        a11, a22 = rng.uniform(0.1, 2.0, 2)
        m = SA.munk_moment(u, e, a11, a22)
        h = 1e-6
        for k in range(3):
            axis = np.eye(3)[k]
            energy = [
                SA.apparent_kinetic_energy(u, _rotate(e, axis, s * h), np.zeros(3), a11, a22, 0.0)
                for s in (1.0, -1.0)
            ]
            grad = (energy[0] - energy[1]) / (2 * h)
            assert m[k] == pytest.approx(grad, rel=1e-6, abs=1e-6 * np.linalg.norm(m))
        assert abs(m @ e) <= 1e-12 * np.linalg.norm(m)


# ----------------------------------------------------------------------------- tensor rates
def test_the_apparent_mass_rates_are_the_finite_differences(full):
    """Ṁ_a and İ_a (rotation of e with ω and the inflation's ȧ) against central differences
    of M_a(e(t), a(t)) and I_a(e(t), a66(t)) along a rotation at constant ω."""
    rng = np.random.default_rng(7)
    y, h = 2500.0, 1e-6
    for _ in range(30):
        t = 61.0 + rng.uniform(0.2, 4.5)  # filling: every ȧ is nonzero
        e0 = rng.normal(size=3)
        e0 /= np.linalg.norm(e0)
        omega = rng.normal(size=3) * 2.0

        def tensors(dt, e0=e0, omega=omega, t=t):
            e = _rotate(e0, omega, np.linalg.norm(omega) * dt)
            a11, a22, a66, _, _, _ = am.current_apparent_mass(t + dt, y, full)
            return SA.translational_tensor(e, a11, a22), SA.rotational_tensor(e, a66)

        a11, a22, a66, d11, d22, d66 = am.current_apparent_mass(t, y, full)
        assert min(d11, d22, d66) > 0.0
        (mp, ip), (mm, im) = tensors(h), tensors(-h)
        rate_m = SA.translational_rate(e0, omega, a11, a22, d11, d22)
        rate_i = SA.rotational_rate(e0, omega, a66, d66)
        assert np.allclose(rate_m, (mp - mm) / (2 * h), rtol=0, atol=1e-7 * np.abs(rate_m).max())
        assert np.allclose(rate_i, (ip - im) / (2 * h), rtol=0, atol=1e-7 * np.abs(rate_i).max())


def test_the_kirchhoff_terms_are_the_tensor_rates_in_still_air(base):
    """Without wind the force is −Ṁ_a u and the moment the Munk moment minus İ_a ω (the
    world-frame derivative of I_a ω at constant ω)."""
    p = _everything_on(base)
    p[P.WIND_PROFILE] = P.NO_WIND
    rng = np.random.default_rng(8)
    for _ in range(50):
        t, r = 61.0 + rng.uniform(0.0, 6.0), F.vec(0.0, rng.uniform(100, 5000), 0.0)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        v, omega = rng.normal(size=3) * 80.0, rng.normal(size=3) * 3.0
        _, _, force, moment = SA.kirchhoff_terms3(t, r, v, e, omega, p)
        a11, a22, a66, d11, d22, d66 = am.current_apparent_mass(t, r[1], p)
        rate_m = SA.translational_rate(e, omega, a11, a22, d11, d22)
        rate_i = SA.rotational_rate(e, omega, a66, d66)
        assert np.allclose(force, -rate_m @ v, rtol=1e-13, atol=1e-13 * np.abs(force).max())
        expected = SA.munk_moment(v, e, a11, a22) - rate_i @ omega
        assert np.allclose(moment, expected, rtol=0, atol=1e-13 * np.abs(expected).max())


# ----------------------------------------------------------------------------- covariance, spin
def _random_spatial(rng):
    t = 61.0 + rng.uniform(0.0, 8.0)
    # horizontal positions near the origin: a rotation of a far point rounds its
    # coordinates, and a stiff riser turns that rounding of d into tension
    r = F.vec(rng.uniform(-10, 10), rng.uniform(200, 5000), rng.uniform(-10, 10))
    e = rng.normal(size=3)
    e /= np.linalg.norm(e)
    return t, r, rng.normal(size=3) * 80.0, e, rng.normal(size=3) * 4.0


def _loads(t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, p):
    """Every spatial load of both bodies and the elastic riser's, as one list of vectors."""
    _, _, f_p, m_p = SL.parachute_forces3(t, r_p, v_p, e_p, w_p, p)
    f_b, m_b = SL.projectile_loads3(t, r_b, v_b, e_b, p)
    _, _, _, rf_p, rm_p, rf_b, rm_b = SR.elastic_riser_loads(
        r_p, e_p, v_p, w_p, r_b, e_b, v_b, w_b, p
    )
    return [f_p, m_p, f_b, m_b, rf_p, rm_p, rf_b, rm_b]


@pytest.fixture(scope="module")
def spatial_p(full):
    p = full.copy()
    p[P.SPATIAL], p[P.AZIMUTH], p[P.WIND_DIRECTION], p[P.GUST_AZ] = 1.0, 0.3, 1.2, 3.0
    p[P.ELASTIC], p[P.RISER_K], p[P.RISER_C], p[P.RISER_MODE] = 1.0, 2e4, 30.0, P.TAUT
    return p


def test_rotating_the_state_about_the_vertical_rotates_the_loads(spatial_p):
    """Adding Δψ to every azimuth (line of fire, wind direction, the gust's (A_x, A_z)) and
    rotating the state by the same Δψ rotates every load, to 1e-12 of its size."""
    rng = np.random.default_rng(9)
    for _ in range(100):
        dpsi = rng.uniform(-math.pi, math.pi)
        t, r_p, v_p, e_p, w_p = _random_spatial(rng)
        _, r_b, v_b, e_b, w_b = _random_spatial(rng)
        r_b = r_p + 1.5 * e_p + rng.normal(size=3) * 0.1  # a taut riser
        before = _loads(t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, spatial_p)
        q = spatial_p.copy()
        q[P.AZIMUTH] += dpsi
        q[P.WIND_DIRECTION] += dpsi
        gust = F.rotate_about_vertical([spatial_p[P.GUST_AX], 0.0, spatial_p[P.GUST_AZ]], dpsi)
        q[P.GUST_AX], q[P.GUST_AZ] = gust[0], gust[2]
        rot = [F.rotate_about_vertical(x, dpsi) for x in (r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b)]
        after = _loads(t, *rot, q)
        for x, y in zip(before, after, strict=True):
            assert np.linalg.norm(x) > 0.0
            assert np.allclose(
                F.rotate_about_vertical(x, dpsi), y, rtol=0, atol=1e-12 * np.linalg.norm(x)
            )


def test_a_spin_about_a_body_axis_has_no_load_moment_about_it(spatial_p):
    """No aerodynamic, apparent-mass or riser moment about a body's own axis (MODEL.md
    §11.3), whatever the spin: each body's ω·e is constant."""
    rng = np.random.default_rng(10)
    for _ in range(100):
        t, r_p, v_p, e_p, w_p = _random_spatial(rng)
        _, _, v_b, e_b, w_b = _random_spatial(rng)
        w_p = w_p + 50.0 * e_p  # a fast spin
        w_b = w_b + 200.0 * e_b
        r_b = r_p + 1.5 * e_p + rng.normal(size=3) * 0.1
        f_p, m_p, f_b, m_b, rf_p, rm_p, rf_b, rm_b = _loads(
            t, r_p, v_p, e_p, w_p, r_b, v_b, e_b, w_b, spatial_p
        )
        for moment, e in ((m_p, e_p), (rm_p, e_p), (m_b, e_b), (rm_b, e_b)):
            assert np.linalg.norm(moment) > 0.0
            assert abs(moment @ e) <= 1e-13 * np.linalg.norm(moment)


# ----------------------------------------------------------------------------- riser
def test_the_elastic_riser_is_tension_only(base):
    p = base.copy()
    p[P.ELASTIC], p[P.RISER_K], p[P.RISER_C], p[P.RISER_MODE] = 1.0, 2e4, 30.0, P.AUTO
    lc, lp, lb = p[P.LC], p[P.LP], p[P.LB]
    ex, zero = F.vec(1.0, 0.0, 0.0), F.vec(0.0, 0.0, 0.0)

    def pull(stretch, closing_speed):
        r_b = F.vec(lp + lc + stretch + lb, 0.0, 0.0)
        return SR.elastic_riser_loads(
            zero, ex, zero, zero, r_b, ex, F.vec(-closing_speed, 0.0, 0.0), zero, p
        )

    tension, d, d_dot, f_p, m_p, f_b, m_b = pull(-0.01, 0.0)  # slack: shorter than lc
    assert d < lc and tension == 0.0 and not f_p.any() and not f_b.any()
    tension, *_, f_p, _, f_b, _ = pull(0.001, 5.0)  # stretched but closing fast: law < 0
    assert 2e4 * 0.001 - 30.0 * 5.0 < 0.0 and tension == 0.0 and not f_p.any()
    tension, d, d_dot, f_p, m_p, f_b, m_b = pull(0.01, -1.0)  # taut and opening
    assert tension == pytest.approx(2e4 * 0.01 + 30.0 * 1.0, rel=1e-9)
    assert f_p[0] == pytest.approx(tension) and f_b[0] == -f_p[0]
    assert not m_p.any() and not m_b.any()  # the pull along both axes: no moment


def test_the_riser_exerts_no_net_moment_on_the_system(spatial_p):
    """The pair of pulls ±T ê acts along the line C A, so the riser's loads on P and B, with
    their moments, sum to no force and no moment about any point: the system's angular
    momentum is the loads' business alone."""
    rng = np.random.default_rng(15)
    for _ in range(100):
        t, r_p, v_p, e_p, w_p = _random_spatial(rng)
        _, _, v_b, e_b, w_b = _random_spatial(rng)
        r_b = r_p + 1.5 * e_p + rng.normal(size=3) * 0.3
        tension, _, _, f_p, m_p, f_b, m_b = SR.elastic_riser_loads(
            r_p, e_p, v_p, w_p, r_b, e_b, v_b, w_b, spatial_p
        )
        assert tension != 0.0 and np.all(f_p + f_b == 0.0)  # TAUT: the law, whatever its sign
        total = np.cross(r_p, f_p) + m_p + np.cross(r_b, f_b) + m_b
        scale = abs(tension) * (np.linalg.norm(r_p) + np.linalg.norm(r_b))
        assert np.linalg.norm(total) <= 1e-13 * scale


def test_the_massless_riser_carries_no_transverse_force():
    """B's acceleration under F_b − T ê gives T back and a zero transverse residual; a
    transverse part of the acceleration shows up as the residual, exactly."""
    rng = np.random.default_rng(11)
    for _ in range(100):
        e_c = rng.normal(size=3)
        e_c /= np.linalg.norm(e_c)
        f_b, tension, mb = rng.normal(size=3) * 300.0, rng.uniform(-50, 2000), 12.0
        a_b = (f_b - tension * e_c) / mb
        t3, transverse = SR.tension_from_projectile3(mb, a_b, f_b, e_c)
        assert t3 == pytest.approx(tension, rel=1e-12, abs=1e-10)
        assert np.linalg.norm(transverse) <= 1e-12 * (np.linalg.norm(f_b) + abs(tension))
        side = np.cross(e_c, rng.normal(size=3))
        t3, transverse = SR.tension_from_projectile3(mb, a_b + side / mb, f_b, e_c)
        assert t3 == pytest.approx(tension, rel=1e-12, abs=1e-10)
        assert np.allclose(transverse, side, rtol=0, atol=1e-11 * np.linalg.norm(f_b))


# ----------------------------------------------------------------------------- angle, frames
def test_the_total_angle_of_attack_keeps_its_digits_near_alignment():
    e = F.vec(1.0, 0.0, 0.0)
    for alpha in (1e-12, 1e-8, 1e-3, 1.0, 3.0):
        u = 90.0 * F.vec(math.cos(alpha), math.sin(alpha) * 0.6, math.sin(alpha) * 0.8)
        a, kappa = SL.total_angle_of_attack(u, e)
        assert a == pytest.approx(alpha, rel=1e-13)
        assert kappa == pytest.approx(alpha / math.sin(alpha), rel=1e-13)
    assert SL.total_angle_of_attack(F.vec(0.0, 0.0, 0.0), e) == (0.0, 1.0)
    assert SL.total_angle_of_attack(F.vec(5.0, 0.0, 0.0), e) == (0.0, 1.0)
    backwards = F.vec(-5.0, 0.0, 0.0)
    assert SL.flying_backwards(backwards, e) and not SL.flying_backwards(-backwards, e)
    assert SL.total_angle_of_attack(backwards, e)[0] == math.pi


def test_a_vertical_axis_is_oriented_by_the_line_of_fire():
    """|û × ŷ| < 1e-9: the body's z-axis is d̂ × ŷ made normal to û (MODEL.md §11.4); the frame
    is a proper rotation with its x-axis along û, and it is continuous with the tilted one."""
    for psi in (0.0, 0.7, -2.5):
        d = F.horizontal(psi)
        for u in (F.vec(0.0, -1.0, 0.0), F.vec(1e-12, -1.0, 3e-13), F.vec(0.0, 1.0, 0.0)):
            u = u / np.linalg.norm(u)
            frame = F.axis_frame(u, d)
            assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-15)
            assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-15)
            assert np.allclose(frame[:, 0], u, atol=0)
            k = np.cross(d, [0.0, 1.0, 0.0])
            assert np.allclose(frame[:, 2], k, atol=1e-11)
            q = F.quaternion_from_matrix(frame)
            assert np.allclose(F.rotation_matrix(q), frame, atol=1e-15)
