"""Progress reporting and cancellation shared by long computations."""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[float], None]
"""Called with the finished fraction in [0, 1]."""
Cancelled = Callable[[], bool]
"""Polled between chunks of work; True stops the computation."""


class JobCancelled(Exception):
    """A computation stopped because `cancelled()` returned True."""


def check_cancelled(cancelled: Cancelled | None) -> None:
    if cancelled is not None and cancelled():
        raise JobCancelled()
