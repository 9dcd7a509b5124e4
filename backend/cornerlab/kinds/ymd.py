"""The `ymd` kind: a yaw moment diagram over body slip x steer (or rack) at one speed.

Also the parameters every operating-point kind shares (`OperatingParams`: speed, method and the
longitudinal condition) and the serialisers of solved points and YMD metrics, which the `solve`
and `sweep` kinds reuse.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cornerlab.kinds.base import Kind, KindParams, ParamError, RunContext
from cornerlab.kinds.params import (
    AngleRangeDeg,
    Method,
    RackRangeMm,
    SpeedKph,
    TangentialAccel,
    Throttle,
)
from cornerlab.kinds.schemas import ResultBase, Summary
from cornerlab.setup.fields import raise_errors
from cornerlab.solver import STATUS_NAMES, OperatingPoints
from cornerlab.solver.model import VehicleModel
from cornerlab.units import DEG_PER_RAD, MM_PER_M, kph_to_mps
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import YmdMetrics, yaw_moment_diagram

WHEELS = ("FL", "FR", "RL", "RR")

EXAMPLE_GRID: dict[str, Any] = {"start": -8.0, "stop": 8.0, "count": 17}


class OperatingParams(KindParams):
    """Speed, solution method and longitudinal condition of operating points."""

    speed_kph: SpeedKph = Field(description="CG speed [km/h].")
    method: Method = Field(
        default="fast",
        description="`fast` (vectorised Newton) or `reference` (one point at a time, MINPACK).",
    )
    throttle: Throttle | None = Field(
        default=None,
        description="Fixed throttle (> 0) or brake (< 0) command u [-]; exclusive with "
        "`tangential_accel_mps2`.",
    )
    tangential_accel_mps2: TangentialAccel | None = Field(
        default=None,
        description="Target tangential acceleration [m/s^2], the command solved for; 0 "
        "(constant speed) when `throttle` is not given.",
    )

    @model_validator(mode="after")
    def _one_longitudinal_condition(self) -> OperatingParams:
        if self.throttle is not None and self.tangential_accel_mps2 is not None:
            raise_errors(
                type(self).__name__,
                [
                    (
                        ("throttle",),
                        "value_error",
                        "and tangential_accel_mps2 are exclusive: give one",
                        self.throttle,
                    )
                ],
            )
        if self.throttle is None and self.tangential_accel_mps2 is None:
            self.tangential_accel_mps2 = 0.0
        return self

    @property
    def speed_mps(self) -> float:
        return float(kph_to_mps(self.speed_kph))


class YmdParams(OperatingParams):
    """Parameters of a `ymd` job: the grid is `beta_deg` x (`steer_deg` or `rack_mm`)."""

    kind: ClassVar[str] = "ymd"
    omit_if_none: ClassVar[frozenset[str]] = frozenset({"steer_deg", "rack_mm"})
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "speed_kph": 100.0,
                    "beta_deg": EXAMPLE_GRID,
                    "steer_deg": EXAMPLE_GRID,
                    "throttle": 0.0,
                }
            ]
        }
    )

    beta_deg: AngleRangeDeg = Field(description="Body slip axis {start, stop, count} [deg].")
    steer_deg: AngleRangeDeg | None = Field(
        default=None,
        description="Mean front road-wheel angle axis {start, stop, count} [deg]; give it or "
        "`rack_mm`.",
    )
    rack_mm: RackRangeMm | None = Field(
        default=None,
        description="Rack travel axis {start, stop, count} [mm], for setups with a rack "
        "(`steering.rack_travel_mm_per_rev` or a front steer table); instead of `steer_deg`.",
    )

    @model_validator(mode="after")
    def _one_steer_axis(self) -> YmdParams:
        if self.rack_mm is not None and self.steer_deg is not None:
            problem = ("rack_mm",), "value_error", "and steer_deg are exclusive: give one", None
            raise_errors(type(self).__name__, [problem])
        if self.rack_mm is None and self.steer_deg is None:
            raise_errors(type(self).__name__, [(("steer_deg",), "missing", "is required", None)])
        return self

    def second_axis(self) -> AngleRangeDeg | RackRangeMm:
        axis = self.rack_mm if self.rack_mm is not None else self.steer_deg
        assert axis is not None
        return axis


def grid_points(params: YmdParams) -> int:
    return params.beta_deg.count * params.second_axis().count


@dataclass(frozen=True)
class Diagram:
    """A solved yaw moment diagram with the axes it was asked on."""

    points: OperatingPoints
    metrics: YmdMetrics
    speed: float
    """CG speed [m/s]."""
    beta_deg: np.ndarray
    steer_deg: np.ndarray
    """Mean road-wheel angle axis [deg] (at each rack position for a rack grid)."""
    rack_mm: np.ndarray | None


def diagram(params: YmdParams, context: RunContext) -> Diagram:
    """Solve the parameters' grid on the context's vehicle."""
    vehicle = context.vehicle
    beta = params.beta_deg.values()
    rack = None if params.rack_mm is None else params.rack_mm.values() / MM_PER_M
    if rack is not None:
        try:
            VehicleModel(vehicle).steer_from_rack(rack)
        except ValueError as exc:
            raise ParamError(("rack_mm",), f"cannot be used with this setup: {exc}") from exc
    steer = params.steer_deg.values() if params.steer_deg is not None else np.zeros(0)
    speed = params.speed_mps
    points, metrics = yaw_moment_diagram(
        vehicle,
        speed,
        beta / DEG_PER_RAD,
        steer / DEG_PER_RAD,
        throttle=params.throttle,
        tangential_accel=params.tangential_accel_mps2,
        method=params.method,
        progress=context.progress,
        cancelled=context.cancelled,
        rack=rack,
    )
    if rack is not None:
        steer = points.steer[0] * DEG_PER_RAD
    return Diagram(points, metrics, speed, beta, steer, None if rack is None else rack * MM_PER_M)


def _per_deg(value: float) -> float:
    return value / DEG_PER_RAD


def metrics_json(metrics: YmdMetrics) -> dict[str, Any]:
    """The `metrics` block: the YMD metrics with units in their names (SPEC §7)."""
    m = metrics
    return {
        "max_trim_ay_mps2": m.max_trim_ay,
        "max_trim_ay_g": m.max_trim_ay / GRAVITY,
        "max_stable_trim_ay_mps2": m.max_stable_trim_ay,
        "max_ay_mps2": m.max_ay,
        "limit_yaw_moment_Nm": m.limit_yaw_moment,
        "understeer_gradient_deg_per_g": m.understeer_gradient * DEG_PER_RAD * GRAVITY,
        "stability_Nm_per_deg": _per_deg(m.stability_zero_ay),
        "control_Nm_per_deg": _per_deg(m.control_zero_ay),
        "stability_limit_Nm_per_deg": _per_deg(m.stability_limit),
        "control_limit_Nm_per_deg": _per_deg(m.control_limit),
        "max_trim_ay_right_mps2": m.max_trim_ay_right,
        "max_stable_trim_ay_right_mps2": m.max_stable_trim_ay_right,
        "max_ay_right_mps2": m.max_ay_right,
        "limit_yaw_moment_right_Nm": m.limit_yaw_moment_right,
        "stability_limit_right_Nm_per_deg": _per_deg(m.stability_limit_right),
        "control_limit_right_Nm_per_deg": _per_deg(m.control_limit_right),
        "trim_line": {
            "steer_deg": [t.steer * DEG_PER_RAD for t in m.trim_line],
            "beta_deg": [t.beta * DEG_PER_RAD for t in m.trim_line],
            "ay_mps2": [t.lateral_accel for t in m.trim_line],
        },
    }


def points_json(vehicle: Vehicle, pts: OperatingPoints) -> tuple[dict[str, Any], dict[str, Any]]:
    """The `points` and `wheels` blocks of a result (SPEC §7), arrays of the points' shape."""
    length = vehicle.wheelbase
    weight = vehicle.mass.total * GRAVITY
    points = {
        "ay_mps2": pts.lateral_accel,
        "ax_mps2": pts.tangential_accel,
        "ay_g": pts.lateral_accel / GRAVITY,
        "yaw_moment_Nm": pts.yaw_moment,
        "yaw_moment_coefficient": pts.yaw_moment / (weight * length),
        "yaw_rate_radps": pts.yaw_rate,
        "roll_deg": pts.roll * DEG_PER_RAD,
        "heave_front_m": pts.heave_front,
        "heave_rear_m": pts.heave_rear,
        "ax_vehicle_mps2": pts.ax_vehicle,
        "ay_vehicle_mps2": pts.ay_vehicle,
        "throttle": pts.throttle,
        "converged": pts.converged,
        "status": np.vectorize(STATUS_NAMES.get, otypes=[object])(pts.status)
        if pts.status.size
        else pts.status,
        "iterations": pts.iterations,
        "residual": pts.residual,
        "wheel_lift": np.any(pts.wheel_lift, axis=-1),
        "tyre_warning": pts.tyre_warning,
        "table_clamped": pts.table_clamped,
    }
    wheels = {
        "fz_N": pts.fz,
        "fx_N": pts.fx,
        "fy_N": pts.fy,
        "mz_Nm": pts.mz,
        "alpha_deg": pts.alpha * DEG_PER_RAD,
        "kappa": pts.kappa,
        "gamma_deg": pts.gamma * DEG_PER_RAD,
        "steer_deg": pts.theta * DEG_PER_RAD,
        "torque_Nm": pts.wheel_torque,
        "lifted": pts.wheel_lift,
    }
    return points, wheels


