"""Bad study and optimisation input is refused before any sample runs, naming the field."""

from __future__ import annotations

from typing import Any

import pytest

from cornerlab.compute import ParamError
from cornerlab.optimise import optimise_result
from cornerlab.study import study_result
from tests.study.conftest import FRONT_ARB, GT, gt, ymd_analysis

BALANCE = "aero.balance_front"


def _study(parameters: list[dict[str, Any]], **kw: Any) -> dict[str, Any]:
    spec = {
        "parameters": parameters,
        "design": "grid",
        "analysis": ymd_analysis(),
        "outputs": ["max_trim_ay_mps2"],
        **kw,
    }
    return study_result(gt(), spec, base_dir=GT.parent, progress=_no_sample)


def _no_sample(fraction: float) -> None:
    raise AssertionError("a sample ran although the input is bad")


def _refused(call: Any, field: str, *words: str) -> None:
    with pytest.raises(ParamError) as caught:
        call()
    assert caught.value.field == field, str(caught.value)
    for word in words:
        assert word in str(caught.value)


@pytest.mark.parametrize(
    ("parameter", "field", "words"),
    [
        (
            {"path": BALANCE, "min": 0.4, "max": 1.2, "count": 3},
            "parameters[0].max",
            ["(1.2) makes the setup invalid", f"{BALANCE} must be"],
        ),
        (
            {"path": FRONT_ARB, "min": -100.0, "max": 500.0, "count": 3},
            "parameters[0].min",
            ["(-100) makes the setup invalid", f"{FRONT_ARB} must be >= 0 (got -100)"],
        ),
        (
            {"path": FRONT_ARB, "values": [500.0, -1.0]},
            "parameters[0].values[1]",
            ["(-1) makes the setup invalid"],
        ),
        (
            {"path": "aero.balance", "min": 0.4, "max": 0.5, "count": 2},
            "parameters[0].path",
            ["'aero.balance' is not a field", "balance_front"],
        ),
        (
            {"path": "tyres.front", "min": 0.4, "max": 0.5, "count": 2},
            "parameters[0].path",
            ["is not a number"],
        ),
        ({"path": "aero..x", "min": 0.4, "max": 0.5, "count": 2}, "parameters[0].path", ["dotted"]),
        (
            {"path": "params.speed_kph", "min": 100.0, "max": 900.0, "count": 2},
            "parameters[0].max",
            ["(900) is refused by the analysis", "speed_kph must be within [1, 500]"],
        ),
        (
            {"path": "params.wheel_count", "min": 1.0, "max": 2.0, "count": 2},
            "parameters[0].path",
            ["'params.wheel_count' is not a parameter of the ymd kind", "speed_kph"],
        ),
        ({"path": BALANCE, "min": 0.5, "max": 0.4, "count": 2}, "parameters[0]", ["min must be <"]),
        ({"path": BALANCE, "min": 0.4, "count": 2}, "parameters[0]", ["needs min and max"]),
        (
            {"path": BALANCE, "min": 0.4, "max": 0.5, "values": [0.4]},
            "parameters[0]",
            ["either values or min/max"],
        ),
        ({"path": BALANCE, "values": [0.4, 0.4]}, "parameters[0]", ["distinct"]),
        (
            {"path": BALANCE, "min": 0.4, "max": 0.5},
            "parameters[0].count",
            ["is required for a grid"],
        ),
        ({"path": BALANCE, "min": 0.4, "max": 0.5, "cnt": 2}, "parameters[0].cnt", ["not a known"]),
    ],
)
def test_bad_parameter_names_the_field_and_the_bound(
    parameter: dict[str, Any], field: str, words: list[str]
) -> None:
    _refused(lambda: _study([parameter]), field, *words)


def test_parameters_valid_alone_but_not_together_name_the_sample() -> None:
    # Each is fine alone (the other at its base), but a 2.0 m CG position in a 1.9 m wheelbase
    # is behind the rear axle.
    parameters = [
        {"path": "mass.cg_to_front_axle_m", "min": 1.2, "max": 2.0, "count": 2},
        {"path": "geometry.wheelbase_m", "min": 1.9, "max": 2.6, "count": 2},
    ]
    _refused(
        lambda: _study(parameters),
        "samples[2]",
        "mass.cg_to_front_axle_m=2, geometry.wheelbase_m=1.9",
        "makes the setup invalid",
    )


