"""Pack a scenario into one flat float array for the compiled kernels.

The indices are module constants so that numba folds them at compile time.  Nothing here
does I/O; :func:`pack` is the only place that reads the scenario's physical values for the
kernels, so every backend sees exactly the same numbers.
"""

from __future__ import annotations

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
LC = 22  # riser length
STOP_ALTITUDE = 23
DESIGN_ALTITUDE = 24  # the paper's design-point altitude (1000 m), recorded as an event
N_PARAMS = 25

DESIGN_POINT_ALTITUDE = 1000.0  # m, the paper's design requirement (§4)
DESIGN_POINT_SPEED = 85.0  # m/s


def pack(scenario) -> np.ndarray:
    """The scenario's physical parameters as a float64 array indexed by this module's names."""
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
    p[DESIGN_ALTITUDE] = DESIGN_POINT_ALTITUDE
    return p
