"""The `study` kind: the outputs of an analysis over a design of parameters (SPEC §9).

The spec, the checks and the computation are `cornerlab.study`'s; this module is the glue. A job
runs its samples on `cornerlab.parallel.make_executor()`: in the service's daemonic job workers
and inside a Dask task that is this process (a job already holds a worker).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, Literal

from pydantic import ConfigDict, Field

from cornerlab.kinds.base import Kind, KindParams, RunContext
from cornerlab.kinds.schemas import ResultBase
from cornerlab.parallel import Executor
from cornerlab.study import StudySpec, study_result

EXAMPLE: dict[str, Any] = {
    "parameters": [
        {
            "path": "suspension.front.arb_roll_stiffness_Nm_per_deg",
            "min": 500,
            "max": 1300,
            "count": 3,
        },
        {"path": "aero.balance_front", "min": 0.38, "max": 0.46, "count": 3},
    ],
    "design": "grid",
    "analysis": {
        "kind": "ymd",
        "params": {
            "speed_kph": 100.0,
            "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
            "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
        },
    },
    "outputs": ["max_trim_ay_mps2", "understeer_gradient_deg_per_g"],
}
PROVENANCE = ("kind", "solver_version", "setup", "spec")
"""Keys of `study_result` that `Kind.run` writes itself (the spec is `params`)."""


class StudyParams(KindParams, StudySpec):
    """Parameters of a `study` job: the study spec of SPEC §9."""

    kind: ClassVar[str] = "study"
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE]})


def sample_count(params: StudySpec) -> int:
    """Analyses a study runs: its samples, the base and the one-at-a-time runs."""
    if params.design == "grid":
        count = math.prod(
            len(p.values) if p.values is not None else int(p.count or 0) for p in params.parameters
        )
    else:
        count = int(params.samples or 0)
    return count + 1 + (2 * len(params.parameters) if params.tornado else 0)


def analysis_params(params: Mapping[str, Any] | Any, parameters: Any) -> dict[str, Any]:
    """The analysis parameters of one sample, for counting its points: the study's analysis
    parameters at their lower ends, so a spec that leaves them out still counts."""
    from cornerlab.study import ANALYSIS_PREFIX

    merged = dict(params)
    for p in parameters:
        if p.path.startswith(ANALYSIS_PREFIX):
            key = p.path[len(ANALYSIS_PREFIX) :]
            merged.setdefault(key, min(p.values) if p.values is not None else p.min)
    return merged


def analysis_points(params: Mapping[str, Any] | Any, kind: str, parameters: Any) -> int:
    """Operating points of one analysis (see `analysis_params`)."""
    from cornerlab import kinds

    return kinds.points(kind, analysis_params(params, parameters))


def points(params: StudyParams) -> int:
    per = analysis_points(params.analysis.params, params.analysis.kind, params.parameters)
    return sample_count(params) * per


def executor_for(context: RunContext) -> Executor:
    """Where the samples run: the run context's `executor_factory` when it has one (the
    service's job: the slots its runner gave it, or its Dask cluster), else `make_executor()`
    (the command line: a local pool, or `CORNERLAB_DASK_SCHEDULER`)."""
    from cornerlab.parallel import make_executor

    factory: Callable[[], Executor] | None = getattr(context, "executor_factory", None)
    return factory() if factory is not None else make_executor()


def run_batch(
    result: Callable[..., dict[str, Any]], params: Any, context: RunContext
) -> dict[str, Any]:
    """`study_result` or `optimise_result` of the context's setup on its executor (closed
    after), with the context's files, progress and cancel."""
    assert context.setup is not None
    executor = executor_for(context)
    try:
        return result(
            dict(context.setup),
            params,
            base_dir=context.base_dir,
            tyre_text=context.tyre_text,
            setup_name=context.setup_name,
            setup_sha256=context.setup_sha256,
            executor=executor,
            progress=context.progress,
            cancelled=context.cancelled,
            track_text=getattr(context, "track_text", None),
        )
    finally:
        executor.close()


def compute(params: StudyParams, context: RunContext) -> dict[str, Any]:
    return run_batch(study_result, params, context)


def serialise(result: dict[str, Any], params: StudyParams, context: RunContext) -> dict[str, Any]:
    return {k: v for k, v in result.items() if k not in PROVENANCE}


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per sample: the parameter values, the outputs and the status."""
    return [
        {**sample["values"], **sample["outputs"], "status": sample["status"]}
        for sample in result["samples"]
    ]


class StudyResult(ResultBase):
    """A study (`kind: study`)."""

    kind: Literal["study"]
    analysis: dict[str, Any] = Field(description="The analysis kind and its base parameters.")
    parameters: list[dict[str, Any]] = Field(
        description="Each parameter: path, target (setup or analysis), base value, range or values."
    )
    design: str = Field(description="grid, lhs or sobol.")
    outputs: list[str] = Field(description="The outputs kept, by name.")
    samples: list[dict[str, Any]] = Field(
        description="Each sample: values {path: v}, outputs {name: v} (null where missing), "
        "status (done, missing_output, failed, cancelled)."
    )
    base: dict[str, Any] = Field(description="The base setup's values and outputs.")
    sensitivity: dict[str, Any] = Field(
        description="Per output: regression (SRC, R², rank), sobol (S1, ST; sampled designs of "
        "300 samples or more, else null) and tornado (one-at-a-time effects)."
    )
    summary: dict[str, int] = Field(description="Samples, evaluations and counts by status.")
    cancelled: bool = Field(description="The study was cancelled; finished samples are kept.")
    runner: str = Field(description="Where the samples ran: serial, local or dask.")
    params: StudyParams


KIND: Kind[StudyParams, dict[str, Any]] = Kind(
    name="study",
    description="Outputs of an analysis over a design of setup (or analysis) parameters.",
    params=StudyParams,
    result=StudyResult,
    points=points,
    compute=compute,
    serialise=serialise,
    csv_rows=csv_rows,
    needs_setup_json=True,
)
