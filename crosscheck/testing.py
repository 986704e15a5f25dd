"""Assertions for users' own test suites (pytest or plain ``assert``-style code).

::

    from crosscheck.testing import assert_trajectory_matches, assert_matches_reference

    def test_my_change_keeps_the_descent(tmp_path):
        tr = get_backend("lagrange").run(load_scenario("models/zhu_liu_2009.toml"))
        assert_matches_reference(tr, "reports/reference")          # the project's store
        assert_trajectory_matches(tr, "figure7_digitised.csv",       # any curve, any sampling
                                  {"v_b": 0.5, "tension": {"max_abs": 20, "nrms": 0.02}})

Both raise :class:`AssertionError` with the readable table (channel, metric, value,
tolerance, time of the worst deviation) when a check fails, and with a one-line reason when
the reference cannot be used (missing or corrupt file, missing columns, too short an
overlap): never a pass.  pytest shows the message as the failure.

For the spatial model's checks (docs/model.md §12) two scenario helpers:
:func:`spatial_twin` (a planar scenario run with ``model = "spatial"``: the planar embedding)
and :func:`rotated_about_vertical` (every azimuth plus Δψ: the azimuth covariance).

Why not pytest-regressions' ``dataframe_regression``: it compares row by row on identical
shapes, with one rtol/atol per column; a reference curve here may be sampled at other times
or over part of the span and is checked per metric on the overlap, which is what
:func:`crosscheck.compare.compare_frames` does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from .compare import ComparisonError
from .regression.check import RegressionVerdict, check_frame, check_reference
from .regression.references import ReferenceStoreError, read_reference
from .regression.tolerance_file import DEFAULT_MIN_OVERLAP, normalise, read_tolerances
from .scenario import Scenario
from .trajectory import Trajectory, TrajectoryError

__all__ = [
    "assert_trajectory_matches",
    "assert_matches_reference",
    "spatial_twin",
    "rotated_about_vertical",
]


def assert_trajectory_matches(
    trajectory: Trajectory | pd.DataFrame,
    reference: Trajectory | pd.DataFrame | str | Path,
    tolerances: Mapping[str, float | Mapping[str, float]],
    *,
    min_overlap: float = DEFAULT_MIN_OVERLAP,
) -> RegressionVerdict:
    """Assert that ``trajectory`` matches ``reference`` within ``tolerances``.

    The curves are compared on their overlap in time, per channel and per metric.

    Parameters
    ----------
    trajectory : Trajectory or pandas.DataFrame
        The run checked.
    reference : Trajectory or pandas.DataFrame or str or pathlib.Path
        A trajectory, a table with a ``t`` column (s) or a CSV file of one; it may be sampled
        at other times than the run, or over part of its span.
    tolerances : mapping
        A channel (a docs/model.md §7 column in SI units, or ``position`` for the distance
        between the two runs' projectile positions, m) to ``{metric: tolerance}``, with the
        metrics ``max_abs``, ``rms`` (in the channel's unit), ``nrms`` and ``theil``; a bare
        number is a ``max_abs`` tolerance.  Every named channel must be in both.
    min_overlap : float
        The least fraction of the reference's span that the run must cover.

    Returns
    -------
    RegressionVerdict
        The checks, every one passed.

    Raises
    ------
    AssertionError
        With the table of channel, metric, value and tolerance, when a check fails or the
        two cannot be compared.
    """
    try:
        wanted = normalise(tolerances)
        ref_frame, ref_name = _frame(reference, "reference")
        run_frame, run_name = _frame(trajectory, "trajectory")
        verdict = check_frame(
            run_frame,
            ref_frame,
            wanted,
            min_overlap=min_overlap,
            label=run_name,
            reference_name=ref_name,
        )
    except (ComparisonError, ReferenceStoreError, TrajectoryError) as exc:
        raise AssertionError(f"cannot compare: {exc}") from None
    if not verdict.passed:
        raise AssertionError(verdict.table())
    return verdict


def assert_matches_reference(trajectory: Trajectory, directory: str | Path) -> RegressionVerdict:
    """Assert that a run matches its reference in a store (``crosscheck regress``'s layout).

    The reference is ``directory/<scenario name>/<backend>.csv`` for the run's scenario and
    backend (from ``trajectory.meta``), checked with ``directory/tolerances.toml``.  The run
    need not use the reference's output step: it is interpolated onto the reference's times.

    Parameters
    ----------
    trajectory : Trajectory
        The run checked (its metadata name its scenario and backend).
    directory : str or pathlib.Path
        A reference directory that ``crosscheck regress --update`` wrote.

    Returns
    -------
    RegressionVerdict
        The checks, every one passed.

    Raises
    ------
    AssertionError
        With the table of channel, metric, value and tolerance, when a check fails, or when
        the reference or its tolerances cannot be read.
    """
    scenario = (trajectory.meta.get("scenario") or {}).get("name")
    if not scenario:
        raise AssertionError("cannot compare: the trajectory's metadata names no scenario")
    try:
        table = read_tolerances(directory)
        reference = read_reference(directory, scenario, trajectory.backend)
        verdict = check_reference(trajectory, reference, table, scenario)
    except (ComparisonError, ReferenceStoreError) as exc:
        raise AssertionError(f"cannot compare: {exc}") from None
    if not verdict.passed:
        raise AssertionError(verdict.table())
    return verdict


def _frame(value: Trajectory | pd.DataFrame | str | Path, role: str) -> tuple[pd.DataFrame, str]:
    if isinstance(value, Trajectory):
        return value.data, value.backend
    if isinstance(value, pd.DataFrame):
        return value, role
    path = Path(value)
    try:
        return pd.read_csv(path), str(path)
    except FileNotFoundError:
        raise ReferenceStoreError(f"{path}: not found") from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ReferenceStoreError(f"{path}: corrupt CSV ({str(exc).strip()})") from None


# ------------------------------------------------------------------- spatial scenario helpers
def spatial_twin(scenario: Scenario, axial_fraction: float = 1.0) -> Scenario:
    """``scenario`` (planar) as a spatial scenario of the same case: ``simulation.model =
    "spatial"`` and each body's ``axial_inertia`` = ``axial_fraction`` × its transverse
    ``inertia`` (0 < fraction ≤ 2; with no spin and nothing out of the plane the axial inertia
    plays no part, docs/model.md §12's planar embedding).

    Parameters
    ----------
    scenario : Scenario
        A planar scenario.
    axial_fraction : float
        Each body's axial inertia as a fraction of its transverse one.

    Returns
    -------
    Scenario
        The spatial scenario.

    Raises
    ------
    ValueError
        When ``scenario`` is spatial already.
    """
    if scenario.simulation.spatial:
        raise ValueError(f"{scenario.meta.name} is spatial already")
    return scenario.replace(
        **{
            "simulation.model": "spatial",
            "projectile.axial_inertia": axial_fraction * scenario.projectile.inertia,
            "parachute.axial_inertia": axial_fraction * scenario.parachute.inertia,
        }
    )


def rotated_about_vertical(scenario: Scenario, dpsi_deg: float) -> Scenario:
    """A spatial ``scenario`` with Δψ (degrees) added to every azimuth, docs/model.md §12:
    ``flight.azimuth_deg`` or ``deployment.azimuth_deg``, ``wind.direction_deg``, and the
    rotation (x, z) → (x cos Δψ − z sin Δψ, x sin Δψ + z cos Δψ) of a given deployment
    position and velocity, of ``omega_p`` and ``omega_b``, and of the gust's (A_x, A_z).  The
    run of the result is the run of ``scenario`` rotated the same way about the vertical.

    Parameters
    ----------
    scenario : Scenario
        A spatial scenario.
    dpsi_deg : float
        Δψ, degrees.

    Returns
    -------
    Scenario
        The rotated scenario.

    Raises
    ------
    ValueError
        When ``scenario`` is planar.
    """
    import numpy as np

    from .physics.frames import rotate_about_vertical

    if not scenario.simulation.spatial:
        raise ValueError(f"{scenario.meta.name} is planar: rotate its spatial_twin")
    dpsi = math.radians(dpsi_deg)

    def turned(x: float, y: float, z: float) -> list[float]:
        return [float(c) for c in rotate_about_vertical(np.array([x, y, z]), dpsi)]

    out: dict[str, object] = {}
    if scenario.flight is not None:
        out["flight.azimuth_deg"] = (scenario.flight.azimuth_deg or 0.0) + dpsi_deg
    else:
        dep = scenario.deployment
        out["deployment.azimuth_deg"] = (dep.azimuth_deg or 0.0) + dpsi_deg
        x, _, z = turned(dep.x, dep.y, dep.z or 0.0)
        vx, _, vz = turned(dep.vx, dep.vy, dep.vz or 0.0)
        out.update({"deployment.x": x, "deployment.z": z, "deployment.vx": vx, "deployment.vz": vz})
        for key in ("omega_p", "omega_b"):
            value = getattr(dep, key)
            if value is not None:
                out[f"deployment.{key}"] = turned(*value)
    wind = scenario.wind
    if wind is not None:
        out["wind.direction_deg"] = (wind.direction_deg or 0.0) + dpsi_deg
        if wind.gust is not None:
            g = wind.gust
            ax, _, az = turned(g.amplitude_x or 0.0, 0.0, g.amplitude_z or 0.0)
            out.update({"wind.gust.amplitude_x": ax, "wind.gust.amplitude_z": az})
    return scenario.replace(**out)
