"""Jobs: submit, poll, follow (server-sent events), cancel, fetch the result."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator, Callable, Coroutine, Sequence
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response, StreamingResponse
from fastapi.routing import APIRoute
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from cornerlab import kinds
from cornerlab.kinds import ParamError
from cornerlab.service import limits, store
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
from cornerlab.service.errors import (
    ConflictError,
    InvalidInputError,
    NotFoundError,
    TooManyRequestsError,
)
from cornerlab.service.events import JobState, TooManyStreams
from cornerlab.service.http import content_disposition
from cornerlab.service.models import TERMINAL_STATUSES, Job, Track
from cornerlab.service.routes.head import headers_only
from cornerlab.service.schemas import (
    BestSetupCreate,
    JobCreate,
    JobPublic,
    JobsPublic,
    JobStatus,
    ResultBody,
    SetupRevisionPublic,
)
from cornerlab.service.supervisor import job_state
from cornerlab.service.views import job_public, revision_public

_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "No such job."}}


def job_errors(errors: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """FastAPI's errors of a job body as the locations a client wrote: without the kind tag
    pydantic puts after `body`, and `params` problems worded like the command line's
    (`["body", "params", "beta_deg", "count"]`, `beta_deg.count must be an integer ...`)."""
    names = set(kinds.KIND_MODULES)
    out = []
    for error in errors:
        loc = list(error["loc"])
        kind = str(error["type"])
        if loc == ["body"] and kind in ("union_tag_invalid", "union_tag_not_found"):
            tag = (error.get("ctx") or {}).get("tag")
            msg = (
                "kind is required"
                if kind == "union_tag_not_found"
                else f"kind must be one of {', '.join(kinds.KIND_MODULES)} (got {tag!r})"
            )
            out.append({"loc": ["body", "kind"], "msg": msg, "type": kind})
            continue
        if len(loc) > 1 and loc[0] == "body" and loc[1] in names:
            del loc[1]
        if loc[:2] == ["body", "params"] and len(loc) > 2:
            out += ParamError.from_validation_errors([{**error, "loc": loc[2:]}]).detail(
                ("body", "params")
            )
            continue
        out.append({"loc": loc, "msg": error["msg"], "type": kind})
    return out


class JobRoute(APIRoute):
    """Routes whose validation errors are reported as `job_errors` words them."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def route(request: Request) -> Response:
            try:
                return await handler(request)
            except RequestValidationError as exc:
                raise InvalidInputError(job_errors(exc.errors())) from exc

        return route


router = APIRouter(prefix="/jobs", tags=["jobs"], route_class=JobRoute)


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
    """Queue a job on a setup revision; it is stored before it runs and survives restarts.

    `params` is the kind's parameters model (see the schemas `<Kind>JobCreate`); an unknown
    parameter name, a value out of its bounds or a grid over the service's point limit is a 422
    naming it, and a sweep's path and values are checked against the setup revision first."""
    job = body.job
    kind = kinds.get(job.kind)
    revision = store.get_revision(session, job.setup_id, job.revision)
    tracks = _lap_tracks(session, job.kind, job.params)
    work = limits.job_work(
        kind.name,
        job.params,
        track_length_m=tracks[0].length_m if tracks and job.kind == "lap" else None,
    )
    problem = limits.refusal(
        kind.name,
        work,
        max_grid_points=settings.max_grid_points,
        max_job_points=settings.max_job_points,
    )
    if problem is not None:
        raise InvalidInputError.single(("body", "params"), problem, "too_many_points")
    points = work.total
    if kind.check is not None:
        try:
            kind.check(job.params, revision.body)
        except ParamError as exc:
            raise InvalidInputError(exc.detail(("body", "params"))) from exc
    if job.kind == "lap" and tracks:
        _check_lap_files(job.params, revision.body, {t.sha256: t.text for t in tracks})
    job_id = supervisor.submit(
        setup_revision_id=revision.id,
        kind=kind.name,
        params=job.params.normalised(),
        grid_points=points,
        author=author_name(writer, None),
        token_name=writer,
    )
    return job_public(store.get_job(session, job_id))


