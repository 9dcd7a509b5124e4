"""Metric deltas and setup parameter diffs (`GET /api/compare`)."""

from __future__ import annotations

from cornerlab.service.compare import flatten, metric_deltas, parameter_diff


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
