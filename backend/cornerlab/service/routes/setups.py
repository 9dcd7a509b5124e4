"""Setups and their immutable revisions; archive instead of delete."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response, status

from cornerlab.service import store
from cornerlab.service.deps import IdPath, PagingDep, SessionDep, WriterDep, author_name
from cornerlab.service.schemas import (
    SetupCheck,
    SetupCheckPublic,
    SetupCreate,
    SetupPublic,
    SetupRevert,
    SetupRevisionCreate,
    SetupRevisionPublic,
    SetupRevisionsPublic,
    SetupSheetPublic,
    SetupsPublic,
    SetupUpdate,
    SetupWarningPublic,
    SheetDerived,
)
from cornerlab.service.views import revision_public, revision_summary, setup_public, setup_summary

router = APIRouter(prefix="/setups", tags=["setups"])

_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "No such setup or revision."}}
_INVALID: dict[int | str, dict[str, Any]] = {
    422: {"description": "The setup breaks a rule; `detail[].loc` names the field."}
}


@router.post(
    "", status_code=status.HTTP_201_CREATED, response_model=SetupPublic, responses=_INVALID
)
def create_setup(body: SetupCreate, session: SessionDep, writer: WriterDep) -> SetupPublic:
    """Store a new setup as revision 1."""
    setup = store.create_setup(
        session,
        body.setup,
        author=author_name(writer, body.author),
        note=body.note,
        record=store.SetupRecord(
            car=body.car.strip(),
            event=body.event.strip(),
            session=body.session.strip(),
            tags=tuple(body.tags),
        ),
        source=(body.source.setup_id, body.source.revision) if body.source else None,
    )
    session.commit()
    return setup_public(setup, store.get_revision(session, setup.id))


@router.post("/validate", response_model=SetupCheckPublic, responses=_INVALID)
def validate_setup(body: SetupCheck, session: SessionDep) -> SetupCheckPublic:
    """Check a setup exactly as `POST /api/setups` would, without storing anything."""
    checked = store.check_setup(session, body.setup)
    return SetupCheckPublic(
        valid=True,
        name=checked.name,
        sha256=checked.sha256,
        tyre_sha256=checked.tyre_sha256,
        warnings=[_warning(w) for w in checked.warnings],
    )


def _warning(warning: dict[str, Any]) -> SetupWarningPublic:
    return SetupWarningPublic(loc=[*store.SETUP_LOC, *warning["loc"]], msg=warning["msg"])


_FILTER = Annotated[str | None, Query(max_length=200)]


@router.get("", response_model=SetupsPublic)
def list_setups(
    session: SessionDep,
    paging: PagingDep,
    include_archived: bool = False,
    car: _FILTER = None,
    event: _FILTER = None,
    session_name: Annotated[str | None, Query(alias="session", max_length=200)] = None,
    tag: _FILTER = None,
    q: Annotated[
        str | None,
        Query(
            max_length=200,
            description="Text anywhere in the name, car, event, session, tags or notes.",
        ),
    ] = None,
) -> SetupsPublic:
    """The setup library by id, one page at a time (archived setups only when asked); filters
    by car, event, session and tag, and a text search. Each row carries what the library shows
    of the latest revision, so the page needs no request per setup."""
    rows, total = store.list_setups(
        session,
        where=store.SetupFilter(
            include_archived=include_archived,
            car=car,
            event=event,
            session=session_name,
            tag=tag,
            text=q,
        ),
        limit=paging.limit,
        offset=paging.offset,
    )
    return SetupsPublic(data=[setup_summary(row, latest) for row, latest in rows], total=total)


@router.get("/{setup_id}", response_model=SetupPublic, responses=_NOT_FOUND)
def get_setup(setup_id: IdPath, session: SessionDep) -> SetupPublic:
    """A setup with its latest revision."""
    setup = store.get_setup(session, setup_id)
    return setup_public(setup, store.get_revision(session, setup_id))


@router.patch("/{setup_id}", response_model=SetupPublic, responses={**_NOT_FOUND, **_INVALID})
def update_setup(
    setup_id: IdPath, body: SetupUpdate, session: SessionDep, writer: WriterDep
) -> SetupPublic:
    """File a setup under a car, event, session and tags (no new revision)."""
    setup = store.update_record(
        session,
        setup_id,
        car=body.car,
        event=body.event,
        session_name=body.session,
        tags=body.tags,
    )
    session.commit()
    return setup_public(setup, store.get_revision(session, setup_id))


@router.post(
    "/{setup_id}/revisions",
    status_code=status.HTTP_201_CREATED,
    response_model=SetupRevisionPublic,
    responses={
        **_NOT_FOUND,
        **_INVALID,
        409: {"description": "`parent_revision` is no longer the latest revision."},
        200: {
            "model": SetupRevisionPublic,
            "description": "The setup is the latest revision's: nothing was stored, and the "
            "answer is that revision.",
        },
    },
)
def create_revision(
    setup_id: IdPath,
    body: SetupRevisionCreate,
    session: SessionDep,
    writer: WriterDep,
    response: Response,
) -> SetupRevisionPublic:
    """A new revision on top of the latest (201); earlier revisions never change. A setup equal
    to the latest revision's (same canonical sha256) stores nothing and answers 200 with it.
    `based_on_revision` records the revision the body was edited from. Concurrent writers are
    serialised; with `parent_revision`, an edit made on top of a revision that is no longer the
    latest is a 409."""
    row, created = store.add_revision(
        session,
        setup_id,
        body.setup,
        author=author_name(writer, body.author),
        note=body.note,
        based_on=body.based_on_revision,
        parent_revision=body.parent_revision,
    )
    session.commit()
    if not created:
        response.status_code = status.HTTP_200_OK
    return revision_public(row)


@router.post(
    "/{setup_id}/revisions/{revision}/revert",
    status_code=status.HTTP_201_CREATED,
    response_model=SetupRevisionPublic,
    responses={
        **_NOT_FOUND,
        200: {
            "model": SetupRevisionPublic,
            "description": "The latest revision already has that setup: nothing was stored.",
        },
    },
)
def revert_to_revision(
    setup_id: IdPath,
    revision: IdPath,
    body: SetupRevert,
    session: SessionDep,
    writer: WriterDep,
    response: Response,
) -> SetupRevisionPublic:
    """A new revision with the body of revision `revision`; the history stays as it was."""
    row, created = store.revert(
        session, setup_id, revision, author=author_name(writer, body.author), note=body.note
    )
    session.commit()
    if not created:
        response.status_code = status.HTTP_200_OK
    return revision_public(row)


@router.get("/{setup_id}/revisions", response_model=SetupRevisionsPublic, responses=_NOT_FOUND)
def list_revisions(
    setup_id: IdPath, session: SessionDep, paging: PagingDep
) -> SetupRevisionsPublic:
    """The history of a setup, oldest first (without bodies), one page at a time."""
    rows, total = store.list_revisions(session, setup_id, limit=paging.limit, offset=paging.offset)
    return SetupRevisionsPublic(data=[revision_summary(r) for r in rows], total=total)


@router.get(
    "/{setup_id}/revisions/{revision}", response_model=SetupRevisionPublic, responses=_NOT_FOUND
)
def get_revision(setup_id: IdPath, revision: IdPath, session: SessionDep) -> SetupRevisionPublic:
    """One revision with its body."""
    return revision_public(store.get_revision(session, setup_id, revision))


@router.get(
    "/{setup_id}/revisions/{revision}/sheet",
    response_model=SetupSheetPublic,
    responses={**_NOT_FOUND, **_INVALID},
)
def get_sheet(setup_id: IdPath, revision: IdPath, session: SessionDep) -> SetupSheetPublic:
    """The setup sheet of a revision: derived values (wheel rates, ride frequencies, roll
    stiffness split, weight split, closed-form LLTD) and plausibility warnings."""
    row = store.get_revision(session, setup_id, revision)
    checked = store.check_setup(session, row.body)
    return SetupSheetPublic(
        setup_id=setup_id,
        revision=row.revision,
        name=row.name,
        setup=row.body,
        derived=SheetDerived(**checked.sheet["derived"]),
        warnings=[_warning(w) for w in checked.warnings],
    )


@router.post("/{setup_id}/archive", response_model=SetupPublic, responses=_NOT_FOUND)
def archive_setup(setup_id: IdPath, session: SessionDep, writer: WriterDep) -> SetupPublic:
    """Hide a setup from the library listing; its revisions and results stay."""
    setup = store.set_archived(session, setup_id, True)
    session.commit()
    return setup_public(setup, store.get_revision(session, setup_id))


@router.post("/{setup_id}/restore", response_model=SetupPublic, responses=_NOT_FOUND)
def restore_setup(setup_id: IdPath, session: SessionDep, writer: WriterDep) -> SetupPublic:
    """Bring an archived setup back into the listing."""
    setup = store.set_archived(session, setup_id, False)
    session.commit()
    return setup_public(setup, store.get_revision(session, setup_id))
