"""The report's sections for docs/model.md §10: the canopy's opening, the elastic riser, wind.

Each section exists only for a scenario with the table it is about ([inflation], an elastic
riser, [wind]); its function returns None otherwise.  The numbers come from the runs' own
records: the load events of :mod:`crosscheck.events` (located by each backend on its fine
series of the opening window where it gives one), the trajectory columns ``riser_length``,
``wind_x`` and ``wind_y``, and, for the wind, a run of the reference backend on the scenario
without its [wind] table (:func:`crosscheck.report.runner.still_air_scenario`).

Nothing here branches on a backend's name: a backend without a riser tension has no load
events, and one that cannot represent the scenario is listed as not applicable.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..physics import params as P
from ..physics.loads import parachute_drag_area
from ..physics.riser import AxialMode, reduced_mass
from ..summary import INSTANT_INFLATION, LOAD_EVENTS, peak_tension_kind
from .runner import BackendResult

SAMPLE_TIME_MATCH = 1e-9  # s: an event this close to an output sample was found on the samples
#: the peak tension "is" a load event when they differ by less than this, relative: the
#: snatch load is the vertex of a parabola through the fine samples, the peak the largest one
SAME_PEAK_REL = 1e-4


def spread(rows: Sequence[Any], keys: Sequence[str]) -> dict[str, dict[str, float]]:
    """min, max, max − min and the count of each attribute ``keys`` over ``rows`` (None
    values left out; a key no row has is absent)."""
    out = {}
    for key in keys:
        values = [float(getattr(r, key)) for r in rows if getattr(r, key) is not None]
        if values:
            out[key] = {
                "min": min(values),
                "max": max(values),
                "spread": max(values) - min(values),
                "n": len(values),
            }
    return out


def _absent(
    results: Mapping[str, BackendResult], has, why=lambda tr: "has no riser tension"
) -> list[tuple[str, str]]:
    """(backend, why) of the backends that have no row: not applicable, failed, or lacking
    the quantity (``has(trajectory)`` false; ``why(trajectory)`` says why)."""
    out = []
    for name, res in results.items():
        if res.not_applicable:
            out.append((name, "not applicable to this scenario"))
        elif not res.ok:
            out.append((name, "failed to run"))
        elif not has(res.trajectory):
            out.append((name, why(res.trajectory)))
    return out


def _no_opening_load(tr) -> str:
    """Why a run has no opening load: its record of the opening window without a peak, else
    (a backend without a tension) that it has no riser tension."""
    none = tr.events.get("no_opening_load")
    if not none:
        return "has no riser tension"
    return (
        f"no opening peak in the opening window t = {none['window_start']:.3f} … "
        f"{none['window_end']:.3f} s ({none['reason']})"
    )


def _on_samples(tr, t: float) -> bool:
    """Whether an event time is one of the trajectory's output samples."""
    return bool(np.any(np.abs(tr.data["t"].to_numpy(float) - t) <= SAMPLE_TIME_MATCH))


def _located(tr, t: float) -> str:
    """Where a backend located its opening load: "fine series (its own row)" where the table
    has the event's row (docs/model.md §7), else on the "output samples" or the "fine
    series" between them."""
    if "event" in tr.data and _on_samples(tr, t):
        names = tr.data["event"].fillna("").astype(str)
        if names.str.contains("opening_load").any():
            return "fine series (its own row)"
    return "output samples" if _on_samples(tr, t) else "fine series"


def same_peak(peak: Mapping[str, float], event: Mapping[str, float], step: float) -> bool:
    """Whether the ``peak_tension`` record and a load event are the same peak: within one
    output ``step`` (s) and :data:`SAME_PEAK_REL` of the tension."""
    return abs(event["t"] - peak["t"]) <= step and abs(
        event["tension"] - peak["tension"]
    ) <= SAME_PEAK_REL * abs(peak["tension"])


def peak_is(tr, scenario) -> list[str]:
    """The load events (``snatch_load``, ``opening_load``) that the run's peak tension is."""
    events = tr.events
    peak = events.get("peak_tension")
    if not peak:
        return []
    step = scenario.simulation.output_step
    return [e for e in LOAD_EVENTS if e in events and same_peak(peak, events[e], step)]


