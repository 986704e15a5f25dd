"""Run backends in parallel worker processes, with a progress bar.

One task per backend: its run with the scenario's settings and, with ``convergence``, its
sweep over tolerances or step sizes (in the same process, so a backend compiles once).  The
backend named by ``still_air_for`` (the reference, for a scenario with a [wind] table) also
runs the scenario's still-air counterpart: the same scenario without its [wind] table, so
that the report can show the drift with and without wind.  The
symbolic errata check is one more task.  Whatever a backend raises is caught in the worker
and comes back as a failed :class:`BackendResult` with its error; a worker that dies (a
crash inside an engine) is retried alone, and recorded as failed if it dies again.

Workers are forked from a server that imported crosscheck and the backends' engines once
(:mod:`crosscheck.processes`): no state (threads, numba or exudyn handles) is inherited from
the parent.

With a ``timeout``, the tasks not finished by then are recorded as failed ("did not finish
within N s") and their worker processes are terminated, so a hanging engine cannot hold up
the report.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures import TimeoutError as FuturesTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from ..processes import context, engines_of
from ..trajectory import Trajectory
from .convergence import ConvergencePoint, sweep_levels

ERRATA_TASK = "errata"
NOT_APPLICABLE = "not applicable"
#: columns kept from a convergence run (the error measure is B's position)
CONVERGENCE_COLUMNS = ("t", "x_b", "y_b")
MAX_ERROR = 400  # characters of an error message kept in the report


@dataclass
class BackendResult:
    """The outcome of one backend's task.

    ``elapsed`` is the worker's wall time for the default run, including imports of the
    engine and compilation (s); the trajectory's ``meta`` holds the integration alone.
    """

    name: str
    status: str  # "ok" | "failed" | "not applicable" (NOT_APPLICABLE)
    trajectory: Trajectory | None = None
    error: str | None = None
    elapsed: float = 0.0
    traceback: str | None = None
    convergence: list[ConvergencePoint] = field(default_factory=list)
    convergence_error: str | None = None
    #: the run of the scenario without its [wind] table (:func:`still_air_scenario`), when
    #: asked; or why there is none
    still_air: Trajectory | None = None
    still_air_error: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def not_applicable(self) -> bool:
        """The backend cannot represent the scenario (a missing capability): not a failure."""
        return self.status == NOT_APPLICABLE


@dataclass
class ErrataResult:
    records: list[Any] | None
    error: str | None = None
    elapsed: float = 0.0


def _describe(exc: BaseException) -> str:
    """One line: the message of a BackendError, else the exception's type and message
    (whitespace collapsed, at most :data:`MAX_ERROR` characters)."""
    from ..backends import BackendError

    text = " ".join(str(exc).split())
    if len(text) > MAX_ERROR:
        text = text[: MAX_ERROR - 1] + "…"
    if isinstance(exc, BackendError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def still_air_scenario(scenario):
    """``scenario`` without its [wind] table (ballistic phase included), validated anew."""
    from ..scenario import scenario_from_dict

    data = scenario.to_dict()
    data.pop("wind", None)
    provenance = {k: v for k, v in scenario.provenance.items() if not k.startswith("wind.")}
    return scenario_from_dict(data, f"{scenario.source} without [wind]", provenance)


def _run_backend(
    scenario_path: str,
    overrides: Sequence[str],
    name: str,
    convergence: bool,
    still_air: bool = False,
) -> BackendResult:
    """Worker: one backend's default run, then (if asked) its run of the still-air
    counterpart and its convergence sweep."""
    from ..backends import get_backend
    from ..errors import NotApplicableError
    from ..scenario import load_scenario

    t0 = time.perf_counter()
    try:
        scenario = load_scenario(scenario_path, overrides)
        backend = get_backend(name)
        trajectory = backend.run(scenario)
    except NotApplicableError as exc:  # a missing capability: shown, not a failure
        return BackendResult(
            name, NOT_APPLICABLE, error=_describe(exc), elapsed=time.perf_counter() - t0
        )
    except Exception as exc:  # any failure of a backend is reported, never raised
        return BackendResult(
            name,
            "failed",
            error=_describe(exc),
            elapsed=time.perf_counter() - t0,
            traceback=traceback.format_exc(limit=-8),
        )
    result = BackendResult(name, "ok", trajectory=trajectory, elapsed=time.perf_counter() - t0)
    if still_air and scenario.wind is not None:
        try:
            result.still_air = backend.run(still_air_scenario(scenario))
        except Exception as exc:  # shown in the wind section, not a failure of the backend
            result.still_air_error = _describe(exc)
    if convergence:
        try:
            levels = sweep_levels(backend, scenario)
        except Exception as exc:
            result.convergence_error = _describe(exc)
            return result
        for level in levels:
            try:
                tr = backend.run(scenario, **level.settings)
                result.convergence.append(
                    level.done(
                        tr.meta["wall_time"], tr.data.loc[:, list(CONVERGENCE_COLUMNS)].copy()
                    )
                )
            except Exception as exc:
                result.convergence.append(level.failed(_describe(exc)))
    return result


def _run_errata() -> ErrataResult:
    """Worker: the symbolic errata check of eqs. 5, 11 and 12."""
    from ..errata import check_errata

    t0 = time.perf_counter()
    try:
        return ErrataResult(check_errata(), elapsed=time.perf_counter() - t0)
    except Exception as exc:
        return ErrataResult(None, _describe(exc), time.perf_counter() - t0)


def _label(result: BackendResult | ErrataResult, name: str) -> str:
    if isinstance(result, ErrataResult):
        state = "ok" if result.error is None else "FAILED"
    else:
        state = "ok" if result.ok else NOT_APPLICABLE if result.not_applicable else "FAILED"
        if result.still_air is not None:
            state += ", still-air run"
        if result.convergence:
            state += f", {len(result.convergence)} convergence runs"
    return f"{name}: {state} ({result.elapsed:.1f} s)"


def run_all(
    scenario_path: str,
    overrides: Sequence[str],
    names: Sequence[str],
    *,
    convergence: bool = False,
    errata: bool = True,
    jobs: int = 2,
    progress: bool | None = None,
    timeout: float | None = None,
    still_air_for: str | None = None,
) -> tuple[dict[str, BackendResult], ErrataResult | None]:
    """Run every backend of ``names`` (and the errata check) in ``jobs`` processes.

    ``still_air_for``: the backend that also runs the scenario without its [wind] table
    (:attr:`BackendResult.still_air`); None: none does.

    ``progress``: True shows a tqdm bar on stderr, None shows it when stderr is a terminal;
    a line per finished task is printed in either case.  ``timeout`` (s, from the start)
    bounds the whole run.  Returns the results by backend name (in the order of ``names``)
    and the errata result (None when not asked).
    """
    from tqdm import tqdm

    tasks: list[tuple[str, tuple]] = [
        (n, (_run_backend, scenario_path, list(overrides), n, convergence, n == still_air_for))
        for n in names
    ]
    if errata:
        tasks.append((ERRATA_TASK, (_run_errata,)))
    done: dict[str, Any] = {}
    bar = tqdm(
        total=len(tasks),
        desc="crosscheck report",
        unit="task",
        file=sys.stderr,
        disable=None if progress is None else not progress,
        dynamic_ncols=True,
    )
    deadline = None if timeout is None else time.monotonic() + timeout
    engines = engines_of(names) + (["crosscheck.errata"] if errata else [])
    try:
        broken = _execute(tasks, jobs, done, bar, deadline, timeout, engines)
        for name, call in broken:  # alone, so that the crashing one is identified
            if _execute([(name, call)], 1, done, bar, deadline, timeout, engines):
                done[name] = _crashed(name, call)
                bar.update(1)
                tqdm.write(f"{name}: FAILED (worker process died)", file=sys.stderr)
    finally:
        bar.close()
    results = {n: done[n] for n in names}
    return results, done.get(ERRATA_TASK)


def _crashed(name: str, call: tuple) -> BackendResult | ErrataResult:
    msg = "the worker process died (a crash inside the engine?)"
    if call[0] is _run_errata:
        return ErrataResult(None, msg)
    return BackendResult(name, "failed", error=msg)


def _timed_out(name: str, call: tuple, timeout: float) -> BackendResult | ErrataResult:
    msg = f"did not finish within {timeout:g} s (--timeout)"
    if call[0] is _run_errata:
        return ErrataResult(None, msg, timeout)
    return BackendResult(name, "failed", error=msg, elapsed=timeout)


def _execute(
    tasks: list[tuple[str, tuple]],
    jobs: int,
    done: dict[str, Any],
    bar,
    deadline: float | None = None,
    timeout: float | None = None,
    engines: Sequence[str] = (),
) -> list[tuple[str, tuple]]:
    """Run ``tasks`` in a pool; returns those lost to a broken pool (a dead worker).

    Tasks still running at ``deadline`` (time.monotonic) are recorded as timed out.
    ``engines``: the modules the workers' server imports beforehand.
    """
    from tqdm import tqdm

    broken = []
    workers = max(1, min(jobs, len(tasks)))
    with ProcessPoolExecutor(max_workers=workers, mp_context=context(engines)) as pool:
        futures = {pool.submit(*call): (name, call) for name, call in tasks}
        wait = None if deadline is None else max(0.0, deadline - time.monotonic())
        try:
            for future in as_completed(futures, timeout=wait):
                name, call = futures[future]
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken.append((name, call))
                    continue
                done[name] = result
                bar.update(1)
                bar.set_postfix_str(name)
                tqdm.write(_label(result, name), file=sys.stderr)
        except FuturesTimeout:
            for future, (name, call) in futures.items():
                if not future.done():
                    future.cancel()
                    done[name] = _timed_out(name, call, timeout)
                    bar.update(1)
                    tqdm.write(f"{name}: FAILED (timed out)", file=sys.stderr)
            # a hanging worker never returns: end it, or leaving the pool would wait forever
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    return broken
