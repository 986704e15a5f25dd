"""Executors: where the chunks run.  Both kinds are a :class:`concurrent.futures.Executor`,
so the sweep submits and collects through one code path (:mod:`.runner`).

``processes``
    A local :class:`~concurrent.futures.ProcessPoolExecutor` with ``workers`` processes
    (default: the cores this process may use).  Workers ignore SIGINT, so Ctrl-C reaches
    only the sweep, which keeps what has finished; and each runs a watchdog thread that ends
    the worker when the sweep's process is gone (killed with -9 it cannot stop them), so no
    worker is left running orphaned.
``dask``
    Dask distributed: with no ``scheduler`` a :class:`~dask.distributed.LocalCluster` of
    ``workers`` single-threaded worker processes (numba holds the GIL), otherwise a
    :class:`~dask.distributed.Client` connected to ``scheduler`` (``tcp://host:8786``).  The
    executor is the client's own ``get_executor()``: Dask does the scheduling.  The workers
    of a LocalCluster watch the sweep's process as local ones do (:func:`_parent_watch`); a
    remote cluster's workers are its own.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing.connection
import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from ..errors import ExecutorError
from ..processes import context, engines_of
from .limits import MAX_WORKERS, WORKERS_VARIABLE, too_many

__all__ = ["EXECUTORS", "ExecutorError", "Pool", "default_workers", "open_executor"]

EXECUTORS = ("processes", "dask")


@dataclass
class Pool:
    """An open executor and how many tasks it runs at once."""

    executor: cf.Executor
    workers: int
    kind: str
    description: str


def default_workers() -> int:
    """The cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover  (not Linux)
        return max(1, os.cpu_count() or 1)


EXIT_ORPHANED = 3  # a worker's exit status when it ends itself for that reason


def _watch_parent(sentinel: int) -> None:
    """End this process once the sweep's process is gone: ``sentinel`` (the pipe that
    multiprocessing keeps open from it) then becomes readable."""
    multiprocessing.connection.wait([sentinel])
    os._exit(EXIT_ORPHANED)


def _init_worker() -> None:
    """Initializer of a local worker: ignore SIGINT, and watch the sweep's process.

    The sweep's process is multiprocessing's parent process of the worker, though the worker
    is forked from the server (:mod:`crosscheck.processes`).  A thread rather than
    prctl(PR_SET_PDEATHSIG): that signal follows the death of the process that forked the
    worker, the server.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is None:  # pragma: no cover  (always set in a pool's worker)
        return
    if not parent.is_alive():  # the sweep died while this worker started
        os._exit(EXIT_ORPHANED)
    threading.Thread(
        target=_watch_parent, args=(parent.sentinel,), name="crosscheck-parent-watch", daemon=True
    ).start()


def _watch_pid(parent: int, every: float = 0.5) -> None:
    """End this process once ``parent`` is no longer its parent (it died: the process was
    handed to init or a subreaper).  The parent pid, not a pid's liveness: a pid reused by
    another process since cannot keep an orphan alive."""
    while os.getppid() == parent:
        time.sleep(every)
    os._exit(EXIT_ORPHANED)


def _parent_watch(parent: int):
    """A Dask worker plugin: each worker of a :class:`~dask.distributed.LocalCluster` (a
    child of the sweep's process, through the nanny that lives in it) ends itself when the
    sweep's process ``parent`` is gone, as local workers do (:func:`_init_worker`).
    Registered on the client, so a worker the nanny restarts is watched too.  (Built here:
    this module does not import distributed unless Dask is asked for.)"""
    from distributed.diagnostics.plugin import WorkerPlugin

    class ParentWatch(WorkerPlugin):
        def __init__(self, parent: int):
            self.parent = parent

        def setup(self, worker=None) -> None:
            if os.getppid() != self.parent:  # orphaned already, or not a child of the sweep
                if not _alive(self.parent):
                    os._exit(EXIT_ORPHANED)
                return
            threading.Thread(
                target=_watch_pid,
                args=(self.parent,),
                name="crosscheck-parent-watch",
                daemon=True,
            ).start()

    return ParentWatch(parent)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


@contextmanager
def open_executor(
    kind: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    backends: Sequence[str] = (),
) -> Iterator[Pool]:
    """Start (and on exit stop) an executor of ``kind``; see the module docstring.

    ``backends``: the backends the tasks run, whose engines local workers import beforehand.
    """
    if kind not in EXECUTORS:
        raise ExecutorError(f"--executor {kind!r}: must be one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ExecutorError(f"--workers {workers}: must be at least 1")
    problem = too_many("processes", workers or 0, MAX_WORKERS, WORKERS_VARIABLE)
    if problem:
        raise ExecutorError(f"--workers {str(workers)[:20]}: {problem}")
    if kind == "processes":
        if scheduler:
            raise ExecutorError("--scheduler needs --executor dask")
        n = workers or default_workers()
        # forked from a clean server, not from this process (no threads or locks inherited)
        executor = cf.ProcessPoolExecutor(
            max_workers=n,
            initializer=_init_worker,
            mp_context=context(engines_of(backends)),
        )
        try:
            yield Pool(executor, n, kind, f"{n} local processes")
        finally:
            executor.shutdown(wait=True, cancel_futures=True)
        return
    with _dask_client(workers, scheduler) as (client, description):
        n = max(1, sum(client.nthreads().values()))
        executor = client.get_executor(pure=False)
        try:
            yield Pool(executor, n, kind, description)
        finally:
            executor.shutdown(wait=False)


@contextmanager
def _dask_client(workers: int | None, scheduler: str | None):
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            yield client, f"Dask cluster at {scheduler}"
        finally:
            client.close()
        return
    n = workers or default_workers()
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = Client(cluster)
    try:
        # the workers are this process's children; killed with -9 it cannot stop them
        client.register_plugin(_parent_watch(os.getpid()), name="crosscheck-parent-watch")
        yield client, f"Dask LocalCluster of {n} workers"
    finally:
        client.close()
        cluster.close()
