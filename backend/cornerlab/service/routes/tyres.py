"""The tyre library: .tir files stored once under their sha256."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Response, UploadFile, status
from fastapi.responses import PlainTextResponse

from cornerlab.service import store
from cornerlab.service.deps import SessionDep, WriterDep, author_name
from cornerlab.service.errors import InvalidInputError
from cornerlab.service.schemas import TyrePublic, TyresPublic
from cornerlab.service.views import tyre_public

router = APIRouter(prefix="/tyres", tags=["tyres"])


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=TyrePublic,
    responses={
        200: {"description": "The same file was already stored.", "model": TyrePublic},
        422: {"description": "Not a readable .tir file."},
    },
)
def upload_tyre(
    file: Annotated[UploadFile, File(description="A TNO/Adams .tir tyre property file.")],
    session: SessionDep,
    writer: WriterDep,
    response: Response,
) -> TyrePublic:
    """Store a tyre property file (multipart field `file`); 201 when new, 200 when known."""
    raw = file.file.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    if not text.strip():
        raise InvalidInputError.single(("body", "file"), "the tyre file is empty")
    tyre, created = store.store_tyre(
        session, text, file.filename or "upload.tir", author=author_name(writer, None)
    )
    session.commit()
    if not created:
        response.status_code = status.HTTP_200_OK
    return tyre_public(tyre)


@router.get("", response_model=TyresPublic)
def list_tyres(session: SessionDep) -> TyresPublic:
    """Every stored tyre file."""
    rows = store.list_tyres(session)
    return TyresPublic(data=[tyre_public(r) for r in rows], count=len(rows))


@router.get(
    "/{sha256}",
    response_class=PlainTextResponse,
    responses={200: {"content": {"text/plain": {}}}, 404: {"description": "No such tyre file."}},
)
def get_tyre_file(sha256: str, session: SessionDep) -> PlainTextResponse:
    """The stored .tir text, exactly as uploaded."""
    tyre = store.get_tyre(session, sha256)
    return PlainTextResponse(
        tyre.text, headers={"Content-Disposition": f'attachment; filename="{tyre.filename}"'}
    )
