"""`cornerlab.caching.by_identity`: formed once per object, never confused by a reused id."""

from __future__ import annotations

import gc

import numpy as np

from cornerlab import caching


def test_formed_once_per_object_and_arguments() -> None:
    calls: list[tuple[int, float]] = []

    @caching.by_identity
    def total(values: np.ndarray, scale: float) -> float:
        calls.append((id(values), scale))
        return float(values.sum() * scale)

    a, b = np.ones(3), np.ones(3)  # equal values, distinct objects
    assert total(a, 2.0) == total(a, 2.0) == 6.0
    assert total(b, 2.0) == 6.0 and total(a, 3.0) == 9.0
    assert len(calls) == 3  # (a, 2), (b, 2), (a, 3): the repeat of (a, 2) was not formed again


def test_a_sequence_is_keyed_by_its_elements() -> None:
    made: list[int] = []

    @caching.by_identity
    def count(items: list[object]) -> int:
        made.append(1)
        return len(items)

    x, y = object(), object()
    assert count([x, y]) == count((x, y)) == 2  # a new list of the same objects hits
    assert count([y, x]) == 2
    assert len(made) == 2


def test_an_entry_keeps_its_object_so_its_id_is_not_reused() -> None:
    made: list[int] = []

    class Thing:
        pass

    @caching.by_identity
    def form(obj: Thing) -> int:
        made.append(1)
        return len(made)

    form(Thing())  # the caller keeps no reference
    gc.collect()
    # Were that object freed, the next Thing would likely take its id and hit its entry
    # without being formed: every new one must be formed.
    for _ in range(50):
        form(Thing())
    assert len(made) == 51


def test_the_cache_starts_again_at_its_limit() -> None:
    made: list[int] = []

    @caching.by_identity
    def ident(obj: object) -> int:
        made.append(1)
        return id(obj)

    keep = [object() for _ in range(caching.LIMIT + 1)]
    for obj in keep:
        ident(obj)
    ident(keep[-1])  # the last one, entered after the clear, is still there
    assert len(made) == caching.LIMIT + 1
    ident(keep[0])  # the first was dropped by the clear: formed again
    assert len(made) == caching.LIMIT + 2
