"""Engine, sessions and migrations.

The models use only portable column types; the SQLite specifics (WAL journal, busy timeout,
foreign keys) are connection pragmas applied here, so any SQLAlchemy URL works.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event, func, make_url, select
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker


class Base(DeclarativeBase):
    """Declarative base; alembic's env.py targets `Base.metadata`."""


def create_private_sqlite_file(url: str) -> Path | None:
    """Create the file of a SQLite URL readable and writable by its owner only (0600), when it
    does not exist yet; returns its path (None for other databases and in-memory ones).

    SQLite would create it with the umask's mode (often world-readable), and the setups in it
    may be proprietary; its `-wal` and `-shm` files take the database file's mode.
    """
    parsed = make_url(url)
    database = parsed.database
    if parsed.get_backend_name() != "sqlite" or not database or database == ":memory:":
        return None
    if database.startswith("file:") or parsed.query.get("mode") == "memory":
        return None
    path = Path(database)
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
    except FileExistsError:
        pass
    return path


def make_engine(url: str, *, busy_timeout_ms: int = 10_000) -> Engine:
    """An engine for `url`; SQLite files are created 0600 and get WAL, a busy timeout and
    foreign keys."""
    is_sqlite = url.startswith("sqlite")
    connect_args: dict[str, Any] = {}
    if is_sqlite:
        create_private_sqlite_file(url)
        # Request threads and the supervisor thread share the pool.
        connect_args = {"check_same_thread": False, "timeout": busy_timeout_ms / 1000.0}
    engine = create_engine(url, connect_args=connect_args, pool_pre_ping=not is_sqlite)
    if is_sqlite:

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
            cursor = dbapi_connection.cursor()
            if ":memory:" not in url:
                cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.close()

    return engine


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    """Sessions that keep loaded attributes after commit (responses read them)."""
    return sessionmaker(bind=engine, expire_on_commit=False)


@contextmanager
def session_scope(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A session committed on success and rolled back on error."""
    session = factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def alembic_config(database_url: str, alembic_dir: Path) -> Any:
    """An alembic Config for the migrations in `alembic_dir` against `database_url`."""
    from alembic.config import Config

    ini = alembic_dir.parent / "alembic.ini"
    config = Config(str(ini)) if ini.is_file() else Config()
    config.set_main_option("script_location", str(alembic_dir))
    # Passed as an attribute, not an ini option: URLs may contain '%' (configparser syntax).
    config.attributes["database_url"] = database_url
    return config


def migrate(database_url: str, alembic_dir: Path) -> None:
    """Bring the database at `database_url` to the newest migration (alembic upgrade head)."""
    from alembic import command

    if not (alembic_dir / "env.py").is_file():
        raise FileNotFoundError(
            f"alembic migrations not found in {alembic_dir} (set CORNERLAB_ALEMBIC_DIR)"
        )
    command.upgrade(alembic_config(database_url, alembic_dir), "head")


def count_rows(session: Session, model: Any) -> int:
    """Number of rows of a mapped class."""
    return int(session.scalar(select(func.count()).select_from(model)) or 0)
