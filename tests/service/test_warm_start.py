"""The local worker pool is warm before the first job: its forkserver (which imports numpy,
scipy and the solver once for every worker) starts with the service, not with the first job."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any


def _children(pid: int) -> list[int]:
    tasks = Path(f"/proc/{pid}/task")
    out: list[int] = []
    for task in tasks.iterdir():
        text = (task / "children").read_text().split()
        out += [int(child) for child in text]
    return out


def _command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except FileNotFoundError:
        return ""


def test_forkserver_runs_before_any_job(service_factory: Any) -> None:
    service = service_factory()
    service.start()
    assert service.process is not None
    deadline = time.monotonic() + 15.0
    found = False
    while time.monotonic() < deadline and not found:
        found = any("forkserver" in _command_line(c) for c in _children(service.process.pid))
        time.sleep(0.2)
    assert found, "no forkserver process beside the idle service"
