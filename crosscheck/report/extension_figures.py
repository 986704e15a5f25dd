"""The figures of the report's docs/model.md §10 sections: the opening, the riser, the wind.

Drawn with the :class:`~.figures.Plotter` of the other figures (the same colour and line
style per backend, embedded the same way).  The opening lasts milliseconds, so the zooms on
it have the time since deployment τ = t − t_d in ms on their x axis (the title gives t_d);
the other panels keep the scenario's clock.  The curves are the output samples, marked as
dots where they are sparse; the load events are each backend's own records, which it locates
on its fine series of the opening window where it gives one.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..physics import params as P
from .figures import (
    CROSSING_RING_MAX,
    CROSSING_RING_MIN,
    CROSSING_RING_STEP,
    DPI,
    LABELS,
    TIME,
    WIDTH,
    Plotter,
    _autoscale_y,
    _has,
    _values,
)
from .sections import Opening, Riser, Wind

MS = 1e3  # s -> ms
FILL_ZOOM = (-0.15, 1.6)  # the fill-time zoom spans these multiples of t_f
EVENT_MARKER = {"opening_load": "*", "snatch_load": "^"}
PROFILE_POINTS = 300
TAU = r"time after deployment $\tau = t - t_d$ (ms)"


def _mosaic(layout, height: float) -> tuple[Figure, dict]:
    fig = Figure(figsize=(WIDTH, height), dpi=DPI, layout="constrained")
    axes = fig.subplot_mosaic(layout)
    for ax in axes.values():
        ax.grid(True, alpha=0.35)
    return fig, axes


def _lines(
    pl: Plotter,
    ax,
    channel: str,
    t0: float | None = None,
    offset: float = 0.0,
    scale: float = 1.0,
) -> list[str]:
    """(``channel`` − ``offset``) × ``scale`` of every backend against t, or against τ (ms)
    from ``t0`` with the samples marked as dots; returns the backends that lack it."""
    missing = []
    for name, tr in pl.ok.items():
        if not _has(tr.data, channel):
            missing.append(name)
            continue
        t = tr.data["t"].to_numpy(float)
        x = t if t0 is None else (t - t0) * MS
        dots = {} if t0 is None else {"marker": "o", "markersize": 4}
        style = pl._style(name) if t0 is None else pl._style(name, linewidth=1.2)
        ax.plot(x, (_values(tr.data, channel) - offset) * scale, label=name, **dots, **style)
    return missing


def _zoomed(pl: Plotter, ax, channel: str, t0: float, lo: float, hi: float, **kw) -> list[str]:
    """:func:`_lines` against τ (ms), shown from τ = ``lo`` to ``hi`` (s)."""
    missing = _lines(pl, ax, channel, t0, **kw)
    ax.set_xlim(lo * MS, hi * MS)
    _autoscale_y(ax, lo * MS, hi * MS)
    return missing


def _events(pl: Plotter, ax, event: str, t0: float, label: str) -> None:
    """Each backend's ``event`` (t, tension) as a hollow marker of its colour and of its own
    size, so that coinciding events stay visible as nested outlines (as the Fig. 4 rings);
    one legend entry, in black."""
    shown = 0
    for name, tr in pl.ok.items():
        ev = tr.events.get(event)
        if not ev:
            continue
        ax.plot(
            [(ev["t"] - t0) * MS],
            [ev["tension"]],
            marker=EVENT_MARKER[event],
            markersize=max(CROSSING_RING_MIN, CROSSING_RING_MAX - CROSSING_RING_STEP * shown),
            markerfacecolor="none",
            markeredgewidth=1.6,
            color=pl.styles[name]["color"],
            linestyle="none",
            zorder=20 + shown,
            label="_" + label,
        )
        shown += 1
    if shown:
        ax.plot(
            [],
            [],
            marker=EVENT_MARKER[event],
            markersize=10,
            markerfacecolor="none",
            color="black",
            linestyle="none",
            label=label,
        )


def _include(ax, values) -> None:
    """Widen the y range so that ``values`` show (the events may lie between samples)."""
    lo, hi = ax.get_ylim()
    values = [v for v in values if np.isfinite(v)]
    if values:
        top, bottom = max(hi, max(values)), min(lo, min(values))
        pad = 0.06 * (top - bottom)
        ax.set_ylim(bottom - (pad if bottom < lo else 0.0), top + (pad if top > hi else 0.0))


# ----------------------------------------------------------------------------- opening
def opening(pl: Plotter, sec: Opening) -> None:
    """The tension over the filling and over the opening window, with the opening loads,
    the end of the filling and Pflanz's closed-form opening of the same ballistic parameter."""
    from ..physics.opening import force_ratio

    fig, axes = _mosaic([["fill", "window"]], 5.6)
    td, tf = sec.deploy_time, sec.fill_time
    x = np.linspace(0.0, 1.0, 400)
    pflanz = (
        sec.dynamic_pressure
        * sec.drag_area
        * force_ratio(x, sec.ballistic_parameter, sec.area_exponent, sec.initial_area_fraction)
    )
    spans = {
        "fill": (FILL_ZOOM[0] * tf, FILL_ZOOM[1] * tf),
        "window": (-0.05 * sec.window, sec.window),
    }
    missing = []
    for key, ax in axes.items():
        lo, hi = spans[key]
        ax.axvspan(0.0, tf * MS, color="0.9", label=r"filling, $t_d$ … $t_d + t_f$")
        ax.axvline(
            tf * MS, color="0.25", linestyle=":", linewidth=1.2, label=r"end of filling $t_d + t_f$"
        )
        missing += _zoomed(pl, ax, "tension", td, lo, hi)
        ax.plot(
            x * tf * MS,
            pflanz,
            color="black",
            linestyle="--",
            linewidth=1.3,
            label="Pflanz's closed form, same ballistic parameter",
        )
        _events(pl, ax, "opening_load", td, "opening load (each backend's event)")
        ax.plot(
            [(sec.pflanz_peak_time - td) * MS],
            [sec.pflanz_factor * sec.dynamic_pressure * sec.drag_area],
            marker="X",
            markersize=10,
            color="black",
            linestyle="none",
            zorder=21,
            label="Pflanz's peak",
        )
        in_view = [r.tension for r in sec.rows if lo <= r.t - td <= hi]
        _include(ax, [*in_view, float(pflanz.max()), 0.0])
        ax.set_xlabel(TAU)
        ax.set_ylabel(LABELS["tension"])
    axes["fill"].set_title(f"the filling: $t_f$ = {tf * MS:.3g} ms after $t_d$ = {td:g} s")
    axes["window"].set_title(f"the opening window: {sec.window * MS:.3g} ms after $t_d$")
    pl._save(
        fig,
        "opening_tension",
        "Riser tension during the opening",
        pl._caption(_opening_caption(sec), missing),
        "opening",
    )