def serialise(d: Diagram, params: YmdParams, context: RunContext) -> dict[str, Any]:
    points, wheels = points_json(context.vehicle, d.points)
    converged = d.points.converged
    return {
        "grid": {
            "speed_mps": d.speed,
            "beta_deg": d.beta_deg,
            "steer_deg": d.steer_deg,
            "rack_mm": d.rack_mm,
            "throttle": params.throttle,
            "tangential_accel_mps2": params.tangential_accel_mps2,
            "method": params.method,
        },
        "points": points,
        "wheels": wheels,
        "metrics": metrics_json(d.metrics),
        "summary": {
            "points": int(converged.size),
            "converged": int(np.count_nonzero(converged)),
            "converged_share": float(np.mean(converged)) if converged.size else 0.0,
        },
    }


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per grid point: beta, steer, every `points` value and each wheel's values."""
    rows = []
    for i, b in enumerate(result["grid"]["beta_deg"]):
        for j, d in enumerate(result["grid"]["steer_deg"]):
            row: dict[str, Any] = {"beta_deg": b, "steer_deg": d}
            for key, grid in result["points"].items():
                row[key] = grid[i][j]
            for key, grid in result["wheels"].items():
                for w, name in enumerate(WHEELS):
                    row[f"{key}_{name}"] = grid[i][j][w]
            rows.append(row)
    return rows


