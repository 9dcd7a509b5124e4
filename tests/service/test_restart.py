"""kill -9 of the service with jobs queued and running: after a restart every job finishes."""

from __future__ import annotations

import os
import time
from typing import Any

import httpx

from tests.service.conftest import EXAMPLES, wait_for

GRID_41 = {"start": -8.0, "stop": 8.0, "count": 41}


def _group_alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True


def test_jobs_survive_kill_9(service_factory: Any) -> None:
    service = service_factory(env={"CORNERLAB_WORKERS": "1"})
    service.start("--load-examples", str(EXAMPLES))
    with httpx.Client(base_url=service.url, timeout=30) as client:
        setups = {s["name"]: s["id"] for s in client.get("/api/setups").json()["data"]}
        params = {"speed_kph": 100.0, "beta_deg": GRID_41, "steer_deg": GRID_41, "throttle": 0.0}
        ids = [
            client.post(
                "/api/jobs",
                json={"setup_id": setups["RWD GT car"], "kind": "ymd", "params": params},
            ).json()["id"]
            for _ in range(3)
        ]
        deadline = time.monotonic() + 60
        while client.get(f"/api/jobs/{ids[0]}").json()["status"] != "running":
            assert time.monotonic() < deadline, "first job never started"
            time.sleep(0.02)
        statuses = [client.get(f"/api/jobs/{i}").json()["status"] for i in ids]
    assert statuses == ["running", "queued", "queued"]
    group = service.kill_hard()

    # The orphaned worker and forkserver notice the service is gone and exit by themselves.
    deadline = time.monotonic() + 20
    while _group_alive(group) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group_alive(group)

    service.start()
    with httpx.Client(base_url=service.url, timeout=30) as client:
        jobs = [wait_for(client, i, timeout=180) for i in ids]
        assert [j["status"] for j in jobs] == ["done"] * 3
        assert [j["attempts"] for j in jobs] == [2, 1, 1]
        bodies = [client.get(f"/api/jobs/{i}/result").json() for i in ids]
    # The re-run job computed the same result as the two that ran once (same input, exact).
    assert bodies[0] == bodies[1] == bodies[2]
