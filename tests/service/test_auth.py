"""API tokens (`cornerlab token create`) and the loopback rule of `cornerlab serve`."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import select

from cornerlab.service.db import make_engine, make_session_factory
from cornerlab.service.models import ApiToken
from cornerlab.service.tokens import hash_token
from tests.service.conftest import CORNERLAB, EXAMPLES, ServiceProcess

TYRE = EXAMPLES.parent / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"


def _create_token(database_url: str, name: str) -> str:
    done = subprocess.run(
        [str(CORNERLAB), "token", "create", "--name", name, "--database-url", database_url],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return done.stdout.strip().splitlines()[-1]


def test_serve_refuses_a_public_host_without_tokens(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            str(CORNERLAB),
            "serve",
            "--host",
            "0.0.0.0",
            "--port",
            "1",
            "--database-url",
            f"sqlite:///{tmp_path / 'x.db'}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert "--host 0.0.0.0" in done.stderr and "cornerlab token create" in done.stderr


def test_tokens_are_stored_hashed_and_required_once_they_exist(service_factory: Any) -> None:
    service = service_factory()
    service.start()
    with httpx.Client(base_url=service.url, timeout=30) as client:
        # No token yet: writes are open and take the body's author.
        open_upload = client.post("/api/tyres", files={"file": (TYRE.name, TYRE.read_bytes())})
        assert open_upload.status_code == 201
        assert open_upload.json()["author"] == "anonymous"

        token = _create_token(service.database_url, "jo")
        assert token.startswith("cl_") and len(token) > 40
        engine = make_engine(service.database_url)
        with make_session_factory(engine)() as session:
            rows = list(session.scalars(select(ApiToken)))
        engine.dispose()
        assert [(r.name, r.token_sha256) for r in rows] == [("jo", hash_token(token))]
        assert token not in {r.token_sha256 for r in rows}

        assert client.get("/api/health").json()["auth"] is True
        body = {"setup": {"name": "x"}, "author": "someone else"}
        refused = client.post("/api/setups", json=body)
        assert refused.status_code == 401 and refused.headers["www-authenticate"] == "Bearer"
        # The one 4xx body, naming the header.
        [error] = refused.json()["detail"]
        assert error["loc"] == ["header", "Authorization"] and error["type"] == "unauthorized"
        wrong = client.post("/api/setups", json=body, headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 401
        assert client.post("/api/jobs/1/cancel").status_code == 401
        # Reads stay open.
        assert client.get("/api/tyres").status_code == 200

        auth = {"Authorization": f"Bearer {token}"}
        sha = open_upload.json()["sha256"]
        setup = __import__("json").loads((EXAMPLES / "rwd-gt-car.json").read_text())
        for axle in ("front", "rear"):
            setup["tyres"][axle] = {"model": "mf", "tir_sha256": sha}
        created = client.post(
            "/api/setups", json={"setup": setup, "author": "someone else"}, headers=auth
        )
        assert created.status_code == 201, created.text
        # The author is the token's owner, whatever the body claims.
        assert created.json()["author"] == "jo" and created.json()["latest"]["author"] == "jo"
        job = client.post(
            "/api/jobs",
            headers=auth,
            json={
                "setup_id": created.json()["id"],
                "kind": "ymd",
                "params": {"speed_kph": 80, "beta_deg": 0, "steer_deg": 1},
            },
        )
        assert job.status_code == 202 and job.json()["author"] == "jo"
        # The token the job came with is recorded (jobs without one record null).
        assert job.json()["token_name"] == "jo"
        assert client.get(f"/api/jobs/{job.json()['id']}").json()["token_name"] == "jo"


def test_token_create_rejects_an_empty_name(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            str(CORNERLAB),
            "token",
            "create",
            "--name",
            " ",
            "--database-url",
            f"sqlite:///{tmp_path / 't.db'}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "--name" in done.stderr


def test_token_create_if_none_makes_only_the_first(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'once.db'}"
    command = [
        str(CORNERLAB),
        "token",
        "create",
        "--name",
        "admin",
        "--if-none",
        "--database-url",
        url,
    ]
    first = subprocess.run(command, capture_output=True, text=True, timeout=120, check=True)
    second = subprocess.run(command, capture_output=True, text=True, timeout=120, check=True)
    assert first.stdout.strip().splitlines()[-1].startswith("cl_")
    assert second.stdout == "" and "exists already" in second.stderr
    engine = make_engine(url)
    with make_session_factory(engine)() as session:
        assert len(list(session.scalars(select(ApiToken)))) == 1
    engine.dispose()


def _token(database_url: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(CORNERLAB), "token", *args, "--database-url", database_url],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_token_list_and_revoke(service_factory: Any) -> None:
    service = service_factory()
    url = service.database_url
    jo, kim = _create_token(url, "jo"), _create_token(url, "kim")
    duplicate = _token(url, "create", "--name", "jo")
    assert duplicate.returncode == 2 and "exists already" in duplicate.stderr
    listed = _token(url, "list")
    assert listed.returncode == 0
    lines = listed.stdout.splitlines()
    assert lines[0].split() == ["NAME", "CREATED"]
    assert [line.split()[0] for line in lines[1:]] == ["jo", "kim"]
    # The secrets are not stored, so they cannot be listed.
    assert jo not in listed.stdout and kim not in listed.stdout

    service.start()
    with httpx.Client(base_url=service.url, timeout=30) as client:
        upload = {"file": (TYRE.name, TYRE.read_bytes())}
        for token in (jo, kim):
            answer = client.post(
                "/api/tyres", files=upload, headers={"Authorization": f"Bearer {token}"}
            )
            assert answer.status_code in (200, 201), answer.text
        revoked = _token(url, "revoke", "jo")
        assert revoked.returncode == 0 and "jo" in revoked.stdout
        refused = client.post("/api/tyres", files=upload, headers={"Authorization": f"Bearer {jo}"})
        assert refused.status_code == 401
        kept = client.post("/api/tyres", files=upload, headers={"Authorization": f"Bearer {kim}"})
        assert kept.status_code == 200
    unknown = _token(url, "revoke", "nobody")
    assert unknown.returncode == 2 and "no token named 'nobody'" in unknown.stderr
    # The last token is kept unless asked: without one, writes would be open.
    last = _token(url, "revoke", "kim")
    assert last.returncode == 2 and "--allow-none-left" in last.stderr
    assert [line.split()[0] for line in _token(url, "list").stdout.splitlines()[1:]] == ["kim"]
    assert _token(url, "revoke", "kim", "--allow-none-left").returncode == 0
    empty = _token(url, "list")
    assert empty.stdout == "" and "no tokens" in empty.stderr


def test_reads_need_a_token_when_the_service_is_set_so(service_factory: Any) -> None:
    service = service_factory(env={"CORNERLAB_REQUIRE_TOKEN_FOR_READS": "true"})
    # Without any token nobody could use it: serve refuses to start.
    with pytest.raises(RuntimeError, match="no API token exists"):
        service.start()
    token = _create_token(service.database_url, "jo")
    service.start("--load-examples", str(EXAMPLES))
    auth = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=service.url, timeout=30) as client:
        health = client.get("/api/health")
        assert health.status_code == 200 and health.json()["reads_need_token"] is True
        for path in (
            "/api/setups",
            "/api/setups/1",
            "/api/tyres",
            "/api/jobs",
            "/api/results",
            "/api/jobs/1/events",
            "/api/compare?jobs=1,2",
        ):
            refused = client.get(path)
            assert refused.status_code == 401, (path, refused.text)
            assert refused.headers["www-authenticate"] == "Bearer"
            [error] = refused.json()["detail"]
            assert error["loc"] == ["header", "Authorization"] and "reads" in error["msg"]
            assert client.get(path, headers={"Authorization": "Bearer nope"}).status_code == 401
        assert client.get("/api/setups", headers=auth).json()["total"] == len(
            list(EXAMPLES.glob("*.json"))
        )
        assert client.post("/api/setups/validate", json={"setup": {}}).status_code == 401
        # The dashboard and the API description hold no setups: they stay open.
        assert client.get("/").status_code == 200
        assert client.get("/openapi.json").status_code == 200


def test_reads_are_open_by_default(served: ServiceProcess) -> None:
    with httpx.Client(base_url=served.url, timeout=30) as client:
        assert client.get("/api/health").json()["reads_need_token"] is False
        assert client.get("/api/setups").status_code == 200
