"""hardening: CHECK constraints on job status and progress, unique token names, the token a
job was submitted with, the encoding a tyre file was uploaded in

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-15 14:00:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled")
STATUS_CHECK = "status IN ({})".format(", ".join(f"'{s}'" for s in JOB_STATUSES))
PROGRESS_CHECK = "progress >= 0 AND progress <= 1"


def upgrade() -> None:
    # Rows the constraints would refuse are made to fit first, so the upgrade cannot fail on
    # old data: an unknown status is a failure, progress is clamped to [0, 1].
    op.execute(
        f"UPDATE jobs SET status = 'failed', error = COALESCE(error, 'unknown status ' || status)"
        f" WHERE NOT ({STATUS_CHECK})"
    )
    op.execute("UPDATE jobs SET progress = 0 WHERE progress < 0 OR progress IS NULL")
    op.execute("UPDATE jobs SET progress = 1 WHERE progress > 1")
    # SQLite adds a CHECK only by rebuilding the table (env.py turns foreign keys off for it);
    # PostgreSQL alters it in place.
    with op.batch_alter_table("jobs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("token_name", sa.String(length=200), nullable=True))
        batch_op.create_check_constraint("ck_jobs_status", STATUS_CHECK)
        batch_op.create_check_constraint("ck_jobs_progress", PROGRESS_CHECK)
    # Jobs submitted with a token so far carry its name as their author.
    op.execute("UPDATE jobs SET token_name = author WHERE author IN (SELECT name FROM api_tokens)")

    # Names were not unique: later duplicates get their id appended ("jo (3)").
    op.execute(
        "UPDATE api_tokens SET name = name || ' (' || CAST(id AS VARCHAR(12)) || ')' "
        "WHERE id NOT IN (SELECT MIN(id) FROM api_tokens GROUP BY name)"
    )
    op.create_index("ix_api_tokens_name", "api_tokens", ["name"], unique=True)

    # Files so far were stored as decoded text and served as UTF-8.
    op.add_column(
        "tyres",
        sa.Column("encoding", sa.String(length=20), nullable=False, server_default="utf-8"),
    )


def downgrade() -> None:
    op.drop_column("tyres", "encoding")
    op.drop_index("ix_api_tokens_name", table_name="api_tokens")
    with op.batch_alter_table("jobs", schema=None) as batch_op:
        batch_op.drop_constraint("ck_jobs_progress", type_="check")
        batch_op.drop_constraint("ck_jobs_status", type_="check")
        batch_op.drop_column("token_name")
