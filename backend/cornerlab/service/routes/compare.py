"""`GET /api/compare?jobs=1,2,3`: metric deltas and the setup parameter diff."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from cornerlab.service import store
from cornerlab.service.compare import metric_deltas, parameter_diff
from cornerlab.service.deps import MAX_ID, SessionDep
from cornerlab.service.errors import ConflictError, InvalidInputError
from cornerlab.service.schemas import CompareJob, ComparePublic, MetricComparison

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
        422: {"description": "Bad job list."},
    },
)
def compare(
    session: SessionDep,
    jobs: Annotated[str, Query(description="Comma-separated job ids; deltas are to the first.")],
) -> ComparePublic:
    """Compare finished jobs: their metrics relative to the first and their setups' differences."""
    rows = [store.get_job(session, job_id) for job_id in _job_ids(jobs)]
    for row in rows:
        if row.status != "done" or row.result is None:
            raise ConflictError(f"job {row.id} has no result (status {row.status})")
    metrics = metric_deltas([row.result.metrics if row.result else {} for row in rows])
    return ComparePublic(
        jobs=[
            CompareJob(
                id=row.id,
                kind=row.kind,
                setup_id=row.setup_revision.setup_id,
                revision=row.setup_revision.revision,
                setup_name=row.setup_revision.name,
            )
            for row in rows
        ],
        metrics={name: MetricComparison(**entry) for name, entry in metrics.items()},
        parameters=parameter_diff([row.setup_revision.body for row in rows]),
    )
