"""The track library over real HTTP (upload, list, download, HEAD, dedupe, 422), lap jobs on a
stored track equal to the command line's, and the track recorded for comparisons."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.service.conftest import CORNERLAB, EXAMPLES, REPO, ServiceProcess, wait_for

TRACKS = REPO / "examples" / "tracks"
MEASURED = REPO / "examples" / "telemetry" / "synthetic-gt-lap.csv"
# The smallest g-g-V a lap takes (three speeds, one tangential level): the tests check the
# plumbing, the lap's physics has its own tests (tests/lap).
SMALL_LAP = {"speed_count": 3, "ax_levels": 1}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=60) as http:
        yield http


def _upload(
    client: httpx.Client, filename: str, data: bytes, name: str | None = None
) -> httpx.Response:
    return client.post(
        "/api/tracks",
        files={"file": (filename, data, "text/csv")},
        data={} if name is None else {"name": name},
    )


def _setup_id(client: httpx.Client, name: str) -> int:
    setups = client.get("/api/setups").json()["data"]
    return int(next(s["id"] for s in setups if s["name"] == name))


def _lap(client: httpx.Client, setup_id: int, params: dict[str, Any]) -> dict[str, Any]:
    posted = client.post("/api/jobs", json={"setup_id": setup_id, "kind": "lap", "params": params})
    assert posted.status_code == 202, posted.text
    job = wait_for(client, posted.json()["id"], timeout=300)
    assert job["status"] == "done", job
    return job


def test_upload_list_download_head_and_dedupe(client: httpx.Client) -> None:
    data = (TRACKS / "skidpad.csv").read_bytes()
    first = _upload(client, "skidpad.csv", data)
    assert first.status_code == 201, first.text
    body = first.json()
    assert body["sha256"] == hashlib.sha256(data).hexdigest()
    assert body["filename"] == "skidpad.csv" and body["name"] == "skidpad"
    assert body["form"] == "curvature" and body["closed"] is True
    assert body["size_bytes"] == len(data) and body["author"] == "anonymous"
    # A 40 m circle: one corner of 40 m radius, 2 pi 40 m long (the file's own nodes, 1e-3 m).
    assert body["corners"] == 1 and body["tightest_radius_m"] == pytest.approx(40.0, rel=1e-9)
    assert body["length_m"] == pytest.approx(251.327, abs=1e-3)
    again = _upload(client, "renamed.csv", data, name="other")
    assert again.status_code == 200 and again.json() == body
    listing = client.get("/api/tracks", params={"limit": 1000}).json()
    assert body in listing["data"] and listing["total"] == len(listing["data"])
    assert (
        client.get("/api/tracks", params={"limit": 1, "offset": 0}).json()["total"]
        == (listing["total"])
    )
    got = client.get(f"/api/tracks/{body['sha256']}")
    assert got.status_code == 200 and got.content == data
    assert got.headers["content-disposition"] == 'attachment; filename="skidpad.csv"'
    head = client.head(f"/api/tracks/{body['sha256']}")
    assert head.status_code == 200 and head.content == b""
    assert int(head.headers["content-length"]) == len(data)
    assert client.get(f"/api/tracks/{'0' * 64}").status_code == 404
    assert client.head(f"/api/tracks/{'0' * 64}").status_code == 404


def test_every_form_is_read_and_a_name_kept(client: httpx.Client) -> None:
    straight = _upload(client, "straight.csv", (TRACKS / "straight.csv").read_bytes(), "drag")
    assert straight.status_code in (200, 201), straight.text
    # A straight turns through 0 degrees: it does not close, so it is an open path.
    assert straight.json()["closed"] is False and straight.json()["corners"] == 0
    assert straight.json()["tightest_radius_m"] is None
    # A 100 m radius circle as a centreline, 90 points, closing on itself.
    angles = [2 * math.pi * k / 90 for k in range(90)]
    centreline = "x_m,y_m\n" + "".join(
        f"{100 * math.cos(a):.6f},{100 * math.sin(a):.6f}\n" for a in angles
    )
    circle = _upload(client, "circle.csv", centreline.encode(), "ring")
    assert circle.status_code == 201, circle.text
    assert circle.json()["form"] == "centreline" and circle.json()["name"] == "ring"
    assert circle.json()["closed"] is True
    measured = _upload(client, MEASURED.name, MEASURED.read_bytes())
    assert measured.status_code in (200, 201), measured.text
    assert measured.json()["form"] in ("logged", "measured")


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("distance_m,curvature_1pm\n0,0.01\n5,0.01\n4,0.01\n", "bad.csv:4"),
        ("distance_m,curvature_1pm\n0,0.01\n5,nan\n10,0.01\n", "bad.csv:3"),
        ("distance_m,curvature_1pm\n0,0.5\n5,0.5\n10,0.5\n", "bad.csv:2"),
        ("distance_m,curvature_1pm\n0,0.01\n", "bad.csv"),
        ("lap,of,nothing\n1,2,3\n4,5,6\n", "bad.csv"),
    ],
)
def test_a_bad_track_is_a_422_naming_file_line_and_column(
    client: httpx.Client, text: str, where: str
) -> None:
    before = client.get("/api/tracks").json()["total"]
    response = _upload(client, "bad.csv", text.encode())
    assert response.status_code == 422, response.text
    detail = response.json()["detail"][0]
    assert detail["loc"] == ["body", "file"] and detail["msg"].startswith(where), detail
    if ":" in where:
        assert "column " in detail["msg"], detail
    assert client.get("/api/tracks").json()["total"] == before


def test_a_file_that_is_not_utf8_or_empty_is_a_422(client: httpx.Client) -> None:
    latin = "# piste d'été\ndistance_m,curvature_1pm\n0,0\n100,0\n".encode("latin-1")
    response = _upload(client, "latin.csv", latin)
    assert response.status_code == 422
    assert response.json()["detail"][0]["msg"].startswith("latin.csv:1: not UTF-8")
    empty = _upload(client, "empty.csv", b"  \n")
    assert empty.status_code == 422 and "empty" in empty.json()["detail"][0]["msg"]


def test_an_unknown_track_hash_is_a_422_at_the_field(client: httpx.Client) -> None:
    setup_id = _setup_id(client, "RWD GT car")
    for field in ("track_sha256", "measured_sha256"):
        params: dict[str, Any] = {"track_sha256": "1" * 64}
        if field == "measured_sha256":
            sha = _upload(client, "skidpad.csv", (TRACKS / "skidpad.csv").read_bytes())
            params = {"track_sha256": sha.json()["sha256"], "measured_sha256": "2" * 64}
        response = client.post(
            "/api/jobs", json={"setup_id": setup_id, "kind": "lap", "params": params}
        )
        assert response.status_code == 422, response.text
        detail = response.json()["detail"][0]
        assert detail["loc"] == ["body", "params", field]
        assert "POST /api/tracks" in detail["msg"]


def test_a_stored_track_read_with_the_jobs_options_is_checked(client: httpx.Client) -> None:
    sha = _upload(client, "skidpad.csv", (TRACKS / "skidpad.csv").read_bytes()).json()["sha256"]
    response = client.post(
        "/api/jobs",
        json={
            "setup_id": _setup_id(client, "RWD GT car"),
            "kind": "lap",
            "params": {"track_sha256": sha, "mesh_m": 0.01},
        },
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "params", "mesh_m"]


def test_lap_over_rest_equals_the_command_line(client: httpx.Client, tmp_path: Path) -> None:
    track = TRACKS / "skidpad.csv"
    sha = _upload(client, track.name, track.read_bytes()).json()["sha256"]
    measured = _upload(client, MEASURED.name, MEASURED.read_bytes()).json()["sha256"]
    out = tmp_path / "cli.json"
    subprocess.run(
        [
            str(CORNERLAB),
            "lap",
            str(EXAMPLES / "rwd-gt-car.json"),
            "--track",
            str(track),
            "--measured",
            str(MEASURED),
            "--speed-count",
            str(SMALL_LAP["speed_count"]),
            "--ax-levels",
            str(SMALL_LAP["ax_levels"]),
            "--out",
            str(out),
        ],
        check=True,
        timeout=600,
        capture_output=True,
    )
    cli = json.loads(out.read_text())
    params = {
        "track_sha256": sha,
        "track_name": track.name,
        "measured_sha256": measured,
        "measured_name": MEASURED.name,
        **SMALL_LAP,
    }
    job = _lap(client, _setup_id(client, "RWD GT car"), params)
    assert job["result"]["track_sha256"] == sha
    rest = client.get(f"/api/jobs/{job['id']}/result").json()
    # The stored setup names its tyre by hash instead of by path, so only the setup's own hash
    # differs; every computed number is identical (same code, same input, no tolerance).
    assert rest["setup"].pop("sha256") == job["result"]["setup_sha256"]
    cli["setup"].pop("sha256")
    assert rest == cli
    assert rest["track"]["sha256"] == sha and rest["lap_time_s"] > 0
    csv = client.get(f"/api/jobs/{job['id']}/result", params={"format": "csv"})
    assert csv.status_code == 200 and "distance_m" in csv.text


def test_compare_warns_on_a_different_track_only(client: httpx.Client) -> None:
    setup_id = _setup_id(client, "RWD GT car")
    skidpad = (TRACKS / "skidpad.csv").read_text(encoding="utf-8")
    sha = _upload(client, "skidpad.csv", skidpad.encode()).json()["sha256"]
    # A larger circle: the same file form, another track.
    bigger = skidpad.replace("0.025000000", "0.020000000")
    stored = _lap(client, setup_id, {"track_sha256": sha, **SMALL_LAP})
    inline = _lap(client, setup_id, {"track_csv": skidpad, "track_name": "pad.csv", **SMALL_LAP})
    other = _lap(client, setup_id, {"track_csv": bigger, **SMALL_LAP})
    assert inline["result"]["track_sha256"] == sha
    same = client.get("/api/compare", params={"jobs": f"{stored['id']},{inline['id']}"}).json()
    assert same["warnings"] == [] and same["comparable"] is True
    differ = client.get("/api/compare", params={"jobs": f"{stored['id']},{other['id']}"}).json()
    assert [w["condition"] for w in differ["warnings"]] == ["track"]
    assert differ["warnings"][0]["values"][0]["track_sha256"] == sha
