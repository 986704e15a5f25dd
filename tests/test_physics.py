"""The shared physics against published values and first principles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.physics import params as P
from crosscheck.physics.apparent_mass import apparent_mass, parachute_diameter
from crosscheck.physics.atmosphere import isa_density, isa_density_gradient
from crosscheck.physics.deployment import deployment_state
from crosscheck.physics.geometry import angle_of_attack, projectile_state, wrap_angle
from crosscheck.physics.loads import parachute_aero, projectile_aero

# ICAO / U.S. Standard Atmosphere 1976 densities by geopotential altitude, kg/m³ (the flat-
# Earth model with constant g takes the altitude as geopotential)
ISA_TABLE = [
    (0.0, 1.2250),
    (1000.0, 1.1117),
    (5000.0, 0.73612),
    (11000.0, 0.36392),
    (15000.0, 0.19367),
    (20000.0, 0.088035),
    (-1000.0, 1.3470),
]


@pytest.mark.parametrize(("h", "rho"), ISA_TABLE)
def test_isa_density_matches_the_1976_table(h, rho):
    assert isa_density(h) == pytest.approx(rho, rel=2e-4)


@pytest.mark.parametrize("h", [500.0, 10999.0, 11001.0, 18000.0])
def test_isa_gradient_is_the_derivative(h):
    d = 1e-3
    fd = (isa_density(h + d) - isa_density(h - d)) / (2 * d)
    assert isa_density_gradient(h) == pytest.approx(fd, rel=1e-6)


def test_apparent_mass_formulas(paper):
    p = P.pack(paper)
    dp = parachute_diameter(p)
    assert dp == pytest.approx(math.sqrt(4 * 0.062 / math.pi))
    a11, a22, a66 = apparent_mass(1.0, p)
    vf = math.pi * dp**3 / 12
    assert a11 == pytest.approx(1.1 * vf) and a22 == pytest.approx(0.3 * vf)
    assert a66 == pytest.approx(0.34 * vf * dp**2 / 16)


def test_wrap_and_angle_of_attack():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    # axis rotated 0.1 rad counter-clockwise from a horizontal flight path: α = +0.1
    assert angle_of_attack(-0.1, 10.0, 0.0) == pytest.approx(0.1)
    assert angle_of_attack(0.3, 0.0, 0.0) == 0.0


def test_parachute_loads_drag_along_axis_and_restoring_moment(paper):
    p = P.pack(paper)
    v = 50.0
    fx, fy, m = parachute_aero(v, 0.0, 0.0, 1.0, 0.062, p)
    assert fx == pytest.approx(-0.5 * v * v * 0.062 * 0.71) and fy == pytest.approx(0.0)
    assert m == pytest.approx(0.0)
    # pitched up by 5°: the normal force is 0.013·5 q S along n, the moment restores (cw < 0)
    fx, fy, m = parachute_aero(v, 0.0, -math.radians(5.0), 1.0, 0.062, p)
    yn = 0.5 * v * v * 0.062 * 0.013 * 5.0
    n = (math.sin(-math.radians(5.0)), math.cos(-math.radians(5.0)))
    e = (math.cos(-math.radians(5.0)), -math.sin(-math.radians(5.0)))
    xt = 0.5 * v * v * 0.062 * 0.71
    assert fx == pytest.approx(-xt * e[0] + yn * n[0])
    assert fy == pytest.approx(-xt * e[1] + yn * n[1])
    assert m == pytest.approx(-yn * 0.05) and m < 0


def test_projectile_drag_opposes_velocity(paper):
    p = P.pack(paper)
    fx, fy, m = projectile_aero(30.0, -40.0, 0.9, 1.2, p)
    q = 0.5 * 1.2 * 2500.0 * 0.016972 * 0.8
    assert np.allclose([fx, fy], [-q * 0.6, q * 0.8]) and m == 0.0


def test_deployment_state_is_a_straight_chain_along_the_path(paper):
    s = deployment_state(paper)
    p = P.pack(paper)
    assert s.time == 61.0
    assert np.allclose(s.q[2:], -s.flight_path_angle)
    xb, yb, vxb, vyb = projectile_state(s.q, s.dq, p)
    assert (xb, yb) == pytest.approx((s.x_b, s.y_b), abs=1e-9)
    assert (vxb, vyb) == pytest.approx((s.vx, s.vy))
    # B ahead of P along the velocity
    assert (s.x_b - s.q[0]) * s.vx + (s.y_b - s.q[1]) * s.vy > 0
