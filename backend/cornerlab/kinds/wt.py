"""The `wt` kind: the weight-transfer breakdown, closed form beside the solver's equilibrium."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from cornerlab.kinds.base import Kind, KindParams, RunContext
from cornerlab.kinds.params import Acceleration, SpeedKph
from cornerlab.kinds.schemas import ResultBase
from cornerlab.kinds.solve import flat_row
from cornerlab.units import DEG_PER_RAD, kph_to_mps
from cornerlab.vehicle import GRAVITY
from cornerlab.weight_transfer import (
    AxleTransfer,
    Breakdown,
    SolverBreakdown,
    linear_breakdown,
    solver_breakdown,
)


class WtParams(KindParams):
    """Parameters of a `wt` job: the operating condition."""

    kind: ClassVar[str] = "wt"
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"speed_kph": 120.0, "ay_mps2": 11.3, "ax_mps2": 0.0}]}
    )

    speed_kph: SpeedKph = Field(description="CG speed [km/h].")
    ay_mps2: Acceleration = Field(description="Lateral acceleration, + in a left turn [m/s^2].")
    ax_mps2: Acceleration = Field(
        default=0.0, description="Longitudinal acceleration, + accelerating [m/s^2]."
    )


@dataclass(frozen=True)
class WeightTransfer:
    speed: float
    """CG speed [m/s]."""
    linear: Breakdown
    solver: SolverBreakdown


def weight_transfer(params: WtParams, context: RunContext) -> WeightTransfer:
    vehicle = context.vehicle
    speed = float(kph_to_mps(params.speed_kph))
    return WeightTransfer(
        speed,
        linear_breakdown(vehicle, speed, params.ay_mps2, params.ax_mps2),
        solver_breakdown(vehicle, speed, params.ay_mps2, params.ax_mps2),
    )


def breakdown_json(b: Breakdown) -> dict[str, Any]:
    """B of SPEC §7 (`wt`), extended with the aero loads and accelerations."""

    def axle(t: AxleTransfer) -> dict[str, float]:
        return {
            "unsprung_N": t.unsprung,
            "geometric_N": t.geometric,
            "elastic_N": t.elastic,
            "total_N": t.total,
        }

    return {
        "front": axle(b.front),
        "rear": axle(b.rear),
        "lltd_front": b.lltd_front,
        "roll_deg": b.roll * DEG_PER_RAD,
        "roll_gradient_deg_per_g": b.roll_gradient * DEG_PER_RAD * GRAVITY,
        "wheel_loads_N": b.wheel_loads,
        "longitudinal_transfer_N": b.longitudinal_transfer,
        "aero": {
            "downforce_front_N": b.downforce_front,
            "downforce_rear_N": b.downforce_rear,
            "drag_N": b.drag,
        },
        "ax_mps2": b.longitudinal_accel,
        "ay_mps2": b.lateral_accel,
    }


def serialise(wt: WeightTransfer, params: WtParams, context: RunContext) -> dict[str, Any]:
    linear, solved = wt.linear, wt.solver
    solver_json: dict[str, Any] | None = None
    if solved.breakdown is not None:
        solver_json = breakdown_json(solved.breakdown)
        solver_json["trim"] = {
            "beta_deg": solved.beta * DEG_PER_RAD,
            "steer_deg": solved.steer * DEG_PER_RAD,
            "throttle": solved.throttle,
            "yaw_moment_Nm": solved.yaw_moment,
            "branch": solved.branch,
            "other_branch": solved.other_branch,
            "stability_Nm_per_deg": solved.stability / DEG_PER_RAD,
        }
    return {
        "condition": {"speed_mps": wt.speed, "ay_mps2": params.ay_mps2, "ax_mps2": params.ax_mps2},
        "linear": breakdown_json(linear),
        "solver": solver_json,
        "solver_status": solved.status,
        "solver_max_trim_ay_mps2": solved.max_trim_ay,
        "metrics": {
            "lltd_front": linear.lltd_front,
            "roll_gradient_deg_per_g": linear.roll_gradient * DEG_PER_RAD * GRAVITY,
            "solver_lltd_front": solved.breakdown.lltd_front if solved.breakdown else None,
            "solver_roll_deg": solved.breakdown.roll * DEG_PER_RAD if solved.breakdown else None,
        },
    }


AXLE_KEYS = "`unsprung_N`, `geometric_N`, `elastic_N`, `total_N` (to the outer wheels [N])"
BREAKDOWN_KEYS = (
    f"`front` and `rear` ({AXLE_KEYS}), `lltd_front` (front share of the lateral transfer [-]), "
    "`roll_deg` (ISO), `roll_gradient_deg_per_g`, `wheel_loads_N` (FL, FR, RL, RR), "
    "`longitudinal_transfer_N` (front to rear), `aero` (`downforce_front_N`, "
    "`downforce_rear_N`, `drag_N`), `ax_mps2`, `ay_mps2` (vehicle axes)"
)


class WtCondition(BaseModel):
    speed_mps: float = Field(description="CG speed V [m/s].")
    ay_mps2: float = Field(description="Lateral acceleration asked [m/s^2].")
    ax_mps2: float = Field(description="Longitudinal acceleration asked [m/s^2].")


class WtMetrics(BaseModel):
    lltd_front: float | None = Field(description="Closed-form front share of lateral transfer.")
    roll_gradient_deg_per_g: float | None = Field(description="Closed-form roll gradient.")
    solver_lltd_front: float | None = Field(description="The solver's front share (null: no trim).")
    solver_roll_deg: float | None = Field(description="The solver's body roll, ISO [deg].")


class WtResult(ResultBase):
    """A weight-transfer breakdown (`kind: wt`)."""

    kind: Literal["wt"]
    condition: WtCondition
    linear: dict[str, Any] = Field(description=f"The closed form (rigid tyres): {BREAKDOWN_KEYS}.")
    solver: dict[str, Any] | None = Field(
        description="The solver's trimmed equilibrium, the same keys and `trim` (`beta_deg`, "
        "`steer_deg`, `throttle`, `yaw_moment_Nm`, `branch` stable/unstable, `other_branch`, "
        "`stability_Nm_per_deg`); null where no trim exists."
    )
    solver_status: str = Field(description="Trim status, e.g. `converged` or why not.")
    solver_max_trim_ay_mps2: float | None = Field(
        description="Without a trim: the maximum trimmed ay at this speed and a_t [m/s^2], "
        "where the request is beyond it (`beyond_max_trim_ay`).",
    )
    metrics: WtMetrics
    params: WtParams


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row: every value under a dotted key (the setup block left out)."""
    return [flat_row(result)]


KIND: Kind[WtParams, WeightTransfer] = Kind(
    name="wt",
    description="Weight-transfer breakdown: closed form beside the solver's equilibrium.",
    params=WtParams,
    result=WtResult,
    points=lambda params: 100,
    compute=weight_transfer,
    serialise=serialise,
    csv_rows=csv_rows,
)