@pytest.mark.parametrize(
    ("changes", "field", "words"),
    [
        (
            {"outputs": ["max_grip"]},
            "outputs[0]",
            ["'max_grip' is not an output of ymd", "max_trim_ay_mps2"],
        ),
        (
            {"analysis": {"kind": "lap_time"}},
            "analysis.kind",
            ["must be one of gg, lap, solve, ymd"],
        ),
        ({"analysis": ymd_analysis(speed_kph=900.0)}, "analysis.params.speed_kph", ["[1, 500]"]),
        ({"design": "lhs"}, "samples", ["required for design lhs"]),
        ({"samples": 8}, "samples", ["is for the lhs and sobol designs"]),
        ({"design": "sobol", "samples": 100}, "samples", ["power of 2"]),
        ({"design": "taguchi"}, "design", ["'grid', 'lhs' or 'sobol'"]),
        ({"outputs": []}, "outputs", []),
        ({"colour": "red"}, "colour", ["not a known field"]),
    ],
)
def test_bad_spec_names_the_field(changes: dict[str, Any], field: str, words: list[str]) -> None:
    parameter = {"path": BALANCE, "min": 0.4, "max": 0.45, "count": 2}
    _refused(lambda: _study([parameter], **changes), field, *words)


def test_an_analysis_parameter_that_renames_the_outputs_is_refused() -> None:
    # A g-g's metrics carry its speed in their names (lateral_limit_100kph_mps2).
    spec = {
        "parameters": [{"path": "params.speed_kph", "values": [100.0, 160.0]}],
        "analysis": {"kind": "gg", "params": {"ax_levels": 1}},
        "outputs": ["lateral_limit_100kph_mps2"],
    }
    _refused(
        lambda: study_result(gt(), spec, base_dir=GT.parent, progress=_no_sample),
        "parameters[0].path",
        "changes the names of the outputs of gg",
    )


def test_lhs_refuses_a_grid_count() -> None:
    parameter = {"path": BALANCE, "min": 0.4, "max": 0.45, "count": 2}
    _refused(
        lambda: _study([parameter], design="lhs", samples=8), "parameters[0].count", "grid design"
    )


def _optimise(**changes: Any) -> dict[str, Any]:
    spec = {
        "parameters": [{"path": BALANCE, "min": 0.38, "max": 0.46}],
        "analysis": ymd_analysis(),
        "objective": {"output": "max_trim_ay_mps2", "sense": "max"},
        "constraints": [{"output": "understeer_gradient_deg_per_g", "min": 0.3, "max": 1.5}],
        "budget": 10,
        **changes,
    }
    return optimise_result(gt(), spec, base_dir=GT.parent, progress=_no_sample)


@pytest.mark.parametrize(
    ("changes", "field", "words"),
    [
        ({"objective": {"output": "grip"}}, "objective.output", ["'grip' is not an output of ymd"]),
        (
            {"objective": {"output": "max_ay_mps2", "sense": "up"}},
            "objective.sense",
            ["'min' or 'max'"],
        ),
        (
            {
                "constraints": [
                    {"output": "max_ay_mps2", "min": 1.0},
                    {"output": "balance", "max": 1},
                ]
            },
            "constraints[1].output",
            ["'balance' is not an output"],
        ),
        (
            {"constraints": [{"output": "max_ay_mps2"}]},
            "constraints[0]",
            ["needs min, max or both"],
        ),
        (
            {"constraints": [{"output": "max_ay_mps2", "min": 2, "max": 1}]},
            "constraints[0]",
            ["<="],
        ),
        ({"budget": 1}, "budget", [">= 2"]),
        ({"method": "simplex"}, "method", ["'differential_evolution' or 'cobyqa'"]),
        (
            {"method": "cobyqa", "parameters": [{"path": FRONT_ARB, "values": [500.0, 900.0]}]},
            "parameters[0].values",
            ["cannot be used with method cobyqa", "continuous parameters only"],
        ),
        (
            {"parameters": [{"path": BALANCE, "min": 0.38, "max": 0.46, "count": 3}]},
            "parameters[0].count",
            ["not here"],
        ),
        (
            {"method": "differential_evolution", "budget": 10},
            "budget",
            ["too small for differential_evolution"],
        ),
        (
            {
                "parameters": [
                    {"path": "mass.cg_to_front_axle_m", "min": 1.2, "max": 2.0},
                    {"path": "geometry.wheelbase_m", "min": 1.9, "max": 2.6},
                ]
            },
            "parameters",
            [
                "a corner of their box (mass.cg_to_front_axle_m=2, geometry.wheelbase_m=1.9) "
                "makes the setup invalid"
            ],
        ),
    ],
)
def test_bad_optimisation_names_the_field(
    changes: dict[str, Any], field: str, words: list[str]
) -> None:
    if changes.get("method") == "differential_evolution":
        # The budget is checked when the method starts: after the base, before any batch.
        with pytest.raises(ParamError) as caught:
            spec = {
                "parameters": [{"path": BALANCE, "min": 0.38, "max": 0.46}],
                "analysis": ymd_analysis(),
                "objective": {"output": "max_trim_ay_mps2"},
                **changes,
            }
            optimise_result(gt(), spec, base_dir=GT.parent)
        assert caught.value.field == field
        return
    _refused(lambda: _optimise(**changes), field, *words)
