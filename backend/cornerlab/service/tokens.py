"""API tokens: random secrets handed out once, stored as their sha256."""

from __future__ import annotations

import hashlib
import secrets

from sqlalchemy import select
from sqlalchemy.orm import Session

from cornerlab.service.models import ApiToken


def hash_token(token: str) -> str:
    """The stored form of a token (hex sha256; tokens are 256-bit random, so no salt is needed)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def create_token(session: Session, name: str) -> str:
    """Store a new token for team member `name` and return the secret (shown only once)."""
    name = name.strip()
    if not name:
        raise ValueError("name must not be empty")
    if len(name) > 200:
        raise ValueError(f"name must be at most 200 characters (got {len(name)})")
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
