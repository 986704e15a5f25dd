"""Imported by :mod:`crosscheck.integrate` before it defines a kernel, and through it by
:mod:`crosscheck.physics`, which every other kernel module imports first: it points numba's
cache at the directory of this version of the source
(:func:`crosscheck._numba_cache.configure`), once a process.

Not done by ``import crosscheck``, which stays free of numba: a command that computes nothing
(``--version``, ``backends``) never imports it.
"""

from __future__ import annotations

from ._numba_cache import configure

CACHE_DIRECTORY = configure()
