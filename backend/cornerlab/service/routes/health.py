"""`GET /api/health`."""

from __future__ import annotations

from fastapi import APIRouter

from cornerlab import SOLVER_VERSION
from cornerlab.service.deps import SessionDep, SettingsDep, SupervisorDep
from cornerlab.service.schemas import HealthPublic
from cornerlab.service.tokens import tokens_exist

router = APIRouter(tags=["health"])


@router.get("/health", response_model=HealthPublic)
def health(session: SessionDep, supervisor: SupervisorDep, settings: SettingsDep) -> HealthPublic:
    """The service is up; which solver, runner and database it uses."""
    bind = session.get_bind()
    return HealthPublic(
        status="ok",
        solver_version=SOLVER_VERSION,
        runner=supervisor.runner.name,
        database=bind.dialect.name,
        auth=tokens_exist(session),
        reads_need_token=settings.require_token_for_reads,
    )
