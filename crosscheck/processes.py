"""Worker processes, forked from a server that imported crosscheck once.

Every pool of worker processes (a report's backends, a sweep's or a Monte Carlo study's
cases) uses multiprocessing's ``forkserver`` start method.  The first pool of a process
starts the server, a fresh interpreter as with ``spawn``, which imports :data:`CORE` and the
engines the caller names, and then forks each worker from it.  A worker is ready in a few
milliseconds instead of the 1.1 s of CPU that a new interpreter spends importing numpy,
pandas, numba and crosscheck and setting up numba for its first compiled call, and it
inherits nothing of the parent's state: the server is single-threaded and has run nothing
but imports and numba's set-up.

The server's modules and environment are fixed when it starts: a later pool that needs
another engine imports it in its workers, and a variable set in the parent after the first
pool does not reach the later workers.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterable

#: what every worker imports: the backend registry, the tasks of the report and the sweep,
#: and numba's CPU target, initialized (:mod:`crosscheck._jit_ready`)
CORE = (
    "crosscheck.backends",
    "crosscheck.report.runner",
    "crosscheck.sweep.worker",
    "crosscheck._jit_ready",
)


def engines_of(backends: Iterable[str]) -> list[str]:
    """The engine modules of the registered backends among ``backends`` (unknown: none)."""
    from .backends import REGISTRY

    out: list[str] = []
    for name in backends:
        cls = REGISTRY.get(name)
        for module in cls.engine_modules if cls is not None else ():
            if module not in out:
                out.append(module)
    return out


def context(engines: Iterable[str] = ()) -> multiprocessing.context.BaseContext:
    """The start method of every worker pool; ``engines``: modules the server imports too
    (ignored once this process's server runs)."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([*CORE, *engines])
    return ctx
