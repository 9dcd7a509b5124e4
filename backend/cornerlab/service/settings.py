"""Service settings, read from `CORNERLAB_*` environment variables (pydantic-settings)."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

# The editable install keeps the package at backend/cornerlab; the repository root is two up.
_REPO_ROOT = Path(__file__).resolve().parents[3]


def _default_workers() -> int:
    # The solver is CPU-bound: one worker process per core, at least one.
    return max(1, os.cpu_count() or 1)


class Settings(BaseSettings):
    """Everything the service reads from its environment."""

    model_config = SettingsConfigDict(env_prefix="CORNERLAB_", extra="ignore")

    database_url: str = Field(
        default="sqlite:///cornerlab.db",
        description="SQLAlchemy URL of the database (a SQLite file by default).",
    )
    dask_scheduler: str | None = Field(
        default=None,
        description="Address of a Dask distributed scheduler; when set, jobs run there.",
    )
    workers: int = Field(
        default_factory=_default_workers, ge=1, le=64, description="Local worker processes."
    )
    max_grid_points: int = Field(
        default=20_000,
        ge=1,
        description="Most operating points of a job of one computation (ymd, solve, wt, "
        "handling, sweep), and of each analysis of a batch job (one g-g diagram, one lap's "
        "states, one study sample).",
    )
    max_job_points: int = Field(
        default=2_000_000,
        ge=1,
        description="Most operating points of a batch job (gg, lap, study, optimise) in all.",
    )
    max_body_bytes: int = Field(
        default=2_000_000, ge=1024, description="Largest request body [bytes]; larger get 413."
    )
    sqlite_busy_timeout_ms: int = Field(
        default=10_000, ge=0, description="How long SQLite waits on a locked database [ms]."
    )
    poll_interval_s: float = Field(
        default=0.2, gt=0, le=5, description="Supervisor's polling period of its workers [s]."
    )
    max_event_streams_per_client: int = Field(
        default=8,
        ge=1,
        le=1000,
        description="Event streams (`GET /api/jobs/{id}/events`) one client address may hold "
        "open at once; more get 429.",
    )
    event_keepalive_s: float = Field(
        default=15.0,
        gt=0,
        le=300,
        description="Longest silence of an event stream; a comment line is sent then [s].",
    )
    progress_write_interval_s: float = Field(
        default=0.25, ge=0, description="Least time between two progress writes of one job [s]."
    )
    cancel_grace_s: float = Field(
        default=5.0, ge=0, description="Time a running job gets to stop before it is killed [s]."
    )
    require_token_for_reads: bool = Field(
        default=False,
        description="Every API request needs a valid `Authorization: Bearer` token, reads "
        "included (a team server holding proprietary setups); `GET /api/health` stays open. "
        "Off: reads are open and writes need a token once one exists.",
    )
    trusted_origins: list[str] = Field(
        default_factory=list,
        description="Origins besides the service's own (the `Host` a request is sent to) whose "
        'pages may write, as a JSON list, e.g. `["https://cornerlab.example.com"]` behind a '
        "proxy that rewrites `Host`.",
    )
    frontend_dir: Path = Field(
        default=_REPO_ROOT / "frontend", description="Static dashboard served at `/`."
    )
    alembic_dir: Path = Field(
        default=_REPO_ROOT / "alembic", description="Directory of the alembic migration scripts."
    )


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once."""
    return Settings()
