"""tracks: the track library (content-addressed track files) and the track a result ran on

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-15 15:00:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "tracks",
        sa.Column("sha256", sa.String(length=64), primary_key=True),
        sa.Column("filename", sa.String(length=300), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("form", sa.String(length=20), nullable=False),
        sa.Column("length_m", sa.Float(), nullable=False),
        sa.Column("closed", sa.Boolean(), nullable=False),
        sa.Column("corners", sa.Integer(), nullable=False),
        sa.Column("tightest_radius_m", sa.Float(), nullable=True),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("author", sa.String(length=200), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("text", sa.Text(), nullable=False),
    )
    # Plain ADD COLUMN (nullable) on both databases: results of other kinds have no track.
    op.add_column("results", sa.Column("track_sha256", sa.String(length=64), nullable=True))
    op.create_index("ix_results_track_sha256", "results", ["track_sha256"])


def downgrade() -> None:
    op.drop_index("ix_results_track_sha256", table_name="results")
    with op.batch_alter_table("results", schema=None) as batch_op:
        batch_op.drop_column("track_sha256")
    op.drop_table("tracks")