def _opening_caption(sec: Opening) -> str:
    from ..backends.base import RESOLVED_SAMPLES

    step = sec.output_step
    inside = sec.samples_in_fill
    text = (
        f"Left: the filling; right: the opening window that the backends resolve finely. "
        f"The lines join each backend's rows, marked as dots: one every {step * MS:g} ms "
        f"({1 / step:g} Hz), and over the opening window, where the backend's table is "
        f"resolved (its JSON's output.grid), {RESOLVED_SAMPLES} rows per fill time and per "
        "half-period of the riser's axial mode, with a row at each event (the table's event "
        "column): those lines resolve the filling and hold the loads. A backend on the uniform "
        f"grid has {inside} sample{'' if inside == 1 else 's'} inside the "
        f"{sec.fill_time * MS:.3g} ms filling: its line does not resolve it and shows no "
        "load between the dots. The hollow stars are each backend's opening load as it located it, "
        "one size per backend, nested so that coinciding ones stay visible "
        "(on its fine series of the opening window, or on the samples: the table says which); "
        "the dashed black curve is Pflanz's point-mass opening, in closed form, with the same "
        "ballistic parameter (no apparent mass, gravity or projectile drag), over the "
        "filling only; its peak is the black cross."
    )
    late = [r.backend for r in sec.rows if sec.fraction(r) > FILL_ZOOM[1]]
    if late:
        text += (
            f" The opening load of {', '.join(late)} comes after the filling, outside the "
            "left panel."
        )
    return text