def _lap_tracks(session: Session, kind: str, params: Any) -> list[Track]:
    """The stored files a lap job (or the lap of a study or an optimisation) names, track
    first, each known to the library; a 422 at the field that names an unknown one."""
    if kind in ("study", "optimise"):
        analysis = params.analysis
        loc = ("body", "params", "analysis", "params")
        return _stored(session, dict(analysis.params), loc) if analysis.kind == "lap" else []
    return _stored(session, params.model_dump(), ("body", "params")) if kind == "lap" else []


def _stored(session: Session, params: dict[str, Any], loc: tuple[str, ...]) -> list[Track]:
    found = []
    for field in ("track_sha256", "measured_sha256"):
        sha = params.get(field)
        if not isinstance(sha, str):
            continue
        try:
            found.append(store.get_track(session, sha))
        except NotFoundError as exc:
            raise InvalidInputError.single(
                (*loc, field),
                f"{field} names no stored track file ({sha}): upload it to POST /api/tracks",
            ) from exc
    return found


def _check_lap_files(params: Any, setup: dict[str, Any], texts: dict[str, str]) -> None:
    """The stored track and measured lap read with the job's options (closed or open, mesh,
    smoothing), as the job will read them."""
    from cornerlab.kinds.lap import TrackContext, load_track

    try:
        load_track(params, TrackContext(setup=setup, track_text=texts.__getitem__))
    except ParamError as exc:
        raise InvalidInputError(exc.detail(("body", "params"))) from exc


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


@router.post(
    "/{job_id}/best-setup",
    status_code=status.HTTP_201_CREATED,
    response_model=SetupRevisionPublic,
    responses={
        **_NOT_FOUND,
        409: {
            "description": "The job is not a done optimise job, its best changes no setup "
            "field (analysis parameters only), or the best setup is the latest revision's."
        },
    },
)
def store_best_setup(
    job_id: IdPath, body: BestSetupCreate, session: SessionDep, writer: WriterDep
) -> SetupRevisionPublic:
    """Store the best setup of a done optimisation as a new revision of the job's setup (on
    top of its latest revision, based on the revision the job ran on), its note saying how it
    was found: the result's `best.note` and the job id."""
    job = store.get_job(session, job_id)
    loc = ("path", "job_id")
    if job.kind != "optimise":
        raise ConflictError(f"job {job_id} is a {job.kind} job, not an optimise job", loc)
    if job.status != "done" or job.result is None:
        raise ConflictError(f"job {job_id} is {job.status}: only a done optimisation", loc)
    best = store.result_body(job.result).get("best") or {}
    if not isinstance(best.get("setup"), dict):
        raise ConflictError(
            f"job {job_id} has no best setup (it optimised analysis parameters only)", loc
        )
    found = f"{best.get('note') or 'cornerlab optimise'} (optimise job {job_id})"
    note = f"{body.note.strip()}; {found}" if body.note.strip() else found
    revision = job.setup_revision
    row, created = store.add_revision(
        session,
        revision.setup_id,
        best["setup"],
        author=author_name(writer, body.author),
        note=note,
        based_on=revision.revision,
    )
    if not created:
        raise ConflictError(
            f"the best setup of job {job_id} is revision {row.revision} of setup "
            f"{revision.setup_id} already: nothing stored",
            loc,
        )
    session.commit()
    return revision_public(row)


def _event_state(request: Request, job_id: int) -> JobState | None:
    with session_scope(request.app.state.sessions) as session:
        job = session.get(Job, job_id)
        return job_state(job) if job is not None else None


def _event(state: JobState) -> str:
    name = "end" if state["status"] in TERMINAL_STATUSES else "progress"
    return f"event: {name}\ndata: {json.dumps(state)}\n\n"


