"""The `sweep` kind: one setup parameter over values, the scalar YMD metrics at each value."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag

from cornerlab.kinds.base import Kind, RunContext
from cornerlab.kinds.params import Count, FiniteNumber, IntegerWithin, StrictModel
from cornerlab.kinds.schemas import ResultBase
from cornerlab.kinds.ymd import EXAMPLE_GRID, YmdParams, diagram, grid_points, metrics_json
from cornerlab.progress import Progress
from cornerlab.setup.fields import custom_error
from cornerlab.sweep import sweep, sweep_setups
from cornerlab.vehicle import Vehicle
from cornerlab.ymd import YmdMetrics

MAX_SWEEP_VALUES = 25
"""Most values one sweep may take (each is a full YMD)."""
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
EXAMPLE_PARAMETER = "suspension.front.arb_roll_stiffness_Nm_per_deg"


def _dotted_path(value: Any) -> Any:
    if not isinstance(value, str) or not _PATH.fullmatch(value):
        raise custom_error(
            "dotted_path",
            "must be the dotted path of a numeric setup field, e.g. "
            f"'{EXAMPLE_PARAMETER}' (got {value!r})",
        )
    return value


class ValuesRange(StrictModel):
    """`{start, stop, count}`: `count` evenly spaced values, both ends included."""

    what: ClassVar[str] = "range field"
    start: FiniteNumber
    stop: FiniteNumber
    count: Annotated[int, IntegerWithin(2, MAX_SWEEP_VALUES)]

    def values(self) -> list[float]:
        start, stop, count = self.start, self.stop, self.count
        return [start + (stop - start) * n / (count - 1) for n in range(count)]


SweepValues = Annotated[
    Annotated[
        Annotated[list[FiniteNumber], Count(1, MAX_SWEEP_VALUES, scalar=False)], Tag("list_form")
    ]
    | Annotated[ValuesRange, Tag("range_form")],
    Discriminator(lambda value: "range_form" if isinstance(value, dict) else "list_form"),
]


class SweepParams(YmdParams):
    """Parameters of a `sweep` job: the setup parameter, its values and a YMD at each."""

    kind: ClassVar[str] = "sweep"
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "parameter": EXAMPLE_PARAMETER,
                    "values": [500.0, 900.0, 1300.0],
                    "speed_kph": 100.0,
                    "beta_deg": EXAMPLE_GRID,
                    "steer_deg": EXAMPLE_GRID,
                    "throttle": 0.0,
                }
            ]
        }
    )

    parameter: Annotated[str, BeforeValidator(_dotted_path)] = Field(
        description="Dotted path of a numeric setup field (one given in the setup or filled in "
        f"by a default), e.g. `{EXAMPLE_PARAMETER}`."
    )
    values: SweepValues = Field(
        description=f"The parameter's values: a list (1 to {MAX_SWEEP_VALUES}) or "
        f"{{start, stop, count}} (count 2 to {MAX_SWEEP_VALUES})."
    )

    def value_list(self) -> list[float]:
        if isinstance(self.values, ValuesRange):
            return self.values.values()
        return [float(v) for v in self.values]

    def normalised(self, exclude: frozenset[str] = frozenset()) -> dict[str, Any]:
        # The sweep's own fields first, the values as a list whichever form was given.
        rest = super().normalised(exclude | {"parameter", "values"})
        own = {"parameter": self.parameter, "values": self.value_list()}
        return {**{k: v for k, v in own.items() if k not in exclude}, **rest}


def job_points(params: SweepParams) -> int:
    """Each value is a full YMD over the same grid."""
    return len(params.value_list()) * grid_points(params)


def check(params: SweepParams, setup: Mapping[str, Any]) -> None:
    """The path is a number of this setup and every value keeps the setup valid."""
    sweep_setups(setup, params.parameter, params.value_list())


@dataclass(frozen=True)
class ValueRun:
    """What a sweep keeps of one value's diagram."""

    metrics: YmdMetrics
    converged_share: float


def run_sweep(params: SweepParams, context: RunContext) -> list[ValueRun]:
    assert context.setup is not None

    def evaluate(vehicle: Vehicle, step: Progress) -> ValueRun:
        solved = diagram(
            params, RunContext(vehicle=vehicle, progress=step, cancelled=context.cancelled)
        )
        converged = solved.points.converged
        return ValueRun(solved.metrics, float(np.mean(converged)) if converged.size else 0.0)

    return sweep(
        context.setup,
        params.parameter,
        params.value_list(),
        evaluate,
        base_dir=context.base_dir,
        tyre_text=context.tyre_text,
        progress=context.progress,
        cancelled=context.cancelled,
    )


def _scalar(value: Any) -> bool:
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def serialise(runs: list[ValueRun], params: SweepParams, context: RunContext) -> dict[str, Any]:
    names: list[str] = []
    per_value: list[dict[str, Any]] = []
    for run in runs:
        metrics = {k: v for k, v in metrics_json(run.metrics).items() if _scalar(v)}
        names += [k for k in metrics if k not in names]
        per_value.append(metrics)
    return {
        "parameter": params.parameter,
        "values": params.value_list(),
        "metrics": {name: [m.get(name) for m in per_value] for name in names},
        "summary": {"converged_share": [run.converged_share for run in runs]},
    }


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per value: the value and each metric."""
    rows = []
    for n, value in enumerate(result["values"]):
        row = {result["parameter"]: value}
        for key, series in result["metrics"].items():
            row[key] = series[n]
        rows.append(row)
    return rows


class SweepSummary(BaseModel):
    converged_share: list[float] = Field(description="Converged share of each value's grid.")


class SweepResult(ResultBase):
    """YMD metrics over the values of a setup parameter (`kind: sweep`)."""

    kind: Literal["sweep"]
    parameter: str = Field(description="The dotted setup path swept.")
    values: list[float] = Field(description="Its values, in the unit of the setup field.")
    metrics: dict[str, list[float | None]] = Field(
        description="Each scalar YMD metric (as in a `ymd` result's `metrics`, e.g. "
        "`max_trim_ay_mps2`, `limit_yaw_moment_Nm`) as one value per sweep value."
    )
    summary: SweepSummary
    params: SweepParams


KIND: Kind[SweepParams, list[ValueRun]] = Kind(
    name="sweep",
    description="YMD metrics over the values of one setup parameter.",
    params=SweepParams,
    result=SweepResult,
    points=job_points,
    compute=run_sweep,
    serialise=serialise,
    csv_rows=csv_rows,
    check=check,
    needs_setup_json=True,
)
