"""The service on a real PostgreSQL server: migrations up, down and up, then a REST round trip.

A throw-away cluster is created in a temporary directory (initdb, then pg_ctl on a free loopback
port with its socket in that directory) and removed at the end. `make test` installs the Debian
`postgresql` package when initdb/pg_ctl are missing, so this test always runs.
"""

from __future__ import annotations

import copy
import datetime as dt
import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import psycopg
import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from cornerlab.service.db import Base, alembic_config, make_engine
from cornerlab.service.jobs import execute
from tests.service.conftest import (
    ALEMBIC_DIR,
    REPO,
    ServiceProcess,
    example_body,
    free_port,
    wait_for,
)
from tests.service.test_concurrency import concurrent_revisions, stale_revision_conflicts
from tests.service.test_migrations import TABLES, check_0004

TYRE_FILE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -4.0, "stop": 4.0, "count": 5},
    "steer_deg": {"start": -4.0, "stop": 4.0, "count": 3},
    "throttle": 0.0,
}


def _postgres_binary(name: str) -> str:
    found = shutil.which(name)
    if found:
        return found
    # Debian keeps the server binaries out of PATH, one directory per major version.
    candidates = sorted(
        glob.glob(f"/usr/lib/postgresql/*/bin/{name}"),
        key=lambda p: int(Path(p).parts[-3]) if Path(p).parts[-3].isdigit() else 0,
    )
    if not candidates:
        raise RuntimeError(
            f"{name} not found in PATH or /usr/lib/postgresql/*/bin: run `make system-deps`"
        )
    return candidates[-1]