@router.get(
    "/{job_id}/events",
    responses={
        200: {"content": {"text/event-stream": {}}},
        **_NOT_FOUND,
        429: {"description": "The client already has as many event streams open as allowed."},
    },
    response_class=StreamingResponse,
)
async def job_events(
    job_id: IdPath, request: Request, settings: SettingsDep, supervisor: SupervisorDep
) -> Response:
    """Server-sent events: `progress` on every change, then one `end` with the final status,
    after which the stream closes (at once for a finished job). Changes are pushed by the job
    supervisor; a client may follow at most `CORNERLAB_MAX_EVENT_STREAMS_PER_CLIENT` jobs at
    once (429 beyond)."""
    client = request.client.host if request.client is not None else "unknown"
    try:
        # Subscribed before the state is read, so no change between the two is missed.
        subscription = supervisor.events.subscribe(job_id, client)
    except TooManyStreams as exc:
        raise TooManyRequestsError(str(exc)) from exc
    try:
        first = await run_in_threadpool(_event_state, request, job_id)
    except BaseException:
        supervisor.events.unsubscribe(subscription)
        raise
    if first is None:
        supervisor.events.unsubscribe(subscription)
        raise NotFoundError(f"job {job_id} not found")
    keepalive = settings.event_keepalive_s

    async def stream() -> AsyncIterator[str]:
        try:
            state: JobState | None = first
            last: JobState | None = None
            while True:
                if state is not None and state != last:
                    last = state
                    yield _event(state)
                    if state["status"] in TERMINAL_STATUSES:
                        return
                if subscription.closed:
                    return
                state = await subscription.next(keepalive)
                if state is None and not subscription.closed:
                    # A comment line: keeps proxies from timing the stream out, and finds
                    # clients that went away without closing.
                    yield ": keep-alive\n\n"
        finally:
            supervisor.events.unsubscribe(subscription)

    return StreamingResponse(
        stream(),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


def _revision_label(job: Job) -> str:
    revision = job.setup_revision
    return f"setup {revision.setup_id} revision {revision.revision}"


def result_response(job: Job, fmt: str) -> Response:
    """A finished job's result as JSON (the command line's bytes) or CSV."""
    # A cancelled study or optimisation has the partial result it stored (`"cancelled": true`).
    if job.status not in ("done", "cancelled") or job.result is None:
        raise ConflictError(f"job {job.id} has no result (status {job.status})")
    name = f"{job.kind}-job{job.id}"
    if fmt == "csv":
        return Response(
            kinds.result_to_csv(
                store.result_body(job.result),
                metadata={"job": job.id, "setup_revision": _revision_label(job)},
            ),
            media_type="text/csv",
            headers={"Content-Disposition": content_disposition("attachment", f"{name}.csv")},
        )
    return Response(
        store.result_bytes(job.result),
        media_type="application/json",
        headers={"Content-Disposition": content_disposition("inline", f"{name}.json")},
    )


RESULT_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "model": ResultBody,
        "description": "The result JSON, or with `?format=csv` its rows as CSV.",
        "content": {"text/csv": {"schema": {"type": "string"}}},
    },
    404: {"description": "No such job."},
    409: {"description": "The job has not finished, or ended without a result."},
}


@router.get("/{job_id}/result", responses=RESULT_RESPONSES, response_class=Response)
def get_result(
    job_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The result JSON of SPEC §7 (the same body the command line writes), or `?format=csv`.
    A cancelled study or optimisation answers the samples it finished (`"cancelled": true`)."""
    return result_response(store.get_job(session, job_id), format)


@router.head("/{job_id}/result", responses=RESULT_RESPONSES, response_class=Response)
def head_result(
    job_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The headers of `GET /api/jobs/{id}/result` (type, length, file name) without the body."""
    return headers_only(result_response(store.get_job(session, job_id), format))
