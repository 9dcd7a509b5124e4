"""`cornerlab serve [--host 127.0.0.1] [--port 8000] [--database-url URL]` (SPEC §7)."""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path
from typing import Any

from cornerlab.cli.common import CliError


def register(sub: Any) -> None:
    parser = sub.add_parser("serve", help="run the dashboard and REST API")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    parser.add_argument(
        "--database-url",
        default=None,
        help="SQLAlchemy URL (default: CORNERLAB_DATABASE_URL, else sqlite:///cornerlab.db)",
    )
    parser.add_argument(
        "--load-examples",
        metavar="DIR",
        type=Path,
        default=None,
        help="into an empty database, load the setups in DIR (*.json) and their tyre files",
    )
    parser.add_argument("--workers", type=int, default=None, help="local worker processes")
    parser.set_defaults(handler=_serve)


def is_loopback(host: str) -> bool:
    """True for an address (or `localhost`) that only this machine can reach."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _serve(args: argparse.Namespace) -> int:
    from cornerlab.service.db import make_engine, make_session_factory, migrate, session_scope
    from cornerlab.service.seed import load_examples
    from cornerlab.service.server import run_server
    from cornerlab.service.settings import Settings
    from cornerlab.service.tokens import tokens_exist

    if not 1 <= args.port <= 65535:
        raise CliError(f"--port must be within [1, 65535] (got {args.port})")
    overrides: dict[str, Any] = {}
    if args.database_url:
        overrides["database_url"] = args.database_url
    if args.workers is not None:
        if args.workers < 1:
            raise CliError(f"--workers must be >= 1 (got {args.workers})")
        overrides["workers"] = args.workers
    settings = Settings(**overrides)
    migrate(settings.database_url, settings.alembic_dir)
    engine = make_engine(settings.database_url, busy_timeout_ms=settings.sqlite_busy_timeout_ms)
    try:
        with session_scope(make_session_factory(engine)) as session:
            if settings.require_token_for_reads and not tokens_exist(session):
                raise CliError(
                    "CORNERLAB_REQUIRE_TOKEN_FOR_READS is on and no API token exists: nobody "
                    "could use the service. Create one first with `cornerlab token create "
                    "--name NAME`"
                )
            if not tokens_exist(session) and not is_loopback(args.host):
                raise CliError(
                    f"--host {args.host} is not a loopback address and no API token exists: "
                    "writes would be open to the network. Create one first with "
                    "`cornerlab token create --name NAME`, or bind to 127.0.0.1"
                )
            if args.load_examples is not None:
                if not args.load_examples.is_dir():
                    raise CliError(f"--load-examples {args.load_examples} is not a directory")
                loaded = load_examples(session, args.load_examples)
                if loaded:
                    print(f"loaded {len(loaded)} reference setups from {args.load_examples}")
    finally:
        engine.dispose()
    shown = f"[{args.host}]" if ":" in args.host else args.host
    print(f"cornerlab dashboard on http://{shown}:{args.port}/ (API docs at /docs)", flush=True)
    run_server(settings, args.host, args.port)
    return 0
