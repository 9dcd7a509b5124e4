"""What a worker runs: plain picklable data in, the result JSON (compressed) out.

Workers never touch the database. A job payload carries the setup body, the text of every tyre
file it references (by sha256) and the normalised parameters; the worker rebuilds the Vehicle
exactly as the command line does and runs the same kind (`cornerlab.kinds.run`), so a REST
result equals the command line's for the same input. The result is converted, serialised and
compressed once, in the worker (`cornerlab.results.pack`); the supervisor stores those bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cornerlab import results

ProgressCallback = Callable[[float], None]
CancelledCallback = Callable[[], bool]
JobFunction = Callable[[dict[str, Any], ProgressCallback, CancelledCallback], dict[str, Any]]
"""A job: payload, progress and cancel check in, the result JSON (plain values) out."""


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
    """Run one job: the payload's kind on its setup (`cornerlab.kinds.run`); the result JSON as
    plain values, converted from the kind's arrays once (`cornerlab.results.to_jsonable`)."""
    from cornerlab import kinds
    from cornerlab.progress import JobCancelled as Stopped

    tyres: dict[str, str] = payload["tyres"]

    def tyre_text(sha256: str) -> str:
        return tyres[sha256.lower()]

    context = kinds.RunContext(
        setup=payload["setup"],
        tyre_text=tyre_text,
        setup_name=payload["setup_name"],
        setup_sha256=payload["setup_sha256"],
        progress=progress,
        cancelled=cancelled,
    )
    try:
        result = kinds.run(payload["kind"], context, payload["params"])
    except Stopped as exc:
        raise JobCancelled(str(exc)) from exc
    plain: dict[str, Any] = results.to_jsonable(result)
    return plain


def result_json(result: dict[str, Any]) -> str:
    """The result as the command line writes it (`cornerlab.results.dumps`)."""
    return results.dumps(result)


def run_and_package(
    job_function: JobFunction,
    payload: dict[str, Any],
    progress: ProgressCallback,
    cancelled: CancelledCallback,
) -> JobOutput:
    """Run `job_function` and serialise and compress its result once (in the worker, off the
    supervisor's CPU); the supervisor stores the bytes as they are."""
    packed = results.pack(job_function(payload, progress, cancelled))
    return JobOutput(
        body_zlib=packed.compressed,
        size_bytes=len(packed.text),
        kind=packed.kind or str(payload["kind"]),
        solver_version=packed.solver_version,
        metrics=packed.metrics,
    )