@dataclass
class Cluster:
    """A running throw-away PostgreSQL cluster."""

    port: int
    user: str
    root: Path

    def url(self, database: str, driver: str = "postgresql+psycopg") -> str:
        return f"{driver}://{self.user}@127.0.0.1:{self.port}/{database}"

    def create_database(self, name: str) -> str:
        with psycopg.connect(
            host="127.0.0.1", port=self.port, user=self.user, dbname="postgres", autocommit=True
        ) as connection:
            connection.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    initdb, pg_ctl = _postgres_binary("initdb"), _postgres_binary("pg_ctl")
    # Not under pytest's tmp_path: its parents are private to root, and the server must be able
    # to reach its data directory when it runs as the `postgres` user.
    root = Path(tempfile.mkdtemp(prefix="cornerlab-pg-"))
    prefix: list[str] = []
    if os.geteuid() == 0:
        # PostgreSQL refuses to run as root.
        try:
            owner = pwd.getpwnam("postgres")
        except KeyError as exc:
            raise RuntimeError(
                "running as root needs the `postgres` user of the Debian "
                "postgresql package: run `make system-deps`"
            ) from exc
        os.chown(root, owner.pw_uid, owner.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    data, log = root / "data", root / "server.log"
    user = "cornerlab"
    port = free_port()
    subprocess.run(
        [
            *prefix,
            initdb,
            "-D",
            str(data),
            "-U",
            user,
            "--auth=trust",
            "-E",
            "UTF8",
            "--no-sync",
            "--no-instructions",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    # fsync off: the data is thrown away, and it keeps the test fast on a shared disk.
    options = f"-h 127.0.0.1 -p {port} -k {root} -c fsync=off -c full_page_writes=off"
    started = subprocess.run(
        [
            *prefix,
            pg_ctl,
            "-D",
            str(data),
            "-l",
            str(log),
            "-o",
            options,
            "-w",
            "-t",
            "60",
            "start",
        ],
        capture_output=True,
        timeout=120,
    )
    if started.returncode != 0:
        detail = log.read_text() if log.exists() else ""
        shutil.rmtree(root, ignore_errors=True)
        raise RuntimeError(f"pg_ctl start failed: {started.stderr.decode()}\n{detail}")
    try:
        yield Cluster(port=port, user=user, root=root)
    finally:
        subprocess.run(
            [*prefix, pg_ctl, "-D", str(data), "-m", "fast", "-w", "stop"],
            capture_output=True,
            timeout=120,
        )
        shutil.rmtree(root, ignore_errors=True)


def _table_names(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_migrations_upgrade_downgrade_upgrade(cluster: Cluster) -> None:
    url = cluster.create_database("migrations")
    config = alembic_config(url, ALEMBIC_DIR)
    command.upgrade(config, "head")
    assert TABLES <= _table_names(url)
    command.downgrade(config, "base")
    assert _table_names(url) == {"alembic_version"}
    command.upgrade(config, "head")
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            # On the real server too, the migrated schema is exactly the models' schema.
            assert compare_metadata(context, Base.metadata) == []
            assert connection.exec_driver_sql("SELECT version_num FROM alembic_version").scalar()
    finally:
        engine.dispose()


@pytest.fixture(scope="module")
def pg_service(
    cluster: Cluster, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[ServiceProcess]:
    url = cluster.create_database("served")
    tmp = tmp_path_factory.mktemp("pg-served")
    service = ServiceProcess(url, tmp / "serve.log", env={"CORNERLAB_WORKERS": "1"})
    service.start()
    yield service
    service.stop()


def test_serve_round_trip_on_postgresql(pg_service: ServiceProcess) -> None:
    with httpx.Client(base_url=pg_service.url, timeout=30) as client:
        health = client.get("/api/health").json()
        assert health["database"] == "postgresql"

        uploaded = client.post(
            "/api/tyres", files={"file": (TYRE_FILE.name, TYRE_FILE.read_bytes())}
        )
        assert uploaded.status_code == 201, uploaded.text
        sha = uploaded.json()["sha256"]
        # The .tir text comes back byte for byte (a TEXT column on PostgreSQL).
        assert client.get(f"/api/tyres/{sha}").content == TYRE_FILE.read_bytes()

        body = example_body("rwd-gt-car.json")
        for axle in ("front", "rear"):
            body["tyres"][axle] = {"model": "mf", "tir_sha256": sha}
        created = client.post("/api/setups", json={"setup": body, "author": "pg", "note": "base"})
        assert created.status_code == 201, created.text
        setup_id = created.json()["id"]
        stiffer = copy.deepcopy(body)
        stiffer["suspension"]["front"]["arb_roll_stiffness_Nm_per_deg"] = 1300.0
        second = client.post(
            f"/api/setups/{setup_id}/revisions",
            json={"setup": stiffer, "author": "pg", "note": "front bar"},
        )
        assert second.status_code == 201, second.text
        assert second.json()["revision"] == 2 and second.json()["parent_revision"] == 1
        revisions = client.get(f"/api/setups/{setup_id}/revisions").json()["data"]
        assert [r["revision"] for r in revisions] == [1, 2]
        # Timestamps are timezone-aware and read back as UTC.
        created_at = dt.datetime.fromisoformat(revisions[0]["created_at"].replace("Z", "+00:00"))
        assert created_at.utcoffset() == dt.timedelta(0)

        jobs = []
        for revision in (1, 2):
            posted = client.post(
                "/api/jobs",
                json={
                    "setup_id": setup_id,
                    "revision": revision,
                    "kind": "ymd",
                    "params": SMALL_YMD,
                },
            )
            assert posted.status_code == 202, posted.text
            jobs.append(wait_for(client, posted.json()["id"], timeout=120))
        for job in jobs:
            assert job["status"] == "done", job
            assert job["result"]["tyre_sha256"] == [sha]
        result = client.get(f"/api/jobs/{jobs[0]['id']}/result").json()
        assert result["kind"] == "ymd" and len(result["points"]["ay_mps2"]) == 5

        # What PostgreSQL stored (zlib body in BYTEA, JSON metrics) is exactly what the worker
        # computed: the same job function run here on the same input gives identical JSON.
        revision_1 = client.get(f"/api/setups/{setup_id}/revisions/1").json()
        direct = execute(
            {
                "kind": "ymd",
                "params": jobs[0]["params"],
                "setup": revision_1["setup"],
                "setup_name": revision_1["name"],
                "setup_sha256": revision_1["sha256"],
                "tyres": {sha: client.get(f"/api/tyres/{sha}").text},
            },
            lambda _f: None,
            lambda: False,
        )
        assert result == direct

        compare = client.get("/api/compare", params={"jobs": f"{jobs[0]['id']},{jobs[1]['id']}"})
        assert compare.status_code == 200, compare.text
        assert compare.json()["parameters"] == {
            "suspension.front.arb_roll_stiffness_Nm_per_deg": [900.0, 1300.0]
        }
        listed = client.get("/api/results", params={"setup_id": setup_id, "kind": "ymd"}).json()
        assert sorted(r["id"] for r in listed["data"]) == sorted(j["result"]["id"] for j in jobs)


def test_concurrent_revisions_are_serialised_on_postgresql(pg_service: ServiceProcess) -> None:
    concurrent_revisions(pg_service.url)


def test_a_stale_revision_is_a_conflict_on_postgresql(pg_service: ServiceProcess) -> None:
    stale_revision_conflicts(pg_service.url)


def test_upgrade_to_0004_on_postgresql(cluster: Cluster) -> None:
    check_0004(cluster.create_database("hardening"))
