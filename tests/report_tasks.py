"""Worker tasks for the report's and the sweep's tests: importable by the worker processes.

:func:`waiting_or_canned` stands in for ``crosscheck.report.runner._run_backend``: the
backend named :data:`WAITING` waits by design (only the time limit ends it); any other
comes back at once with a trajectory from the committed paper-case report.
"""

from __future__ import annotations

import time
from pathlib import Path

from crosscheck.report.runner import BackendResult
from crosscheck.trajectory import Trajectory

WAITING = "symbolic"
CANNED = Path(__file__).resolve().parents[1] / "reports" / "zhu_liu_2009"


def waiting_or_canned(
    scenario_path, overrides, name, convergence, still_air=False
) -> BackendResult:
    if name == WAITING:
        while True:  # terminated by the report's time limit
            time.sleep(0.5)
    return BackendResult(name, "ok", Trajectory.from_csv(CANNED / f"{name}.csv"), elapsed=0.0)


def worker_modules() -> list[str]:
    """The modules imported in the worker process that runs this task."""
    import sys

    return sorted(sys.modules)
