"""The REST routes under `/api` (SPEC §7), one module per entity.

Every route refuses query parameters it does not take (422 naming them) and answers 4xx with
the one error body (`schemas.ErrorBody`).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends

from cornerlab.service.deps import get_reader, reject_unknown_query
from cornerlab.service.routes.compare import router as compare_router
from cornerlab.service.routes.health import router as health_router
from cornerlab.service.routes.jobs import router as jobs_router
from cornerlab.service.routes.results import router as results_router
from cornerlab.service.routes.setups import router as setups_router
from cornerlab.service.routes.telemetry import router as telemetry_router
from cornerlab.service.routes.tracks import router as tracks_router
from cornerlab.service.routes.tyres import router as tyres_router
from cornerlab.service.schemas import ErrorBody

ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorBody, "description": "Malformed request."},
    422: {"model": ErrorBody, "description": "Bad input; `detail[].loc` names the field."},
}

api_router = APIRouter(
    prefix="/api", dependencies=[Depends(reject_unknown_query)], responses=ERROR_RESPONSES
)
# Health stays open (liveness probes, the dashboard's token page); the rest takes a token for
# reads too when the service is set to (`CORNERLAB_REQUIRE_TOKEN_FOR_READS`).
api_router.include_router(health_router)
_protected = APIRouter(dependencies=[Depends(get_reader)])
for _router in (
    setups_router,
    tyres_router,
    tracks_router,
    jobs_router,
    results_router,
    compare_router,
    telemetry_router,
):
    _protected.include_router(_router)
api_router.include_router(_protected)