# --- the result's response model (OpenAPI) -----------------------------------------------------

POINT_KEYS = (
    "`ay_mps2` (V r, perpendicular to the velocity [m/s^2]), `ax_mps2` (tangential [m/s^2]), "
    "`ay_g`, `yaw_moment_Nm` (N about the CG, ISO [N m]), `yaw_moment_coefficient` "
    "(N / (m g L)), `yaw_rate_radps`, `roll_deg` (ISO, + leaning right), `heave_front_m`, "
    "`heave_rear_m`, `ax_vehicle_mps2`, `ay_vehicle_mps2` (vehicle axes), `throttle` (u [-]), "
    "`converged`, `status` (why a point has no equilibrium), `iterations`, `residual`, "
    "`wheel_lift`, `tyre_warning`, `table_clamped`"
)
WHEEL_KEYS = (
    "FL, FR, RL, RR: `fz_N`, `fx_N`, `fy_N` (vehicle axes [N]), `mz_Nm`, `alpha_deg`, `kappa`, "
    "`gamma_deg` (inclination), `steer_deg` (each wheel's total angle: steer, Ackermann, "
    "toe [deg]), `torque_Nm` (drive/brake torque), `lifted`"
)


class TrimLine(BaseModel):
    steer_deg: list[float] = Field(description="Steer of each trim point (N = 0) [deg].")
    beta_deg: list[float] = Field(description="Body slip of each trim point [deg].")
    ay_mps2: list[float] = Field(description="Lateral acceleration of each trim point [m/s^2].")


