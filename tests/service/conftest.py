"""Fixtures of the service tests: migrated SQLite files and a real `cornerlab serve` process."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy.orm import Session, sessionmaker

from cornerlab.service.db import make_engine, make_session_factory, migrate

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples" / "setups"
ALEMBIC_DIR = REPO / "alembic"
CORNERLAB = Path(sys.executable).with_name("cornerlab")


@pytest.fixture
def database_url(tmp_path: Path) -> str:
    """A freshly migrated SQLite file."""
    url = f"sqlite:///{tmp_path / 'service.db'}"
    migrate(url, ALEMBIC_DIR)
    return url


@pytest.fixture
def sessions(database_url: str) -> Iterator[sessionmaker[Session]]:
    engine = make_engine(database_url)
    yield make_session_factory(engine)
    engine.dispose()


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


class ServiceProcess:
    """`cornerlab serve` in a subprocess on a temporary SQLite file."""

    def __init__(self, database_url: str, log_path: Path, env: dict[str, str] | None = None):
        self.database_url = database_url
        self.log_path = log_path
        self.env = {**os.environ, **(env or {})}
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen[bytes] | None = None
        self.dead_groups: list[int] = []

    def start(self, *extra: str, timeout: float = 60.0) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        log = self.log_path.open("ab")
        self.process = subprocess.Popen(
            [
                str(CORNERLAB),
                "serve",
                "--port",
                str(self.port),
                "--database-url",
                self.database_url,
                *extra,
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=self.env,
            cwd=self.log_path.parent,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"serve exited:\n{self.log_path.read_text()}")
            try:
                if httpx.get(f"{self.url}/api/health", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"serve did not come up:\n{self.log_path.read_text()}")

    def kill_hard(self) -> int:
        """kill -9 the service process alone (its workers are left to notice); returns its pid."""
        assert self.process is not None
        pid = self.process.pid
        self.process.kill()
        self.process.wait(timeout=30)
        self.process = None
        self.dead_groups.append(pid)
        return pid

    def stop(self) -> None:
        for group in self.dead_groups:
            try:
                os.killpg(group, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=30)
        self.process = None


@pytest.fixture
def service_factory(tmp_path: Path) -> Iterator[Any]:
    started: list[ServiceProcess] = []

    def factory(env: dict[str, str] | None = None) -> ServiceProcess:
        service = ServiceProcess(
            f"sqlite:///{tmp_path / 'served.db'}", tmp_path / "serve.log", env=env
        )
        started.append(service)
        return service

    yield factory
    for service in started:
        service.stop()


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    """One service with the three reference setups loaded, shared by a test module."""
    tmp = tmp_path_factory.mktemp("served")
    service = ServiceProcess(
        f"sqlite:///{tmp / 'served.db'}", tmp / "serve.log", env={"CORNERLAB_WORKERS": "2"}
    )
    service.start("--load-examples", str(EXAMPLES))
    yield service
    service.stop()


def wait_for(client: httpx.Client, job_id: int, timeout: float = 120.0) -> dict[str, Any]:
    """Poll a job until it leaves queued/running."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        body: dict[str, Any] = client.get(f"/api/jobs/{job_id}").json()
        if body["status"] not in ("queued", "running"):
            return body
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still {body['status']} after {timeout} s")


def example_body(name: str) -> dict[str, Any]:
    body: dict[str, Any] = json.loads((EXAMPLES / name).read_text())
    return body
