"""`POST /api/telemetry/usage`: a logged CSV laid over a finished g-g job's envelopes."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from cornerlab.results import to_jsonable
from cornerlab.service import store
from cornerlab.service.deps import SessionDep
from cornerlab.service.errors import ConflictError, InvalidInputError
from cornerlab.service.schemas import TelemetryUsageCreate, TelemetryUsagePublic
from cornerlab.telemetry import TelemetryError, envelope_usage, parse_telemetry, usage_json

router = APIRouter(prefix="/telemetry", tags=["telemetry"])

OPTIONS = ("ax_column", "ay_column", "speed_column", "accel_unit", "speed_unit")


def _telemetry_error(exc: TelemetryError) -> InvalidInputError:
    """A 422 at the option the problem is about, else at the column (or the whole) of `csv`."""
    if exc.field in OPTIONS:
        loc = ["body", exc.field]
    elif exc.field in ("telemetry", "envelopes"):
        loc = ["body", "csv"]
    else:
        loc = ["body", "csv", exc.field]
    return InvalidInputError([{"loc": loc, "msg": str(exc), "type": "telemetry_error"}])


@router.post(
    "/usage",
    response_model=TelemetryUsagePublic,
    responses={
        404: {"description": "No such job."},
        409: {"description": "The job is not a finished g-g job."},
        422: {"description": "A bad CSV or option; `loc` names the column or the option."},
    },
)
def telemetry_usage(body: TelemetryUsageCreate, session: SessionDep) -> JSONResponse:
    """The driver's usage of a g-g job's envelopes per sample of a logged CSV, with its
    statistics (overall and per envelope speed): what `cornerlab gg --telemetry` adds to a
    result. Nothing is stored, so no token is needed."""
    job = store.get_job(session, body.job_id)
    if job.kind != "gg":
        raise ConflictError(f"job {job.id} is a {job.kind} job, not a g-g job", ("body", "job_id"))
    if job.status != "done" or job.result is None:
        raise ConflictError(f"job {job.id} has no result (status {job.status})", ("body", "job_id"))
    envelopes = store.result_body(job.result).get("envelopes") or []
    try:
        log = parse_telemetry(
            body.csv,
            ax_column=body.ax_column,
            ay_column=body.ay_column,
            speed_column=body.speed_column,
            accel_unit=body.accel_unit,
            speed_unit=body.speed_unit,
        )
        usage = envelope_usage(envelopes, log)
    except TelemetryError as exc:
        raise _telemetry_error(exc) from exc
    return JSONResponse(to_jsonable(usage_json(log, usage)))
