"""Pack a scenario into one flat float array for the compiled kernels.

The indices are module constants so that numba folds them at compile time.  Nothing here
does I/O; :func:`pack` is the only place that reads the scenario's physical values for the
kernels, so every backend sees exactly the same numbers.

Layout: the fixed slots below (``N_PARAMS`` of them: the planar ones, the wind table's, then
the spatial model's of MODEL.md §11), then any slots a backend appends for its own numerical
settings (``newton``'s Baumgarte gains).  A planar scenario leaves the spatial slots at their
planar values (azimuths 0, no z gust), so that the spatial kernels of a planar scenario are
the planar system embedded in z = 0.
Switches that an integrator sets per segment (``INFLATION_PHASE``, ``RISER_MODE``) are
``AUTO`` (−1) in a packed array: then the physics decides by the time or the state, which is
the right-continuous rule of MODEL.md §10 for samples; an integrator that restarts at a
switching instant sets them, so that no right-hand side evaluation in a segment crosses it.
"""

from __future__ import annotations

import math

import numpy as np

G = 0
ATMOSPHERE = 1  # 0: ISA 1976, 1: constant density
DENSITY = 2  # constant density, kg/m³
MP = 3
JP = 4
LP = 5  # P's CM to confluence point C
CP_OFFSET = 6  # Lp, centre of pressure behind P's CM
SP = 7
CTP = 8
CNP_PER_DEG = 9
K11 = 10
K22 = 11
K66 = 12
AM_WEIGHT = 13  # 1.0 when the apparent-mass weight term of eq. 24 is applied
MB = 14
JB = 15
LB = 16  # A to B's CM
SB = 17
DB = 18
CDB = 19
CLB_PER_RAD = 20
CMB_PER_RAD = 21
LC = 22  # riser length (the unstretched length of an elastic riser)
STOP_ALTITUDE = 23
DESIGN_ALTITUDE = 24  # the design requirement's altitude, recorded as an event (−inf: none)
DEPLOY_TIME = 25  # t_d, s on the scenario's clock
# inflation (MODEL.md §10.1)
INFLATION = 26  # 1.0 with an [inflation] table
S0 = 27  # initial area fraction
AREA_EXPONENT = 28  # j
FILL_TIME = 29  # t_f, s (from fill_time, or fill_constant·dp/v_d at deployment)
INFLATION_PHASE = 30  # AUTO, FILLING or FULL
# elastic riser (MODEL.md §10.2)
ELASTIC = 31  # 1.0 for riser.model = "elastic"
RISER_K = 32  # N/m
RISER_C = 33  # N s/m
STRETCH_SPEED = 34  # Δv, m/s
RISER_MODE = 35  # AUTO, SLACK or TAUT
# wind (MODEL.md §10.3)
WIND_PROFILE = 36  # NO_WIND, CONSTANT, POWER or TABLE
WIND_SPEED = 37
WIND_REF_ALTITUDE = 38
WIND_EXPONENT = 39
GUST = 40  # 1.0 with a [wind.gust] table
GUST_START = 41
GUST_DURATION = 42
GUST_AX = 43
GUST_AY = 44
WIND_TABLE_N = 45  # points in the table profile
WIND_TABLE = 46  # altitudes, then speeds: 2 · WIND_TABLE_MAX slots
WIND_TABLE_MAX = 256
# the spatial model (MODEL.md §11), after the wind table
SPATIAL = WIND_TABLE + 2 * WIND_TABLE_MAX  # 1.0 for simulation.model = "spatial"
AZIMUTH = SPATIAL + 1  # the line of fire's azimuth ψ, rad: d̂ = h(ψ) (§11.3's apparent-mass weight)
IAX_P = SPATIAL + 2  # P's axial inertia, kg m²
IAX_B = SPATIAL + 3  # B's axial inertia, kg m²
SPIN_RATE = SPATIAL + 4  # B's spin about its axis at deployment, rad/s
WIND_DIRECTION = SPATIAL + 5  # the profile blows toward h(direction), rad
GUST_AZ = SPATIAL + 6  # m/s
N_PARAMS = SPATIAL + 7

AUTO = -1.0
FILLING, FULL = 0.0, 1.0
SLACK, TAUT = 0.0, 1.0
NO_WIND, CONSTANT, POWER, TABLE = 0.0, 1.0, 2.0, 3.0
_PROFILES = {"constant": CONSTANT, "power": POWER, "table": TABLE}


