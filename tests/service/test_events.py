"""Server-sent events: pushed by the supervisor to every stream of a job (streams do not poll
the database), at most N streams per client, and every stream of a finished job closed.

The service runs in this process (uvicorn in a thread) so the test can count the SQL
statements it executes; the jobs are `job_functions.counting`, submitted to the supervisor.
"""

from __future__ import annotations

import json
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from fastapi import FastAPI
from sqlalchemy import Engine, event

from cornerlab.service.app import create_app
from cornerlab.service.db import migrate
from cornerlab.service.models import Job, Setup, SetupRevision, utcnow
from cornerlab.service.settings import Settings
from cornerlab.service.supervisor import Supervisor
from tests.service import job_functions
from tests.service.conftest import ALEMBIC_DIR, EXAMPLES, free_port

STREAMS = 30
MAX_PER_CLIENT = 32


@dataclass
class Live:
    url: str
    app: FastAPI
    revision_id: int
    statements: list[str] = field(default_factory=list)

    @property
    def supervisor(self) -> Supervisor:
        supervisor: Supervisor = self.app.state.supervisor
        return supervisor

    def submit(self, **params: Any) -> int:
        return self.supervisor.submit(
            setup_revision_id=self.revision_id,
            kind="test",
            params=params,
            grid_points=1,
            author="t",
        )


@pytest.fixture
def live(tmp_path: Path) -> Iterator[Live]:
    url = f"sqlite:///{tmp_path / 'events.db'}"
    migrate(url, ALEMBIC_DIR)
    settings = Settings(
        database_url=url,
        workers=1,
        max_event_streams_per_client=MAX_PER_CLIENT,
        progress_write_interval_s=0.25,
    )
    app = create_app(settings, job_function=job_functions.counting)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    with app.state.sessions() as session:
        setup = Setup(name="t", author="t", created_at=utcnow(), latest_revision=1)
        session.add(setup)
        session.flush()
        revision = SetupRevision(
            setup_id=setup.id,
            revision=1,
            author="t",
            note="",
            created_at=utcnow(),
            name="t",
            sha256="0" * 64,
            body={"name": "t"},
        )
        session.add(revision)
        session.commit()
        revision_id = revision.id
    live = Live(url=f"http://127.0.0.1:{port}", app=app, revision_id=revision_id)
    engine: Engine = app.state.sessions.kw["bind"]

    def count(_conn: Any, _cursor: Any, statement: str, *_args: Any) -> None:
        live.statements.append(statement)

    event.listen(engine, "before_cursor_execute", count)
    try:
        yield live
    finally:
        server.should_exit = True
        thread.join(timeout=60)


def _read_events(url: str, out: list[tuple[str, dict[str, Any]]], timeout: float = 60) -> None:
    """Follow a stream to its end, appending (event name, data)."""
    with httpx.stream("GET", url, timeout=timeout) as stream:
        assert stream.status_code == 200, stream.read()
        name = ""
        for line in stream.iter_lines():
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                out.append((name, json.loads(line.removeprefix("data: "))))


def _wait_running(live: Live, job_id: int) -> None:
    deadline = time.monotonic() + 30
    while True:
        with live.app.state.sessions() as session:
            job = session.get(Job, job_id)
            if job is not None and job.status == "running":
                return
        assert time.monotonic() < deadline, "the job did not start"
        time.sleep(0.05)


def test_idle_streams_do_not_poll_and_every_stream_gets_the_pushes(live: Live) -> None:
    job_id = live.submit(steps=40, step_s=0.1)  # 4 s of progress
    _wait_running(live, job_id)
    received: list[list[tuple[str, dict[str, Any]]]] = [[] for _ in range(STREAMS)]
    readers = [
        threading.Thread(target=_read_events, args=(f"{live.url}/api/jobs/{job_id}/events", out))
        for out in received
    ]
    for reader in readers:
        reader.start()
    deadline = time.monotonic() + 30
    while not all(received):  # each stream has read the job once and sent its first event
        assert time.monotonic() < deadline, "the streams did not open"
        time.sleep(0.02)
    # With every stream open, 2 s of SQL: the supervisor's own throttled progress writes only
    # (4 per second, a few statements each). Streams that polled every 0.2 s would add
    # 30 streams x 5 polls x 2 s = 300 SELECTs.
    live.statements.clear()
    time.sleep(2.0)
    during = list(live.statements)
    assert len(during) < 60, during[:10]
    assert not any("FROM jobs" in s and "SELECT" in s for s in during), during[:10]
    for reader in readers:
        reader.join(timeout=60)
    for events in received:
        names = [name for name, _ in events]
        # Progress as it happened (more than a first and a last state), then the end.
        assert names[-1] == "end" and events[-1][1]["status"] == "done"
        assert names.count("progress") >= 5 and set(names[:-1]) == {"progress"}
        progress = [data["progress"] for _, data in events]
        assert progress == sorted(progress) and progress[-1] == 1.0
    # Every stream of the finished job is closed and forgotten.
    assert live.supervisor.events.streams() == 0


