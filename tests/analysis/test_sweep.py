"""Parameter sweep: the YMD metrics against one setup parameter, its checks and its command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from cornerlab import compute, kinds
from cornerlab.cli.setup_io import load_vehicle
from cornerlab.kinds.sweep import MAX_SWEEP_VALUES, SweepParams
from cornerlab.progress import JobCancelled
from cornerlab.setup.schema import Setup
from cornerlab.sweep import sweep_setups
from tests.analysis.conftest import EXAMPLES

GT = EXAMPLES / "rwd-gt-car.json"
FRONT_ARB = "suspension.front.arb_roll_stiffness_Nm_per_deg"
YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "throttle": 0.0,
}
CORNERLAB = Path(sys.executable).with_name("cornerlab")


def _gt() -> dict[str, Any]:
    body: dict[str, Any] = json.loads(GT.read_text())
    return body


def _setups(params: dict[str, Any]) -> tuple[Setup, list[Setup]]:
    """The parameters checked as a job's, then against the setup (ParamError either way)."""
    p = kinds.parse("sweep", params)
    assert isinstance(p, SweepParams)
    return sweep_setups(_gt(), p.parameter, p.value_list(), base_dir=GT.parent)


def _sweep(values: Any, parameter: str = FRONT_ARB, **kwargs: Any) -> dict[str, Any]:
    params = {**YMD, "parameter": parameter, "values": values}
    return compute.run_sweep(_gt(), params, base_dir=GT.parent, **kwargs)


def test_stiffer_front_bar_makes_the_limit_yaw_moment_more_negative() -> None:
    result = _sweep([500.0, 900.0, 1300.0])
    assert result["kind"] == "sweep" and result["parameter"] == FRONT_ARB
    assert result["values"] == [500.0, 900.0, 1300.0]
    assert result["summary"]["converged_share"] == [1.0, 1.0, 1.0]
    limit = result["metrics"]["limit_yaw_moment_Nm"]
    # More front roll stiffness moves lateral load transfer to the front axle, whose tyres then
    # saturate first: the limit of the diagram turns further towards understeer (N < 0). The
    # metric is N at the grid point of largest ay, which on this 9 x 9 grid is the same
    # (beta -6 deg, steer 2 deg) for all three bars, so this compares N at one operating point.
    # Each 400 N m/deg step moves it by -10 to -12 N m; the -5 N m bound is half of that and far
    # above the solver's residual.
    assert all(n < 0 for n in limit)
    assert limit[1] - limit[0] < -5.0 and limit[2] - limit[1] < -5.0
    # The grip limit itself hardly moves (the bar redistributes load, it adds none): 1 %.
    trim = result["metrics"]["max_trim_ay_mps2"]
    assert max(trim) - min(trim) < 0.01 * max(trim)


def test_each_value_is_the_plain_ymd_of_the_changed_setup() -> None:
    result = _sweep([900.0, 1300.0])
    vehicle, _, _ = load_vehicle(GT)  # the file's own value: 900 N m/deg
    plain = compute.run("ymd", vehicle, YMD)["metrics"]
    # Same solver on the same vehicle: identical numbers, no tolerance.
    for name, series in result["metrics"].items():
        assert series[0] == plain[name], name
    assert "trim_line" not in result["metrics"]  # a curve, not one number per value
    assert result["metrics"]["limit_yaw_moment_Nm"][1] != plain["limit_yaw_moment_Nm"]


def test_range_form_progress_and_grid_points() -> None:
    seen: list[float] = []
    result = _sweep({"start": 500.0, "stop": 1300.0, "count": 3}, progress=seen.append)
    assert result["values"] == [500.0, 900.0, 1300.0]
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) >= 3
    params = {**YMD, "parameter": FRONT_ARB, "values": [1.0, 2.0, 3.0, 4.0]}
    assert compute.grid_points("sweep", params) == 4 * 9 * 9


def test_cancel_stops_the_sweep() -> None:
    with pytest.raises(JobCancelled):
        _sweep([500.0, 900.0], cancelled=lambda: True)


def test_a_defaulted_field_can_be_swept() -> None:
    # engine_braking_torque_Nm is not in the file; its default (0) makes it a numeric field.
    assert "engine_braking_torque_Nm" not in _gt()["powertrain"]
    params = {**YMD, "parameter": "powertrain.engine_braking_torque_Nm", "values": [0.0, 150.0]}
    _, setups = _setups(params)
    assert [s.powertrain.engine_braking_torque_Nm for s in setups] == [0.0, 150.0]


