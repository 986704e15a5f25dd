"""The backend interface: one public ``run`` that does the shared work, one hook per backend.

How to add a backend (the contract; ``tests/test_architecture.py`` checks what it can):

1. A module ``crosscheck/backends/<name>.py`` with a subclass of :class:`Backend` that sets

   - ``name``: the registry key (lower case, ``-`` between words);
   - ``description``: one line for ``crosscheck backends`` and the report;
   - ``capabilities``: :class:`Capability` flags.  Declare only what the backend really does:
     comparison, tests and the report read the flags and never branch on a backend's name.
     A scenario that needs a flag the backend lacks (inflation, an elastic riser, wind) is
     refused before anything runs, with a :class:`~crosscheck.errors.NotApplicableError`;
   - ``integrator``: one line naming the time integration;
   - ``Settings``: a frozen dataclass that subclasses :class:`BackendSettings`, every field
     with a documented default.  ``validate()`` returns ``None`` or ``(field, problem)``;
     ``step_field`` names the fixed step (``None`` for an adaptive method, whose ``rtol`` is
     varied in convergence studies instead); ``max_energy_residual`` (and, for a backend with
     ``CONSTRAINT_DRIFT``, ``max_drift``) default to the backend's limits in
     :mod:`crosscheck.tolerances`, so that a wrong table never leaves with exit status 0.
2. ``_solve(scenario, start, p, settings) -> RawSolution``: integrate from the common
   deployment state ``start`` with the packed parameters ``p``
   (:mod:`crosscheck.physics.params`) until ``stop_altitude`` or ``max_time``.  Every load,
   the apparent mass and its Kirchhoff terms, the atmosphere, wind, inflation and the riser law
   come from :mod:`crosscheck.physics`; a backend writes no formula of the physics itself.
   Samples lie at ``t_d + k·output_step``, and the exact stop state is the last row.  A
   numerical failure raises :class:`~crosscheck.errors.BackendError` with one line.  With
   the ``SPATIAL`` capability, a spatial scenario (``scenario.simulation.spatial``) comes
   with a :class:`~crosscheck.physics.spatial_deployment.SpatialDeploymentState` and its
   packed parameters (``spatial_prepare``), and the channels are :mod:`.spatial_columns`'.
3. Optionally ``prepare`` (compilation, derivation: excluded from ``wall_time``, reported as
   ``prepare_time``) and ``engine_version``.  Heavy engines are imported inside the methods,
   so that the registry imports without them; ``engine_modules`` names them, for the server
   that worker processes are forked from (:mod:`crosscheck.processes`) to import beforehand.
4. An entry in :data:`crosscheck.backends.REGISTRY`, and the backend's rows in
   :data:`crosscheck.tolerances.VERIFICATION`, :data:`~crosscheck.tolerances.AGREEMENT` and
   :data:`~crosscheck.tolerances.ENERGY_RESIDUAL_LIMIT` (a test checks that they cover the
   registry exactly).  The shared tests (``tests/test_agreement.py``,
   ``tests/test_verification.py``, ``tests/test_architecture.py``) are parametrized over the
   registry and pick the new backend up by themselves.

Everything else (settings validation, derived channels, events, invariants, the energy
balance, warnings, failure checks, timing) happens here, once, for every backend.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import platform
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .. import deadline
from .._version import __version__
from ..errors import BackendError, NotApplicableError, ScenarioError
from ..events import crossing, load_events, opening_factors
from ..invariants import energy_balance, relative_energy_residual, spatial_energy_balance
from ..physics import params as P
from ..physics.atmosphere import ISA_MAX_ALTITUDE, ISA_MIN_ALTITUDE
from ..physics.deployment import DeploymentState, prepare
from ..physics.geometry import derived_channels, flight_channels, wind_channels
from ..physics.spatial_deployment import spatial_prepare
from ..scenario import Scenario
from ..trajectory import (
    ATTITUDE_COLUMNS,
    COLUMNS,
    SPATIAL_ATTITUDE_COLUMNS,
    SPATIAL_COLUMNS,
    Trajectory,
)
from .spatial_columns import deployment_record, spatial_columns


class Capability(enum.Flag):
    """What a backend can represent.  Comparison and tests read these, never backend names."""

    NONE = 0
    ATTITUDE = enum.auto()  # angles and rates of P, riser and B
    RISER_TENSION = enum.auto()  # the constraint force in the riser
    APPARENT_MASS_EXACT = enum.auto()  # the orientation-dependent apparent mass, exactly
    APPARENT_MASS_APPROXIMATE = enum.auto()  # an approximation of it
    CONSTRAINT_DRIFT = enum.auto()  # the riser length is not exact and its drift is reported
    TRANSVERSE_FORCE = enum.auto()  # reports the transverse force residual of the massless link
    INFLATION = enum.auto()  # canopy inflation, [inflation] (MODEL.md §10.1)
    ELASTIC_RISER = enum.auto()  # the tension-only elastic riser, riser.model = "elastic"
    WIND = enum.auto()  # wind profiles and gusts, [wind] (MODEL.md §10.3)
    SPATIAL = enum.auto()  # the spatial model, simulation.model = "spatial" (MODEL.md §11)

    @property
    def apparent_mass(self) -> str:
        """ "exact", "approximate" or "none"."""
        if Capability.APPARENT_MASS_EXACT in self:
            return "exact"
        if Capability.APPARENT_MASS_APPROXIMATE in self:
            return "approximate"
        return "none"

    def names(self) -> list[str]:
        return [c.name.lower() for c in Capability if c.value and c in self]


def required_capabilities(scenario: Scenario) -> Capability:
    """The flags a backend needs to run ``scenario``: one per MODEL.md §10 table it has."""
    need = Capability.NONE
    if scenario.inflation is not None:
        need |= Capability.INFLATION
    if scenario.riser.elastic:
        need |= Capability.ELASTIC_RISER
    if scenario.wind is not None:
        need |= Capability.WIND
    if scenario.simulation.spatial:
        need |= Capability.SPATIAL
    return need


_FEATURE_TEXT = {
    Capability.INFLATION: "canopy inflation ([inflation])",
    Capability.ELASTIC_RISER: 'an elastic riser (riser.model = "elastic")',
    Capability.WIND: "wind ([wind])",
    Capability.SPATIAL: 'the spatial model (simulation.model = "spatial"; it needs the SPATIAL '
    "capability)",
}

SLACK_TOLERANCE = 1e-6  # a tension below −1e-6 of the system's weight is a slack riser
DRIFT_WARNING = 1e-6  # m; a riser-length drift beyond this is reported as a warning
MAX_INTEGER_SETTING = 10**9


def scenario_weight(scenario: Scenario) -> float:
    """(mp + mb) g, N: the scale of the riser tension."""
    return (scenario.parachute.mass + scenario.projectile.mass) * scenario.environment.g


@dataclass(frozen=True)
class BackendSettings:
    """Base class of every backend's numerical settings: a frozen dataclass with defaults.

    ``max_energy_residual`` is the relative energy-balance residual beyond which a run fails
    (each backend's default is its row of :data:`crosscheck.tolerances.ENERGY_RESIDUAL_LIMIT`;
    loosen it on purpose with a setting).  A backend with ``CONSTRAINT_DRIFT`` also declares
    ``max_drift`` (m).  ``step_field`` names the fixed-step field that convergence studies vary
    (None: an adaptive method, whose ``rtol`` is varied instead).  A number setting must be
    finite, except a ``max_*`` limit, which may be ``inf``.
    """

    step_field: ClassVar[str | None] = None
    max_energy_residual: float = 1e-6

    def validate(self) -> tuple[str, str] | None:
        """(field, problem) for the first bad value, or None."""
        return self.check_positive("max_energy_residual")

    def check_positive(self, *keys: str) -> tuple[str, str] | None:
        """The first of ``keys`` that is not positive, as (field, problem)."""
        for key in keys:
            if not getattr(self, key) > 0:
                return key, "must be positive"
        return None

    def check_tolerances(self, *keys: str) -> tuple[str, str] | None:
        """rtol and atol (or ``keys``) in (0, 1), then ``max_energy_residual`` positive."""
        for key in keys or ("rtol", "atol"):
            if not 0.0 < getattr(self, key) < 1.0:
                return key, "must lie in (0, 1)"
        return BackendSettings.validate(self)


@dataclass
class RawSolution:
    """What a backend's ``_solve`` returns.

    ``channels`` holds ``t`` and either ``q``/``dq`` arrays of shape (n, 5), or (n, 6) with
    the elastic riser's length d last (the rest is derived here), or any MODEL.md §7 columns
    directly; ``tension`` when the backend has it; ``riser_length`` (d, m) and ``riser_rate``
    (ḋ, m/s) for a backend with a riser; ``work`` (J), the integrated rate of
    :func:`crosscheck.physics.energy.power`, where the backend integrates it (else it is
    integrated here from the samples); extras (``transverse_force``, ...) are kept as extra
    columns.  ``events`` may hold exact event records the backend located itself:
    ``{"design_altitude": {"t": ..., "v_b": ...}}``, ``{"riser_switches": [{"t": ...,
    "state": "slack"}, ...]}``.  ``fine`` (optional) holds the tension on a fine time grid
    over the opening (:func:`crosscheck.events.opening_window`), from which the load events
    are located.  ``rows_at`` (optional) gives the backend's state at other times than the
    samples: ``rows_at(t_end, step)`` returns ``channels`` as above for the same descent
    sampled every ``step`` from deployment, its last row the state at ``t_end`` (right-
    continuous); :func:`add_rows` makes the table's rows at the events and over the opening
    from it.  A backend without it keeps its samples, and the JSON says so.

    A spatial scenario's channels (world-axis positions, velocities, unit quaternions and
    angular velocities of both bodies) are listed in :mod:`.spatial_columns`, which makes
    the MODEL.md §11.5 columns from them; everything else above holds as it is.
    """

    channels: dict[str, np.ndarray]
    reached_stop: bool
    stats: dict[str, Any] = field(default_factory=dict)
    events: dict[str, dict[str, float]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    fine: dict[str, np.ndarray] | None = None  # {"t", "tension"}: the opening window, finely
    rows_at: Callable[[float, float], dict[str, np.ndarray]] | None = None


def solution_to_raw(name: str, sol, closing_event: int | None = None) -> RawSolution:
    """A :class:`RawSolution` with the statistics and events of an integrator ``Solution``;
    loud on failure (and when the riser's bodies close on each other, ``closing_event``)."""
    from ..integrate import STATUS_MAX_TIME, STATUS_OK, STATUS_TEXT

    if sol.status not in (STATUS_OK, STATUS_MAX_TIME):
        t_fail = sol.t[-1] if len(sol.t) else float("nan")
        raise BackendError(
            f"{name}: integration failed near t = {t_fail:.6g} s: {STATUS_TEXT[sol.status]}"
        )
    if closing_event is not None and np.isfinite(sol.event_t[closing_event]):
        raise BackendError(
            f"{name}: the riser's length fell below 1e-3 of its unstretched length at t = "
            f"{sol.event_t[closing_event]:.6g} s: the bodies close on each other"
        )
    stats = {
        "steps": sol.n_steps,
        "rejected_steps": sol.n_rejected,
        "function_evaluations": sol.n_fev,
        "switches": len(sol.switch_t),
    }
    events = {}
    if np.isfinite(sol.event_t[1]):
        events["design_altitude"] = {"t": float(sol.event_t[1])}
    return RawSolution(
        channels={}, reached_stop=sol.status == STATUS_OK, stats=stats, events=events
    )


FINE_SAMPLES = 2000  # samples of the opening window in RawSolution.fine


def opening_series(
    run, tension_of, t0: float, p: np.ndarray, max_time: float
) -> dict[str, np.ndarray] | None:
    """:attr:`RawSolution.fine` for an adaptive backend: its solver run again over the
    opening window with :data:`FINE_SAMPLES` samples (None when there is no opening to resolve).

    ``run(t_end, dt_out)`` integrates from deployment and returns an integrator
    ``Solution``; ``tension_of(t, y, params)`` gives the tension at its samples.  The
    tension jumps down at the end of the filling, where ∂M_a/∂t vanishes, and its largest
    value is the left limit there: a sample just before t_d + t_f with the filling's law is
    added (the samples themselves are right-continuous).
    """
    from ..events import opening_window

    if p[P.INFLATION] == 0.0 and p[P.ELASTIC] == 0.0:
        return None
    window = min(max_time, opening_window(p))
    sol = run(t0 + window, window / FINE_SAMPLES)
    if sol.failed:
        return None
    t, tension = sol.t, tension_of(sol.t, sol.y, p)
    t_fill = t0 + p[P.FILL_TIME] if p[P.INFLATION] != 0.0 else math.inf
    if t_fill < t0 + window:
        end = run(t_fill, window / FINE_SAMPLES)  # its last row is the state at t_fill
        if not end.failed and end.t[-1] == t_fill:
            filling = p.copy()
            filling[P.INFLATION_PHASE] = P.FILLING
            left = tension_of(end.t[-1:], end.y[-1:], filling)[0]
            i = int(np.searchsorted(t, t_fill))
            t = np.insert(t, i, np.nextafter(t_fill, -math.inf))
            tension = np.insert(tension, i, left)
    return {"t": t, "tension": tension}


def rows_from_runs(run, channels_of) -> Callable[[float, float], dict[str, np.ndarray]]:
    """:attr:`RawSolution.rows_at` for an adaptive backend: its solver run again from
    deployment to ``t_end`` (``run(t_end, dt_out)`` as in :func:`opening_series`), its
    samples made channels by ``channels_of(solution)``; loud when the run fails."""

    def rows_at(t_end: float, step: float) -> dict[str, np.ndarray]:
        sol = run(t_end, step)
        if sol.failed:
            raise BackendError(f"the run to {t_end:.9g} s for the table's rows failed")
        return channels_of(sol)

    return rows_at


def switch_events(sol, p: np.ndarray, riser_event: int) -> list[dict[str, Any]]:
    """The riser's taut/slack switches of an integrator ``Solution``, in order (at most 1000).

    The first segment's mode follows the deployment state; each switch flips it.
    """
    from ..physics.riser import taut_at

    if p[P.ELASTIC] == 0.0:
        return []
    taut = bool(taut_at(p[P.LC], p[P.STRETCH_SPEED], p))
    out = []
    for t, k in zip(sol.switch_t, sol.switch_event, strict=True):
        if k == riser_event:
            taut = not taut
            out.append({"t": float(t), "state": "taut" if taut else "slack"})
    return out[:1000]


# ------------------------------------------------------------------------- the table's rows
OUTPUT_GRIDS = ("resolved", "uniform")
RESOLVED_SAMPLES = 20  # rows per half-period of the riser's axial mode and per fill time
MAX_SWITCH_ROWS = 100  # the riser's taut/slack switches that get rows of their own


def output_grid(scenario: Scenario) -> str:
    """``simulation.output_grid``: "resolved" (the default) or "uniform"."""
    return getattr(scenario.simulation, "output_grid", None) or "resolved"


def resolved_step(p: np.ndarray, output_step: float) -> float | None:
    """The table's step over the opening window (:func:`~crosscheck.events.opening_window`):
    :data:`RESOLVED_SAMPLES` rows per half-period of the elastic riser's axial mode and per
    fill time, whichever is shorter; None where neither is active or ``output_step`` is
    already finer."""
    from ..physics.riser import axial_mode

    scales = []
    if p[P.ELASTIC] != 0.0 and p[P.RISER_K] > 0.0:
        scales.append(axial_mode(p).half_period)
    if p[P.INFLATION] != 0.0:
        scales.append(float(p[P.FILL_TIME]))
    if not scales:
        return None
    step = min(scales) / RESOLVED_SAMPLES
    return step if step < output_step else None


#: an extra row closer than this (s) to a row of the table is that row (the same instant
#: on two grids, t0 + k·h computed two ways); far below any event's spacing
SAME_INSTANT = 1e-9


def near(t: np.ndarray, when: float) -> int | None:
    """Index of the row of the sorted times ``t`` within :data:`SAME_INSTANT` of ``when``."""
    i = int(np.searchsorted(t, when))
    if i < len(t) and t[i] == when:
        return i
    for j in (i - 1, i):
        if 0 <= j < len(t) and abs(t[j] - when) <= SAME_INSTANT:
            return j
    return None


def merge_rows(
    channels: dict[str, Any], extra: dict[str, Any], exact: bool = False
) -> dict[str, Any]:
    """``channels`` with the rows of ``extra`` (the same keys) whose times it lacks (by
    :data:`SAME_INSTANT`; by equality with ``exact``, for a left limit one ulp before a
    switch), sorted by time."""
    t = np.asarray(channels["t"], dtype=float)
    te = np.asarray(extra["t"], dtype=float)
    _, first = np.unique(te, return_index=True)
    take = np.zeros(len(te), dtype=bool)
    take[first] = True
    i = np.clip(np.searchsorted(t, te), 1, len(t) - 1)
    gap = np.minimum(np.abs(t[i - 1] - te), np.abs(t[i] - te))
    take &= ~np.isin(te, t) if exact else gap > SAME_INSTANT
    if not take.any():
        return channels
    missing = [k for k in channels if k not in extra]
    if missing:
        raise BackendError(f"extra rows lack the channels {', '.join(missing)}")
    order = np.argsort(np.concatenate((t, te[take])), kind="stable")
    out = {}
    for key, values in channels.items():
        both = np.concatenate((np.asarray(values), np.asarray(extra[key])[take]), axis=0)
        out[key] = both[order]
    return out


class EventRows:
    """The table's rows beyond the output samples, for a backend that gives its state at
    any time (:attr:`RawSolution.rows_at`): over the opening window at
    :func:`resolved_step` (``simulation.output_grid = "resolved"``), and one row at each
    event (the end of the filling and its left limit, the design altitude, the riser's
    switches, the located snatch, opening and peak loads), right-continuous; then the
    ``event`` column naming the rows and the JSON's ``output`` record saying what the
    table holds.  The load events' tensions are then their rows' (the model's tension at
    the located instant), so that the largest tension of the table is the reported load.
    """

    def __init__(self, raw: RawSolution, scenario: Scenario, start, p: np.ndarray, grid: str):
        self.raw, self.scenario, self.start, self.p, self.grid = raw, scenario, start, p, grid
        self.t0 = float(start.time)
        self.step = resolved_step(p, scenario.simulation.output_step)
        self.window: tuple[float, float] | None = None
        self.named: dict[str, float] = {}  # event name -> its row's time
        self.missing: list[str] = []  # events the table has no row for

    @property
    def t_stop(self) -> float:
        return float(np.asarray(self.raw.channels["t"])[-1])

    def _add(self, t_end: float, step: float, last_only: bool, exact: bool = False) -> bool:
        rows = self.raw.rows_at(t_end, step)
        if not len(rows["t"]) or float(rows["t"][-1]) != t_end:
            return False
        if last_only:
            rows = {k: np.asarray(v)[-1:] for k, v in rows.items()}
        self.raw.channels = merge_rows(self.raw.channels, rows, exact)
        return True

    def _at(self, name: str, t: float, exact: bool = False) -> bool:
        """A row at ``t`` for the event ``name`` (False: none could be made)."""
        if not self.t0 < t < self.t_stop:
            if t in (self.t0, self.t_stop):
                self.named[name] = t
                return False
            self.missing.append(name)
            return False
        have = np.asarray(self.raw.channels["t"], dtype=float)
        j = near(have, t) if not exact else (int(np.argmax(have == t)) if t in have else None)
        if j is not None:  # a row at that instant already
            self.named[name] = float(have[j])
            return False
        if self.raw.rows_at is None or not self._add(t, t - self.t0, True, exact):
            self.missing.append(name)
            return False
        self.named[name] = t
        return True

    def add_opening(self) -> None:
        """The resolved rows of the opening window and the rows at the end of the filling."""
        p = self.p
        if self.raw.rows_at is None:
            return
        if self.grid == "resolved" and self.step is not None:
            from ..events import opening_window

            end = min(self.t0 + opening_window(p), self.t_stop)
            if end > self.t0 and self._add(end, self.step, last_only=False):
                self.window = (self.t0, end)
        if p[P.INFLATION] != 0.0:
            # the first time the physics takes as filled (τ = t − t_d ≥ t_f, in floating
            # point: t_d + t_f may round below), and the one before it, the left limit
            t_d, t_f = float(p[P.DEPLOY_TIME]), float(p[P.FILL_TIME])
            t_fill = t_d + t_f
            while t_fill - t_d < t_f:
                t_fill = float(np.nextafter(t_fill, math.inf))
            self._at("end_of_fill", t_fill, exact=True)  # a row of its own: the right limit
            left = float(np.nextafter(t_fill, -math.inf))  # the filling's law still holds
            self._at("end_of_fill_left_limit", left, exact=True)

    def add_events(self, events: dict[str, Any]) -> bool:
        """Rows at the located events; True when rows were added.  With an elastic riser
        the longest riser is one: ``longest_riser`` in ``events``, at the vertex of the
        parabola through the longest row and its neighbours (:func:`~crosscheck.events.refined`),
        where ḋ = 0 between rows."""
        added = False
        ch = self.raw.channels
        if self.scenario.riser.elastic and "riser_length" in ch and self.raw.rows_at is not None:
            from ..events import refined

            t, d = np.asarray(ch["t"], dtype=float), np.asarray(ch["riser_length"], dtype=float)
            t_long, _ = refined(t, d, int(np.argmax(d)), tuple(P.time_breakpoints(self.p)))
            events["longest_riser"] = {"t": t_long}
            added |= self._at("longest_riser", t_long)
        if "design_altitude" in events:
            added |= self._at("design_altitude", float(events["design_altitude"]["t"]))
        switches = events.get("riser_switches") or []
        for s in switches[:MAX_SWITCH_ROWS]:
            added |= self._at(f"riser_{s['state']}", float(s["t"]))
        if len(switches) > MAX_SWITCH_ROWS:
            self.missing.append(f"riser switches after the first {MAX_SWITCH_ROWS}")
        for name in ("snatch_load", "opening_load", "peak_tension"):
            if name in events:
                added |= self._at(name, float(events[name]["t"]))
        return added

    def finish(self, events: dict[str, Any], columns: dict[str, np.ndarray], tension: bool):
        """The ``event`` column into ``columns``, the load events' tensions from their rows,
        and the JSON's ``output`` record."""
        t = columns["t"]
        if self.raw.rows_at is not None and tension:
            T = columns["tension"]
            for name in ("snatch_load", "opening_load"):
                if name in events and name in self.named:
                    i = self._peak_row(t, T, near(t, self.named[name]))
                    if abs(t[i] - self.named[name]) > SAME_INSTANT:  # a row beats the vertex
                        events[name]["t"] = float(t[i])
                        self._largest(name, float(t[i]))
                    events[name]["tension"] = float(T[i])
                    if name == "opening_load":
                        events[name].update(
                            opening_factors(float(T[i]), self.scenario, self.start, self.p)
                        )
            if "longest_riser" in events and "riser_length" in columns:
                i = int(np.argmax(columns["riser_length"]))
                events["longest_riser"] = {
                    "t": float(t[i]),
                    "riser_length": float(columns["riser_length"][i]),
                }
                self._largest("longest_riser", float(t[i]))
            if "peak_tension" in events:
                i = int(np.argmax(T))
                events["peak_tension"].update(t=float(t[i]), tension=float(T[i]))
                self._largest("peak_tension", float(t[i]))
        self.named["deployment"] = float(t[0])
        self.named["stop"] = float(t[-1])
        if self.scenario.riser.elastic:
            from ..physics.riser import taut_at

            if taut_at(self.p[P.LC], self.p[P.STRETCH_SPEED], self.p):
                self.named["line_stretch"] = float(t[0])
        labels = [[] for _ in range(len(t))]
        for name, when in sorted(self.named.items(), key=lambda kv: kv[1]):
            i = near(t, when)
            if i is not None:
                labels[i].append(name)
            elif name not in self.missing:
                self.missing.append(name)
        columns["event"] = np.array([";".join(sorted(x)) for x in labels], dtype=object)
        return self._record()

    def _peak_row(self, t: np.ndarray, T: np.ndarray, i: int) -> int:
        """The largest row near row ``i``, a load event's (within two spacings of the finer of
        the fine series and the resolved rows, on either side): where the table's rows are
        finer than the fine series the peak was located on, a row may beat its vertex."""
        fine = self.raw.fine
        spacing = self.scenario.simulation.output_step
        if fine is not None and len(fine["t"]) > 1:
            spacing = float(np.median(np.diff(fine["t"])))
        if self.step is not None and self.window is not None:
            spacing = max(spacing, self.step)
        lo = int(np.searchsorted(t, t[i] - 2.0 * spacing))
        hi = int(np.searchsorted(t, t[i] + 2.0 * spacing, side="right"))
        j = lo + int(np.argmax(T[lo:hi]))
        return j if T[j] > T[i] else i

    def _largest(self, name: str, t: float) -> None:
        """The event ``name`` at the table's largest row, time ``t``; where it was located
        elsewhere (a parabola's vertex on a coarse grid that a row beats), that row stays in
        the table as ``<name>_located``."""
        located = self.named.get(name)
        if located is not None and abs(located - t) > SAME_INSTANT:
            self.named[f"{name}_located"] = located
        self.named[name] = t

    def _record(self) -> dict[str, Any]:
        h = self.scenario.simulation.output_step
        out: dict[str, Any] = {"grid": self.grid, "output_step": h}
        if self.window is not None:
            out["resolved_step"] = self.step
            out["resolved_window"] = list(self.window)
            out["note"] = (
                f"rows every {self.step:.4g} s over the opening window "
                f"{self.window[0]:.6g}…{self.window[1]:.6g} s ({RESOLVED_SAMPLES} per "
                f"half-period of the riser's axial mode and per fill time, whichever is "
                f"shorter), every {h:g} s elsewhere, and a row at each event (the event column)"
            )
        elif self.raw.rows_at is None:
            out["grid"] = "uniform"
            out["note"] = (
                "this backend gives its state only at its output samples: the table is the "
                f"uniform {h:g} s grid, and the load events, located on its fine series of "
                "the opening window, may lie between rows"
            )
        else:
            out["note"] = f"rows every {h:g} s, and a row at each event (the event column)"
        out["event_rows"] = sorted(self.named)
        if self.missing:
            out["events_without_rows"] = sorted(set(self.missing))
        return out


class Backend(ABC):
    """Base class of every formulation."""

    name: ClassVar[str]
    description: ClassVar[str]
    capabilities: ClassVar[Capability]
    integrator: ClassVar[str]
    Settings: ClassVar[type[BackendSettings]]
    #: the modules of its engine, which a worker process imports beforehand
    #: (:mod:`crosscheck.processes`); imported lazily everywhere else
    engine_modules: ClassVar[tuple[str, ...]] = ()

    # ------------------------------------------------------------------ hooks
    @abstractmethod
    def _solve(
        self, scenario: Scenario, start: DeploymentState, p: np.ndarray, settings: Any
    ) -> RawSolution:
        """Integrate the descent from ``start`` until ``stop_altitude`` or ``max_time``."""

    def prepare(
        self, scenario: Scenario, start: DeploymentState, p: np.ndarray, settings: Any
    ) -> None:
        """One-off work excluded from the run's wall time (compilation, derivation).

        The default does nothing; its time is reported as ``prepare_time``.
        """
        return None

    def engine_version(self) -> str:
        """The version of the engine behind the backend (numba, exudyn, pymunk, ...)."""
        return f"crosscheck {__version__}"

    # ------------------------------------------------------------------ shared work
    def check_applicable(self, scenario: Scenario) -> None:
        """:class:`NotApplicableError` when the scenario needs a capability the backend lacks."""
        missing = required_capabilities(scenario) & ~self.capabilities
        if missing:
            what = ", ".join(_FEATURE_TEXT[c] for c in Capability if c.value and c in missing)
            raise NotApplicableError(f"{self.name}: cannot represent {what} (not applicable)")

    def settings_for(self, scenario: Scenario, **overrides: Any) -> BackendSettings:
        """The backend's settings: documented defaults < ``[solver.<name>]`` < ``overrides``.

        Every ``[solver.<name>]`` table is checked against its own backend, whichever backend
        runs, so that a misspelt table or setting is never silently ignored.
        """
        check_solver_tables(scenario)
        return _settings(
            self, scenario, {**scenario.solver.get(self.name, {}), **overrides}, set(overrides)
        )

    def run(
        self, scenario: Scenario, *, timeout: float | None = None, **settings_overrides: Any
    ) -> Trajectory:
        """Run the descent of ``scenario`` and return its :class:`Trajectory`.

        Raises :class:`NotApplicableError` for a scenario the backend cannot represent and
        :class:`BackendError` on a numerical failure (including an energy balance or a
        constraint drift beyond the settings' limits, and ``timeout`` seconds passing); never
        returns a table that contains NaN where the backend claims a quantity.
        """
        settings = self.settings_for(scenario, **settings_overrides)
        self.check_applicable(scenario)
        spatial = scenario.simulation.spatial  # MODEL.md §11: the same steps, other columns
        start, p = spatial_prepare(scenario) if spatial else prepare(scenario)
        with deadline.limit(timeout):
            t0 = time.perf_counter()
            self.prepare(scenario, start, p, settings)
            t1 = time.perf_counter()
            try:
                raw = self._solve(scenario, start, p, settings)
            except BackendError as exc:
                if str(exc).startswith(f"{self.name}:"):
                    raise
                raise BackendError(f"{self.name}: {exc}") from None
            wall = time.perf_counter() - t1
        grid = output_grid(scenario)
        rows = EventRows(raw, scenario, start, p, grid)
        samples = dataclasses.replace(raw, channels=dict(raw.channels))
        t_rows = time.perf_counter()
        rows.add_opening()
        columns = self._columns(raw, p, scenario)
        self._check_finite(columns)
        # the events are located on the output samples and the fine series, as without the
        # extra rows (which come from other runs of the solver: interleaved with the
        # samples, their round-off would make false local peaks)
        events = self._events(scenario, start, self._columns(samples, p, scenario), raw, p)
        if rows.add_events(events):  # the events' own rows: the table again with them
            columns = self._columns(raw, p, scenario)
            self._check_finite(columns)
        rows_time = time.perf_counter() - t_rows  # the solver's runs for the extra rows
        warnings = list(raw.warnings)
        if spatial:
            columns.update(spatial_energy_balance(columns, p))
        else:
            columns.update(energy_balance(columns, p, scenario))
        self._check_limits(columns, settings, scenario)
        output = rows.finish(events, columns, Capability.RISER_TENSION in self.capabilities)
        output["rows_time"] = rows_time  # s, beside wall_time (which is the descent's alone)
        warnings += self._warnings(scenario, columns, raw)
        invariants = self._invariants(columns)
        if Capability.RISER_TENSION in self.capabilities:
            invariants["slack_samples"] = int(
                np.sum(columns["tension"] < -SLACK_TOLERANCE * scenario_weight(scenario))
            )
        fixed = SPATIAL_COLUMNS if spatial else COLUMNS
        data = {c: columns[c] for c in fixed}  # the columns, no DataFrame (Trajectory)
        data.update((c, v) for c, v in columns.items() if c not in fixed)
        meta = {
            "backend": self.name,
            **({"model": "spatial"} if spatial else {}),  # a planar run's JSON is unchanged
            "description": self.description,
            "status": "ok",
            "engine": self.engine_version(),
            "integrator": self.integrator,
            "capabilities": self.capabilities.names(),
            "apparent_mass": self.capabilities.apparent_mass,
            "settings": dataclasses.asdict(settings),
            "wall_time": wall,
            "prepare_time": t1 - t0,
            "stats": raw.stats,
            "events": events,
            "output": output,
            "invariants": invariants,
            "warnings": warnings,
            "scenario": {
                "name": scenario.meta.name,
                "source": scenario.source,
                "digest": scenario.digest(),
            },
            "versions": {
                "python": platform.python_version(),
                "numpy": np.__version__,
                "crosscheck": __version__,
            },
        }
        return Trajectory(data=data, meta=meta)

    # ------------------------------------------------------------------ helpers
    def _columns(
        self, raw: RawSolution, p: np.ndarray, scenario: Scenario
    ) -> dict[str, np.ndarray]:
        if scenario.simulation.spatial:
            return spatial_columns(
                raw.channels,
                p,
                scenario,
                Capability.RISER_TENSION in self.capabilities,
                Capability.CONSTRAINT_DRIFT in self.capabilities,
            )
        ch = dict(raw.channels)
        t = np.asarray(ch.pop("t"), dtype=float)
        out: dict[str, np.ndarray] = {"t": t}
        if "q" in ch:
            q, dq = np.asarray(ch.pop("q")), np.asarray(ch.pop("dq"))
            names = ("x_p", "y_p", "phi_p", "phi_c", "phi_b")
            for i, name in enumerate(names):
                out[name] = q[:, i]
                out["d" + name] = dq[:, i]
            out.update(derived_channels(t, q, dq, p))
        out.update({k: np.asarray(v, dtype=float) for k, v in ch.items()})
        if "q" in raw.channels and "vx_b" in ch:
            # B's own CM velocity (maximal coordinates) rather than the chain's
            out.update(
                flight_channels(
                    t,
                    out["y_p"],
                    out["dx_p"],
                    out["dy_p"],
                    out["phi_p"],
                    out["y_b"],
                    out["vx_b"],
                    out["vy_b"],
                    out["phi_b"],
                    p,
                )
            )
        for c in COLUMNS:
            if c not in out:
                out[c] = np.full(len(t), np.nan)
        if Capability.RISER_TENSION in self.capabilities:
            if "riser_length" not in out:
                out["riser_length"] = np.full(len(t), p[P.LC])
            if not scenario.riser.elastic and Capability.CONSTRAINT_DRIFT in self.capabilities:
                out["riser_drift"] = out["riser_length"] - p[P.LC]
        if scenario.wind is not None and not np.all(np.isnan(out["y_p"])):
            out.update(wind_channels(t, out["y_p"], p))
        return out

    def _check_finite(self, columns: dict[str, np.ndarray]) -> None:
        spatial = "z_b" in columns  # MODEL.md §11.5's columns
        required = ["t", "x_b", "y_b", "vx_b", "vy_b", "v_b"]
        if spatial:
            required += ["z_b", "vz_b"]
        if Capability.ATTITUDE in self.capabilities:
            required += list(SPATIAL_ATTITUDE_COLUMNS if spatial else ATTITUDE_COLUMNS)
        if Capability.RISER_TENSION in self.capabilities:
            required.append("tension")
        for c in required:
            bad = ~np.isfinite(columns[c])
            if bad.any():
                t_bad = columns["t"][np.argmax(bad)]
                raise BackendError(
                    f"{self.name}: {c} is not finite from t = {t_bad:.6g} s (the solution diverged)"
                )

    def _check_limits(
        self, columns: dict[str, np.ndarray], settings: BackendSettings, scenario: Scenario
    ) -> None:
        """Fail a run whose energy balance or constraint drift breaks the settings' limits.

        A wrong table must never leave with exit status 0: a coarse tolerance or an unstable
        fixed step can give a smooth-looking but wrong descent, and its energy balance shows
        it (a sound run has a relative residual of 1e-11 to 1e-6, such a one 1e-2 and more).
        """
        limit = settings.max_energy_residual
        residual = relative_energy_residual(columns)
        if not residual <= limit:
            raise BackendError(
                f"{self.name}: the energy balance fails (relative residual {residual:.2g} > "
                f"max_energy_residual {limit:g}): the integration is unstable or too coarse; "
                f"tighten solver.{self.name} (a smaller step or tolerance)"
            )
        if "riser_drift" in columns and Capability.CONSTRAINT_DRIFT in self.capabilities:
            drift = float(np.max(np.abs(columns["riser_drift"])))
            if not drift <= settings.max_drift:
                i = int(np.argmax(np.abs(columns["riser_drift"])))
                raise BackendError(
                    f"{self.name}: the riser's length drifts by {drift:.3g} m (at t = "
                    f"{columns['t'][i]:.6g} s) > max_drift {settings.max_drift:g} m: tighten "
                    f"solver.{self.name}"
                )

    def _events(
        self,
        scenario: Scenario,
        start: DeploymentState,
        columns: dict[str, np.ndarray],
        raw: RawSolution,
        p: np.ndarray,
    ) -> dict[str, Any]:
        t, y, v = columns["t"], columns["y_b"], columns["v_b"]
        if scenario.simulation.spatial:
            deployment = deployment_record(start)
        else:
            deployment = {
                "t": start.time,
                "x_b": start.x_b,
                "y_b": start.y_b,
                "v_b": math.hypot(start.vx, start.vy),
                "airspeed": start.airspeed,
                "flight_path_angle_deg": math.degrees(start.flight_path_angle),
            }
        events: dict[str, Any] = {
            "deployment": deployment,
            "stop": {
                "t": float(t[-1]),
                "x_b": float(columns["x_b"][-1]),
                "y_b": float(y[-1]),
                **({"z_b": float(columns["z_b"][-1])} if "z_b" in columns else {}),
                "v_b": float(v[-1]),
                "reached_stop_altitude": bool(raw.reached_stop),
            },
        }
        if scenario.design is not None:
            altitude = scenario.design.altitude
            design = raw.events.get("design_altitude") or crossing(t, y, v, altitude)
            if design:
                events["design_altitude"] = {"altitude": altitude, **design}
        for key, value in raw.events.items():  # what the backend located itself
            events.setdefault(key, value)
        if Capability.RISER_TENSION in self.capabilities:
            events.update(load_events(t, columns["tension"], scenario, start, p, raw.fine))
        return events

    def _warnings(
        self, scenario: Scenario, columns: dict[str, np.ndarray], raw: RawSolution
    ) -> list[str]:
        out = []
        if not raw.reached_stop:
            out.append(
                f"max_time reached at t = {columns['t'][-1]:.6g} s before the stop "
                f"altitude {scenario.simulation.stop_altitude:g} m"
            )
        if Capability.RISER_TENSION in self.capabilities:
            slack = columns["tension"] < -SLACK_TOLERANCE * scenario_weight(scenario)
            if slack.any():
                out.append(
                    f"slack riser (tension < 0) in {int(slack.sum())} samples, first at "
                    f"t = {columns['t'][np.argmax(slack)]:.6g} s, min "
                    f"{columns['tension'].min():.4g} N"
                )
        if "riser_drift" in columns:
            drift = np.abs(columns["riser_drift"])
            if drift.max() > DRIFT_WARNING:
                out.append(
                    f"riser-length drift up to {drift.max():.3g} m (above "
                    f"{DRIFT_WARNING:g} m), largest at t = "
                    f"{columns['t'][np.argmax(drift)]:.6g} s"
                )
        if scenario.environment.atmosphere == "isa":
            y = np.concatenate((columns["y_p"], columns["y_b"]))
            y = y[np.isfinite(y)]
            if y.size and (y.max() > ISA_MAX_ALTITUDE or y.min() < ISA_MIN_ALTITUDE):
                out.append("altitude outside the ISA model's range −1…20 km")
        return out

    def _invariants(self, columns: dict[str, np.ndarray]) -> dict[str, float]:
        inv: dict[str, float] = {}
        if "energy_residual" in columns:
            inv["energy_residual_max_J"] = float(np.max(np.abs(columns["energy_residual"])))
            inv["energy_residual_relative"] = relative_energy_residual(columns)
        if "riser_drift" in columns:
            inv["riser_drift_max_m"] = float(np.max(np.abs(columns["riser_drift"])))
        if "transverse_force" in columns and "tension" in columns:
            peak = max(float(np.max(np.abs(columns["tension"]))), 1e-300)
            inv["transverse_force_max_N"] = float(np.max(np.abs(columns["transverse_force"])))
            inv["transverse_force_relative"] = inv["transverse_force_max_N"] / peak
        return inv


# ---------------------------------------------------------------------------------- settings
#: the registry, name -> class: defined here, where every backend checks a scenario's
#: ``[solver.NAME]`` tables against it, and filled by :mod:`crosscheck.backends` (which
#: imports the backends), so that this module imports nothing above it
REGISTRY: dict[str, type[Backend]] = {}


def check_solver_tables(scenario: Scenario) -> None:
    """Every ``[solver.NAME]`` table names a backend and only its settings, with good values."""
    for name, table in scenario.solver.items():
        if name not in REGISTRY:
            raise ScenarioError(
                _source(scenario, f"solver.{name}", table),
                f"solver.{name}",
                dict(table),
                f"unknown backend (known: {', '.join(REGISTRY)})",
            )
        _settings(REGISTRY[name], scenario, dict(table), set())


def _source(scenario: Scenario, key: str, table: Any = None) -> str:
    """ "--set" for a key given on the command line, else the scenario's file."""
    kinds = [v[0] for k, v in scenario.provenance.items() if k == key or k.startswith(key + ".")]
    return "--set" if "override" in kinds else scenario.source


def _settings(
    backend, scenario: Scenario, values: dict[str, Any], from_call: set[str]
) -> BackendSettings:
    cls = backend.Settings
    name = backend.name
    known = {f.name: f for f in dataclasses.fields(cls)}
    defaults = cls()
    checked = {}
    for key, value in values.items():
        full = f"solver.{name}.{key}"
        source = "run()" if key in from_call else _source(scenario, full)
        if key not in known:
            raise ScenarioError(source, full, value, f"unknown setting (known: {', '.join(known)})")
        checked[key] = _setting_value(source, full, key, value, getattr(defaults, key))
    settings = cls(**checked)
    problem = settings.validate()
    if problem:
        key, msg = problem
        full = f"solver.{name}.{key}"
        source = "run()" if key in from_call else _source(scenario, full)
        raise ScenarioError(source, full, getattr(settings, key), msg)
    return settings


def _setting_value(source: str, full: str, key: str, value: Any, default: Any) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(source, full, value, "expected true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(source, full, value, "expected a whole number")
        if not -MAX_INTEGER_SETTING <= value <= MAX_INTEGER_SETTING:
            raise ScenarioError(source, full, value, f"must lie within ±{MAX_INTEGER_SETTING:g}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(source, full, value, "expected a number")
        try:
            x = float(value)
        except OverflowError:
            raise ScenarioError(source, full, value, "is too large") from None
        if math.isnan(x) or (math.isinf(x) and not (key.startswith("max_") and x > 0)):
            raise ScenarioError(source, full, value, "must be finite")
        return x
    if not isinstance(value, type(default)):
        raise ScenarioError(source, full, value, f"expected {type(default).__name__}")
    return value
