"""Alembic migrations: they build exactly the models' schema, and nothing in them is SQLite-only."""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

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
    "tracks",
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


NOW = datetime(2026, 1, 1, tzinfo=UTC)


def _fill_0003(connection: Any) -> None:
    """Rows of a database at 0003: a setup, a job with its result, duplicate token names, jobs
    out of the constraints' range (written before they existed) and a tyre."""
    run = connection.execute
    run(
        text(
            "INSERT INTO setups (id, name, author, created_at, archived, latest_revision, car,"
            " event, session_name, tags) VALUES (1, 's', 'a', :now, false, 1, '', '', '', '[]')"
        ),
        {"now": NOW},
    )
    run(
        text(
            "INSERT INTO setup_revisions (id, setup_id, revision, author, note, created_at, name,"
            " sha256, body) VALUES (1, 1, 1, 'a', '', :now, 's', :sha, '{}')"
        ),
        {"now": NOW, "sha": "0" * 64},
    )
    for job_id, status, progress, author in (
        (1, "done", 1.0, "jo"),
        (2, "weird", 1.2, "anonymous"),
        (3, "running", -0.5, "jo"),
    ):
        run(
            text(
                "INSERT INTO jobs (id, setup_revision_id, kind, params, grid_points, status,"
                " progress, attempts, cancel_requested, author, created_at) VALUES (:id, 1, 'ymd',"
                " '{}', 1, :status, :progress, 1, false, :author, :now)"
            ),
            {"id": job_id, "status": status, "progress": progress, "author": author, "now": NOW},
        )
    run(
        text(
            "INSERT INTO results (id, job_id, setup_revision_id, kind, solver_version,"
            " tyre_sha256, params, metrics, size_bytes, stored_bytes, body_zlib, created_at)"
            " VALUES (1, 1, 1, 'ymd', 'v', '[]', '{}', '{}', 10, 9, :body, :now)"
        ),
        {"body": b"123456789", "now": NOW},
    )
    for token_id, name in ((1, "jo"), (2, "jo"), (3, "kim")):
        run(
            text(
                "INSERT INTO api_tokens (id, name, token_sha256, created_at)"
                " VALUES (:id, :name, :sha, :now)"
            ),
            {"id": token_id, "name": name, "sha": f"{token_id:064d}", "now": NOW},
        )
    run(
        text(
            "INSERT INTO tyres (sha256, filename, size_bytes, author, created_at, text) VALUES"
            " (:sha, 't.tir', 3, 'a', :now, 'abc')"
        ),
        {"sha": "1" * 64, "now": NOW},
    )


def check_0004(url: str) -> None:
    """Upgrade a database filled at 0003 to 0004: every row kept, made to fit the new
    constraints, which then refuse a bad status or progress and a second token name; down to
    0003 and up again to exactly the models' schema."""
    config = alembic_config(url, ALEMBIC_DIR)
    command.upgrade(config, "0003")
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            _fill_0003(connection)
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            jobs = connection.execute(
                text("SELECT id, status, progress, error, token_name FROM jobs ORDER BY id")
            ).all()
            names = connection.execute(text("SELECT name FROM api_tokens ORDER BY id")).all()
            result = connection.execute(text("SELECT job_id, stored_bytes FROM results")).one()
            tyre = connection.execute(text("SELECT encoding FROM tyres")).one()
        assert [tuple(j) for j in jobs] == [
            (1, "done", 1.0, None, "jo"),
            (2, "failed", 1.0, "unknown status weird", None),
            (3, "running", 0.0, None, "jo"),
        ]
        assert [n[0] for n in names] == ["jo", "jo (2)", "kim"]
        assert tuple(result) == (1, 9) and tyre[0] == "utf-8"
        insert = text(
            "INSERT INTO jobs (setup_revision_id, kind, params, grid_points, status, progress,"
            " attempts, cancel_requested, author, created_at) VALUES (1, 'ymd', '{}', 1, :status,"
            " :progress, 0, false, 'a', :now)"
        )
        for status, progress in (("bogus", 0.0), ("queued", 1.5), ("queued", -0.1)):
            with pytest.raises(IntegrityError), engine.begin() as connection:
                connection.execute(insert, {"status": status, "progress": progress, "now": NOW})
        with pytest.raises(IntegrityError), engine.begin() as connection:
            connection.execute(
                text(
                    "INSERT INTO api_tokens (name, token_sha256, created_at)"
                    " VALUES ('kim', :sha, :now)"
                ),
                {"sha": "9" * 64, "now": NOW},
            )
        command.downgrade(config, "0003")
        with engine.connect() as connection:
            assert connection.execute(text("SELECT COUNT(*) FROM jobs")).scalar() == 3
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()


def test_upgrade_to_0004_keeps_the_rows_and_adds_the_constraints(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'hardening.db'}"
    check_0004(url)
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            # The rebuild of `jobs` left the foreign keys of `results` intact, and on.
            assert connection.exec_driver_sql("PRAGMA foreign_key_check").all() == []
            assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    finally:
        engine.dispose()


def test_upgrade_to_0005_keeps_results_and_adds_the_track_library(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'tracks.db'}"
    config = alembic_config(url, ALEMBIC_DIR)
    command.upgrade(config, "0003")
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            _fill_0003(connection)
        command.upgrade(config, "0004")
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            # The result written before the track library has no track.
            row = connection.execute(text("SELECT job_id, track_sha256 FROM results")).one()
            assert tuple(row) == (1, None)
            assert connection.execute(text("SELECT COUNT(*) FROM tracks")).scalar() == 0
        command.downgrade(config, "0004")
        assert "tracks" not in inspect(engine).get_table_names()
        with engine.connect() as connection:
            assert connection.execute(text("SELECT COUNT(*) FROM results")).scalar() == 1
        migrate(url, ALEMBIC_DIR)
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()
