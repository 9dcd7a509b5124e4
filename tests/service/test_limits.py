"""Lengths: names, notes and file names have a maximum, and longer ones are a 422 naming it."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from tests.service.conftest import REPO, ServiceProcess

TYRE_FILE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


@pytest.fixture(scope="module")
def stored(client: httpx.Client) -> dict[str, Any]:
    first = client.get("/api/setups").json()["data"][0]["id"]
    body: dict[str, Any] = client.get(f"/api/setups/{first}").json()["latest"]["setup"]
    return {"id": first, "setup": body}


def _refused(response: httpx.Response, loc: list[Any], bound: str) -> None:
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert [e["loc"] for e in errors] == [loc], errors
    assert bound in errors[0]["msg"] or bound in errors[0]["type"], errors


@pytest.mark.parametrize(
    ("field", "length", "bound"),
    [("name", 201, "200"), ("notes", 10_001, "10000")],
)
def test_long_setup_names_and_notes_are_refused(
    client: httpx.Client, stored: dict[str, Any], field: str, length: int, bound: str
) -> None:
    body = copy.deepcopy(stored["setup"])
    body[field] = "x" * length
    _refused(client.post("/api/setups", json={"setup": body}), ["body", "setup", field], bound)
    body[field] = "x" * (length - 1)
    accepted = client.post("/api/setups/validate", json={"setup": body})
    assert accepted.status_code == 200, accepted.text


def test_long_revision_notes_and_authors_are_refused(
    client: httpx.Client, stored: dict[str, Any]
) -> None:
    path = f"/api/setups/{stored['id']}/revisions"
    setup = stored["setup"]
    _refused(client.post(path, json={"setup": setup, "note": "x" * 5001}), ["body", "note"], "5000")
    _refused(
        client.post(path, json={"setup": setup, "author": "x" * 201}), ["body", "author"], "200"
    )


def test_long_tyre_file_names_are_refused(client: httpx.Client) -> None:
    data = TYRE_FILE.read_bytes() + b"! long name\n"
    refused = client.post("/api/tyres", files={"file": ("x" * 252 + ".tir", data)})
    _refused(refused, ["body", "file"], "255")
    assert client.post("/api/tyres", files={"file": ("x" * 251 + ".tir", data)}).status_code == 201
