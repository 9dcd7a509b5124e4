"""Parameter sweep: one setup parameter over a list of values, each value's vehicle evaluated.

Each value is written into a copy of the setup JSON at a dotted path
(`suspension.front.arb_roll_stiffness_Nm_per_deg`), the copy is validated like any setup (so a
value outside a field's bounds is refused with the setup's own message) and converted to a
Vehicle, which a caller-given function evaluates. The `sweep` job kind (`cornerlab.kinds.sweep`)
solves each value's yaw moment diagram and keeps its scalar metrics, so an engineer sees e.g. the
limit yaw moment against front anti-roll bar stiffness.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import pydantic

from cornerlab.kinds.base import ParamError
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.setup import SetupError, format_errors, parse_setup, to_vehicle
from cornerlab.setup.schema import Setup
from cornerlab.vehicle import Vehicle

_MISSING = object()
T = TypeVar("T")

__all__ = ["assign_parameter", "set_parameter", "sweep", "sweep_setups"]


def _lookup(data: Any, parts: list[str]) -> Any:
    node = data
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


def _check_numeric(setup_dict: Mapping[str, Any], parameter: str, base: Setup) -> None:
    """The path names a number of the setup (given in its JSON or filled in by a default)."""
    parts = parameter.split(".")
    value = _lookup(setup_dict, parts)
    if value is _MISSING:
        # An optional field the JSON leaves out still has its default in the validated setup.
        value = _lookup(base.model_dump(mode="json"), parts)
    if value is _MISSING:
        known = _lookup(base.model_dump(mode="json"), parts[:-1])
        hint = ""
        if isinstance(known, dict):
            hint = f"; {'.'.join(parts[:-1]) or 'the setup'} has " + ", ".join(sorted(known))
        raise ParamError(("parameter",), f"{parameter!r} is not a field of this setup{hint}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        shown = (
            "an object"
            if isinstance(value, dict)
            else "a list"
            if isinstance(value, list)
            else repr(value)
        )
        raise ParamError(
            ("parameter",), f"{parameter!r} is not a number in this setup (got {shown})"
        )


def assign_parameter(setup_dict: dict[str, Any], parameter: str, value: float) -> None:
    """Write `value` at the dotted path of the setup JSON in place (missing objects created)."""
    parts = parameter.split(".")
    node = setup_dict
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def set_parameter(setup_dict: Mapping[str, Any], parameter: str, value: float) -> dict[str, Any]:
    """A deep copy of the setup JSON with `value` at the dotted path (missing objects created)."""
    out = copy.deepcopy(dict(setup_dict))
    assign_parameter(out, parameter, value)
    return out


def sweep_setups(
    setup_dict: Mapping[str, Any],
    parameter: str,
    values: Sequence[float],
    *,
    base_dir: str | Path | None = None,
) -> tuple[Setup, list[Setup]]:
    """The validated base setup and the setup of each value.

    Raises
    ------
    ParamError : `parameter` is not a numeric field of the setup, or `values[i]` makes the setup
        invalid (the message carries the setup's own error, naming the field and the bound).
    pydantic.ValidationError : the base setup itself is invalid.
    """
    base = parse_setup(dict(setup_dict), base_dir=base_dir)
    _check_numeric(setup_dict, parameter, base)
    setups = []
    for n, value in enumerate(values):
        try:
            setups.append(
                parse_setup(set_parameter(setup_dict, parameter, value), base_dir=base_dir)
            )
        except pydantic.ValidationError as exc:
            raise ParamError(
                ("values", n),
                f"({value:g}) makes the setup invalid: " + "; ".join(format_errors(exc)),
            ) from exc
    return base, setups


def sweep(
    setup_dict: Mapping[str, Any],
    parameter: str,
    values: Sequence[float],
    evaluate: Callable[[Vehicle, Progress], T],
    *,
    base_dir: str | Path | None = None,
    tyre_text: Callable[[str], str] | None = None,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> list[T]:
    """`evaluate(vehicle, progress)` of each value's vehicle, in the order of `values`.

    Every value's setup is validated before the first evaluation (`sweep_setups`); `progress`
    runs over the whole sweep, each evaluation getting its share.

    Raises
    ------
    ParamError : as `sweep_setups`, or `values[i]` whose vehicle cannot be built (a tyre file).
    """
    _, setups = sweep_setups(setup_dict, parameter, values, base_dir=base_dir)
    count = len(setups)
    out = []
    for n, (value, setup) in enumerate(zip(values, setups, strict=True)):
        check_cancelled(cancelled)
        try:
            vehicle = to_vehicle(setup, base_dir=base_dir, tyre_text=tyre_text)
        except SetupError as exc:
            raise ParamError(("values", n), f"({value:g}) cannot be used: {exc}") from exc

        def step(fraction: float, n: int = n) -> None:
            if progress is not None:
                progress((n + min(max(fraction, 0.0), 1.0)) / count)

        out.append(evaluate(vehicle, step))
    return out
