"""The figures of a spatial scenario (MODEL.md §11), drawn with the report's
:class:`~.figures.Plotter` (one colour and line style per backend, as in every figure):

- :func:`ground_track`: x_b against z_b from above, with the line of fire and the wind's
  direction, the whole flight and the descent;
- :func:`altitude`: the altitude against the downrange and against the cross-range;
- :func:`view3d`: the descent in three dimensions (mplot3d) with the wind's direction;
- :func:`coning`: the total angles of attack α_t of both bodies, and the horizontal path of
  the canopy axis's tip (e_p from above) during the first seconds after deployment;
- :func:`riser_and_spin`: the tension, the riser length and the projectile's spin ω_b·e_b;
- :func:`differences`: |Δz_b|, |Δα_t| and |Δ(ω_b·e_b)| against the reference.

Each figure but the 3-D view carries a small table of the numbers it shows, from the runs'
own columns (:mod:`crosscheck.spatial_metrics`, :mod:`.spatial_series`).  Nothing here
branches on a backend's name: a backend without a quantity (a point mass has no attitude) is
named in the caption.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..physics import params as P
from ..spatial_metrics import cross_range, line_of_fire
from .figures import (
    DPI,
    TIME,
    WIDTH,
    FigureInfo,
    Plotter,
    _has,
    _legend_and_png,
    _new,
)
from .metrics import with_spins
from .spatial_series import axis_spin, max_alpha

SECTION = "spatial"
#: a map seen from above in the world frame (x, z horizontal, y up, right-handed): with x to
#: the right and y toward the reader, z = x × y points down the page
FROM_ABOVE = "downrange x to the right, cross-range z down the page (y, up, toward the reader)"
CONING_WINDOW_S = 3.0  # s after deployment shown in the canopy axis's path from above
ARROW = dict(arrowstyle="-|>", color="#4a7a9c", linewidth=2.2, mutation_scale=18)


def _wind_direction(scenario) -> tuple[np.ndarray, str] | None:
    """(h(direction), its label) of the scenario's wind, or None without a wind."""
    w = scenario.wind
    if w is None:
        return None
    a = math.radians(w.direction_deg or 0.0)
    speed = f", {w.speed:g} m/s at {w.reference_altitude:g} m" if w.speed else ""
    label = f"wind toward h({math.degrees(a):g}°){speed}"
    return np.array([math.cos(a), 0.0, math.sin(a)]), label


def _wind_arrow(ax, scenario, where=(0.86, 0.5)) -> None:
    """An arrow of the wind's direction in the axes' corner, on a map seen from above (x
    to the right, z down: :data:`FROM_ABOVE`)."""
    wind = _wind_direction(scenario)
    if wind is None:
        return
    h, label = wind
    x0, y0 = where
    length = 0.11
    ax.annotate(
        "",
        xy=(x0 + length * h[0], y0 - length * h[2]),
        xytext=(x0, y0),
        xycoords="axes fraction",
        arrowprops=ARROW,
    )
    ax.plot([], [], color=ARROW["color"], linewidth=2.2, label=label)


