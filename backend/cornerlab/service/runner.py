"""Where jobs run: a local pool of worker processes, or a Dask distributed cluster.

Both take the same picklable payload and the same job function and report back through
`poll()` as a list of `RunnerEvent`s; only the supervisor calls them and only it writes the
database. The local pool starts one process per job (at most `workers` at once) from a
forkserver: the solver is CPU-bound, so no threads, and a worker that crashes takes nothing but
its own job down.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from cornerlab.kinds import KIND_MODULES
from cornerlab.service.jobs import JobCancelled, JobFunction, JobOutput, run_and_package

EventKind = Literal["progress", "done", "failed", "cancelled"]

# Modules the forkserver imports once, so each forked worker starts warm (scipy.optimize is
# the reference method's, which a command line run imports only when asked for).
_PRELOAD = [
    "numpy",
    "scipy.optimize",
    "cornerlab.service.jobs",
    "cornerlab.setup",
    *(f"cornerlab.kinds.{name}" for name in KIND_MODULES),
]

# Least time between two progress messages of one worker [s]; keeps the pipe quiet.
_PROGRESS_INTERVAL_S = 0.1

POOL_KINDS = frozenset({"study", "optimise"})
"""Kinds whose samples run in parallel: on the local runner such a job takes every free slot
when it starts and runs its chunks on a pool of that many processes of its own."""


@dataclass(frozen=True)
class RunnerEvent:
    """Something a runner reports about one job."""

    job_id: int
    kind: EventKind
    progress: float | None = None
    output: JobOutput | None = None
    error: str | None = None


class Runner(Protocol):
    """What the supervisor needs from a place that runs jobs."""

    name: str

    def free_slots(self) -> int: ...

    def start(self, job_id: int, payload: dict[str, Any]) -> None: ...

    def cancel(self, job_id: int) -> None: ...

    def kill(self, job_id: int) -> None: ...

    def poll(self, timeout: float) -> list[RunnerEvent]: ...

    def shutdown(self) -> None: ...


def _describe(exc: BaseException) -> str:
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" (at {last[0].filename.rsplit(os.sep, 1)[-1]}:{last[0].lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


# --- local process pool -----------------------------------------------------------------------


def _worker_main(
    conn: multiprocessing.connection.Connection, job_function: JobFunction, payload: dict[str, Any]
) -> None:
    """Body of a worker process: run the job, send progress and the outcome over `conn`."""
    # The service handles Ctrl-C; a worker stops only when told to or killed.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if payload.get("pool_workers"):
        # A process group of its own: a kill takes the job's pool (and its forkserver) down
        # with it. Without a kill the pool ends with the job, or when the pipe breaks.
        os.setpgrp()
    state = {"cancelled": False, "last": 0.0}

    def cancelled() -> bool:
        if not state["cancelled"]:
            try:
                while conn.poll():
                    if conn.recv() == "cancel":
                        state["cancelled"] = True
            except (EOFError, OSError):
                # The service is gone: nobody wants this result any more.
                state["cancelled"] = True
        return bool(state["cancelled"])

    def progress(fraction: float) -> None:
        now = time.monotonic()
        if now - state["last"] < _PROGRESS_INTERVAL_S and fraction < 1.0:
            return
        state["last"] = now
        try:
            conn.send(("progress", min(1.0, max(0.0, float(fraction)))))
        except (BrokenPipeError, OSError):
            state["cancelled"] = True

    try:
        output = run_and_package(job_function, payload, progress, cancelled)
        # A cancelled study or optimisation ends cancelled, with the samples it finished.
        message: tuple[str, Any] = ("cancelled" if output.cancelled else "done", output)
    except JobCancelled:
        message = ("cancelled", None)
    except Exception as exc:
        message = ("failed", _describe(exc))
    try:
        conn.send(message)
    except (BrokenPipeError, OSError):
        pass
    finally:
        conn.close()


@dataclass
class _LocalWorker:
    process: multiprocessing.process.BaseProcess
    conn: multiprocessing.connection.Connection
    finished: bool = False
    killed: bool = False
    slots: int = 1
    """Runner slots the job holds (a study's pool holds every slot free when it started)."""
    own_group: bool = False
    """The job runs in a process group of its own (with its pool), killed as a whole."""


def _kill(worker: _LocalWorker) -> None:
    """SIGKILL the job's process, and its whole group when it has one (its pool)."""
    pid = worker.process.pid
    if worker.own_group and pid is not None:
        try:
            if os.getpgid(pid) == pid:
                os.killpg(pid, signal.SIGKILL)
                return
        except ProcessLookupError:
            return
    worker.process.kill()


@dataclass
class LocalRunner:
    """A bounded pool of worker processes, one per running job."""

    workers: int
    job_function: JobFunction
    name: str = "local"
    _active: dict[int, _LocalWorker] = field(default_factory=dict)

    def __post_init__(self) -> None:
        method = (
            "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        )
        self._context: Any = multiprocessing.get_context(method)
        if method == "forkserver":
            self._context.set_forkserver_preload(_PRELOAD)

    def free_slots(self) -> int:
        return max(0, self.workers - sum(w.slots for w in self._active.values()))

    def start(self, job_id: int, payload: dict[str, Any]) -> None:
        slots = 1
        pooled = payload.get("kind") in POOL_KINDS
        if pooled:
            slots = max(1, self.free_slots())
            payload = {**payload, "pool_workers": slots}
        parent, child = self._context.Pipe(duplex=True)
        process = self._context.Process(
            target=_worker_main,
            args=(child, self.job_function, payload),
            name=f"cornerlab-job-{job_id}",
            # A daemonic process may not start the pool; `shutdown` kills it either way.
            daemon=not pooled,
        )
        process.start()
        child.close()
        self._active[job_id] = _LocalWorker(
            process=process, conn=parent, slots=slots, own_group=pooled
        )

    def cancel(self, job_id: int) -> None:
        worker = self._active.get(job_id)
        if worker is not None:
            try:
                worker.conn.send("cancel")
            except (BrokenPipeError, OSError):
                pass

    def kill(self, job_id: int) -> None:
        worker = self._active.get(job_id)
        if worker is not None and worker.process.is_alive():
            worker.killed = True
            _kill(worker)

    def pids(self) -> dict[int, int | None]:
        """Job id -> worker process id, for the jobs running now."""
        return {job_id: w.process.pid for job_id, w in self._active.items()}

    def _drain(self, job_id: int, worker: _LocalWorker) -> list[RunnerEvent]:
        events: list[RunnerEvent] = []
        try:
            while not worker.finished and worker.conn.poll():
                kind, value = worker.conn.recv()
                if kind == "progress":
                    events.append(RunnerEvent(job_id, "progress", progress=float(value)))
                elif kind == "done":
                    events.append(RunnerEvent(job_id, "done", output=value))
                    worker.finished = True
                elif kind == "cancelled":
                    events.append(RunnerEvent(job_id, "cancelled", output=value))
                    worker.finished = True
                else:
                    events.append(RunnerEvent(job_id, "failed", error=str(value)))
                    worker.finished = True
        except (EOFError, OSError):
            pass
        return events

    def poll(self, timeout: float) -> list[RunnerEvent]:
        if not self._active:
            time.sleep(timeout)
            return []
        waitables: list[Any] = []
        for worker in self._active.values():
            waitables += [worker.conn, worker.process.sentinel]
        multiprocessing.connection.wait(waitables, timeout)
        events: list[RunnerEvent] = []
        for job_id, worker in list(self._active.items()):
            events += self._drain(job_id, worker)
            if worker.finished or not worker.process.is_alive():
                worker.process.join(timeout=5)
                if not worker.finished:
                    # The process ended without a word: it crashed or was killed.
                    events += self._drain(job_id, worker)
                if not worker.finished:
                    code = worker.process.exitcode
                    if worker.killed:
                        events.append(RunnerEvent(job_id, "cancelled"))
                    else:
                        reason = (
                            f"signal {-code}" if code is not None and code < 0 else f"code {code}"
                        )
                        events.append(
                            RunnerEvent(job_id, "failed", error=f"worker process died ({reason})")
                        )
                worker.conn.close()
                del self._active[job_id]
        return events

    def shutdown(self) -> None:
        for worker in self._active.values():
            if worker.process.is_alive():
                _kill(worker)
            worker.process.join(timeout=5)
            worker.conn.close()
        self._active.clear()


# --- Dask distributed -------------------------------------------------------------------------


def _dask_task(job_function: JobFunction, payload: dict[str, Any], job_id: int) -> JobOutput:
    """Body of a job on a Dask worker: progress to a distributed Queue, cancel from an Event."""
    from distributed import Event, Queue

    progress_queue = Queue(f"cornerlab-progress-{job_id}")
    cancel_event = Event(f"cornerlab-cancel-{job_id}")
    state = {"last_progress": 0.0, "last_check": 0.0, "cancelled": False}

    def progress(fraction: float) -> None:
        now = time.monotonic()
        # Each message is a scheduler round trip; a few per second is plenty for a progress bar.
        if now - state["last_progress"] >= 0.5 or fraction >= 1.0:
            state["last_progress"] = now
            progress_queue.put(min(1.0, max(0.0, float(fraction))))

    def cancelled() -> bool:
        now = time.monotonic()
        if not state["cancelled"] and now - state["last_check"] >= 0.5:
            state["last_check"] = now
            state["cancelled"] = bool(cancel_event.is_set())
        return bool(state["cancelled"])

    return run_and_package(job_function, payload, progress, cancelled)


@dataclass
class _DaskJob:
    future: Any
    progress_queue: Any
    cancel_event: Any


class DaskRunner:
    """Jobs on a Dask distributed cluster; the same job function, submitted as a task."""

    name = "dask"

    def __init__(self, address: str | Any, job_function: JobFunction, max_in_flight: int) -> None:
        from distributed import Client

        self._client = address if isinstance(address, Client) else Client(address, timeout=30)
        self._owns_client = not isinstance(address, Client)
        self._job_function = job_function
        self._max_in_flight = max_in_flight
        self._active: dict[int, _DaskJob] = {}

    def free_slots(self) -> int:
        return max(0, self._max_in_flight - len(self._active))

    def start(self, job_id: int, payload: dict[str, Any]) -> None:
        from distributed import Event, Queue

        cancel_event = Event(f"cornerlab-cancel-{job_id}", client=self._client)
        cancel_event.clear()
        queue = Queue(f"cornerlab-progress-{job_id}", client=self._client)
        future = self._client.submit(
            _dask_task, self._job_function, payload, job_id, pure=False, retries=0
        )
        self._active[job_id] = _DaskJob(
            future=future, progress_queue=queue, cancel_event=cancel_event
        )

    def cancel(self, job_id: int) -> None:
        job = self._active.get(job_id)
        if job is not None:
            job.cancel_event.set()

    def kill(self, job_id: int) -> None:
        job = self._active.get(job_id)
        if job is not None:
            job.future.cancel()

    def poll(self, timeout: float) -> list[RunnerEvent]:
        time.sleep(timeout)
        events: list[RunnerEvent] = []
        for job_id, job in list(self._active.items()):
            try:
                values = job.progress_queue.get(batch=True)
            except Exception:
                values = []
            if values:
                events.append(RunnerEvent(job_id, "progress", progress=float(values[-1])))
            if not job.future.done():
                continue
            status = job.future.status
            if status == "finished":
                output = job.future.result()
                kind: EventKind = "cancelled" if output.cancelled else "done"
                events.append(RunnerEvent(job_id, kind, output=output))
            elif status == "cancelled":
                events.append(RunnerEvent(job_id, "cancelled"))
            else:
                exc = job.future.exception()
                if isinstance(exc, JobCancelled):
                    events.append(RunnerEvent(job_id, "cancelled"))
                else:
                    events.append(
                        RunnerEvent(job_id, "failed", error=f"{type(exc).__name__}: {exc}")
                    )
            del self._active[job_id]
        return events

    def shutdown(self) -> None:
        for job in self._active.values():
            job.future.cancel()
        self._active.clear()
        if self._owns_client:
            self._client.close()


def make_runner(*, dask_scheduler: str | None, workers: int, job_function: JobFunction) -> Runner:
    """The Dask runner when a scheduler address is set, else the local process pool."""
    if dask_scheduler:
        return DaskRunner(dask_scheduler, job_function, max_in_flight=max(1, workers) * 4)
    return LocalRunner(workers=workers, job_function=job_function)