def _peak_note(tr, scenario) -> str:
    """What the largest tension of the descent is, in words."""
    if peak_tension_kind(tr, scenario) == INSTANT_INFLATION:
        return INSTANT_INFLATION
    return " and ".join(e.replace("_", " ") for e in peak_is(tr, scenario))


# ----------------------------------------------------------------------------- opening
@dataclass(frozen=True)
class OpeningRow:
    """One backend's ``opening_load`` event (N, s; factors dimensionless) and the largest
    tension of its descent, with what that is."""

    backend: str
    tension: float
    t: float
    factor: float
    pflanz_factor: float
    factor_difference: float
    pflanz_peak_time: float
    peak_tension: float
    t_peak_tension: float
    peak_note: str
    located: str  # "fine series" (between output samples) or "output samples"


@dataclass(frozen=True)
class Opening:
    """The opening section: the common opening conditions (computed here from the shared
    deployment state, as :mod:`crosscheck.events` does for each backend's record: the same
    for every backend) and one row per backend with an opening load."""

    deploy_time: float  # t_d, s
    fill_time: float  # t_f, s
    window: float  # s after t_d: the opening window the backends resolve finely
    dynamic_pressure: float  # q_d, Pa
    drag_area: float  # CTp·Sp, m²
    ballistic_parameter: float  # A
    pflanz_factor: float  # X1 for A, j and s0
    pflanz_peak_time: float  # s, on the scenario's clock
    area_exponent: float  # j
    initial_area_fraction: float  # s0
    output_step: float  # s
    rows: tuple[OpeningRow, ...]
    spread: dict[str, dict[str, float]]
    absent: tuple[tuple[str, str], ...]

    @property
    def samples_in_fill(self) -> int:
        """Output samples with t_d < t ≤ t_d + t_f."""
        return int(math.floor(self.fill_time / self.output_step + 1e-9))

    def fraction(self, row: OpeningRow) -> float:
        """(t − t_d)/t_f of a row's opening load: where in the filling (> 1: after it)."""
        return (row.t - self.deploy_time) / self.fill_time

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["samples_in_fill"] = self.samples_in_fill
        return d


OPENING_SPREAD = ("tension", "t", "factor", "factor_difference")


def opening(scenario, results: Mapping[str, BackendResult]) -> Opening | None:
    """The opening section's records; None without an [inflation] table."""
    if scenario.inflation is None:
        return None
    from ..events import opening_factors, opening_window
    from ..physics.deployment import prepare

    start, p = prepare(scenario)
    common = opening_factors(0.0, scenario, start, p)  # the conditions, not a load
    rows = []
    for name, res in results.items():
        if not res.ok or "opening_load" not in res.trajectory.events:
            continue
        tr = res.trajectory
        ev = tr.events["opening_load"]
        peak = tr.events["peak_tension"]
        rows.append(
            OpeningRow(
                backend=name,
                tension=float(ev["tension"]),
                t=float(ev["t"]),
                factor=float(ev["factor"]),
                pflanz_factor=float(ev["pflanz_factor"]),
                factor_difference=float(ev["factor_difference"]),
                pflanz_peak_time=float(ev["pflanz_peak_time"]),
                peak_tension=float(peak["tension"]),
                t_peak_tension=float(peak["t"]),
                peak_note=_peak_note(tr, scenario),
                located=_located(tr, ev["t"]),
            )
        )
    has = lambda tr: "opening_load" in tr.events  # noqa: E731
    return Opening(
        deploy_time=float(start.time),
        fill_time=float(common["fill_time"]),
        window=float(opening_window(p)),
        dynamic_pressure=float(common["dynamic_pressure"]),
        drag_area=float(parachute_drag_area(p)),
        ballistic_parameter=float(common["ballistic_parameter"]),
        pflanz_factor=float(common["pflanz_factor"]),
        pflanz_peak_time=float(common["pflanz_peak_time"]),
        area_exponent=float(scenario.inflation.area_exponent),
        initial_area_fraction=float(scenario.inflation.initial_area_fraction),
        output_step=float(scenario.simulation.output_step),
        rows=tuple(rows),
        spread=spread(rows, OPENING_SPREAD),
        absent=tuple(_absent(results, has, _no_opening_load)),
    )


