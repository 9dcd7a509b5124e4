"""The `solve` kind: one steady-state operating point, the YMD keys without grid dimensions."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cornerlab.kinds.base import Kind, RunContext
from cornerlab.kinds.params import AngleDeg, Method
from cornerlab.kinds.schemas import ResultBase
from cornerlab.kinds.ymd import POINT_KEYS, WHEEL_KEYS, OperatingParams, points_json
from cornerlab.solver import OperatingPoints, solve_points
from cornerlab.units import DEG_PER_RAD


class SolveParams(OperatingParams):
    """Parameters of a `solve` job: one (beta, steer) point."""

    kind: ClassVar[str] = "solve"
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"speed_kph": 100.0, "beta_deg": -2.0, "steer_deg": 2.0}]}
    )

    beta_deg: AngleDeg = Field(description="Body slip [deg].")
    steer_deg: AngleDeg = Field(description="Mean front road-wheel angle [deg].")


def solve(params: SolveParams, context: RunContext) -> OperatingPoints:
    return solve_points(
        context.vehicle,
        params.speed_mps,
        params.beta_deg / DEG_PER_RAD,
        params.steer_deg / DEG_PER_RAD,
        throttle=params.throttle,
        tangential_accel=params.tangential_accel_mps2,
        method=params.method,
    )


def serialise(pts: OperatingPoints, params: SolveParams, context: RunContext) -> dict[str, Any]:
    points, wheels = points_json(context.vehicle, pts)
    return {
        "point": {
            "speed_mps": params.speed_mps,
            "beta_deg": params.beta_deg,
            "steer_deg": params.steer_deg,
            "throttle": params.throttle,
            "tangential_accel_mps2": params.tangential_accel_mps2,
            "method": params.method,
        },
        "points": {k: np.asarray(v).item() if np.ndim(v) == 0 else v for k, v in points.items()},
        "wheels": wheels,
    }


def flat_row(result: Mapping[str, Any]) -> dict[str, Any]:
    """A result as one CSV row: dotted keys (`points.ay_mps2`), list items as `key[i]`; the
    setup block left out."""
    row: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        elif isinstance(value, list):
            for n, item in enumerate(value):
                row[f"{prefix}[{n}]"] = item
        else:
            row[prefix] = value

    walk("", {k: v for k, v in result.items() if k != "setup"})
    return row


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [flat_row(result)]


class SolvePoint(BaseModel):
    speed_mps: float = Field(description="CG speed V [m/s].")
    beta_deg: float = Field(description="Body slip [deg].")
    steer_deg: float = Field(description="Mean road-wheel angle [deg].")
    throttle: float | None = Field(description="Fixed command u [-], or null.")
    tangential_accel_mps2: float | None = Field(description="Target a_t [m/s^2], or null.")
    method: Method


class SolveResult(ResultBase):
    """One operating point (`kind: solve`)."""

    kind: Literal["solve"]
    point: SolvePoint
    points: dict[str, Any] = Field(description=f"The point's values: {POINT_KEYS}.")
    wheels: dict[str, list[Any]] = Field(description=f"Per wheel, {WHEEL_KEYS}.")
    params: SolveParams


KIND: Kind[SolveParams, OperatingPoints] = Kind(
    name="solve",
    description="One steady-state operating point.",
    params=SolveParams,
    result=SolveResult,
    points=lambda params: 1,
    compute=solve,
    serialise=serialise,
    csv_rows=csv_rows,
)
