"""The project's errors: one base, :class:`CrosscheckError`, that the command line catches.

Every error here carries a one-line message meant for a user; the command line prints it
without a traceback.  Subpackages raise these and never import the command line.

What ends a command, and with which exit status, is said by the class: a
:class:`UsageError` (and each of its kinds below: a scenario, an unknown backend, a file
or directory the user gave that cannot be used) is a user's mistake, status 2; every other
:class:`CrosscheckError` (a backend's failure, an output that cannot be written) status 1.
So a module raises the error of its own subject and the command line needs no translation.
The kinds also subclass the built-in error a library user would expect (``ValueError``,
``KeyError``), and stay importable from the module that raises them.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CrosscheckError",
    "ScenarioError",
    "UsageError",
    "BackendError",
    "NotApplicableError",
    "TrajectoryError",
    "OutputError",
    "UnknownBackendError",
    "ComparisonError",
    "ReferenceStoreError",
    "SoftnessError",
    "StoreError",
    "ExecutorError",
    "MISSING",
    "EXIT_OK",
    "EXIT_FAILED",
    "EXIT_USAGE",
]

MISSING: Any = object()  # the "value" of a key that is absent

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2  # a run's exit status: done, a run failed, a mistake


class CrosscheckError(Exception):
    """Base of every error crosscheck raises on purpose: one line, no traceback."""


class ScenarioError(CrosscheckError, ValueError):
    """A user's mistake in a scenario: one line naming the file, the key and the value.

    Parameters
    ----------
    source : str
        The file (or ``--set``) the value came from.
    key : str
        The ``section.key`` at fault.
    value : object
        The value given (``crosscheck.errors.MISSING`` when the key is absent).
    problem : str
        What is wrong with it.
    """

    def __init__(self, source: str, key: str, value: Any, problem: str):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        if value is MISSING:
            shown = "<missing>"
        else:
            shown = repr(value)
            if len(shown) > 80:  # a 400-digit number or a long string stays one short line
                shown = shown[:77] + "..."
        super().__init__(f"{source}: {key} = {shown}: {problem}")


class UsageError(CrosscheckError):
    """A command-line mistake that is not in a scenario file."""


class BackendError(CrosscheckError, RuntimeError):
    """A numerical failure of a backend (divergence, NaN, drift): one line, no traceback."""


class NotApplicableError(BackendError):
    """The backend cannot represent something the scenario asks for (a missing capability).

    Not a failure of the backend: the report shows the pair as "not applicable".
    """


class TrajectoryError(CrosscheckError, ValueError):
    """A trajectory file that cannot be read or lacks required columns."""


class OutputError(CrosscheckError):
    """An output that cannot be written (a full disk, a file vanished): one line, status 1.

    A ``--out`` that cannot be written at all is found before anything runs and is a
    :class:`UsageError` instead.
    """


class UnknownBackendError(UsageError, KeyError):
    """A backend name that is not in the registry: the message lists the known ones."""

    def __str__(self) -> str:  # a KeyError's own shows the message in quotes
        return str(self.args[0])


class ComparisonError(UsageError, ValueError):
    """Two curves that cannot be compared (no overlap, too few points, missing columns)."""


class ReferenceStoreError(UsageError, ValueError):
    """A reference or tolerance file that cannot be used: one line naming the file."""


class SoftnessError(UsageError, ValueError):
    """The data of a constraint-softness study are malformed: the message names the key."""


class StoreError(UsageError, ValueError):
    """A sweep directory that does not fit the requested sweep (a user's mistake)."""


class ExecutorError(UsageError, ValueError):
    """An executor that cannot be started (a user's mistake: bad address, bad count)."""


def caused_by_interrupt(exc: BaseException) -> bool:
    """True when ``exc`` was raised because of a Ctrl-C (a KeyboardInterrupt in its chain).

    Compiled code and C++ engines wrap an interrupt that arrives inside them: numba's
    dispatcher, for one, raises ``SystemError: ... returned a result with an exception set``
    with the KeyboardInterrupt as its cause.
    """
    seen: set[int] = set()
    node: BaseException | None = exc
    while node is not None and id(node) not in seen:
        if isinstance(node, KeyboardInterrupt):
            return True
        seen.add(id(node))
        node = node.__cause__ or node.__context__
    return False
