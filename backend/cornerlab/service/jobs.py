"""What a worker runs: plain picklable data in, the result JSON (compressed) out.

Workers never touch the database. A job payload carries the setup body, the text of every tyre
file it references (by sha256) and the normalised parameters; the worker rebuilds the Vehicle
exactly as the command line does and calls the same `cornerlab.compute.run`, so a REST result
equals the command line's for the same input.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cornerlab.cli.common import to_jsonable

ProgressCallback = Callable[[float], None]
CancelledCallback = Callable[[], bool]
JobFunction = Callable[[dict[str, Any], ProgressCallback, CancelledCallback], dict[str, Any]]


class JobCancelled(Exception):
    """Raised by a job function that stopped because it was asked to."""


@dataclass(frozen=True)
class JobOutput:
    """A finished job's result: compressed JSON plus what the database indexes."""

    body_zlib: bytes
    size_bytes: int
    kind: str
    solver_version: str
    metrics: dict[str, Any]


def execute(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    """Run one job: rebuild the vehicle from the payload and call `cornerlab.compute.run`
    (`compute.run_sweep` with the setup body for a sweep)."""
    from cornerlab import compute
    from cornerlab.setup import parse_setup, to_vehicle

    tyres: dict[str, str] = payload["tyres"]

    def tyre_text(sha256: str) -> str:
        return tyres[sha256.lower()]

    result: dict[str, Any]
    try:
        if payload["kind"] == "sweep":
            # A sweep rebuilds the vehicle for every value from the setup body.
            result = compute.run_sweep(
                payload["setup"],
                payload["params"],
                tyre_text=tyre_text,
                setup_name=payload["setup_name"],
                setup_sha256=payload["setup_sha256"],
                progress=progress,
                cancelled=cancelled,
            )
        else:
            vehicle = to_vehicle(parse_setup(payload["setup"]), tyre_text=tyre_text)
            result = compute.run(
                payload["kind"],
                vehicle,
                payload["params"],
                setup_name=payload["setup_name"],
                setup_sha256=payload["setup_sha256"],
                progress=progress,
                cancelled=cancelled,
            )
    except compute.JobCancelled as exc:
        raise JobCancelled(str(exc)) from exc
    return result


def result_json(result: dict[str, Any]) -> str:
    """The result as the command line writes it (`cornerlab.cli.common.write_json`)."""
    return json.dumps(to_jsonable(result), allow_nan=False)


def run_and_package(
    job_function: JobFunction,
    payload: dict[str, Any],
    progress: ProgressCallback,
    cancelled: CancelledCallback,
) -> JobOutput:
    """Run `job_function` and compress its result (in the worker, off the supervisor's CPU)."""
    result = job_function(payload, progress, cancelled)
    text = result_json(result).encode("utf-8")
    metrics = to_jsonable(result.get("metrics") or {})
    return JobOutput(
        body_zlib=zlib.compress(text, 6),
        size_bytes=len(text),
        kind=str(result.get("kind", payload["kind"])),
        solver_version=str(result.get("solver_version", "")),
        metrics=metrics if isinstance(metrics, dict) else {},
    )
