"""Dependencies the routes share: the database session, the supervisor, the writer's name."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Path, Query, Request
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from cornerlab.service.errors import AuthenticationError, InvalidInputError
from cornerlab.service.settings import Settings
from cornerlab.service.supervisor import Supervisor
from cornerlab.service.tokens import author_of, tokens_exist

_bearer = HTTPBearer(auto_error=False, description="A team member's token (cornerlab token create)")


def get_session(request: Request) -> Iterator[Session]:
    """A session per request; write routes commit before they answer, the rest is rolled back."""
    session: Session = request.app.state.sessions()
    try:
        yield session
    finally:
        session.rollback()
        session.close()


def get_supervisor(request: Request) -> Supervisor:
    supervisor: Supervisor = request.app.state.supervisor
    return supervisor


def get_app_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


# Ids and revision numbers fit a 32-bit INTEGER column on every database.
MAX_ID = 2_147_483_647
IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]
IdQuery = Annotated[int | None, Query(ge=1, le=MAX_ID)]

MAX_PAGE = 1000


@dataclass(frozen=True)
class Paging:
    """Which slice of a list to answer."""

    limit: int
    offset: int


def get_paging(
    limit: Annotated[int, Query(ge=1, le=MAX_PAGE, description="Rows per page.")] = 100,
    offset: Annotated[
        int, Query(ge=0, le=MAX_ID, description="Rows to skip (`total` counts them all).")
    ] = 0,
) -> Paging:
    return Paging(limit=limit, offset=offset)


PagingDep = Annotated[Paging, Depends(get_paging)]

_QUERY_NAMES: dict[int, frozenset[str]] = {}


def _declared_query(dependant: Dependant) -> set[str]:
    """Query parameter names of a route's function and of all its dependencies."""
    names = {param.alias for param in dependant.query_params}
    for sub in dependant.dependencies:
        names |= _declared_query(sub)
    return names


def _query_names(route: APIRoute) -> frozenset[str]:
    names = _QUERY_NAMES.get(id(route))
    if names is None:
        names = frozenset(_declared_query(route.dependant))
        _QUERY_NAMES[id(route)] = names
    return names


def reject_unknown_query(request: Request) -> None:
    """A 422 naming every query parameter the route does not take (a misspelt `limt=5` would
    otherwise be ignored silently)."""
    route = request.scope.get("route")
    if not isinstance(route, APIRoute) or not request.query_params:
        return
    known = _query_names(route)
    unknown = [name for name in dict.fromkeys(request.query_params.keys()) if name not in known]
    if unknown:
        takes = ", ".join(sorted(known)) or "none"
        raise InvalidInputError(
            [
                {
                    "loc": ["query", name],
                    "msg": f"unknown query parameter {name!r} (this endpoint takes: {takes})",
                    "type": "extra_forbidden",
                }
                for name in unknown
            ]
        )


SessionDep = Annotated[Session, Depends(get_session)]
SupervisorDep = Annotated[Supervisor, Depends(get_supervisor)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]


def get_writer(
    session: SessionDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str | None:
    """The token owner's name for a write; None while no token exists (writes are open)."""
    if not tokens_exist(session):
        return None
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise AuthenticationError("this service has API tokens: send Authorization: Bearer <token>")
    name = author_of(session, credentials.credentials)
    if name is None:
        raise AuthenticationError("unknown API token")
    return name


WriterDep = Annotated[str | None, Depends(get_writer)]


def get_reader(
    session: SessionDep,
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str | None:
    """The token owner's name for any request when `require_token_for_reads` is on (a team
    server holding proprietary setups); None when it is off (reads are open)."""
    if not settings.require_token_for_reads:
        return None
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise AuthenticationError(
            "this service needs a token for reads too: send Authorization: Bearer <token>"
        )
    name = author_of(session, credentials.credentials)
    if name is None:
        raise AuthenticationError("unknown API token")
    return name


def author_name(writer: str | None, claimed: str | None) -> str:
    """Who a write is recorded under: the token's name, else the body's author, else anonymous."""
    if writer is not None:
        return writer
    return (claimed or "").strip() or "anonymous"
