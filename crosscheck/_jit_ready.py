"""Imported by the worker processes' server only (:mod:`crosscheck.processes`): numba's CPU
target, initialized there once.

numba builds its typing and target contexts (and imports its implementations of strings,
arrays and ``np.linalg``) the first time a compiled function is called or loaded from the
cache in a process: about 0.3 s of CPU.  Done in the server, every worker forked from it
inherits them, and a report's or a sweep's worker starts computing at once.  No function is
compiled here and no thread is started, so forking stays safe.
"""

from __future__ import annotations

from numba.core.registry import cpu_target

cpu_target.typing_context.refresh()
cpu_target.target_context.refresh()
