"""`cornerlab token create --name NAME [--database-url URL]` (SPEC §7)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cornerlab.cli.common import CliError


def register(sub: Any) -> None:
    parser = sub.add_parser("token", help="manage the service's API tokens")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    create = actions.add_parser(
        "create", help="create a team member's token (printed once, alone on the last line)"
    )
    create.add_argument("--name", required=True, help="team member the token writes as")
    create.add_argument(
        "--database-url", default=None, help="SQLAlchemy URL (default: CORNERLAB_DATABASE_URL)"
    )
    create.add_argument(
        "--if-none",
        action="store_true",
        help="only when no token exists yet (first start of a deployment); else print nothing",
    )
    create.set_defaults(handler=_create)


def _create(args: argparse.Namespace) -> int:
    from cornerlab.service.db import make_engine, make_session_factory, migrate, session_scope
    from cornerlab.service.settings import Settings
    from cornerlab.service.tokens import create_token, tokens_exist

    overrides = {"database_url": args.database_url} if args.database_url else {}
    settings = Settings(**overrides)
    name = args.name.strip()
    if not name:
        raise CliError("--name must not be empty")
    if len(name) > 200:
        raise CliError(f"--name must be at most 200 characters (got {len(name)})")
    migrate(settings.database_url, settings.alembic_dir)
    engine = make_engine(settings.database_url)
    try:
        with session_scope(make_session_factory(engine)) as session:
            if args.if_none and tokens_exist(session):
                print("a token exists already; none created", file=sys.stderr)
                return 0
            token = create_token(session, name)
    finally:
        engine.dispose()
    print(f"token for {name!r} (stored hashed; it is shown only this once):")
    print(token)
    return 0
