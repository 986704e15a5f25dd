"""Every figure of the report, in the report's order: the paper's figures (drawn by
:class:`~.figures.Plotter`), those of a spatial scenario (:mod:`.spatial_figures`) and those
of the docs/model.md §10 sections (:mod:`.extension_figures`, drawn with the same plotter).

The one module that knows both: :mod:`.figures` holds the plotter and the figures of every
report, :mod:`.extension_figures` builds on it, and neither imports the other back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from . import extension_figures, spatial_figures
from .figures import FigureInfo, Plotter
from .metrics import ConvergenceRow, CurveScore
from .runner import BackendResult


def draw_all(
    results: Mapping[str, BackendResult],
    reference: str,
    curves: Sequence[CurveScore],
    scenario=None,
    convergence: Mapping[str, ConvergenceRow] | None = None,
    sections=None,
    softness=None,
) -> list[FigureInfo]:
    """Draw every figure; returns them in the order of the report (images embedded).

    ``sections``: the report's docs/model.md §10 sections (an object with ``opening``,
    ``riser`` and ``wind`` attributes, each None when the scenario lacks the table: see
    :mod:`.sections`); ``softness``: a :class:`~.softness.SoftnessStudy`, or None.
    """
    pl = Plotter(results, reference, curves, scenario)
    if not pl.ok:
        if softness is not None:  # data of its own, drawn without the runs
            pl.softness(softness)
        return pl.figures
    pl.speed()
    pl.range_height()
    pl.tension()
    pl.panels(
        ("phi_p", "phi_c", "phi_b"),
        "angles",
        "The three angles against time",
        "Directions of the parachute axis, the riser and the projectile axis, "
        "clockwise from +x (the pitch attitude is −φ).",
    )
    pl.small_multiples(
        ("alpha_p", "alpha_b"),
        "angles_of_attack",
        "Angles of attack against time, one row per backend",
        "α = wrap(ϑ − θ), ϑ = −φ the pitch attitude and θ the flight-path angle. Each "
        "row is one backend (its colour) over the reference (grey); the y scale is shared "
        "down each column.",
    )
    pl.panels(("y_b",), "altitude", "Altitude against time", "Altitude of B's CM.")
    pl.differences(
        ("position",),
        "diff_position",
        "Position difference",
        "m",
        "Distance between B's CM and the reference's at the same time.",
    )
    pl.differences(
        ("v_b",),
        "diff_speed",
        "Speed difference",
        "m/s",
        "Absolute difference of B's speed from the reference's.",
    )
    pl.differences(
        ("phi_p", "phi_c", "phi_b"),
        "diff_angles",
        "Angle differences",
        "deg",
        "Absolute differences of the three angles from the reference's, in degrees.",
    )
    pl.differences(
        ("tension",),
        "diff_tension",
        "Tension difference",
        "N",
        "Absolute difference of the riser tension from the reference's.",
    )
    if scenario is not None and scenario.simulation.spatial:
        spatial_figures.draw(pl)
    if sections is not None:
        if sections.opening is not None:
            extension_figures.opening(pl, sections.opening)
        if sections.riser is not None:
            extension_figures.riser(pl, sections.riser)
        if sections.wind is not None:
            ref = results.get(reference)
            extension_figures.wind(pl, sections.wind, scenario, ref.still_air if ref else None)
    if convergence:
        pl.convergence(convergence)
    if softness is not None:
        pl.softness(softness)
    return pl.figures