# ----------------------------------------------------------------------------- riser
@dataclass(frozen=True)
class RiserRow:
    """One backend's snatch and opening loads (N, s), its longest riser (m, s) and its
    slack spells (the ``riser_switches`` it recorded; None when it records none)."""

    backend: str
    snatch_load: float | None
    t_snatch_load: float | None
    opening_load: float | None
    t_opening_load: float | None
    longest: float
    t_longest: float
    slack_spells: int | None
    first_slack: float | None
    peak_note: str


@dataclass(frozen=True)
class Riser:
    """The elastic riser section: the riser's law and its undamped snatch without loads (the
    analytic case of docs/model.md §10.2, for scale), and one row per backend."""

    length: float  # l_c, m
    stiffness: float  # k, N/m
    damping: float  # c, N s/m
    stretch_speed: float  # Δv, m/s
    reduced_mass: float  # μ = mp·mb/(mp + mb), kg
    window: float  # s after t_d: the opening window
    deploy_time: float
    output_step: float
    rows: tuple[RiserRow, ...]
    spread: dict[str, dict[str, float]]
    absent: tuple[tuple[str, str], ...]

    @property
    def mode(self) -> AxialMode:
        """The riser's axial mode (:class:`crosscheck.physics.riser.AxialMode`)."""
        return AxialMode(self.stiffness, self.damping, self.reduced_mass, self.stretch_speed)

    @property
    def omega(self) -> float:
        """ω = √(k/μ), rad/s."""
        return self.mode.omega

    @property
    def half_period(self) -> float:
        """π/ω, s: how long the undamped snatch without loads pulls."""
        return self.mode.half_period

    @property
    def damping_ratio(self) -> float:
        """ζ = c / (2√(kμ))."""
        return self.mode.damping_ratio

    @property
    def analytic_snatch(self) -> float:
        """Δv·√(kμ), N: the undamped snatch's peak without aerodynamic loads."""
        return self.mode.snatch_peak

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.update(
            omega=self.omega,
            half_period=self.half_period,
            damping_ratio=self.damping_ratio,
            analytic_snatch=self.analytic_snatch,
        )
        return d


RISER_SPREAD = ("snatch_load", "t_snatch_load", "opening_load", "t_opening_load", "longest")


def riser(scenario, results: Mapping[str, BackendResult]) -> Riser | None:
    """The elastic riser section's records; None for a rigid riser."""
    if not scenario.riser.elastic:
        return None
    from ..events import opening_window
    from ..physics.deployment import prepare

    _, p = prepare(scenario)
    rows = []
    for name, res in results.items():
        if not res.ok or "riser_length" not in res.trajectory.data:
            continue
        tr = res.trajectory
        d = tr.data["riser_length"].to_numpy(float)
        if not np.isfinite(d).any():
            continue
        events = tr.events
        i = int(np.nanargmax(d))
        switches = events.get("riser_switches")
        slack = [s["t"] for s in switches or () if s["state"] == "slack"]
        load = {e: events.get(e) for e in LOAD_EVENTS}
        rows.append(
            RiserRow(
                backend=name,
                snatch_load=load["snatch_load"]["tension"] if load["snatch_load"] else None,
                t_snatch_load=load["snatch_load"]["t"] if load["snatch_load"] else None,
                opening_load=load["opening_load"]["tension"] if load["opening_load"] else None,
                t_opening_load=load["opening_load"]["t"] if load["opening_load"] else None,
                longest=float(d[i]),
                t_longest=float(tr.data["t"].iloc[i]),
                slack_spells=None if switches is None else len(slack),
                first_slack=slack[0] if slack else None,
                peak_note=_peak_note(tr, scenario) if "peak_tension" in events else "",
            )
        )
    has = lambda tr: "riser_length" in tr.data  # noqa: E731
    return Riser(
        length=float(p[P.LC]),
        stiffness=float(p[P.RISER_K]),
        damping=float(p[P.RISER_C]),
        stretch_speed=float(p[P.STRETCH_SPEED]),
        reduced_mass=float(reduced_mass(p)),
        window=float(opening_window(p)),
        deploy_time=float(p[P.DEPLOY_TIME]),
        output_step=float(scenario.simulation.output_step),
        rows=tuple(rows),
        spread=spread(rows, RISER_SPREAD),
        absent=tuple(_absent(results, has)),
    )


