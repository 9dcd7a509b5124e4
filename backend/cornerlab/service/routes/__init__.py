"""The REST routes under `/api` (SPEC §7), one module per entity."""

from __future__ import annotations

from fastapi import APIRouter

from cornerlab.service.routes.compare import router as compare_router
from cornerlab.service.routes.health import router as health_router
from cornerlab.service.routes.jobs import router as jobs_router
from cornerlab.service.routes.results import router as results_router
from cornerlab.service.routes.setups import router as setups_router
from cornerlab.service.routes.tyres import router as tyres_router

api_router = APIRouter(prefix="/api")
for _router in (
    health_router,
    setups_router,
    tyres_router,
    jobs_router,
    results_router,
    compare_router,
):
    api_router.include_router(_router)
