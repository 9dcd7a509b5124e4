"""The `gg` kind: g-g(-V) envelopes, one per speed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cornerlab.gg import Envelope, LevelLimit, gg_envelopes, points_per_level
from cornerlab.kinds.base import Kind, KindParams, RunContext
from cornerlab.kinds.params import Count, IntegerWithin, SpeedKph
from cornerlab.kinds.schemas import ResultBase
from cornerlab.units import DEG_PER_RAD, KPH_PER_MPS, kph_to_mps
from cornerlab.vehicle import GRAVITY

MAX_GG_SPEEDS = 12
MAX_AX_LEVELS = 41

AxLevels = Annotated[int, IntegerWithin(1, MAX_AX_LEVELS)]


class GgParams(KindParams):
    """Parameters of a `gg` job."""

    kind: ClassVar[str] = "gg"
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"speed_kph": [60.0, 100.0, 160.0], "ax_levels": 9}]}
    )

    speed_kph: Annotated[list[SpeedKph], Count(1, MAX_GG_SPEEDS)] = Field(
        description="Speeds of the envelopes [km/h] (a single number is one speed)."
    )
    ax_levels: AxLevels = Field(
        default=9, description="Tangential-acceleration levels per speed, zero included."
    )


def job_points(params: GgParams) -> int:
    return int(len(params.speed_kph) * (params.ax_levels * points_per_level() + 100))


def envelopes(params: GgParams, context: RunContext) -> list[Envelope]:
    return gg_envelopes(
        context.vehicle,
        kph_to_mps(params.speed_kph),
        ax_levels=params.ax_levels,
        progress=context.progress,
        cancelled=context.cancelled,
    )


def _grid_json(limit: LevelLimit) -> dict[str, Any]:
    def axis(a: np.ndarray) -> dict[str, Any]:
        return {
            "start": float(a[0] * DEG_PER_RAD),
            "stop": float(a[-1] * DEG_PER_RAD),
            "count": int(a.size),
        }

    return {"beta_deg": axis(limit.beta_axis), "steer_deg": axis(limit.steer_axis)}


def envelope_json(envelope: Envelope) -> dict[str, Any]:
    """One envelope as the `envelopes` item of the g-g result (SPEC §7, extended)."""
    e = envelope
    k = e.level_index(0.0)
    pure = e.level_limits[k] if k is not None else None
    return {
        "speed_mps": e.speed,
        "speed_kph": round(e.speed * KPH_PER_MPS, 9),  # km/h as asked, without the round trip
        "ax_mps2": e.tangential_accel,
        "ay_mps2": e.lateral_accel,
        "ax_g": e.tangential_accel / GRAVITY,
        "ay_g": e.lateral_accel / GRAVITY,
        "side": e.side,
        "limit": e.limit,
        "limit_axle": e.axle,
        "saturation_front": e.saturation_front,
        "saturation_rear": e.saturation_rear,
        "throttle": e.throttle,
        "beta_deg": e.beta * DEG_PER_RAD,
        "steer_deg": e.steer * DEG_PER_RAD,
        "stability_Nm_per_deg": e.stability / DEG_PER_RAD,
        "lateral_limit_mps2": pure[0].lateral_accel if pure else None,
        "lateral_limit_right_mps2": pure[1].lateral_accel if pure else None,
        "drive_limit_mps2": e.drive_limit,
        "braking_limit_mps2": e.braking_limit,
        "drive_limit": e.limit[e.side.index("drive")],
        "braking_limit": e.limit[e.side.index("braking")],
        "levels": [
            {
                "tangential_accel_mps2": left.tangential_accel,
                "left": {**_grid_json(left), "ay_mps2": left.lateral_accel},
                "right": {**_grid_json(right), "ay_mps2": right.lateral_accel},
            }
            for left, right in e.level_limits
        ],
    }


def _speed_key(speed: float) -> str:
    return f"{speed * KPH_PER_MPS:g}".replace(".", "_") + "kph"


def gg_metrics(envelopes: list[Envelope]) -> dict[str, Any]:
    """Flat scalar metrics per speed, for comparisons of results."""
    out: dict[str, Any] = {}
    for e in envelopes:
        key = _speed_key(e.speed)
        k = e.level_index(0.0)
        lateral = e.level_limits[k][0].lateral_accel if k is not None else np.nan
        out[f"lateral_limit_{key}_mps2"] = lateral
        out[f"drive_limit_{key}_mps2"] = e.drive_limit
        out[f"braking_limit_{key}_mps2"] = e.braking_limit
    return out


def serialise(envs: list[Envelope], params: GgParams, context: RunContext) -> dict[str, Any]:
    return {"envelopes": [envelope_json(e) for e in envs], "metrics": gg_metrics(envs)}


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per envelope point (the per-point columns; an envelope also lists its levels)."""
    rows = []
    for env in result["envelopes"]:
        n_points = len(env["ay_mps2"])
        keys = [k for k, v in env.items() if isinstance(v, list) and len(v) == n_points]
        for n in range(n_points):
            row = {"speed_mps": env["speed_mps"]}
            for k in keys:
                row[k] = env[k][n]
            rows.append(row)
    return rows


