"""Cross-site writes, the security headers of the dashboard and the API, the database file mode."""

from __future__ import annotations

import base64
import hashlib
import os
import re
import stat
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import text
from starlette.datastructures import Headers

from cornerlab.service.db import make_engine, migrate
from cornerlab.service.security import CrossSiteWriteRefusal
from tests.service.conftest import ALEMBIC_DIR, REPO, ServiceProcess

TYRE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"
EVIL = "http://evil.example"


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


@pytest.fixture(scope="module")
def setup_id(client: httpx.Client) -> int:
    return int(client.get("/api/setups").json()["data"][0]["id"])


def _writes(setup_id: int) -> list[tuple[str, dict[str, Any]]]:
    """The simple requests a page on another site can make a browser send (no preflight):
    bodiless POSTs, a multipart upload, a form post."""
    return [
        (f"/api/setups/{setup_id}/archive", {}),
        (f"/api/setups/{setup_id}/restore", {}),
        ("/api/jobs/1/cancel", {}),
        ("/api/tyres", {"files": {"file": ("x.tir", b"[MODEL]\nFITTYP = 61\n")}}),
        ("/api/setups", {"data": {"setup": "{}"}}),
    ]


@pytest.mark.parametrize(
    "headers",
    [
        {"Origin": EVIL},
        {"Origin": "null"},
        {"Origin": "http://127.0.0.1.evil.example"},
        {"Sec-Fetch-Site": "cross-site"},
        {"Sec-Fetch-Site": "same-site"},
    ],
)
def test_cross_site_writes_are_refused(
    client: httpx.Client, setup_id: int, headers: dict[str, str]
) -> None:
    before = client.get(f"/api/setups/{setup_id}").json()
    for path, body in _writes(setup_id):
        response = client.post(path, headers=headers, **body)
        assert response.status_code == 403, (path, response.text)
        [error] = response.json()["detail"]
        assert error["type"] == "forbidden" and "cross-site write refused" in error["msg"]
        assert error["loc"][0] == "header"
    # Nothing happened: the setup was not archived, no tyre was stored.
    assert client.get(f"/api/setups/{setup_id}").json() == before
    assert "x.tir" not in {t["filename"] for t in client.get("/api/tyres").json()["data"]}


def test_same_origin_and_non_browser_writes_pass(
    client: httpx.Client, served: ServiceProcess, setup_id: int
) -> None:
    port = served.port
    for headers in (
        {},  # a script or curl: no Origin
        {"Origin": served.url, "Sec-Fetch-Site": "same-origin"},  # the dashboard
        {"Origin": f"http://127.0.0.1:{port}/"},
    ):
        archived = client.post(f"/api/setups/{setup_id}/archive", headers=headers)
        assert archived.status_code == 200, archived.text
        restored = client.post(f"/api/setups/{setup_id}/restore", headers=headers)
        assert restored.status_code == 200 and restored.json()["archived"] is False
    # The same host name on another port is another origin.
    other_port = client.post(
        f"/api/setups/{setup_id}/archive", headers={"Origin": f"http://127.0.0.1:{port + 1}"}
    )
    assert other_port.status_code == 403
    # Reads are not writes: a cross-site GET is answered (the browser keeps it from the page).
    assert client.get("/api/health", headers={"Origin": EVIL}).status_code == 200


def test_a_trusted_origin_may_write() -> None:
    async def app(scope: Any, receive: Any, send: Any) -> None:
        raise AssertionError("not called")

    check = CrossSiteWriteRefusal(app, trusted_origins=["https://cornerlab.example.com/"])

    def refused(**headers: str) -> bool:
        return (
            check.refusal(Headers(headers={k.replace("_", "-"): v for k, v in headers.items()}))
            is not None
        )

    assert not refused(origin="https://cornerlab.example.com", host="127.0.0.1:8000")
    assert refused(origin="https://other.example.com", host="127.0.0.1:8000")
    # Default ports: a browser leaves them out of Origin, a client may put them in Host.
    assert not refused(origin="https://team.example", host="team.example:443")
    assert not refused(origin="http://team.example:80", host="team.example")
    assert refused(origin="https://team.example", host="team.example:80")
    assert refused(origin="http://team.example:x", host="team.example")
    assert not refused(sec_fetch_site="none")


