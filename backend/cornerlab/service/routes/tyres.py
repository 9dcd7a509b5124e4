"""The tyre library: .tir files stored once under their sha256."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, File, Response, UploadFile, status
from fastapi.responses import PlainTextResponse

from cornerlab.service import store
from cornerlab.service.deps import PagingDep, SessionDep, WriterDep, author_name
from cornerlab.service.http import content_disposition
from cornerlab.service.routes.head import headers_only
from cornerlab.service.schemas import TyrePublic, TyresPublic
from cornerlab.service.views import tyre_public

router = APIRouter(prefix="/tyres", tags=["tyres"])


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=TyrePublic,
    responses={
        200: {"description": "The same file was already stored.", "model": TyrePublic},
        422: {
            "description": "Not a readable .tir file: the message names the key and line "
            "(e.g. a coefficient that is nan, inf or 1e309)."
        },
    },
)
def upload_tyre(
    file: Annotated[UploadFile, File(description="A TNO/Adams .tir tyre property file.")],
    session: SessionDep,
    writer: WriterDep,
    response: Response,
) -> TyrePublic:
    """Store a tyre property file (multipart field `file`); 201 when new, 200 when known."""
    tyre, created = store.store_tyre(
        session, file.file.read(), file.filename or "upload.tir", author=author_name(writer, None)
    )
    session.commit()
    if not created:
        response.status_code = status.HTTP_200_OK
    return tyre_public(tyre)


@router.get("", response_model=TyresPublic)
def list_tyres(session: SessionDep, paging: PagingDep) -> TyresPublic:
    """The stored tyre files, oldest first, one page at a time."""
    rows, total = store.list_tyres(session, limit=paging.limit, offset=paging.offset)
    return TyresPublic(data=[tyre_public(r) for r in rows], total=total)


def _tyre_file(sha256: str, session: SessionDep) -> Response:
    tyre = store.get_tyre(session, sha256)
    return Response(
        store.tyre_file_bytes(tyre),
        media_type=f"text/plain; charset={tyre.encoding}",
        headers={"Content-Disposition": content_disposition("attachment", tyre.filename)},
    )


_FILE_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/plain": {}}},
    404: {"description": "No such tyre file."},
}


@router.get("/{sha256}", response_class=PlainTextResponse, responses=_FILE_RESPONSES)
def get_tyre_file(sha256: str, session: SessionDep) -> Response:
    """The stored .tir file, byte for byte as uploaded (its charset in `Content-Type`)."""
    return _tyre_file(sha256, session)


@router.head("/{sha256}", response_class=PlainTextResponse, responses=_FILE_RESPONSES)
def head_tyre_file(sha256: str, session: SessionDep) -> Response:
    """The headers of `GET /api/tyres/{sha256}` (length, name) without the file."""
    return headers_only(_tyre_file(sha256, session))
