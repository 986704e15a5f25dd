"""The installed distribution's version, in a module of its own: every module that records
it (a run's metadata, a stored reference) imports it from here, not from the package's
``__init__``."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("crosscheck")
except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
    __version__ = "0+unknown"
