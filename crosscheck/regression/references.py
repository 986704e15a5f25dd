"""The reference store: ``DIR/<scenario name>/<backend>.csv`` and ``<backend>.json``.

The CSV holds ``t`` (s, the scenario's clock) and the reference channels in SI units
(MODEL.md §7; angles in radians, clockwise φ).  The JSON holds the metadata; only
``channels`` (the list of channels the CSV must hold) is required, so a curve digitised from
a figure can be stored by hand with ``{"channels": ["v_b"]}``.  References written by
``crosscheck regress --update`` also record the scenario's digest (``Scenario.digest()`` of
the scenario as run) and the ``--set`` overrides it was run with (``regress`` refuses other
ones), the backend, its engine version and settings, the crosscheck version, the date and
the output step, which ``regress`` uses again, and the CSV's extent (``rows``,
``t_start``, ``t_end``): a CSV whose row count or first or last time differs from the recorded
one (times to a relative 1e-9) has been truncated or altered and is rejected.  A reference
made by hand (no ``format`` or ``crosscheck_version`` key) need not record its extent; one
written by crosscheck must, so removing those keys does not hide a truncation.

Every problem (missing or unreadable file, malformed JSON, missing columns, non-numeric or
non-finite values, a CSV that does not match its recorded extent) is a
:class:`ReferenceStoreError` with one line naming the file.
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._version import __version__
from ..errors import ReferenceStoreError
from ..outputs import atomic_write_text, to_jsonable
from ..paths import PathError, child
from ..scenario import Scenario
from ..trajectory import Trajectory

FORMAT = 1
FLOAT_FORMAT = "%.12g"  # channels: rounding ≈ 5e-8 m at 10 km, far below any tolerance
EXTENT_TIMES = ("t_start", "t_end")  # with "rows": the CSV's extent, checked when recorded
EXTENT_RTOL = 1e-9  # relative to the recorded span (t is written in full precision)
#: keys only ``regress --update`` writes: a reference with one of them must record its extent
WRITTEN_BY_CROSSCHECK = ("format", "crosscheck_version")


@dataclass(frozen=True)
class Reference:
    """One stored reference curve set: ``frame`` has ``t`` and :attr:`channels`."""

    backend: str
    frame: pd.DataFrame
    meta: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def channels(self) -> list[str]:
        return list(self.meta["channels"])

    @property
    def output_step(self) -> float | None:
        """The output step the reference was written with, s (None if not recorded)."""
        step = self.meta.get("output_step")
        return float(step) if step is not None else None

    @property
    def digest(self) -> str | None:
        return (self.meta.get("scenario") or {}).get("digest")


def scenario_directory(root: str | Path, scenario_name: str) -> Path:
    """``root/<scenario name>``; a name that would lead outside ``root`` is refused."""
    try:
        return child(root, scenario_name, what="scenario name")
    except PathError as exc:
        raise ReferenceStoreError(
            f"{exc}: a reference is stored under its scenario's name"
        ) from None


def _reference_files(root: str | Path, scenario_name: str, backend: str) -> tuple[Path, Path]:
    folder = scenario_directory(root, scenario_name)
    try:
        return (
            child(folder, f"{backend}.csv", what="backend"),
            child(folder, f"{backend}.json", what="backend"),
        )
    except PathError as exc:
        raise ReferenceStoreError(str(exc)) from None


def stored_backends(root: str | Path, scenario_name: str) -> list[str]:
    """The backends that have a reference (a ``.json`` or ``.csv``) for the scenario."""
    folder = scenario_directory(root, scenario_name)
    if not folder.is_dir():
        return []
    return sorted({p.stem for p in folder.iterdir() if p.suffix in (".csv", ".json")})


def read_reference(root: str | Path, scenario_name: str, backend: str) -> Reference:
    """Read and validate one reference; :class:`ReferenceStoreError` on any problem."""
    csv, side = _reference_files(root, scenario_name, backend)
    meta = _read_meta(side, backend)
    frame = _read_frame(csv, meta["channels"])
    _check_extent(csv, frame, meta)
    return Reference(backend=backend, frame=frame, meta=meta, path=csv)


def _read_meta(path: Path, backend: str) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReferenceStoreError(f"{path}: reference metadata not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReferenceStoreError(f"{path}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise ReferenceStoreError(f"{path}: corrupt JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ReferenceStoreError(f"{path}: expected a JSON object")
    channels = meta.get("channels")
    if (
        not isinstance(channels, list)
        or not channels
        or not all(isinstance(c, str) and c and c != "t" for c in channels)
    ):
        raise ReferenceStoreError(
            f"{path}: 'channels' must be a non-empty list of column names other than 't'"
        )
    if meta.get("backend", backend) != backend:
        raise ReferenceStoreError(
            f"{path}: written for backend {meta['backend']!r}, stored as {backend!r}"
        )
    step = meta.get("output_step")
    if step is not None and (
        isinstance(step, bool) or not isinstance(step, int | float) or not step > 0
    ):
        raise ReferenceStoreError(f"{path}: output_step = {step!r}: expected a positive number")
    rows = meta.get("rows")
    if rows is not None and (isinstance(rows, bool) or not isinstance(rows, int) or rows < 2):
        raise ReferenceStoreError(f"{path}: rows = {rows!r}: expected an integer of at least 2")
    for key in EXTENT_TIMES:
        t = meta.get(key)
        if t is not None and (
            isinstance(t, bool) or not isinstance(t, int | float) or not np.isfinite(t)
        ):
            raise ReferenceStoreError(f"{path}: {key} = {t!r}: expected a finite number")
    if any(k in meta for k in WRITTEN_BY_CROSSCHECK):
        missing = [k for k in ("rows", *EXTENT_TIMES) if meta.get(k) is None]
        if missing:
            raise ReferenceStoreError(
                f"{path}: written by crosscheck but without {', '.join(missing)}, so its "
                "CSV cannot be checked for truncation: refused (rewrite it with regress "
                "--update --force)"
            )
    return meta


def _check_extent(path: Path, frame: pd.DataFrame, meta: dict[str, Any]) -> None:
    """Reject a CSV whose row count or time span is not the one its metadata records.

    ``min_overlap`` only measures how much of the reference a run covers; this catches a
    reference that has itself lost rows at either end (or gained some).  Only the keys the
    metadata holds are checked, so a hand-made reference without them is accepted.
    """
    t = frame["t"].to_numpy()
    found = {"rows": len(t), "t_start": float(t[0]), "t_end": float(t[-1])}
    recorded = {k: meta[k] for k in ("rows", *EXTENT_TIMES) if meta.get(k) is not None}
    if not recorded:
        return
    times = [float(recorded.get(k, found[k])) for k in EXTENT_TIMES]
    scale = max(abs(times[1] - times[0]), *map(abs, times))
    tolerance = EXTENT_RTOL * scale
    wrong = [
        k
        for k, v in recorded.items()
        if (v != found[k] if k == "rows" else abs(float(v) - found[k]) > tolerance)
    ]
    if not wrong:
        return

    def extent(values: dict[str, Any]) -> str:
        parts = []
        if "rows" in values:
            parts.append(f"{values['rows']} rows")
        if any(k in values for k in EXTENT_TIMES):
            a, b = (f"{float(values[k]):.6g}" if k in values else "?" for k in EXTENT_TIMES)
            parts.append(f"t = {a} … {b} s")
        return ", ".join(parts)

    raise ReferenceStoreError(
        f"{path}: corrupt CSV (truncated or altered: {extent(found)}; the metadata records "
        f"{extent(recorded)})"
    )


def _read_frame(path: Path, channels: Iterable[str]) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path)
    except FileNotFoundError:
        raise ReferenceStoreError(f"{path}: reference curve not found") from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ReferenceStoreError(f"{path}: corrupt CSV ({str(exc).strip()})") from None
    wanted = ["t", *channels]
    missing = [c for c in wanted if c not in frame.columns]
    if missing:
        raise ReferenceStoreError(
            f"{path}: missing columns: {', '.join(missing)} (the metadata lists them)"
        )
    frame = frame[wanted]
    try:
        values = frame.to_numpy(dtype=float)
    except ValueError:
        raise ReferenceStoreError(f"{path}: corrupt CSV (non-numeric values)") from None
    if values.shape[0] < 2:
        raise ReferenceStoreError(f"{path}: fewer than two rows")
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ReferenceStoreError(
            f"{path}: corrupt CSV (non-finite {wanted[col]} in data row {row + 1})"
        )
    if not np.all(np.diff(values[:, 0]) > 0):
        raise ReferenceStoreError(f"{path}: corrupt CSV ('t' does not increase strictly)")
    return pd.DataFrame(values, columns=wanted)


def write_reference(
    root: str | Path,
    scenario: Scenario,
    trajectory: Trajectory,
    channels: Iterable[str],
    overrides: Iterable[str] = (),
) -> Reference:
    """Write ``trajectory``'s ``channels`` as the reference of its backend on ``scenario``.

    ``scenario`` is the scenario as run (its output step and digest are recorded), with the
    user's ``overrides`` (``--set``, recorded as given: ``regress`` checks them).  Channels
    that are all NaN in the run (a quantity the backend does not model) are left out; a
    channel that is not a column of the run is an error.
    """
    data = trajectory.data
    absent = [c for c in channels if c not in data.columns]
    if absent:
        raise ReferenceStoreError(f"{trajectory.backend}: run has no columns {', '.join(absent)}")
    kept = [c for c in channels if np.isfinite(data[c].to_numpy(dtype=float)).all()]
    if not kept:
        raise ReferenceStoreError(f"{trajectory.backend}: no finite channel to store")
    csv, side = _reference_files(root, scenario.meta.name, trajectory.backend)
    frame = data[["t", *kept]]
    written = frame.copy()
    # t in full (shortest round-trip) precision, so that the exact stop row stays on the grid
    written["t"] = [repr(float(t)) for t in frame["t"]]
    meta = {
        "format": FORMAT,
        "backend": trajectory.backend,
        "scenario": {
            "name": scenario.meta.name,
            "source": scenario.source,
            "digest": scenario.digest(),
            "overrides": list(overrides),
        },
        "engine": trajectory.meta.get("engine"),
        "crosscheck_version": __version__,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "output_step": scenario.simulation.output_step,
        "channels": kept,
        "rows": len(frame),
        "t_start": float(frame["t"].iloc[0]),
        "t_end": float(frame["t"].iloc[-1]),
        "settings": trajectory.meta.get("settings", {}),
        "reached_stop": bool(trajectory.events.get("stop", {}).get("reached_stop_altitude", True)),
    }
    atomic_write_text(csv, written.to_csv(index=False, float_format=FLOAT_FORMAT))
    atomic_write_text(side, json.dumps(to_jsonable(meta), indent=2) + "\n")
    return read_reference(root, scenario.meta.name, trajectory.backend)
