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
#   tumbling_energy, tumbling_momentum  relative change of the energy and of the horizontal
#                                     momentum (including the apparent mass's) in the
#                                     tumbling_apparent_mass case
VERIFICATION = MappingProxyType(
    {
        "lagrange": {
            "steady_speed": 1e-6,
            "steady_tension": 1e-6,
            "descent_speed": 1e-6,
            "descent_tension": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
            "tumbling_energy": 1e-10,
            "tumbling_momentum": 1e-10,
        },
        "newton": {
            "steady_speed": 1e-6,
            "steady_tension": 1e-6,
            "descent_speed": 1e-6,
            "descent_tension": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
            "tumbling_energy": 1e-10,
            "tumbling_momentum": 1e-10,
        },
        "symbolic": {
            "steady_speed": 1e-6,
            "steady_tension": 1e-6,
            "descent_speed": 1e-6,
            "descent_tension": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
            "tumbling_energy": 1e-10,
            "tumbling_momentum": 1e-10,
        },
        "exudyn": {
            "steady_speed": 1e-6,
            "steady_tension": 1e-6,
            "descent_speed": 1e-6,
            "descent_tension": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
            "tumbling_energy": 1e-8,
            "tumbling_momentum": 1e-6,
        },
        "exudyn-tree": {
            "steady_speed": 1e-6,
            "steady_tension": 1e-6,
            "descent_speed": 1e-6,
            "descent_tension": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
            "tumbling_energy": 1e-9,
            "tumbling_momentum": 1e-7,
        },
        "point-mass": {
            "steady_speed": 1e-6,
            "descent_speed": 1e-6,
            "free_fall_position": 1e-6,
            "free_fall_energy": 1e-8,
        },
        # first-order fixed step (1 ms): the free-fall parabola is off by ½ g·dt·t
        "pymunk": {
            "steady_speed": 1e-9,
            "steady_tension": 1e-8,
            "descent_speed": 2e-4,
            "descent_tension": 1e-3,
            "free_fall_position": 0.15,
            "free_fall_energy": 3e-4,
            "tumbling_energy": 3e-4,
            "tumbling_momentum": 1e-5,
        },
        # MuJoCo RK4 at 1 ms, the soft riser at solref (2 ms, 1), solimp 0.9999 (measured in
        # brackets).  The tension's error is the impedance's: at deployment the constraint
        # starts at rest (r = ṙ = 0) and delivers d = 0.9999 of the hard force (1 − d = 1e-4);
        # it settles to the exact force within a few time constants.
        "mujoco": {
            "steady_speed": 1e-8,  # (1.8e-9)
            "steady_tension": 3e-4,  # (1.0e-4, the first sample: 1 − d)
            "descent_speed": 3e-8,  # no_apparent_mass (5.7e-9); vertical_deceleration skipped
            "descent_tension": 3e-4,  # (1.0e-4, the first sample)
            "free_fall_position": 1e-9,  # (9.5e-11)
            "free_fall_energy": 1e-12,  # (4.8e-14)
            "tumbling_energy": 5e-10,  # (1.2e-10)
            "tumbling_momentum": 5e-8,  # (1.8e-8: the remainder of the apparent mass, estimated)
        },
    }
)

# metric -> meaning
#   position_m        max |r_b − r_b,ref| over the descent, m
#   tension_rel_peak  max |T − T_ref| / max T_ref
AGREEMENT = MappingProxyType(
    {
        "lagrange": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
        "newton": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
        "symbolic": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
        "exudyn": {"position_m": 1e-3, "tension_rel_peak": 1e-3},
        "exudyn-tree": {"position_m": 1e-3, "tension_rel_peak": 1e-3},
        "point-mass": {"position_m": 2.0},
        "pymunk": {"position_m": 0.15, "tension_rel_peak": 2e-3},
        # (2.2e-6 m; 1.0e-4 of the peak, at deployment: the impedance 1 − d); the same with
        # the apparent mass off (2.3e-6 m, 1.0e-4)
        "mujoco": {"position_m": 1e-5, "tension_rel_peak": 3e-4},
    }
)

