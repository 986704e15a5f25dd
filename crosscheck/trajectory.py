"""The one result type: a descent trajectory with fixed columns and its metadata.

Columns are those of shared/MODEL.md §7, in that order; extras (energy balance, riser drift,
transverse link force, ...) follow.  One row per output step from deployment to the stop,
and the exact stop state as the last row.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import TrajectoryError
from .outputs import atomic_write_text, to_jsonable

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["COLUMNS", "SPATIAL_COLUMNS", "Trajectory"]

COLUMNS: tuple[str, ...] = (
    "t",
    "x_p",
    "y_p",
    "phi_p",
    "phi_c",
    "phi_b",
    "dx_p",
    "dy_p",
    "dphi_p",
    "dphi_c",
    "dphi_b",
    "x_b",
    "y_b",
    "vx_b",
    "vy_b",
    "v_b",
    "v_p",
    "theta_b",
    "theta_p",
    "alpha_b",
    "alpha_p",
    "tension",
)
#: the columns of a spatial run (MODEL.md §11.5), in that order: §7's first eleven meanings,
#: then the out-of-plane coordinates, the axes e_p, e_c (the riser's direction), e_b and the
#: angular velocities, all in world axes
SPATIAL_COLUMNS: tuple[str, ...] = (
    "t",
    "x_p",
    "y_p",
    "x_b",
    "y_b",
    "vx_b",
    "vy_b",
    "v_b",
    "v_p",
    "tension",
    "riser_length",
    "phi_p",
    "phi_c",
    "phi_b",
    "alpha_p",
    "alpha_b",
    "z_p",
    "z_b",
    "vx_p",
    "vy_p",
    "vz_p",
    "vz_b",
    *(f"e{axis}_{body}" for body in ("p", "c", "b") for axis in "xyz"),
    *(f"omega_{axis}_{body}" for body in ("p", "b") for axis in "xyz"),
)
#: a spatial run's attitude columns (the planar :data:`ATTITUDE_COLUMNS`' counterpart)
SPATIAL_ATTITUDE_COLUMNS = tuple(
    c for c in SPATIAL_COLUMNS if c.startswith(("phi_", "alpha_", "e", "omega_"))
)
ATTITUDE_COLUMNS = ("phi_p", "phi_c", "phi_b", "dphi_p", "dphi_c", "dphi_b", "alpha_b", "alpha_p")
#: the extra columns of MODEL.md §10: the riser's length d and its rate (every backend with a
#: riser), the wind at P's CM (with [wind])
EXTENSION_COLUMNS = ("riser_length", "riser_rate", "wind_x", "wind_y")

UNITS = {
    "t": "s",
    "x_p": "m",
    "y_p": "m",
    "x_b": "m",
    "y_b": "m",
    "dx_p": "m/s",
    "dy_p": "m/s",
    "vx_b": "m/s",
    "vy_b": "m/s",
    "v_b": "m/s",
    "v_p": "m/s",
    "tension": "N",
    **{c: "rad" for c in ("phi_p", "phi_c", "phi_b", "theta_b", "theta_p", "alpha_b", "alpha_p")},
    **{c: "rad/s" for c in ("dphi_p", "dphi_c", "dphi_b")},
    "energy": "J",
    "work": "J",
    "energy_residual": "J",
    "riser_drift": "m",
    "transverse_force": "N",
    "riser_length": "m",
    "riser_rate": "m/s",
    "wind_x": "m/s",
    "wind_y": "m/s",
    "wind_z": "m/s",
    **{c: "m" for c in ("z_p", "z_b")},
    **{c: "m/s" for c in ("vx_p", "vy_p", "vz_p", "vz_b")},
    **{f"e{a}_{b}": "1" for b in ("p", "c", "b") for a in "xyz"},
    **{f"omega_{a}_{b}": "rad/s" for b in ("p", "b") for a in "xyz"},
}


def base_columns(names, meta: Mapping[str, Any] | None = None) -> tuple[str, ...]:
    """The fixed columns of a table: :data:`SPATIAL_COLUMNS` for a spatial run (its JSON says
    ``"model": "spatial"``, or, read without one, it has every spatial column and none of
    §7's planar-only ones), else :data:`COLUMNS`."""
    model = (meta or {}).get("model")
    if model is not None:
        return SPATIAL_COLUMNS if model == "spatial" else COLUMNS
    names = set(names)
    if set(SPATIAL_COLUMNS) <= names and "dx_p" not in names:
        return SPATIAL_COLUMNS
    return COLUMNS


class Trajectory:
    """Samples (columns by name, :data:`COLUMNS` first, or :data:`SPATIAL_COLUMNS` for a
    spatial run: :func:`base_columns`) plus metadata.

    ``data`` is given as a DataFrame or as a mapping of column names to arrays (what a run
    builds: its samples need no pandas until a reader asks for :attr:`data`, the DataFrame,
    which is then made once).  Columns are read with ``trajectory["x_b"]``, the CSV is
    written by :meth:`to_csv` without pandas, so that ``crosscheck run`` imports none.

    ``meta`` holds at least: backend, engine (the engine and its version), settings,
    wall_time, prepare_time, events, invariants, warnings, scenario (name, source, digest),
    capabilities, status: what the JSON record holds.  Read the events and the invariants
    through :attr:`events` and :attr:`invariants`.

    Parameters
    ----------
    data : pandas.DataFrame or mapping of str to array
        The samples, one column per channel; the channels of docs/model.md §7 (or §12 for a
        spatial run) must all be there, and come first in that order.
    meta : dict, optional
        The run's record.

    Raises
    ------
    TrajectoryError
        When a channel is missing or the columns differ in length.
    """

    __slots__ = ("_columns", "_frame", "meta")

    def __init__(self, data: pd.DataFrame | Mapping[str, Any], meta: dict[str, Any] | None = None):
        if isinstance(data, Mapping):
            names = [str(c) for c in data]
        else:
            names = [str(c) for c in data.columns]
        fixed = base_columns(names, meta)
        missing = [c for c in fixed if c not in names]
        if missing:
            raise TrajectoryError(f"trajectory lacks columns: {', '.join(missing)}")
        order = list(fixed) + [c for c in names if c not in fixed]
        if isinstance(data, Mapping):
            columns = {c: np.asarray(data[c]) for c in order}
            if len({len(v) for v in columns.values()}) > 1:
                raise TrajectoryError("trajectory columns differ in length")
            frame = None
        else:
            columns = None
            frame = data if names == order else data[order]
        object.__setattr__(self, "_columns", columns)
        object.__setattr__(self, "_frame", frame)
        object.__setattr__(self, "meta", {} if meta is None else meta)

    def __setattr__(self, name, value):
        raise AttributeError(f"a Trajectory is immutable: cannot set {name!r}")

    def __reduce__(self):  # pickled to and from worker processes: through __init__
        data = self._frame if self._frame is not None else self._columns
        return (type(self), (data, self.meta))

    def __repr__(self) -> str:
        return f"Trajectory({self.backend!r}, {len(self)} samples)"

    # -- access
    @property
    def data(self) -> pd.DataFrame:
        """The samples as a DataFrame (made on first use from the columns a run gave)."""
        if self._frame is None:
            import pandas as pd

            object.__setattr__(self, "_frame", pd.DataFrame(self._columns, copy=False))
        return self._frame

    @property
    def columns(self) -> list[str]:
        """The column names, :data:`COLUMNS` first."""
        if self._frame is not None:
            return [str(c) for c in self._frame.columns]
        return list(self._columns)

    def __getitem__(self, column: str) -> np.ndarray:
        if self._frame is not None:
            return self._frame[column].to_numpy()
        return self._columns[column]

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    @property
    def backend(self) -> str:
        return str(self.meta.get("backend", "?"))

    @property
    def events(self) -> Mapping[str, Any]:
        """The run's events by name (``deployment``, ``stop``, ``peak_tension``, the load
        events, ``riser_switches``, ...; docs/model.md §8), each a record of its time and
        state; empty for a table read without its JSON.  A read-only view of
        ``meta["events"]``, which stays what the JSON holds."""
        return MappingProxyType(self.meta.get("events") or {})

    @property
    def invariants(self) -> Mapping[str, float]:
        """The run's invariant checks by name (``energy_residual_max_J``,
        ``riser_drift_max_m``, ...); a read-only view of ``meta["invariants"]``."""
        return MappingProxyType(self.meta.get("invariants") or {})

    @property
    def model(self) -> str:
        """ "spatial" or "planar": which fixed columns the table has (:func:`base_columns`)."""
        return "spatial" if base_columns(self.columns, self.meta) is SPATIAL_COLUMNS else "planar"

    @property
    def extras(self) -> list[str]:
        fixed = base_columns(self.columns, self.meta)
        return [c for c in self.columns if c not in fixed]

    def __len__(self) -> int:
        return len(self["t"])

    def on_grid(self, step: float | None = None) -> Trajectory:
        """The rows on the output grid only: deployment + k·``step`` (default: the JSON's
        ``output.output_step``, else the most common step) and the stop, without the rows the
        table holds at events and over the opening (docs/model.md §7).  For comparing two
        tables row by row.

        Parameters
        ----------
        step : float, optional
            The output grid's step, s.

        Returns
        -------
        Trajectory
            The rows on the grid (this trajectory itself when it has no others).
        """
        t = np.asarray(self["t"], dtype=float)
        if len(t) < 3:
            return self
        if step is None:
            step = (self.meta.get("output") or {}).get("output_step")
        if step is None:
            step = float(np.median(np.diff(t)))
        k = (t - t[0]) / step
        index = np.round(k)
        off = np.abs(k - index)
        near = np.flatnonzero(off <= GRID_MATCH * 100)
        # one row per grid time, the closest: an event a few ns after a grid time (a riser
        # that is taut 2e-8 s after deployment) is no second row of that time
        near = near[np.lexsort((off[near], index[near]))]
        first = np.r_[True, index[near][1:] != index[near][:-1]]
        keep = np.zeros(len(t), dtype=bool)
        keep[near[first]] = True
        keep[-1] = True
        if keep.all():
            return self
        return Trajectory(data=self.data.loc[keep].reset_index(drop=True), meta=self.meta)

    # -- export
    def to_frame(self) -> pd.DataFrame:
        """The samples as a new pandas DataFrame (a copy: changing it changes no run).

        Returns
        -------
        pandas.DataFrame
            One column per channel, one row per sample.
        """
        return self.data.copy()

    def to_csv(self, path: str | Path) -> Path:
        """Write the samples as CSV (atomically), full float precision (``%.17g``, as pandas'
        ``to_csv(float_format="%.17g")`` writes them, NaN as an empty field); the times on the
        output grid as its decimals (``61.01``, not ``61.009999999999998``:
        :func:`time_strings`).

        Parameters
        ----------
        path : str or pathlib.Path
            The file to write.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = Path(path)
        atomic_write_text(path, csv_text(self))
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write the samples as Parquet (atomically).

        Parameters
        ----------
        path : str or pathlib.Path
            The file to write.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        self.data.to_parquet(tmp, index=False)
        os.replace(tmp, path)
        return path

    def to_json(self, path: str | Path) -> Path:
        """Write the metadata as JSON (atomically).

        Parameters
        ----------
        path : str or pathlib.Path
            The file to write.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = Path(path)
        atomic_write_text(path, json.dumps(to_jsonable(self.meta), indent=2) + "\n")
        return path

    @classmethod
    def from_csv(cls, path: str | Path, meta: dict[str, Any] | None = None) -> Trajectory:
        """Read a trajectory CSV; the metadata come from the sidecar ``.json`` when present.

        Parameters
        ----------
        path : str or pathlib.Path
            A CSV that ``crosscheck run`` (or :meth:`to_csv`) wrote.
        meta : dict, optional
            The metadata, instead of the sidecar's.

        Returns
        -------
        Trajectory
            The samples and their metadata.

        Raises
        ------
        TrajectoryError
            When the file cannot be read as CSV or lacks a channel.
        """
        import pandas as pd

        path = Path(path)
        try:
            data = pd.read_csv(path)
        except (
            OSError,
            pd.errors.ParserError,
            pd.errors.EmptyDataError,
            UnicodeDecodeError,
        ) as exc:
            raise TrajectoryError(f"{path}: cannot be read as CSV ({exc})") from None
        if meta is None:
            side = path.with_suffix(".json")
            meta = json.loads(side.read_text()) if side.exists() else {}
        return cls(data=data, meta=meta)


def _field_strings(values: np.ndarray) -> list[str]:
    """One column's CSV fields, as pandas writes them with ``float_format="%.17g"``."""
    kind = values.dtype.kind
    if kind == "f":
        return ["" if v != v else f"{v:.17g}" for v in values.tolist()]
    if kind in "iub":
        return [str(v) for v in values.tolist()]
    return ["" if v is None or (isinstance(v, float) and v != v) else str(v) for v in values]


def csv_text(trajectory: Trajectory) -> str:
    """The CSV of ``trajectory``'s samples (a header line, then one line per sample), with
    the csv module's minimal quoting (pandas' default)."""
    import csv
    import io

    names = trajectory.columns
    fields = []
    for name in names:
        values = trajectory[name]
        if name == "t" and len(values):
            step = (trajectory.meta.get("output") or {}).get("output_step")
            fields.append(time_strings(np.asarray(values, dtype=float), step))
        else:
            fields.append(_field_strings(np.asarray(values)))
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    writer.writerows(zip(*fields, strict=True))
    return out.getvalue()


#: a time is on the output grid when it is this close to its rounded value, relative to the
#: step (the grid's round-off is ~1e-14 s; an event's time is off it by a visible fraction)
GRID_MATCH = 1e-7


def time_strings(t: np.ndarray, step: float | None = None) -> list[str]:
    """The times ``t`` (s) as written in a CSV: those on the output grid (the first time plus
    multiples of ``step``, the JSON's ``output.output_step``; without it the most common step)
    with the grid's decimals, the others (an event's, the stop's, the resolved rows over the
    opening) in the shortest form that reads back as the same float.

    The grid's times carry the round-off of ``t0 + k·h`` (``61.009999999999998``); written
    with the decimals of ``t0`` and ``h`` they read back within 1e-7 of a step of the value
    computed, far inside any tolerance that compares curves.
    """
    t = np.asarray(t, dtype=float)
    exact = [repr(float(x)) for x in t]
    steps = np.diff(t)
    steps = steps[steps > 0]
    if not steps.size or not np.isfinite(t).all():
        return exact
    h = float(step) if step else float(np.median(steps))
    for digits in range(13):
        if all(abs(round(v, digits) - v) <= GRID_MATCH * h for v in (h, float(t[0]))):
            break
    else:
        return exact  # a grid whose step or start has no short decimal form
    rounded = np.round(t, digits)
    on = np.abs(t - rounded) <= GRID_MATCH * h
    return [f"{r:.{digits}f}" if o else e for r, o, e in zip(rounded, on, exact, strict=True)]
