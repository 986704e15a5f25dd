"""The sweep loop: chunk the pending (case, backend) runs, submit, store as they finish.

One code path for every executor: it only calls ``submit`` and
:func:`concurrent.futures.as_completed`.  Rows are written to a new part file as each
chunk finishes; ``results.parquet`` is consolidated every ``CONSOLIDATE_EVERY`` seconds and
at the end, also after an interrupt.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import CrosscheckError, OutputError
from ..scenario import Scenario
from .design import Design
from .executor import Pool
from .progress import Progress
from .store import SweepStore
from .worker import FAILED, Chunk, run_chunk

__all__ = ["SweepError", "SweepRun", "run_sweep", "chunk_size"]

CONSOLIDATE_EVERY = 30.0  # s
TASKS_PER_WORKER = 8  # enough chunks per worker to balance uneven case times


class SweepError(CrosscheckError, RuntimeError):
    """A task that failed as a whole (a worker died, a connection dropped): the sweep stops,
    the finished cases are kept, and ``--resume`` continues (one line, exit status 1)."""


@dataclass
class SweepRun:
    """Counts and timing of one session of a sweep."""

    runs_total: int  # (case, backend) pairs in the design
    runs_before: int  # finished in earlier sessions (skipped by --resume)
    runs_computed: int  # finished in this session
    failed: int  # failed runs in this session
    elapsed: float  # s, from the first submission to the last result
    run_time: float  # s, the sum of the runs' own wall times
    workers: int
    executor: str
    startup: float = math.nan  # s to the first finished chunk (worker start, compilation)
    first_rows: int = 0  # runs in that first chunk

    @property
    def runs_per_second(self) -> float:
        """Runs finished per second of this session, start-up included."""
        return self.runs_computed / self.elapsed if self.elapsed > 0 else math.nan

    @property
    def steady_runs_per_second(self) -> float:
        """Runs per second after the first chunk finished (start-up and compilation done)."""
        span = self.elapsed - self.startup
        n = self.runs_computed - self.first_rows
        return n / span if span > 0 and n > 0 else math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            **self.__dict__,
            "runs_per_second": self.runs_per_second,
            "steady_runs_per_second": self.steady_runs_per_second,
        }


def chunk_size(pending: int, workers: int, cap: int = 1) -> int:
    """Cases per task: about ``TASKS_PER_WORKER`` tasks per worker, at most ``cap``.

    The default cap of 1 stores every case as soon as it finishes, so an interrupt loses no
    finished case; ``--chunk N`` trades that for less per-task overhead.
    """
    return max(1, min(cap, math.ceil(pending / (workers * TASKS_PER_WORKER))))


def run_sweep(
    design: Design,
    scenario: Scenario,
    backends: Sequence[str],
    metrics: Sequence[str],
    store: SweepStore,
    pool: Pool,
    *,
    chunk: int | None = None,
    progress: bool | Progress | None = None,
    on_part: Callable[[Path], None] | None = None,
    timeout: float | None = None,
    record: bool = True,
) -> SweepRun:
    """Run every pending (case, backend) of ``design`` on ``pool``; rows go to ``store``.

    ``progress``: None shows a bar on a terminal and a line every 10 % or 30 s elsewhere
    (:class:`~.progress.Progress`), True the bar, False nothing; a caller that runs a study
    in several calls passes its own :class:`~.progress.Progress`, which this call updates
    and leaves open.  ``on_part`` is called with each
    part file written (the tests use it to interrupt a sweep).  ``timeout`` is each run's
    time limit in seconds (None: none); a run past it is a failed row.  ``record`` False
    leaves the session out of ``sweep.json`` (a caller that runs a study in several calls
    records one session for them).
    """
    done = store.done()
    total = len(design.cases) * len(backends)
    pending: list[tuple[int, dict[str, Any], tuple[str, ...]]] = []
    for case in design.cases.index:
        todo = tuple(b for b in backends if (int(case), b) not in done)
        if todo:
            pending.append((int(case), design.overrides(case), todo))
    size = chunk or chunk_size(len(pending), pool.workers)
    base, metrics = scenario.to_dict(), tuple(metrics)
    tasks = [
        Chunk(base, scenario.source, metrics, tuple(pending[i : i + size]), timeout)
        for i in range(0, len(pending), size)
    ]
    before = total - sum(len(b) for _, _, b in pending)
    computed = failed = first_rows = 0
    run_time, startup = 0.0, math.nan
    own = not isinstance(progress, Progress)
    if own:
        mode = None if progress is None else "bar" if progress else "off"
        bar = Progress(total, initial=before, desc="sweep", mode=mode)
    else:
        bar = progress
    t0 = last = time.perf_counter()
    futures = [pool.executor.submit(run_chunk, task) for task in tasks]
    try:
        for future in cf.as_completed(futures):
            try:
                rows = future.result()
            except Exception as exc:
                raise SweepError(
                    f"a task failed as a whole ({type(exc).__name__}: "
                    f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"
                    "); finished cases are kept, continue with --resume"
                ) from exc
            path = store.write_part(rows)
            if not computed:
                startup, first_rows = time.perf_counter() - t0, len(rows)
            bad = sum(r["status"] == FAILED for r in rows)
            computed += len(rows)
            failed += bad
            run_time += sum(r["wall_time"] for r in rows)
            bar.update(len(rows), bad)
            if on_part is not None:
                on_part(path)
            if time.perf_counter() - last > CONSOLIDATE_EVERY:
                store.consolidate(design.keys, list(metrics))
                last = time.perf_counter()
    except BaseException:
        for future in futures:
            future.cancel()
        if own:
            bar.close()
        with contextlib.suppress(OutputError):  # keep the first failure's message
            store.consolidate(design.keys, list(metrics))
        raise
    if own:
        bar.close()
    store.consolidate(design.keys, list(metrics))
    run = SweepRun(
        total,
        before,
        computed,
        failed,
        time.perf_counter() - t0,
        run_time,
        pool.workers,
        pool.description,
        startup,
        first_rows,
    )
    if record:
        store.record_session(run.as_dict())
    return run
