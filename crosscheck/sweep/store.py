"""Sweep results on disk, written as cases finish.

Layout of a sweep directory::

    DIR/sweep.json        the sweep's identity (scenario, design, metrics) and its digest,
                          its sessions, and the files the sweep wrote (with their SHA-256)
    DIR/design.parquet    the cases (case id, role, varied, one column per parameter)
    DIR/parts/part-*.parquet
                          one small file per finished chunk: append-only, each written to a
                          hidden temporary file and renamed into place, so a killed sweep
                          leaves only whole parts; each carries the sweep's digest
    DIR/results.parquet   the parts consolidated: one row per (case, backend), sorted
    DIR/results.csv       the same table as text, for a spreadsheet or a script
    DIR/summary.html, DIR/indices.csv, DIR/plots/*.png
                          the summary (:mod:`.summary`)
    DIR/statistics.csv, DIR/agreement.csv, DIR/correlations.csv, DIR/convergence.csv
                          a Monte Carlo study's statistics (:mod:`.montecarlo.statistics`)

``--resume`` reads the parts, skips every (case, backend) pair already there (failed ones
too: a failure is a result) and refuses a directory that holds a different sweep.

What a sweep never does: overwrite a file it did not write.  Before anything runs,
:meth:`SweepStore.check` refuses a directory where one of the sweep's output names (or a
file under ``plots/``) exists without being recorded in ``sweep.json`` as written by a sweep
and unchanged since; a part that carries another sweep's digest (or none); and a corrupt
part or ``sweep.json``.  Files of other names in the directory are left alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import OutputError, StoreError
from ..outputs import atomic_write_text, to_jsonable

__all__ = [
    "SweepStore",
    "StoreError",
    "SweepWriteError",
    "RESULT_TAIL",
    "OUTPUT_FILES",
    "identity_digest",
]

RESULT_TAIL = ("status", "error", "warnings", "wall_time", "worker")
#: the files a sweep writes at the top of its directory (besides sweep.json, parts/, plots/)
OUTPUT_FILES = (
    "design.parquet",
    "results.parquet",
    "results.csv",
    "summary.html",
    "indices.csv",
    "statistics.csv",
    "agreement.csv",
    "correlations.csv",
    "convergence.csv",
)
PART_KEY = b"crosscheck_sweep"  # parquet key-value metadata: the sweep's digest


def identity_digest(identity: dict[str, Any]) -> str:
    """A short stable hash of a sweep's identity; every part of the sweep carries it."""
    text = json.dumps(to_jsonable(identity), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_parquet(frame: pd.DataFrame, path: Path, digest: str | None = None) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if digest is not None:
            table = table.replace_schema_metadata(
                {**(table.schema.metadata or {}), PART_KEY: digest.encode()}
            )
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise SweepWriteError(path, exc) from None
    finally:
        tmp.unlink(missing_ok=True)


class SweepWriteError(OutputError):
    """A sweep's file that cannot be written (a full disk, say): one line; what was written
    stays.  ``reason`` is the system's word for it."""

    def __init__(self, path: str | Path, exc: OSError):
        self.reason = exc.strerror or str(exc)
        super().__init__(
            f"cannot write {path} ({self.reason}); the finished cases are kept, "
            "free the space and continue with --resume"
        )


def _part_digest(path: Path) -> str | None:
    """The sweep digest a part carries (None: none); StoreError if it cannot be read."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise StoreError(_corrupt_part(path, exc)) from None
    value = metadata.get(PART_KEY)
    return value.decode(errors="replace") if value is not None else None


def _corrupt_part(path: Path, exc: BaseException) -> str:
    reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:120]
    return (
        f"{path}: corrupt or truncated sweep part ({reason}); move it out of the directory "
        "and --resume recomputes its cases"
    )


class SweepStore:
    """The files of one sweep directory (see the module docstring)."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        self.parts = self.dir / "parts"
        self.plots = self.dir / "plots"
        self.manifest_path = self.dir / "sweep.json"
        self.results_path = self.dir / "results.parquet"
        self.csv_path = self.dir / "results.csv"
        self.design_path = self.dir / "design.parquet"
        self.digest: str | None = None  # of the sweep opened, which its parts carry
        self._seq = 0
        self._read: dict[Path, pd.DataFrame] = {}  # parts read so far: they never change

    # ------------------------------------------------------------------ identity
    def manifest(self) -> dict[str, Any] | None:
        """The parsed ``sweep.json`` (None when absent); StoreError when corrupt."""
        try:
            text = self.manifest_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            raise StoreError(f"{self.manifest_path}: cannot be read ({exc})") from None
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            data = exc
        if not isinstance(data, dict) or not isinstance(data.get("identity", {}), dict):
            raise StoreError(
                f"{self.manifest_path}: corrupt sweep manifest; move it out of the directory "
                "and --resume continues from the parts that carry this sweep's digest"
            )
        return data

    def _check_directory(self) -> None:
        if self.dir.exists() and not self.dir.is_dir():
            raise StoreError(f"--out {self.dir}: is a file, not a directory")
        for sub in (self.parts, self.plots):
            if sub.exists() and not sub.is_dir():
                raise StoreError(f"{sub}: is a file where the sweep keeps a directory")

    def part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []

    def _foreign_files(self, old: dict[str, Any] | None) -> list[Path]:
        """Existing files the sweep would write that no sweep recorded (or that changed)."""
        recorded = (old or {}).get("files", {})
        candidates = [self.dir / name for name in OUTPUT_FILES]
        if self.plots.is_dir():
            candidates += sorted(p for p in self.plots.rglob("*") if not p.is_dir())
        foreign = []
        for path in candidates:
            if not path.exists() and not path.is_symlink():
                continue
            rel = path.relative_to(self.dir).as_posix()
            if path.is_symlink() or not path.is_file() or recorded.get(rel) != _sha256(path):
                foreign.append(path)
        return foreign

    def check(self, identity: dict[str, Any], resume: bool) -> dict[str, Any] | None:
        """Refuse a directory that holds another sweep (or any sweep's parts, without
        ``resume``), corrupt sweep files, or files the sweep did not write under the names
        it writes; returns the old manifest."""
        self._check_directory()
        old = self.manifest()
        digest = identity_digest(identity)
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
        parts = self.part_files()
        for path in parts:
            carried = _part_digest(path)
            if carried != digest:
                raise StoreError(
                    f"{path}: a part of another sweep (digest {carried or 'none'}; this "
                    f"sweep's is {digest}): choose another --out"
                )
        if parts and not resume:
            raise StoreError(
                f"{self.dir} holds a sweep already: pass --resume to continue it, or choose "
                "another --out"
            )
        foreign = self._foreign_files(old)
        if foreign:
            shown = ", ".join(p.relative_to(self.dir).as_posix() for p in foreign[:3])
            more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
            raise StoreError(
                f"--out {self.dir}: {shown}{more} not written by a sweep there (or changed "
                "since), and the sweep would overwrite it: move it away or choose another --out"
            )
        return old

    def open(
        self, identity: dict[str, Any], design: pd.DataFrame, backends: list[str], resume: bool
    ) -> None:
        """Prepare the directory for a sweep of ``identity`` (checked as by :meth:`check`)."""
        old = self.check(identity, resume)
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(
                f"--out {self.dir}: cannot be created ({exc.strerror or exc})"
            ) from None
        same = bool(old) and resume
        files = {
            rel: digest
            for rel, digest in ((old or {}).get("files") or {}).items()
            if (self.dir / rel).is_file()
        }
        self.digest = identity_digest(identity)
        self._read.clear()
        manifest = {
            "identity": identity,
            "digest": self.digest,
            "backends": sorted(set(old.get("backends", []) if same else []) | set(backends)),
            "sessions": old.get("sessions", []) if same else [],
            "files": files,
        }
        try:
            self._write_manifest(manifest)
            self.write_design(design)
        except SweepWriteError as exc:  # before any case: the --out is the user's mistake
            raise StoreError(f"--out {self.dir}: cannot be written ({exc.reason})") from None
        self._seq = len(self.part_files())

    def write_design(self, design: pd.DataFrame) -> None:
        """Write the cases (``design.parquet``, atomically) and record the file."""
        _atomic_parquet(design.reset_index(), self.design_path)
        self.record_files([self.design_path])

    def read_design(self) -> pd.DataFrame | None:
        """The stored cases (None when absent); StoreError when unreadable."""
        import pyarrow as pa

        if not self.design_path.is_file():
            return None
        try:
            return pd.read_parquet(self.design_path)
        except (OSError, ValueError, pa.ArrowException) as exc:
            reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:120]
            raise StoreError(
                f"{self.design_path}: corrupt or truncated ({reason}); it holds the study's "
                "draws: restore it, or start the study afresh in another --out"
            ) from None

    def _write_manifest(self, manifest: dict[str, Any]) -> None:
        try:
            atomic_write_text(
                self.manifest_path, json.dumps(to_jsonable(manifest), indent=2) + "\n"
            )
        except OSError as exc:
            raise SweepWriteError(self.manifest_path, exc) from None

    def record_files(self, paths: Iterable[Path]) -> None:
        """Record files the sweep has written (relative path → SHA-256) in ``sweep.json``."""
        manifest = self.manifest() or {}
        files = manifest.setdefault("files", {})
        for path in paths:
            files[Path(path).relative_to(self.dir).as_posix()] = _sha256(Path(path))
        self._write_manifest(manifest)

    def record_entry(self, name: str, value: Any) -> None:
        """Set one top-level entry of ``sweep.json`` (a Monte Carlo study's stop, say)."""
        manifest = self.manifest() or {}
        manifest[name] = value
        self._write_manifest(manifest)

    def record_session(self, session: dict[str, Any]) -> None:
        """Append one session's counts and timing to ``sweep.json``."""
        manifest = self.manifest() or {}
        manifest.setdefault("sessions", []).append(session)
        self._write_manifest(manifest)

    # ------------------------------------------------------------------ results
    def write_part(self, rows: list[dict[str, Any]]) -> Path:
        """Write finished rows as one new part file (atomically), carrying the digest."""
        self._seq += 1
        path = self.parts / f"part-{self._seq:06d}-{uuid.uuid4().hex[:8]}.parquet"
        _atomic_parquet(pd.DataFrame(rows), path, self.digest)
        return path

    def read_parts(self) -> pd.DataFrame:
        """Every finished row so far; a (case, backend) pair appears once (the latest)."""
        import pyarrow as pa

        frames = []
        for path in self.part_files():
            if path not in self._read:  # a part is written once, whole, and never changes
                try:
                    self._read[path] = pd.read_parquet(path)
                except (OSError, ValueError, pa.ArrowException) as exc:
                    raise StoreError(_corrupt_part(path, exc)) from None
            frames.append(self._read[path])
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

    def consolidate(
        self,
        keys: list[str],
        metrics: list[str],
        last_case: int | None = None,
        roles: pd.Series | None = None,
    ) -> pd.DataFrame:
        """Gather the parts into ``results.parquet`` (atomically) and return the table.

        ``last_case``: only the cases up to it (a Monte Carlo study stopped by accuracy keeps
        its later cases in the parts, not in the results).  ``roles``: the design's role of
        each case (indexed by case), written as a column after ``case``.
        """
        data = self.read_parts()
        if last_case is not None and len(data):
            data = data[data["case"].astype(int) <= last_case].reset_index(drop=True)
        head = ["case", "backend"]
        if roles is not None:
            data.insert(1, "role", roles.reindex(data["case"].astype(int)).to_numpy())
            head = ["case", "role", "backend"]
        order = [*head, *keys, *metrics, *RESULT_TAIL]
        for column in order:
            if column not in data.columns:
                data[column] = pd.Series(dtype=float if column in metrics else object)
        data = data[order + [c for c in data.columns if c not in order]]
        _atomic_parquet(data, self.results_path)
        try:
            atomic_write_text(self.csv_path, data.to_csv(index=False))
        except OSError as exc:
            raise SweepWriteError(self.csv_path, exc) from None
        self.record_files([self.results_path, self.csv_path])
        return data