# ----------------------------------------------------------------------------- riser
def riser(pl: Plotter, sec: Riser) -> None:
    """The riser's stretch over the descent and the opening window, and the tension during
    the snatch and the opening, with the load events and the slack spells."""
    fig, axes = _mosaic([["length", "length_zoom"], ["tension", "tension"]], 9.0)
    td, lc = sec.deploy_time, sec.length
    lo, hi = -0.05 * sec.window, sec.window
    stretch = {"offset": lc, "scale": MS}  # d − l_c in mm
    missing = _lines(pl, axes["length"], "riser_length", **stretch)
    axes["length"].set_xlabel(TIME)
    axes["length"].set_title(r"riser stretch $d - l_c$, whole descent")
    _zoomed(pl, axes["length_zoom"], "riser_length", td, lo, hi, **stretch)
    axes["length_zoom"].set_xlabel(TAU)
    axes["length_zoom"].set_title(
        f"the opening window: {sec.window * MS:.3g} ms after $t_d$ = {td:g} s"
    )
    for key in ("length", "length_zoom"):
        axes[key].axhline(0.0, color="0.3", linewidth=0.9, linestyle=":")
        axes[key].set_ylabel(f"riser stretch $d - l_c$ (mm), $l_c$ = {lc:g} m")
    ax = axes["tension"]
    missing += _zoomed(pl, ax, "tension", td, lo, hi)
    _events(pl, ax, "snatch_load", td, "snatch load (each backend's event)")
    _events(pl, ax, "opening_load", td, "opening load (each backend's event)")
    _include(ax, [v for r in sec.rows for v in (r.snatch_load, r.opening_load) if v is not None])
    slack = False
    for name, tr in pl.ok.items():
        for s in tr.events.get("riser_switches") or ():
            if lo <= s["t"] - td <= hi:
                ax.axvline(
                    (s["t"] - td) * MS,
                    color=pl.styles[name]["color"],
                    linewidth=0.8,
                    linestyle=(0, (2, 2)) if s["state"] == "slack" else (0, (6, 2)),
                    label="_switch",
                )
                slack = True
    ax.set_xlabel(TAU)
    ax.set_ylabel(LABELS["tension"])
    ax.set_title("riser tension during the snatch and the opening")
    from ..backends.base import RESOLVED_SAMPLES

    text = (
        f"Top: the riser's stretch d − l_c (from the riser_length column) over the whole "
        f"descent and over the opening window; bottom: the tension over the opening window. "
        f"The lines join each backend's rows, marked as dots: one every "
        f"{sec.output_step * MS:g} ms, and, where the backend's table is resolved (its JSON's "
        f"output.grid), {RESOLVED_SAMPLES} rows per half-period π/ω = "
        f"{sec.half_period * MS:.3g} ms over the opening window, with a row at each event "
        "(the snatch, the longest riser, the opening peak): those lines resolve the snatch; "
        f"a backend on the uniform grid's {sec.output_step * MS:g} ms samples do not. "
        "The hollow triangles (snatch loads) and stars (opening loads) are each "
        "backend's events, located on its fine series of the opening window where it gives one, "
        "one size per backend, nested so that coinciding events stay visible."
    )
    if slack:
        text += " Thin vertical lines: the riser going slack (short dashes) or taut (long dashes)."
    pl._save(
        fig, "riser", "The elastic riser: stretch and tension", pl._caption(text, missing), "riser"
    )


# ----------------------------------------------------------------------------- wind
def wind(pl: Plotter, sec: Wind, scenario, still_air=None) -> None:
    """The wind profile the descent crossed, the gust, and the drift with and without wind."""
    _wind_profile(pl, sec, scenario)
    _drift(pl, sec, still_air)


def _steady_profile(scenario, altitudes: np.ndarray) -> np.ndarray:
    """w_x(y) of the scenario's profile alone (its gust switched off), m/s."""
    from ..physics.wind import wind as wind_at

    p = P.pack(scenario).copy()
    p[P.GUST] = 0.0
    return np.array([wind_at(float(y), 0.0, p)[0] for y in altitudes])


def _gust_span(ax, sec: Wind, first: bool) -> None:
    if sec.gust is not None and sec.gust_crossed:
        ax.axvspan(
            sec.gust["start"],
            sec.gust["end"],
            color="#fde2b8",
            label="gust" if first else "_gust",
            zorder=0,
        )