# The backends' own test files (tests/test_<backend>.py) check more than the shared tables:
# their tolerances stand here too.  pymunk's are for a first-order method at its default step
# (1 ms), about twice the measured errors noted beside them.
BACKEND_CHECKS = MappingProxyType(
    {
        "pymunk": MappingProxyType(
            {
                "short_position_m": 0.06,  # max |r_b − r_b,lagrange|, short descent (0.031 m)
                "short_tension_rel_peak": 2e-3,  # step averages at step midpoints (7.6e-4)
                "short_tension_column_rel_peak": 2e-3,  # `tension` column at the samples (7.6e-4)
                "stop_time_s": 5e-4,  # time of the stop (1.6e-4 s)
                "full_position_m": AGREEMENT["pymunk"]["position_m"],  # whole descent (0.068 m)
                "full_tension_rel_peak": AGREEMENT["pymunk"][
                    "tension_rel_peak"
                ],  # at midpoints (7.6e-4)
                "order": (0.9, 1.1),  # observed order from 2 ms to 1 ms to 0.5 ms (1.00)
                "apparent_mass_effect_rel": 0.01,  # on − off, against lagrange (1.4e-3)
                "slack_tension_N": 1e-3,  # pushing riser, against lagrange (4.7e-5 N)
                "oblique_angle_rad": 1.5e-4,  # φp, φc in an oblique descent at 0.5 ms (5.8e-5 rad)
                "impulse_check_rel": 1e-9,  # | |T| − impulse/h | relative to the peak (1.4e-14)
                "riser_drift_m": 1e-6,  # max | |A − C| − lc | (8e-10 m)
                # MODEL.md §10, short runs: a 1e6 N/m riser (opening case, 0.1 s, a coarse
                # opening window) after the window, against lagrange (1.7e-4; 2.1e-3 m)
                "stiff_tension_rel_peak": 5e-4,
                "stiff_position_m": 6e-3,
                # a strong gust's effect on the tension (gust − calm) against lagrange's, of
                # its largest value (6.7e-4; 1.0e-2 without the wind's ∂w/∂t)
                "gust_tension_effect_rel": 2e-3,
            }
        ),
        "exudyn": MappingProxyType(
            {
                "position_m": AGREEMENT["exudyn"]["position_m"],  # issue 3: B against lagrange
                "tension_rel_peak": AGREEMENT["exudyn"]["tension_rel_peak"],  # issue 3: of the peak
                "drift_m": 1e-6,  # issue 3: |A − C| − lc of the maximal-coordinate riser
                "equations_relative": 1e-9,  # accelerations and tension vs lagrange
                "sample_time_s": 1e-12,  # a sample's time against t_d + k output_step
                "stop_altitude_m": 1e-9,  # the last row's y_b against stop_altitude
                "stop_time_s": 1e-6,  # the stop time against lagrange's
                "design_time_s": 1e-4,  # the 1000 m crossing against lagrange's
                "design_speed": 1e-3,  # its speed, m/s
                # MODEL.md §10, short descents (measured, worst of exudyn and exudyn-tree):
                "extended_position_m": 1e-4,  # B against lagrange (3.3e-5 m)
                "extended_tension": 1e-4,  # tension and snatch/opening loads, of peak (2.3e-5)
                "riser_length_m": 2e-6,  # d against lagrange's (6.0e-7 m)
                "load_time_s": 1e-7,  # snatch and opening load times (7.0e-9 s)
                "extended_energy": 5e-6,  # relative energy-balance residual (1.2e-6)
                "exudyn_half_period": 3e-6,  # the located slack onset, relative (5.6e-7)
                "exudyn-tree_half_period": 1e-8,  # likewise, the target (3.1e-13)
                "stiff_tension": 3e-4,  # k = 1e6 N/m, tension of peak (6.7e-5; tree 2.0e-5)
                # k = 1e7 N/m (c scaled as √k), to 1480 m: tension of peak (exudyn 4.3e-4);
                # at this stiffness the sampled tension is k times any error in d
                "very_stiff_tension": 1e-3,
                "switch_time_s": 1e-6,  # its 12 taut/slack switches' times (2.4e-7 s)
            }
        ),
        "symbolic": MappingProxyType(
            {
                "qdd_relative": 1e-9,  # q̈, symbolic vs hand-derived, relative to max(1, |q̈|)
                "forcing_relative": 1e-9,  # f − M q̈_lagrange, relative to max(1, |f|)
                "position_m": AGREEMENT["symbolic"]["position_m"],  # B's position, whole run
                "tension_relative": AGREEMENT["symbolic"]["tension_rel_peak"],  # of the peak
                "stop_altitude_m": 1e-9,  # last row's y_b against stop_altitude
                "event_time_s": 1e-6,  # design-point crossing time, symbolic vs lagrange
                "event_speed": 1e-6,  # design-point speed, m/s
                "transverse_relative": 1e-9,  # massless-link residual relative to the peak tension
                # the short §10 descents against a tight lagrange (tests/test_symbolic.py)
                "riser_length_m": 1e-6,  # d, m: issue 12's target (measured 1e-12 m)
                "load_relative": 1e-4,  # snatch and opening loads, of the peak (measured 1e-10)
                "switch_time_s": 1e-9,  # the riser's taut/slack events (measured 3e-12 s)
            }
        ),
        # tests/test_mujoco.py, the paper's case to 1300 m at the defaults (measured)
        "mujoco": MappingProxyType(
            {
                "no_apparent_mass_position_m": 1e-5,  # issue 14's 1e-3 m (2.3e-6)
                "no_apparent_mass_tension_rel_peak": 3e-4,  # issue 14's 1e-3 (1.0e-4 = 1 − d)
                "short_position_m": 1e-5,  # apparent mass on (2.2e-6)
                "short_tension_rel_peak": 3e-4,  # (1.0e-4, at deployment: 1 − d)
                "late_tension_rel_peak": 3e-7,  # after the first 0.1 s (6.8e-8)
                "drift_m": 2e-5,  # max | |A − C| − lc | (5.5e-6 ≈ (1 − d) a_u τ²)
                "energy_residual": 1e-7,  # relative (1.6e-8)
                "sample_time_s": 1e-12,  # a sample's time against t_d + k output_step (0)
                "stop_altitude_m": 1e-9,  # the last row's y_b against stop_altitude (2e-13)
                "stop_time_s": 1e-7,  # against lagrange's (1.3e-8)
                "apparent_mass_descent_speed": 3e-8,  # vertical_deceleration, v_b (5.5e-9)
            }
        ),
    }
)