# ----------------------------------------------------------------------------- wind
@dataclass(frozen=True)
class WindRow:
    """One backend's stop point (m, s), its drift since deployment (m) and the largest
    canopy angle of attack relative to the air (deg; None without attitude)."""

    backend: str
    x_stop: float
    t_stop: float
    drift: float  # x_b at the stop − x_b at deployment
    alpha_p_max_deg: float | None
    z_stop: float | None = None  # a spatial run's cross-range stop point, m
    cross_drift: float | None = None  # z_b at the stop − z_b at deployment (spatial), m


@dataclass(frozen=True)
class Wind:
    """The wind section: the profile and gust of the scenario, the altitudes the descent
    crossed, one row per backend, and the still-air counterpart of the reference (None, with
    ``still_air_error``, where the scenario does not allow it)."""

    profile: str  # in words, with its parameters
    gust: dict[str, float] | None  # start, end (s), amplitude_x, amplitude_y (m/s)
    gust_crossed: bool  # the gust falls inside some backend's descent
    altitude_range: tuple[float, float]  # of P's CM over the descents, m
    t_range: tuple[float, float]  # deployment to the last stop, s
    rows: tuple[WindRow, ...]
    spread: dict[str, dict[str, float]]
    absent: tuple[tuple[str, str], ...]
    still_air_backend: str
    still_air: WindRow | None = None
    still_air_deployment: tuple[float, float] | None = None  # (x_b, y_b) at t_d, m
    wind_deployment: tuple[float, float] | None = None
    still_air_error: str | None = None
    max_wind: float = math.nan  # largest |w| at P's CM over the descents, m/s

    @property
    def landing_shift(self) -> float | None:
        """x_b at the stop with the wind − without it (the still-air backend), m."""
        if self.still_air is None:
            return None
        row = next((r for r in self.rows if r.backend == self.still_air_backend), None)
        return None if row is None else row.x_stop - self.still_air.x_stop

    @property
    def cross_shift(self) -> float | None:
        """z_b at the stop with the wind − without it, m: a spatial run's cross-range drift
        (None for a planar one)."""
        if self.still_air is None or self.still_air.z_stop is None:
            return None
        row = next((r for r in self.rows if r.backend == self.still_air_backend), None)
        return None if row is None or row.z_stop is None else row.z_stop - self.still_air.z_stop

    @property
    def drift_shift(self) -> float | None:
        """The drift since deployment with the wind − without it, m."""
        if self.still_air is None:
            return None
        row = next((r for r in self.rows if r.backend == self.still_air_backend), None)
        return None if row is None else row.drift - self.still_air.drift

    @property
    def descent_times(self) -> tuple[float, float] | None:
        """How long the still-air backend's descent lasts with the wind and without it, s."""
        row = next((r for r in self.rows if r.backend == self.still_air_backend), None)
        if self.still_air is None or row is None:
            return None
        return row.t_stop - self.t_range[0], self.still_air.t_stop - self.t_range[0]

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.update(
            landing_shift=self.landing_shift,
            drift_shift=self.drift_shift,
            **({"cross_shift": self.cross_shift} if self.cross_shift is not None else {}),
            descent_times=self.descent_times,
        )
        return d


WIND_SPREAD = ("x_stop", "drift", "alpha_p_max_deg")


def profile_text(wind) -> str:
    """The scenario's wind profile in words, with its values and units."""
    if wind.profile == "constant":
        return f"constant, w_x = {wind.speed:g} m/s at every altitude"
    if wind.profile == "power":
        return (
            f"power law, w_x = {wind.speed:g} m/s · (max(y, 1 m) / {wind.reference_altitude:g} m)"
            f"^{wind.exponent:g}"
        )
    pairs = ", ".join(
        f"{a:g} m: {s:g} m/s" for a, s in zip(wind.altitudes, wind.speeds, strict=True)
    )
    return f"table, linear between ({pairs}), constant beyond its ends"


