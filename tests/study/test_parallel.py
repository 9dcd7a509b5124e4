"""Executors: every task once, results by index, cancel keeps what finished."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import distributed
import pytest

from cornerlab import parallel
from cornerlab.parallel import (
    DaskExecutor,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)


def square(x: int) -> int:
    return x * x


def slow_square(x: int) -> int:
    time.sleep(0.05)
    return x * x


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as local:
        yield local


def test_serial_maps_in_order_and_stops_on_cancel() -> None:
    executor = SerialExecutor()
    assert list(executor.map(square, [1, 2, 3])) == [(0, 1), (1, 4), (2, 9)]
    seen: list[int] = []

    def cancelled() -> bool:
        return len(seen) >= 2

    for _index, value in executor.map(square, list(range(10)), cancelled=cancelled):
        seen.append(value)
    # Polled before each task: two finished tasks, then nothing more.
    assert seen == [0, 1]


def test_process_pool_runs_every_task_once() -> None:
    with ProcessExecutor(2) as executor:
        assert executor.name == "local" and executor.workers == 2
        found = dict(executor.map(square, list(range(12))))
        assert found == {i: i * i for i in range(12)}
        # Cancelled from the start: nothing is yielded, and the pool stays usable.
        assert list(executor.map(square, [1, 2], cancelled=lambda: True)) == []
        assert dict(executor.map(square, [5])) == {0: 25}


def test_process_pool_cancel_keeps_the_finished_tasks() -> None:
    with ProcessExecutor(2) as executor:
        got: dict[int, int] = {}
        for index, value in executor.map(
            slow_square, list(range(40)), cancelled=lambda: len(got) >= 3
        ):
            got[index] = value
        # At most the tasks in flight when the cancel was seen (2 per worker) on top.
        assert 3 <= len(got) < 3 + 2 * 2 + 1
        assert all(value == index * index for index, value in got.items())


def test_dask_executor_on_a_local_cluster(cluster: Any) -> None:
    with distributed.Client(cluster) as client:
        executor = DaskExecutor(client)
        assert executor.name == "dask" and executor.workers == 2
        assert dict(executor.map(square, list(range(7)))) == {i: i * i for i in range(7)}
        got: dict[int, int] = {}
        for index, value in executor.map(
            slow_square, list(range(30)), cancelled=lambda: len(got) >= 2
        ):
            got[index] = value
        assert 2 <= len(got) < 30
        executor.close()  # a given client stays open
        assert client.status == "running"


def test_make_executor_picks_dask_serial_or_pool(
    cluster: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(parallel.DASK_SCHEDULER_ENV, raising=False)
    assert isinstance(make_executor(1), SerialExecutor)
    pool = make_executor(2)
    try:
        assert isinstance(pool, ProcessExecutor)
    finally:
        pool.close()
    monkeypatch.setenv(parallel.DASK_SCHEDULER_ENV, cluster.scheduler_address)
    dask = make_executor(2)
    try:
        assert isinstance(dask, DaskExecutor)
    finally:
        dask.close()
    monkeypatch.delenv(parallel.DASK_SCHEDULER_ENV)

    class Daemon:
        daemon = True

    # The service's job workers are daemonic: they may not start a pool of their own.
    monkeypatch.setattr(parallel.multiprocessing, "current_process", lambda: Daemon())
    assert isinstance(make_executor(4), SerialExecutor)
