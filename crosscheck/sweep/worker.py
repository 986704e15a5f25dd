"""What runs in a worker process: a chunk of cases → result rows.

The same function runs under a local process pool and on Dask workers.  A worker keeps,
per (scenario, backends), the validated base scenario and the backend instances, and warms
each backend up once with a very short descent, so the numba compilation (or a symbolic
derivation) happens once per process and never inside a case's wall time.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any

from .. import deadline
from ..backends import BackendError, get_backend
from ..errors import NotApplicableError
from ..scenario import Scenario, ScenarioError, scenario_from_dict
from .outputs import design_outputs
from .status import FAILED, NOT_APPLICABLE, OK

__all__ = [
    "Chunk",
    "run_chunk",
    "case_rows",
    "warm_up_worker",
    "OK",
    "FAILED",
    "NOT_APPLICABLE",
]


@dataclass(frozen=True)
class Chunk:
    """One task: the base scenario (as a plain dict, which pickles) and some cases.

    ``cases`` holds (case id, overrides, backends still to run for that case); ``timeout``
    is each run's limit in seconds (None: none).
    """

    scenario: dict[str, Any]
    source: str
    metrics: tuple[str, ...]
    cases: tuple[tuple[int, dict[str, Any], tuple[str, ...]], ...]
    timeout: float | None = None


@dataclass
class _Context:
    scenario: Scenario
    backends: dict[str, Any]


_CONTEXTS: dict[tuple[str, tuple[str, ...]], _Context] = {}
_MAX_CONTEXTS = 4


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    text = text[0] if text else ""
    if isinstance(exc, BackendError | ScenarioError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def warm_up_worker(scenario: Scenario, backend, timeout: float | None = None) -> None:
    """Run ``backend`` once on a descent of one output step, to compile it in this process
    (within ``timeout`` seconds, like a case: a warm-up must not hang the worker)."""
    try:
        short = scenario.replace(**{"simulation.max_time": scenario.simulation.output_step})
        with deadline.limit(timeout):
            backend.run(short)
    except Exception:  # noqa: BLE001  (a failing warm-up shows up in the cases instead)
        pass


def _context(chunk: Chunk, backends: tuple[str, ...]) -> _Context:
    key = (chunk.source + json.dumps(chunk.scenario, sort_keys=True, default=str), backends)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        if len(_CONTEXTS) >= _MAX_CONTEXTS:
            _CONTEXTS.pop(next(iter(_CONTEXTS)))
        scenario = scenario_from_dict(chunk.scenario, chunk.source)
        instances = {name: get_backend(name) for name in backends}
        for backend in instances.values():
            warm_up_worker(scenario, backend, chunk.timeout)
        ctx = _CONTEXTS[key] = _Context(scenario, instances)
    return ctx


def case_rows(
    scenario: Scenario,
    backends: dict[str, Any],
    case: int,
    overrides: dict[str, Any],
    metric_names: tuple[str, ...],
    timeout: float | None = None,
) -> list[dict[str, Any]]:
    """Run one case with each backend; a failure becomes a row with status ``failed``, a
    backend that cannot represent the scenario one with status ``not applicable``.

    Each run gets ``timeout`` seconds (:func:`crosscheck.deadline.limit`); one past it
    fails with a one-line error, and the next run goes on.
    """
    worker = f"{socket.gethostname()}:{os.getpid()}"
    base = {"case": case, **overrides}
    nan = dict.fromkeys(metric_names, math.nan)
    t0 = time.perf_counter()
    try:
        varied = scenario.replace(**overrides)
    except Exception as exc:  # noqa: BLE001  (a bad value fails this case, not the sweep)
        wall = time.perf_counter() - t0
        return [
            {
                **base,
                "backend": name,
                **nan,
                "status": FAILED,
                "error": _one_line(exc),
                "warnings": "",
                "wall_time": wall,
                "worker": worker,
            }
            for name in backends
        ]
    rows = []
    for name, backend in backends.items():
        t0 = time.perf_counter()
        try:
            with deadline.limit(timeout):
                tr = backend.run(varied)
            values = design_outputs(tr, varied, metric_names)
            row = {
                **values,
                "status": OK,
                "error": "",
                "warnings": "; ".join(tr.meta.get("warnings", [])),
            }
        except Exception as exc:  # noqa: BLE001  (BackendError or anything: record, go on)
            error = _one_line(exc)
            if not error.startswith(f"{name}:"):
                error = f"{name}: {error}"
            status = NOT_APPLICABLE if isinstance(exc, NotApplicableError) else FAILED
            row = {**nan, "status": status, "error": error, "warnings": ""}
        rows.append(
            {
                **base,
                "backend": name,
                **row,
                "wall_time": time.perf_counter() - t0,
                "worker": worker,
            }
        )
    return rows


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """Run every case of ``chunk``; the rows come back to the sweep's main process."""
    names = tuple(sorted({b for _, _, bs in chunk.cases for b in bs}))
    ctx = _context(chunk, names)
    out: list[dict[str, Any]] = []
    for case, overrides, backends in chunk.cases:
        out += case_rows(
            ctx.scenario,
            {b: ctx.backends[b] for b in backends},
            case,
            overrides,
            chunk.metrics,
            chunk.timeout,
        )
    return out
