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
from cornerlab.kinds.lap import TrackContext
from cornerlab.parallel import Executor, make_executor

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
    cancelled: bool = False
    """A study or optimisation stopped by a cancel: the body is its partial result."""


class JobContext(TrackContext):
    """A job's run context: the track library's files (`track_text`) and where a study's or an
    optimisation's samples run (`executor_factory`, read by `kinds.study.executor_for`)."""

    def __init__(self, *, executor_factory: Callable[[], Executor], **options: Any) -> None:
        super().__init__(**options)
        self.executor_factory = executor_factory


def execute(
    payload: dict[str, Any], progress: ProgressCallback, cancelled: CancelledCallback
) -> dict[str, Any]:
    """Run one job: the payload's kind on its setup (`cornerlab.kinds.run`); the result JSON as
    plain values, converted from the kind's arrays once (`cornerlab.results.to_jsonable`)."""
    from cornerlab import kinds
    from cornerlab.progress import JobCancelled as Stopped

    tyres: dict[str, str] = payload["tyres"]
    tracks: dict[str, str] = payload.get("tracks") or {}
    pool_workers = int(payload.get("pool_workers") or 1)

    def tyre_text(sha256: str) -> str:
        return tyres[sha256.lower()]

    def track_text(sha256: str) -> str:
        return tracks[sha256.lower()]  # KeyError is a LookupError: the kind names the field

    def executor_factory() -> Executor:
        # The slots the runner gave this job (a local pool of them), or the Dask cluster the
        # job runs on (make_executor secedes from the worker's pool and submits there).
        return make_executor(pool_workers)

    context = JobContext(
        executor_factory=executor_factory,
        setup=payload["setup"],
        tyre_text=tyre_text,
        track_text=track_text,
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
    body = job_function(payload, progress, cancelled)
    packed = results.pack(body)
    return JobOutput(
        body_zlib=packed.compressed,
        size_bytes=len(packed.text),
        kind=packed.kind or str(payload["kind"]),
        solver_version=packed.solver_version,
        metrics=packed.metrics,
        cancelled=bool(body.get("cancelled") is True),
    )
