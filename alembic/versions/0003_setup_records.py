"""setup records: car, event, session, tags and the copy source; revisions' based-on revision

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-14 10:00:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Plain ADD COLUMN (with constant defaults) on both databases: a batch rebuild of `setups` on
# SQLite would drop a table the revisions and jobs reference.
_SETUP_TEXT_COLUMNS = ("car", "event", "session_name")


def upgrade() -> None:
    for name in _SETUP_TEXT_COLUMNS:
        op.add_column(
            "setups", sa.Column(name, sa.String(length=200), nullable=False, server_default="")
        )
    # Existing setups have no tags yet (their #words stay in the notes, where they were).
    op.add_column(
        "setups", sa.Column("tags", sa.JSON(), nullable=False, server_default=sa.text("'[]'"))
    )
    op.add_column("setups", sa.Column("source_setup_id", sa.Integer(), nullable=True))
    op.add_column("setups", sa.Column("source_revision", sa.Integer(), nullable=True))
    op.add_column("setup_revisions", sa.Column("based_on_revision", sa.Integer(), nullable=True))
    op.execute("UPDATE setup_revisions SET based_on_revision = parent_revision")


def downgrade() -> None:
    op.drop_column("setup_revisions", "based_on_revision")
    for name in ("source_revision", "source_setup_id", "tags", *_SETUP_TEXT_COLUMNS):
        op.drop_column("setups", name)
