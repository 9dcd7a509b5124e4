"""`POST /api/telemetry/usage`: the driver's usage of a done g-g job's envelopes, exactly as
`cornerlab.telemetry.usage_json` computes it (and the command line writes it)."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from cornerlab.results import to_jsonable
from cornerlab.telemetry import envelope_usage, parse_telemetry, usage_json
from tests.service.conftest import CORNERLAB, REPO, ServiceProcess, wait_for

LAP = REPO / "examples" / "telemetry" / "synthetic-gt-lap.csv"


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=120) as http:
        yield http


def _job(client: httpx.Client, kind: str, params: dict[str, Any]) -> dict[str, Any]:
    setups = client.get("/api/setups").json()["data"]
    setup_id = next(s["id"] for s in setups if s["name"] == "RWD GT car")
    posted = client.post("/api/jobs", json={"setup_id": setup_id, "kind": kind, "params": params})
    assert posted.status_code == 202, posted.text
    job = wait_for(client, posted.json()["id"], timeout=300)
    assert job["status"] == "done", job
    return job


@pytest.fixture(scope="module")
def gg_job(client: httpx.Client) -> dict[str, Any]:
    return _job(client, "gg", {"speed_kph": [80.0, 140.0], "ax_levels": 3})


def _usage(client: httpx.Client, **body: Any) -> httpx.Response:
    return client.post("/api/telemetry/usage", json=body)


def test_usage_is_what_telemetry_computes_for_the_jobs_envelopes(
    client: httpx.Client, gg_job: dict[str, Any], tmp_path: Path
) -> None:
    text = LAP.read_text()
    response = _usage(client, job_id=gg_job["id"], csv=text)
    assert response.status_code == 200, response.text
    usage = response.json()
    result = client.get(f"/api/jobs/{gg_job['id']}/result").json()
    log = parse_telemetry(text)
    expected = to_jsonable(usage_json(log, envelope_usage(result["envelopes"], log)))
    assert usage == expected
    assert usage["samples"] == 221 and len(usage["usage"]) == 221
    assert set(usage["data"]) == {"ax_mps2", "ay_mps2", "speed_mps"}
    assert usage["units"] == {"ax": "g", "ay": "g", "speed": "kph"}
    assert [b["speed_mps"] for b in usage["bins"]] == pytest.approx([80 / 3.6, 140 / 3.6])

    # The command line's overlay of the same result gives the same block, but for its source.
    saved = tmp_path / "gg.json"
    saved.write_text(json.dumps(result))
    out = tmp_path / "with-telemetry.json"
    subprocess.run(
        [str(CORNERLAB), "telemetry", str(saved), str(LAP), "--out", str(out)],
        check=True,
        capture_output=True,
        timeout=120,
    )
    block = json.loads(out.read_text())["telemetry"]
    assert block["source"] == LAP.name and usage["source"] == ""
    assert {**block, "source": ""} == usage


def test_options_choose_columns_and_units(client: httpx.Client, gg_job: dict[str, Any]) -> None:
    text = "t,long,lat,v\n0,0.1,0.9,30\n1,0.2,-0.8,35\n"
    chosen = _usage(
        client,
        job_id=gg_job["id"],
        csv=text,
        ax_column="long",
        ay_column="lat",
        speed_column="v",
        accel_unit="g",
        speed_unit="mps",
    )
    assert chosen.status_code == 200, chosen.text
    body = chosen.json()
    assert body["columns"] == {"ax": "long", "ay": "lat", "speed": "v"}
    assert body["data"]["ay_mps2"] == pytest.approx([0.9 * 9.80665, -0.8 * 9.80665])


@pytest.mark.parametrize(
    ("body", "loc", "words"),
    [
        ({"csv": "time,speed_kph,ay_g\n0,100,0.5\n"}, ["body", "csv", "ax"], "no ax column"),
        ({"csv": "ax_g,ay_g,speed_kph\n0.1,x,100\n"}, ["body", "csv", "ay_g"], "is not a number"),
        ({"csv": "ax,ay,speed\n"}, ["body", "csv"], "no data rows"),
        ({"csv": "/etc/passwd"}, ["body", "csv"], "no data rows"),  # text, never a path
        (
            {"csv": LAP.read_text(), "ax_column": "long"},
            ["body", "ax_column"],
            "no column 'long'",
        ),
        (
            {"csv": LAP.read_text(), "accel_unit": "mps2"},
            ["body", "accel_unit"],
            "contradicts the header",
        ),
        ({"csv": "ax,ay,speed\n0.1,0.2,30\n"}, ["body", "accel_unit"], "looks like g"),
    ],
)
def test_a_bad_csv_is_a_422_naming_the_column_or_option(
    client: httpx.Client, gg_job: dict[str, Any], body: dict[str, Any], loc: list[str], words: str
) -> None:
    response = _usage(client, job_id=gg_job["id"], **body)
    assert response.status_code == 422, response.text
    [error] = response.json()["detail"]
    assert error["loc"] == loc and words in error["msg"], error


def test_job_and_body_errors(client: httpx.Client, gg_job: dict[str, Any]) -> None:
    text = LAP.read_text()
    missing = _usage(client, job_id=99999, csv=text)
    assert missing.status_code == 404
    wt = _job(client, "wt", {"speed_kph": 100.0, "ay_mps2": 8.0})
    not_gg = _usage(client, job_id=wt["id"], csv=text)
    assert not_gg.status_code == 409 and "not a g-g job" in not_gg.json()["detail"][0]["msg"]
    unknown = _usage(client, job_id=gg_job["id"], csv=text, units="g")
    assert [e["loc"] for e in unknown.json()["detail"]] == [["body", "units"]]
    bad_unit = _usage(client, job_id=gg_job["id"], csv=text, speed_unit="mph")
    assert [e["loc"] for e in bad_unit.json()["detail"]] == [["body", "speed_unit"]]
    big = _usage(client, job_id=gg_job["id"], csv="x" * 2_100_000)
    assert big.status_code == 413
