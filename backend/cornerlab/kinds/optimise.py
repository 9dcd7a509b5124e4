"""The `optimise` kind: the parameters that maximise or minimise an output under constraints
(SPEC §9). The spec, the checks and the methods are `cornerlab.optimise`'s; this is the glue."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Literal

from pydantic import ConfigDict, Field

from cornerlab.kinds.base import Kind, KindParams, RunContext
from cornerlab.kinds.schemas import ResultBase
from cornerlab.kinds.study import analysis_points, run_batch
from cornerlab.optimise import OptimiseSpec, optimise_result

EXAMPLE: dict[str, Any] = {
    "parameters": [
        {"path": "aero.balance_front", "min": 0.35, "max": 0.55},
        {"path": "suspension.front.arb_roll_stiffness_Nm_per_deg", "values": [500, 900, 1300]},
    ],
    "analysis": {
        "kind": "ymd",
        "params": {
            "speed_kph": 160.0,
            "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
            "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
        },
    },
    "objective": {"output": "max_trim_ay_mps2", "sense": "max"},
    "constraints": [{"output": "understeer_gradient_deg_per_g", "min": 0.5, "max": 1.5}],
    "budget": 40,
    "seed": 1,
}
PROVENANCE = ("kind", "solver_version", "setup", "spec")
"""Keys of `optimise_result` that `Kind.run` writes itself (the spec is `params`)."""


class OptimiseParams(KindParams, OptimiseSpec):
    """Parameters of an `optimise` job: the optimisation spec of SPEC §9."""

    kind: ClassVar[str] = "optimise"
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE]})


def points(params: OptimiseParams) -> int:
    """The budget (and the base) times the points of one analysis."""
    per = analysis_points(params.analysis.params, params.analysis.kind, params.parameters)
    return (params.budget + 1) * per


def compute(params: OptimiseParams, context: RunContext) -> dict[str, Any]:
    return run_batch(optimise_result, params, context)


def serialise(
    result: dict[str, Any], params: OptimiseParams, context: RunContext
) -> dict[str, Any]:
    return {k: v for k, v in result.items() if k not in PROVENANCE}


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per evaluation: index, values, outputs, feasible, status."""
    return [
        {
            "index": e["index"],
            **e["values"],
            **e["outputs"],
            "feasible": e["feasible"],
            "status": e["status"],
        }
        for e in result["evaluations"]
    ]


class OptimiseResult(ResultBase):
    """An optimisation (`kind: optimise`)."""

    kind: Literal["optimise"]
    method: str = Field(description="The method that ran (auto resolved).")
    analysis: dict[str, Any] = Field(description="The analysis kind and its base parameters.")
    parameters: list[dict[str, Any]] = Field(description="Each parameter and its base value.")
    objective: dict[str, Any] = Field(description="The output optimised and the sense.")
    constraints: list[dict[str, Any]] = Field(description="Bounds on other outputs.")
    best: dict[str, Any] | None = Field(
        description="The best evaluation: values, outputs, feasible, each constraint, the setup "
        "JSON with the values written in (null for analysis parameters only) and a note for the "
        "revision it may be stored as."
    )
    base: dict[str, Any] = Field(description="The base setup's values and outputs.")
    evaluations: list[dict[str, Any]] = Field(
        description="Every evaluation: index, values, outputs, feasible, status, violation."
    )
    converged: bool = Field(description="The method's own criterion was met.")
    stop_reason: str = Field(
        description="converged, budget, iterations, space_evaluated, repeating or cancelled."
    )
    cancelled: bool = Field(
        description="The optimisation was cancelled; the evaluations it finished are kept."
    )
    summary: dict[str, Any] = Field(description="Evaluations, budget, feasible and failed counts.")
    runner: str = Field(description="Where the evaluations ran: serial, local or dask.")
    params: OptimiseParams


KIND: Kind[OptimiseParams, dict[str, Any]] = Kind(
    name="optimise",
    description="Parameters that maximise or minimise an analysis output under constraints.",
    params=OptimiseParams,
    result=OptimiseResult,
    points=points,
    compute=compute,
    serialise=serialise,
    csv_rows=csv_rows,
    needs_setup_json=True,
)
