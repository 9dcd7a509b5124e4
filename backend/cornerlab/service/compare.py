"""Comparison of results: metric deltas relative to the first, and setup parameter diffs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested JSON value as `{"dotted.path": leaf}`; list items get their index as a key."""
    if isinstance(value, dict):
        items: dict[str, Any] = {}
        for key, inner in value.items():
            items.update(flatten(inner, f"{prefix}.{key}" if prefix else str(key)))
        return items
    if isinstance(value, list) and value and any(isinstance(v, dict | list) for v in value):
        items = {}
        for index, inner in enumerate(value):
            items.update(flatten(inner, f"{prefix}.{index}" if prefix else str(index)))
        return items
    return {prefix: value}


def parameter_diff(bodies: Sequence[dict[str, Any]]) -> dict[str, list[Any]]:
    """Dotted path -> the value in each body, for every path whose values are not all equal.

    A path missing from a body shows as None there.
    """
    flat = [flatten(body) for body in bodies]
    paths = sorted(set().union(*(f.keys() for f in flat))) if flat else []
    diff: dict[str, list[Any]] = {}
    for path in paths:
        values = [f.get(path) for f in flat]
        if any(v != values[0] for v in values[1:]):
            diff[path] = values
    return diff


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def metric_deltas(metrics: Sequence[dict[str, Any]]) -> dict[str, dict[str, list[Any]]]:
    """Metric name -> `{"values": [...], "deltas": [...]}` with deltas relative to the first.

    A delta is None where either value is missing or not a finite number.
    """
    flat = [flatten(m) for m in metrics]
    names: list[str] = []
    for f in flat:
        names += [name for name in f if name not in names]
    table: dict[str, dict[str, list[Any]]] = {}
    for name in names:
        values = [f.get(name) for f in flat]
        first = _number(values[0])
        deltas: list[Any] = []
        for value in values:
            number = _number(value)
            deltas.append(None if first is None or number is None else number - first)
        table[name] = {"values": values, "deltas": deltas}
    return table
