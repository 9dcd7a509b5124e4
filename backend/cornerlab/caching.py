"""Values formed once per object: the vehicle's constants, the table sets of a setup's tables.

The solver asks for them on every evaluation, with the same objects, so they are kept by the
objects' identity (frozen dataclasses holding arrays are not hashable). Each entry keeps its
objects alive, so an id is never reused while its entry lives; at `LIMIT` entries (a sweep or
study builds a vehicle per setup in one process) a cache starts again.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Hashable
from typing import Any, ParamSpec, TypeVar

P = ParamSpec("P")
V = TypeVar("V")

LIMIT = 256
"""Entries each cache keeps before it starts again."""

__all__ = ["LIMIT", "by_identity"]


def by_identity(fn: Callable[P, V]) -> Callable[P, V]:
    """`fn` formed once per first argument (an object, or a tuple or list of objects, by
    identity) and the other arguments (hashable, by value)."""
    entries: dict[Hashable, tuple[Any, V]] = {}

    @functools.wraps(fn)
    def cached(*args: P.args, **kwargs: P.kwargs) -> V:
        first = args[0]
        kept = tuple(first) if isinstance(first, tuple | list) else first
        ident = tuple(map(id, kept)) if isinstance(kept, tuple) else id(kept)
        key = (ident, args[1:], tuple(sorted(kwargs.items())))
        hit = entries.get(key)
        if hit is not None:
            return hit[1]
        if len(entries) >= LIMIT:
            entries.clear()
        value = fn(*args, **kwargs)
        entries[key] = (kept, value)
        return value

    return cached
