"""Every tolerance of the project in one declared table.

``VERIFICATION``: per backend, the accepted error of each analytic verification check.
``AGREEMENT``: per backend, the accepted difference from the reference backend on the
paper's case (used by the tests and the report's verdicts).  A backend missing from a table
has no claim there; the tests check that every registered backend appears in both.
"""

from __future__ import annotations

from types import MappingProxyType

# check -> meaning
#   steady_speed, steady_tension      relative error against the analytic terminal state
#   descent_speed, descent_tension    relative error (tension: of the peak) in the vertical
#                                     deceleration with and without apparent mass
#   free_fall_position                absolute error of B's CM against the parabola, m
#   free_fall_energy                  relative change of the total energy
VERIFICATION = MappingProxyType({
    "lagrange": {"steady_speed": 1e-6, "steady_tension": 1e-6, "descent_speed": 1e-6,
                 "descent_tension": 1e-6, "free_fall_position": 1e-6, "free_fall_energy": 1e-8},
    "newton": {"steady_speed": 1e-6, "steady_tension": 1e-6, "descent_speed": 1e-6,
               "descent_tension": 1e-6, "free_fall_position": 1e-6, "free_fall_energy": 1e-8},
    "symbolic": {"steady_speed": 1e-6, "steady_tension": 1e-6, "descent_speed": 1e-6,
                 "descent_tension": 1e-6, "free_fall_position": 1e-6, "free_fall_energy": 1e-8},
    "exudyn": {"steady_speed": 1e-6, "steady_tension": 1e-6, "descent_speed": 1e-6,
               "descent_tension": 1e-6, "free_fall_position": 1e-6, "free_fall_energy": 1e-8},
    "exudyn-tree": {"steady_speed": 1e-6, "steady_tension": 1e-6, "descent_speed": 1e-6,
                    "descent_tension": 1e-6, "free_fall_position": 1e-6,
                    "free_fall_energy": 1e-8},
    "point-mass": {"steady_speed": 1e-6, "descent_speed": 1e-6, "free_fall_position": 1e-6,
                   "free_fall_energy": 1e-8},
    # first-order fixed step (1 ms): the free-fall parabola is off by ½ g·dt·t
    "pymunk": {"steady_speed": 1e-9, "steady_tension": 1e-8, "descent_speed": 2e-4,
               "descent_tension": 1e-3, "free_fall_position": 0.15, "free_fall_energy": 3e-4},
})

# metric -> meaning
#   position_m        max |r_b − r_b,ref| over the descent, m
#   tension_rel_peak  max |T − T_ref| / max T_ref
AGREEMENT = MappingProxyType({
    "lagrange": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
    "newton": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
    "symbolic": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
    "exudyn": {"position_m": 1e-3, "tension_rel_peak": 1e-3},
    "exudyn-tree": {"position_m": 1e-3, "tension_rel_peak": 1e-3},
    "point-mass": {"position_m": 2.0},
    "pymunk": {"position_m": 0.15, "tension_rel_peak": 2e-3},
})


def verification_tolerance(backend: str, check: str) -> float | None:
    """The declared tolerance, or None when the backend makes no claim for that check."""
    return VERIFICATION.get(backend, {}).get(check)
