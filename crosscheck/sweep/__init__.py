"""Parameter sensitivity sweeps (``crosscheck sweep``): specs, designs, executors, storage,
indices, figures and the summary page; Monte Carlo studies of the same machinery
(the wing :mod:`.montecarlo`).  See :mod:`crosscheck.sweep.command`.

The names below load on first use, so that the command line's parser (which imports
:mod:`crosscheck.sweep.command`) does not pay for the backends and SALib.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Design": "design",
    "build_design": "design",
    "open_executor": "executor",
    "DEFAULT_METRICS": "outputs",
    "METRICS": "outputs",
    "design_outputs": "outputs",
    "parse_spec": "spec",
    "parse_specs": "spec",
    "resolve": "spec",
    "Study": "study",
    "make_design": "study",
    "run_study": "study",
    "MonteCarloDesign": "montecarlo.draws",
    "parse_distribution": "montecarlo.distributions",
    "parse_until": "montecarlo.statistics",
    "run_montecarlo": "montecarlo.study",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
