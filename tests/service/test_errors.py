"""Bad input over real HTTP: 422 naming the field, 404 for unknown ids, 413 for big bodies."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from cornerlab.service.compare import flatten
from tests.service.conftest import ServiceProcess, example_body

UNKNOWN_SHA = "ab" * 32
YMD = {
    "speed_kph": 80.0,
    "beta_deg": {"start": -4.0, "stop": 4.0, "count": 3},
    "steer_deg": {"start": -4.0, "stop": 4.0, "count": 3},
}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


@pytest.fixture(scope="module")
def library_setup(client: httpx.Client) -> dict[str, Any]:
    """A valid setup body as stored (tyres by hash)."""
    first = client.get("/api/setups").json()["data"][0]["id"]
    body: dict[str, Any] = client.get(f"/api/setups/{first}").json()["latest"]["setup"]
    return body


def _locs(response: httpx.Response) -> list[list[Any]]:
    assert response.status_code == 422, response.text
    return [e["loc"] for e in response.json()["detail"]]


def test_setup_errors_name_the_field(client: httpx.Client, library_setup: dict[str, Any]) -> None:
    bad = copy.deepcopy(library_setup)
    bad["mass"]["total_kg"] = -5.0
    response = client.post("/api/setups", json={"setup": bad})
    assert ["body", "setup", "mass", "total_kg"] in _locs(response)
    assert "-5" in response.text

    with_file = example_body("rwd-gt-car.json")
    locs = _locs(client.post("/api/setups", json={"setup": with_file}))
    assert locs[0][:5] == ["body", "setup", "tyres", "front", "tir_file"]

    unknown = copy.deepcopy(library_setup)
    unknown["tyres"]["rear"] = {"model": "mf", "tir_sha256": UNKNOWN_SHA}
    locs = _locs(client.post("/api/setups", json={"setup": unknown}))
    assert locs == [["body", "setup", "tyres", "rear", "tir_sha256"]]

    assert _locs(client.post("/api/setups", json={"note": "x"})) == [["body", "setup"]]
    assert _locs(client.post("/api/setups", json={"setup": [1, 2]}))[0][:2] == ["body", "setup"]
    broken = client.post(
        "/api/setups", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert broken.status_code == 422
    assert ["body", "setup", "mass", "total_kg"] in _locs(
        client.post("/api/setups/validate", json={"setup": bad})
    )
    checked = client.post("/api/setups/validate", json={"setup": library_setup})
    assert checked.status_code == 200 and checked.json()["valid"] is True
    assert (
        client.post("/api/setups/9999/revisions", json={"setup": library_setup}).status_code == 404
    )


def test_every_wrongly_typed_setup_field_is_a_422_naming_it(
    client: httpx.Client, library_setup: dict[str, Any]
) -> None:
    # A string where a number belongs, at every numeric leaf of a valid setup.
    leaves = [
        p
        for p, v in flatten(library_setup).items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    ]
    assert len(leaves) > 30
    for path in leaves:
        body = copy.deepcopy(library_setup)
        node: Any = body
        keys = [int(k) if k.isdigit() else k for k in path.split(".")]
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = "x"
        response = client.post("/api/setups", json={"setup": body})
        assert response.status_code == 422, (path, response.status_code, response.text)
        locs = [".".join(map(str, loc[2:])) for loc in _locs(response)]
        assert any(loc.startswith(path.rsplit(".", 1)[0]) for loc in locs), (path, locs)


def test_job_errors(client: httpx.Client) -> None:
    setup_id = client.get("/api/setups").json()["data"][0]["id"]

    def submit(**body: Any) -> httpx.Response:
        return client.post(
            "/api/jobs", json={"setup_id": setup_id, "kind": "ymd", "params": YMD, **body}
        )

    assert _locs(submit(kind="stint")) == [["body", "kind"]]
    bad_count = {**YMD, "beta_deg": {"start": -4, "stop": 4, "count": 0}}
    assert _locs(submit(params=bad_count)) == [["body", "params", "beta_deg", "count"]]
    assert _locs(submit(params={**YMD, "speed_kph": "fast"})) == [["body", "params", "speed_kph"]]
    assert _locs(submit(setup_id="one"))[0][:2] == ["body", "setup_id"]
    # 201 x 201 = 40401 points, over the default limit of 20000 per job.
    huge = {
        **YMD,
        "beta_deg": {"start": -8, "stop": 8, "count": 201},
        "steer_deg": {"start": -8, "stop": 8, "count": 201},
    }
    response = submit(params=huge)
    assert _locs(response) == [["body", "params"]]
    assert "40401" in response.text and "20000" in response.text
    assert submit(setup_id=9999).status_code == 404
    assert submit(revision=99).status_code == 404


@pytest.mark.parametrize(
    "path",
    [
        "/api/setups/9999",
        "/api/setups/1/revisions/99",
        "/api/setups/9999/revisions",
        "/api/jobs/9999",
        "/api/jobs/9999/result",
        "/api/jobs/9999/events",
        f"/api/tyres/{UNKNOWN_SHA}",
        "/api/results/9999",
        "/api/results/9999/export",
    ],
)
def test_unknown_ids_are_404(client: httpx.Client, path: str) -> None:
    response = client.get(path)
    assert response.status_code == 404
    # The one 4xx body: a list of {loc, msg, type}.
    [error] = response.json()["detail"]
    assert "not found" in error["msg"] and error["type"] == "not_found"


def test_ids_beyond_an_integer_column_are_422(client: httpx.Client) -> None:
    huge = 10**20
    assert _locs(client.get(f"/api/setups/{huge}")) == [["path", "setup_id"]]
    assert _locs(client.get(f"/api/jobs/{huge}/result")) == [["path", "job_id"]]
    assert _locs(client.get("/api/jobs", params={"setup_id": huge})) == [["query", "setup_id"]]
    response = client.post("/api/jobs", json={"setup_id": huge, "kind": "ymd", "params": YMD})
    assert _locs(response) == [["body", "setup_id"]]
    assert _locs(client.get("/api/compare", params={"jobs": f"1,{huge}"})) == [["query", "jobs"]]


def test_unknown_ids_in_writes_are_404(client: httpx.Client) -> None:
    assert client.post("/api/jobs/9999/cancel").status_code == 404
    assert client.post("/api/setups/9999/archive").status_code == 404


def test_compare_input(client: httpx.Client) -> None:
    assert _locs(client.get("/api/compare", params={"jobs": "a,b"})) == [["query", "jobs"]]
    assert _locs(client.get("/api/compare", params={"jobs": "1"})) == [["query", "jobs"]]
    assert client.get("/api/compare").status_code == 422
    assert client.get("/api/compare", params={"jobs": "9998,9999"}).status_code == 404


def test_bodies_over_the_limit_are_413(client: httpx.Client) -> None:
    big = b"x" * 2_100_000  # over the 2 000 000-byte default
    response = client.post(
        "/api/setups",
        content=b'{"setup": {"name": "' + big + b'"}}',
        headers={"content-type": "application/json"},
    )
    assert response.status_code == 413
    assert client.post("/api/tyres", files={"file": ("big.tir", big)}).status_code == 413

    def chunks() -> Iterator[bytes]:
        # No Content-Length: the limit is enforced on the bytes as they arrive.
        for _ in range(30):
            yield b"y" * 100_000

    assert client.post("/api/setups", content=chunks()).status_code == 413
    assert client.get("/api/health").status_code == 200


def test_bad_tyre_files_are_422(client: httpx.Client) -> None:
    locs = _locs(client.post("/api/tyres", files={"file": ("x.tir", b"[MODEL]\nFITTYP = 99\n")}))
    assert locs == [["body", "file"]]
    empty = client.post("/api/tyres", files={"file": ("e.tir", b"  \n")})
    assert _locs(empty) == [["body", "file"]]
    assert client.post("/api/tyres", data={"other": "1"}).status_code == 422
