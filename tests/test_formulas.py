"""One home per formula (issue 26 §2): the moved formulas give the numbers they gave where
they were copied, and their callers share them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosscheck.physics import params as P
from crosscheck.physics.apparent_mass import parachute_diameter
from crosscheck.physics.deployment import prepare
from crosscheck.physics.energy import PowerTerms, power_from
from crosscheck.physics.inflation import area_fraction, canopy_diameter, fill_time
from crosscheck.physics.loads import (
    drag_area,
    drag_constant,
    dynamic_pressure,
    parachute_drag_area,
    projectile_drag_area,
    terminal_speed,
)
from crosscheck.physics.riser import (
    AxialMode,
    axial_frequency,
    axial_mode,
    damping_ratio,
    dissipated_power,
    reduced_mass,
)
from crosscheck.scenario import load_scenario

from .conftest import MODELS, VERIFICATION

OPENING = MODELS / "zhu_liu_2009_opening.toml"


def test_power_from_takes_named_terms_and_gives_the_same_bits():
    """The 17 floats of the energy rate are named (a numba-friendly named tuple, fields in the
    old positional order) and the rate is the old sum, bit for bit."""
    assert PowerTerms._fields == (
        "vxp", "vyp", "dphip", "fpx", "fpy", "mzp", "vxb", "vyb", "dphib", "fbx", "fby", "mzb",
        "tension", "d", "d_dot", "dT_dt", "frozen",
    )  # fmt: skip
    _, p = prepare(load_scenario(OPENING))
    rng = np.random.default_rng(26)
    for _ in range(20):
        x = rng.normal(size=17) * 10.0 ** rng.integers(-3, 4, size=17)
        x[13] = p[P.LC] * (1.0 + abs(x[13]) * 1e-3)  # d: a stretched riser
        (vxp, vyp, dphip, fpx, fpy, mzp, vxb, vyb, dphib, fbx, fby, mzb) = x[:12]
        tension, d, d_dot, dT_dt, frozen = x[12:]
        old = fpx * vxp + fpy * vyp - mzp * dphip + fbx * vxb + fby * vyb - mzb * dphib
        old = old + dissipated_power(tension, d, d_dot, p) - dT_dt + frozen
        assert power_from(PowerTerms(*x), p) == old


def test_the_canopy_diameter_has_one_formula():
    """dp = √(4S/π) for the apparent mass and for the fill time t_f = n·dp/v_d."""
    scenario = load_scenario(OPENING)
    start, p = prepare(scenario)
    sp = scenario.parachute.reference_area
    assert canopy_diameter(sp) == math.sqrt(4.0 * sp / math.pi)
    assert parachute_diameter(p) == canopy_diameter(sp)
    n = scenario.inflation.fill_constant
    assert (
        p[P.FILL_TIME]
        == fill_time(scenario, start.airspeed)
        == n * canopy_diameter(sp) / (start.airspeed)
    )


def test_the_dead_design_point_code_is_gone():
    for name in ("design_speed", "DESIGN_POINT_ALTITUDE", "DESIGN_POINT_SPEED", "fill_time"):
        assert not hasattr(P, name), name


def test_the_drag_areas_and_the_terminal_speed_have_one_formula():
    """The report's terminal speed and the analytic vertical descent's are the physics's, on
    the drag areas the point-mass law takes."""
    from crosscheck.report.metrics import terminal_speed as report_terminal_speed
    from crosscheck.verification import vertical_descent

    scenario = load_scenario(VERIFICATION / "steady_descent.toml")
    _, p = prepare(scenario)
    rho = float(p[P.DENSITY])
    cd_area = parachute_drag_area(p) + projectile_drag_area(p)
    assert parachute_drag_area(p) == p[P.CTP] * p[P.SP]
    assert projectile_drag_area(p) == p[P.CDB] * p[P.SB]
    assert drag_area(p[P.DEPLOY_TIME] + 1.0, p) == cd_area  # a full canopy
    assert drag_constant(rho, cd_area) == dynamic_pressure(rho, 1.0) * cd_area
    mass = p[P.MP] + p[P.MB]
    vs = terminal_speed(mass, p[P.G], rho, cd_area)
    assert vs == pytest.approx(math.sqrt(mass * p[P.G] / (0.5 * rho * cd_area)), rel=1e-15)
    assert vertical_descent(scenario).terminal_speed == vs
    assert report_terminal_speed(p, 1000.0) == vs  # constant density: any altitude
    full = area_fraction(p[P.DEPLOY_TIME] + 1.0, p)[0]
    assert report_terminal_speed(p, 1000.0, parachute_only=True) == terminal_speed(
        mass, p[P.G], rho, parachute_drag_area(p) * full
    )


def test_the_axial_mode_has_one_formula():
    """μ, ω, ζ, π/ω and Δv√(kμ): the riser section of the report, the analytic snatch and the
    step choices take them from physics.riser."""
    from crosscheck.report.sections import Riser
    from crosscheck.verification import snatch

    scenario = load_scenario(OPENING)
    _, p = prepare(scenario)
    mp, mb = scenario.parachute.mass, scenario.projectile.mass
    assert reduced_mass(p) == mp * mb / (mp + mb)
    mode = axial_mode(p)
    assert axial_frequency(p) == mode.omega == math.sqrt(p[P.RISER_K] / reduced_mass(p))
    assert damping_ratio(p) == mode.damping_ratio
    section = Riser(
        length=1.0,
        stiffness=mode.stiffness,
        damping=mode.damping,
        stretch_speed=mode.stretch_speed,
        reduced_mass=mode.reduced_mass,
        window=0.1,
        deploy_time=61.0,
        output_step=0.01,
        rows=(),
        spread={},
        absent=(),
    )
    assert section.mode == mode
    assert (section.omega, section.half_period) == (mode.omega, mode.half_period)
    assert (section.damping_ratio, section.analytic_snatch) == (
        mode.damping_ratio,
        mode.snatch_peak,
    )
    undamped = snatch(load_scenario(VERIFICATION / "snatch.toml"))
    assert undamped.mode == AxialMode(undamped.k, 0.0, undamped.mu, undamped.dv)
    assert undamped.peak == undamped.dv * math.sqrt(undamped.k * undamped.mu)
