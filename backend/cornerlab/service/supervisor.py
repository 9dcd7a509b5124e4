"""The job supervisor: the only writer of jobs and results.

Routes hand it new jobs and cancel requests; a thread of its own starts queued jobs on the
runner as slots free up, records progress (throttled), and stores each outcome. At start it
re-queues every job that was queued or running when the service last stopped, so no job is lost.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Any

from sqlalchemy import CursorResult, select, update
from sqlalchemy.orm import Session, sessionmaker

from cornerlab.service.db import session_scope
from cornerlab.service.errors import ConflictError, NotFoundError
from cornerlab.service.events import JobEvents, JobState
from cornerlab.service.jobs import JobOutput
from cornerlab.service.models import TERMINAL_STATUSES, Job, Result, SetupRevision, utcnow
from cornerlab.service.runner import Runner, RunnerEvent
from cornerlab.service.store import revision_tyres, track_texts, tyre_texts

log = logging.getLogger("cornerlab.service")

_LOOK_INTERVAL_S = 5.0


def job_tracks(kind: str, params: dict[str, Any]) -> list[str]:
    """The stored track files a job reads (a lap's track and measured lap, or those of the lap
    a study or an optimisation runs), by sha256."""
    if kind in ("study", "optimise"):
        analysis = params.get("analysis") or {}
        kind, params = str(analysis.get("kind")), analysis.get("params") or {}
    if kind != "lap":
        return []
    return [str(params[k]) for k in ("track_sha256", "measured_sha256") if params.get(k)]


def result_track(kind: str, params: dict[str, Any]) -> str | None:
    """The sha256 of the track a lap ran on, stored or inline (as `cornerlab.track` hashes its
    text), recorded with the result for comparisons."""
    if kind != "lap":
        return None
    if params.get("track_sha256"):
        return str(params["track_sha256"]).lower()
    if params.get("track_csv"):
        from cornerlab.track import track_sha256

        return track_sha256(str(params["track_csv"]))
    return None


def job_state(job: Job) -> JobState:
    """What an event stream says about a job."""
    return {"id": job.id, "status": job.status, "progress": job.progress, "error": job.error}


class Supervisor:
    """Owns the job lifecycle: queued -> running -> done | failed | cancelled."""

    def __init__(
        self,
        session_factory: sessionmaker[Session],
        runner: Runner,
        *,
        poll_interval_s: float = 0.2,
        progress_write_interval_s: float = 0.25,
        cancel_grace_s: float = 5.0,
        events: JobEvents | None = None,
    ) -> None:
        self._sessions = session_factory
        self.events = events or JobEvents()
        """Where job changes are pushed to the event streams."""
        self.runner = runner
        self._poll_interval = poll_interval_s
        self._progress_interval = progress_write_interval_s
        self._cancel_grace = cancel_grace_s
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._look_for_work = True
        self._last_look = 0.0
        self._running: set[int] = set()
        self._cancel_deadlines: dict[int, float] = {}
        self._pending_progress: dict[int, float] = {}
        self._last_progress_write = 0.0
        # Cancel requests go from request threads to the loop thread, which alone drives the runner.
        self._cancel_requests: queue.SimpleQueue[int] = queue.SimpleQueue()

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Re-queue what an earlier run left unfinished, then start the supervising thread."""
        self.recover()
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="cornerlab-supervisor", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and the runner; running jobs are re-queued at the next start."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=30)
            self._thread = None
        self.runner.shutdown()
        self.events.close()

    def recover(self) -> int:
        """Jobs left `running` by a previous process go back to `queued`; returns how many."""
        with self._lock, session_scope(self._sessions) as session:
            cancelled: CursorResult[Any] = session.execute(  # type: ignore[assignment]
                update(Job)
                .where(Job.status.in_(("queued", "running")), Job.cancel_requested.is_(True))
                .values(status="cancelled", finished_at=utcnow())
            )
            requeued: CursorResult[Any] = session.execute(  # type: ignore[assignment]
                update(Job)
                .where(Job.status == "running")
                .values(status="queued", progress=0.0, started_at=None)
            )
        if cancelled.rowcount:
            log.info("marked %d interrupted job(s) cancelled", cancelled.rowcount)
        if requeued.rowcount:
            log.info("re-queued %d job(s) interrupted by the last shutdown", requeued.rowcount)
        self._look_for_work = True
        return int(requeued.rowcount or 0)

    # --- requests from the routes -------------------------------------------------------------

    def submit(
        self,
        *,
        setup_revision_id: int,
        kind: str,
        params: dict[str, Any],
        grid_points: int,
        author: str,
        token_name: str | None = None,
    ) -> int:
        """Persist a new queued job (before anything runs) and return its id; `token_name` is
        the API token it was submitted with."""
        with self._lock, session_scope(self._sessions) as session:
            job = Job(
                setup_revision_id=setup_revision_id,
                kind=kind,
                params=params,
                grid_points=grid_points,
                status="queued",
                progress=0.0,
                attempts=0,
                cancel_requested=False,
                author=author,
                token_name=token_name,
                created_at=utcnow(),
            )
            session.add(job)
            session.flush()
            job_id = job.id
        self._look_for_work = True
        return job_id

    def cancel(self, job_id: int) -> None:
        """Cancel a queued job at once, or ask a running one to stop (killed after a grace)."""
        with self._lock, session_scope(self._sessions) as session:
            job = session.get(Job, job_id)
            if job is None:
                raise NotFoundError(f"job {job_id} not found")
            if job.status in TERMINAL_STATUSES:
                raise ConflictError(f"job {job_id} is already {job.status}")
            job.cancel_requested = True
            if job.status == "queued":
                job.status = "cancelled"
                job.finished_at = utcnow()
            running = job.status == "running"
            state = job_state(job)
        if running:
            self._cancel_requests.put(job_id)
        else:
            self.events.publish(state)

    # --- the loop -----------------------------------------------------------------------------

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._dispatch()
                events = self.runner.poll(self._poll_interval)
                self._handle(events)
                self._apply_cancel_requests()
                self._enforce_cancel_grace()
            except Exception:
                # A database hiccup must not stop the supervisor; the next turn retries.
                log.exception("supervisor turn failed")
                self._look_for_work = True
                time.sleep(self._poll_interval)

    def _dispatch(self) -> None:
        now = time.monotonic()
        # Besides the wake-ups from submit and finished jobs, look now and then anyway, for
        # jobs another process (a migration, an operator) put in the table.
        if now - self._last_look >= _LOOK_INTERVAL_S:
            self._look_for_work = True
        if not self._look_for_work or self.runner.free_slots() <= 0:
            return
        self._last_look = now
        self._look_for_work = False
        while self.runner.free_slots() > 0:
            started = self._start_next()
            if not started:
                return

    def _start_next(self) -> bool:
        with self._lock, session_scope(self._sessions) as session:
            job = session.scalar(
                select(Job).where(Job.status == "queued").order_by(Job.id).limit(1)
            )
            if job is None:
                return False
            revision = session.get(SetupRevision, job.setup_revision_id)
            assert revision is not None
            hashes = sorted(set(revision_tyres(revision).values()))
            payload = {
                "job_id": job.id,
                "kind": job.kind,
                "params": job.params,
                "setup": revision.body,
                "setup_name": revision.name,
                "setup_sha256": revision.sha256,
                "tyres": tyre_texts(session, hashes),
                "tracks": track_texts(session, job_tracks(job.kind, job.params)),
            }
            job.status = "running"
            job.progress = 0.0
            job.error = None
            job.started_at = utcnow()
            job.attempts += 1
            job.runner = self.runner.name
            job_id = job.id
            state = job_state(job)
        self.events.publish(state)
        try:
            self.runner.start(job_id, payload)
        except Exception as exc:
            log.exception("could not start job %d", job_id)
            self._finish(job_id, "failed", error=f"could not start: {type(exc).__name__}: {exc}")
            return True
        self._running.add(job_id)
        return True

    def _handle(self, events: list[RunnerEvent]) -> None:
        for event in events:
            if event.kind == "progress" and event.progress is not None:
                self._pending_progress[event.job_id] = event.progress
                # Streams get every progress message; the database only a throttled share.
                self.events.publish(
                    {
                        "id": event.job_id,
                        "status": "running",
                        "progress": event.progress,
                        "error": None,
                    }
                )
            elif event.kind == "done" and event.output is not None:
                self._finish(event.job_id, "done", output=event.output)
            elif event.kind == "cancelled":
                # A study or optimisation stopped by its cancel keeps what it finished.
                self._finish(event.job_id, "cancelled", output=event.output)
            elif event.kind == "failed":
                self._finish(event.job_id, "failed", error=event.error or "failed")
        now = time.monotonic()
        if self._pending_progress and now - self._last_progress_write >= self._progress_interval:
            self._last_progress_write = now
            pending, self._pending_progress = self._pending_progress, {}
            with self._lock, session_scope(self._sessions) as session:
                for job_id, fraction in pending.items():
                    session.execute(
                        update(Job)
                        .where(Job.id == job_id, Job.status == "running")
                        .values(progress=fraction)
                    )

    def _finish(
        self,
        job_id: int,
        status: str,
        *,
        output: JobOutput | None = None,
        error: str | None = None,
    ) -> None:
        self._running.discard(job_id)
        self._cancel_deadlines.pop(job_id, None)
        self._pending_progress.pop(job_id, None)
        self._look_for_work = True
        try:
            self._store_outcome(job_id, status, output, error)
        except Exception as exc:
            # The outcome could not be stored (e.g. a result the database refuses): the job
            # must not stay `running` with no worker, so record the failure instead.
            log.exception("could not store the outcome of job %d", job_id)
            self._store_outcome(
                job_id, "failed", None, f"could not store the result: {type(exc).__name__}: {exc}"
            )
            status, error = "failed", "could not store the result"
        log.info("job %d %s%s", job_id, status, f": {error}" if error else "")

    def _store_outcome(
        self, job_id: int, status: str, output: JobOutput | None, error: str | None
    ) -> None:
        with self._lock, session_scope(self._sessions) as session:
            job = session.get(Job, job_id)
            if job is None:
                return
            state = job_state(job) | {
                "status": status,
                "progress": 1.0 if status == "done" else job.progress,
                "error": error,
            }
            job.status = status
            job.finished_at = utcnow()
            job.error = error
            if status == "done":
                job.progress = 1.0
            if status in ("done", "cancelled") and output is not None:
                revision = session.get(SetupRevision, job.setup_revision_id)
                assert revision is not None
                session.add(
                    Result(
                        job_id=job.id,
                        setup_revision_id=job.setup_revision_id,
                        kind=output.kind,
                        solver_version=output.solver_version,
                        tyre_sha256=sorted(set(revision_tyres(revision).values())),
                        track_sha256=result_track(job.kind, job.params),
                        params=job.params,
                        metrics=output.metrics,
                        size_bytes=output.size_bytes,
                        stored_bytes=len(output.body_zlib),
                        body_zlib=output.body_zlib,
                        created_at=utcnow(),
                    )
                )
        self.events.publish(state)

    def _apply_cancel_requests(self) -> None:
        while True:
            try:
                job_id = self._cancel_requests.get_nowait()
            except queue.Empty:
                return
            if job_id in self._running and job_id not in self._cancel_deadlines:
                self.runner.cancel(job_id)
                self._cancel_deadlines[job_id] = time.monotonic() + self._cancel_grace

    def _enforce_cancel_grace(self) -> None:
        now = time.monotonic()
        for job_id, deadline in list(self._cancel_deadlines.items()):
            if now >= deadline:
                self.runner.kill(job_id)
                # The kill is reported by the runner's next poll as a cancelled event.
                self._cancel_deadlines[job_id] = now + self._cancel_grace