def _inline_scripts(html: str) -> tuple[list[str], list[str]]:
    """(bodies of <script> elements without src, inline event-handler attributes)."""

    class Scan(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.inline: list[str] = []
            self.handlers: list[str] = []
            self._in_inline = False

        def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
            self.handlers += [name for name, _ in attrs if name.startswith("on")]
            self._in_inline = tag == "script" and not any(name == "src" for name, _ in attrs)
            if self._in_inline:
                self.inline.append("")

        def handle_data(self, data: str) -> None:
            if self._in_inline:
                self.inline[-1] += data

        def handle_endtag(self, tag: str) -> None:
            self._in_inline = False

    scan = Scan()
    scan.feed(html)
    return scan.inline, scan.handlers


def test_the_dashboard_has_no_inline_script() -> None:
    inline, handlers = _inline_scripts((REPO / "frontend" / "index.html").read_text())
    assert inline == [] and handlers == []


@pytest.mark.parametrize("path", ["/", "/index.html", "/js/app.js", "/api/health", "/api/nothing"])
def test_security_headers_on_every_answer(client: httpx.Client, path: str) -> None:
    response = client.get(path)
    policy = response.headers["content-security-policy"]
    directives = dict(d.strip().split(" ", 1) for d in policy.split(";"))
    assert directives["script-src"] == "'self'"  # no 'unsafe-inline', no 'unsafe-eval'
    assert directives["frame-ancestors"] == "'none'" and directives["object-src"] == "'none'"
    assert response.headers["x-content-type-options"] == "nosniff"
    assert response.headers["x-frame-options"] == "DENY"


@pytest.mark.parametrize("path", ["/docs", "/docs/oauth2-redirect"])
def test_swagger_ui_may_run_exactly_its_own_inline_scripts(client: httpx.Client, path: str) -> None:
    response = client.get(path)
    assert response.status_code == 200
    inline, _ = _inline_scripts(response.text)
    assert inline
    allowed = re.findall(r"'sha256-([^']+)'", response.headers["content-security-policy"])
    assert sorted(allowed) == sorted(
        base64.b64encode(hashlib.sha256(body.encode()).digest()).decode() for body in inline
    )
    assert (
        "unsafe-inline'"
        not in response.headers["content-security-policy"]
        .split("script-src", 1)[1]
        .split(";", 1)[0]
    )


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_the_sqlite_file_is_created_private(tmp_path: Path) -> None:
    previous = os.umask(0o022)  # the usual umask: files world-readable by default
    try:
        path = tmp_path / "private.db"
        migrate(f"sqlite:///{path}", ALEMBIC_DIR)
        engine = make_engine(f"sqlite:///{path}")
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
            assert _mode(path) == 0o600
            # WAL mode: the journal files exist while a connection is open, with the same mode.
            for suffix in ("-wal", "-shm"):
                sidecar = path.with_name(path.name + suffix)
                assert sidecar.exists() and _mode(sidecar) == 0o600, suffix
        engine.dispose()
    finally:
        os.umask(previous)


def test_the_served_database_is_private(served: ServiceProcess) -> None:
    path = Path(served.database_url.removeprefix("sqlite:///"))
    assert _mode(path) == 0o600


def test_openapi_documents_the_refusal_on_every_write(client: httpx.Client) -> None:
    spec = client.get("/openapi.json").json()
    for template, operations in spec["paths"].items():
        for method, operation in operations.items():
            writes = method in ("post", "put", "patch", "delete")
            assert ("403" in operation["responses"]) == writes, (method, template)
