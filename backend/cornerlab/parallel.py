"""Executors: where the samples of a study or an optimisation run.

An `Executor` maps a module-level function over a list of picklable tasks and yields
`(index, result)` as each task finishes, polling a cancel callback in between; once cancelled it
submits nothing more, drops what is still queued and ends, having yielded every finished task. Three
implementations:

- `SerialExecutor`: in this process, one task after another (tests, small jobs, and any process
  that may not start children, such as the service's daemonic job workers);
- `ProcessExecutor`: a local pool of worker processes (the command line);
- `DaskExecutor`: a Dask distributed cluster (`CORNERLAB_DASK_SCHEDULER`, or a given
  `distributed.Client`); `WorkerClientExecutor` is that cluster seen from one of its own tasks.

`make_executor` picks one. The service runs a study job's chunks on the slots its local runner
gives the job (a `ProcessExecutor` of that many workers in the job's process) or, on Dask, from
the job's task (`WorkerClientExecutor`).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import queue as _queue
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from cornerlab.progress import Cancelled

T = TypeVar("T")
R = TypeVar("R")

DASK_SCHEDULER_ENV = "CORNERLAB_DASK_SCHEDULER"
"""Environment variable with the address of a Dask scheduler (`tcp://host:8786`)."""
POLL_INTERVAL_S = 0.2
"""Longest wait for a finished task before the cancel callback is polled again [s]."""
IN_FLIGHT_PER_WORKER = 2
"""Tasks submitted ahead per worker: enough to keep every worker busy, few enough that a cancel
leaves little queued work to drop."""

__all__ = [
    "DASK_SCHEDULER_ENV",
    "DaskExecutor",
    "Executor",
    "ProcessExecutor",
    "SerialExecutor",
    "WorkerClientExecutor",
    "make_executor",
]


class Executor(Protocol):
    """What studies and optimisations need from a place that runs tasks."""

    name: str
    """`serial`, `local` or `dask` (recorded in results)."""
    workers: int
    """Tasks that can run at once (sets the chunk count, never a result)."""
    chunked: bool
    """Whether a task costs something to send (another process or machine), so samples are
    worth grouping into chunks; in-process execution runs one sample per task."""

    def map(
        self,
        function: Callable[[T], R],
        tasks: Sequence[T],
        *,
        cancelled: Cancelled | None = None,
    ) -> Iterator[tuple[int, R]]:
        """`(index, function(tasks[index]))` for every task, in the order they finish; stops
        early (without raising) once `cancelled()` is true. An exception of a task propagates."""
        ...

    def close(self) -> None:
        """Release workers and connections (idempotent)."""
        ...


def _is_cancelled(cancelled: Cancelled | None) -> bool:
    return cancelled is not None and bool(cancelled())


class SerialExecutor:
    """Tasks one after another in this process."""

    name = "serial"
    workers = 1
    chunked = False

    def map(
        self,
        function: Callable[[T], R],
        tasks: Sequence[T],
        *,
        cancelled: Cancelled | None = None,
    ) -> Iterator[tuple[int, R]]:
        for index, task in enumerate(tasks):
            if _is_cancelled(cancelled):
                return
            yield index, function(task)

    def close(self) -> None:
        return None

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _ignore_interrupt() -> None:
    """Workers leave Ctrl-C to the parent, which cancels the study and keeps what finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessExecutor:
    """A pool of local worker processes (forkserver where available: no inherited threads)."""

    name = "local"
    chunked = True

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        method = (
            "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        )
        self._pool: concurrent.futures.ProcessPoolExecutor | None = (
            concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context(method),
                initializer=_ignore_interrupt,
            )
        )

    def map(
        self,
        function: Callable[[T], R],
        tasks: Sequence[T],
        *,
        cancelled: Cancelled | None = None,
    ) -> Iterator[tuple[int, R]]:
        if self._pool is None:
            raise RuntimeError("the executor is closed")
        pool = self._pool
        pending: dict[concurrent.futures.Future[R], int] = {}
        queue = iter(enumerate(tasks))
        window = self.workers * IN_FLIGHT_PER_WORKER

        def fill() -> None:
            while len(pending) < window:
                try:
                    index, task = next(queue)
                except StopIteration:
                    return
                pending[pool.submit(function, task)] = index

        try:
            fill()
            while pending:
                if _is_cancelled(cancelled):
                    return
                done, _ = concurrent.futures.wait(
                    pending, timeout=POLL_INTERVAL_S, return_when="FIRST_COMPLETED"
                )
                for future in done:
                    index = pending.pop(future)
                    yield index, future.result()
                if not _is_cancelled(cancelled):
                    fill()
        finally:
            # Queued tasks are dropped; running ones finish in the background and are ignored.
            for future in pending:
                future.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> ProcessExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskExecutor:
    """Tasks on a Dask distributed cluster, by scheduler address or through a given Client."""

    name = "dask"
    chunked = True

    def __init__(self, address_or_client: Any) -> None:
        from distributed import Client

        if isinstance(address_or_client, Client):
            self._client = address_or_client
            self._owns_client = False
        else:
            self._client = Client(address_or_client, timeout=30)
            self._owns_client = True
        threads = self._client.nthreads()
        self.workers = max(1, sum(threads.values()) if threads else 1)

    def map(
        self,
        function: Callable[[T], R],
        tasks: Sequence[T],
        *,
        cancelled: Cancelled | None = None,
    ) -> Iterator[tuple[int, R]]:
        pending: dict[Any, int] = {}
        queue = iter(enumerate(tasks))
        window = self.workers * IN_FLIGHT_PER_WORKER
        # Each future puts itself here when it finishes (from the client's callback thread):
        # waiting on the queue costs nothing, where `distributed.wait` with a timeout made a
        # round trip through the client's event loop at every poll (~1 ms of CPU each, 5 a
        # second for the whole study).
        finished: _queue.SimpleQueue[Any] = _queue.SimpleQueue()

        def fill() -> None:
            while len(pending) < window:
                try:
                    index, task = next(queue)
                except StopIteration:
                    return
                # pure=False: two equal tasks are still two evaluations (no result sharing
                # across jobs of other users), and a retry never repeats a finished one.
                future = self._client.submit(function, task, pure=False, retries=0)
                pending[future] = index
                future.add_done_callback(finished.put)

        try:
            fill()
            while pending:
                if _is_cancelled(cancelled):
                    return
                try:
                    done = [finished.get(timeout=POLL_INTERVAL_S)]
                except _queue.Empty:
                    continue
                while True:
                    try:
                        done.append(finished.get_nowait())
                    except _queue.Empty:
                        break
                for future in done:
                    index = pending.pop(future)
                    yield index, future.result()
                if not _is_cancelled(cancelled):
                    fill()
        finally:
            if pending:
                self._client.cancel(list(pending))

    def close(self) -> None:
        if self._owns_client:
            self._client.close()
            self._owns_client = False

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class WorkerClientExecutor(DaskExecutor):
    """From inside a task on a Dask worker (a service job): the worker's own cluster, through
    `distributed.worker_client`, which secedes the task's thread from the worker's pool while
    it waits, so the samples it submits can use every thread (the job's included) and a
    cluster of one thread does not deadlock. Close it in the thread that made it."""

    def __init__(self) -> None:
        from distributed import worker_client

        self._context: Any = worker_client()
        super().__init__(self._context.__enter__())

    def close(self) -> None:
        context, self._context = self._context, None
        if context is not None:
            context.__exit__(None, None, None)


def _in_dask_worker() -> bool:
    if "distributed" not in sys.modules:  # a Dask worker has imported it; nobody else need
        return False
    from distributed import get_worker

    try:
        get_worker()
    except ValueError:
        return False
    return True


def make_executor(workers: int | None = None, *, dask: Any = None) -> Executor:
    """The executor for this process.

    Parameters
    ----------
    workers : Local worker processes; None: one per core. 1 runs in this process.
    dask : A `distributed.Client` or a scheduler address; None reads `CORNERLAB_DASK_SCHEDULER`.

    A task already running on a Dask worker (a service job) submits to that cluster, its thread
    seceded from the worker's pool while it waits (`WorkerClientExecutor`). Else a Dask
    scheduler wins; else a daemonic process (it may not have children) or `workers == 1` gets
    the serial executor; else a local process pool.
    """
    if dask is None and _in_dask_worker():
        return WorkerClientExecutor()
    target = dask if dask is not None else os.environ.get(DASK_SCHEDULER_ENV) or None
    if target is not None:
        return DaskExecutor(target)
    count = max(1, workers or os.cpu_count() or 1)
    if count == 1 or multiprocessing.current_process().daemon:
        return SerialExecutor()
    return ProcessExecutor(count)
