"""Job functions that drive the supervisor through every path (tests only, no physics).

They are module-level so worker processes can import them by name.
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any

from cornerlab.service.jobs import CancelledCallback, JobCancelled, ProgressCallback


def counting(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    """`params.steps` steps of `params.step_s` seconds, reporting progress after each."""
    steps = int(payload["params"].get("steps", 5))
    step_s = float(payload["params"].get("step_s", 0.05))
    for i in range(steps):
        if cancelled():
            raise JobCancelled()
        time.sleep(step_s)
        progress((i + 1) / steps)
    return {
        "kind": payload["kind"],
        "solver_version": "test",
        "setup": {"name": payload["setup_name"], "sha256": payload["setup_sha256"]},
        "metrics": {"steps": steps, "pid": os.getpid()},
    }


def crashing(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    """Dies like a segfaulting extension would: SIGKILL to itself, no word to the parent."""
    if payload["params"].get("crash"):
        progress(0.5)
        time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGKILL)
    return counting(payload, progress, cancelled)


def raising(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    raise ValueError("the test job failed on purpose")


def stubborn(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    """Never looks at `cancelled` (a long numerical kernel): only a kill stops it."""
    time.sleep(60)
    return counting(payload, progress, cancelled)
