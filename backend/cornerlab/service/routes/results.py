"""Stored results with their provenance, and their export."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response
from sqlalchemy import select

from cornerlab.service import store
from cornerlab.service.deps import IdPath, IdQuery, SessionDep
from cornerlab.service.models import Result, SetupRevision
from cornerlab.service.routes.jobs import result_response
from cornerlab.service.schemas import ResultPublic, ResultsPublic
from cornerlab.service.views import result_public

router = APIRouter(prefix="/results", tags=["results"])

_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "No such result."}}


@router.get("", response_model=ResultsPublic)
def list_results(
    session: SessionDep,
    setup_id: IdQuery = None,
    kind: str | None = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> ResultsPublic:
    """Stored results, newest first: setup revision, tyre hashes, solver version, parameters."""
    query = select(Result).order_by(Result.id.desc()).limit(limit)
    if setup_id is not None:
        query = query.join(SetupRevision).where(SetupRevision.setup_id == setup_id)
    if kind is not None:
        query = query.where(Result.kind == kind)
    rows = list(session.scalars(query))
    return ResultsPublic(data=[result_public(r) for r in rows], count=len(rows))


@router.get("/{result_id}", response_model=ResultPublic, responses=_NOT_FOUND)
def get_result(result_id: IdPath, session: SessionDep) -> ResultPublic:
    """One result's provenance and metrics."""
    return result_public(store.get_result(session, result_id))


@router.get(
    "/{result_id}/export",
    responses={200: {"content": {"application/json": {}, "text/csv": {}}}, **_NOT_FOUND},
    response_class=Response,
)
def export_result(
    result_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The result body as JSON or CSV."""
    result = store.get_result(session, result_id)
    return result_response(result.job, format)
