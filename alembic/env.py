"""Alembic environment: migrations target `cornerlab.service.models` (Base.metadata).

The URL is taken from the caller (`config.attributes["database_url"]`, set by
`cornerlab.service.db.migrate`) or else from the service settings (CORNERLAB_DATABASE_URL).
Batch mode is on so ALTERs work on SQLite as well as PostgreSQL.
"""

from __future__ import annotations

from logging.config import fileConfig

from alembic import context
from sqlalchemy import Connection

from cornerlab.service import models  # noqa: F401  (registers the tables)
from cornerlab.service.db import Base, make_engine
from cornerlab.service.settings import get_settings

config = context.config
if config.config_file_name is not None and not config.attributes.get("database_url"):
    # Command-line use: configure logging from alembic.ini (programmatic callers keep theirs).
    fileConfig(config.config_file_name, disable_existing_loggers=False)

target_metadata = Base.metadata


def _database_url() -> str:
    url = config.attributes.get("database_url")
    return str(url) if url else get_settings().database_url


def _configure(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=True,
        compare_type=True,
    )


def run_migrations_offline() -> None:
    """Emit SQL for the URL's dialect without connecting (`alembic upgrade head --sql`)."""
    context.configure(
        url=_database_url(),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=True,
        dialect_opts={"paramstyle": "named"},
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    """Connect and migrate.

    On SQLite, foreign keys are off while migrating: a batch rebuild of a table other tables
    reference (0004 rebuilds `jobs` for its CHECK constraints) drops the old table, which
    enforcement would refuse. SQLite ignores the pragma inside a transaction, so it is set
    before the migrations' transaction, and the keys are checked once they have run.
    """
    engine = make_engine(_database_url())
    try:
        with engine.connect() as connection:
            sqlite = connection.dialect.name == "sqlite"
            if sqlite:
                connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
                connection.commit()
            _configure(connection)
            with context.begin_transaction():
                context.run_migrations()
            if sqlite:
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                connection.commit()
                if broken:
                    raise RuntimeError(f"foreign keys broken by the migration: {broken[:5]}")
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
