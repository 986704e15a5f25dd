"""Size limits of a sweep, in exact integer arithmetic, each raisable on purpose.

A limit guards against a typo that would ask for a billion cases (or processes) and exhaust
memory before the first case runs; a user who wants more sets the environment variable named
in the error, e.g. ``CROSSCHECK_MAX_CASES=5000000 crosscheck sweep ...``.
"""

from __future__ import annotations

import os

from ..errors import UsageError

__all__ = ["MAX_CASES", "CASES_VARIABLE", "MAX_WORKERS", "WORKERS_VARIABLE", "limit", "too_many"]

MAX_CASES = 1_000_000  # cases of one design, the nominal case included
CASES_VARIABLE = "CROSSCHECK_MAX_CASES"
MAX_WORKERS = 256  # local processes or LocalCluster workers
WORKERS_VARIABLE = "CROSSCHECK_MAX_WORKERS"


def limit(default: int, variable: str) -> int:
    """``default``, or the positive integer the environment variable ``variable`` holds."""
    text = os.environ.get(variable)
    if text is None:
        return default
    text = text.strip()
    if not text.isascii() or not text.isdigit() or len(text) > 18 or int(text) < 1:
        raise UsageError(f"{variable} = {text[:40]!r}: expected a positive integer")
    return int(text)


def too_many(what: str, count: int, default: int, variable: str) -> str | None:
    """The one-line problem when ``count`` exceeds the limit, else None (exact integers)."""
    cap = limit(default, variable)
    if count <= cap:
        return None
    shown = str(count) if count < 10**15 else f"about 10^{len(str(count)) - 1}"
    return (
        f"gives {shown} {what}, more than the limit of {cap}; raise it on purpose with "
        f"the environment variable {variable}"
    )
