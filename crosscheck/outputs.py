"""Output directories: checked before anything runs, written without losing a user's file.

The rules every command that writes follows (``run``, ``report``):

- ``--out`` is created and probed for writing before any computation, so that a read-only
  or unusable directory is a one-line :class:`~crosscheck.errors.UsageError`, not a
  traceback after minutes of work;
- a file name the command is about to write that exists as a directory (or anything but a
  regular file) is refused the same way;
- a write that fails later (a full disk) is one :class:`~crosscheck.errors.OutputError`
  line naming the file;
- a command deletes or replaces only files it wrote itself, as its own records say;
- every file is written whole or not at all (:func:`atomic_write_text`), and what goes into
  a JSON record is made plain first (:func:`to_jsonable`).
"""

from __future__ import annotations

import errno
import math
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError, UsageError

#: a tag or file stem a user may give: letters, digits, _, - and ., not starting with a dot
PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def prepare_dir(path: Path, option: str = "--out") -> Path:
    """Create ``path`` (and its parents) and check that files can be created in it.

    UsageError, naming ``option`` and the path, when it is not a directory, cannot be
    created or is not writable.
    """
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot be created ({_reason(exc)})") from None
    check_writable(path, option)
    return path


def check_writable(path: Path, option: str = "--out") -> None:
    """UsageError when no file can be created in the directory ``path``.

    A probe file is created and removed again: permissions, a read-only file system and a
    quota all show up here (``os.access`` misses the last two).
    """
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".crosscheck-probe-", suffix=".tmp")
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot be written ({_reason(exc)})") from None
    os.close(fd)
    os.unlink(probe)


def refuse_non_files(paths, option: str = "--out") -> None:
    """UsageError when one of ``paths`` exists but is not a regular file (a directory, a
    socket, ...): writing it would fail, and replacing it would delete what it holds."""
    for p in paths:
        if (p.exists() or p.is_symlink()) and not p.is_file():
            kind = "a directory" if p.is_dir() else "not a regular file"
            raise UsageError(f"{option}: {p} is {kind}; refusing to replace it")


@contextmanager
def writing(what: Path | str) -> Iterator[None]:
    """Turn an OSError inside the block into one :class:`OutputError` line about ``what``."""
    try:
        yield
    except OSError as exc:
        hint = " (the disk is full)" if exc.errno == errno.ENOSPC else ""
        raise OutputError(f"cannot write {what}: {_reason(exc)}{hint}") from None


# ----------------------------------------------------------------------------- run records
RUN_SUFFIXES = (".csv", ".json", ".parquet")


def run_stem(backend: str, tag: str | None) -> str:
    """The file stem of a run's outputs: ``NAME`` or ``NAME-TAG``."""
    return backend if tag is None else f"{backend}-{tag}"


def check_tag(tag: str | None) -> str | None:
    """UsageError unless ``tag`` is None or a plain name (it becomes part of file names)."""
    if tag is not None and not PLAIN_NAME.fullmatch(tag):
        raise UsageError(
            f"--tag {tag!r}: must be a plain name (letters, digits, _, - and ., not starting "
            "with a dot, at most 100 characters): it is part of the file names"
        )
    return tag


def earlier_run_files(out: Path, stem: str, backend: str) -> set[str] | None:
    """The files an earlier ``crosscheck run`` recorded in ``out/STEM.json``.

    None when there is no such record; an empty set when ``STEM.json`` exists but is not a
    run record of ``backend`` (then nothing beside it is known to be crosscheck's, not even
    the JSON).  Only names ``STEM.csv``, ``STEM.json`` and ``STEM.parquet`` are ever
    returned, whatever the record says.  A record written before runs listed their files
    (no ``outputs`` key) vouches for the names that version wrote: the JSON, and the CSV and
    Parquet of a successful run.
    """
    import json

    record = out / f"{stem}.json"
    if not record.is_file():
        return None
    try:
        doc = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set()
    if not (
        isinstance(doc, dict)
        and doc.get("backend") == backend
        and doc.get("status") in ("ok", "failed")
        and isinstance(doc.get("scenario"), dict)
    ):
        return set()
    ours = {stem + s for s in RUN_SUFFIXES}
    listed = doc.get("outputs")
    if isinstance(listed, list):
        return {n for n in listed if isinstance(n, str) and n in ours} | {record.name}
    if stem != backend:  # tags came with the records: an untagged name is a hand-made file
        return set()
    if doc["status"] == "ok":
        return ours
    return {record.name}


