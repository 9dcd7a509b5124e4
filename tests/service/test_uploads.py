"""Tyre uploads over real HTTP: any file name downloads again, the bytes come back as sent."""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from urllib.parse import unquote

import httpx
import pytest

from cornerlab.service.http import ascii_filename, content_disposition
from tests.service.conftest import REPO, ServiceProcess, example_body, wait_for

TYRE_FILE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


def _variant(text: bytes, tag: str) -> bytes:
    """The reference file with one comment line more, so each upload is a new library entry."""
    return text + f"! upload variant {tag}\n".encode()


def _upload(client: httpx.Client, filename: str, data: bytes) -> httpx.Response:
    """POST a multipart body whose file name is sent as it is (a `"` escaped as `\\"`), where
    httpx, like browsers, would percent-encode some characters."""
    quoted = filename.replace("\\", "\\\\").replace('"', '\\"')
    body = (
        b"--cut\r\n"
        + f'Content-Disposition: form-data; name="file"; filename="{quoted}"\r\n'.encode()
        + b"Content-Type: application/octet-stream\r\n\r\n"
        + data
        + b"\r\n--cut--\r\n"
    )
    return client.post(
        "/api/tyres", content=body, headers={"content-type": "multipart/form-data; boundary=cut"}
    )


def _filename_star(header: str) -> str:
    """The exact name of a `filename*=UTF-8''...` parameter."""
    star = header.split("filename*=", 1)[1].split(";", 1)[0]
    assert star.startswith("UTF-8''"), header
    return unquote(star.removeprefix("UTF-8''"), encoding="utf-8")


@pytest.mark.parametrize(
    ("name", "fallback"),
    [
        ("名前.tir", "__.tir"),
        ('front "soft".tir', "front _soft_.tir"),
        ("pneu-été.tir", "pneu-ete.tir"),
        ("back\\slash.tir", "back_slash.tir"),
    ],
)
def test_any_file_name_downloads_again(client: httpx.Client, name: str, fallback: str) -> None:
    data = _variant(TYRE_FILE.read_bytes(), name)
    uploaded = _upload(client, name, data)
    assert uploaded.status_code == 201, uploaded.text
    assert uploaded.json()["filename"] == name
    sha = uploaded.json()["sha256"]
    for method in ("GET", "HEAD"):
        got = client.request(method, f"/api/tyres/{sha}")
        assert got.status_code == 200, got.text
        header = got.headers["content-disposition"]
        # The plain parameter is a clean quoted string; the RFC 5987 one is the exact name.
        assert header.startswith(f'attachment; filename="{fallback}"; '), header
        assert _filename_star(header) == name
    assert client.get(f"/api/tyres/{sha}").content == data


def test_plain_names_keep_the_plain_header() -> None:
    assert content_disposition("inline", "ymd-job3.json") == 'inline; filename="ymd-job3.json"'
    assert ascii_filename("") == "download" and ascii_filename("\r\n") == "__"
    value = content_disposition("attachment", "a\r\nb.tir")
    # No control character reaches the header (no header injection).
    assert "\r" not in value and "\n" not in value
    assert value.endswith("filename*=UTF-8''a%0D%0Ab.tir")


def test_the_stored_hash_is_that_of_the_bytes_sent(client: httpx.Client) -> None:
    data = _variant(TYRE_FILE.read_bytes(), "hash")
    uploaded = client.post("/api/tyres", files={"file": ("hash.tir", data)})
    assert uploaded.status_code == 201, uploaded.text
    assert uploaded.json()["sha256"] == hashlib.sha256(data).hexdigest()
    assert uploaded.json()["size_bytes"] == len(data)


def test_a_latin1_file_comes_back_byte_for_byte(client: httpx.Client) -> None:
    # An old file in Latin-1 (a comment with é and °), with Windows line endings.
    text = TYRE_FILE.read_text(encoding="utf-8").replace("\n", "\r\n")
    data = text.encode("latin-1") + "! pneu été, 20 °C\r\n".encode("latin-1")
    with pytest.raises(UnicodeDecodeError):
        data.decode("utf-8")
    uploaded = client.post("/api/tyres", files={"file": ("old.tir", data)})
    assert uploaded.status_code == 201, uploaded.text
    sha = uploaded.json()["sha256"]
    assert sha == hashlib.sha256(data).hexdigest() and uploaded.json()["size_bytes"] == len(data)
    got = client.get(f"/api/tyres/{sha}")
    assert got.content == data
    assert got.headers["content-type"] == "text/plain; charset=latin-1"
    head = client.head(f"/api/tyres/{sha}")
    assert head.headers["content-length"] == str(len(data))
    # The same bytes again are the same library entry.
    assert client.post("/api/tyres", files={"file": ("again.tir", data)}).status_code == 200
    # A setup can use it, and its results name it by that hash.
    body = example_body("rwd-gt-car.json")
    for axle in ("front", "rear"):
        body["tyres"][axle] = {"model": "mf", "tir_sha256": sha}
    created = client.post("/api/setups", json={"setup": body, "note": "latin-1 tyre"})
    assert created.status_code == 201, created.text
    grid = {"start": -2.0, "stop": 2.0, "count": 2}
    job = client.post(
        "/api/jobs",
        json={
            "setup_id": created.json()["id"],
            "kind": "ymd",
            "params": {"speed_kph": 80, "beta_deg": grid, "steer_deg": grid},
        },
    )
    assert job.status_code == 202, job.text
    done = wait_for(client, job.json()["id"])
    assert done["status"] == "done", done
    assert done["result"]["tyre_sha256"] == [sha]
    result = client.get(f"/api/jobs/{done['id']}/result").json()
    assert result["setup"]["tyre_sha256"] == [sha]


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e309"])
def test_a_non_finite_coefficient_is_refused_naming_key_and_line(
    client: httpx.Client, bad: str
) -> None:
    lines = TYRE_FILE.read_text(encoding="utf-8").splitlines(keepends=True)
    number = next(i for i, line in enumerate(lines, 1) if line.startswith("LMUY "))
    lines[number - 1] = f"LMUY                     =    {bad}\n"
    refused = client.post("/api/tyres", files={"file": ("bad.tir", "".join(lines).encode("utf-8"))})
    assert refused.status_code == 422, refused.text
    [error] = refused.json()["detail"]
    assert error["loc"] == ["body", "file"]
    assert f"bad.tir:{number}: LMUY must be a finite number" in error["msg"]
    assert "bad.tir" not in {t["filename"] for t in client.get("/api/tyres").json()["data"]}