def verification_tolerance(backend: str, check: str) -> float | None:
    """The declared tolerance, or None when the backend makes no claim for that check."""
    return VERIFICATION.get(backend, {}).get(check)


# The relative energy-balance residual beyond which a run fails (BackendError), per backend:
# the default of each backend's ``max_energy_residual`` setting.  A sound run stays far below
# (backends that integrate the work as a state: ~1e-11; from 100 Hz samples: 1e-8 to 1e-5),
# a run whose tolerance or step is too coarse lands far above (1e-2 and more).
ENERGY_RESIDUAL_LIMIT = MappingProxyType(
    {
        "lagrange": 1e-5,
        "newton": 1e-5,
        "symbolic": 1e-5,
        "point-mass": 1e-5,
        "exudyn": 1e-4,
        "exudyn-tree": 1e-4,
        "pymunk": 1e-3,
        "mujoco": 1e-5,  # sound runs 1e-9 to 3e-8 (the work integrated at every RK4 stage)
    }
)

# The largest riser-length drift (m) of a backend with CONSTRAINT_DRIFT before a run fails:
# the default of its ``max_drift`` setting (sound runs: 1e-11 to 1e-8 m).
DRIFT_LIMIT = MappingProxyType(
    {
        "newton": 1e-4,
        "exudyn": 1e-6,
        "pymunk": 1e-4,
        "mujoco": 1e-4,  # the soft constraint's length error: 5.5e-6 m on the paper case
    }
)

# The largest | |q| − 1 | of a maximal-coordinate spatial backend's unit quaternions before a
# run fails (MODEL.md §11.1): the default of its ``max_quaternion_drift`` setting.
QUATERNION_DRIFT_LIMIT = MappingProxyType(
    {
        "newton": 1e-8,
        # Exudyn's Euler parameters: their norm is an algebraic constraint of each body (index
        # 3), met to Newton's tolerance at every step: measured 1.7e-13 and 1.4e-12 on the
        # crosswind cases, 8e-11 tumbling at 5 rad/s (1.0e-8 on the elastic case with
        # Newton's relative tolerance 1e-6, one iteration a step: the spatial default is 1e-7)
        "exudyn": 1e-8,
        # MuJoCo integrates a free joint's quaternion on the unit sphere (mj_integratePos
        # normalises it): round-off only
        "mujoco": 1e-12,
    }
)

