"""Conditions, warnings, metric deltas and setup parameter diffs (`GET /api/compare`)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from cornerlab.service.compare import (
    JobConditions,
    condition_warnings,
    flatten,
    metric_deltas,
    metric_table,
    parameter_diff,
)
from tests.service.conftest import ServiceProcess, wait_for


def test_flatten_uses_dotted_paths() -> None:
    body = {"a": {"b": 1, "c": [1, 2]}, "t": [{"x": 1}, {"x": 2}], "n": None}
    assert flatten(body) == {"a.b": 1, "a.c": [1, 2], "t.0.x": 1, "t.1.x": 2, "n": None}


def test_parameter_diff_lists_only_paths_that_differ() -> None:
    first = {"mass": {"total_kg": 1300.0, "cg_height_m": 0.42}, "name": "A"}
    second = {"mass": {"total_kg": 1300.0, "cg_height_m": 0.40}, "name": "B"}
    third = {"mass": {"total_kg": 1300.0, "cg_height_m": 0.42}, "name": "A", "extra": 1}
    assert parameter_diff([first, second, third]) == {
        "extra": [None, None, 1],
        "mass.cg_height_m": [0.42, 0.40, 0.42],
        "name": ["A", "B", "A"],
    }
    assert parameter_diff([first, first]) == {}


def test_metric_deltas_are_relative_to_the_first() -> None:
    table = metric_deltas(
        [
            {"max_ay_mps2": 10.0, "limit_yaw_moment_Nm": -300.0, "note": "x"},
            {"max_ay_mps2": 10.5, "limit_yaw_moment_Nm": None, "note": "y"},
            {"max_ay_mps2": 9.0, "limit_yaw_moment_Nm": -100.0},
        ]
    )
    assert table["max_ay_mps2"] == {"values": [10.0, 10.5, 9.0], "deltas": [0.0, 0.5, -1.0]}
    assert table["limit_yaw_moment_Nm"]["deltas"] == [0.0, None, 200.0]
    assert table["note"] == {"values": ["x", "y", None], "deltas": [None, None, None]}


def test_metric_table_rounds_noise_and_judges_grip_by_magnitude() -> None:
    table = metric_table(
        [
            {
                "max_trim_ay_mps2": 12.0,
                "max_trim_ay_right_mps2": -12.0,
                "limit_yaw_moment_Nm": -300,
            },
            {
                "max_trim_ay_mps2": 12.0 + 9e-17,
                "max_trim_ay_right_mps2": -12.5,
                "limit_yaw_moment_Nm": -350,
            },
            {
                "max_trim_ay_mps2": 12.0 - 1.64e-5,
                "max_trim_ay_right_mps2": -11.0,
                "limit_yaw_moment_Nm": 0,
            },
        ]
    )
    grip = table["max_trim_ay_mps2"]
    # Float noise (9e-17) and refinement scatter (1.6e-5 m/s^2, issue 15's -1.671e-6 g) are 0.
    assert grip["deltas"] == [0.0, 0.0, 0.0]
    assert grip["better"] == ["same", "same", "same"]
    # The right-turn twin is negative: more negative is more grip, so better, as on the left.
    right = table["max_trim_ay_right_mps2"]
    assert right["deltas"] == [0.0, -0.5, 1.0]
    assert right["better"] == ["same", "better", "worse"]
    assert right["percent"] == pytest.approx([0.0, -100 * 0.5 / 12, 100 / 12], rel=1e-12)
    # Balance has no better direction.
    assert table["limit_yaw_moment_Nm"]["better"] == [None, None, None]
    assert table["limit_yaw_moment_Nm"]["deltas"] == [0.0, -50.0, 300.0]


def test_metric_table_against_another_reference() -> None:
    table = metric_table([{"max_ay_mps2": 10.0}, {"max_ay_mps2": 11.0}], reference=1)
    assert table["max_ay_mps2"]["deltas"] == [-1.0, 0.0]
    assert table["max_ay_mps2"]["better"] == ["worse", "same"]


def _conditions(job_id: int, **params: Any) -> JobConditions:
    return JobConditions(job_id=job_id, kind="ymd", params=params, solver_version="1")


def test_condition_warnings_name_every_condition_that_differs() -> None:
    grid = {"start": -8.0, "stop": 8.0, "count": 17}
    base = {"speed_kph": 100.0, "beta_deg": grid, "steer_deg": grid, "method": "fast"}
    same = [
        _conditions(1, **base, throttle=None, tangential_accel_mps2=0.0),
        _conditions(2, **base, throttle=None, tangential_accel_mps2=0.0),
    ]
    assert condition_warnings(same) == []
    other = {
        "speed_kph": 200.0,
        "beta_deg": {**grid, "count": 9},
        "steer_deg": grid,
        "method": "reference",
    }
    differ = [
        _conditions(1, **base, throttle=None, tangential_accel_mps2=0.0),
        _conditions(2, **other, throttle=0.2, tangential_accel_mps2=None),
    ]
    warnings = {w["condition"]: w for w in condition_warnings(differ)}
    assert set(warnings) == {"speed", "grid", "throttle mode", "method"}
    assert warnings["speed"]["values"] == [100.0, 200.0]
    assert warnings["speed"]["msg"] == "speed differs: 100 km/h (job 1), 200 km/h (job 2)"
    assert "beta_deg -8..8 (9)" in warnings["grid"]["msg"]
    assert warnings["throttle mode"]["values"] == [
        "tangential acceleration 0 m/s²",
        "fixed throttle 0.2",
    ]
    lap = [
        JobConditions(3, "lap", {"track_sha256": "a" * 64, "mesh_m": 2.0}, "1"),
        JobConditions(4, "lap", {"track_sha256": "b" * 64, "mesh_m": 2.0}, "2"),
    ]
    assert {w["condition"] for w in condition_warnings(lap)} == {"track", "solver version"}


# --- over REST ---------------------------------------------------------------------------------

SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -6.0, "stop": 6.0, "count": 5},
    "steer_deg": {"start": -6.0, "stop": 6.0, "count": 5},
}


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


def _setup_id(client: httpx.Client, name: str) -> int:
    return next(int(s["id"]) for s in client.get("/api/setups").json()["data"] if s["name"] == name)


def _done(client: httpx.Client, setup_id: int, params: dict[str, Any]) -> int:
    response = client.post(
        "/api/jobs", json={"setup_id": setup_id, "kind": "ymd", "params": params}
    )
    assert response.status_code == 202, response.text
    job = wait_for(client, response.json()["id"])
    assert job["status"] == "done", job
    return int(job["id"])


def test_compare_reports_conditions_and_warns_about_each_difference(client: httpx.Client) -> None:
    gt = _setup_id(client, "RWD GT car")
    base = _done(client, gt, SMALL_YMD)
    twin = _done(client, gt, SMALL_YMD)
    faster = _done(client, gt, {**SMALL_YMD, "speed_kph": 200.0, "throttle": 0.1})

    same = client.get("/api/compare", params={"jobs": f"{base},{twin}"}).json()
    assert same["warnings"] == [] and same["comparable"] is True
    assert same["reference"] == base
    conditions = same["jobs"][0]["conditions"]
    assert conditions["kind"] == "ymd" and conditions["speed_kph"] == 100.0
    assert conditions["beta_deg"] == SMALL_YMD["beta_deg"] and conditions["method"] == "fast"
    assert conditions["solver_version"] == same["jobs"][0]["solver_version"]
    # The same setup under the same conditions: every delta is exactly 0, no float noise.
    for name, metric in same["metrics"].items():
        numbers = [d for d in metric["deltas"] if d is not None]
        assert numbers == [0.0] * len(numbers), name
        assert metric["comparable"] is True

    differ = client.get("/api/compare", params={"jobs": f"{base},{faster}"}).json()
    warnings = {w["condition"]: w for w in differ["warnings"]}
    assert set(warnings) == {"speed", "throttle mode"}
    assert warnings["speed"]["values"] == [100.0, 200.0]
    assert warnings["speed"]["parameters"] == ["speed_kph"]
    assert f"100 km/h (job {base})" in warnings["speed"]["msg"]
    assert f"200 km/h (job {faster})" in warnings["speed"]["msg"]
    assert differ["comparable"] is False
    assert all(m["comparable"] is False for m in differ["metrics"].values())


def test_compare_reference_is_chosen_by_the_client(client: httpx.Client) -> None:
    fwd = _done(client, _setup_id(client, "FWD touring car"), SMALL_YMD)
    gt = _done(client, _setup_id(client, "RWD GT car"), SMALL_YMD)
    answer = client.get("/api/compare", params={"jobs": f"{fwd},{gt}", "reference": gt}).json()
    assert answer["reference"] == gt
    metric = answer["metrics"]["max_trim_ay_mps2"]
    assert metric["deltas"][1] == 0.0
    assert metric["deltas"][0] == pytest.approx(metric["values"][0] - metric["values"][1])
    expected = "better" if abs(metric["values"][0]) > abs(metric["values"][1]) else "worse"
    assert metric["better"] == [expected, "same"]
    refused = client.get("/api/compare", params={"jobs": f"{fwd},{gt}", "reference": 999})
    assert refused.status_code == 422
    assert refused.json()["detail"][0]["loc"] == ["query", "reference"]
