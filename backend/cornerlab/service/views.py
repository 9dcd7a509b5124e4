"""Database rows to response bodies."""

from __future__ import annotations

from cornerlab.service.models import Job, Result, Setup, SetupRevision, Track, Tyre
from cornerlab.service.schemas import (
    JobPublic,
    ResultPublic,
    SetupPublic,
    SetupRevisionPublic,
    SetupRevisionSummary,
    SetupSummary,
    TrackPublic,
    TyrePublic,
)
from cornerlab.service.store import revision_tyres


def revision_summary(row: SetupRevision) -> SetupRevisionSummary:
    return SetupRevisionSummary(
        setup_id=row.setup_id,
        revision=row.revision,
        parent_revision=row.parent_revision,
        based_on_revision=row.based_on_revision,
        author=row.author,
        note=row.note,
        created_at=row.created_at,
        name=row.name,
        sha256=row.sha256,
        tyre_sha256=revision_tyres(row),
    )


def revision_public(row: SetupRevision) -> SetupRevisionPublic:
    return SetupRevisionPublic(**revision_summary(row).model_dump(), setup=row.body)


def setup_summary(row: Setup, latest: SetupRevision | None = None) -> SetupSummary:
    body = latest.body if latest is not None else {}
    notes = body.get("notes") if isinstance(body, dict) else None
    return SetupSummary(
        id=row.id,
        name=row.name,
        author=row.author,
        created_at=row.created_at,
        archived=row.archived,
        archived_at=row.archived_at,
        revision=row.latest_revision,
        car=row.car,
        event=row.event,
        session=row.session_name,
        tags=list(row.tags or []),
        source_setup_id=row.source_setup_id,
        source_revision=row.source_revision,
        latest_author=latest.author if latest is not None else None,
        latest_note=latest.note if latest is not None else None,
        latest_created_at=latest.created_at if latest is not None else None,
        notes=notes if isinstance(notes, str) else "",
    )


def setup_public(row: Setup, latest: SetupRevision) -> SetupPublic:
    return SetupPublic(**setup_summary(row, latest).model_dump(), latest=revision_public(latest))


def tyre_public(row: Tyre) -> TyrePublic:
    return TyrePublic(
        sha256=row.sha256,
        filename=row.filename,
        size_bytes=row.size_bytes,
        fittyp=row.fittyp,
        author=row.author,
        created_at=row.created_at,
    )


def track_public(row: Track) -> TrackPublic:
    return TrackPublic(
        sha256=row.sha256,
        filename=row.filename,
        name=row.name,
        form=row.form,
        length_m=row.length_m,
        closed=row.closed,
        corners=row.corners,
        tightest_radius_m=row.tightest_radius_m,
        size_bytes=row.size_bytes,
        author=row.author,
        created_at=row.created_at,
    )


def result_public(row: Result) -> ResultPublic:
    revision = row.setup_revision
    return ResultPublic(
        id=row.id,
        job_id=row.job_id,
        kind=row.kind,
        setup_id=revision.setup_id,
        revision=revision.revision,
        setup_sha256=revision.sha256,
        solver_version=row.solver_version,
        tyre_sha256=list(row.tyre_sha256),
        track_sha256=row.track_sha256,
        params=row.params,
        metrics=row.metrics,
        size_bytes=row.size_bytes,
        stored_bytes=row.stored_bytes,
        created_at=row.created_at,
    )


def job_public(row: Job) -> JobPublic:
    revision = row.setup_revision
    return JobPublic(
        id=row.id,
        status=row.status,
        progress=row.progress,
        error=row.error,
        runner=row.runner,
        kind=row.kind,
        setup_id=revision.setup_id,
        revision=revision.revision,
        params=row.params,
        grid_points=row.grid_points,
        author=row.author,
        token_name=row.token_name,
        attempts=row.attempts,
        created_at=row.created_at,
        started_at=row.started_at,
        finished_at=row.finished_at,
        result=result_public(row.result) if row.result is not None else None,
    )
