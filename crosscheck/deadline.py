"""A deadline for long computations: ``crosscheck run --timeout`` and a sweep case's limit.

:func:`limit` sets it for the code inside a ``with`` block; long loops (the integrator's
chunks, the Exudyn and pymunk step loops) call :func:`check`, which raises a one-line
:class:`~crosscheck.errors.BackendError` once it has passed.  Without a limit ``check`` costs
one comparison.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator

from .errors import BackendError

_deadline = math.inf
_seconds = math.inf


@contextlib.contextmanager
def limit(seconds: float | None) -> Iterator[None]:
    """Within the block, :func:`check` fails once ``seconds`` have passed (None: no limit)."""
    global _deadline, _seconds
    saved = _deadline, _seconds
    if seconds is not None:
        _seconds = seconds
        _deadline = min(_deadline, time.monotonic() + seconds)
    try:
        yield
    finally:
        _deadline, _seconds = saved


def check() -> None:
    """Raise :class:`BackendError` when the current deadline has passed."""
    if _deadline != math.inf and time.monotonic() > _deadline:
        raise BackendError(f"did not finish within the time limit of {_seconds:g} s")
