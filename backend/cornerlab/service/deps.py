"""Dependencies the routes share: the database session, the supervisor, the writer's name."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Path, Query, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from cornerlab.service.errors import AuthenticationError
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


def author_name(writer: str | None, claimed: str | None) -> str:
    """Who a write is recorded under: the token's name, else the body's author, else anonymous."""
    if writer is not None:
        return writer
    return (claimed or "").strip() or "anonymous"
