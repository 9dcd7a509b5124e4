"""The REST contract of SPEC §7 against a real `cornerlab serve` (uvicorn) on a SQLite file."""

from __future__ import annotations

import copy
import csv
import hashlib
import json
import subprocess
import threading
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.service.conftest import (
    CORNERLAB,
    EXAMPLES,
    REPO,
    ServiceProcess,
    example_body,
    wait_for,
)

TYRE_FILE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula62_Parameters.tir"
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -6.0, "stop": 6.0, "count": 7},
    "steer_deg": {"start": -6.0, "stop": 6.0, "count": 5},
    "throttle": 0.0,
}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Any:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


def _data_lines(text: str) -> list[str]:
    """The CSV rows of an export, without its `#` metadata lines."""
    return [line for line in text.splitlines() if not line.startswith("#")]


def _setup_id(client: httpx.Client, name: str) -> int:
    for row in client.get("/api/setups").json()["data"]:
        if row["name"] == name:
            return int(row["id"])
    raise AssertionError(f"no setup named {name!r}")


def _uploaded_setup(client: httpx.Client) -> dict[str, Any]:
    """The RWD GT reference setup with its tyres replaced by a freshly uploaded MF 6.2 file."""
    sha = client.post(
        "/api/tyres", files={"file": (TYRE_FILE.name, TYRE_FILE.read_bytes())}
    ).json()["sha256"]
    body = example_body("rwd-gt-car.json")
    for axle in ("front", "rear"):
        body["tyres"][axle] = {"model": "mf", "tir_sha256": sha}
    return body


def _run(client: httpx.Client, setup_id: int, revision: int | None, params: dict[str, Any]) -> Any:
    response = client.post(
        "/api/jobs",
        json={"setup_id": setup_id, "revision": revision, "kind": "ymd", "params": params},
    )
    assert response.status_code == 202, response.text
    return wait_for(client, response.json()["id"])


def test_health_docs_and_dashboard(client: httpx.Client) -> None:
    health = client.get("/api/health")
    assert health.status_code == 200
    assert health.json()["runner"] == "local" and health.json()["database"] == "sqlite"
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    for path in (
        "/api/setups",
        "/api/setups/{setup_id}/revisions",
        "/api/tyres",
        "/api/jobs",
        "/api/jobs/{job_id}",
        "/api/jobs/{job_id}/cancel",
        "/api/jobs/{job_id}/result",
        "/api/jobs/{job_id}/events",
        "/api/compare",
        "/api/results",
    ):
        assert path in spec["paths"], path
    assert "examples" in spec["components"]["schemas"]["JobCreate"]
    if (REPO / "frontend" / "index.html").is_file():
        page = client.get("/")
        assert page.status_code == 200 and "text/html" in page.headers["content-type"]


def test_reference_setups_and_their_tyres_are_loaded(client: httpx.Client) -> None:
    names = {json.loads(p.read_text())["name"] for p in EXAMPLES.glob("*.json")}
    setups = client.get("/api/setups").json()
    assert {row["name"] for row in setups["data"]} >= names
    stored = {row["sha256"] for row in client.get("/api/tyres").json()["data"]}
    gt = client.get(f"/api/setups/{_setup_id(client, 'RWD GT car')}").json()["latest"]
    tir = (EXAMPLES / "../tyres/mfeval/MagicFormula61_Parameters.tir").resolve()
    expected = hashlib.sha256(tir.read_bytes()).hexdigest()
    assert gt["tyre_sha256"] == {"front": expected, "rear": expected}
    assert gt["setup"]["tyres"]["front"] == {"model": "mf", "tir_sha256": expected}
    assert expected in stored
    # The stored file is the uploaded text, byte for byte.
    assert client.get(f"/api/tyres/{expected}").content == tir.read_bytes()