class YmdMetricsBlock(BaseModel):
    """The YMD metrics (SPEC §6): the left-turn half (ay > 0); `_right` for ay < 0 (signed)."""

    max_trim_ay_mps2: float | None = Field(
        description="Maximum trimmed ay (N = 0), the steady-state grip limit [m/s^2]."
    )
    max_trim_ay_g: float | None = Field(description="The same in g [-].")
    max_stable_trim_ay_mps2: float | None = Field(
        description="Largest trimmed ay whose trim is statically stable (dN/d(beta) > 0) [m/s^2]."
    )
    max_ay_mps2: float | None = Field(
        description="Largest ay anywhere in the diagram, refined between grid points [m/s^2]."
    )
    limit_yaw_moment_Nm: float | None = Field(
        description="Yaw moment at the maximum ay (limit balance; < 0: the car pushes) [N m]."
    )
    understeer_gradient_deg_per_g: float | None = Field(
        description="K = d(delta)/d(ay) - L/V^2 along the trim line at zero ay [deg/g]."
    )
    stability_Nm_per_deg: float | None = Field(description="dN/d(beta) at zero ay [N m/deg].")
    control_Nm_per_deg: float | None = Field(description="dN/d(delta) at zero ay [N m/deg].")
    stability_limit_Nm_per_deg: float | None = Field(
        description="dN/d(beta) at the maximum trimmed ay [N m/deg]."
    )
    control_limit_Nm_per_deg: float | None = Field(
        description="dN/d(delta) at the maximum trimmed ay [N m/deg]."
    )
    max_trim_ay_right_mps2: float | None = Field(description="Right turn (ay < 0) [m/s^2].")
    max_stable_trim_ay_right_mps2: float | None = Field(description="Right turn [m/s^2].")
    max_ay_right_mps2: float | None = Field(description="Right turn [m/s^2].")
    limit_yaw_moment_right_Nm: float | None = Field(description="Right turn [N m].")
    stability_limit_right_Nm_per_deg: float | None = Field(description="Right turn [N m/deg].")
    control_limit_right_Nm_per_deg: float | None = Field(description="Right turn [N m/deg].")
    trim_line: TrimLine = Field(description="N = 0 on each iso-steer line.")


class YmdGrid(BaseModel):
    speed_mps: float = Field(description="CG speed V [m/s].")
    beta_deg: list[float] = Field(description="Body slip axis [deg].")
    steer_deg: list[float] = Field(
        description="Mean road-wheel angle axis [deg] (with `rack_mm`: at each rack position)."
    )
    rack_mm: list[float] | None = Field(description="Rack travel axis [mm], or null.")
    throttle: float | None = Field(description="Fixed command u [-], or null.")
    tangential_accel_mps2: float | None = Field(description="Target a_t [m/s^2], or null.")
    method: Method


class YmdResult(ResultBase):
    """A yaw moment diagram (`kind: ymd`)."""

    kind: Literal["ymd"]
    grid: YmdGrid
    points: dict[str, list[list[Any]]] = Field(
        description=f"Per grid point, indexed [beta][steer]: {POINT_KEYS}."
    )
    wheels: dict[str, list[list[list[Any]]]] = Field(
        description=f"Per grid point and wheel, indexed [beta][steer][wheel], {WHEEL_KEYS}."
    )
    metrics: YmdMetricsBlock
    summary: Summary
    params: YmdParams


KIND: Kind[YmdParams, Diagram] = Kind(
    name="ymd",
    description="Yaw moment diagram over body slip x steer (or rack) at one speed.",
    params=YmdParams,
    result=YmdResult,
    points=grid_points,
    compute=diagram,
    serialise=serialise,
    csv_rows=csv_rows,
)
