"""Jobs: submit, poll, follow (server-sent events), cancel, fetch the result."""

from __future__ import annotations

import asyncio
import json
import re
from collections.abc import AsyncIterator
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, status
from fastapi.responses import Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

from cornerlab.service import store
from cornerlab.service.db import session_scope
from cornerlab.service.deps import (
    IdPath,
    IdQuery,
    PagingDep,
    SessionDep,
    SettingsDep,
    SupervisorDep,
    WriterDep,
    author_name,
)
from cornerlab.service.errors import ConflictError, InvalidInputError, NotFoundError
from cornerlab.service.models import TERMINAL_STATUSES, Job
from cornerlab.service.routes.head import headers_only
from cornerlab.service.schemas import JobCreate, JobPublic, JobsPublic, JobStatus
from cornerlab.service.views import job_public

router = APIRouter(prefix="/jobs", tags=["jobs"])

_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "No such job."}}


def _param_error(exc: Exception) -> InvalidInputError:
    """A 422 whose location is the parameter's path under `body.params`."""
    field = str(getattr(exc, "field", "") or "")
    loc: list[str | int] = ["body", "params"]
    for part in (p for p in field.split(".") if p):
        # `values[2]` is the item 2 of `values`, as FastAPI writes list locations.
        match = re.fullmatch(r"(.+)\[(\d+)\]", part)
        loc += [match[1], int(match[2])] if match else [part]
    return InvalidInputError([{"loc": loc, "msg": str(exc), "type": "value_error"}])


def _check_sweep_setups(setup: dict[str, Any], params: dict[str, Any]) -> None:
    """A sweep's path must be a number of this setup and every value must keep it valid."""
    from cornerlab import compute
    from cornerlab.sweep import sweep_setups

    try:
        sweep_setups(setup, params)
    except compute.ParamError as exc:
        raise _param_error(exc) from exc


def _checked_params(kind: str, params: dict[str, object], max_points: int) -> tuple[dict, int]:
    from cornerlab import compute

    if kind not in compute.KINDS:
        raise InvalidInputError.single(
            ("body", "kind"), f"kind must be one of {', '.join(compute.KINDS)} (got {kind!r})"
        )
    try:
        normalised = compute.check_params(kind, params)
    except compute.ParamError as exc:
        raise _param_error(exc) from exc
    points = int(compute.grid_points(kind, normalised))
    if points > max_points:
        raise InvalidInputError.single(
            ("body", "params"),
            f"the job asks for {points} grid points; at most {max_points} are allowed per job",
            "too_many_points",
        )
    return normalised, points


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobPublic,
    responses={
        404: {"description": "No such setup or revision."},
        422: {"description": "Bad kind or parameters, or more grid points than allowed."},
    },
)
def submit_job(
    body: JobCreate,
    session: SessionDep,
    supervisor: SupervisorDep,
    settings: SettingsDep,
    writer: WriterDep,
) -> JobPublic:
    """Queue a job on a setup revision; it is stored before it runs and survives restarts."""
    revision = store.get_revision(session, body.setup_id, body.revision)
    params, points = _checked_params(body.kind, body.params, settings.max_grid_points)
    if body.kind == "sweep":
        _check_sweep_setups(revision.body, params)
    job_id = supervisor.submit(
        setup_revision_id=revision.id,
        kind=body.kind,
        params=params,
        grid_points=points,
        author=author_name(writer, None),
    )
    return job_public(store.get_job(session, job_id))


@router.get("", response_model=JobsPublic)
def list_jobs(
    session: SessionDep,
    paging: PagingDep,
    setup_id: IdQuery = None,
    status_: Annotated[JobStatus | None, Query(alias="status")] = None,
) -> JobsPublic:
    """Jobs newest first, optionally of one setup or in one status, one page at a time."""
    rows, total = store.list_jobs(
        session, setup_id=setup_id, status=status_, limit=paging.limit, offset=paging.offset
    )
    return JobsPublic(data=[job_public(r) for r in rows], total=total)


@router.get("/{job_id}", response_model=JobPublic, responses=_NOT_FOUND)
def get_job(job_id: IdPath, session: SessionDep) -> JobPublic:
    """A job's status, progress (0..1), error and, when done, its result's provenance."""
    return job_public(store.get_job(session, job_id))


@router.post(
    "/{job_id}/cancel",
    response_model=JobPublic,
    responses={**_NOT_FOUND, 409: {"description": "The job has already finished."}},
)
def cancel_job(
    job_id: IdPath, session: SessionDep, supervisor: SupervisorDep, writer: WriterDep
) -> JobPublic:
    """Cancel a queued job, or ask a running one to stop."""
    supervisor.cancel(job_id)
    return job_public(store.get_job(session, job_id))


def _event_state(request: Request, job_id: int) -> dict[str, object] | None:
    with session_scope(request.app.state.sessions) as session:
        job = session.get(Job, job_id)
        if job is None:
            return None
        return {"id": job.id, "status": job.status, "progress": job.progress, "error": job.error}


@router.get(
    "/{job_id}/events",
    responses={200: {"content": {"text/event-stream": {}}}, **_NOT_FOUND},
    response_class=StreamingResponse,
)
def job_events(job_id: IdPath, request: Request, settings: SettingsDep) -> Response:
    """Server-sent events: `progress` on every change, then one `end` with the final status."""
    # Each poll opens its own short session: a stream must not hold a transaction open.
    if _event_state(request, job_id) is None:
        raise NotFoundError(f"job {job_id} not found")
    interval = settings.poll_interval_s

    async def stream() -> AsyncIterator[str]:
        last: dict[str, object] | None = None
        while True:
            state = await run_in_threadpool(_event_state, request, job_id)
            if state is None:
                return
            if state != last:
                last = state
                final = state["status"] in TERMINAL_STATUSES
                yield f"event: {'end' if final else 'progress'}\ndata: {json.dumps(state)}\n\n"
                if final:
                    return
            if await request.is_disconnected():
                return
            await asyncio.sleep(interval)

    return StreamingResponse(
        stream(),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


def result_response(job: Job, fmt: str) -> Response:
    """A finished job's result as JSON (the command line's bytes) or CSV."""
    if job.status != "done" or job.result is None:
        raise ConflictError(f"job {job.id} has no result (status {job.status})")
    name = f"{job.kind}-job{job.id}"
    if fmt == "csv":
        from cornerlab import compute

        return Response(
            compute.result_to_csv(store.result_body(job.result)),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{name}.csv"'},
        )
    return Response(
        store.result_bytes(job.result),
        media_type="application/json",
        headers={"Content-Disposition": f'inline; filename="{name}.json"'},
    )


RESULT_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {"content": {"application/json": {}, "text/csv": {}}},
    404: {"description": "No such job."},
    409: {"description": "The job has not finished."},
}


@router.get("/{job_id}/result", responses=RESULT_RESPONSES, response_class=Response)
def get_result(
    job_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The result JSON of SPEC §7 (the same body the command line writes), or `?format=csv`."""
    return result_response(store.get_job(session, job_id), format)


@router.head("/{job_id}/result", responses=RESULT_RESPONSES, response_class=Response)
def head_result(
    job_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The headers of `GET /api/jobs/{id}/result` (type, length, file name) without the body."""
    return headers_only(result_response(store.get_job(session, job_id), format))
