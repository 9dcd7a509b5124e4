"""Typed job kinds over REST: the body is a union discriminated by `kind`, every kind's
parameters are in OpenAPI with bounds and an example, and bad parameters are a 422 at their
location under `body.params` with the command line's wording."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from cornerlab import kinds
from tests.service.conftest import ServiceProcess, wait_for

GRID = {"start": -4.0, "stop": 4.0, "count": 3}
YMD = {"speed_kph": 80.0, "beta_deg": GRID, "steer_deg": GRID}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=60) as http:
        yield http


@pytest.fixture(scope="module")
def setup_id(client: httpx.Client) -> int:
    setups = client.get("/api/setups").json()["data"]
    return int(next(s["id"] for s in setups if s["name"] == "RWD GT car"))


def _submit(client: httpx.Client, setup_id: int, kind: str, params: Any) -> httpx.Response:
    return client.post("/api/jobs", json={"setup_id": setup_id, "kind": kind, "params": params})


def test_openapi_has_a_typed_body_per_kind(client: httpx.Client) -> None:
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    body = schemas["JobCreate"]
    mapping = body["discriminator"]["mapping"]
    assert body["discriminator"]["propertyName"] == "kind"
    assert set(mapping) == set(kinds.KIND_MODULES)
    for name in kinds.KIND_MODULES:
        job = schemas[mapping[name].rsplit("/", 1)[-1]]
        assert job["properties"]["kind"]["const"] == name
        params = schemas[job["properties"]["params"]["$ref"].rsplit("/", 1)[-1]]
        assert params["additionalProperties"] is False and params["examples"], name
        for field in params["properties"].values():
            assert field.get("description"), (name, field)
    speed = schemas["YmdParams"]["properties"]["speed_kph"]
    assert (speed["minimum"], speed["maximum"]) == (1.0, 500.0)
    # The result of every kind is documented too, on both result URLs.
    results = schemas["ResultBody"]
    assert set(results["discriminator"]["mapping"]) == set(kinds.KIND_MODULES)
    for path in ("/api/jobs/{job_id}/result", "/api/results/{result_id}/export"):
        ok = spec["paths"][path]["get"]["responses"]["200"]["content"]
        assert ok["application/json"]["schema"] == {"$ref": "#/components/schemas/ResultBody"}
    metrics = schemas["YmdMetricsBlock"]["properties"]["max_trim_ay_mps2"]
    assert "[m/s^2]" in metrics["description"]


def test_unknown_parameter_names_are_a_422_naming_them(client: httpx.Client, setup_id: int) -> None:
    before = client.get("/api/jobs").json()["total"]
    response = _submit(client, setup_id, "ymd", {**YMD, "sped_kph": 80, "unknown": 1})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert [e["loc"] for e in detail] == [
        ["body", "params", "sped_kph"],
        ["body", "params", "unknown"],
    ]
    assert detail[0]["type"] == "extra_forbidden"
    assert detail[0]["msg"].startswith("sped_kph is not a parameter of the ymd kind (it takes")
    # Nothing was stored.
    assert client.get("/api/jobs").json()["total"] == before


@pytest.mark.parametrize(
    ("kind", "params", "loc", "msg"),
    [
        ("gg", {"speed_kph": [60, 900]}, ["speed_kph", 1], "speed_kph[1] must be within [1, 500]"),
        ("gg", {"speed_kph": [60], "ax_levels": 0}, ["ax_levels"], "ax_levels must be an integer"),
        ("wt", {"speed_kph": 100}, ["ay_mps2"], "ay_mps2 is required"),
        ("handling", {"radius_m": [40, 2]}, ["radius_m", 1], "radius_m[1] must be within"),
        (
            "ymd",
            {**YMD, "throttle": 0.5, "tangential_accel_mps2": 1.0},
            ["throttle"],
            "throttle and tangential_accel_mps2 are exclusive",
        ),
        (
            "sweep",
            {**YMD, "parameter": "mass.total_kg", "values": {"start": 1, "stop": 2, "step": 1}},
            ["values", "step"],
            "values.step is not a range field (start, stop, count)",
        ),
        (
            "sweep",
            {**YMD, "parameter": "mass.total_kg", "values": [1200.0, "x"]},
            ["values", 1],
            "values[1] must be a finite number",
        ),
        (
            "solve",
            {"speed_kph": 80, "beta_deg": 60, "steer_deg": 1},
            ["beta_deg"],
            "beta_deg must be",
        ),
    ],
)
def test_parameter_errors_are_located_by_pydantic(
    client: httpx.Client, setup_id: int, kind: str, params: Any, loc: list[Any], msg: str
) -> None:
    response = _submit(client, setup_id, kind, params)
    assert response.status_code == 422, response.text
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "params", *loc]
    assert error["msg"].startswith(msg), error["msg"]


def test_kind_and_body_errors(client: httpx.Client, setup_id: int) -> None:
    unknown = client.post("/api/jobs", json={"setup_id": setup_id, "kind": "stint", "params": {}})
    [error] = unknown.json()["detail"]
    assert (
        error["loc"] == ["body", "kind"]
        and "ymd, solve, gg, wt, handling, sweep, study, optimise, lap" in error["msg"]
    )
    missing = client.post("/api/jobs", json={"setup_id": setup_id, "params": YMD})
    assert missing.json()["detail"] == [
        {"loc": ["body", "kind"], "msg": "kind is required", "type": "union_tag_not_found"}
    ]
    no_params = client.post("/api/jobs", json={"setup_id": setup_id, "kind": "ymd"})
    assert [e["loc"] for e in no_params.json()["detail"]] == [["body", "params"]]


def test_a_job_stores_its_normalised_parameters_and_runs(
    client: httpx.Client, setup_id: int
) -> None:
    # Parameters with defaults only: the stored ones are the kind's normalised form.
    posted = client.post("/api/jobs", json={"setup_id": setup_id, "kind": "handling"})
    assert posted.status_code == 202, posted.text
    job = posted.json()
    assert job["params"] == kinds.parse("handling", {}).normalised()
    ymd = _submit(client, setup_id, "ymd", {**YMD, "beta_deg": 1.5})
    assert ymd.status_code == 202, ymd.text
    assert ymd.json()["params"]["beta_deg"] == {"start": 1.5, "stop": 1.5, "count": 1}
    assert ymd.json()["grid_points"] == 3
    done = wait_for(client, ymd.json()["id"])
    assert done["status"] == "done", done
    result = client.get(f"/api/jobs/{done['id']}/result").json()
    assert result["params"] == ymd.json()["params"]
    client.post(f"/api/jobs/{job['id']}/cancel")
