"""The `cornerlab` console script (SPEC §7).

Each sub-command lives in its own module with a `register(subparsers)` function; a command
reports bad input as one line naming the field and exits with status 2. `main` registers only
the module of the command it is given (`COMMANDS`), so `cornerlab ymd` does not import and
build the other eight; help and bad command names get the whole parser.
"""

from __future__ import annotations

import argparse
import importlib
import os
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

COMMANDS = {
    "validate": "validate",
    "tyre": "tyre",
    "ymd": "solve",
    "solve": "solve",
    "serve": "serve",
    "token": "token",
    "gg": "analysis",
    "wt": "analysis",
    "handling": "analysis",
    "telemetry": "analysis",
    "sweep": "sweep",
    "study": "study",
    "optimise": "study",
    "track": "lap",
    "lap": "lap",
}
"""The module under cornerlab.cli that registers each command."""

IN_PROCESS_MODULES = frozenset({"validate", "tyre", "solve", "analysis", "sweep", "lap"})
"""Command modules whose work runs in this process alone (no server, no worker pool)."""


def _start_light() -> None:
    """Settings for a command that computes in this process alone, made before numpy and
    pydantic load (a user's own setting is kept)."""
    if "numpy" not in sys.modules:
        # OpenBLAS starts a thread per core as numpy loads, and they spin for about 0.1 s of
        # CPU: on a busy machine that delays the start. These commands' batched solves of
        # small systems never use them (their results are bit-identical).
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "pydantic" not in sys.modules:
        # Pydantic's first model scans the entry points of every installed distribution for
        # its plugins (~8 ms); cornerlab uses none. A plugin installed beside it (tracing
        # validations) is then loaded only if PYDANTIC_DISABLE_PLUGINS is set otherwise.
        os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")


def build_parser(modules: Sequence[str] = COMMAND_MODULES) -> argparse.ArgumentParser:
    """The command-line parser with the commands of `modules` (default: every command)."""
    parser = argparse.ArgumentParser(
        prog="cornerlab", description="Steady-state cornering solver and setup-tuning dashboard."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in modules:
        importlib.import_module(f"cornerlab.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # The top-level parser takes no option but -h, so a known first word is the command.
    module = COMMANDS.get(argv[0]) if argv else None
    if module in IN_PROCESS_MODULES:
        _start_light()
    parser = build_parser(COMMAND_MODULES if module is None else (module,))
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CliError as exc:
        print(f"cornerlab {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
