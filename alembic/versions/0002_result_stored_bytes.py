"""results.stored_bytes: the compressed size, so listings need not read the bodies

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13 03:20:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("results", schema=None) as batch_op:
        batch_op.add_column(sa.Column("stored_bytes", sa.Integer(), nullable=True))
    # length() of a BLOB (SQLite) or bytea (PostgreSQL) is its size in bytes.
    op.execute("UPDATE results SET stored_bytes = length(body_zlib)")
    with op.batch_alter_table("results", schema=None) as batch_op:
        batch_op.alter_column("stored_bytes", existing_type=sa.Integer(), nullable=False)


def downgrade() -> None:
    with op.batch_alter_table("results", schema=None) as batch_op:
        batch_op.drop_column("stored_bytes")
