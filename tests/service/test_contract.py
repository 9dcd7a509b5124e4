"""The REST contract script authors rely on: paged lists, unknown query parameters, one error
body for every 4xx, Allow on 405, HEAD on result URLs, no-op revisions."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from tests.service.conftest import ServiceProcess, wait_for

LISTS = ("/api/setups", "/api/jobs", "/api/results", "/api/tyres")
READ_ONLY_POSTS = ("/api/setups/validate", "/api/telemetry/usage")
"""POSTs that store nothing (a check, a computation over a stored result): no token needed."""
SMALL_YMD = {
    "speed_kph": 80.0,
    "beta_deg": {"start": -4.0, "stop": 4.0, "count": 3},
    "steer_deg": {"start": -4.0, "stop": 4.0, "count": 3},
}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=60) as http:
        yield http


@pytest.fixture(scope="module")
def done_job(client: httpx.Client) -> dict[str, Any]:
    setup_id = client.get("/api/setups").json()["data"][0]["id"]
    posted = client.post(
        "/api/jobs", json={"setup_id": setup_id, "kind": "ymd", "params": SMALL_YMD}
    )
    assert posted.status_code == 202, posted.text
    job = wait_for(client, posted.json()["id"])
    assert job["status"] == "done", job
    assert job["token_name"] is None  # submitted without a token
    return job


def _error(response: httpx.Response, status: int) -> dict[str, Any]:
    assert response.status_code == status, response.text
    [error] = response.json()["detail"]
    assert set(error) == {"loc", "msg", "type"}
    return error


@pytest.mark.parametrize("path", LISTS)
def test_lists_page_with_limit_and_offset_and_count_every_row(
    client: httpx.Client, done_job: dict[str, Any], path: str
) -> None:
    everything = client.get(path, params={"limit": 1000}).json()
    assert set(everything) == {"data", "total"}
    total = everything["total"]
    assert total == len(everything["data"]) >= 1
    key = "sha256" if path == "/api/tyres" else "id"
    rows = [row[key] for row in everything["data"]]
    # Pages of one row, walked to the end, give every row once, in the same order.
    pages = [client.get(path, params={"limit": 1, "offset": n}).json() for n in range(total + 1)]
    assert all(page["total"] == total for page in pages)
    assert [row[key] for page in pages for row in page["data"]] == rows
    assert pages[-1]["data"] == []
    for bad in ({"limit": 0}, {"limit": 1001}, {"offset": -1}):
        name = next(iter(bad))
        assert _error(client.get(path, params=bad), 422)["loc"] == ["query", name]


def test_filters_count_the_matching_rows(client: httpx.Client, done_job: dict[str, Any]) -> None:
    done = client.get("/api/jobs", params={"status": "done", "limit": 1}).json()
    assert done["total"] >= 1 and len(done["data"]) == 1
    assert client.get("/api/jobs", params={"status": "cancelled"}).json()["total"] == 0
    ymd = client.get("/api/results", params={"kind": "ymd"}).json()
    assert ymd["total"] >= 1 and all(r["kind"] == "ymd" for r in ymd["data"])


def _concrete(template: str) -> str:
    return (
        template.replace("{sha256}", "ab" * 32)
        .replace("{revision}", "1")
        .replace("{setup_id}", "1")
        .replace("{job_id}", "1")
        .replace("{result_id}", "1")
    )


def test_every_route_refuses_an_unknown_query_parameter(client: httpx.Client) -> None:
    spec = client.get("/openapi.json").json()
    tried = 0
    for template, operations in spec["paths"].items():
        for method in operations:
            response = client.request(
                method.upper(), _concrete(template), params={"limt": "5", "verbose": "1"}
            )
            assert response.status_code == 422, (method, template, response.text)
            if method != "head":
                locs = [e["loc"] for e in response.json()["detail"]]
                assert locs == [["query", "limt"], ["query", "verbose"]], (method, template)
                assert "limt" in response.json()["detail"][0]["msg"]
            tried += 1
    assert tried >= 20


def test_every_4xx_has_the_one_error_body(client: httpx.Client) -> None:
    assert _error(client.get("/api/jobs/9999"), 404)["type"] == "not_found"
    assert _error(client.get("/api/nothing/here"), 404)["msg"] == "no endpoint /api/nothing/here"
    validation = _error(client.get("/api/jobs", params={"limit": "x"}), 422)
    assert validation["loc"] == ["query", "limit"]
    broken = client.post(
        "/api/setups", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert _error(broken, 422)["loc"][0] == "body"
    multipart = client.post(
        "/api/tyres",
        content=b"--x\r\nnot a part",
        headers={"content-type": "multipart/form-data; boundary=x"},
    )
    assert multipart.status_code in (400, 422)
    assert all(set(e) == {"loc", "msg", "type"} for e in multipart.json()["detail"])
    big = client.post(
        "/api/setups", content=b"x" * 2_100_000, headers={"content-type": "application/json"}
    )
    assert _error(big, 413) == {
        "loc": ["body"],
        "msg": "request body larger than 2000000 bytes",
        "type": "too_large",
    }


@pytest.mark.parametrize(
    ("method", "path", "allow"),
    [
        ("DELETE", "/api/jobs", "GET, POST"),
        ("PUT", "/api/setups", "GET, POST"),
        ("PATCH", "/api/setups/1/revisions", "GET, POST"),
        ("GET", "/api/jobs/1/cancel", "POST"),
        ("POST", "/api/jobs/1", "GET"),
        ("DELETE", "/api/jobs/1/result", "GET, HEAD"),
        ("POST", "/api/tyres/" + "ab" * 32, "GET, HEAD"),
        ("POST", "/index.html", "GET, HEAD"),
    ],
)
def test_405_lists_every_allowed_method(
    client: httpx.Client, method: str, path: str, allow: str
) -> None:
    response = client.request(method, path)
    assert _error(response, 405)["type"] == "method_not_allowed"
    assert response.headers["allow"] == allow


def test_head_on_result_urls_sends_the_get_headers_only(
    client: httpx.Client, done_job: dict[str, Any]
) -> None:
    result_id = done_job["result"]["id"]
    for path, params in (
        (f"/api/jobs/{done_job['id']}/result", {}),
        (f"/api/jobs/{done_job['id']}/result", {"format": "csv"}),
        (f"/api/results/{result_id}/export", {}),
        (f"/api/results/{result_id}/export", {"format": "csv"}),
    ):
        got = client.get(path, params=params)
        head = client.head(path, params=params)
        assert got.status_code == head.status_code == 200
        assert head.content == b""
        assert head.headers["content-length"] == str(len(got.content))
        for name in ("content-type", "content-disposition"):
            assert head.headers[name] == got.headers[name]
    assert client.head("/api/jobs/9999/result").status_code == 404
    tyre = client.get("/api/tyres").json()["data"][0]["sha256"]
    head = client.head(f"/api/tyres/{tyre}")
    assert head.status_code == 200 and head.content == b""
    assert int(head.headers["content-length"]) == len(client.get(f"/api/tyres/{tyre}").content)


def test_a_revision_equal_to_the_latest_stores_nothing(client: httpx.Client) -> None:
    setup_id = client.get("/api/setups").json()["data"][-1]["id"]
    latest = client.get(f"/api/setups/{setup_id}").json()
    before = client.get(f"/api/setups/{setup_id}/revisions").json()["total"]
    same = client.post(
        f"/api/setups/{setup_id}/revisions",
        json={"setup": latest["latest"]["setup"], "note": "no change"},
    )
    assert same.status_code == 200, same.text
    assert same.json()["revision"] == latest["revision"]
    assert same.json()["note"] == latest["latest"]["note"]
    assert client.get(f"/api/setups/{setup_id}/revisions").json()["total"] == before

    changed = copy.deepcopy(latest["latest"]["setup"])
    changed["mass"]["total_kg"] += 1.0
    posted = client.post(f"/api/setups/{setup_id}/revisions", json={"setup": changed})
    assert posted.status_code == 201 and posted.json()["revision"] == latest["revision"] + 1
    # The same change again is the new latest revision: 200, nothing stored.
    again = client.post(f"/api/setups/{setup_id}/revisions", json={"setup": changed})
    assert again.status_code == 200 and again.json()["revision"] == posted.json()["revision"]
    assert client.get(f"/api/setups/{setup_id}/revisions").json()["total"] == before + 1


def test_openapi_documents_the_error_body_400_and_401(client: httpx.Client) -> None:
    spec = client.get("/openapi.json").json()
    error = {"$ref": "#/components/schemas/ErrorBody"}
    assert set(spec["components"]["schemas"]["ErrorDetail"]["properties"]) == {"loc", "msg", "type"}
    for template, operations in spec["paths"].items():
        for method, operation in operations.items():
            responses = operation["responses"]
            assert {"400", "422"} <= set(responses), (method, template)
            if method == "post" and template not in READ_ONLY_POSTS:
                # Every write takes a bearer token once tokens exist.
                assert "401" in responses, (method, template)
            for code, response in responses.items():
                if code.startswith("4"):
                    assert response["content"]["application/json"]["schema"] == error
    for path in LISTS:
        page = spec["paths"][path]["get"]
        names = {p["name"] for p in page["parameters"]}
        assert {"limit", "offset"} <= names, path
