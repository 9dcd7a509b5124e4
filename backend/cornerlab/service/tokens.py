"""API tokens: random secrets handed out once, stored as their sha256."""

from __future__ import annotations

import hashlib
import secrets

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from cornerlab.service.models import ApiToken


def hash_token(token: str) -> str:
    """The stored form of a token (hex sha256; tokens are 256-bit random, so no salt is needed)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def create_token(session: Session, name: str) -> str:
    """Store a new token for team member `name` and return the secret (shown only once).

    Names are unique: they say who wrote what, and `revoke_token` takes one.
    """
    name = name.strip()
    if not name:
        raise ValueError("name must not be empty")
    if len(name) > 200:
        raise ValueError(f"name must be at most 200 characters (got {len(name)})")
    if session.scalar(select(ApiToken.id).where(ApiToken.name == name)) is not None:
        raise ValueError(f"a token named {name!r} exists already (revoke it first)")
    token = "cl_" + secrets.token_urlsafe(32)
    session.add(ApiToken(name=name, token_sha256=hash_token(token)))
    session.flush()
    return token


def tokens_exist(session: Session) -> bool:
    """True once any token has been created (writes then need one)."""
    return session.scalar(select(ApiToken.id).limit(1)) is not None


def author_of(session: Session, token: str) -> str | None:
    """The name a token belongs to, or None when it is unknown."""
    row = session.scalar(select(ApiToken).where(ApiToken.token_sha256 == hash_token(token)))
    return row.name if row is not None else None


def list_tokens(session: Session) -> list[ApiToken]:
    """Every token (its name and creation time; the secret is not stored), oldest first."""
    return list(session.scalars(select(ApiToken).order_by(ApiToken.created_at, ApiToken.id)))


def revoke_token(session: Session, name: str) -> int:
    """Delete the token of team member `name`; returns how many were deleted (0: none had it).

    Requests with it get 401 from then on; what it wrote stays recorded under its name.
    """
    deleted = session.execute(delete(ApiToken).where(ApiToken.name == name.strip()))
    return int(deleted.rowcount or 0)  # type: ignore[attr-defined]


def count_tokens(session: Session) -> int:
    return int(session.scalar(select(func.count()).select_from(ApiToken)) or 0)