def remove_own(out: Path, names) -> None:
    """Delete the regular files ``out/NAME`` of ``names`` (files this command wrote)."""
    for name in names:
        path = out / name
        if path.is_file() and not path.is_symlink():
            with writing(path):
                path.unlink()


@dataclass(frozen=True)
class RunFiles:
    """The files of one ``crosscheck run``, ``DIR/STEM.csv``, ``.json`` (the record that
    vouches for the others, written last) and ``.parquet``, and the policy that guards them.

    :meth:`plan` checks everything before anything is computed: the directory can be
    written, no name is a directory, and no file the run would replace is one that no
    earlier run of crosscheck wrote (its record says which it wrote), unless ``force``.
    :meth:`write` writes the run's files and removes the earlier run's leftovers;
    :meth:`write_failed` removes the earlier run's tables and leaves a ``status: failed``
    record, so that no plausible-looking table outlives a failed run.
    """

    out: Path
    stem: str
    own: frozenset[str]  # names an earlier run of this stem wrote (empty: none known)
    parquet: bool

    @classmethod
    def plan(
        cls, out: Path, backend: str, tag: str | None, *, parquet: bool, force: bool
    ) -> RunFiles:
        """The files of a run of ``backend`` (tagged ``tag``) into ``out``; UsageError for a
        directory that cannot be written or a file that must not be replaced."""
        tag = check_tag(tag)
        out = prepare_dir(out)
        stem = run_stem(backend, tag)
        files = cls(out, stem, frozenset(earlier_run_files(out, stem, backend) or ()), parquet)
        refuse_non_files(files.path(s) for s in RUN_SUFFIXES)
        if not force:
            for path in files.wanted:
                if path.exists() and path.name not in files.own:
                    raise UsageError(
                        f"--out {out}: {path.name} exists and no earlier crosscheck run wrote "
                        f"it (no {files.json.name} record of it); refusing to replace it: "
                        "choose another --out or --tag, or give --force"
                    )
        return files

    def path(self, suffix: str) -> Path:
        return self.out / f"{self.stem}{suffix}"

    @property
    def csv(self) -> Path:
        return self.path(".csv")

    @property
    def json(self) -> Path:
        return self.path(".json")

    @property
    def wanted(self) -> list[Path]:
        """The files a successful run writes, the JSON record among them."""
        return [self.csv, self.json] + ([self.path(".parquet")] if self.parquet else [])

    def write(self, trajectory) -> None:
        """The run's table(s), then its record (the JSON last: it vouches for the others),
        then the removal of what an earlier run wrote and this one did not (a parquet)."""
        trajectory.meta["outputs"] = [p.name for p in self.wanted]
        with writing(self.csv):
            trajectory.to_csv(self.csv)
        if self.parquet:
            with writing(self.path(".parquet")):
                trajectory.to_parquet(self.path(".parquet"))
        with writing(self.json):
            trajectory.to_json(self.json)
        remove_own(self.out, self.own - {p.name for p in self.wanted})

    def write_failed(self, record: dict[str, Any]) -> None:
        """Remove the earlier run's tables and write ``record`` (a failed run's) as the JSON."""
        import json

        remove_own(self.out, self.own - {self.json.name})
        record = {**record, "outputs": [self.json.name]}
        with writing(self.json):
            atomic_write_text(self.json, json.dumps(to_jsonable(record), indent=2) + "\n")


# ----------------------------------------------------------------------------- writing
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(path: Path) -> None:
    """Remove the temporary files an earlier, killed write of ``path`` left behind.

    Only our own: hidden siblings named ``.NAME.<pid>.<random>.tmp`` whose process is gone.
    """
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        parts = tmp.name[len(path.name) + 2 :].split(".")
        if len(parts) == 3 and parts[0].isdigit() and not _pid_alive(int(parts[0])):
            tmp.unlink(missing_ok=True)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write a text file so that no half-written file is ever left behind: into a hidden
    temporary sibling first, then renamed over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp"
    )
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are for people and servers to read
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def to_jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays made plain and non-finite floats made None
    (NaN → null), for JSON; dict keys become strings."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
