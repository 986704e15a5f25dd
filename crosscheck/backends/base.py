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
   numerical failure raises :class:`~crosscheck.errors.BackendError` with one line.
3. Optionally ``prepare`` (compilation, derivation: excluded from ``wall_time``, reported as
   ``prepare_time``) and ``engine_version``.  Heavy engines are imported inside the methods,
   so that the registry imports without them.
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
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import BackendError, ScenarioError
from ..invariants import energy_balance, relative_energy_residual
from ..physics import params as P
from ..physics.atmosphere import ISA_MAX_ALTITUDE, ISA_MIN_ALTITUDE
from ..physics.deployment import DeploymentState, deployment_state
from ..physics.geometry import derived_channels, flight_angles
from ..scenario import Scenario
from ..trajectory import ATTITUDE_COLUMNS, COLUMNS, Trajectory


class Capability(enum.Flag):
    """What a backend can represent.  Comparison and tests read these, never backend names."""

    NONE = 0
    ATTITUDE = enum.auto()  # angles and rates of P, riser and B
    RISER_TENSION = enum.auto()  # the constraint force in the riser
    APPARENT_MASS_EXACT = enum.auto()  # the orientation-dependent apparent mass, exactly
    APPARENT_MASS_APPROXIMATE = enum.auto()  # an approximation of it
    CONSTRAINT_DRIFT = enum.auto()  # the riser length is not exact and its drift is reported
    TRANSVERSE_FORCE = enum.auto()  # reports the transverse force residual of the massless link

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


SLACK_TOLERANCE = 1e-6  # a tension below −1e-6 of the system's weight is a slack riser
DRIFT_WARNING = 1e-6  # m; a riser-length drift beyond this is reported as a warning


def scenario_weight(scenario: Scenario) -> float:
    """(mp + mb) g, N: the scale of the riser tension."""
    return (scenario.parachute.mass + scenario.projectile.mass) * scenario.environment.g