def test_streams_per_client_are_capped(live: Live) -> None:
    job_id = live.submit(steps=60, step_s=0.1)
    _wait_running(live, job_id)
    url = f"{live.url}/api/jobs/{job_id}/events"
    with httpx.Client(timeout=30) as client:
        opened = [client.stream("GET", url) for _ in range(MAX_PER_CLIENT)]
        responses = [stream.__enter__() for stream in opened]
        try:
            assert [r.status_code for r in responses] == [200] * MAX_PER_CLIENT
            refused = httpx.get(url, timeout=30)
            assert refused.status_code == 429
            [error] = refused.json()["detail"]
            assert error["type"] == "too_many_requests"
            assert f"at most {MAX_PER_CLIENT} event streams" in error["msg"]
        finally:
            opened[0].__exit__(None, None, None)
        # A closed stream frees its place.
        deadline = time.monotonic() + 10
        while live.supervisor.events.streams(job_id) >= MAX_PER_CLIENT:
            assert time.monotonic() < deadline, "the closed stream kept its place"
            time.sleep(0.02)
        with client.stream("GET", url) as again:
            assert again.status_code == 200
        for stream in opened[1:]:
            stream.__exit__(None, None, None)
    live.supervisor.cancel(job_id)


def test_a_finished_job_answers_its_end_and_closes(live: Live) -> None:
    job_id = live.submit(steps=1, step_s=0.01)
    deadline = time.monotonic() + 30
    events: list[tuple[str, dict[str, Any]]] = []
    while True:
        events.clear()
        _read_events(f"{live.url}/api/jobs/{job_id}/events", events, timeout=30)
        if len(events) == 1:
            break
        assert time.monotonic() < deadline
    assert events[0][0] == "end" and events[0][1]["status"] == "done"
    assert live.supervisor.events.streams() == 0
    missing = httpx.get(f"{live.url}/api/jobs/999/events", timeout=30)
    assert missing.status_code == 404 and live.supervisor.events.streams() == 0


def test_a_stopping_service_ends_its_streams(live: Live) -> None:
    job_id = live.submit(steps=600, step_s=0.1)
    _wait_running(live, job_id)
    events: list[tuple[str, dict[str, Any]]] = []
    reader = threading.Thread(
        target=_read_events, args=(f"{live.url}/api/jobs/{job_id}/events", events)
    )
    reader.start()
    deadline = time.monotonic() + 30
    while live.supervisor.events.streams(job_id) < 1:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    live.supervisor.events.close()
    reader.join(timeout=10)
    assert not reader.is_alive(), "the stream stayed open"
    assert events and events[-1][0] == "progress"
    live.supervisor.cancel(job_id)


def test_ctrl_c_is_not_held_up_by_an_open_stream(service_factory: Any) -> None:
    service = service_factory(env={"CORNERLAB_WORKERS": "1"})
    service.start("--load-examples", str(EXAMPLES))
    grid = {"start": -8.0, "stop": 8.0, "count": 41}
    with httpx.Client(base_url=service.url, timeout=30) as client:
        setup_id = client.get("/api/setups").json()["data"][0]["id"]
        # The point-by-point reference method on 41 x 41 runs far longer than this test.
        job = client.post(
            "/api/jobs",
            json={
                "setup_id": setup_id,
                "kind": "ymd",
                "params": {
                    "speed_kph": 100,
                    "beta_deg": grid,
                    "steer_deg": grid,
                    "method": "reference",
                },
            },
        ).json()
    events: list[tuple[str, dict[str, Any]]] = []
    reader = threading.Thread(
        target=_read_events, args=(f"{service.url}/api/jobs/{job['id']}/events", events)
    )
    reader.start()
    deadline = time.monotonic() + 30
    while not events:
        assert time.monotonic() < deadline, "no first event"
        time.sleep(0.05)
    started = time.monotonic()
    assert service.process is not None
    service.process.send_signal(signal.SIGINT)
    service.process.wait(timeout=30)
    reader.join(timeout=10)
    # uvicorn waits for open connections before it stops the app: the stream is ended first.
    assert time.monotonic() - started < 15 and not reader.is_alive()
    service.process = None
