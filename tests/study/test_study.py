"""Studies: designs, the analysis kinds a study runs, the worked example of a bar grid, progress,
cancel and the executors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import distributed
import numpy as np
import pytest

from cornerlab import compute
from cornerlab.parallel import DaskExecutor, ProcessExecutor, SerialExecutor
from cornerlab.results import to_jsonable
from cornerlab.setup import vehicle_from_file
from cornerlab.study import (
    ANALYSES,
    SOBOL_MIN_SAMPLES,
    SOLVE_OUTPUTS,
    Parameter,
    design_values,
    study_result,
)
from cornerlab.sweep import set_parameter
from tests.study.conftest import FRONT_ARB, GT, REAR_ARB, SMALL_YMD, gt, ymd_analysis

CORNERLAB = Path(sys.executable).with_name("cornerlab")
OUTPUTS = ["max_trim_ay_mps2", "limit_yaw_moment_Nm", "understeer_gradient_deg_per_g"]


def _parameter(path: str, low: float, high: float, **kw: Any) -> Parameter:
    defaults: dict[str, Any] = {"values": None, "count": None, "base": low}
    defaults.update(kw)
    return Parameter(
        path, "setup", path, low, high, defaults["values"], defaults["count"], defaults["base"]
    )


def _bar_spec(fronts: int = 2, rears: int = 2, **kw: Any) -> dict[str, Any]:
    return {
        "parameters": [
            {"path": FRONT_ARB, "min": 500.0, "max": 1300.0, "count": fronts},
            {"path": REAR_ARB, "min": 300.0, "max": 900.0, "count": rears},
        ],
        "design": "grid",
        "analysis": ymd_analysis(),
        "outputs": OUTPUTS,
        **kw,
    }


def _run(spec: dict[str, Any], **kw: Any) -> dict[str, Any]:
    result: dict[str, Any] = to_jsonable(study_result(gt(), spec, base_dir=GT.parent, **kw))
    return result


def test_grid_is_the_full_factorial_first_parameter_slowest() -> None:
    a = _parameter("a", 0.0, 1.0, count=3)
    b = _parameter("b", 10.0, 30.0, values=(10.0, 30.0))
    values = design_values([a, b], "grid", None, 0)
    assert values.tolist() == [
        [0.0, 10.0],
        [0.0, 30.0],
        [0.5, 10.0],
        [0.5, 30.0],
        [1.0, 10.0],
        [1.0, 30.0],
    ]


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_sampled_designs_are_seeded_and_fill_the_box(design: str) -> None:
    a = _parameter("a", 300.0, 1500.0)
    b = _parameter("b", 0.38, 0.48)
    c = _parameter("c", 1.0, 3.0, values=(1.0, 2.0, 3.0))
    first = design_values([a, b, c], design, 64, 7)
    assert np.array_equal(first, design_values([a, b, c], design, 64, 7))
    assert not np.array_equal(first, design_values([a, b, c], design, 64, 8))
    assert first.shape == (64, 3)
    assert np.all((first[:, 0] >= 300.0) & (first[:, 0] < 1500.0))
    assert np.all((first[:, 1] >= 0.38) & (first[:, 1] < 0.48))
    # Both designs are balanced in each dimension: 64 points fall 16 to each quarter of a
    # continuous range (Latin hypercube: one per 1/64 stratum; Sobol': a (0, m, s)-net in base
    # 2), and so the discrete values come out (almost) equally often.
    quarters = np.floor((first[:, 0] - 300.0) / 1200.0 * 4).astype(int)
    assert np.bincount(quarters, minlength=4).tolist() == [16, 16, 16, 16]
    counts = [int(np.sum(first[:, 2] == v)) for v in (1.0, 2.0, 3.0)]
    assert sum(counts) == 64 and max(counts) - min(counts) <= 1


def test_registry_names_are_the_outputs_of_real_results() -> None:
    vehicle = vehicle_from_file(GT)
    ymd = to_jsonable(compute.run("ymd", vehicle, SMALL_YMD))
    assert set(ANALYSES["ymd"].output_names(SMALL_YMD)) == set(ANALYSES["ymd"].outputs(ymd))
    assert "trim_line" not in ANALYSES["ymd"].outputs(ymd)
    point = {"speed_kph": 100.0, "beta_deg": -2.0, "steer_deg": 1.0, "tangential_accel_mps2": 0.0}
    solve = to_jsonable(compute.run("solve", vehicle, point))
    assert set(SOLVE_OUTPUTS) == set(ANALYSES["solve"].outputs(solve))
    gg_params = compute.check_params("gg", {"speed_kph": [100.0], "ax_levels": 1})
    gg = to_jsonable(compute.run("gg", vehicle, gg_params))
    assert set(ANALYSES["gg"].output_names(gg_params)) == set(ANALYSES["gg"].outputs(gg))
    # A lap's outputs known before the run are all in its result; only the sector times, which
    # depend on the track file, come on top.
    skidpad = Path(__file__).resolve().parents[2] / "examples" / "tracks" / "skidpad.csv"
    lap_params = compute.check_params(
        "lap",
        {"track_csv": skidpad.read_text(), "speeds_kph": [40.0, 80.0], "ax_levels": 1},
    )
    lap = to_jsonable(compute.run("lap", vehicle, lap_params))
    names, found = set(ANALYSES["lap"].output_names(lap_params)), set(ANALYSES["lap"].outputs(lap))
    assert names <= found
    assert all(name.startswith("sector_") for name in found - names)


def test_bar_grid_samples_equal_separate_cornerlab_ymd_runs(tmp_path: Path) -> None:
    """Worked example 3 (small): each sample is exactly the `cornerlab ymd` of its setup."""
    seen: list[float] = []
    result = _run(_bar_spec(), progress=seen.append)
    assert [s["status"] for s in result["samples"]] == ["done"] * 4
    assert [list(s["values"].values()) for s in result["samples"]] == [
        [500.0, 300.0],
        [500.0, 900.0],
        [1300.0, 300.0],
        [1300.0, 900.0],
    ]
    # Progress per sample: the base, four samples and four one-at-a-time runs.
    assert seen == sorted(seen) and len(seen) == 9 and seen[-1] == 1.0
    for n, sample in enumerate(result["samples"]):
        body = gt()
        for path, value in sample["values"].items():
            body = set_parameter(body, path, value)
        # Tyre paths are relative to the setup file: an absolute one keeps it valid elsewhere.
        for axle in ("front", "rear"):
            body["tyres"][axle]["tir_file"] = str(GT.parent / body["tyres"][axle]["tir_file"])
        path = tmp_path / f"sample{n}.json"
        path.write_text(json.dumps(body))
        out = tmp_path / f"ymd{n}.json"
        subprocess.run(
            [
                str(CORNERLAB),
                "ymd",
                str(path),
                "--speed-kph",
                "100",
                "--beta-deg=-8:8:9",
                "--steer-deg=-8:8:9",
                "--tangential-accel-mps2",
                "0",
                "--out",
                str(out),
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )
        metrics = json.loads(out.read_text())["metrics"]
        # The same solver on the same setup: identical numbers, no tolerance.
        for name in OUTPUTS:
            assert sample["outputs"][name] == metrics[name], (n, name)
    # The bars move the limit balance (more front roll stiffness: more negative limit N).
    limit = [s["outputs"]["limit_yaw_moment_Nm"] for s in result["samples"]]
    assert limit[2] < limit[0] and limit[3] < limit[1]


def test_result_shape_base_and_tornado() -> None:
    result = _run(_bar_spec())
    assert result["kind"] == "study" and result["design"] == "grid"
    assert result["runner"] == "serial" and result["cancelled"] is False
    assert result["summary"] == {
        "samples": 4,
        "evaluations": 9,
        "done": 4,
        "missing_output": 0,
        "failed": 0,
        "cancelled": 0,
    }
    assert result["base"]["values"] == {FRONT_ARB: 900.0, REAR_ARB: 500.0}  # the file's values
    assert [p["path"] for p in result["parameters"]] == [FRONT_ARB, REAR_ARB]
    bars = result["sensitivity"]["limit_yaw_moment_Nm"]["tornado"]
    assert {b["path"] for b in bars} == {FRONT_ARB, REAR_ARB}
    assert abs(bars[0]["effect"]) >= abs(bars[1]["effect"])  # largest first
    front = next(b for b in bars if b["path"] == FRONT_ARB)
    assert (front["low_value"], front["high_value"]) == (500.0, 1300.0)
    assert front["effect"] == pytest.approx(front["high"] - front["low"], abs=0)
    # A 2 x 2 grid has 4 samples for 2 coefficients: the ranking is there, Sobol indices not.
    entry = result["sensitivity"]["max_trim_ay_mps2"]
    assert entry["regression"]["samples"] == 4 and entry["sobol"] is None


def test_cancel_keeps_the_finished_samples() -> None:
    finished: list[float] = []
    # The base is evaluated first, then one sample per poll of the serial executor.
    result = _run(_bar_spec(), progress=finished.append, cancelled=lambda: len(finished) >= 3)
    statuses = [s["status"] for s in result["samples"]]
    assert result["cancelled"] is True
    assert statuses == ["done", "done", "cancelled", "cancelled"]
    assert result["samples"][2]["outputs"] == dict.fromkeys(OUTPUTS)
    assert result["summary"]["cancelled"] == 2 and result["summary"]["evaluations"] == 3


def test_executors_give_identical_results() -> None:
    spec = _bar_spec(2, 2, tornado=False)
    serial = _run(spec, executor=SerialExecutor())
    with ProcessExecutor(2) as pool:
        local = _run(spec, executor=pool)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        dask = _run(spec, executor=DaskExecutor(client))
    assert (local["runner"], dask["runner"]) == ("local", "dask")
    assert local["samples"] == serial["samples"] == dask["samples"]


def test_analysis_parameters_and_missing_outputs_are_flagged() -> None:
    spec = {
        "parameters": [{"path": "params.beta_deg", "values": [-30.0, -2.0]}],
        "analysis": {
            "kind": "solve",
            "params": {"speed_kph": 100.0, "steer_deg": 1.0, "tangential_accel_mps2": 0.0},
        },
        "outputs": ["ay_mps2", "yaw_moment_Nm"],
    }
    result = _run(spec)
    far, near = result["samples"]
    # 30 deg of body slip at 100 km/h has no equilibrium: flagged, its outputs null.
    assert far["status"] == "missing_output" and far["outputs"]["ay_mps2"] is None
    assert near["status"] == "done" and near["outputs"]["ay_mps2"] > 0.0
    # Without a given beta the base is the value nearest the middle of the discrete list.
    assert result["base"]["values"] == {"params.beta_deg": -30.0}


def test_a_sampled_study_of_enough_samples_has_sobol_indices() -> None:
    # Steady points in the linear range at 100 km/h (beta within 1 deg, steer within 1 deg):
    # ay responds almost linearly, so the regression explains it (R^2 near 1) and the first-order
    # and total indices agree with SRC^2 to within the estimator's confidence.
    spec = {
        "parameters": [
            {"path": "params.beta_deg", "min": -1.0, "max": 1.0},
            {"path": "params.steer_deg", "min": 0.0, "max": 1.0},
        ],
        "design": "lhs",
        "samples": SOBOL_MIN_SAMPLES,
        "seed": 3,
        "analysis": {
            "kind": "solve",
            "params": {"speed_kph": 100.0, "tangential_accel_mps2": 0.0},
        },
        "outputs": ["ay_mps2"],
        "tornado": False,
    }
    result = _run(spec)
    assert result["summary"]["done"] == SOBOL_MIN_SAMPLES
    entry = result["sensitivity"]["ay_mps2"]
    regression, sobol = entry["regression"], entry["sobol"]
    assert regression["r2"] > 0.99 and sobol is not None
    assert sobol["samples"] == SOBOL_MIN_SAMPLES and sobol["estimator"] == "hdmr"
    for path, src in regression["src"].items():
        # HDMR's 95 % half-width here is below 0.02; 0.05 also covers the 1 % of variance the
        # linear fit leaves out.
        assert abs(sobol["S1"][path] - src**2) < 0.05, path
        assert abs(sobol["ST"][path] - sobol["S1"][path]) < 0.05, path
    # Fewer samples (here a Sobol' sequence): the ranking only.
    small = _run(spec | {"design": "sobol", "samples": 64})
    assert small["sensitivity"]["ay_mps2"]["sobol"] is None
    assert small["sensitivity"]["ay_mps2"]["regression"]["rank"] == regression["rank"]
