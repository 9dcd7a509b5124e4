"""Array records: dataclasses whose fields are arrays over the same leading axes.

The solver's results and intermediate states (operating points, evaluations, loads, trims) are
such records; these helpers take, scatter, grow, join and reshape all of a record's arrays at
once. Nested records are handled recursively; a field that is not an array (a flag such as
`PointInputs.target_accel`) is carried over unchanged.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, Literal, TypeVar

import numpy as np

R = TypeVar("R")


_NAMES: dict[type, tuple[str, ...]] = {}


def _names(cls: type) -> tuple[str, ...]:
    """The field names of a record type (looked up once: the solver takes and scatters records
    thousands of times per solve)."""
    names = _NAMES.get(cls)
    if names is None:
        names = _NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


def _map(record: R, fn: Callable[[np.ndarray], np.ndarray]) -> R:
    values: dict[str, Any] = {}
    for name in _names(type(record)):
        v = getattr(record, name)
        if isinstance(v, np.ndarray):
            values[name] = fn(v)
        elif dataclasses.is_dataclass(v):
            values[name] = _map(v, fn)
        else:
            values[name] = v
    return type(record)(**values)


def take(record: R, index: Any) -> R:
    """The record with every array indexed by `index` on its leading axes."""
    return _map(record, lambda a: a[index])


def reshape(record: R, shape: tuple[int, ...], axes: int = 1) -> R:
    """The record with its first `axes` leading axes replaced by `shape`."""
    return _map(record, lambda a: a.reshape(shape + a.shape[axes:]))


def blank(template: R, size: int, *, fill: Literal["zeros", "nan"] = "zeros") -> R:
    """A record like `template` with `size` rows: zeros, or NaN in floating fields (and zeros
    elsewhere) with fill="nan"."""

    def grow(a: np.ndarray) -> np.ndarray:
        if fill == "nan" and a.dtype.kind == "f":
            return np.full((size, *a.shape[1:]), np.nan)
        return np.zeros((size, *a.shape[1:]), dtype=a.dtype)

    return _map(template, grow)


def scatter(target: R, index: Any, part: R) -> R:
    """A copy of `target` with the rows `index` replaced by those of `part`."""
    values: dict[str, Any] = {}
    for name in _names(type(target)):
        old, new = getattr(target, name), getattr(part, name)
        if isinstance(old, np.ndarray):
            merged = old.copy()
            merged[index] = new
            values[name] = merged
        elif dataclasses.is_dataclass(old):
            # A nested record that `part` lacks (an optional one, None there) is dropped.
            values[name] = scatter(old, index, new) if dataclasses.is_dataclass(new) else None
        else:
            values[name] = old
    return type(target)(**values)


def fill(target: R, index: Any, part: R, rows: Any = None) -> R:
    """Write the rows of `part` (its rows `rows`; all with None) into the rows `index` of
    `target`, in place: `scatter` without copying `target` (whose arrays must be its own).
    Returns `target`, or a copy of it without the nested records `part` lacks (None there)."""
    changes: dict[str, Any] = {}
    for name in _names(type(target)):
        old, new = getattr(target, name), getattr(part, name)
        if isinstance(old, np.ndarray):
            old[index] = new if rows is None else new[rows]
        elif dataclasses.is_dataclass(old):
            if not dataclasses.is_dataclass(new):
                changes[name] = None
            else:
                filled = fill(old, index, new, rows)
                if filled is not old:
                    changes[name] = filled
    return dataclasses.replace(target, **changes) if changes else target  # type: ignore[type-var]


def place(part: R, index: np.ndarray, size: int) -> R:
    """`part`'s rows placed at `index` of a record of `size` rows, NaN (floats) or zero
    elsewhere."""
    return scatter(blank(part, size, fill="nan"), index, part)


def _join(records: Sequence[R], fn: Callable[[list[np.ndarray]], np.ndarray]) -> R:
    first = records[0]
    values: dict[str, Any] = {}
    for f in dataclasses.fields(first):  # type: ignore[arg-type]
        v = getattr(first, f.name)
        if dataclasses.is_dataclass(v):
            values[f.name] = _join([getattr(r, f.name) for r in records], fn)
        elif isinstance(v, np.ndarray) or np.isscalar(v):
            values[f.name] = fn([np.asarray(getattr(r, f.name)) for r in records])
        else:
            values[f.name] = v
    return type(first)(**values)


def concat(records: Sequence[R]) -> R:
    """The records joined along their first axis."""
    return _join(records, lambda arrays: np.concatenate(arrays, axis=0))


def stack(records: Sequence[R]) -> R:
    """The records stacked along a new first axis."""
    return _join(records, lambda arrays: np.stack(arrays))