@dataclass
class RawSolution:
    """What a backend's ``_solve`` returns.

    ``channels`` holds ``t`` and either ``q``/``dq`` arrays of shape (n, 5) (the rest is
    derived here) or any MODEL.md §7 columns directly; ``tension`` when the backend has it;
    extras (``riser_drift``, ``transverse_force``, ...) are kept as extra columns.
    ``events`` may hold exact event records the backend located itself:
    ``{"design_altitude": {"t": ..., "v_b": ...}}``.
    """

    channels: dict[str, np.ndarray]
    reached_stop: bool
    stats: dict[str, Any] = field(default_factory=dict)
    events: dict[str, dict[str, float]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


class Backend(ABC):
    """Base class of every formulation."""

    name: ClassVar[str]
    description: ClassVar[str]
    capabilities: ClassVar[Capability]
    integrator: ClassVar[str]
    Settings: ClassVar[type]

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
    def settings_for(self, scenario: Scenario, **overrides: Any) -> Any:
        """The backend's settings: documented defaults < ``[solver.<name>]`` < ``overrides``.

        A ``[solver.<name>]`` table for a backend that does not exist is an error, so that a
        misspelt table is never silently ignored.
        """
        from . import REGISTRY

        for name, table in scenario.solver.items():
            if name not in REGISTRY:
                raise ScenarioError(
                    scenario.source,
                    f"solver.{name}",
                    dict(table),
                    f"unknown backend (known: {', '.join(REGISTRY)})",
                )
        merged = dict(scenario.solver.get(self.name, {}))
        merged.update(overrides)
        known = {f.name: f for f in dataclasses.fields(self.Settings)}
        values = {}
        for key, value in merged.items():
            if key not in known:
                raise ScenarioError(
                    scenario.source,
                    f"solver.{self.name}.{key}",
                    value,
                    f"unknown setting (known: {', '.join(known)})",
                )
            default = getattr(self.Settings(), key)
            if isinstance(default, bool):
                ok = isinstance(value, bool)
            elif isinstance(default, int | float):
                ok = isinstance(value, int | float) and not isinstance(value, bool)
                if ok:
                    value = type(default)(value)
            else:
                ok = isinstance(value, type(default))
            if not ok:
                raise ScenarioError(
                    scenario.source,
                    f"solver.{self.name}.{key}",
                    value,
                    f"expected {type(default).__name__}",
                )
            values[key] = value
        settings = self.Settings(**values)
        check = getattr(settings, "validate", None)
        if check is not None:
            problem = check()
            if problem:
                key, msg = problem
                raise ScenarioError(
                    scenario.source, f"solver.{self.name}.{key}", getattr(settings, key), msg
                )
        return settings

    def run(self, scenario: Scenario, **settings_overrides: Any) -> Trajectory:
        """Run the descent of ``scenario`` and return its :class:`Trajectory`.

        Raises :class:`BackendError` on a numerical failure; never returns a table that
        contains NaN where the backend claims a quantity.
        """
        settings = self.settings_for(scenario, **settings_overrides)
        start = deployment_state(scenario)
        p = P.pack(scenario)
        t0 = time.perf_counter()
        self.prepare(scenario, start, p, settings)
        t1 = time.perf_counter()
        raw = self._solve(scenario, start, p, settings)
        wall = time.perf_counter() - t1
        columns = self._columns(raw, p)
        self._check_finite(columns)
        warnings = list(raw.warnings)
        if Capability.ATTITUDE in self.capabilities:
            columns.update(energy_balance(columns, p))
            self._check_energy_balance(columns, settings)
        events = self._events(scenario, start, columns, raw)
        warnings += self._warnings(scenario, columns, raw)
        invariants = self._invariants(columns)
        if Capability.RISER_TENSION in self.capabilities:
            invariants["slack_samples"] = int(
                np.sum(columns["tension"] < -SLACK_TOLERANCE * scenario_weight(scenario))
            )
        data = pd.DataFrame({c: columns[c] for c in COLUMNS})
        for extra, values in columns.items():
            if extra not in COLUMNS:
                data[extra] = values
        meta = {
            "backend": self.name,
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
    def _columns(self, raw: RawSolution, p: np.ndarray) -> dict[str, np.ndarray]:
        ch = dict(raw.channels)
        t = np.asarray(ch.pop("t"), dtype=float)
        out: dict[str, np.ndarray] = {"t": t}
        if "q" in ch:
            q, dq = np.asarray(ch.pop("q")), np.asarray(ch.pop("dq"))
            names = ("x_p", "y_p", "phi_p", "phi_c", "phi_b")
            for i, name in enumerate(names):
                out[name] = q[:, i]
                out["d" + name] = dq[:, i]
            out.update(derived_channels(q, dq, p))
        out.update({k: np.asarray(v, dtype=float) for k, v in ch.items()})
        if "q" in raw.channels and "vx_b" in ch:
            # B's own CM velocity (maximal coordinates) rather than the chain's
            out["v_b"], out["theta_b"], out["alpha_b"] = flight_angles(
                out["phi_b"], out["vx_b"], out["vy_b"]
            )
        for c in COLUMNS:
            if c not in out:
                out[c] = np.full(len(t), np.nan)
        return out

    def _check_finite(self, columns: dict[str, np.ndarray]) -> None:
        required = ["t", "x_b", "y_b", "vx_b", "vy_b", "v_b"]
        if Capability.ATTITUDE in self.capabilities:
            required += list(ATTITUDE_COLUMNS)
        if Capability.RISER_TENSION in self.capabilities:
            required.append("tension")
        for c in required:
            bad = ~np.isfinite(columns[c])
            if bad.any():
                t_bad = columns["t"][np.argmax(bad)]
                raise BackendError(
                    f"{self.name}: {c} is not finite from t = {t_bad:.6g} s (the solution diverged)"
                )

    def _check_energy_balance(self, columns: dict[str, np.ndarray], settings: Any) -> None:
        """Fail a run whose energy balance breaks its ``max_energy_residual`` setting.

        A backend whose settings declare that limit (a fixed-step explicit scheme can blow up
        in the light parachute's pitch and settle again, leaving a smooth-looking but wrong
        table) gets a :class:`BackendError` instead of a table; about 1e-8 to 1e-6 is a sound
        run, 1e-2 and more such a one.
        """
        limit = getattr(settings, "max_energy_residual", None)
        if limit is None:
            return
        residual = relative_energy_residual(columns)
        if not residual <= limit:
            raise BackendError(
                f"{self.name}: the energy balance fails (relative residual "
                f"{residual:.2g} > max_energy_residual {limit:g}): the "
                "integration is unstable or too coarse; try a smaller step_size"
            )

    def _events(
        self,
        scenario: Scenario,
        start: DeploymentState,
        columns: dict[str, np.ndarray],
        raw: RawSolution,
    ) -> dict[str, Any]:
        t, y, v = columns["t"], columns["y_b"], columns["v_b"]
        events: dict[str, Any] = {
            "deployment": {
                "t": start.time,
                "x_b": start.x_b,
                "y_b": start.y_b,
                "v_b": math.hypot(start.vx, start.vy),
                "flight_path_angle_deg": math.degrees(start.flight_path_angle),
            },
            "stop": {
                "t": float(t[-1]),
                "x_b": float(columns["x_b"][-1]),
                "y_b": float(y[-1]),
                "v_b": float(v[-1]),
                "reached_stop_altitude": bool(raw.reached_stop),
            },
        }
        design = raw.events.get("design_altitude") or crossing(t, y, v, P.DESIGN_POINT_ALTITUDE)
        if design:
            events["design_altitude"] = {"altitude": P.DESIGN_POINT_ALTITUDE, **design}
        if Capability.RISER_TENSION in self.capabilities:
            i = int(np.argmax(columns["tension"]))
            events["peak_tension"] = {"t": float(t[i]), "tension": float(columns["tension"][i])}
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


def nonpositive_setting(settings: Any, keys: tuple[str, ...]) -> tuple[str, str] | None:
    """For ``Settings.validate``: the first of ``keys`` that is not positive, or None."""
    for key in keys:
        if not getattr(settings, key) > 0:
            return key, "must be positive"
    return None


def crossing(t: np.ndarray, y: np.ndarray, v: np.ndarray, level: float) -> dict[str, float]:
    """First downward crossing of ``level`` by y, linearly interpolated; {} when none."""
    above = y > level
    idx = np.nonzero(above[:-1] & ~above[1:])[0]
    if idx.size == 0:
        return {}
    i = int(idx[0])
    w = (y[i] - level) / (y[i] - y[i + 1])
    return {"t": float(t[i] + w * (t[i + 1] - t[i])), "v_b": float(v[i] + w * (v[i + 1] - v[i]))}
