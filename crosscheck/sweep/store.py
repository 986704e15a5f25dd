"""Sweep results on disk, written as cases finish.

Layout of a sweep directory::

    DIR/sweep.json        the sweep's identity (scenario, design, metrics) and its sessions
    DIR/design.parquet    the cases (case id, role, varied, one column per parameter)
    DIR/parts/part-*.parquet
                          one small file per finished chunk: append-only, each written to a
                          hidden temporary file and renamed into place, so a killed sweep
                          leaves only whole parts
    DIR/results.parquet   the parts consolidated: one row per (case, backend), sorted

``--resume`` reads the parts, skips every (case, backend) pair already there (failed ones
too: a failure is a result) and refuses a directory that holds a different sweep.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

import pandas as pd

from ..trajectory import atomic_write_text, to_jsonable

__all__ = ["SweepStore", "StoreError", "RESULT_TAIL"]

RESULT_TAIL = ("status", "error", "warnings", "wall_time", "worker")


class StoreError(ValueError):
    """A sweep directory that does not fit the requested sweep (a user's mistake)."""


def _atomic_parquet(frame: pd.DataFrame, path: Path) -> None:
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class SweepStore:
    """The files of one sweep directory (see the module docstring)."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        self.parts = self.dir / "parts"
        self.manifest_path = self.dir / "sweep.json"
        self.results_path = self.dir / "results.parquet"
        self.design_path = self.dir / "design.parquet"
        self._seq = 0

    # ------------------------------------------------------------------ identity
    def manifest(self) -> dict[str, Any] | None:
        if not self.manifest_path.exists():
            return None
        return json.loads(self.manifest_path.read_text())

    def check(self, identity: dict[str, Any], resume: bool) -> dict[str, Any] | None:
        """Refuse a directory holding another sweep (or any sweep, without ``resume``);
        returns the old manifest."""
        old = self.manifest()
        has_parts = self.parts.exists() and any(self.parts.glob("part-*.parquet"))
        if old is not None and not resume and has_parts:
            raise StoreError(
                f"{self.dir} holds a sweep already: pass --resume to continue "
                "it, or choose another --out"
            )
        if old is not None and resume:
            wanted = to_jsonable(identity)
            for key, value in wanted.items():
                if old.get("identity", {}).get(key) != value:
                    if key == "cases_digest":
                        raise StoreError(
                            f"--resume: {self.dir} holds a different sweep (its "
                            "cases differ: check --vary, --samples and --seed)"
                        )
                    raise StoreError(
                        f"--resume: {self.dir} holds a different sweep ({key} "
                        f"differs: {old.get('identity', {}).get(key)!r} there, "
                        f"{value!r} now)"
                    )
        return old

    def open(
        self, identity: dict[str, Any], design: pd.DataFrame, backends: list[str], resume: bool
    ) -> None:
        """Prepare the directory for a sweep of ``identity`` (checked as by :meth:`check`)."""
        old = self.check(identity, resume)
        self.parts.mkdir(parents=True, exist_ok=True)
        sessions = old.get("sessions", []) if (old and resume) else []
        known = old.get("backends", []) if (old and resume) else []
        manifest = {
            "identity": identity,
            "backends": sorted(set(known) | set(backends)),
            "sessions": sessions,
        }
        atomic_write_text(self.manifest_path, json.dumps(to_jsonable(manifest), indent=2) + "\n")
        _atomic_parquet(design.reset_index(), self.design_path)
        self._seq = len(list(self.parts.glob("part-*.parquet")))

    def record_session(self, session: dict[str, Any]) -> None:
        """Append one session's counts and timing to ``sweep.json``."""
        manifest = self.manifest() or {}
        manifest.setdefault("sessions", []).append(session)
        atomic_write_text(self.manifest_path, json.dumps(to_jsonable(manifest), indent=2) + "\n")

    # ------------------------------------------------------------------ results
    def write_part(self, rows: list[dict[str, Any]]) -> Path:
        """Write finished rows as one new part file (atomically)."""
        self._seq += 1
        path = self.parts / f"part-{self._seq:06d}-{uuid.uuid4().hex[:8]}.parquet"
        _atomic_parquet(pd.DataFrame(rows), path)
        return path

    def read_parts(self) -> pd.DataFrame:
        """Every finished row so far; a (case, backend) pair appears once (the latest)."""
        files = sorted(self.parts.glob("part-*.parquet")) if self.parts.exists() else []
        frames = [pd.read_parquet(f) for f in files]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame(columns=["case", "backend"])
        data = pd.concat(frames, ignore_index=True)
        data = data.drop_duplicates(["case", "backend"], keep="last")
        return data.sort_values(["case", "backend"], kind="stable").reset_index(drop=True)

    def done(self) -> set[tuple[int, str]]:
        """The (case, backend) pairs already finished."""
        data = self.read_parts()
        return {(int(c), str(b)) for c, b in zip(data["case"], data["backend"], strict=True)}

    def consolidate(self, keys: list[str], metrics: list[str]) -> pd.DataFrame:
        """Gather the parts into ``results.parquet`` (atomically) and return the table."""
        data = self.read_parts()
        order = ["case", "backend", *keys, *metrics, *RESULT_TAIL]
        for column in order:
            if column not in data.columns:
                data[column] = pd.Series(dtype=float if column in metrics else object)
        data = data[order + [c for c in data.columns if c not in order]]
        _atomic_parquet(data, self.results_path)
        return data
