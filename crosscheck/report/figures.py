"""The report's figures, drawn as PNG and embedded in index.html as data URIs.

matplotlib's object API, no pyplot state; a constrained layout, so that no axis label is
clipped.  Each backend keeps one colour, line style and width in every figure
(:func:`backend_styles`, by its position in the registry); external curves are black
markers.  Angles are drawn in degrees, everything else in SI units; time is the scenario's
clock (0 at launch).  Text that comes from a user (a curve's file name) is escaped for
matplotlib's mathtext.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.mathtext import MathTextParser

from ..physics import params as P
from ..summary import INSTANT_INFLATION, design_crossing, peak_tension_kind
from .metrics import ConvergenceRow, CurveScore
from .runner import BackendResult

PALETTE = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#7f7f7f",
    "#bcbd22",
)
LINESTYLES = (
    "-",
    (0, (6, 2)),
    (0, (6, 2, 1.5, 2)),
    (0, (1.5, 1.5)),
    (0, (10, 2, 2, 2, 2, 2)),
    (0, (3, 1)),
    (0, (8, 3, 1, 3, 1, 3)),
)
CSS_STYLES = ("solid", "dashed", "dashed", "dotted", "dashed", "dashed", "dashed")  # for HTML
CURVE_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: the design-altitude crossings: hollow circles of decreasing size (pt), one per backend,
#: so that coinciding crossings stay visible as concentric rings
CROSSING_RING_MAX, CROSSING_RING_STEP, CROSSING_RING_MIN = 34.0, 4.0, 6.0
ENVELOPE_POINTS = 120  # the running maximum of a difference spans 1/120 of the descent
ENVELOPE_SAMPLES = 5  # and at least this many output samples
DEPLOYMENT_ZOOM_S = 0.5  # s after deployment shown in the tension zoom
DESIGN_ZOOM_S = 0.6  # s either side of the design-point crossing in the Fig. 4 zoom
DPI = 110
DEG = {"phi_p", "phi_c", "phi_b", "alpha_p", "alpha_b", "theta_b", "theta_p"}
SYMBOLS = {
    "v_b": "$v_b$",
    "y_b": "$y_b$",
    "x_b": "$x_b$",
    "tension": "$T$",
    "phi_p": r"$\varphi_p$",
    "phi_c": r"$\varphi_c$",
    "phi_b": r"$\varphi_b$",
    "alpha_p": r"$\alpha_p$",
    "alpha_b": r"$\alpha_b$",
    "position": "$|r_b - r_{b,ref}|$",
}
LABELS = {
    "v_b": "projectile speed $v_b$ (m/s)",
    "y_b": "projectile altitude $y_b$ (m)",
    "x_b": "range $x_b$ (m)",
    "tension": "riser tension $T$ (N)",
    "phi_p": r"$\varphi_p$ (deg)",
    "phi_c": r"$\varphi_c$ (deg)",
    "phi_b": r"$\varphi_b$ (deg)",
    "alpha_p": r"$\alpha_p$ (deg)",
    "alpha_b": r"$\alpha_b$ (deg)",
}
#: panel titles of the multi-panel figures
PANEL_TITLES = {
    "phi_p": "parachute axis, clockwise from +x",
    "phi_c": "riser, clockwise from +x",
    "phi_b": "projectile axis, clockwise from +x",
    "alpha_p": "parachute angle of attack",
    "alpha_b": "projectile angle of attack",
    "y_b": "altitude of B's CM",
}
TIME = "time t since launch (s)"


@dataclass(frozen=True)
class FigureInfo:
    """One figure of the report: an anchor name, title, caption, section and the PNG image
    as a ``data:`` URI; ``table``: rows of a small table shown under it (may be empty), with
    its ``columns``."""

    file: str
    title: str
    caption: str
    section: str
    data_uri: str = ""
    table: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    #: the table's columns, (key, header (HTML), significant digits); empty: the design
    #: crossings' (t, v_b) of the speed figure
    columns: tuple[tuple[str, str, int], ...] = field(default_factory=tuple)


def plain(text: str) -> str:
    """``text`` shown as it is by matplotlib: an unescaped ``$`` pair starts mathtext
    (``$\\frac$`` in a file name fails to parse); ``\\$`` is a literal dollar."""
    return str(text).replace("$", r"\$")


def backend_styles(names: Sequence[str]) -> dict[str, dict]:
    """Colour, line style and width of each backend, fixed by its place in the registry."""
    from ..backends import REGISTRY

    order = list(REGISTRY) + [n for n in names if n not in REGISTRY]
    out = {}
    for name in names:
        i = order.index(name)
        out[name] = {
            "color": PALETTE[i % len(PALETTE)],
            "linestyle": LINESTYLES[i % len(LINESTYLES)],
            "linewidth": max(1.1, 2.8 - 0.3 * i),
            "css": CSS_STYLES[i % len(CSS_STYLES)],
        }
    return out


def _values(data, channel: str) -> np.ndarray:
    v = data[channel].to_numpy(dtype=float)
    return np.degrees(v) if channel in DEG else v


def _has(data, channel: str) -> bool:
    return channel in data and bool(np.isfinite(data[channel].to_numpy(dtype=float)).any())


WIDTH = 11.0  # in
LEGEND_COLUMNS = 4


def _new(rows: int = 1, cols: int = 1, height: float = 4.2, sharex: bool = False, sharey=False):
    """A figure of ``rows`` × ``cols`` axes, each about ``height`` inches tall."""
    fig = Figure(figsize=(WIDTH, height * rows + 1.2), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, cols, sharex=sharex, sharey=sharey, squeeze=False).ravel()
    for ax in axes:
        ax.grid(True, alpha=0.35)
    return fig, axes


#: the one mathtext parser of every figure's renderer in this process (see :class:`_Canvas`)
_MATHTEXT = MathTextParser("path")


class _Canvas(FigureCanvasAgg):
    """matplotlib's Agg canvas, whose renderers share one mathtext parser.

    Agg gives each renderer, so each figure, a parser of its own, and the parser's cache of
    parsed strings goes with it: every figure parsed its labels and titles again (43 strings
    and 0.35 s of a 2.6 s report of three backends).  The cache's key holds the string, the
    dpi and the font, so a shared parser draws the same pixels (the PNGs are byte for byte
    the same).
    """

    def get_renderer(self):
        renderer = super().get_renderer()
        renderer.mathtext_parser = _MATHTEXT
        return renderer


def _legend_and_png(fig: Figure) -> str:
    """One legend for the whole figure, below the axes; the PNG as a ``data:`` URI."""
    handles, labels = [], []
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels and not lab.startswith("_"):
                handles.append(h)
                labels.append(lab)
    if handles:
        longest = max(len(lab) for lab in labels)
        ncol = max(1, min(LEGEND_COLUMNS, len(labels), 120 // max(longest, 1)))
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncol=ncol,
            fontsize=10,
            frameon=False,
            handlelength=4.0,
        )
    buffer = io.BytesIO()
    _Canvas(fig)  # becomes fig.canvas: savefig draws with it
    fig.savefig(buffer, format="png")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def running_max(t: np.ndarray, d: np.ndarray, window: float) -> np.ndarray:
    """The maximum of ``d`` over the trailing ``window`` seconds at each sample (NaN ignored).

    A difference between two oscillating solutions dips to zero twice a period; on a
    logarithmic axis those dips turn every curve into a comb.  The running maximum shows
    the level of the difference instead, and is never below it.  The samples are taken as
    evenly spaced (the output grid).
    """
    d = np.asarray(d, dtype=float)
    if d.size < 2:
        return d.copy()
    dt = float(np.median(np.diff(t)))
    k = int(max(1, round(window / dt))) if dt > 0 else 1
    padded = np.concatenate((np.full(k - 1, -np.inf), np.where(np.isnan(d), -np.inf, d)))
    out = np.lib.stride_tricks.sliding_window_view(padded, k).max(axis=1)
    return np.where(np.isneginf(out), np.nan, out)


class Plotter:
    """Draws every figure for one set of results (kept in memory, embedded in the page)."""

    def __init__(
        self,
        results: Mapping[str, BackendResult],
        reference: str,
        curves: Sequence[CurveScore],
        scenario=None,
    ):
        self.ok = {n: r.trajectory for n, r in results.items() if r.ok}
        self.failed = [n for n, r in results.items() if not r.ok and not r.not_applicable]
        self.not_applicable = [n for n, r in results.items() if r.not_applicable]
        self.styles = backend_styles(list(results))
        self.reference = reference
        self.curves = [c for c in curves if c.data is not None]
        self.scenario = scenario
        self.design = getattr(scenario, "design", None)
        self.figures: list[FigureInfo] = []

    # -- helpers
    def _style(self, name: str, **changes) -> dict:
        """matplotlib keywords of ``name``'s line."""
        style = {k: v for k, v in self.styles[name].items() if k != "css"}
        style.update(changes)
        return style

    def _plot(self, ax, channel: str, x: str = "t", names=None) -> list[str]:
        """Overlay ``channel`` against ``x`` for every backend; returns those lacking it."""
        missing = []
        for name, tr in self.ok.items():
            if names is not None and name not in names:
                continue
            if not (_has(tr.data, channel) and _has(tr.data, x)):
                missing.append(name)
                continue
            ax.plot(_values(tr.data, x), _values(tr.data, channel), label=name, **self._style(name))
        for i, curve in enumerate(self.curves):
            if _has(curve.data, channel) and _has(curve.data, x):
                ax.plot(
                    _values(curve.data, x),
                    _values(curve.data, channel),
                    linestyle="none",
                    marker=CURVE_MARKERS[i % len(CURVE_MARKERS)],
                    color="black",
                    markersize=4,
                    label=plain(f"curve: {curve.label}"),
                )
        return missing

    def _caption(self, text: str, missing: Sequence[str] = ()) -> str:
        parts = [text]
        if missing:
            parts.append(
                f"Not drawn (the backend does not have the quantity): "
                f"{', '.join(sorted(set(missing)))}."
            )
        if self.failed:
            parts.append(f"Failed, so absent: {', '.join(self.failed)}.")
        if self.not_applicable:
            parts.append(
                f"Not applicable to this scenario, so absent: {', '.join(self.not_applicable)}."
            )
        return " ".join(parts)

    def _save(
        self, fig: Figure, file: str, title: str, caption: str, section: str, table=(), columns=()
    ) -> None:
        self.figures.append(
            FigureInfo(
                file, title, caption, section, _legend_and_png(fig), tuple(table), tuple(columns)
            )
        )

    def _deploy_time(self) -> float:
        return min(tr.t[0] for tr in self.ok.values())

    def _window(self) -> float:
        """The running-maximum window of the difference plots, s: long enough to span a
        period of the projectile's pitch oscillation on the paper's case."""
        span = max(tr.t[-1] for tr in self.ok.values()) - self._deploy_time()
        step = getattr(getattr(self.scenario, "simulation", None), "output_step", 0.0)
        return max(span / ENVELOPE_POINTS, ENVELOPE_SAMPLES * step)

    # -- the figures
    def speed(self) -> None:
        design = self.design
        rows = []
        if design is not None:
            for name, tr in self.ok.items():
                d = design_crossing(tr, design.altitude)
                if d is not None:
                    rows.append({"backend": name, "t": d["t"], "v_b": d["v_b"]})
        fig, axes = _new(1, 2 if rows else 1, height=4.8)
        ax = axes[0]
        missing = self._plot(ax, "v_b")
        ax.set_title("projectile speed during the deceleration (as the paper's Fig. 4)")
        for a in axes:
            a.set_xlabel(TIME)
            a.set_ylabel(LABELS["v_b"])
        if design is not None:
            ax.axhline(
                design.speed,
                color="black",
                linewidth=0.9,
                linestyle=":",
                label=f"design speed {design.speed:g} m/s at {design.altitude:g} m",
            )
        if design is None:
            text = "The scenario has no [design] table: no design point is marked."
        elif not rows:
            text = (
                f"No backend reaches the design altitude {design.altitude:g} m (the run stops "
                f"at {self.scenario.simulation.stop_altitude:g} m): no crossing to zoom on."
            )
        else:
            zoom = axes[1]
            self._plot(zoom, "v_b")
            zoom.axhline(design.speed, color="black", linewidth=0.9, linestyle=":")
            for i, row in enumerate(rows):
                zoom.plot(
                    [row["t"]],
                    [row["v_b"]],
                    marker="o",
                    markersize=max(CROSSING_RING_MIN, CROSSING_RING_MAX - CROSSING_RING_STEP * i),
                    markerfacecolor="none",
                    markeredgewidth=2.0,
                    linestyle="none",
                    color=self.styles[row["backend"]]["color"],
                    label="_crossing",
                    zorder=10 + i,
                )
            tc = float(np.median([r["t"] for r in rows]))
            zoom.set_xlim(tc - DESIGN_ZOOM_S, tc + DESIGN_ZOOM_S)
            _autoscale_y(zoom, tc - DESIGN_ZOOM_S, tc + DESIGN_ZOOM_S)
            zoom.set_title(f"zoom on the {design.altitude:g} m crossing (one ring per backend)")
            text = (
                f"Right: zoom on the {design.altitude:g} m crossing; each backend's crossing is "
                "a ring of its colour and of its own size, so that coinciding crossings stay "
                "visible as concentric rings. The table lists them."
            )
        self._save(
            fig,
            "fig4_speed",
            "Projectile speed against time",
            self._caption(
                f"Speed of B's CM from deployment to the stop, as in the paper's Fig. 4. {text}",
                missing,
            ),
            "figures",
            table=rows,
        )

    def range_height(self) -> None:
        fig, (full, descent) = _new(1, 2, height=4.8)
        if self.scenario is not None and self.scenario.flight is not None:
            if self.scenario.simulation.spatial:  # its x and y (a crosswind bends it out)
                from ..physics.spatial_deployment import spatial_ballistic_path

                path3 = spatial_ballistic_path(self.scenario.flight, P.pack(self.scenario))
                px, py = path3.r[:, 0], path3.r[:, 1]
            else:
                from ..physics.deployment import ballistic_path

                path = ballistic_path(self.scenario.flight, P.pack(self.scenario))
                px, py = path.x, path.y
            full.plot(px, py, color="0.55", linewidth=2.0, label="ballistic phase (common to all)")
        missing = self._plot(full, "y_b", x="x_b")
        self._plot(descent, "y_b", x="x_b")
        for a in (full, descent):
            a.set_xlabel(LABELS["x_b"])
            a.set_ylabel(LABELS["y_b"])
        full.set_title("range against height, whole flight (as the paper's Fig. 5)")
        descent.set_title("descent after deployment")
        self._save(
            fig,
            "fig5_range_height",
            "Range against height",
            self._caption(
                "Path of B's CM, as in the paper's Fig. 5. Left: the ballistic phase (point "
                "mass, shared) and the descent; right: the descent alone.",
                missing,
            ),
            "figures",
        )

    def tension(self) -> None:
        fig, (full, zoom) = _new(2, 1, height=3.8)
        missing = self._plot(full, "tension")
        self._plot(zoom, "tension")
        td = self._deploy_time()
        zoom.set_xlim(td - 0.01, td + DEPLOYMENT_ZOOM_S)
        _autoscale_y(zoom, td - 0.01, td + DEPLOYMENT_ZOOM_S)
        full.set_title("riser tension, whole descent")
        zoom.set_title(f"zoom on deployment (first {DEPLOYMENT_ZOOM_S:g} s)")
        t_all = np.concatenate(
            [tr["tension"] for tr in self.ok.values() if _has(tr.data, "tension")]
            or [np.array([1.0])]
        )
        if np.nanmin(t_all) > 0:
            full.set_yscale("log")
        else:  # a slack riser: keep the negative values visible
            full.set_yscale("symlog", linthresh=10.0)
        for a in (full, zoom):
            a.set_xlabel(TIME)
            a.set_ylabel(LABELS["tension"])
        text = (
            "Top: the whole descent, logarithmic scale (symmetric-logarithmic if the riser "
            "goes slack); bottom: the deployment transient, linear."
        )
        instant = [
            n
            for n, tr in self.ok.items()
            if self.scenario is not None
            and peak_tension_kind(tr, self.scenario) == INSTANT_INFLATION
        ]
        if instant:
            text += (
                " The peak at deployment is the instant-inflation value (the canopy is taken "
                "as fully open at once), not an opening load."
            )
        self._save(
            fig, "tension", "Riser tension against time", self._caption(text, missing), "figures"
        )

    def panels(self, channels: Sequence[str], file: str, title: str, caption: str) -> None:
        fig, axes = _new(len(channels), 1, height=3.0, sharex=True)
        missing = []
        for ax, channel in zip(axes, channels, strict=True):
            missing += self._plot(ax, channel)
            ax.set_ylabel(LABELS[channel])
            if len(channels) > 1:
                ax.set_title(f"{SYMBOLS[channel]}: {PANEL_TITLES[channel]}", fontsize=10)
        axes[-1].set_xlabel(TIME)
        if len(channels) == 1:
            axes[0].set_title(title)
        else:
            fig.suptitle(title)
        self._save(fig, file, title, self._caption(caption, missing), "figures")

    def small_multiples(self, channels: Sequence[str], file: str, title: str, caption: str) -> None:
        """One row per backend that has ``channels``, one column per channel; each panel
        shows that backend over the reference (thin, grey), on a y scale shared per column."""
        names = [n for n, tr in self.ok.items() if all(_has(tr.data, c) for c in channels)]
        missing = [n for n in self.ok if n not in names]
        if not names:
            return
        ref = self.ok.get(self.reference) if self.reference in names else None
        fig, axes = _new(len(names), len(channels), height=1.7, sharex=True, sharey="col")
        axes = axes.reshape(len(names), len(channels))
        for row, name in enumerate(names):
            data = self.ok[name].data
            for col, channel in enumerate(channels):
                ax = axes[row, col]
                if ref is not None and name != self.reference:
                    ax.plot(
                        _values(ref.data, "t"),
                        _values(ref.data, channel),
                        color="0.6",
                        linewidth=2.2,
                        label=f"{self.reference} (reference)",
                    )
                ax.plot(  # solid: the row names the backend, the colour matches
                    _values(data, "t"),
                    _values(data, channel),
                    label=name,
                    **self._style(name, linewidth=1.2, linestyle="-"),
                )
                if row == 0:
                    ax.set_title(f"{SYMBOLS[channel]}: {PANEL_TITLES[channel]}", fontsize=10)
                if col == 0:
                    ax.set_ylabel(f"{name}\n(deg)", fontsize=9)
        for ax in axes[-1]:
            ax.set_xlabel(TIME)
        fig.suptitle(title)
        self._save(fig, file, title, self._caption(caption, missing), "figures")

    def differences(
        self, channels: Sequence[str], file: str, title: str, unit: str, caption: str
    ) -> None:
        """Running maximum of |backend − reference| on the reference's grid, logarithmic."""
        ref = self.ok.get(self.reference)
        fig, axes = _new(len(channels), 1, height=3.0 if len(channels) > 1 else 4.5, sharex=True)
        notes = []
        window = self._window()
        for ax, channel in zip(axes, channels, strict=True):
            if ref is None:
                ax.text(
                    0.5,
                    0.5,
                    "the reference backend did not run",
                    ha="center",
                    transform=ax.transAxes,
                )
                continue
            self._difference_lines(ax, ref, channel, window, notes)
            label = SYMBOLS[channel] if channel == "position" else f"|Δ{SYMBOLS[channel]}|"
            ax.set_ylabel(f"{label} ({unit})")
        axes[-1].set_xlabel(TIME)
        heading = f"{title}: |backend − {self.reference}|, running maximum, logarithmic"
        if len(channels) == 1:
            axes[0].set_title(heading)
        else:
            fig.suptitle(heading)
            for ax, channel in zip(axes, channels, strict=True):
                ax.set_title(f"{SYMBOLS[channel]}: {PANEL_TITLES[channel]}", fontsize=10)
        text = (
            f"{caption} Drawn as the running maximum over {window:.3g} s, so that the "
            "zero crossings of an oscillating difference do not hide its level."
        )
        if notes:
            text += f" Not drawn: {', '.join(sorted(set(notes)))}."
        self._save(fig, file, title, self._caption(text), "differences")

    def _difference_lines(self, ax, ref, channel: str, window: float, notes: list, frame=None):
        """Each backend's running maximum of |backend − ``ref``| in ``channel`` on ``ax``,
        logarithmic where any is drawn; ``notes`` gains the backends not drawn.  ``frame``
        maps a trajectory to what :func:`_difference` reads (default: itself)."""
        frame = frame or (lambda tr: tr)
        drawn = False
        for name, tr in self.ok.items():
            if name == self.reference:
                continue
            t, d = _difference(frame(tr), frame(ref), channel)
            if d is None:
                notes.append(name)
                continue
            shown = running_max(t, np.where(d > 0, d, np.nan), window)
            if not np.isfinite(shown).any():
                notes.append(f"{name} (identical)")
                continue
            ax.plot(t, shown, label=name, **self._style(name, linewidth=1.4))
            drawn = True
        if drawn:
            ax.set_yscale("log")

    def convergence(self, table: Mapping[str, ConvergenceRow]) -> None:
        fig, (ax,) = _new(1, 1, height=6.0)
        drawn = False
        for name, row in table.items():
            pts = [p for p in row.points if p["error_m"] is not None and p["error_m"] > 0]
            if not pts:
                continue
            order = "" if row.order is None else f", order {row.order:.2g}"
            ax.plot(
                [p["wall_time"] for p in pts],
                [p["error_m"] for p in pts],
                marker="o",
                label=f"{name} ({row.parameter}{order})",
                **self._style(name),
            )
            for p in pts:
                ax.annotate(
                    f"{p['value']:.0e}",
                    (p["wall_time"], p["error_m"]),
                    fontsize=7,
                    textcoords="offset points",
                    xytext=(4, 4),
                    color=self.styles[name]["color"],
                )
            drawn = True
        if drawn:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("integration wall time (s)")
        ax.set_ylabel(f"max $|r_b - r_{{b,ref}}|$ (m), reference {self.reference}")
        ax.set_title("work–precision: error against wall time")
        self._save(
            fig,
            "convergence",
            "Work–precision",
            "Each point is one run at the setting written beside it (rtol, or the step "
            "in s). The observed order is in the legend.",
            "convergence",
        )

    def softness(self, study) -> None:
        """The constraint-softness study (:class:`~.softness.SoftnessStudy`): the tension
        error and the riser-length drift against the constraint's time constant, one line
        per time step."""
        fig, (tension, drift) = _new(1, 2, height=4.8)
        for i, h in enumerate(study.timesteps):
            pts = sorted(
                (p for p in study.points if p.timestep == h), key=lambda p: p.time_constant
            )
            style = {
                "color": PALETTE[i % len(PALETTE)],
                "linestyle": LINESTYLES[i % len(LINESTYLES)],
                "marker": CURVE_MARKERS[i % len(CURVE_MARKERS)],
                "label": f"time step {h:.3g} s",
            }
            tau = [p.time_constant for p in pts]
            tension.plot(tau, [max(p.tension_error, 1e-300) for p in pts], **style)
            drift.plot(tau, [max(p.length_drift, 1e-300) for p in pts], **style)
        for ax, label in (
            (tension, f"max $|T - T_{{ref}}|$ / max $T_{{ref}}$ (–), reference {study.reference}"),
            (drift, "max riser-length drift $||A - C| - l_c|$ (m)"),
        ):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("constraint time constant (s)")
            ax.set_ylabel(label)
        tension.set_title(f"{plain(study.backend)}: tension error")
        drift.set_title(f"{plain(study.backend)}: riser-length drift")
        self._save(
            fig,
            "softness",
            f"Constraint softness: {study.backend} against {study.reference}",
            f"Each point is one run of {study.backend} on {study.scenario} at a constraint time "
            f"constant and a time step, from the softness study handed to the report "
            f"({len(study.points)} runs). Left: the tension error relative to the reference's "
            "peak; right: the riser-length drift; logarithmic axes.",
            "softness",
        )