def _wind_profile(pl: Plotter, sec: Wind, scenario) -> None:
    fig, axes = _mosaic([["profile", "wx"], ["profile", "wy"], ["profile", "alpha"]], 9.0)
    top = max(sec.altitude_range[1], 1.0) * 1.05
    ys = np.linspace(0.0, top, PROFILE_POINTS)
    ax = axes["profile"]
    spatial = scenario.simulation.spatial  # the wind blows toward h(direction_deg)
    ax.plot(
        _steady_profile(scenario, ys),
        ys,
        color="0.55",
        linewidth=3.0,
        label=r"the profile $|w|(y)$" if spatial else r"the profile $w_x(y)$",
    )
    ax.axhspan(*sec.altitude_range, color="0.93", zorder=0, label="altitudes the descent crossed")
    if spatial:  # the horizontal speed |(w_x, w_z)| each backend met
        missing = []
        for name, tr in pl.ok.items():
            if not all(_has(tr.data, c) for c in ("wind_x", "wind_z")):
                missing.append(name)
                continue
            speed = np.hypot(tr["wind_x"], tr["wind_z"])
            ax.plot(speed, tr["y_p"], label=name, **pl._style(name))
        ax.set_xlabel(r"horizontal wind speed $|(w_x, w_z)|$ (m/s)")
    else:
        missing = pl._plot(ax, "y_p", x="wind_x")
        ax.set_xlabel(r"horizontal wind $w_x$ (m/s)")
    ax.set_ylabel(r"altitude $y$ (m)")
    ax.set_title(r"the profile, and the wind at P's CM against $y_p$")
    t0, t1 = sec.t_range
    for i, (key, channel, label) in enumerate(
        (
            ("wx", "wind_x", r"$w_x$ at P's CM (m/s)"),
            ("wy", "wind_z", r"$w_z$ at P's CM (m/s)")
            if spatial
            else ("wy", "wind_y", r"$w_y$ at P's CM (m/s)"),
            ("alpha", "alpha_p", r"$\alpha_p$, air-relative (deg)"),
        )
    ):
        a = axes[key]
        _gust_span(a, sec, i == 0)
        missing += pl._plot(a, channel)
        a.set_xlim(t0, t1)
        a.set_ylabel(label, fontsize=9)
    axes["wx"].set_title("the wind at P's CM and the canopy's angle of attack")
    axes["alpha"].set_xlabel(TIME)
    axes["wx"].sharex(axes["alpha"])
    axes["wy"].sharex(axes["alpha"])
    text = (
        f"Left: the scenario's profile ({sec.profile}), grey, from the ground to above the "
        "deployment, and the wind each backend met at P's CM (the wind_x column against y_p, "
        "gust included) over the altitudes its descent crossed. Right: the wind at P's CM "
        "against time and the canopy's angle of attack relative to the air."
    )
    if spatial:
        text = text.replace(
            "(the wind_x column against y_p,",
            f"(its horizontal speed |(wind_x, wind_z)| against y_p, blowing toward "
            f"h({scenario.wind.direction_deg or 0.0:g}°),",
        )
    if sec.gust is not None:
        g = sec.gust
        text += (
            f" The gust (shaded) blows from t = {g['start']:g} s to {g['end']:g} s with "
            f"amplitudes ({g['amplitude_x']:g}, {g['amplitude_y']:g}) m/s"
        )
        text += (
            "."
            if sec.gust_crossed
            else f", after the runs stop (t ≤ {t1:.4g} s): this descent does not meet it."
        )
    pl._save(
        fig, "wind_profile", "The wind the descent crossed", pl._caption(text, missing), "wind"
    )


def _drift(pl: Plotter, sec: Wind, still_air) -> None:
    spatial = pl.scenario is not None and pl.scenario.simulation.spatial
    rows = [["x", "drift"], ["z", "zdrift"]] if spatial else [["x", "drift"]]
    fig, axes = _mosaic(rows, 5.2 * len(rows))
    missing = pl._plot(axes["x"], "x_b")
    if spatial:  # the crosswind drifts it across the plane of fire
        pl._plot(axes["z"], "z_b")
    label = f"{sec.still_air_backend} without wind"
    style = {"color": "black", "linestyle": (0, (4, 2)), "linewidth": 1.6}
    for c, key, dkey in (("x_b", "x", "drift"), ("z_b", "z", "zdrift"))[: len(rows)]:
        for name, tr in pl.ok.items():
            dep = tr.events["deployment"][c]
            axes[dkey].plot(tr.t, tr[c] - dep, label=name, **pl._style(name))
        if still_air is not None:
            dep = still_air.events["deployment"][c]
            axes[key].plot(still_air.t, still_air[c], label=label, **style)
            axes[dkey].plot(still_air.t, still_air[c] - dep, label=label, **style)
    axes["x"].set_ylabel(LABELS["x_b"])
    axes["x"].set_title("range of B's CM")
    axes["drift"].set_ylabel(r"travel since deployment $x_b - x_b(t_d)$ (m)")
    axes["drift"].set_title("horizontal travel since deployment")
    if spatial:
        axes["x"].set_title("downrange x_b of B's CM")
        axes["drift"].set_title("downrange travel since deployment")
        axes["z"].set_ylabel(r"cross-range $z_b$ (m)")
        axes["z"].set_title("cross-range z_b of B's CM")
        axes["zdrift"].set_ylabel(r"travel since deployment $z_b - z_b(t_d)$ (m)")
        axes["zdrift"].set_title("cross-range travel since deployment")
    for ax in axes.values():
        ax.set_xlabel(TIME)
    if still_air is not None:
        text = (
            f"The black dashed line is {sec.still_air_backend} on the same scenario without "
            "its [wind] table, ballistic phase included: it deploys elsewhere, so the right "
            "panel measures each run from its own deployment point."
        )
        if spatial:
            text = text.replace("the right panel measures", "the right-hand panels measure")
            text += " Below: across the plane of fire, which only the crosswind leaves."
    else:
        text = f"No run without wind: {sec.still_air_error}."
    pl._save(fig, "wind_drift", "Drift with and without wind", pl._caption(text, missing), "wind")