def _line(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(origin, d̂) of the line of fire (:func:`crosscheck.spatial_metrics.line_of_fire`)."""
    x0, z0, psi = line_of_fire(scenario)
    return np.array([x0, 0.0, z0]), np.array([math.cos(psi), 0.0, math.sin(psi)])


def _line_of_fire(ax, scenario, xs: np.ndarray) -> None:
    """The line of fire across the x range ``xs`` (its z at each x; a line along z for an
    azimuth of ±90°)."""
    origin, d = _line(scenario)
    lo, hi = float(np.min(xs)), float(np.max(xs))
    psi = math.degrees(math.atan2(d[2], d[0]))
    label = f"line of fire, d̂ = h({psi:g}°)"
    if abs(d[0]) < 1e-9:
        ax.axvline(origin[0], color="black", linestyle="--", linewidth=1.0, label=label)
        return
    s = np.array([lo - origin[0], hi - origin[0]]) / d[0]
    ax.plot(
        origin[0] + s * d[0],
        origin[2] + s * d[2],
        color="black",
        linestyle="--",
        linewidth=1.0,
        label=label,
    )


def _landing_rows(pl: Plotter) -> list[dict]:
    rows = []
    for name, tr in pl.ok.items():
        x, z = float(tr.data["x_b"].iloc[-1]), float(tr.data["z_b"].iloc[-1])
        rows.append(
            {
                "backend": name,
                "t": float(tr.data["t"].iloc[-1]),
                "x_b": x,
                "z_b": z,
                "cross_range": float(cross_range(x, z, pl.scenario)),
            }
        )
    return rows


LANDING_COLUMNS = (
    ("t", "t at the stop (s)", 8),
    ("x_b", "downrange x<sub>b</sub> (m)", 9),
    ("z_b", "cross-range z<sub>b</sub> (m)", 8),
    ("cross_range", "from the line of fire (m)", 8),
)


def ground_track(pl: Plotter) -> None:
    scenario = pl.scenario
    fig, (full, descent) = _new(1, 2, height=5.2)
    xs = [tr.data["x_b"].to_numpy(float) for tr in pl.ok.values()]
    if scenario.flight is not None:
        from ..physics.spatial_deployment import spatial_ballistic_path

        path = spatial_ballistic_path(scenario.flight, P.pack(scenario))
        full.plot(
            path.r[:, 0],
            path.r[:, 2],
            color="0.55",
            linewidth=2.0,
            label="ballistic phase (common to all)",
        )
        xs.append(path.r[:, 0])
    missing = pl._plot(full, "z_b", x="x_b")
    pl._plot(descent, "z_b", x="x_b")
    _line_of_fire(full, scenario, np.concatenate(xs))
    for ax in (full, descent):
        ax.set_xlabel("downrange $x_b$ (m)")
        ax.set_ylabel("cross-range $z_b$ (m)")
    rows = _landing_rows(pl)
    for row in rows:
        descent.plot(
            [row["x_b"]],
            [row["z_b"]],
            marker="x",
            markersize=9,
            linestyle="none",
            color=pl.styles[row["backend"]]["color"],
            label="_landing",
        )
    descent.set_aspect("equal", adjustable="datalim")
    for ax in (full, descent):
        ax.invert_yaxis()  # seen from above
    _wind_arrow(full, scenario)
    _wind_arrow(descent, scenario)
    full.set_title("ground track, whole flight (from above)")
    descent.set_title("descent after deployment (equal scales; × the stop)")
    if rows:
        row = next((r for r in rows if r["backend"] == pl.reference), rows[0])
        descent.text(
            0.02,
            0.02,
            f"{row['cross_range']:+.1f} m from the line of fire at the stop ({row['backend']})",
            transform=descent.transAxes,
            fontsize=9,
        )
    pl._save(
        fig,
        "ground_track",
        "Ground track",
        pl._caption(
            f"B's CM seen from above: {FROM_ABOVE}. The dashed line is the line of fire, the arrow "
            "the direction the wind blows toward. Left: the ballistic phase (a point mass, "
            "shared by every backend) and the descent; right: the descent alone, with each "
            "backend's stop (the line of fire is off this panel where the drift is large). "
            "The table gives the stop points and their signed distance from "
            "the line of fire (positive toward h(ψ + 90°)).",
            missing,
        ),
        SECTION,
        table=rows,
        columns=LANDING_COLUMNS,
    )


def altitude(pl: Plotter) -> None:
    fig, (down, cross) = _new(1, 2, height=4.8, sharey=True)
    missing = pl._plot(down, "y_b", x="x_b")
    pl._plot(cross, "y_b", x="z_b")
    down.set_xlabel("downrange $x_b$ (m)")
    cross.set_xlabel("cross-range $z_b$ (m)")
    down.set_ylabel("altitude $y_b$ (m)")
    down.set_title("altitude against downrange (the plane of fire's view)")
    cross.set_title("altitude against cross-range (seen along the line of fire)")
    pl._save(
        fig,
        "altitude_range",
        "Altitude against downrange and cross-range",
        pl._caption(
            "B's CM over the descent, projected on the vertical plane of fire (left) and on "
            "the vertical plane across it (right).",
            missing,
        ),
        SECTION,
    )


def view3d(pl: Plotter) -> None:
    fig = Figure(figsize=(WIDTH, 7.5), dpi=DPI, layout="constrained")
    ax = fig.add_subplot(projection="3d")
    missing = []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for name, tr in pl.ok.items():
        if not all(_has(tr.data, c) for c in ("x_b", "y_b", "z_b")):
            missing.append(name)
            continue
        x, y, z = (tr.data[c].to_numpy(float) for c in ("x_b", "y_b", "z_b"))
        ax.plot(x, z, y, label=name, **pl._style(name))
        pts = np.stack([x, z, y])
        lo, hi = np.minimum(lo, pts.min(axis=1)), np.maximum(hi, pts.max(axis=1))
    wind = _wind_direction(pl.scenario)
    if np.isfinite(lo).all():
        # the horizontal axes to one scale (at least a fifth of the larger one each), so
        # that the wind's direction is drawn true; the vertical compressed to the same size
        spans = np.maximum(hi - lo, 1e-9)
        s = float(max(spans[0], spans[1]))
        mid = 0.5 * (lo + hi)
        for i, setter in ((0, ax.set_xlim), (1, ax.set_ylim)):
            half = 0.5 * max(spans[i], 0.3 * s)
            # z reversed: (x, z, y) drawn as the axes (X, Y, Z) would be left-handed
            setter(*((mid[i] - half, mid[i] + half) if i == 0 else (mid[i] + half, mid[i] - half)))
        ax.set_box_aspect((max(spans[0], 0.3 * s), max(spans[1], 0.3 * s), s), zoom=0.85)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # few ticks: a short axis stays legible
            axis.set_major_locator(MaxNLocator(4 if axis is not ax.zaxis else 6))
        if wind is not None:
            h, label = wind
            length = 0.35 * s
            ax.quiver(
                mid[0] - 0.5 * length * h[0],
                mid[1] - 0.5 * length * h[2],
                hi[2],
                length * h[0],
                length * h[2],
                0.0,
                color=ARROW["color"],
                linewidth=2.5,
                arrow_length_ratio=0.25,
                label=label,
            )
    ax.set_xlabel("downrange $x_b$ (m)")
    ax.set_ylabel("cross-range $z_b$ (m)")
    ax.set_zlabel("altitude $y_b$ (m)")
    ax.yaxis.labelpad = 12
    ax.view_init(elev=22, azim=-60)
    ax.set_title("the descent in three dimensions (vertical: altitude y)")
    pl.figures.append(
        _info(
            "descent_3d",
            "The descent in three dimensions",
            pl._caption(
                "B's CM from deployment to the stop, the two horizontal axes to one scale "
                "(the vertical compressed); the arrow, drawn at the top of the descent, is "
                "the direction the wind blows toward (horizontal).",
                missing,
            ),
            _legend_and_png(fig),
        )
    )


def _info(file, title, caption, uri, table=(), columns=()):
    return FigureInfo(file, title, caption, SECTION, uri, tuple(table), tuple(columns))


ANGLE_DECADES = 4  # the α_t panels show four decades below the largest angle


def _log_angles(ax) -> None:
    """A logarithmic y axis over :data:`ANGLE_DECADES` below the largest value drawn (a zero
    angle at deployment is left out)."""
    ys = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    ys = np.concatenate(ys) if ys else np.array([])
    ys = ys[np.isfinite(ys) & (ys > 0)]
    if ys.size:
        ax.set_yscale("log", nonpositive="mask")
        top = float(ys.max())
        ax.set_ylim(top * 10.0**-ANGLE_DECADES, top * 2.0)


def tip_path(data, window: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(x, z) components of e_p − û_p in degrees over the first ``window`` s of ``data``, û_p
    the direction of v_p − w at P's CM (the table's wind columns; still air without them);
    None without the canopy's axis."""
    if not all(_has(data, c) for c in ("ex_p", "ez_p", "vx_p", "vy_p", "vz_p")):
        return None
    t = data["t"].to_numpy(float)
    m = t <= t[0] + window
    u = np.stack([data[f"v{a}_p"].to_numpy(float)[m] for a in "xyz"])
    for i, a in enumerate("xyz"):
        if _has(data, f"wind_{a}"):
            u[i] -= data[f"wind_{a}"].to_numpy(float)[m]
    u /= np.linalg.norm(u, axis=0)
    ex, ez = data["ex_p"].to_numpy(float)[m], data["ez_p"].to_numpy(float)[m]
    return np.degrees(ex - u[0]), np.degrees(ez - u[2])


CONING_COLUMNS = (
    ("alpha_p", "largest α<sub>t,p</sub> (deg)", 6),
    ("t_p", "at t (s)", 7),
    ("alpha_b", "largest α<sub>t,b</sub> (deg)", 6),
    ("t_b", "at t (s)", 7),
)


def coning(pl: Plotter) -> None:
    fig = Figure(figsize=(WIDTH, 7.4), dpi=DPI, layout="constrained")
    axes = fig.subplot_mosaic([["alpha_p", "tip"], ["alpha_b", "tip"]], width_ratios=[1.5, 1])
    for ax in axes.values():
        ax.grid(True, alpha=0.35)
    missing = pl._plot(axes["alpha_p"], "alpha_p")
    pl._plot(axes["alpha_b"], "alpha_b")
    axes["alpha_p"].set_ylabel(r"$\alpha_{t,p}$ (deg)")
    axes["alpha_b"].set_ylabel(r"$\alpha_{t,b}$ (deg)")
    axes["alpha_p"].set_title("parachute: total angle of attack", fontsize=10)
    axes["alpha_b"].set_title("projectile: total angle of attack", fontsize=10)
    axes["alpha_b"].set_xlabel(TIME)
    for key in ("alpha_p", "alpha_b"):  # the coning's small angles and the largest, both
        _log_angles(axes[key])
    tip = axes["tip"]
    rows = []
    for name, tr in pl.ok.items():
        d = tr.data
        peaks = [max_alpha(d, b) for b in ("p", "b")]
        if all(p is not None for p in peaks):
            rows.append(
                {
                    "backend": name,
                    "alpha_p": math.degrees(peaks[0][0]),
                    "t_p": peaks[0][1],
                    "alpha_b": math.degrees(peaks[1][0]),
                    "t_b": peaks[1][1],
                }
            )
        path = tip_path(d, CONING_WINDOW_S)
        if path is None:
            continue
        tip.plot(*path, label=name, **pl._style(name, linewidth=1.3))
        tip.plot([path[0][0]], [path[1][0]], marker="o", color=pl.styles[name]["color"])
    tip.set_aspect("equal", adjustable="datalim")
    tip.invert_yaxis()  # seen from above
    tip.set_xlabel("downrange component (deg)")
    tip.set_ylabel("cross-range component (deg)")
    tip.set_title(
        f"canopy axis tip about its airflow, from above, first {CONING_WINDOW_S:g} s",
        fontsize=10,
    )
    fig.suptitle("Coning: the total angles of attack, and the canopy axis seen from above")
    pl.figures.append(
        _info(
            "coning",
            "Total angles of attack and the canopy axis from above",
            pl._caption(
                "Left: α_t = atan2(|e × û|, e·û) of each body against the air-relative "
                "velocity û at its CM, in degrees, on a logarithmic scale over "
                f"{ANGLE_DECADES} decades below the largest angle. Right: the tip of the "
                "canopy's unit axis e_p relative to the direction of its airflow û_p, "
                "e_p − û_p, seen from above "
                f"({FROM_ABOVE}; in degrees) during the first {CONING_WINDOW_S:g} s "
                "after deployment (● at deployment): a coning canopy draws loops about the "
                "origin, and the distance from it is about α_t,p. The table gives each body's "
                "largest α_t and when.",
                missing,
            ),
            _legend_and_png(fig),
            rows,
            CONING_COLUMNS,
        )
    )


SPIN_COLUMNS = (
    ("spin_start", "ω<sub>b</sub>·e<sub>b</sub> at deployment (rad/s)", 10),
    ("spin_stop", "at the stop (rad/s)", 10),
    ("change", "change (rad/s)", 3),
)


def riser_and_spin(pl: Plotter) -> None:
    fig, axes = _new(3, 1, height=2.6, sharex=True)
    missing = pl._plot(axes[0], "tension")
    missing += pl._plot(axes[1], "riser_length")
    rows = []
    for name, tr in pl.ok.items():
        spin = axis_spin(tr.data, "b")
        if spin is None:
            missing.append(name)
            continue
        axes[2].plot(tr.data["t"].to_numpy(float), spin, label=name, **pl._style(name))
        rows.append(
            {
                "backend": name,
                "spin_start": float(spin[0]),
                "spin_stop": float(spin[-1]),
                "change": float(spin[-1] - spin[0]),
            }
        )
    axes[0].set_ylabel("tension $T$ (N)")
    axes[1].set_ylabel("riser length $d$ (m)")
    axes[2].set_ylabel(r"$\omega_b \cdot e_b$ (rad/s)")
    axes[0].set_title("riser tension", fontsize=10)
    axes[1].set_title("riser length |A − C|", fontsize=10)
    axes[2].set_title("the projectile's spin about its own axis", fontsize=10)
    axes[-1].set_xlabel(TIME)
    fig.suptitle("Riser tension, riser length and spin")
    pl._save(
        fig,
        "riser_spin",
        "Riser tension, riser length and spin against time",
        pl._caption(
            "The riser joins the two bodies by ball joints, so that no load has a moment "
            "about a body's axis: the spin ω_b·e_b keeps its deployment value (a check, "
            "docs/model.md §12). The table gives it at deployment and at the stop.",
            sorted(set(missing)),
        ),
        SECTION,
        table=rows,
        columns=SPIN_COLUMNS,
    )


def differences(pl: Plotter) -> None:
    """|Δ| of the spatial channels against the reference, running maximum, logarithmic."""
    ref = pl.ok.get(pl.reference)
    channels = (
        ("z_b", "$|\\Delta z_b|$ (m)", "cross-range z_b"),
        ("alpha_p", "$|\\Delta\\alpha_{t,p}|$ (deg)", "parachute's total angle of attack"),
        ("alpha_b", "$|\\Delta\\alpha_{t,b}|$ (deg)", "projectile's total angle of attack"),
        ("spin_b", "$|\\Delta(\\omega_b \\cdot e_b)|$ (rad/s)", "projectile's spin"),
    )
    fig, axes = _new(len(channels), 1, height=2.5, sharex=True)
    window = pl._window()
    notes = []
    for ax, (channel, label, title) in zip(axes, channels, strict=True):
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=10)
        if ref is None:
            continue
        pl._difference_lines(
            ax, ref, channel, window, notes, lambda tr: SimpleNamespace(data=with_spins(tr.data))
        )
    axes[-1].set_xlabel(TIME)
    fig.suptitle(f"Spatial differences: |backend − {pl.reference}|, running maximum, logarithmic")
    text = (
        "The cross-range position, both total angles of attack and the projectile's spin "
        f"against {pl.reference}, drawn as the running maximum over {window:.3g} s."
    )
    if notes:
        text += f" Not drawn: {', '.join(sorted(set(notes)))}."
    pl._save(fig, "diff_spatial", "Spatial differences", pl._caption(text), "differences")


def draw(pl: Plotter) -> None:
    """Every figure of a spatial scenario, in the report's order."""
    ground_track(pl)
    altitude(pl)
    view3d(pl)
    coning(pl)
    riser_and_spin(pl)
    differences(pl)
