"""The job limits (docs/service.md, "Job limits"): the default lap, an eight-speed g-g-V and
the worked examples of issue 14 are admitted; a grid too large for one analysis, a batch job
too large in all, and a sweep over the old limit are refused, naming the bound."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from cornerlab.gg import points_per_level
from cornerlab.kinds.lap import STATE_POINTS_PER_NODE
from cornerlab.service.limits import Work, job_work, refusal
from cornerlab.service.settings import Settings
from tests.service.conftest import REPO, ServiceProcess

STUDIES = REPO / "examples" / "studies"
DEFAULTS = Settings()
GRID_17 = {
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 17},
}
TRACK = "distance_m,curvature_1pm\n0,0.025\n251.327,0.025\n"


def _refusal(kind: str, params: dict[str, Any], **options: Any) -> str | None:
    return refusal(
        kind,
        job_work(kind, params, **options),
        max_grid_points=DEFAULTS.max_grid_points,
        max_job_points=DEFAULTS.max_job_points,
    )


def test_the_default_lap_and_an_eight_speed_gg_are_admitted() -> None:
    envelope = 9 * points_per_level() + 100  # nine tangential levels at one speed
    lap = job_work("lap", {"track_csv": TRACK})
    assert lap == Work(total=31_928, largest=envelope)
    assert _refusal("lap", {"track_csv": TRACK}) is None
    speeds = [60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0]
    assert job_work("gg", {"speed_kph": speeds}) == Work(8 * envelope, envelope)
    assert _refusal("gg", {"speed_kph": speeds}) is None
    # The g-g kind's own bounds (12 speeds, 41 levels) stay within both limits.
    assert (
        _refusal("gg", {"speed_kph": [*speeds, 220.0, 240.0, 260.0, 280.0], "ax_levels": 41})
        is None
    )


def test_a_lap_with_states_counts_the_tracks_own_nodes() -> None:
    # A 5 km track at 2 m: 2501 nodes, each trimmed (STATE_POINTS_PER_NODE points).
    nominal = job_work("lap", {"track_csv": TRACK, "states": True})
    known = job_work("lap", {"track_csv": TRACK, "states": True}, track_length_m=5000.0)
    assert nominal.total - known.total == (3000 - 2501) * STATE_POINTS_PER_NODE
    assert _refusal("lap", {"track_csv": TRACK, "states": True}) is None


@pytest.mark.parametrize(
    "name",
    [
        "aero-balance-cg-grid",
        "aero-balance-cg-optimise",
        "anti-roll-bar-grid",
        "driver-input-optimise",
    ],
)
def test_the_worked_examples_are_admitted(name: str) -> None:
    spec = json.loads((STUDIES / f"{name}.json").read_text())
    kind = "optimise" if "optimise" in name else "study"
    assert _refusal(kind, spec) is None


def test_abusive_jobs_are_refused_naming_the_bound() -> None:
    big = {"start": -8.0, "stop": 8.0, "count": 201}
    ymd = {"speed_kph": 100.0, "beta_deg": big, "steer_deg": big}
    assert "40401 grid points; at most 20000" in str(_refusal("ymd", ymd))
    study = {
        "parameters": [{"path": "aero.balance_front", "min": 0.35, "max": 0.55}],
        "design": "lhs",
        "samples": 20_000,
        "analysis": {"kind": "ymd", "params": {"speed_kph": 100.0, **GRID_17}},
        "outputs": ["max_trim_ay_mps2"],
    }
    # 20,003 diagrams of 17 x 17 (the samples, the base and the two one-at-a-time runs).
    message = str(_refusal("study", study))
    assert "5780867 points in all; at most 2000000" in message
    per_sample = {**study, "samples": 10, "analysis": {"kind": "ymd", "params": ymd}}
    assert "one analysis of the job asks for 40401 grid points" in str(
        _refusal("study", per_sample)
    )


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=60) as http:
        yield http


def test_the_service_refuses_a_too_large_study_before_storing_it(client: httpx.Client) -> None:
    setup_id = client.get("/api/setups").json()["data"][0]["id"]
    before = client.get("/api/jobs").json()["total"]
    study = {
        "parameters": [{"path": "aero.balance_front", "min": 0.35, "max": 0.55}],
        "design": "lhs",
        "samples": 20_000,
        "analysis": {"kind": "ymd", "params": {"speed_kph": 100.0, **GRID_17}},
        "outputs": ["max_trim_ay_mps2"],
    }
    response = client.post(
        "/api/jobs", json={"setup_id": setup_id, "kind": "study", "params": study}
    )
    assert response.status_code == 422
    detail = response.json()["detail"][0]
    assert detail["loc"] == ["body", "params"] and detail["type"] == "too_many_points"
    assert "CORNERLAB_MAX_JOB_POINTS" in detail["msg"]
    lap = client.post(
        "/api/jobs", json={"setup_id": setup_id, "kind": "lap", "params": {"track_csv": TRACK}}
    )
    assert lap.status_code == 202, lap.text
    client.post(f"/api/jobs/{lap.json()['id']}/cancel")
    assert client.get("/api/jobs").json()["total"] == before + 1
