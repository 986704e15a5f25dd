"""Output directories: checked before anything runs, written without losing a user's file.

The rules every command that writes follows (``run``, ``report``):

- ``--out`` is created and probed for writing before any computation, so that a read-only
  or unusable directory is a one-line :class:`~crosscheck.errors.UsageError`, not a
  traceback after minutes of work;
- a file name the command is about to write that exists as a directory (or anything but a
  regular file) is refused the same way;
- a write that fails later (a full disk) is one :class:`~crosscheck.errors.OutputError`
  line naming the file;
- a command deletes or replaces only files it wrote itself, as its own records say.
"""

from __future__ import annotations

import errno
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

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
