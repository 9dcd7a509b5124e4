"""Database models (SQLAlchemy 2, portable column types only).

Setups are a chain of immutable revisions; tyre files are stored once under their sha256; a
result keeps everything needed to reproduce it (setup revision, tyre hashes, solver version,
normalised job parameters) and its body as zlib-compressed JSON.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    CheckConstraint,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
    text,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import Mapped, mapped_column, relationship

from cornerlab.service.db import Base

JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled")
TERMINAL_STATUSES = frozenset({"done", "failed", "cancelled"})


def utcnow() -> datetime:
    """The current time, timezone-aware UTC."""
    return datetime.now(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """A timestamp stored in UTC and read back timezone-aware on every database.

    SQLite keeps no zone with DateTime; PostgreSQL does. Values are normalised to UTC on the way
    in and marked UTC on the way out, so the API always answers ISO 8601 with `+00:00`.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None and value.tzinfo is not None:
            value = value.astimezone(UTC)
        return value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None:
            value = value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)
        return value


class Setup(Base):
    """A named setup: the head of a chain of revisions. Archived, never deleted.

    Car, event, session and tags organise the library; they belong to the record, not to the
    physics (the setup JSON), so changing them makes no new revision. A copy records the setup
    and revision it was made from.
    """

    __tablename__ = "setups"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    author: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
    archived: Mapped[bool] = mapped_column(Boolean, default=False)
    archived_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)
    latest_revision: Mapped[int] = mapped_column(Integer, default=1)
    car: Mapped[str] = mapped_column(String(200), default="", server_default="")
    event: Mapped[str] = mapped_column(String(200), default="", server_default="")
    session_name: Mapped[str] = mapped_column(String(200), default="", server_default="")
    tags: Mapped[list[str]] = mapped_column(JSON, default=list, server_default=text("'[]'"))
    # No foreign key: SQLite can add one only by rebuilding `setups`, which the revisions'
    # own foreign keys forbid; setups are never deleted, so the id stays valid anyway.
    source_setup_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    source_revision: Mapped[int | None] = mapped_column(Integer, nullable=True)

    revisions: Mapped[list[SetupRevision]] = relationship(
        back_populates="setup", order_by="SetupRevision.revision"
    )


