"""Alembic migrations: they build exactly the models' schema, and nothing in them is SQLite-only."""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from pathlib import Path

from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from cornerlab.service.db import Base, alembic_config, make_engine, migrate
from tests.service.conftest import ALEMBIC_DIR

TABLES = {
    "setups",
    "setup_revisions",
    "setup_revision_tyres",
    "tyres",
    "jobs",
    "results",
    "api_tokens",
}


def test_upgrade_creates_the_models_schema(database_url: str) -> None:
    engine = make_engine(database_url)
    try:
        assert TABLES <= set(inspect(engine).get_table_names())
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            # Autogenerate finds nothing to add: the migration and the models agree.
            assert compare_metadata(context, Base.metadata) == []
            journal = connection.exec_driver_sql("PRAGMA journal_mode").scalar()
            assert journal == "wal"
    finally:
        engine.dispose()


def test_upgrade_is_idempotent_and_downgrade_removes_everything(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'm.db'}"
    migrate(url, ALEMBIC_DIR)
    migrate(url, ALEMBIC_DIR)
    command.downgrade(alembic_config(url, ALEMBIC_DIR), "base")
    engine = make_engine(url)
    try:
        assert set(inspect(engine).get_table_names()) == {"alembic_version"}
    finally:
        engine.dispose()


def test_migrations_render_for_postgresql() -> None:
    # Offline mode compiles every operation for the PostgreSQL dialect without a server.
    out = io.StringIO()
    with redirect_stdout(out):
        command.upgrade(
            alembic_config("postgresql://user@localhost/cornerlab", ALEMBIC_DIR), "head", sql=True
        )
    sql = out.getvalue()
    for table in TABLES:
        assert f"CREATE TABLE {table} (" in sql
    assert "BYTEA" in sql and "TIMESTAMP WITH TIME ZONE" in sql and "JSON" in sql
    assert "AUTOINCREMENT" not in sql and "PRAGMA" not in sql


def test_upgrade_from_0001_keeps_results_and_fills_stored_bytes(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'old.db'}"
    config = alembic_config(url, ALEMBIC_DIR)
    command.upgrade(config, "0001")
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            now = "2026-01-01 00:00:00"
            connection.exec_driver_sql(
                "INSERT INTO setups VALUES (1, 's', 'a', ?, 0, NULL, 1)", (now,)
            )
            connection.exec_driver_sql(
                "INSERT INTO setup_revisions VALUES (1, 1, 1, NULL, 'a', '', ?, 's', ?, '{}')",
                (now, "0" * 64),
            )
            connection.exec_driver_sql(
                "INSERT INTO jobs VALUES (1, 1, 'ymd', '{}', 1, 'done', 1.0, NULL, 'local', 1, 0,"
                " 'a', ?, NULL, NULL)",
                (now,),
            )
            connection.exec_driver_sql(
                "INSERT INTO results VALUES (1, 1, 1, 'ymd', 'v', '[]', '{}', '{}', 10, ?, ?)",
                (b"123456789", now),
            )
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            row = connection.exec_driver_sql("SELECT stored_bytes FROM results").one()
        assert row[0] == 9
    finally:
        engine.dispose()


def test_upgrade_from_0002_files_existing_setups_and_downgrades_with_data(
    tmp_path: Path,
) -> None:
    url = f"sqlite:///{tmp_path / 'records.db'}"
    config = alembic_config(url, ALEMBIC_DIR)
    command.upgrade(config, "0002")
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            now = "2026-01-01 00:00:00"
            connection.exec_driver_sql(
                "INSERT INTO setups VALUES (1, 's', 'a', ?, 0, NULL, 2)", (now,)
            )
            for revision, parent in ((1, None), (2, 1)):
                connection.exec_driver_sql(
                    "INSERT INTO setup_revisions VALUES (?, 1, ?, ?, 'a', '', ?, 's', ?, '{}')",
                    (revision, revision, parent, now, "0" * 64),
                )
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            setup = connection.exec_driver_sql(
                "SELECT car, event, session_name, tags, source_setup_id FROM setups"
            ).one()
            based_on = connection.exec_driver_sql(
                "SELECT based_on_revision FROM setup_revisions ORDER BY revision"
            ).all()
        assert tuple(setup) == ("", "", "", "[]", None)
        assert [row[0] for row in based_on] == [None, 1]
        # Down again with the rows in place (no table rebuild that the foreign keys refuse).
        command.downgrade(config, "0002")
        with engine.connect() as connection:
            columns = {c["name"] for c in inspect(connection).get_columns("setups")}
        assert "tags" not in columns and "car" not in columns
    finally:
        engine.dispose()