# The verification cases of MODEL.md §10 (models/verification/), per backend.  An empty row
# means the backend makes no claim yet.
#   opening_speed, opening_tension        inflation_closed_form (k11 = 0): relative error of
#                                         v_b, and of the tension relative to its peak
#   quadrature_speed, quadrature_tension  inflation_quadrature (k11 > 0), likewise
#   snatch_peak, snatch_half_period       snatch: the tension curve's error relative to the
#                                         peak Δv√(kμ), and the slack onset's relative error
#   galilean_position_m                   galilean_wind: |r_b − (r_b,still + w0 (t − t_d))|, m
#   galilean_tension                      its tension against the still-air run's, of the peak
#   ladder_rigid_tension                  stiffness_ladder at k = 1e7 N/m (damping ratio 0.5):
#                                         tension against the rigid riser's, of the peak, after
#                                         ten axial time constants
EXTENSION_VERIFICATION = MappingProxyType(
    {
        "lagrange": {
            "opening_speed": 1e-8,
            "opening_tension": 1e-8,
            "quadrature_speed": 1e-8,
            "quadrature_tension": 1e-8,
            "snatch_peak": 1e-8,
            "snatch_half_period": 1e-8,
            "galilean_position_m": 1e-8,
            "galilean_tension": 1e-9,
            "ladder_rigid_tension": 1e-5,
        },
        "newton": {
            "opening_speed": 1e-8,
            "opening_tension": 1e-8,
            "quadrature_speed": 1e-8,
            "quadrature_tension": 1e-8,
            "snatch_peak": 1e-8,
            "snatch_half_period": 1e-8,
            "galilean_position_m": 1e-8,
            "galilean_tension": 1e-9,
            "ladder_rigid_tension": 1e-5,
        },
        "point-mass": {
            "opening_speed": 1e-8,
            "galilean_position_m": 1e-8,
        },
        # the issues' targets; measured (rtol = atol = 1e-11): opening 1.8e-15 / 3.5e-15,
        # quadrature 4.6e-14 / 6.8e-14, snatch curve 1.5e-10 and half-period 3.5e-12,
        # Galilean 2.2e-11 m / 9.4e-15, ladder at 1e7 N/m 3.5e-6 (lagrange's to 5 digits)
        "symbolic": {
            "opening_speed": 1e-8,
            "opening_tension": 1e-8,
            "quadrature_speed": 1e-8,
            "quadrature_tension": 1e-8,
            "snatch_peak": 1e-8,
            "snatch_half_period": 1e-8,
            "galilean_position_m": 1e-8,
            "galilean_tension": 1e-9,
            "ladder_rigid_tension": 1e-5,
        },
        # generalized-α (second order) at its default steps (measured in the comments); the
        # rigid riser's tension is the index-3 constraint's multiplier, whose round-off grows
        # as 1/h² with the short steps over the opening
        "exudyn": {
            "opening_speed": 1e-8,  # 9.0e-10
            "opening_tension": 5e-6,  # 1.6e-6
            "quadrature_speed": 1e-8,  # 1.1e-9
            "quadrature_tension": 5e-6,  # 1.9e-6
            "snatch_peak": 2e-5,  # the curve 6.9e-6 (its phase error), the peak 1.3e-8
            "snatch_half_period": 5e-6,  # 2.2e-6
            "galilean_position_m": 2e-10,  # 4.6e-11
            "galilean_tension": 2e-5,  # 6.7e-6
            "ladder_rigid_tension": 1e-5,  # 3.6e-6
        },
        # RK44 at its default steps: the issues' targets (measured in the comments)
        "exudyn-tree": {
            "opening_speed": 1e-8,  # 5.3e-15
            "opening_tension": 1e-8,  # 1.0e-14
            "quadrature_speed": 1e-8,  # 9.1e-15
            "quadrature_tension": 1e-8,  # 1.5e-14
            "snatch_peak": 1e-8,  # the curve 2.8e-10, the peak 8.4e-11
            "snatch_half_period": 1e-8,  # 8.9e-11
            "galilean_position_m": 1e-8,  # 1.5e-10
            "galilean_tension": 1e-9,  # 2.9e-15
            "ladder_rigid_tension": 1e-5,  # 3.5e-6
        },
        # first order, fixed steps refined over the opening window (the defaults); measured:
        "pymunk": {
            "opening_speed": 5e-6,  # 1.6e-6
            "opening_tension": 2.5e-4,  # 7.7e-5 (step averages, interpolated to the samples)
            "quadrature_speed": 5e-6,  # 1.6e-6
            "quadrature_tension": 2e-4,  # 6.5e-5
            "snatch_peak": 2e-6,  # 5.4e-7 (the snatch load itself 5.0e-7), ω h = 0.002
            "snatch_half_period": 5e-7,  # 1.7e-7
            # roundoff (x ≈ 18 km), amplified in the tension by the 1/h of its recovery
            "galilean_position_m": 3e-10,  # 8.4e-11
            "galilean_tension": 2e-6,  # 5.2e-7
            # no ladder_rigid_tension: the elastic and rigid runs take different steps (ω h
            # caps the elastic one), so their difference is pymunk's first-order step error
            # (~1e-3 of the peak), not the O(1/k) of the model
        },
        # MuJoCo RK4 (measured in brackets): the soft constraint lags the opening load by
        # about its time constant (the tension's error); the elastic riser has no constraint
        "mujoco": {
            "opening_speed": 1e-8,  # (3.2e-9)
            "opening_tension": 3e-5,  # (1.0e-5)
            "quadrature_speed": 1e-8,  # (3.7e-9)
            "quadrature_tension": 5e-5,  # (1.6e-5)
            "snatch_peak": 5e-8,  # (1.2e-8)
            "snatch_half_period": 1e-8,  # (3.8e-9)
            "galilean_position_m": 2e-10,  # (4.0e-11)
            "galilean_tension": 5e-10,  # (9.9e-11)
            "ladder_rigid_tension": 1e-5,  # (3.3e-6 at k = 1e7 N/m, against its own rigid riser)
        },
    }
)

