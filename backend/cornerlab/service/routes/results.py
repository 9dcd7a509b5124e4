"""Stored results with their provenance, and their export."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from fastapi.responses import Response

from cornerlab.service import store
from cornerlab.service.deps import IdPath, IdQuery, PagingDep, SessionDep
from cornerlab.service.routes.head import headers_only
from cornerlab.service.routes.jobs import RESULT_RESPONSES, result_response
from cornerlab.service.schemas import ResultPublic, ResultsPublic
from cornerlab.service.views import result_public

router = APIRouter(prefix="/results", tags=["results"])

_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "No such result."}}


@router.get("", response_model=ResultsPublic)
def list_results(
    session: SessionDep, paging: PagingDep, setup_id: IdQuery = None, kind: str | None = None
) -> ResultsPublic:
    """Stored results newest first (setup revision, tyre hashes, solver version, parameters),
    one page at a time."""
    rows, total = store.list_results(
        session, setup_id=setup_id, kind=kind, limit=paging.limit, offset=paging.offset
    )
    return ResultsPublic(data=[result_public(r) for r in rows], total=total)


@router.get("/{result_id}", response_model=ResultPublic, responses=_NOT_FOUND)
def get_result(result_id: IdPath, session: SessionDep) -> ResultPublic:
    """One result's provenance and metrics."""
    return result_public(store.get_result(session, result_id))


_EXPORT: dict[int | str, dict[str, Any]] = {200: RESULT_RESPONSES[200], **_NOT_FOUND}


@router.get("/{result_id}/export", responses=_EXPORT, response_class=Response)
def export_result(
    result_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The result body as JSON or CSV."""
    result = store.get_result(session, result_id)
    return result_response(result.job, format)


@router.head("/{result_id}/export", responses=_EXPORT, response_class=Response)
def head_export(
    result_id: IdPath, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The headers of `GET /api/results/{id}/export` without the body."""
    return headers_only(result_response(store.get_result(session, result_id).job, format))