def test_round_trip_setup_revisions_job_result_compare(client: httpx.Client) -> None:
    first = client.post("/api/tyres", files={"file": (TYRE_FILE.name, TYRE_FILE.read_bytes())})
    again = client.post("/api/tyres", files={"file": ("copy.tir", TYRE_FILE.read_bytes())})
    assert first.status_code in (200, 201) and again.status_code == 200
    assert first.json()["sha256"] == again.json()["sha256"]
    assert first.json()["fittyp"] == 62

    body = _uploaded_setup(client)
    created = client.post("/api/setups", json={"setup": body, "author": "jo", "note": "base"})
    assert created.status_code == 201, created.text
    setup_id, revision = created.json()["id"], created.json()["revision"]
    assert revision == 1 and created.json()["latest"]["author"] == "jo"

    stiffer = copy.deepcopy(body)
    stiffer["suspension"]["rear"]["arb_roll_stiffness_Nm_per_deg"] = 800.0
    second = client.post(
        f"/api/setups/{setup_id}/revisions",
        json={"setup": stiffer, "author": "kim", "note": "stiffer rear bar"},
    )
    assert second.status_code == 201, second.text
    assert second.json()["revision"] == 2 and second.json()["parent_revision"] == 1
    history = client.get(f"/api/setups/{setup_id}/revisions").json()
    assert [r["revision"] for r in history["data"]] == [1, 2]
    assert [r["author"] for r in history["data"]] == ["jo", "kim"]
    # Revisions are immutable: revision 1 still holds the original body.
    old = client.get(f"/api/setups/{setup_id}/revisions/1").json()
    assert old["setup"]["suspension"]["rear"]["arb_roll_stiffness_Nm_per_deg"] == 500.0
    assert client.get(f"/api/setups/{setup_id}").json()["revision"] == 2

    jobs = [_run(client, setup_id, n, SMALL_YMD) for n in (1, 2)]
    for job in jobs:
        assert job["status"] == "done", job
        assert job["progress"] == 1.0 and job["runner"] == "local"
        assert job["result"]["tyre_sha256"] == [first.json()["sha256"]]
        assert job["result"]["stored_bytes"] < job["result"]["size_bytes"]
    result = client.get(f"/api/jobs/{jobs[0]['id']}/result").json()
    assert set(result) >= {"kind", "solver_version", "setup", "grid", "points", "wheels", "metrics"}
    assert result["kind"] == "ymd"
    assert result["setup"]["sha256"] == jobs[0]["result"]["setup_sha256"]
    assert len(result["points"]["ay_mps2"]) == 7 and len(result["points"]["ay_mps2"][0]) == 5
    assert len(result["wheels"]["fz_N"][3][2]) == 4
    rows = list(
        csv.DictReader(
            _data_lines(
                client.get(f"/api/jobs/{jobs[0]['id']}/result", params={"format": "csv"}).text
            )
        )
    )
    assert len(rows) == 35
    # The export says what it is: kind, setup, job and revision, and the conditions it ran with.
    exported_csv = client.get(f"/api/jobs/{jobs[0]['id']}/result", params={"format": "csv"}).text
    meta = dict(
        line[2:].split(": ", 1) for line in exported_csv.splitlines() if line.startswith("# ")
    )
    assert meta["result"] == "ymd" and meta["setup"] == result["setup"]["name"]
    assert meta["job"] == str(jobs[0]["id"]) and meta["setup_revision"].startswith("setup ")
    assert json.loads(meta["params"])["speed_kph"] == result["params"]["speed_kph"]
    exported = client.get(f"/api/results/{jobs[0]['result']['id']}/export")
    assert exported.json() == result

    compare = client.get("/api/compare", params={"jobs": f"{jobs[0]['id']},{jobs[1]['id']}"})
    assert compare.status_code == 200
    diff = compare.json()["parameters"]
    assert diff == {"suspension.rear.arb_roll_stiffness_Nm_per_deg": [500.0, 800.0]}
    metric = compare.json()["metrics"]["max_ay_mps2"]
    assert metric["deltas"][0] == 0.0
    assert metric["deltas"][1] == pytest.approx(metric["values"][1] - metric["values"][0])

    archived = client.post(f"/api/setups/{setup_id}/archive").json()
    assert archived["archived"] is True
    assert setup_id not in [s["id"] for s in client.get("/api/setups").json()["data"]]
    listed = client.get("/api/setups", params={"include_archived": True}).json()["data"]
    assert setup_id in [s["id"] for s in listed]
    assert client.get(f"/api/jobs/{jobs[0]['id']}/result").status_code == 200
    assert client.post(f"/api/setups/{setup_id}/restore").json()["archived"] is False


