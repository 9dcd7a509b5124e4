"""The `handling` kind: single-track figures in the linear range and the circular test."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from cornerlab.handling import (
    CIRCLE_MAX_G,
    CIRCLE_STEP_G,
    DEFAULT_GAIN_SPEEDS_KPH,
    DEFAULT_RADII_M,
    HandlingSummary,
    handling_summary,
)
from cornerlab.kinds.base import Kind, KindParams, RunContext
from cornerlab.kinds.params import Count, SpeedKph, number_type
from cornerlab.kinds.schemas import ResultBase
from cornerlab.setup.fields import Within
from cornerlab.units import DEG_PER_RAD, kph_to_mps
from cornerlab.vehicle import GRAVITY

MAX_RADII = 6
MAX_GAIN_SPEEDS = 101

RadiusM = Annotated[float, BeforeValidator(number_type), Within(ge=5.0, le=5000.0)]
"""Circle radius [m]."""


class HandlingParams(KindParams):
    """Parameters of a `handling` job (all optional)."""

    kind: ClassVar[str] = "handling"
    model_config = ConfigDict(json_schema_extra={"examples": [{"radius_m": [40.0, 100.0]}]})

    radius_m: Annotated[list[RadiusM], Count(1, MAX_RADII)] = Field(
        default_factory=lambda: list(DEFAULT_RADII_M),
        description="Radii of the steady-state circular test [m].",
    )
    gain_speed_kph: Annotated[list[SpeedKph], Count(1, MAX_GAIN_SPEEDS)] = Field(
        default_factory=lambda: list(DEFAULT_GAIN_SPEEDS_KPH),
        description="Speeds of the yaw-rate gain curve [km/h].",
    )


def job_points(params: HandlingParams) -> int:
    # Three operating points per trim iteration, a few iterations per circle target.
    return int(len(params.radius_m) * CIRCLE_MAX_G / CIRCLE_STEP_G * 3 * 5)


def summary(params: HandlingParams, context: RunContext) -> HandlingSummary:
    return handling_summary(
        context.vehicle,
        radii=params.radius_m,
        gain_speeds=kph_to_mps(params.gain_speed_kph),
        progress=context.progress,
        cancelled=context.cancelled,
    )


def _key(radius: float) -> str:
    return f"{radius:g}".replace(".", "_")


def serialise(h: HandlingSummary, params: HandlingParams, context: RunContext) -> dict[str, Any]:
    vehicle = context.vehicle
    st = h.single_track
    length = vehicle.wheelbase
    loads = h.static_loads
    k_deg_per_g = st.understeer_gradient * DEG_PER_RAD * GRAVITY
    metrics: dict[str, Any] = {
        "weight_front": st.weight_front,
        "cornering_stiffness_front_N_per_rad": st.cornering_stiffness_front,
        "cornering_stiffness_rear_N_per_rad": st.cornering_stiffness_rear,
        "understeer_gradient_deg_per_g": k_deg_per_g,
        "characteristic_speed_mps": st.characteristic_speed(length),
        "critical_speed_mps": st.critical_speed(length),
    }
    for c in h.circles:
        key = _key(c.radius)
        metrics[f"circle_{key}m_limit_ay_mps2"] = c.limit
        metrics[f"circle_{key}m_understeer_gradient_deg_per_g"] = (
            c.understeer_gradient * DEG_PER_RAD * GRAVITY
        )
    return {
        "static": {
            "weight_front": st.weight_front,
            "axle_loads_N": [float(loads[0] + loads[1]), float(loads[2] + loads[3])],
            "wheel_loads_N": loads,
        },
        "cornering_stiffness_N_per_rad": {
            "front": st.cornering_stiffness_front,
            "rear": st.cornering_stiffness_rear,
        },
        "understeer_gradient_deg_per_g": k_deg_per_g,
        "characteristic_speed_mps": st.characteristic_speed(length),
        "critical_speed_mps": st.critical_speed(length),
        "yaw_rate_gain": {
            "speed_mps": h.gain_speeds,
            "gain_per_s": h.gain,
            "neutral_gain_per_s": h.gain_speeds / length,
        },
        "circular": [
            {
                "radius_m": c.radius,
                "ay_mps2": c.lateral_accel,
                "ay_g": c.lateral_accel / GRAVITY,
                "speed_mps": c.speed,
                "steer_deg": c.steer * DEG_PER_RAD,
                "handwheel_deg": c.steer * DEG_PER_RAD * vehicle.steering.ratio,
                "beta_deg": c.beta * DEG_PER_RAD,
                "throttle": c.throttle,
                "roll_deg": c.roll * DEG_PER_RAD,
                "limit_ay_mps2": c.limit,
                "ackermann_steer_deg": np.degrees(np.arctan(length / c.radius)),
                "understeer_gradient_deg_per_g": c.understeer_gradient * DEG_PER_RAD * GRAVITY,
            }
            for c in h.circles
        ],
        "metrics": metrics,
    }


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The steady-state circular test, one row per trimmed point."""
    rows = []
    for circle in result["circular"]:
        keys = [k for k, v in circle.items() if isinstance(v, list)]
        for n in range(len(circle["ay_mps2"])):
            row = {"radius_m": circle["radius_m"]}
            for k in keys:
                row[k] = circle[k][n]
            rows.append(row)
    return rows