class SetupRevision(Base):
    """One immutable state of a setup: its JSON body, who wrote it, why, and its parent."""

    __tablename__ = "setup_revisions"
    __table_args__ = (UniqueConstraint("setup_id", "revision", name="uq_setup_revision"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    setup_id: Mapped[int] = mapped_column(ForeignKey("setups.id"), index=True)
    revision: Mapped[int] = mapped_column(Integer)
    parent_revision: Mapped[int | None] = mapped_column(Integer, nullable=True)
    based_on_revision: Mapped[int | None] = mapped_column(Integer, nullable=True)
    """The revision whose body was edited into this one (the parent, unless an older revision
    was edited or reverted to)."""
    author: Mapped[str] = mapped_column(String(200))
    note: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
    name: Mapped[str] = mapped_column(String(200))
    sha256: Mapped[str] = mapped_column(String(64), index=True)
    body: Mapped[dict[str, Any]] = mapped_column(JSON)

    setup: Mapped[Setup] = relationship(back_populates="revisions")
    tyres: Mapped[list[SetupRevisionTyre]] = relationship(
        back_populates="setup_revision", order_by="SetupRevisionTyre.position"
    )


class Tyre(Base):
    """A tyre property file (.tir), content-addressed by the sha256 of the bytes uploaded."""

    __tablename__ = "tyres"

    sha256: Mapped[str] = mapped_column(String(64), primary_key=True)
    filename: Mapped[str] = mapped_column(String(300))
    size_bytes: Mapped[int] = mapped_column(Integer)
    fittyp: Mapped[int | None] = mapped_column(Integer, nullable=True)
    author: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
    text: Mapped[str] = mapped_column(Text)
    encoding: Mapped[str] = mapped_column(String(20), default="utf-8", server_default="utf-8")
    """How the uploaded bytes decode to `text` (`utf-8` or `latin-1`); `text` encoded with it
    gives back exactly the bytes sent, whose sha256 is the key."""


class Track(Base):
    """A track file (SPEC §8: curvature, centreline or logged lap), content-addressed by the
    sha256 of the bytes uploaded (UTF-8 text, stored as sent), with what `cornerlab track`
    reports of it."""

    __tablename__ = "tracks"

    sha256: Mapped[str] = mapped_column(String(64), primary_key=True)
    filename: Mapped[str] = mapped_column(String(300))
    name: Mapped[str] = mapped_column(String(200))
    form: Mapped[str] = mapped_column(String(20))
    length_m: Mapped[float] = mapped_column(Float)
    closed: Mapped[bool] = mapped_column(Boolean)
    corners: Mapped[int] = mapped_column(Integer)
    tightest_radius_m: Mapped[float | None] = mapped_column(Float, nullable=True)
    size_bytes: Mapped[int] = mapped_column(Integer)
    author: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
    text: Mapped[str] = mapped_column(Text)
    """The file decoded as UTF-8 (a byte-order mark kept): encoded back it is the bytes sent."""


class SetupRevisionTyre(Base):
    """Which stored tyre file a setup revision uses at which axle."""

    __tablename__ = "setup_revision_tyres"

    setup_revision_id: Mapped[int] = mapped_column(
        ForeignKey("setup_revisions.id"), primary_key=True
    )
    position: Mapped[str] = mapped_column(String(20), primary_key=True)
    tyre_sha256: Mapped[str] = mapped_column(ForeignKey("tyres.sha256"), index=True)

    setup_revision: Mapped[SetupRevision] = relationship(back_populates="tyres")


class Job(Base):
    """A computation on one setup revision; persisted before it runs."""

    __tablename__ = "jobs"
    __table_args__ = (
        CheckConstraint(
            "status IN ({})".format(", ".join(f"'{s}'" for s in JOB_STATUSES)),
            name="ck_jobs_status",
        ),
        CheckConstraint("progress >= 0 AND progress <= 1", name="ck_jobs_progress"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    setup_revision_id: Mapped[int] = mapped_column(ForeignKey("setup_revisions.id"), index=True)
    kind: Mapped[str] = mapped_column(String(20))
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    grid_points: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(20), default="queued", index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    runner: Mapped[str | None] = mapped_column(String(20), nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    author: Mapped[str] = mapped_column(String(200))
    token_name: Mapped[str | None] = mapped_column(String(200), nullable=True)
    """Name of the API token the job was submitted with (None: submitted without one)."""
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)

    setup_revision: Mapped[SetupRevision] = relationship()
    result: Mapped[Result | None] = relationship(back_populates="job", uselist=False)


class Result(Base):
    """The output of a finished job with its provenance; the body is zlib-compressed JSON."""

    __tablename__ = "results"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id"), unique=True)
    setup_revision_id: Mapped[int] = mapped_column(ForeignKey("setup_revisions.id"), index=True)
    kind: Mapped[str] = mapped_column(String(20))
    solver_version: Mapped[str] = mapped_column(String(50))
    tyre_sha256: Mapped[list[str]] = mapped_column(JSON)
    track_sha256: Mapped[str | None] = mapped_column(String(64), nullable=True, index=True)
    """The track file a lap ran on (sha256 of its text), for comparisons; None for others."""
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    metrics: Mapped[dict[str, Any]] = mapped_column(JSON)
    size_bytes: Mapped[int] = mapped_column(Integer)
    stored_bytes: Mapped[int] = mapped_column(Integer)
    # Deferred: listings read the provenance only, not the (large) body.
    body_zlib: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)

    job: Mapped[Job] = relationship(back_populates="result")
    setup_revision: Mapped[SetupRevision] = relationship()


class ApiToken(Base):
    """A team member's API token; only its sha256 is stored."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True, index=True)
    """Unique: it says who wrote what, and `cornerlab token revoke NAME` takes it."""
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
