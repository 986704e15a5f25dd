"""Segments of an integration between switching instants (MODEL.md §10).

Two switches make a right-hand side jump: the end of the canopy's filling (ds/dτ drops to 0
at τ = t_f, a known time) and the elastic riser going taut or slack (a state event).  An
adaptive integrator restarts at each (:func:`crosscheck.integrate.solve`), and inside a
segment the physics is told which side it is on (``INFLATION_PHASE``, ``RISER_MODE``), so
that every evaluation in the segment uses one smooth branch.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import params as P
from .riser import taut_at


def breakpoints(p: np.ndarray) -> list[float]:
    """The known switching times after deployment (:func:`params.time_breakpoints`)."""
    return P.time_breakpoints(p)


def segment_parameters(p: np.ndarray, t: float, riser_taut: bool | None) -> np.ndarray:
    """``p`` for a segment that starts at t: the inflation's phase by the time (t ≥ t_d + t_f
    is full), and the riser's mode where one is given."""
    out = p.copy()
    if p[P.INFLATION] != 0.0:
        out[P.INFLATION_PHASE] = P.FULL if t >= p[P.DEPLOY_TIME] + p[P.FILL_TIME] else P.FILLING
    if p[P.ELASTIC] != 0.0 and riser_taut is not None:
        out[P.RISER_MODE] = P.TAUT if riser_taut else P.SLACK
    return out


def configurator(
    riser_of: Callable[[np.ndarray, np.ndarray], tuple[float, float]] | None, riser_event: int
) -> Callable:
    """The ``configure`` callback of :func:`crosscheck.integrate.solve` for a backend.

    ``riser_of(y, p) -> (d, ḋ)`` reads the riser's length and rate from the backend's state
    (None without an elastic riser); ``riser_event`` is the index of its SWITCH event.  At the
    start the mode follows the state (:func:`~crosscheck.physics.riser.taut_at`); at the
    riser's event it flips; otherwise it is kept.
    """

    def configure(p: np.ndarray, t: float, y: np.ndarray, cause: int) -> np.ndarray:
        taut = None
        if p[P.ELASTIC] != 0.0 and riser_of is not None:
            if cause == riser_event:
                taut = p[P.RISER_MODE] != P.TAUT
            elif p[P.RISER_MODE] == P.AUTO:
                taut = bool(taut_at(*riser_of(y, p), p))
            else:
                taut = p[P.RISER_MODE] == P.TAUT
        return segment_parameters(p, t, taut)

    return configure


def auto(p: np.ndarray) -> np.ndarray:
    """``p`` with every switch on AUTO: the physics decides by time and state, as for the
    samples (right-continuous at a switching instant)."""
    out = p.copy()
    out[P.INFLATION_PHASE] = P.AUTO
    out[P.RISER_MODE] = P.AUTO
    return out
