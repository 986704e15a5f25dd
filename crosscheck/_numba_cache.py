"""Where numba keeps the compiled kernels, and what sympy derives for ``symbolic`` and the
errata check: one directory per version of crosscheck's source.

Numba's own cache checks only the time stamp of the file a cached function is written in,
not of the files it calls into, so an edit to the shared physics could leave a stale kernel
in use.  The directory's name therefore carries a digest of every source file of the package:
any change gives a fresh cache, which the first process compiles and every later one loads.

The same directory keeps what sympy derives (the ``symbolic`` backend's equations, the errata
check's records): :func:`derived_file`, :func:`load_derived` and :func:`store_derived`.

The place, in order: ``$NUMBA_CACHE_DIR/crosscheck-<digest>`` when the user sets
``NUMBA_CACHE_DIR``; else the user's cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``)
``/crosscheck/numba-<digest>``; else, where that cannot be written, ``__pycache__/numba-<digest>``
inside the package.  Not inside the package first: a reinstall of the same source
(``uv pip install '.[test]'`` after ``uv pip install .``) replaces the installed package and
its ``__pycache__`` with it, and the checkout's ``crosscheck/`` (which ``python -m pytest``
imports) is another copy of the same source: both must find the kernels the other compiled.

For the same reason the kernels are filed by their module's path *inside the package*
(:class:`_SourceLocator`), not by its absolute path as numba's own locator does (which would
give each copy of the source its own sub-directory): numba still checks each file's content
(its stamp is a hash of the source file) and each function's bytecode.

It must be set before any cached kernel is defined, which is why the modules that define
kernels import :mod:`crosscheck._kernel_cache` first.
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
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    home = base / "crosscheck" / f"numba-{digest}"
    if _writable(home):
        return home
    return PACKAGE / "__pycache__" / f"numba-{digest}"  # no writable home (a build sandbox)


def configure() -> Path:
    """Point numba's cache at :func:`cache_directory` (before any kernel is defined).

    Called by :mod:`crosscheck._kernel_cache`, which the modules that define kernels import
    first; not by ``import crosscheck``, so that a command without kernels loads no numba.
    """
    from numba.core import config

    directory = cache_directory()
    config.CACHE_DIR = str(directory)
    _use_source_locator(directory)
    return directory


def kernel_directory(py_file: str | os.PathLike, root: Path) -> Path | None:
    """Where numba files the kernels of the source file ``py_file`` inside the cache ``root``:
    ``crosscheck/<its package directory>`` for a module of the package, ``generated`` for a
    module written into the cache itself (``symbolic``'s equations); None for any other file
    (numba's own locators then decide)."""
    path = Path(py_file).resolve()
    try:
        return root / "crosscheck" / path.parent.relative_to(PACKAGE)
    except ValueError:
        pass
    try:
        path.relative_to(root.resolve())
    except ValueError:
        return None
    return root / "generated"


def _use_source_locator(root: Path) -> None:
    """Put :class:`_SourceLocator` first among numba's cache locators (once per process)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    impl._locator_classes = [
        _source_locator(root),
        *(c for c in impl._locator_classes if not getattr(c, "crosscheck_locator", False)),
    ]


def _source_locator(root: Path):
    """The locator class for ``root``: numba's source-file-backed locator with the cache
    path of :func:`kernel_directory` (numba's classes are imported here, with numba)."""
    from numba.core.caching import _CacheLocator, _SourceFileBackedLocatorMixin

    class _SourceLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
        """A crosscheck module's kernels, filed by the module's place in the package."""

        crosscheck_locator = True

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(kernel_directory(py_file, root))

        def get_cache_path(self):
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file):
            if not os.path.exists(py_file) or kernel_directory(py_file, root) is None:
                return None
            return super().from_function(py_func, py_file)

    return _SourceLocator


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
