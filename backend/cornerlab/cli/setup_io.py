"""Loading a setup file for the computing commands and running a job kind on it, with one-line
errors naming the field.

The setup schema and the kinds are imported by the functions that use them: every command
module imports this one, and `cornerlab tyre` or `cornerlab token` need neither.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cornerlab.cli.common import CliError

if TYPE_CHECKING:
    from cornerlab.kinds import RunContext
    from cornerlab.vehicle import Vehicle


def load_context(path: Path) -> RunContext:
    """The setup at `path` as a run context: its JSON, its Vehicle, its name and sha256."""
    import pydantic

    from cornerlab.kinds import RunContext
    from cornerlab.setup import (
        SetupError,
        format_errors,
        parse_setup,
        read_setup_json,
        setup_sha256,
        to_vehicle,
    )

    base_dir = path.resolve().parent
    try:
        data = read_setup_json(path)
        setup = parse_setup(data, base_dir=base_dir)
        vehicle = to_vehicle(setup, base_dir=base_dir)
    except pydantic.ValidationError as exc:
        raise CliError("; ".join(format_errors(exc))) from exc
    except SetupError as exc:
        raise CliError(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot read {path}: {exc.strerror or exc}") from exc
    return RunContext(
        vehicle=vehicle,
        setup=data,
        base_dir=base_dir,
        setup_name=setup.name,
        setup_sha256=setup_sha256(setup),
    )


def load_vehicle(path: Path) -> tuple[Vehicle, str, str]:
    """The setup at `path` as a Vehicle, with its name and sha256."""
    context = load_context(path)
    return context.vehicle, context.setup_name, context.setup_sha256


def run_kind(
    kind: str,
    setup: str | Path,
    params: dict[str, Any],
    *,
    message: Callable[[str], str] = str,
) -> tuple[dict[str, Any], float]:
    """Run a job kind on a setup file: the result JSON (plain values) and the seconds the run
    took. Bad parameters are a CliError with the ParamError's text (passed through `message`)."""
    from cornerlab import kinds
    from cornerlab.kinds import ParamError
    from cornerlab.results import to_jsonable

    context = load_context(Path(setup))
    start = time.perf_counter()
    try:
        result = kinds.run(kind, context, params)
    except ParamError as exc:
        raise CliError(message(str(exc))) from exc
    seconds = time.perf_counter() - start
    plain: dict[str, Any] = to_jsonable(result)
    return plain, seconds