def _autoscale_y(ax, lo: float, hi: float) -> None:
    ys = []
    for line in ax.get_lines():
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        if x.size > 1:
            m = (x >= lo) & (x <= hi) & np.isfinite(y)
            ys.append(y[m])
    ys = np.concatenate(ys) if ys else np.array([])
    if ys.size:
        pad = 0.05 * max(float(ys.max() - ys.min()), 1e-9)
        ax.set_ylim(float(ys.min()) - pad, float(ys.max()) + pad)


def _difference(tr, ref, channel: str):
    """(t, |tr − ref|) on ref's samples (both stops excluded); None when not comparable."""
    a, r = tr.data.iloc[:-1], ref.data.iloc[:-1]
    t_ref, t = r["t"].to_numpy(), a["t"].to_numpy()
    m = (t_ref >= t[0]) & (t_ref <= t[-1])
    if channel == "position":
        dx = np.interp(t_ref[m], t, a["x_b"].to_numpy()) - r["x_b"].to_numpy()[m]
        dy = np.interp(t_ref[m], t, a["y_b"].to_numpy()) - r["y_b"].to_numpy()[m]
        if not (_has(a, "z_b") and _has(r, "z_b")):
            return t_ref[m], np.hypot(dx, dy)
        dz = np.interp(t_ref[m], t, a["z_b"].to_numpy()) - r["z_b"].to_numpy()[m]
        return t_ref[m], np.sqrt(dx * dx + dy * dy + dz * dz)  # two spatial runs: in 3-D
    if not (_has(a, channel) and _has(r, channel)):
        return None, None
    d = np.abs(np.interp(t_ref[m], t, _values(a, channel)) - _values(r, channel)[m])
    return t_ref[m], d