@pytest.mark.parametrize(
    ("parameter", "values", "field", "words"),
    [
        (
            "suspension.front.arb_stiffness",
            [1.0],
            "parameter",
            ["'suspension.front.arb_stiffness' is not a field", "arb_roll_stiffness_Nm_per_deg"],
        ),
        ("tyres.front.model", [1.0], "parameter", ["is not a number", "'mf'"]),
        ("suspension.front", [1.0], "parameter", ["is not a number", "(got an object)"]),
        (
            "suspension.chassis_torsional_stiffness_Nm_per_deg",
            [1.0],
            "parameter",
            ["is not a number", "None"],
        ),
        ("suspension..front", [1.0], "parameter", ["dotted path"]),
        (
            FRONT_ARB,
            [500.0, -5.0],
            "values[1]",
            ["(-5) makes the setup invalid", f"{FRONT_ARB} must be >= 0 (got -5)"],
        ),
        ("mass.cg_to_front_axle_m", [1.0, 3.0], "values[1]", ["mass.cg_to_front_axle_m"]),
        (FRONT_ARB, [], "values", [f"1 to {MAX_SWEEP_VALUES} values"]),
        (FRONT_ARB, [1.0] * (MAX_SWEEP_VALUES + 1), "values", ["values (got 26)"]),
        (FRONT_ARB, [1.0, True], "values[1]", ["finite number"]),
        (FRONT_ARB, {"start": 1.0, "stop": 2.0, "count": 1}, "values.count", ["[2, 25]"]),
        (
            FRONT_ARB,
            {"start": 1.0, "stop": 2.0, "count": 3, "step": 1},
            "values.step",
            ["not a range field"],
        ),
        (FRONT_ARB, None, "values", ["is required"]),
    ],
)
def test_bad_parameter_or_value_names_the_field(
    parameter: str, values: Any, field: str, words: list[str]
) -> None:
    params = {**YMD, "parameter": parameter, "values": values}
    with pytest.raises(compute.ParamError) as caught:
        _setups(params)
    assert caught.value.field == field
    for word in words:
        assert word in str(caught.value)


def test_bad_ymd_parameter_names_it_and_run_refuses_a_sweep() -> None:
    with pytest.raises(compute.ParamError) as caught:
        compute.check_params(
            "sweep", {**YMD, "parameter": FRONT_ARB, "values": [1.0], "speed_kph": 900.0}
        )
    assert caught.value.field == "speed_kph"
    with pytest.raises(compute.ParamError) as refused:
        compute.run("sweep", load_vehicle(GT)[0], {**YMD, "parameter": FRONT_ARB, "values": [1.0]})
    assert refused.value.field == "kind" and "run_sweep" in str(refused.value)


def test_result_is_the_documented_shape_and_csv_has_a_row_per_value() -> None:
    result = compute.run_sweep(
        _gt(), {**YMD, "parameter": FRONT_ARB, "values": [500.0, 1300.0]}, base_dir=GT.parent
    )
    assert set(result) == {
        "kind",
        "solver_version",
        "setup",
        "parameter",
        "values",
        "metrics",
        "summary",
        "params",
    }
    assert result["setup"]["name"] == "RWD GT car" and len(result["setup"]["sha256"]) == 64
    assert all(len(series) == 2 for series in result["metrics"].values())
    rows = compute.result_to_csv(
        compute.run_sweep(
            _gt(), {**YMD, "parameter": FRONT_ARB, "values": [500.0, 1300.0]}, base_dir=GT.parent
        )
    ).splitlines()
    assert rows[0].startswith(f"{FRONT_ARB},max_trim_ay_mps2,") and len(rows) == 3
    assert rows[2].startswith("1300.0,")


def test_command_line_writes_the_result_and_a_table(tmp_path: Path) -> None:
    out = tmp_path / "sweep.json"
    done = subprocess.run(
        [
            str(CORNERLAB),
            "sweep",
            str(GT),
            "--parameter",
            FRONT_ARB,
            "--values",
            "500,900,1300",
            "--speed-kph",
            "100",
            "--beta-deg=-8:8:9",
            "--steer-deg=-8:8:9",
            "--throttle",
            "0",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    written = json.loads(out.read_text())
    assert written == _sweep([500.0, 900.0, 1300.0])
    lines = done.stdout.splitlines()
    assert lines[0].startswith(f"Sweep of {FRONT_ARB} on RWD GT car at 100 km/h (3 values)")
    limits = [f"{n:.0f}" for n in written["metrics"]["limit_yaw_moment_Nm"]]
    for line, value, limit in zip(lines[2:5], ("500", "900", "1300"), limits, strict=True):
        assert line.split()[0] == value and limit in line.split()
    bad = subprocess.run(
        [
            str(CORNERLAB),
            "sweep",
            str(GT),
            "--parameter",
            FRONT_ARB,
            "--values",
            "500,-1",
            "--speed-kph",
            "100",
            "--beta-deg=-8:8:9",
            "--steer-deg=-8:8:9",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().startswith("cornerlab sweep: --values[1] (-1) makes the setup")
    assert f"{FRONT_ARB} must be >= 0 (got -1)" in bad.stderr
