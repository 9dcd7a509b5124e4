"""kill -9 of the service with jobs queued and running: after a restart every job finishes, and
none twice. The local pool here, the Dask runner in `test_dask.py` (`kill_9_and_restart`)."""

from __future__ import annotations

import os
import time
from typing import Any

import httpx
from sqlalchemy import func, select

from cornerlab.service.db import make_engine, make_session_factory
from cornerlab.service.models import Result
from tests.service.conftest import EXAMPLES, ServiceProcess, wait_for

GRID_81 = {"start": -8.0, "stop": 8.0, "count": 81}
JOBS = 8


def _group_alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True


def kill_9_and_restart(service: ServiceProcess, running: int) -> None:
    """Submit 8 jobs, kill -9 the service once `running` of them run (the rest queued), start
    it again: all 8 finish, each with one result; the interrupted ones ran twice (attempts 2),
    the others once, and every result is the same (same input, exact)."""
    with httpx.Client(base_url=service.url, timeout=30) as client:
        setups = {s["name"]: s["id"] for s in client.get("/api/setups").json()["data"]}
        params = {"speed_kph": 100.0, "beta_deg": GRID_81, "steer_deg": GRID_81, "throttle": 0.0}
        ids = [
            client.post(
                "/api/jobs",
                json={"setup_id": setups["RWD GT car"], "kind": "ymd", "params": params},
            ).json()["id"]
            for _ in range(JOBS)
        ]
        deadline = time.monotonic() + 60
        while True:
            statuses = [client.get(f"/api/jobs/{i}").json()["status"] for i in ids]
            if statuses.count("running") == running:
                break
            assert time.monotonic() < deadline, f"never {running} running: {statuses}"
            time.sleep(0.02)
    assert statuses == ["running"] * running + ["queued"] * (JOBS - running), statuses
    group = service.kill_hard()
    # The orphaned workers and forkserver notice the service is gone and exit by themselves.
    deadline = time.monotonic() + 20
    while _group_alive(group) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group_alive(group)

    service.start()
    with httpx.Client(base_url=service.url, timeout=30) as client:
        jobs = [wait_for(client, i, timeout=300) for i in ids]
        assert [j["status"] for j in jobs] == ["done"] * JOBS
        assert [j["attempts"] for j in jobs] == [2] * running + [1] * (JOBS - running)
        bodies = [client.get(f"/api/jobs/{i}/result").json() for i in ids]
    assert all(body == bodies[0] for body in bodies)
    engine = make_engine(service.database_url)
    try:
        with make_session_factory(engine)() as session:
            per_job = session.execute(
                select(Result.job_id, func.count()).group_by(Result.job_id)
            ).all()
    finally:
        engine.dispose()
    # None finished twice: one result per job, no other.
    assert sorted(per_job) == [(i, 1) for i in sorted(ids)]


def test_jobs_survive_kill_9(service_factory: Any) -> None:
    service = service_factory(env={"CORNERLAB_WORKERS": "2"})
    service.start("--load-examples", str(EXAMPLES))
    kill_9_and_restart(service, running=2)
