"""Bounded number types whose validation messages carry the bound (`must be > 0 (got -0.5)`).

Pydantic's own constraint messages ("Input should be greater than 0") do not show the offending
value in the message and are phrased differently from the command line; these annotations keep
one wording for the CLI and the REST 422 detail, and still publish the bounds in the JSON schema.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler, ValidationError
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import InitErrorDetails, PydanticCustomError, core_schema


def fmt(value: float) -> str:
    """A number as a short human-readable string (0, 1.5, 1e+06, nan)."""
    return f"{value:.10g}"


def bound_text(
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> str:
    """The bound as written in messages: `> 0`, `in [0, 1]`, `in (0, 1.5]`; of an open and a
    closed bound on one side, the tighter one."""
    if gt is not None and ge is not None:
        gt, ge = (None, ge) if ge > gt else (gt, None)
    if lt is not None and le is not None:
        lt, le = (None, le) if le < lt else (lt, None)
    low = gt if gt is not None else ge
    high = lt if lt is not None else le
    if low is not None and high is not None:
        left = "(" if gt is not None else "["
        right = ")" if lt is not None else "]"
        return f"in {left}{fmt(low)}, {fmt(high)}{right}"
    if gt is not None:
        return f"> {fmt(gt)}"
    if ge is not None:
        return f">= {fmt(ge)}"
    if lt is not None:
        return f"< {fmt(lt)}"
    if le is not None:
        return f"<= {fmt(le)}"
    return "finite"


def custom_error(kind: str, message: str, **context: Any) -> PydanticCustomError:
    """A pydantic error whose message is `message` verbatim.

    pydantic-core substitutes only `{key}` for the keys of `context` and leaves other braces
    alone, so the message needs no escaping; context values must be JSON-serialisable.
    """
    return PydanticCustomError(kind, message, context or None)


Problem = tuple[tuple[str | int, ...], str, str, Any]
"""(loc, error kind, message, input) of one validation problem."""


def validation_error(title: str, errors: Sequence[Problem]) -> ValidationError:
    """One ValidationError for several problems.

    Raised inside a validator, pydantic prefixes each loc with the enclosing field path.
    """
    details = [
        InitErrorDetails(type=custom_error(kind, message), loc=loc, input=value)
        for loc, kind, message, value in errors
    ]
    return ValidationError.from_exception_data(title, details)


def raise_errors(title: str, errors: Sequence[Problem]) -> None:
    """Raise `validation_error(title, errors)` when there are any errors."""
    if errors:
        raise validation_error(title, errors)


@dataclass(frozen=True)
class Bound:
    """A finite float with optional bounds: `Annotated[float, Bound(gt=0)]`."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def problem(self, value: float) -> tuple[str, str] | None:
        """(error kind, message) when `value` violates the bound, else None."""
        if not math.isfinite(value):
            return "finite_number", f"must be finite (got {fmt(value)})"
        failed = [
            (op, limit)
            for op, limit, ok in (
                (">", self.gt, self.gt is None or value > self.gt),
                (">=", self.ge, self.ge is None or value >= self.ge),
                ("<", self.lt, self.lt is None or value < self.lt),
                ("<=", self.le, self.le is None or value <= self.le),
            )
            if not ok and limit is not None
        ]
        if not failed:
            return None
        op, limit = failed[0]
        return "out_of_bounds", f"must be {op} {fmt(limit)} (got {fmt(value)})"

    def _check(self, value: float) -> float:
        problem = self.problem(value)
        if problem is not None:
            raise custom_error(problem[0], problem[1], bound=self.describe())
        return value

    def describe(self) -> str:
        return bound_text(self.gt, self.ge, self.lt, self.le)

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_after_validator_function(self._check, handler(source))

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        json_schema = handler(schema)
        for key, value in (
            ("exclusiveMinimum", self.gt),
            ("minimum", self.ge),
            ("exclusiveMaximum", self.lt),
            ("maximum", self.le),
        ):
            if value is not None:
                json_schema[key] = value
        return json_schema


@dataclass(frozen=True)
class Within(Bound):
    """A closed interval whose message names both ends, the wording of the job parameters:
    `Annotated[float, Within(ge=1, le=500)]` -> `must be within [1, 500] (got 900)`."""

    def __post_init__(self) -> None:
        if self.ge is None or self.le is None or self.gt is not None or self.lt is not None:
            raise ValueError("Within takes ge and le only")

    def problem(self, value: float) -> tuple[str, str] | None:
        assert self.ge is not None and self.le is not None
        if math.isfinite(value) and self.ge <= value <= self.le:
            return None
        return (
            "out_of_bounds",
            f"must be within [{fmt(self.ge)}, {fmt(self.le)}] (got {fmt(value)})",
        )


Finite = Annotated[float, Bound()]
Positive = Annotated[float, Bound(gt=0.0)]
NonNegative = Annotated[float, Bound(ge=0.0)]
Fraction = Annotated[float, Bound(ge=0.0, le=1.0)]
