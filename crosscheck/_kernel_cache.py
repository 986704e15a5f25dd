"""Imported by every module that defines a cached numba kernel before it defines one
(:mod:`crosscheck.physics`, which every kernel module imports, and :mod:`crosscheck.integrate`):
it points numba's cache at the directory of this version of the source
(:func:`crosscheck._numba_cache.configure`), once a process.

Not done by ``import crosscheck``, which stays free of numba: a command that computes nothing
(``--version``, ``backends``) never imports it.
"""

from __future__ import annotations

from ._numba_cache import configure

CACHE_DIRECTORY = configure()
