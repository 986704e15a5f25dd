"""A run's status in a sweep's results (a module of its own, light enough for the parser).

``ok``: it gave its metrics; ``failed``: it did not (the error column says why);
``not applicable``: the backend cannot represent the case's scenario (a missing capability,
:class:`~crosscheck.errors.NotApplicableError`), which is no failure of the backend.
"""

from __future__ import annotations

__all__ = ["OK", "FAILED", "NOT_APPLICABLE"]

OK, FAILED, NOT_APPLICABLE = "ok", "failed", "not applicable"
