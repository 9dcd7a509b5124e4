"""`GET /api/compare?jobs=1,2,3[&reference=2]`: conditions, warnings, deltas, setup diff."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from cornerlab.service import store
from cornerlab.service.compare import (
    JobConditions,
    condition_warnings,
    lap_conditions,
    metric_table,
    parameter_diff,
)
from cornerlab.service.deps import MAX_ID, SessionDep
from cornerlab.service.errors import ConflictError, InvalidInputError
from cornerlab.service.schemas import (
    CompareJob,
    ComparePublic,
    CompareWarning,
    MetricComparison,
)

router = APIRouter(tags=["compare"])


def _job_ids(text: str) -> list[int]:
    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError as exc:
        raise InvalidInputError.single(
            ("query", "jobs"), f"jobs must be comma-separated job ids (got {text!r})"
        ) from exc
    if any(not 1 <= i <= MAX_ID for i in ids):
        raise InvalidInputError.single(
            ("query", "jobs"), f"job ids must be within [1, {MAX_ID}] (got {text!r})"
        )
    if len(ids) < 2 or len(ids) > 50:
        raise InvalidInputError.single(
            ("query", "jobs"), f"compare takes 2 to 50 job ids (got {len(ids)})"
        )
    return ids


@router.get(
    "/compare",
    response_model=ComparePublic,
    responses={
        404: {"description": "A job id names nothing."},
        409: {"description": "A job has no result yet."},
        422: {"description": "Bad job list or reference."},
    },
)
def compare(
    session: SessionDep,
    jobs: Annotated[str, Query(description="Comma-separated job ids.")],
    reference: Annotated[
        int | None,
        Query(
            ge=1,
            le=MAX_ID,
            description="The job the deltas are taken against (default: the first).",
        ),
    ] = None,
) -> ComparePublic:
    """Compare finished jobs: their conditions (with a warning for each that differs), their
    metrics against a reference job, and their setups' differences."""
    ids = _job_ids(jobs)
    if reference is not None and reference not in ids:
        raise InvalidInputError.single(
            ("query", "reference"), f"reference must be one of the jobs {ids} (got {reference})"
        )
    rows = [store.get_job(session, job_id) for job_id in ids]
    for row in rows:
        if row.status != "done" or row.result is None:
            raise ConflictError(f"job {row.id} has no result (status {row.status})")
    conditions = [
        JobConditions(
            job_id=row.id,
            kind=row.kind,
            params=lap_conditions(dict(row.params), row.result.track_sha256)
            if row.kind == "lap" and row.result is not None
            else dict(row.params),
            solver_version=row.result.solver_version if row.result else None,
        )
        for row in rows
    ]
    warnings = condition_warnings(conditions)
    reference_index = ids.index(reference) if reference is not None else 0
    table = metric_table(
        [row.result.metrics if row.result else {} for row in rows], reference_index
    )
    return ComparePublic(
        jobs=[
            CompareJob(
                id=row.id,
                kind=row.kind,
                setup_id=row.setup_revision.setup_id,
                revision=row.setup_revision.revision,
                setup_name=row.setup_revision.name,
                solver_version=job.solver_version,
                conditions=job.as_json(),
            )
            for row, job in zip(rows, conditions, strict=True)
        ],
        reference=ids[reference_index],
        warnings=[CompareWarning(**w) for w in warnings],
        comparable=not warnings,
        metrics={
            name: MetricComparison(**entry, comparable=not warnings)
            for name, entry in table.items()
        },
        parameters=parameter_diff([row.setup_revision.body for row in rows]),
    )
