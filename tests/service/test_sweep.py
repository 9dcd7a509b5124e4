"""The `sweep` job kind over REST: equal to the command line, bad path or value is a 422."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.service.conftest import CORNERLAB, EXAMPLES, ServiceProcess, wait_for

FRONT_ARB = "suspension.front.arb_roll_stiffness_Nm_per_deg"
SWEEP = {
    "parameter": FRONT_ARB,
    "values": [500.0, 900.0, 1300.0],
    "speed_kph": 100.0,
    "beta_deg": {"start": -6.0, "stop": 6.0, "count": 7},
    "steer_deg": {"start": -6.0, "stop": 6.0, "count": 5},
    "throttle": 0.0,
}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Any:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


def _gt_id(client: httpx.Client) -> int:
    for row in client.get("/api/setups").json()["data"]:
        if row["name"] == "RWD GT car":
            return int(row["id"])
    raise AssertionError("the reference GT setup is not loaded")


def _submit(client: httpx.Client, params: dict[str, Any]) -> httpx.Response:
    return client.post(
        "/api/jobs", json={"setup_id": _gt_id(client), "kind": "sweep", "params": params}
    )


def test_rest_sweep_equals_command_line(client: httpx.Client, tmp_path: Path) -> None:
    out = tmp_path / "cli.json"
    subprocess.run(
        [
            str(CORNERLAB),
            "sweep",
            str(EXAMPLES / "rwd-gt-car.json"),
            "--parameter",
            FRONT_ARB,
            "--values",
            "500,900,1300",
            "--speed-kph",
            "100",
            "--beta-deg=-6:6:7",
            "--steer-deg=-6:6:5",
            "--throttle",
            "0",
            "--out",
            str(out),
        ],
        check=True,
        timeout=300,
        capture_output=True,
    )
    cli = json.loads(out.read_text())
    posted = _submit(client, SWEEP)
    assert posted.status_code == 202, posted.text
    job = wait_for(client, posted.json()["id"])
    assert job["status"] == "done", job
    assert job["progress"] == 1.0
    rest = client.get(f"/api/jobs/{job['id']}/result").json()
    # The stored setup names its tyres by hash instead of by path: only the setup's own hash
    # differs; every number is identical (same code, same input, no tolerance).
    assert rest["setup"].pop("sha256") == job["result"]["setup_sha256"]
    cli["setup"].pop("sha256")
    assert rest == cli
    limit = rest["metrics"]["limit_yaw_moment_Nm"]
    assert limit == sorted(limit, reverse=True)  # stiffer front bar, more understeer
    # The stored provenance keeps the metric series; the CSV has one row per value.
    assert job["result"]["metrics"]["limit_yaw_moment_Nm"] == limit
    rows = list(
        csv.DictReader(
            line
            for line in client.get(
                f"/api/jobs/{job['id']}/result", params={"format": "csv"}
            ).text.splitlines()
            if not line.startswith("#")
        )
    )
    assert [float(r[FRONT_ARB]) for r in rows] == SWEEP["values"]
    assert [float(r["limit_yaw_moment_Nm"]) for r in rows] == pytest.approx(limit, rel=1e-12)


def _detail(response: httpx.Response) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    detail: list[dict[str, Any]] = response.json()["detail"]
    assert len(detail) == 1
    return detail[0]


def test_bad_path_or_value_is_a_422_naming_the_field(client: httpx.Client) -> None:
    before = len(client.get("/api/jobs").json()["data"])
    missing = _detail(_submit(client, {**SWEEP, "parameter": "suspension.front.arb"}))
    assert missing["loc"] == ["body", "params", "parameter"]
    assert "'suspension.front.arb' is not a field" in missing["msg"]
    text = _detail(_submit(client, {**SWEEP, "parameter": "tyres.front.model"}))
    assert text["loc"] == ["body", "params", "parameter"] and "not a number" in text["msg"]
    negative = _detail(_submit(client, {**SWEEP, "values": [500.0, -10.0]}))
    assert negative["loc"] == ["body", "params", "values", 1]
    assert f"{FRONT_ARB} must be >= 0 (got -10)" in negative["msg"]
    count = _detail(_submit(client, {**SWEEP, "values": {"start": 1, "stop": 2, "count": 99}}))
    assert count["loc"] == ["body", "params", "values", "count"]
    speed = _detail(_submit(client, {**SWEEP, "speed_kph": -1}))
    assert speed["loc"] == ["body", "params", "speed_kph"]
    # 25 values of a 41 x 41 diagram are 42025 points, over the service's 20000.
    big = {
        **SWEEP,
        "values": {"start": 500, "stop": 1300, "count": 25},
        "beta_deg": {"start": -8, "stop": 8, "count": 41},
        "steer_deg": {"start": -8, "stop": 8, "count": 41},
    }
    too_many = _detail(_submit(client, big))
    assert too_many["loc"] == ["body", "params"] and "42025 grid points" in too_many["msg"]
    # None of them was stored as a job.
    assert len(client.get("/api/jobs").json()["data"]) == before
