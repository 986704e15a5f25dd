"""One command at a time in a directory: the lock a writing command holds for its lifetime.

Every command that writes a directory (``sweep``, a Monte Carlo study, ``report``,
``regress --update``, ``run``) holds, from its entry to its end, an exclusive
:func:`fcntl.flock` on a hidden file inside it, ``.crosscheck.lock`` (``run``:
``.crosscheck-NAME.lock``, one per output name, so that runs of other backends or tags into
the same directory still run side by side).  A second command into a held directory is
refused in one line that names the holder, its pid and command line, which the holder wrote
into the file (:class:`DirectoryInUse`, a usage mistake: exit 2).

Why ``flock`` and not a file that holds a pid: the kernel releases the lock when the
holder's last descriptor of the file closes, so a holder killed with ``kill -9`` (or a
crashed machine's) leaves a file that nobody holds, which the next command simply takes
over.  No pid is compared, so a pid reused by an unrelated process since then is never
taken for the holder, and there is no start time to read.  The file is opened close-on-exec
and the workers are forked from a server that never had it open (:mod:`crosscheck.
processes`) or spawned, so no worker keeps a dead command's lock.

The holder removes the file at its end (and the directory too when it created it and the
command left it empty), so a normal end leaves nothing behind; a report ignores lock files
when it asks whether a directory is empty (:func:`is_lock_file`), and lists none in its
manifest.  A directory on a file system without ``flock`` is written without a lock.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path

from .errors import UsageError

__all__ = ["LOCK_NAME", "DirectoryInUse", "hold", "holder_of", "is_lock_file"]

LOCK_NAME = ".crosscheck.lock"
_LOCK = re.compile(r"\.crosscheck(?:-[A-Za-z0-9_.+-]+)?\.lock")
_RETRIES = 20  # a holder that ended between our open and our flock removed the file: again


class DirectoryInUse(UsageError):
    """Another crosscheck command holds the directory."""


def is_lock_file(name: str) -> bool:
    """True for the name of a lock file of this module (never a user's file)."""
    return bool(_LOCK.fullmatch(name))


def lock_path(directory: Path, name: str | None = None) -> Path:
    return directory / (f".crosscheck-{name}.lock" if name else LOCK_NAME)


def command_line(limit: int = 400) -> str:
    """This process's command line, as a user typed it (shortened to ``limit``)."""
    program = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    if program in ("cli.py", "__main__.py"):  # python -m crosscheck.cli
        program = "crosscheck"
    argv = [program, *sys.argv[1:]]
    text = shlex.join(argv)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def holder_of(path: Path) -> dict:
    """The record a holder wrote into the lock file ``path`` (empty when none yet)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def _describe(record: dict) -> str:
    pid = record.get("pid")
    command = record.get("command")
    if pid is None:
        return "another crosscheck command (it has not written its record yet)"
    return f"pid {pid}" + (f": {command}" if command else "")


def _refuse(directory: Path, path: Path, option: str) -> None:
    raise DirectoryInUse(
        f"{option} {directory}: in use by another crosscheck command "
        f"({_describe(holder_of(path))}); wait for it to end, or choose another {option}"
    )


def _acquire(path: Path, directory: Path, option: str) -> int | None:
    """The descriptor of ``path``, locked; None where no lock can be taken (see hold)."""
    for _ in range(_RETRIES):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError:
            return None  # unwritable: the command's own check refuses the directory
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            _refuse(directory, path, option)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.ENOLCK, errno.EINVAL, errno.EOPNOTSUPP):
                return None  # a file system without flock
            raise
        try:  # the file we hold must still be the one at the path (not one its holder removed)
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)
    return None  # pragma: no cover  (twenty holders in a row ended under our feet)


@contextlib.contextmanager
def hold(directory: str | Path, name: str | None = None, option: str = "--out") -> Iterator[None]:
    """Hold ``directory`` (created when absent) for the ``with`` block, or refuse it
    (:class:`DirectoryInUse`) when another command holds it.

    ``name``: a lock of one output name (``run``) instead of the whole directory.  A path
    that is not a directory, or cannot be created or written, is not locked: the command's
    own checks refuse it in their words.
    """
    directory = Path(directory)
    created = False
    if not directory.exists() and not directory.is_symlink():
        try:
            directory.mkdir(parents=True)
            created = True
        except OSError:
            pass
    path = lock_path(directory, name)
    fd = _acquire(path, directory, option) if directory.is_dir() else None
    if fd is not None:
        record = {"pid": os.getpid(), "command": command_line()}
        try:
            os.ftruncate(fd, 0)
            os.write(fd, (json.dumps(record) + "\n").encode())
        except OSError:  # a full disk: the lock holds all the same, without its record
            pass
    try:
        yield
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                path.unlink()  # before the lock goes: a waiting command then retries
            os.close(fd)
        if created:
            with contextlib.suppress(OSError):
                directory.rmdir()  # only when the command left it empty