def test_rest_result_equals_command_line(client: httpx.Client, tmp_path: Path) -> None:
    out = tmp_path / "cli.json"
    subprocess.run(
        [
            str(CORNERLAB),
            "ymd",
            str(EXAMPLES / "rwd-gt-car.json"),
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
    )
    cli = json.loads(out.read_text())
    job = _run(client, _setup_id(client, "RWD GT car"), None, {**SMALL_YMD, "method": "fast"})
    assert job["status"] == "done", job
    rest = client.get(f"/api/jobs/{job['id']}/result").json()
    # The stored setup names its tyre by hash instead of by path, so only the setup's own hash
    # differs; every computed number is identical (same code, same input, no tolerance).
    assert rest["setup"].pop("sha256") == job["result"]["setup_sha256"]
    cli["setup"].pop("sha256")
    assert rest == cli


def test_concurrent_submissions(client: httpx.Client) -> None:
    setup_id = _setup_id(client, "FWD touring car")
    speeds = [60.0 + 10.0 * i for i in range(8)]
    responses: dict[float, httpx.Response] = {}

    def submit(speed: float) -> None:
        with httpx.Client(base_url=str(client.base_url), timeout=30) as own:
            responses[speed] = own.post(
                "/api/jobs",
                json={
                    "setup_id": setup_id,
                    "kind": "ymd",
                    "params": {**SMALL_YMD, "speed_kph": speed},
                },
            )

    threads = [threading.Thread(target=submit, args=(s,)) for s in speeds]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert [responses[s].status_code for s in speeds] == [202] * len(speeds)
    ids = {responses[s].json()["id"] for s in speeds}
    assert len(ids) == len(speeds)
    for speed in speeds:
        job = wait_for(client, responses[speed].json()["id"])
        assert job["status"] == "done", job
        grid = client.get(f"/api/jobs/{job['id']}/result").json()["grid"]
        # Each job computed its own request: 1e-9 m/s is far below any mix-up (>= 2.7 m/s apart).
        assert grid["speed_mps"] == pytest.approx(speed / 3.6, abs=1e-9)


def test_event_stream_reports_progress_to_the_end(client: httpx.Client) -> None:
    job = client.post(
        "/api/jobs",
        json={"setup_id": _setup_id(client, "RWD GT car"), "kind": "ymd", "params": SMALL_YMD},
    ).json()
    events: list[tuple[str, dict[str, Any]]] = []
    with client.stream("GET", f"/api/jobs/{job['id']}/events", timeout=120) as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        name = ""
        for line in stream.iter_lines():
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                events.append((name, json.loads(line.removeprefix("data: "))))
    assert events[-1][0] == "end" and events[-1][1]["status"] == "done"
    assert all(name == "progress" for name, _ in events[:-1])
    progress = [data["progress"] for _, data in events]
    assert progress == sorted(progress) and progress[-1] == 1.0


def test_cancel_a_running_job(client: httpx.Client) -> None:
    # The point-by-point reference method on 41 x 41 takes far longer than the cancel.
    params = {
        **SMALL_YMD,
        "method": "reference",
        "beta_deg": {"start": -8, "stop": 8, "count": 41},
        "steer_deg": {"start": -8, "stop": 8, "count": 41},
    }
    job = client.post(
        "/api/jobs",
        json={"setup_id": _setup_id(client, "RWD GT car"), "kind": "ymd", "params": params},
    ).json()
    cancelled = client.post(f"/api/jobs/{job['id']}/cancel")
    assert cancelled.status_code == 200
    final = wait_for(client, job["id"], timeout=60)
    assert final["status"] == "cancelled" and final["result"] is None
    assert client.get(f"/api/jobs/{job['id']}/result").status_code == 409
    assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 409
