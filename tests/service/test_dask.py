"""Scale-out: the same job function on a Dask distributed cluster (an in-process LocalCluster)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import distributed
import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from cornerlab.service.db import session_scope
from cornerlab.service.jobs import execute, result_json
from cornerlab.service.models import Job
from cornerlab.service.runner import DaskRunner, LocalRunner, make_runner
from cornerlab.service.seed import load_examples
from cornerlab.service.store import get_revision, result_bytes, revision_tyres, tyre_texts
from cornerlab.service.supervisor import Supervisor
from tests.service import job_functions
from tests.service.conftest import EXAMPLES, REPO, free_port
from tests.service.test_restart import kill_9_and_restart

PARAMS = {
    "speed_kph": 90.0,
    "beta_deg": {"start": -4.0, "stop": 4.0, "count": 3},
    "steer_deg": {"start": -4.0, "stop": 4.0, "count": 3},
    "throttle": 0.0,
    "method": "fast",
    "tangential_accel_mps2": None,
}


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as local:
        yield local


def test_runner_selection(cluster: Any) -> None:
    assert isinstance(
        make_runner(dask_scheduler=None, workers=1, job_function=execute), LocalRunner
    )
    runner = make_runner(dask_scheduler=cluster.scheduler_address, workers=1, job_function=execute)
    try:
        assert isinstance(runner, DaskRunner) and runner.name == "dask"
    finally:
        runner.shutdown()


def test_job_runs_on_dask_with_the_local_result(
    cluster: Any, sessions: sessionmaker[Session]
) -> None:
    with session_scope(sessions) as session:
        load_examples(session, EXAMPLES)
    with sessions() as session:
        revision = get_revision(session, 1)
        payload = {
            "job_id": 0,
            "kind": "ymd",
            "params": PARAMS,
            "setup": revision.body,
            "setup_name": revision.name,
            "setup_sha256": revision.sha256,
            "tyres": tyre_texts(session, list(revision_tyres(revision).values())),
        }
        revision_id = revision.id
    runner = DaskRunner(cluster.scheduler_address, execute, max_in_flight=2)
    supervisor = Supervisor(sessions, runner, poll_interval_s=0.05)
    supervisor.start()
    try:
        job_id = supervisor.submit(
            setup_revision_id=revision_id, kind="ymd", params=PARAMS, grid_points=9, author="t"
        )
        deadline = time.monotonic() + 120
        while True:
            with sessions() as session:
                job = session.get(Job, job_id)
                assert job is not None
                if job.status not in ("queued", "running"):
                    assert job.status == "done", job.error
                    assert job.runner == "dask" and job.result is not None
                    stored = result_bytes(job.result).decode("utf-8")
                    break
            assert time.monotonic() < deadline
            time.sleep(0.1)
    finally:
        supervisor.stop()
    # Byte for byte the JSON a local worker (or the command line) writes for the same payload.
    assert stored == result_json(execute(payload, lambda f: None, lambda: False))


class DaskCluster:
    """A `dask scheduler` and a `dask worker` (with its nanny) as processes of their own, as
    in docker-compose: they outlive a killed service, and a killed worker is restarted by its
    nanny. Dask's own rule applies to a task whose worker died: it is run again on a live
    worker, and fails (`KilledWorker`) once it has taken 4 workers down."""

    def __init__(self, tmp: Path, threads: int) -> None:
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = {
            **os.environ,
            # The workers import the test job functions (tests.service.job_functions).
            "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        }
        log = (tmp / "dask.log").open("ab")
        dask = str(Path(sys.executable).with_name("dask"))
        self.processes = [
            subprocess.Popen(
                [
                    dask,
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                    "--no-dashboard",
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                cwd=REPO,
                start_new_session=True,
            )
        ]
        self.processes.append(
            subprocess.Popen(
                [
                    dask,
                    "worker",
                    self.address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    str(threads),
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                cwd=REPO,
                start_new_session=True,
            )
        )
        with distributed.Client(self.address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)

    def stop(self) -> None:
        for process in reversed(self.processes):
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            process.wait(timeout=30)


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[Any]:
    made: list[DaskCluster] = []

    def make(threads: int) -> DaskCluster:
        made.append(DaskCluster(tmp_path, threads))
        return made[-1]

    yield make
    for cluster in made:
        cluster.stop()


def test_a_killed_dask_worker_fails_its_job_and_the_pool_recovers(
    dask_cluster: Any, sessions: sessionmaker[Session]
) -> None:
    cluster = dask_cluster(threads=1)
    with session_scope(sessions) as session:
        load_examples(session, EXAMPLES)
    with sessions() as session:
        revision_id = get_revision(session, 1).id
    runner = DaskRunner(cluster.address, job_functions.crashing, max_in_flight=2)
    supervisor = Supervisor(sessions, runner, poll_interval_s=0.05)
    supervisor.start()
    try:
        crash = supervisor.submit(
            setup_revision_id=revision_id,
            kind="test",
            params={"crash": True},
            grid_points=1,
            author="t",
        )
        [crashed] = _wait_jobs(sessions, [crash]).values()
        assert crashed.status == "failed"
        assert "KilledWorker" in (crashed.error or ""), crashed.error
        # The nanny starts a new worker process; the next job runs on it.
        later = supervisor.submit(
            setup_revision_id=revision_id,
            kind="test",
            params={"steps": 2, "step_s": 0.01},
            grid_points=1,
            author="t",
        )
        [done] = _wait_jobs(sessions, [later], timeout=120).values()
        assert done.status == "done" and done.runner == "dask", done.error
    finally:
        supervisor.stop()


def _wait_jobs(
    sessions: sessionmaker[Session], ids: list[int], timeout: float = 120
) -> dict[int, Job]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with sessions() as session:
            jobs = {j.id: j for j in session.scalars(select(Job).where(Job.id.in_(ids)))}
            if all(j.status not in ("queued", "running") for j in jobs.values()):
                return jobs
        time.sleep(0.1)
    raise AssertionError(f"jobs {ids} did not finish in {timeout} s")


def test_jobs_survive_kill_9_with_the_dask_runner(dask_cluster: Any, service_factory: Any) -> None:
    # Two threads on the one worker run two jobs; the runner keeps 4 x CORNERLAB_WORKERS = 4
    # jobs at the cluster (`running` to the service: two computing, two waiting there) and the
    # other four wait in the database.
    cluster = dask_cluster(threads=2)
    service = service_factory(
        env={"CORNERLAB_WORKERS": "1", "CORNERLAB_DASK_SCHEDULER": cluster.address}
    )
    service.start("--load-examples", str(EXAMPLES))
    kill_9_and_restart(service, running=4)
