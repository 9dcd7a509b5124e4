"""docker-compose.yml and the Dockerfile: services, environment wiring, and commands that exist."""

from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest
import yaml
from sqlalchemy import inspect

from cornerlab.cli import build_parser
from cornerlab.service.db import make_engine
from tests.service.conftest import CORNERLAB, REPO

BIN = CORNERLAB.parent


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    return data


def _env(service: dict[str, Any]) -> dict[str, str]:
    env = service.get("environment") or {}
    return {str(k): str(v) for k, v in env.items()}


def _api_steps(compose: dict[str, Any]) -> list[list[str]]:
    command = compose["services"]["api"]["command"]
    assert command[:2] == ["sh", "-c"]
    return [shlex.split(step) for step in command[2].split("&&")]


def test_services_and_wiring(compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert set(services) == {"api", "scheduler", "worker", "postgres"}
    api_env = _env(services["api"])
    database = urlsplit(api_env["CORNERLAB_DATABASE_URL"])
    pg_env = _env(services["postgres"])
    assert database.scheme == "postgresql+psycopg"
    assert database.hostname == "postgres"
    assert (database.username, database.password) == (
        pg_env["POSTGRES_USER"],
        pg_env["POSTGRES_PASSWORD"],
    )
    assert database.path == "/" + pg_env["POSTGRES_DB"]
    scheduler = urlsplit(api_env["CORNERLAB_DASK_SCHEDULER"])
    assert scheduler.hostname == "scheduler"
    scheduler_command = services["scheduler"]["command"]
    assert scheduler_command[:2] == ["dask", "scheduler"]
    assert scheduler_command[scheduler_command.index("--port") + 1] == str(scheduler.port)
    worker_command = services["worker"]["command"]
    assert worker_command[:2] == ["dask", "worker"]
    assert worker_command[2] == api_env["CORNERLAB_DASK_SCHEDULER"]
    assert services["api"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    # The api publishes its port on the host's loopback only.
    assert services["api"]["ports"] == ["127.0.0.1:8000:8000"]


def test_api_migrates_then_serves(compose: dict[str, Any]) -> None:
    steps = _api_steps(compose)
    assert steps[0] == ["alembic", "upgrade", "head"]
    assert steps[-1][:2] == ["cornerlab", "serve"]
    parser = build_parser()
    for step in steps[1:]:
        assert step[0] == "cornerlab"
        parser.parse_args(step[1:])  # exits (SystemExit) on an unknown option
    serve = parser.parse_args(steps[-1][1:])
    assert serve.host == "0.0.0.0" and serve.port == 8000
    assert (REPO / serve.load_examples).is_dir()


def test_commands_exist() -> None:
    for name in ("alembic", "cornerlab", "dask"):
        assert (BIN / name).is_file(), name
    for args in (["dask", "scheduler", "--help"], ["dask", "worker", "--help"]):
        done = subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, timeout=120)
        assert done.returncode == 0, done.stderr


def test_alembic_command_line_migrates_the_configured_database(tmp_path: Path) -> None:
    # What the api container runs first, here against SQLite instead of PostgreSQL.
    url = f"sqlite:///{tmp_path / 'compose.db'}"
    subprocess.run(
        [str(BIN / "alembic"), "upgrade", "head"],
        cwd=REPO,
        check=True,
        timeout=120,
        env={**os.environ, "CORNERLAB_DATABASE_URL": url},
        capture_output=True,
    )
    engine = make_engine(url)
    try:
        assert {"setups", "jobs", "results", "api_tokens"} <= set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_dockerfile_installs_the_scale_extra_from_files_that_exist() -> None:
    lines = (REPO / "Dockerfile").read_text().splitlines()
    copies = [line.split()[1:-1] for line in lines if line.startswith("COPY ")]
    for sources in copies:
        for source in sources:
            assert (REPO / source).exists(), source
    assert any("pip install" in line and "[scale]" in line for line in lines)
    extras = (REPO / "pyproject.toml").read_text()
    assert "psycopg" in extras and "distributed" in extras
