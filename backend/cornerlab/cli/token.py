"""`cornerlab token create --name NAME`, `cornerlab token list`, `cornerlab token revoke NAME`
(SPEC §7); each takes `--database-url URL` (default: CORNERLAB_DATABASE_URL)."""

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

    listing = actions.add_parser("list", help="list the tokens: name and creation time")
    listing.add_argument("--database-url", default=None, help="SQLAlchemy URL")
    listing.set_defaults(handler=_list)

    revoke = actions.add_parser(
        "revoke", help="delete a team member's token; requests with it get 401 from then on"
    )
    revoke.add_argument("name", metavar="NAME", help="the name the token was created with")
    revoke.add_argument("--database-url", default=None, help="SQLAlchemy URL")
    revoke.add_argument(
        "--allow-none-left",
        action="store_true",
        help="revoke even the last token (writes are then open to anyone who can reach the "
        "service)",
    )
    revoke.set_defaults(handler=_revoke)


def _database_url(args: argparse.Namespace) -> str:
    from cornerlab.service.db import migrate
    from cornerlab.service.settings import Settings

    overrides = {"database_url": args.database_url} if args.database_url else {}
    settings = Settings(**overrides)
    migrate(settings.database_url, settings.alembic_dir)
    return settings.database_url


def _create(args: argparse.Namespace) -> int:
    from cornerlab.service.db import make_engine, make_session_factory, session_scope
    from cornerlab.service.tokens import create_token, tokens_exist

    name = args.name.strip()
    if not name:
        raise CliError("--name must not be empty")
    if len(name) > 200:
        raise CliError(f"--name must be at most 200 characters (got {len(name)})")
    url = _database_url(args)
    engine = make_engine(url)
    try:
        with session_scope(make_session_factory(engine)) as session:
            if args.if_none and tokens_exist(session):
                print("a token exists already; none created", file=sys.stderr)
                return 0
            try:
                token = create_token(session, name)
            except ValueError as exc:
                raise CliError(str(exc)) from exc
    finally:
        engine.dispose()
    print(f"token for {name!r} (stored hashed; it is shown only this once):")
    print(token)
    return 0


def _list(args: argparse.Namespace) -> int:
    from cornerlab.service.db import make_engine, make_session_factory, session_scope
    from cornerlab.service.tokens import list_tokens

    engine = make_engine(_database_url(args))
    try:
        with session_scope(make_session_factory(engine)) as session:
            rows = [
                (t.name, t.created_at.isoformat(timespec="seconds")) for t in list_tokens(session)
            ]
    finally:
        engine.dispose()
    if not rows:
        print("no tokens: writes are open", file=sys.stderr)
        return 0
    width = max(len("NAME"), *(len(name) for name, _ in rows))
    print(f"{'NAME':<{width}}  CREATED")
    for name, created in rows:
        print(f"{name:<{width}}  {created}")
    return 0


def _revoke(args: argparse.Namespace) -> int:
    from cornerlab.service.db import make_engine, make_session_factory, session_scope
    from cornerlab.service.tokens import count_tokens, revoke_token

    name = args.name.strip()
    engine = make_engine(_database_url(args))
    try:
        with session_scope(make_session_factory(engine)) as session:
            total = count_tokens(session)
            deleted = revoke_token(session, name)
            if deleted == 0:
                raise CliError(f"no token named {name!r} (see `cornerlab token list`)")
            if deleted == total and not args.allow_none_left:
                # Rolled back by the session scope: nothing is deleted.
                raise CliError(
                    f"{name!r} has the last token: without one, writes are open to anyone who "
                    "can reach the service. Create another first, or pass --allow-none-left"
                )
    finally:
        engine.dispose()
    print(f"revoked the token of {name!r}")
    return 0