class HandlingMetrics(BaseModel):
    """Linear figures, and per circle radius (key `40m`, `62_5m`):
    `circle_<R>m_limit_ay_mps2` [m/s^2] and `circle_<R>m_understeer_gradient_deg_per_g`."""

    model_config = ConfigDict(extra="allow")

    weight_front: float = Field(description="Static front weight share b / L [-].")
    cornering_stiffness_front_N_per_rad: float = Field(
        description="Front axle cornering stiffness at static load [N/rad]."
    )
    cornering_stiffness_rear_N_per_rad: float = Field(
        description="Rear axle cornering stiffness at static load [N/rad]."
    )
    understeer_gradient_deg_per_g: float = Field(
        description="Single-track K = (m / L)(b / C_F - a / C_R) [deg/g]."
    )
    characteristic_speed_mps: float | None = Field(
        description="sqrt(L / K) of an understeering car [m/s]."
    )
    critical_speed_mps: float | None = Field(
        description="sqrt(-L / K) of an oversteering car [m/s]."
    )


CIRCLE_KEYS = (
    "`radius_m`, per trimmed point `ay_mps2`, `ay_g`, `speed_mps`, `steer_deg`, "
    "`handwheel_deg`, `beta_deg`, `throttle`, `roll_deg`, `ackermann_steer_deg`; "
    "`limit_ay_mps2` (largest trimmed ay from low ay) and `understeer_gradient_deg_per_g` "
    "(linear range, ay <= 0.4 g)"
)


class HandlingResult(ResultBase):
    """A handling summary (`kind: handling`)."""

    kind: Literal["handling"]
    static: dict[str, Any] = Field(
        description="`weight_front` [-], `axle_loads_N` (front, rear), `wheel_loads_N` [N]."
    )
    cornering_stiffness_N_per_rad: dict[str, float] = Field(
        description="`front`, `rear` axle cornering stiffness at static load [N/rad]."
    )
    understeer_gradient_deg_per_g: float
    characteristic_speed_mps: float | None
    critical_speed_mps: float | None
    yaw_rate_gain: dict[str, list[float | None]] = Field(
        description="`speed_mps`, `gain_per_s` (r / delta [1/s]) and `neutral_gain_per_s` (V / L)."
    )
    circular: list[dict[str, Any]] = Field(description=f"One per radius: {CIRCLE_KEYS}.")
    metrics: HandlingMetrics
    params: HandlingParams


KIND: Kind[HandlingParams, HandlingSummary] = Kind(
    name="handling",
    description="Handling summary: single-track figures and the steady-state circular test.",
    params=HandlingParams,
    result=HandlingResult,
    points=job_points,
    compute=summary,
    serialise=serialise,
    csv_rows=csv_rows,
)
