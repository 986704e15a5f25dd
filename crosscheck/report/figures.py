"""The report's figures as PNG files (matplotlib's object API, no pyplot state).

Each backend keeps one colour, line style and width in every figure (:func:`backend_styles`,
by its position in the registry); external curves are black markers.  Angles are drawn in
degrees, everything else in SI units; time is the scenario's clock (0 at launch).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..physics import params as P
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
DEPLOYMENT_ZOOM_S = 0.5  # s after deployment shown in the tension zoom
DESIGN_ZOOM_S = 1.5  # s either side of the design-point crossing in the Fig. 4 zoom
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
    """One image of the report: its file name (beside index.html), title and caption."""

    file: str
    title: str
    caption: str
    section: str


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
# fixed margins, in inches: tight_layout would cost ~0.5 s a figure
MARGIN = {
    "left": 0.85,
    "right": 0.2,
    "top": 0.45,
    "suptitle": 0.35,
    "xlabel": 0.6,
    "hgap": 0.5,
    "hgap_labelled": 0.95,
    "wgap": 1.0,
    "legend_row": 0.27,
}
LEGEND_COLUMNS = 4
LEGEND_CHARS = 120  # characters of label text that fit across the figure's legend


def _new(rows: int = 1, cols: int = 1, height: float = 4.2, sharex: bool = False):
    """A figure of ``rows`` × ``cols`` axes, each ``height`` inches tall (plus margins)."""
    fig = Figure(figsize=(WIDTH, height * rows + 1.6), dpi=DPI)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False).ravel()
    for ax in axes:
        ax.grid(True, alpha=0.35)
    fig._grid_shape = (rows, cols, sharex)  # read back by _legend_and_save for the margins
    return fig, axes


def _legend_and_save(fig: Figure, path: Path) -> None:
    """One legend for the whole figure, below the axes; fixed margins; write the PNG."""
    handles, labels = [], []
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels and not lab.startswith("_"):
                handles.append(h)
                labels.append(lab)
    W, H = fig.get_figwidth(), fig.get_figheight()
    rows, cols, sharex = fig._grid_shape
    longest = max((len(lab) for lab in labels), default=0)
    ncol = max(1, min(LEGEND_COLUMNS, int(LEGEND_CHARS // max(longest, 1))))
    legend_rows = math.ceil(len(labels) / ncol)
    bottom = MARGIN["xlabel"] + MARGIN["legend_row"] * legend_rows + 0.15
    top = MARGIN["top"] + (MARGIN["suptitle"] if fig._suptitle is not None else 0.0)
    gap = MARGIN["hgap"] if sharex else MARGIN["hgap_labelled"]
    avail_h = H - bottom - top
    avail_w = W - MARGIN["left"] - MARGIN["right"]
    hspace = gap * rows / max(avail_h - gap * (rows - 1), 0.1)
    wspace = MARGIN["wgap"] * cols / max(avail_w - MARGIN["wgap"] * (cols - 1), 0.1)
    fig.subplots_adjust(
        left=MARGIN["left"] / W,
        right=1 - MARGIN["right"] / W,
        top=1 - top / H,
        bottom=bottom / H,
        hspace=hspace,
        wspace=wspace,
    )
    if handles:
        fig.legend(
            handles,
            labels,
            loc="lower center",
            ncol=min(len(labels), ncol),
            fontsize=10,
            frameon=False,
            bbox_to_anchor=(0.5, 0.05 / H),
            handlelength=4.0,
        )
    fig.savefig(path)


class Plotter:
    """Draws every figure into ``outdir`` for one set of results."""

    def __init__(
        self,
        results: Mapping[str, BackendResult],
        reference: str,
        curves: Sequence[CurveScore],
        outdir: Path,
        scenario=None,
    ):
        self.ok = {n: r.trajectory for n, r in results.items() if r.ok}
        self.failed = [n for n, r in results.items() if not r.ok]
        self.styles = backend_styles(list(results))
        self.reference = reference
        self.curves = [c for c in curves if c.data is not None]
        self.outdir = outdir
        self.scenario = scenario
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
                    label=f"curve: {curve.label}",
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
        return " ".join(parts)

    def _save(self, fig: Figure, file: str, title: str, caption: str, section: str) -> None:
        _legend_and_save(fig, self.outdir / file)
        self.figures.append(FigureInfo(file, title, caption, section))

    def _deploy_time(self) -> float:
        return min(tr.t[0] for tr in self.ok.values())

    # -- the figures
    def speed(self) -> None:
        fig, (ax, zoom) = _new(1, 2, height=4.8)
        missing = self._plot(ax, "v_b")
        self._plot(zoom, "v_b")
        for a in (ax, zoom):
            a.axhline(
                P.DESIGN_POINT_SPEED,
                color="black",
                linewidth=0.9,
                linestyle=":",
                label=f"design speed {P.DESIGN_POINT_SPEED:g} m/s (paper)",
            )
            a.set_xlabel(TIME)
            a.set_ylabel(LABELS["v_b"])
        crossings = []
        for name, tr in self.ok.items():
            d = tr.meta["events"].get("design_altitude")
            if d:
                crossings.append(d["t"])
                zoom.plot(
                    [d["t"]],
                    [d["v_b"]],
                    marker="o",
                    markersize=6,
                    linestyle="none",
                    color=self.styles[name]["color"],
                )
        ax.set_title("Fig. 4: projectile speed during the deceleration")
        if crossings:
            tc = float(np.median(crossings))
            zoom.set_xlim(tc - DESIGN_ZOOM_S, tc + DESIGN_ZOOM_S)
            _autoscale_y(zoom, tc - DESIGN_ZOOM_S, tc + DESIGN_ZOOM_S)
            zoom.set_title(f"zoom on the {P.DESIGN_POINT_ALTITUDE:g} m crossing (dots)")
        else:
            zoom.set_title(f"no backend crosses {P.DESIGN_POINT_ALTITUDE:g} m")
        self._save(
            fig,
            "fig4_speed.png",
            "Fig. 4 — projectile speed against time",
            self._caption(
                f"Speed of B's CM from deployment to the stop. Right: zoom on "
                f"the {P.DESIGN_POINT_ALTITUDE:g} m crossing, each backend's "
                "crossing marked by a dot.",
                missing,
            ),
            "figures",
        )

    def range_height(self) -> None:
        fig, (full, descent) = _new(1, 2, height=4.8)
        if self.scenario is not None and self.scenario.flight is not None:
            from ..physics.deployment import ballistic_path

            path = ballistic_path(self.scenario.flight, P.pack(self.scenario))
            full.plot(
                path.x, path.y, color="0.55", linewidth=2.0, label="ballistic phase (common to all)"
            )
        missing = self._plot(full, "y_b", x="x_b")
        self._plot(descent, "y_b", x="x_b")
        for a in (full, descent):
            a.set_xlabel(LABELS["x_b"])
            a.set_ylabel(LABELS["y_b"])
        full.set_title("Fig. 5: range against height, whole flight")
        descent.set_title("descent after deployment")
        self._save(
            fig,
            "fig5_range_height.png",
            "Fig. 5 — range against height",
            self._caption(
                "Path of B's CM. Left: the ballistic phase (point mass, "
                "shared) and the descent; right: the descent alone.",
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
        self._save(
            fig,
            "tension.png",
            "Riser tension against time",
            self._caption(
                "Top: the whole descent, logarithmic scale (symmetric-"
                "logarithmic if the riser goes slack); bottom: the "
                "deployment transient, linear.",
                missing,
            ),
            "figures",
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
            fig.suptitle(title, y=1 - 0.12 / fig.get_figheight(), va="top")
        self._save(fig, file, title, self._caption(caption, missing), "figures")

    def differences(
        self, channels: Sequence[str], file: str, title: str, unit: str, caption: str
    ) -> None:
        """|backend − reference| on the reference's grid, logarithmic."""
        ref = self.ok.get(self.reference)
        fig, axes = _new(len(channels), 1, height=3.2 if len(channels) > 1 else 4.5, sharex=True)
        notes = []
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
            drawn = False
            for name, tr in self.ok.items():
                if name == self.reference:
                    continue
                t, d = _difference(tr, ref, channel)
                if d is None:
                    notes.append(name)
                    continue
                shown = np.where(d > 0, d, np.nan)
                if not np.isfinite(shown).any():
                    notes.append(f"{name} (identical)")
                    continue
                # thin: differences are noisy and span many decades
                ax.plot(t, shown, label=name, **self._style(name, linewidth=1.0))
                drawn = True
            if drawn:
                ax.set_yscale("log")
            label = SYMBOLS[channel] if channel == "position" else f"|Δ{SYMBOLS[channel]}|"
            ax.set_ylabel(f"{label} ({unit})")
        axes[-1].set_xlabel(TIME)
        heading = f"{title}: |backend − {self.reference}| (reference), logarithmic"
        if len(channels) == 1:
            axes[0].set_title(heading)
        else:
            fig.suptitle(heading, y=1 - 0.12 / fig.get_figheight(), va="top")
            for ax, channel in zip(axes, channels, strict=True):
                ax.set_title(f"{SYMBOLS[channel]}: {PANEL_TITLES[channel]}", fontsize=10)
        text = caption
        if notes:
            text += f" Not drawn: {', '.join(sorted(set(notes)))}."
        self._save(fig, file, title, self._caption(text), "differences")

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
            "convergence.png",
            "Work–precision",
            "Each point is one run at the setting written beside it (rtol, or the step "
            "in s). The observed order is in the legend.",
            "convergence",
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
        return t_ref[m], np.hypot(dx, dy)
    if not (_has(a, channel) and _has(r, channel)):
        return None, None
    d = np.abs(np.interp(t_ref[m], t, _values(a, channel)) - _values(r, channel)[m])
    return t_ref[m], d