def pack(scenario) -> np.ndarray:
    """The scenario's physical parameters as a float64 array indexed by this module's names.

    The deployment time and the fill time need the deployment state:
    :func:`crosscheck.physics.deployment.with_deployment` completes them.
    """
    s = scenario
    p = np.zeros(N_PARAMS)
    p[G] = s.environment.g
    p[ATMOSPHERE] = 0.0 if s.environment.atmosphere == "isa" else 1.0
    p[DENSITY] = s.environment.density or 0.0
    ch, pr = s.parachute, s.projectile
    p[MP], p[JP], p[LP] = ch.mass, ch.inertia, ch.attachment_offset
    p[CP_OFFSET], p[SP], p[CTP] = ch.cp_offset, ch.reference_area, ch.tangential_coefficient
    p[CNP_PER_DEG] = ch.normal_force_slope_per_deg
    p[K11], p[K22], p[K66] = ch.apparent_mass.k11, ch.apparent_mass.k22, ch.apparent_mass.k66
    p[AM_WEIGHT] = 1.0 if ch.apparent_mass_weight else 0.0
    p[MB], p[JB], p[LB] = pr.mass, pr.inertia, pr.attachment_offset
    p[SB], p[DB], p[CDB] = pr.reference_area, pr.reference_length, pr.drag_coefficient
    p[CLB_PER_RAD], p[CMB_PER_RAD] = pr.lift_slope_per_rad, pr.moment_slope_per_rad
    p[LC] = s.riser.length
    p[STOP_ALTITUDE] = s.simulation.stop_altitude
    p[DESIGN_ALTITUDE] = s.design.altitude if s.design is not None else -math.inf
    p[DEPLOY_TIME] = s.deployment.time if s.deployment is not None else s.flight.deploy_time
    p[INFLATION_PHASE] = AUTO
    if s.inflation is not None:
        inf = s.inflation
        p[INFLATION] = 1.0
        p[S0], p[AREA_EXPONENT] = inf.initial_area_fraction, inf.area_exponent
        p[FILL_TIME] = inf.fill_time if inf.fill_time is not None else math.nan
    p[RISER_MODE] = AUTO
    if s.riser.elastic:
        p[ELASTIC] = 1.0
        p[RISER_K], p[RISER_C] = s.riser.stiffness, s.riser.damping
        p[STRETCH_SPEED] = s.riser.snatch_speed
    if s.wind is not None:
        w = s.wind
        p[WIND_PROFILE] = _PROFILES[w.profile]
        p[WIND_SPEED] = w.speed or 0.0
        p[WIND_REF_ALTITUDE] = w.reference_altitude or 1.0
        p[WIND_EXPONENT] = w.exponent or 0.0
        if w.altitudes is not None:
            n = len(w.altitudes)
            p[WIND_TABLE_N] = n
            p[WIND_TABLE : WIND_TABLE + n] = w.altitudes
            p[WIND_TABLE + WIND_TABLE_MAX : WIND_TABLE + WIND_TABLE_MAX + n] = w.speeds
        if w.gust is not None:
            g = w.gust
            p[GUST] = 1.0
            p[GUST_START], p[GUST_DURATION] = g.start_time, g.duration
            p[GUST_AX], p[GUST_AY] = g.amplitude_x or 0.0, g.amplitude_y or 0.0
            p[GUST_AZ] = g.amplitude_z or 0.0
        p[WIND_DIRECTION] = math.radians(w.direction_deg or 0.0)
    _pack_spatial(s, p)
    return p


def _pack_spatial(s, p: np.ndarray) -> None:
    """The spatial slots (MODEL.md §11.4): the line of fire's azimuth (``[flight]
    azimuth_deg``, else ``[deployment] azimuth_deg``), the axial inertias and the spin.  A
    planar scenario has none of these keys and keeps the zeros."""
    p[SPATIAL] = 1.0 if s.simulation.spatial else 0.0
    source = s.flight if s.flight is not None else s.deployment
    p[AZIMUTH] = math.radians(source.azimuth_deg or 0.0)
    p[IAX_P] = s.parachute.axial_inertia or 0.0
    p[IAX_B] = s.projectile.axial_inertia or 0.0
    p[SPIN_RATE] = s.projectile.spin_rate or 0.0


def time_breakpoints(p: np.ndarray) -> list[float]:
    """Times after deployment at which the right-hand side switches or kinks: the end of
    the filling (ds/dτ jumps) and a gust's start and end.  Sorted, on the scenario's clock."""
    out = []
    if p[INFLATION] != 0.0:
        out.append(p[DEPLOY_TIME] + p[FILL_TIME])
    if p[WIND_PROFILE] != NO_WIND and p[GUST] != 0.0:
        out += [p[GUST_START], p[GUST_START] + p[GUST_DURATION]]
    return sorted(t for t in out if t > p[DEPLOY_TIME])