class EnvelopeBlock(BaseModel):
    """One speed's envelope: a closed loop braking -> left -> drive -> right, per point."""

    model_config = ConfigDict(extra="allow")

    speed_mps: float = Field(description="CG speed V [m/s].")
    speed_kph: float = Field(description="The same [km/h], as asked.")
    ax_mps2: list[float | None] = Field(description="Tangential acceleration a_t [m/s^2].")
    ay_mps2: list[float | None] = Field(description="Lateral acceleration V r [m/s^2].")
    ax_g: list[float | None] = Field(description="a_t / g [-].")
    ay_g: list[float | None] = Field(description="ay / g [-].")
    side: list[str] = Field(description="`braking`, `left`, `drive` or `right`.")
    limit: list[str | None] = Field(description="What limits: `tyres`, `powertrain`, `brakes`.")
    limit_axle: list[str | None] = Field(description="Axle nearer saturation (tyre limit).")
    saturation_front: list[float | None] = Field(description="0 linear .. 1 at the peak [-].")
    saturation_rear: list[float | None] = Field(description="0 linear .. 1 at the peak [-].")
    throttle: list[float | None] = Field(description="Command u at the point [-].")
    beta_deg: list[float | None] = Field(description="Body slip at the point [deg].")
    steer_deg: list[float | None] = Field(description="Steer at the point [deg].")
    stability_Nm_per_deg: list[float | None] = Field(description="dN/d(beta) [N m/deg].")
    lateral_limit_mps2: float | None = Field(description="Left limit at a_t = 0 [m/s^2].")
    lateral_limit_right_mps2: float | None = Field(description="Right limit at a_t = 0 [m/s^2].")
    drive_limit_mps2: float | None = Field(description="Pure drive limit at ay = 0 [m/s^2].")
    braking_limit_mps2: float | None = Field(description="Pure braking limit (< 0) [m/s^2].")
    drive_limit: str | None = Field(description="What limits pure drive.")
    braking_limit: str | None = Field(description="What limits pure braking.")
    levels: list[dict[str, Any]] = Field(
        description="Per tangential level (`tangential_accel_mps2`): the `left` and `right` "
        "grids (`beta_deg`, `steer_deg` as {start, stop, count}) and the `ay_mps2` they gave."
    )


class GgResult(ResultBase):
    """g-g(-V) envelopes (`kind: gg`)."""

    kind: Literal["gg"]
    envelopes: list[EnvelopeBlock]
    metrics: dict[str, float | None] = Field(
        description="Per speed (key `60kph`, `62_5kph`): `lateral_limit_<speed>_mps2`, "
        "`drive_limit_<speed>_mps2`, `braking_limit_<speed>_mps2` [m/s^2]."
    )
    telemetry: dict[str, Any] | None = Field(
        default=None,
        description="With `cornerlab gg --telemetry`: the driver's usage of the envelopes "
        "(as `POST /api/telemetry/usage` answers).",
    )
    params: GgParams


KIND: Kind[GgParams, list[Envelope]] = Kind(
    name="gg",
    description="g-g(-V) envelopes (trimmed, N = 0), one per speed.",
    params=GgParams,
    result=GgResult,
    points=job_points,
    compute=envelopes,
    serialise=serialise,
    csv_rows=csv_rows,
)
