"""The `study` and `optimise` job kinds: the service's job function runs them on a stored setup
(tyres by hash) and gives the samples of the library call."""

from __future__ import annotations

from typing import Any

from cornerlab import kinds
from cornerlab.results import to_jsonable
from cornerlab.service.jobs import execute
from cornerlab.study import study_result
from cornerlab.tyre import sha256_of_text
from cornerlab.tyre.tir import read_tir_text
from tests.study.conftest import FRONT_ARB, GT, gt

GRID = {"start": -4.0, "stop": 4.0, "count": 3}
SPEC = {
    "parameters": [{"path": FRONT_ARB, "values": [500.0, 1300.0]}],
    "analysis": {
        "kind": "ymd",
        "params": {"speed_kph": 100.0, "beta_deg": GRID, "steer_deg": GRID},
    },
    "outputs": ["max_ay_mps2", "limit_yaw_moment_Nm"],
    "tornado": False,
}


def _payload(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    setup = gt()
    tyres = {}
    for axle in ("front", "rear"):
        text = read_tir_text(GT.parent / setup["tyres"][axle].pop("tir_file"))
        sha = sha256_of_text(text)
        setup["tyres"][axle]["tir_sha256"] = sha
        tyres[sha] = text
    return {
        "kind": kind,
        "params": params,
        "setup": setup,
        "setup_name": "RWD GT car",
        "setup_sha256": "0" * 64,
        "tyres": tyres,
    }


def test_the_job_function_runs_a_study_like_the_library() -> None:
    seen: list[float] = []
    result = execute(_payload("study", SPEC), seen.append, lambda: False)
    assert list(result)[:3] == ["kind", "solver_version", "setup"] and result["kind"] == "study"
    assert result["setup"]["sha256"] == "0" * 64
    assert kinds.parse("study", result["params"]).normalised() == result["params"]
    alone = to_jsonable(study_result(gt(), SPEC, base_dir=GT.parent))
    # Tyres by hash or by file, pool or this process: the same numbers.
    assert result["samples"] == alone["samples"]
    assert seen[-1] == 1.0
    rows = kinds.result_to_csv(result).splitlines()
    assert rows[0] == f"{FRONT_ARB},max_ay_mps2,limit_yaw_moment_Nm,status" and len(rows) == 3


def test_the_job_function_runs_an_optimisation() -> None:
    params = {
        "parameters": SPEC["parameters"],
        "analysis": SPEC["analysis"],
        "objective": {"output": "limit_yaw_moment_Nm", "sense": "max"},
        "budget": 4,
    }
    result = execute(_payload("optimise", params), lambda f: None, lambda: False)
    assert result["kind"] == "optimise" and result["stop_reason"] == "space_evaluated"
    assert (
        len(result["evaluations"]) == 2 and result["best"]["setup"]["tyres"]["front"]["tir_sha256"]
    )
    # Points the service counts against its limit: the budget and the base, 9 points each.
    assert kinds.points("optimise", params) == 5 * 9
    assert kinds.points("study", SPEC) == 3 * 9