# Agreement with the reference backend on the paper's case with MODEL.md §10's extensions,
# over the whole descent: metric -> limit (position_m, tension_rel_peak as in AGREEMENT;
# riser_length_m: max |d − d_ref|; load_rel_peak: the snatch and opening loads, located on
# the backends' fine opening series, relative to the peak).  A backend missing from a
# scenario's table (or not applicable to it) makes no claim.
EXTENSION_AGREEMENT = MappingProxyType(
    {
        "zhu_liu_2009_inflation": {
            "newton": {"position_m": 1e-4, "tension_rel_peak": 1e-4, "load_rel_peak": 1e-4},
            # the targets; measured 1.2e-10 m, 3.4e-14, loads 1.5e-14
            "symbolic": {"position_m": 1e-4, "tension_rel_peak": 1e-4, "load_rel_peak": 1e-4},
            "point-mass": {"position_m": 2.0},
            # (3.1e-6 m, 3.5e-6); the opening load, the left limit at the end of the filling in
            # both, 3.8e-5
            "mujoco": {"position_m": 1e-5, "tension_rel_peak": 1e-5, "load_rel_peak": 2e-4},
            # pymunk at its defaults (issue targets 0.5 m, 2 %); measured 0.065 m, 6.8e-4; the
            # opening load (a jump at t_f, both sides taking its left limit) 3.4e-5
            "pymunk": {"position_m": 0.2, "tension_rel_peak": 2e-3, "load_rel_peak": 2e-4},
            # measured: 1.3e-4 m, 6.5e-6, 5.3e-6 (the opening load at its fine-series peak)
            "exudyn": {"position_m": 5e-4, "tension_rel_peak": 3e-5, "load_rel_peak": 3e-5},
            # measured: 5.0e-8 m, 6.9e-9, 1.7e-15
            "exudyn-tree": {"position_m": 2e-7, "tension_rel_peak": 3e-8, "load_rel_peak": 1e-9},
        },
        "zhu_liu_2009_opening": {
            "newton": {
                "position_m": 1e-4,
                "tension_rel_peak": 1e-4,
                "riser_length_m": 1e-6,
                "load_rel_peak": 1e-4,
            },
            "exudyn": {  # measured: 8.4e-5 m, 1.3e-5, 6.0e-7 m, 3.0e-6 (snatch 1.4e-6)
                "position_m": 5e-4,
                "tension_rel_peak": 5e-5,
                "riser_length_m": 2e-6,
                "load_rel_peak": 1e-5,
            },
            # the snatch 1.4e-8 since issue 30: lagrange's is the model's tension at the
            # located instant (its table's row), exudyn-tree's the parabola's vertex on its fine
            # series, which lies 4.6e-5 N below it
            "exudyn-tree": {  # measured: 1.3e-7 m, 9.7e-7, 4.9e-8 m, 1.0e-10 (snatch 4.1e-11)
                "position_m": 5e-7,
                "tension_rel_peak": 3e-6,
                "riser_length_m": 2e-7,
                "load_rel_peak": 3e-8,
            },
            # pymunk at its defaults (1 ms after the opening window, ω h = 0.58 for k = 5e4):
            # measured 0.064 m, 1.7e-3, 7.7e-5 m, snatch and opening loads 2.2e-4, 8.8e-5
            "pymunk": {
                "position_m": 0.2,
                "tension_rel_peak": 5e-3,
                "riser_length_m": 2.5e-4,
                "load_rel_peak": 1e-3,
            },
            # the targets; measured 1.5e-10 m, 2.7e-12, d 1.4e-13 m, loads 2.2e-12
            "symbolic": {
                "position_m": 1e-4,
                "tension_rel_peak": 1e-4,
                "riser_length_m": 1e-6,
                "load_rel_peak": 1e-4,
            },
            "mujoco": {
                "position_m": 1e-5,  # (3.2e-6)
                "tension_rel_peak": 3e-5,  # (1.1e-5)
                "riser_length_m": 2e-6,  # (5.1e-7)
                "load_rel_peak": 5e-4,  # snatch (1.2e-5), opening (1.3e-4: peak on step ends)
            },
        },
        "zhu_liu_2009_wind": {
            "newton": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
            # the targets; measured 1.2e-10 m, 5.5e-14
            "symbolic": {"position_m": 1e-4, "tension_rel_peak": 1e-4},
            "point-mass": {"position_m": 2.0},
            "mujoco": {"position_m": 1e-5, "tension_rel_peak": 3e-4},  # (2.2e-6, 1.0e-4)
            "pymunk": {"position_m": 0.2, "tension_rel_peak": 2e-3},  # 0.068 m, 7.5e-4
            "exudyn": {"position_m": 5e-4, "tension_rel_peak": 3e-6},  # 9.9e-5 m, 8.3e-7
            "exudyn-tree": {"position_m": 5e-8, "tension_rel_peak": 2e-8},  # 1.4e-8 m, 4.0e-9
        },
    }
)


