"""The supervisor and the local process pool, in-process against a real SQLite file.

Job functions from `job_functions` stand in for the solver so every path can be driven: normal
completion with progress, a worker killed by a signal, a job that raises, cooperative and forced
cancellation, and recovery of jobs a dead service left running.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from cornerlab.service.jobs import JobFunction
from cornerlab.service.models import Job, Setup, SetupRevision, utcnow
from cornerlab.service.runner import LocalRunner
from cornerlab.service.store import result_body
from cornerlab.service.supervisor import Supervisor
from tests.service import job_functions

# Generous bound for jobs of a few tenths of a second on a shared 2-core machine.
TIMEOUT_S = 60.0


def _revision(sessions: sessionmaker[Session]) -> int:
    with sessions() as session:
        setup = Setup(name="test", author="test", created_at=utcnow(), latest_revision=1)
        session.add(setup)
        session.flush()
        revision = SetupRevision(
            setup_id=setup.id,
            revision=1,
            parent_revision=None,
            author="test",
            note="",
            created_at=utcnow(),
            name="test",
            sha256="0" * 64,
            body={"name": "test"},
        )
        session.add(revision)
        session.commit()
        return revision.id


def _submit(supervisor: Supervisor, revision_id: int, **params: Any) -> int:
    return supervisor.submit(
        setup_revision_id=revision_id, kind="test", params=params, grid_points=1, author="t"
    )


def _wait(sessions: sessionmaker[Session], job_ids: list[int]) -> dict[int, Job]:
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        with sessions() as session:
            jobs = {j.id: j for j in session.scalars(select(Job).where(Job.id.in_(job_ids)))}
            if all(j.status not in ("queued", "running") for j in jobs.values()):
                for job in jobs.values():
                    # Load what the tests read after the session closes (the body is deferred).
                    if job.result is not None:
                        _ = job.result.body_zlib
                return jobs
        time.sleep(0.05)
    raise AssertionError(f"jobs {job_ids} did not finish in {TIMEOUT_S} s")


@pytest.fixture
def make_supervisor(sessions: sessionmaker[Session]) -> Iterator[Any]:
    made: list[Supervisor] = []

    def make(job_function: JobFunction, workers: int = 2, grace: float = 5.0) -> Supervisor:
        supervisor = Supervisor(
            sessions,
            LocalRunner(workers=workers, job_function=job_function),
            poll_interval_s=0.05,
            progress_write_interval_s=0.0,
            cancel_grace_s=grace,
        )
        made.append(supervisor)
        return supervisor

    yield make
    for supervisor in made:
        supervisor.stop()


def test_jobs_finish_with_results_and_provenance(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    supervisor = make_supervisor(job_functions.counting)
    supervisor.start()
    ids = [_submit(supervisor, revision_id, steps=4, step_s=0.02) for _ in range(5)]
    jobs = _wait(sessions, ids)
    assert {j.status for j in jobs.values()} == {"done"}
    for job in jobs.values():
        assert job.progress == 1.0
        assert job.runner == "local"
        assert job.attempts == 1
        assert job.result is not None
        assert job.result.params == {"steps": 4, "step_s": 0.02}
        assert result_body(job.result)["metrics"]["steps"] == 4
        # Workers are processes, not threads of the service.
        assert job.result.metrics["pid"] != __import__("os").getpid()


def test_crashed_worker_fails_only_its_job_and_pool_recovers(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    supervisor = make_supervisor(job_functions.crashing, workers=2)
    supervisor.start()
    crash = _submit(supervisor, revision_id, crash=True)
    others = [_submit(supervisor, revision_id, steps=3, step_s=0.05) for _ in range(4)]
    jobs = _wait(sessions, [crash, *others])
    assert jobs[crash].status == "failed"
    assert "signal 9" in (jobs[crash].error or "")
    assert [jobs[i].status for i in others] == ["done"] * 4
    # The pool keeps working after the crash: a later job still runs.
    later = _submit(supervisor, revision_id, steps=1, step_s=0.01)
    assert _wait(sessions, [later])[later].status == "done"


def test_raising_job_records_the_error(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    supervisor = make_supervisor(job_functions.raising)
    supervisor.start()
    job_id = _submit(supervisor, revision_id)
    job = _wait(sessions, [job_id])[job_id]
    assert job.status == "failed"
    assert "ValueError: the test job failed on purpose" in (job.error or "")
    assert job.result is None


def test_cancel_queued_and_running_jobs(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    supervisor = make_supervisor(job_functions.counting, workers=1)
    supervisor.start()
    running = _submit(supervisor, revision_id, steps=200, step_s=0.05)
    queued = _submit(supervisor, revision_id, steps=1, step_s=0.01)
    deadline = time.monotonic() + TIMEOUT_S
    while True:
        with sessions() as session:
            job = session.get(Job, running)
            assert job is not None
            if job.status == "running" and job.progress > 0:
                break
        assert time.monotonic() < deadline
        time.sleep(0.05)
    supervisor.cancel(queued)
    with sessions() as session:
        job = session.get(Job, queued)
        assert job is not None and job.status == "cancelled"
    started = time.monotonic()
    supervisor.cancel(running)
    jobs = _wait(sessions, [running])
    assert jobs[running].status == "cancelled"
    # Cooperative: it stops within a step or two (0.05 s each), far inside the 5 s grace.
    assert time.monotonic() - started < 3.0
    assert jobs[running].progress < 1.0


def test_job_ignoring_cancel_is_killed_after_the_grace(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    supervisor = make_supervisor(job_functions.stubborn, workers=1, grace=0.5)
    supervisor.start()
    job_id = _submit(supervisor, revision_id)
    while True:
        with sessions() as session:
            job = session.get(Job, job_id)
            if job is not None and job.status == "running":
                break
        time.sleep(0.05)
    started = time.monotonic()
    supervisor.cancel(job_id)
    job = _wait(sessions, [job_id])[job_id]
    assert job.status == "cancelled"
    # Killed after the 0.5 s grace, long before the job's own 60 s.
    assert time.monotonic() - started < 10.0


def test_recover_requeues_interrupted_jobs(
    sessions: sessionmaker[Session], make_supervisor: Any
) -> None:
    revision_id = _revision(sessions)
    with sessions() as session:
        for status, cancel in (("running", False), ("queued", False), ("running", True)):
            session.add(
                Job(
                    setup_revision_id=revision_id,
                    kind="test",
                    params={"steps": 1},
                    grid_points=1,
                    status=status,
                    progress=0.4,
                    attempts=1 if status == "running" else 0,
                    cancel_requested=cancel,
                    author="t",
                    created_at=utcnow(),
                )
            )
        session.commit()
        ids = list(session.scalars(select(Job.id).order_by(Job.id)))
    supervisor = make_supervisor(job_functions.counting)
    supervisor.start()
    jobs = _wait(sessions, ids)
    assert [jobs[i].status for i in ids] == ["done", "done", "cancelled"]
    assert [jobs[i].attempts for i in ids] == [2, 1, 1]
