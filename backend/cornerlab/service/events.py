"""Job state pushed from the supervisor to the server-sent-event streams that follow the job.

The supervisor is the only writer of jobs, so it knows every change as it makes it: it
`publish`es the new state, and each stream of that job wakes up with it. A stream reads the
database once, when it starts; an idle stream costs nothing until its job changes (before, each
stream polled the database every 0.2 s). Each subscriber keeps only the newest state (a slow
client skips intermediate progress, never the end). A client may hold at most
`max_per_client` streams at once, and `close` ends every stream when the service stops.
"""

from __future__ import annotations

import asyncio
import threading
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

JobState = dict[str, Any]
"""`{"id", "status", "progress", "error"}`, the `data` of a stream's events."""


class TooManyStreams(Exception):
    """A client asked for more concurrent streams than allowed."""


@dataclass(eq=False)
class Subscription:
    """One stream's mailbox: the newest state of its job, and an event that says it changed."""

    job_id: int
    client: str
    loop: asyncio.AbstractEventLoop
    changed: asyncio.Event = field(default_factory=asyncio.Event)
    latest: JobState | None = None
    closed: bool = False

    def _deliver(self, state: JobState | None) -> None:
        # Runs in the stream's event loop (call_soon_threadsafe).
        if state is None:
            self.closed = True
        else:
            self.latest = state
        self.changed.set()

    async def next(self, timeout: float) -> JobState | None:
        """The newest state once it changes; None after `timeout` [s] without a change or when
        the service closes (see `closed`)."""
        try:
            await asyncio.wait_for(self.changed.wait(), timeout)
        except TimeoutError:
            return None
        self.changed.clear()
        state, self.latest = self.latest, None
        return state


class JobEvents:
    """Subscriptions of streams to jobs, filled by the supervisor's thread."""

    def __init__(self, max_per_client: int = 8) -> None:
        self.max_per_client = max_per_client
        self._lock = threading.Lock()
        self._by_job: dict[int, set[Subscription]] = {}
        self._per_client: Counter[str] = Counter()
        self._closed = False

    def subscribe(self, job_id: int, client: str) -> Subscription:
        """A mailbox for `job_id` in the running event loop; raises `TooManyStreams`."""
        subscription = Subscription(job_id, client, asyncio.get_running_loop())
        with self._lock:
            if self._per_client[client] >= self.max_per_client:
                raise TooManyStreams(
                    f"{client} already follows {self._per_client[client]} jobs; at most "
                    f"{self.max_per_client} event streams are allowed per client"
                )
            self._per_client[client] += 1
            self._by_job.setdefault(job_id, set()).add(subscription)
            if self._closed:
                subscription.closed = True
        return subscription

    def unsubscribe(self, subscription: Subscription) -> None:
        with self._lock:
            subscribers = self._by_job.get(subscription.job_id)
            if subscribers is None or subscription not in subscribers:
                return
            subscribers.discard(subscription)
            if not subscribers:
                del self._by_job[subscription.job_id]
            self._per_client[subscription.client] -= 1
            if self._per_client[subscription.client] <= 0:
                del self._per_client[subscription.client]

    def streams(self, job_id: int | None = None) -> int:
        """Open streams (of one job, or of all)."""
        with self._lock:
            if job_id is not None:
                return len(self._by_job.get(job_id, ()))
            return sum(len(s) for s in self._by_job.values())

    def publish(self, state: JobState) -> None:
        """Hand a job's new state to every stream of that job (from any thread)."""
        with self._lock:
            subscribers = list(self._by_job.get(int(state["id"]), ()))
        for subscription in subscribers:
            _call_in_loop(subscription, dict(state))

    def close(self) -> None:
        """End every stream (the service is stopping) and refuse none later: they end at once."""
        with self._lock:
            self._closed = True
            subscribers = [s for group in self._by_job.values() for s in group]
        for subscription in subscribers:
            _call_in_loop(subscription, None)


def _call_in_loop(subscription: Subscription, state: JobState | None) -> None:
    try:
        subscription.loop.call_soon_threadsafe(subscription._deliver, state)
    except RuntimeError:
        # The stream's loop has closed: the stream is gone with it.
        pass