def extension_tolerance(backend: str, check: str) -> float | None:
    """The declared §10 tolerance, or None when the backend makes no claim for that check."""
    return EXTENSION_VERIFICATION.get(backend, {}).get(check)


# Agreement in three dimensions (MODEL.md §11) with newton, the spatial reference, over the
# whole descent of each spatial scenario of models/: metric -> limit.
#   position_m        max |r_b − r_b,newton| (the 3-D distance), m
#   tension_rel_peak  max |T − T_newton| / max T_newton
#   riser_length_m    max |d − d_newton|, m
#   alpha_rad         max |Δα_t| of either body (the total angles of attack), rad
#   spin_rel          max |Δ(ω_b·e_b)| relative to max |ω_b·e_b| (the projectile's spin)
# Every backend with the SPATIAL capability that can represent a scenario has a row there (a
# test checks it).  SPATIAL_REFERENCE names that reference (the report compares with it).
SPATIAL_REFERENCE = "newton"
SPATIAL_AGREEMENT = MappingProxyType(
    {
        "zhu_liu_2009_crosswind": {
            # the other exact formulation (Kane, minimal coordinates), measured: 1.8e-10 m,
            # 7.4e-13 of the peak, 1.6e-11 m, 9.6e-10 rad, 2.5e-15
            "symbolic": {
                "position_m": 1e-6,
                "tension_rel_peak": 1e-6,
                "riser_length_m": 1e-6,
                "alpha_rad": 1e-6,
                "spin_rel": 1e-6,
            },
            "point-mass": {"position_m": 2.0},  # as in the plane (measured 0.53 m)
            # the kinematic tree, RK44 at 2.5 ms, measured: 2.0e-8 m, 3.1e-9 of the peak,
            # 1.6e-11 m, 1.1e-5 rad, 4.7e-10.  α_t is P's: its pitch against the riser is a
            # lightly damped 44 Hz mode (ω = 277 rad/s, 1.3e-5 rad after the deployment)
            # that the fixed step (ω·h = 0.69) carries out of phase with newton's (halving
            # the step leaves 9.0e-6 rad; at a 0.5 ms step 1e-4 rad/s of ω_p against 3.5e-3);
            # B's α_t agrees to 4.0e-8 rad, the positions and the tension are untouched
            "exudyn-tree": {
                "position_m": 1e-6,
                "tension_rel_peak": 1e-6,
                "riser_length_m": 1e-6,
                "alpha_rad": 1e-4,
                "spin_rel": 1e-8,
            },
            # the planar tier (1e-3 m, 1e-3 of the peak); measured: 1.5e-4 m, 5.7e-7 of the
            # peak, 1.6e-11 m, 2.5e-5 rad, 1.2e-6 (generalized-α's error at 2.5 ms steps, second
            # order; the spin is not kept to round-off by the method)
            "exudyn": {
                "position_m": 1e-3,
                "tension_rel_peak": 1e-3,
                "riser_length_m": 1e-5,
                "alpha_rad": 1e-3,
                "spin_rel": 1e-5,
            },
            # the planar tier (AGREEMENT["mujoco"]), measured as in the plane: 2.2e-6 m,
            # 1.0e-4 of the peak (at deployment: the impedance 1 − d), the soft constraint's
            # length error 5.5e-6 m, 4.5e-6 rad, 7.3e-13
            "mujoco": {
                "position_m": 1e-5,
                "tension_rel_peak": 3e-4,
                "riser_length_m": 2e-5,
                "alpha_rad": 2e-5,
                "spin_rel": 1e-9,
            },
        },
        "zhu_liu_2009_crosswind_opening": {
            # the planar tier; measured: 1.1e-4 m, 1.3e-5 of the peak, 6.1e-7 m, 8.0e-5 rad,
            # 1.2e-6
            "exudyn": {
                "position_m": 1e-3,
                "tension_rel_peak": 1e-3,
                "riser_length_m": 1e-5,
                "alpha_rad": 1e-3,
                "spin_rel": 1e-5,
            },
            # measured: 1.2e-10 m, 5.2e-9 of the peak, 2.0e-10 m, 5.3e-10 rad, 6.0e-15
            "symbolic": {
                "position_m": 1e-6,
                "tension_rel_peak": 1e-6,
                "riser_length_m": 1e-6,
                "alpha_rad": 1e-6,
                "spin_rel": 1e-6,
            },
            # the kinematic tree (RK44, the step refined over the opening and with the
            # riser's axial mode), measured: 1.5e-7 m, 9.7e-7 of the peak, 4.9e-8 m,
            # 3.9e-5 rad (P's pitch mode, as above), 1.5e-10
            "exudyn-tree": {
                "position_m": 1e-6,
                "tension_rel_peak": 1e-5,
                "riser_length_m": 1e-6,
                "alpha_rad": 1e-4,
                "spin_rel": 1e-8,
            },
            # the planar tier (EXTENSION_AGREEMENT's zhu_liu_2009_opening), measured 3.2e-6 m,
            # 1.1e-5, 5.1e-7 m (the planar case's own figures), 1.8e-7 rad, 5.2e-13
            "mujoco": {
                "position_m": 1e-5,
                "tension_rel_peak": 3e-5,
                "riser_length_m": 2e-6,
                "alpha_rad": 1e-6,
                "spin_rel": 1e-9,
            },
        },
    }
)
