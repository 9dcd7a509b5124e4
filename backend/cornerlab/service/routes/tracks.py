"""The track library: track files (SPEC §8) stored once under their sha256."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Response, UploadFile, status
from fastapi.responses import PlainTextResponse

from cornerlab.service import store
from cornerlab.service.deps import PagingDep, SessionDep, WriterDep, author_name
from cornerlab.service.http import content_disposition
from cornerlab.service.routes.head import headers_only
from cornerlab.service.schemas import TrackPublic, TracksPublic
from cornerlab.service.views import track_public

router = APIRouter(prefix="/tracks", tags=["tracks"])


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=TrackPublic,
    responses={
        200: {"description": "The same file was already stored.", "model": TrackPublic},
        422: {
            "description": "Not a readable track file (nor a measured lap): the message names "
            "the file, line and column (`circuit.csv:12: column distance_m: ...`)."
        },
    },
)
def upload_track(
    file: Annotated[
        UploadFile,
        File(description="A track CSV: curvature, centreline (TUMFTM layout) or logged lap."),
    ],
    session: SessionDep,
    writer: WriterDep,
    response: Response,
    name: Annotated[
        str | None, Form(max_length=200, description="The track's name (default: the file's).")
    ] = None,
) -> TrackPublic:
    """Store a track file (multipart field `file`, UTF-8); 201 when new, 200 when known. Its
    `sha256` is what a lap job's `track_sha256` (or `measured_sha256`) names."""
    track, created = store.store_track(
        session,
        file.file.read(),
        file.filename or "upload.csv",
        name=name,
        author=author_name(writer, None),
    )
    session.commit()
    if not created:
        response.status_code = status.HTTP_200_OK
    return track_public(track)


@router.get("", response_model=TracksPublic)
def list_tracks(session: SessionDep, paging: PagingDep) -> TracksPublic:
    """The stored track files, oldest first, one page at a time."""
    rows, total = store.list_tracks(session, limit=paging.limit, offset=paging.offset)
    return TracksPublic(data=[track_public(r) for r in rows], total=total)


def _track_file(sha256: str, session: SessionDep) -> Response:
    track = store.get_track(session, sha256)
    return Response(
        track.text.encode("utf-8"),
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": content_disposition("attachment", track.filename)},
    )


_FILE_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/csv": {}}},
    404: {"description": "No such track file."},
}


@router.get("/{sha256}", response_class=PlainTextResponse, responses=_FILE_RESPONSES)
def get_track_file(sha256: str, session: SessionDep) -> Response:
    """The stored track file, byte for byte as uploaded."""
    return _track_file(sha256, session)


@router.head("/{sha256}", response_class=PlainTextResponse, responses=_FILE_RESPONSES)
def head_track_file(sha256: str, session: SessionDep) -> Response:
    """The headers of `GET /api/tracks/{sha256}` (length, name) without the file."""
    return headers_only(_track_file(sha256, session))
