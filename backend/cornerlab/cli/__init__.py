"""The `cornerlab` console script (SPEC §7).

Each sub-command lives in its own module with a `register(subparsers)` function; a command
reports bad input as one line naming the field and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from cornerlab.cli.common import CliError

# Module names under cornerlab.cli, one per command family.
COMMAND_MODULES = (
    "validate",
    "tyre",
    "solve",
    "serve",
    "token",
    "analysis",
    "sweep",
    "study",
    "lap",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cornerlab", description="Steady-state cornering solver and setup-tuning dashboard."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"cornerlab.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CliError as exc:
        print(f"cornerlab {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
