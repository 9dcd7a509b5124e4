"""Optimisation: the paper's two inverse problems (small versions of the worked examples),
discrete adjusters, constraints that cannot hold, reproducibility, cancel, the best setup."""

from __future__ import annotations

from typing import Any

import pytest

from cornerlab import compute
from cornerlab.optimise import optimise_result
from cornerlab.parallel import ProcessExecutor
from cornerlab.results import to_jsonable
from cornerlab.setup import parse_setup, vehicle_from_file
from cornerlab.study import study_result
from tests.study.conftest import FRONT_ARB, GT, REAR_ARB, gt, ymd_analysis

BALANCE = "aero.balance_front"
CG = "mass.cg_to_front_axle_m"
US = "understeer_gradient_deg_per_g"
BALANCE_CG = [
    {"path": BALANCE, "min": 0.35, "max": 0.55},
    {"path": CG, "min": 1.2, "max": 1.6},
]
AT_160 = ymd_analysis(speed_kph=160.0)
DRIVER_INPUT = {
    "parameters": [
        {"path": "params.beta_deg", "min": -10.0, "max": 0.0},
        {"path": "params.steer_deg", "min": 0.0, "max": 4.0},
    ],
    "analysis": {"kind": "solve", "params": {"speed_kph": 100.0, "tangential_accel_mps2": 0.0}},
    "objective": {"output": "ay_mps2", "sense": "max"},
    "constraints": [{"output": "yaw_moment_Nm", "min": -5.0, "max": 5.0}],
}


def _optimise(spec: dict[str, Any], **kw: Any) -> dict[str, Any]:
    result: dict[str, Any] = to_jsonable(optimise_result(gt(), spec, base_dir=GT.parent, **kw))
    return result


def _balance_cg(**changes: Any) -> dict[str, Any]:
    return {
        "parameters": BALANCE_CG,
        "analysis": AT_160,
        "objective": {"output": "max_trim_ay_mps2", "sense": "max"},
        "constraints": [{"output": US, "min": 0.5, "max": 1.5}],
        **changes,
    }


def test_aero_balance_and_cg_beat_a_brute_force_grid_in_fewer_evaluations() -> None:
    """Worked example 1 (9 x 9 diagrams, a 7 x 7 grid): the optimiser's best is within 0.5 % of
    the grid's best feasible point, and it needed fewer evaluations than the grid."""
    grid_spec = {
        "parameters": [dict(p, count=7) for p in BALANCE_CG],
        "design": "grid",
        "analysis": AT_160,
        "outputs": ["max_trim_ay_mps2", US],
        "tornado": False,
    }
    grid = to_jsonable(study_result(gt(), grid_spec, base_dir=GT.parent))
    feasible = [
        s for s in grid["samples"] if s["status"] == "done" and 0.5 <= s["outputs"][US] <= 1.5
    ]
    target = max(s["outputs"]["max_trim_ay_mps2"] for s in feasible)
    result = _optimise(_balance_cg(budget=32, seed=2, method="tpe"))
    best = result["best"]
    assert best["feasible"] and all(c["satisfied"] for c in best["constraints"])
    assert 0.5 <= best["outputs"][US] <= 1.5
    assert best["outputs"]["max_trim_ay_mps2"] >= 0.995 * target
    assert len(result["evaluations"]) <= 32 < len(grid["samples"])
    # The best setup is the base with the two values written in: a valid setup to store.
    setup = parse_setup(best["setup"], base_dir=GT.parent)
    assert setup.aero.balance_front == best["values"][BALANCE]
    assert setup.mass.cg_to_front_axle_m == best["values"][CG]
    assert setup.suspension.front.arb_roll_stiffness_Nm_per_deg == 900.0
    assert "tpe, seed 2" in best["note"] and "all constraints hold" in best["note"]
    assert f"{BALANCE} 0.42 -> " in best["note"]


def test_driver_input_gives_the_ymd_maximum_trimmed_lateral_acceleration() -> None:
    """Worked example 2: steer and body slip of the highest steady ay (|N| <= 5 N m) equal the
    YMD's maximum trimmed ay within the YMD's refinement tolerance."""
    vehicle = vehicle_from_file(GT)
    ymd = {}
    for count in (17, 49):
        params = {
            "speed_kph": 100.0,
            "beta_deg": {"start": -8.0, "stop": 8.0, "count": count},
            "steer_deg": {"start": -8.0, "stop": 8.0, "count": count},
            "tangential_accel_mps2": 0.0,
        }
        ymd[count] = compute.run("ymd", vehicle, params)["metrics"]["max_trim_ay_mps2"]
    # The tolerance: how far the YMD's own value moves when its grid is refined threefold
    # (one zoom step of the YMD's refinement), 0.014 m/s^2 here.
    tolerance = abs(ymd[17] - ymd[49])
    assert 0.0 < tolerance < 0.05
    result = _optimise(DRIVER_INPUT | {"budget": 200, "seed": 2, "method": "tpe"})
    best = result["best"]
    assert best["feasible"] and abs(best["outputs"]["yaw_moment_Nm"]) <= 5.0
    assert abs(best["outputs"]["ay_mps2"] - ymd[49]) <= tolerance
    # A driver input is not a setup change: nothing to store as a revision.
    assert best["setup"] is None
    assert set(best["values"]) == {"params.beta_deg", "params.steer_deg"}


