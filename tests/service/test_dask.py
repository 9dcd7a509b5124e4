"""Scale-out: the same job function on a Dask distributed cluster (an in-process LocalCluster)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import distributed
import pytest
from sqlalchemy.orm import Session, sessionmaker

from cornerlab.service.db import session_scope
from cornerlab.service.jobs import execute, result_json
from cornerlab.service.models import Job
from cornerlab.service.runner import DaskRunner, LocalRunner, make_runner
from cornerlab.service.seed import load_examples
from cornerlab.service.store import get_revision, result_bytes, revision_tyres, tyre_texts
from cornerlab.service.supervisor import Supervisor
from tests.service.conftest import EXAMPLES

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
