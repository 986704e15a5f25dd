"""Where numba keeps the compiled kernels, and what sympy derives for ``symbolic`` and the
errata check: one directory per version of crosscheck's source.

Numba's own cache checks only the time stamp of the file a cached function is written in,
not of the files it calls into, so an edit to the shared physics could leave a stale kernel
in use.  The directory's name therefore carries a digest of every source file of the package:
any change gives a fresh cache, which the first process compiles and every later one loads.

The same directory keeps what sympy derives (the ``symbolic`` backend's equations, the errata
check's records): :func:`derived_file`, :func:`load_derived` and :func:`store_derived`.

The place, in order: ``$NUMBA_CACHE_DIR/crosscheck-<digest>`` when the user sets
``NUMBA_CACHE_DIR``; else ``__pycache__/numba-<digest>`` inside the installed package when it
can be written; else the user's cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``)
``/crosscheck/numba-<digest>``.  It must be set before any cached kernel is defined, which is
why the modules that define kernels import :mod:`crosscheck._kernel_cache` first.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def source_digest() -> str:
    """A digest of the package's Python sources (names and contents), 16 hex digits; not of
    what the cache holds (``__pycache__``: the modules ``symbolic`` generates are there)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        if "__pycache__" in path.relative_to(PACKAGE).parts:
            continue
        h.update(str(path.relative_to(PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def cache_directory(digest: str | None = None) -> Path:
    """The directory this installation's kernels are cached in (see the module docstring)."""
    digest = digest or source_digest()
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / f"crosscheck-{digest}"
    local = PACKAGE / "__pycache__" / f"numba-{digest}"
    if _writable(local):
        return local
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "crosscheck" / f"numba-{digest}"


def configure() -> Path:
    """Point numba's cache at :func:`cache_directory` (before any kernel is defined).

    Called by :mod:`crosscheck._kernel_cache`, which the modules that define kernels import
    first; not by ``import crosscheck``, so that a command without kernels loads no numba.
    """
    from numba.core import config

    directory = cache_directory()
    config.CACHE_DIR = str(directory)
    return directory


def derived_file(stem: str, sympy_version: str) -> Path:
    """Where sympy's results named ``stem`` are kept for this installation: beside the
    kernels, under the versions of sympy and Python that pickled them."""
    py = f"{sys.version_info[0]}{sys.version_info[1]}"
    return cache_directory() / f"{stem}-sympy{sympy_version}-py{py}.pickle"


def load_derived(path: Path) -> object | None:
    """The object stored at ``path``; None when absent or unreadable (the caller derives it
    again and checks what it got)."""
    try:
        with path.open("rb") as f:
            return pickle.load(f)
    except Exception:  # noqa: BLE001  (absent, truncated, from another sympy: derive again)
        return None


def store_derived(path: Path, value: object) -> None:
    """Write ``value`` to ``path`` atomically; a cache that cannot be written is skipped."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tmp.open("wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