def _wind_row(name: str, tr) -> WindRow:
    ev = tr.events
    alpha = tr.data["alpha_p"].to_numpy(float) if "alpha_p" in tr.data else np.array([np.nan])
    return WindRow(
        backend=name,
        x_stop=float(ev["stop"]["x_b"]),
        t_stop=float(ev["stop"]["t"]),
        drift=float(ev["stop"]["x_b"] - ev["deployment"]["x_b"]),
        alpha_p_max_deg=float(np.degrees(np.nanmax(np.abs(alpha))))
        if np.isfinite(alpha).any()
        else None,
        z_stop=float(ev["stop"]["z_b"]) if "z_b" in ev["stop"] else None,
        cross_drift=float(ev["stop"]["z_b"] - ev["deployment"]["z_b"])
        if "z_b" in ev["stop"] and "z_b" in ev["deployment"]
        else None,
    )


def wind(scenario, results: Mapping[str, BackendResult], reference: str) -> Wind | None:
    """The wind section's records; None without a [wind] table."""
    if scenario.wind is None:
        return None
    ok = {n: r.trajectory for n, r in results.items() if r.ok}
    rows = [_wind_row(n, tr) for n, tr in ok.items()]
    ys = [tr.data["y_p"].to_numpy(float) for tr in ok.values()]
    ys = np.concatenate(ys) if ys else np.array([np.nan])
    ys = ys[np.isfinite(ys)]
    t0 = min((float(tr.t[0]) for tr in ok.values()), default=math.nan)
    t1 = max((float(tr.t[-1]) for tr in ok.values()), default=math.nan)
    gust = None
    crossed = False
    g = scenario.wind.gust
    if g is not None:
        gust = {
            "start": g.start_time,
            "end": g.start_time + g.duration,
            "amplitude_x": g.amplitude_x or 0.0,
            "amplitude_y": g.amplitude_y or 0.0,
        }
        crossed = bool(ok) and g.start_time < t1 and g.start_time + g.duration > t0
    speeds = [
        np.hypot(tr.data["wind_x"].to_numpy(float), tr.data["wind_y"].to_numpy(float))
        for tr in ok.values()
        if "wind_x" in tr.data and "wind_y" in tr.data
    ]
    max_wind = float(np.nanmax(np.concatenate(speeds))) if speeds else math.nan
    ref = results.get(reference)
    still, still_dep, wind_dep, error = None, None, None, None
    if ref is None or not ref.ok:
        error = f"the reference backend {reference} did not run"
    elif ref.still_air is not None:
        still = _wind_row(reference, ref.still_air)
        dep = ref.still_air.events["deployment"]
        still_dep = (float(dep["x_b"]), float(dep["y_b"]))
        dep = ref.trajectory.events["deployment"]
        wind_dep = (float(dep["x_b"]), float(dep["y_b"]))
    else:
        error = ref.still_air_error or "the still-air run was not made"
    return Wind(
        profile=profile_text(scenario.wind),
        gust=gust,
        gust_crossed=crossed,
        altitude_range=(float(ys.min()), float(ys.max())) if ys.size else (math.nan, math.nan),
        t_range=(t0, t1),
        rows=tuple(rows),
        spread=spread(rows, WIND_SPREAD),
        absent=tuple(_absent(results, lambda tr: True)),
        still_air_backend=reference,
        still_air=still,
        still_air_deployment=still_dep,
        wind_deployment=wind_dep,
        still_air_error=error,
        max_wind=max_wind,
    )


# ----------------------------------------------------------------------------- all three
@dataclass(frozen=True)
class Sections:
    """The §10 sections of one report; each None when the scenario lacks its table."""

    opening: Opening | None
    riser: Riser | None
    wind: Wind | None

    def any(self) -> bool:
        return any(s is not None for s in (self.opening, self.riser, self.wind))

    def as_dict(self) -> dict[str, Any]:
        return {
            "opening": None if self.opening is None else self.opening.as_dict(),
            "riser": None if self.riser is None else self.riser.as_dict(),
            "wind": None if self.wind is None else self.wind.as_dict(),
        }


def sections(scenario, results: Mapping[str, BackendResult], reference: str) -> Sections:
    """The opening, riser and wind sections of a report (see the module docstring)."""
    return Sections(
        opening(scenario, results), riser(scenario, results), wind(scenario, results, reference)
    )