def draw_all(
    results: Mapping[str, BackendResult],
    reference: str,
    curves: Sequence[CurveScore],
    outdir: Path,
    scenario=None,
    convergence: Mapping[str, ConvergenceRow] | None = None,
) -> list[FigureInfo]:
    """Draw every figure into ``outdir``; returns them in the order of the report."""
    pl = Plotter(results, reference, curves, outdir, scenario)
    if not pl.ok:
        return []
    pl.speed()
    pl.range_height()
    pl.tension()
    pl.panels(
        ("phi_p", "phi_c", "phi_b"),
        "angles.png",
        "The three angles against time",
        "Directions of the parachute axis, the riser and the projectile axis, "
        "clockwise from +x (the pitch attitude is −φ).",
    )
    pl.panels(
        ("alpha_p", "alpha_b"),
        "angles_of_attack.png",
        "Angles of attack against time",
        "α = wrap(ϑ − θ), ϑ = −φ the pitch attitude and θ the flight-path angle.",
    )
    pl.panels(("y_b",), "altitude.png", "Altitude against time", "Altitude of B's CM.")
    pl.differences(
        ("position",),
        "diff_position.png",
        "Position difference",
        "m",
        "Distance between B's CM and the reference's at the same time.",
    )
    pl.differences(
        ("v_b",),
        "diff_speed.png",
        "Speed difference",
        "m/s",
        "Absolute difference of B's speed from the reference's.",
    )
    pl.differences(
        ("phi_p", "phi_c", "phi_b"),
        "diff_angles.png",
        "Angle differences",
        "deg",
        "Absolute differences of the three angles from the reference's.",
    )
    pl.differences(
        ("tension",),
        "diff_tension.png",
        "Tension difference",
        "N",
        "Absolute difference of the riser tension from the reference's.",
    )
    if convergence:
        pl.convergence(convergence)
    return pl.figures
