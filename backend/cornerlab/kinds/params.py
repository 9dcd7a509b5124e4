"""Parameter types shared by the job kinds: bounded numbers, integers, lists and ranges.

Each type validates with the wording of the command line and the REST 422 detail
(`speed_kph must be within [1, 500] (got 900)`, `beta_deg.count must be an integer within
[1, 401] (got 1000)`, `speed_kph must have 1 to 12 values (got 13)`) and publishes its bounds in
the JSON schema (`minimum`, `maximum`, `minItems`, ...), so OpenAPI shows what a job takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import core_schema

from cornerlab.setup.fields import Within, custom_error, raise_errors

MAX_SPEED_KPH = 500.0
MAX_ANGLE_DEG = 45.0
MAX_RACK_MM = 200.0
MAX_AXIS_COUNT = 401
"""Most values of one grid axis."""


def number_type(value: Any) -> Any:
    """A before-validator: a JSON number (not a string or a boolean), bounds checked after."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise custom_error("number_type", f"must be a number (got {value!r})")
    return value


def finite_number(value: Any) -> Any:
    """A before-validator: a finite JSON number."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise custom_error("finite_number", f"must be a finite number (got {value!r})")
    return value


@dataclass(frozen=True)
class IntegerWithin:
    """An integer in [low, high]: `Annotated[int, IntegerWithin(1, 41)]` -> `must be an integer
    within [1, 41] (got 50)`; a float with an integral value is taken (9.0 -> 9)."""

    low: int
    high: int

    def _check(self, value: Any) -> int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        integer = isinstance(value, int) and not isinstance(value, bool)
        if not integer or not self.low <= value <= self.high:
            kind = "out_of_bounds" if integer else "integer_type"
            raise custom_error(
                kind, f"must be an integer within [{self.low}, {self.high}] (got {value!r})"
            )
        return value

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_before_validator_function(self._check, handler(source))

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        json_schema = handler(schema)
        json_schema.update(minimum=self.low, maximum=self.high)
        return json_schema


SpeedKph = Annotated[float, BeforeValidator(number_type), Within(ge=1.0, le=MAX_SPEED_KPH)]
"""CG speed [km/h]."""
AngleDeg = Annotated[
    float, BeforeValidator(number_type), Within(ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)
]
"""Body slip or mean road-wheel angle [deg]."""
RackMm = Annotated[float, BeforeValidator(number_type), Within(ge=-MAX_RACK_MM, le=MAX_RACK_MM)]
"""Rack travel [mm]."""
Throttle = Annotated[float, BeforeValidator(number_type), Within(ge=-1.0, le=1.0)]
"""Throttle (> 0) or brake (< 0) command u [-]."""
TangentialAccel = Annotated[float, BeforeValidator(number_type), Within(ge=-30.0, le=30.0)]
"""Target tangential acceleration a_t [m/s^2]."""
Acceleration = Annotated[float, BeforeValidator(number_type), Within(ge=-50.0, le=50.0)]
"""A lateral or longitudinal acceleration [m/s^2]."""
FiniteNumber = Annotated[float, BeforeValidator(finite_number)]
AxisCount = Annotated[int, IntegerWithin(1, MAX_AXIS_COUNT)]


@dataclass(frozen=True)
class Count:
    """A list of `low` to `high` items: `Annotated[list[SpeedKph], Count(1, 12)]`; a single
    item is taken as a list of one unless `scalar` is False."""

    low: int
    high: int
    scalar: bool = True

    def _check(self, value: Any) -> Any:
        if self.scalar and not isinstance(value, list | tuple | dict):
            value = [value]
        if isinstance(value, list | tuple) and not self.low <= len(value) <= self.high:
            raise custom_error(
                "too_many_values" if len(value) > self.high else "too_few_values",
                f"must have {self.low} to {self.high} values (got {len(value)})",
            )
        return value

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_before_validator_function(self._check, handler(source))

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        json_schema = handler(schema)
        json_schema.update(minItems=self.low, maxItems=self.high)
        return json_schema


class StrictModel(BaseModel):
    """A model that refuses names it does not know, naming each with what it takes."""

    model_config = ConfigDict(extra="forbid")
    what: ClassVar[str] = "field"
    """Noun of the message: `beta_deg.step is not a range field (start, stop, count)`."""

    @classmethod
    def unknown_message(cls, takes: str) -> str:
        return f"is not a {cls.what} ({takes})"

    @model_validator(mode="before")
    @classmethod
    def _known_names(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        message = cls.unknown_message(", ".join(cls.model_fields) or "none")
        raise_errors(
            cls.__name__,
            [
                ((key,), "extra_forbidden", message, data[key])
                for key in data
                if key not in cls.model_fields
            ],
        )
        # A parameter given as null takes its default (a required one is then missing).
        return {key: value for key, value in data.items() if value is not None}


class AxisRange(StrictModel):
    """`{start, stop, count}`: `count` values from `start` to `stop` inclusive; a single number
    is a one-point range."""

    what: ClassVar[str] = "range field"
    start: float
    stop: float
    count: AxisCount

    @model_validator(mode="before")
    @classmethod
    def _one_point(cls, data: Any) -> Any:
        if isinstance(data, int | float) and not isinstance(data, bool):
            return {"start": data, "stop": data, "count": 1}
        return data

    @model_validator(mode="after")
    def _spread(self) -> AxisRange:
        if self.count == 1 and self.start != self.stop:
            raise_errors(
                type(self).__name__,
                [(("count",), "value_error", "must be >= 2 when start != stop", self.count)],
            )
        return self

    def values(self) -> np.ndarray:
        """The axis, as `np.linspace(start, stop, count)`."""
        return np.linspace(self.start, self.stop, self.count)


class AngleRangeDeg(AxisRange):
    """A body-slip or steer axis `{start, stop, count}` [deg]."""

    start: AngleDeg
    stop: AngleDeg


class RackRangeMm(AxisRange):
    """A rack-travel axis `{start, stop, count}` [mm]."""

    start: RackMm
    stop: RackMm


Method = Literal["fast", "reference"]