def test_discrete_bars_evaluate_the_whole_space_and_match_the_grid_study() -> None:
    parameters = [
        {"path": FRONT_ARB, "values": [500.0, 900.0, 1300.0]},
        {"path": REAR_ARB, "values": [300.0, 900.0]},
    ]
    objective = {"output": "limit_yaw_moment_Nm", "sense": "max"}
    grid = to_jsonable(
        study_result(
            gt(),
            {
                "parameters": parameters,
                "analysis": ymd_analysis(),
                "outputs": ["limit_yaw_moment_Nm"],
                "tornado": False,
            },
            base_dir=GT.parent,
        )
    )
    best_grid = max(grid["samples"], key=lambda s: s["outputs"]["limit_yaw_moment_Nm"])
    for method in ("tpe", "differential_evolution"):
        result = _optimise(
            {
                "parameters": parameters,
                "analysis": ymd_analysis(),
                "objective": objective,
                "budget": 40,
                "method": method,
                "batch": 4,
            }
        )
        # Six combinations: all evaluated, so the best is the optimum (converged).
        assert result["stop_reason"] == "space_evaluated" and result["converged"], method
        assert len(result["evaluations"]) == 6
        assert result["best"]["values"] == best_grid["values"]
        assert result["best"]["outputs"] == best_grid["outputs"]  # the same solver: exact


def test_constraints_that_cannot_hold_are_reported() -> None:
    spec = _balance_cg(
        analysis=ymd_analysis(),
        budget=6,
        batch=3,
        method="tpe",
        constraints=[{"output": US, "min": 10.0}],
    )
    result = _optimise(spec)
    best = result["best"]
    assert not best["feasible"] and best["violation"] > 0.0
    assert best["constraints"][0]["satisfied"] is False
    assert "constraints NOT satisfied" in best["note"]
    assert result["summary"]["feasible"] == 0 and not result["converged"]
    assert result["stop_reason"] == "budget" and len(result["evaluations"]) == 6


def test_seeded_runs_repeat_on_any_executor() -> None:
    spec = DRIVER_INPUT | {"budget": 24, "seed": 5, "batch": 8, "method": "tpe"}
    first = _optimise(spec)
    again = _optimise(spec)
    with ProcessExecutor(2) as pool:
        parallel = _optimise(spec, executor=pool)
    assert first["evaluations"] == again["evaluations"] == parallel["evaluations"]
    assert parallel["runner"] == "local"
    other = _optimise(spec | {"seed": 6})
    assert other["evaluations"] != first["evaluations"]


@pytest.mark.parametrize("method", ["tpe", "differential_evolution", "cobyqa"])
def test_cancel_keeps_the_evaluations_that_finished(method: str) -> None:
    seen: list[float] = []
    result = _optimise(
        DRIVER_INPUT | {"budget": 64, "method": method},
        progress=seen.append,
        cancelled=lambda: len(seen) >= 10,
    )
    assert result["stop_reason"] == "cancelled" and not result["converged"]
    assert 10 <= len(result["evaluations"]) < 64
    assert [e["index"] for e in result["evaluations"]] == list(range(len(result["evaluations"])))
    assert result["best"] is not None


def test_the_base_is_the_first_evaluation_when_inside_the_box() -> None:
    result = _optimise(_balance_cg(analysis=ymd_analysis(), budget=4, batch=3))
    first = result["evaluations"][0]
    assert first["values"] == {BALANCE: 0.42, CG: 1.378} == result["base"]["values"]
    assert first["outputs"] == result["base"]["outputs"] and result["base"]["in_box"]
    outside = _optimise(
        _balance_cg(
            analysis=ymd_analysis(),
            budget=4,
            batch=3,
            parameters=[{"path": BALANCE, "min": 0.45, "max": 0.55}],
        )
    )
    assert not outside["base"]["in_box"]
    assert outside["evaluations"][0]["values"] != {BALANCE: 0.42}
