"""Loading a setup file for the computing commands, with one-line errors naming the field."""

from __future__ import annotations

from pathlib import Path

import pydantic

from cornerlab.cli.common import CliError
from cornerlab.vehicle import Vehicle


def load_vehicle(path: Path) -> tuple[Vehicle, str, str]:
    """The setup at `path` as a Vehicle, with its name and sha256."""
    from cornerlab.setup import SetupError, format_errors, load_setup, setup_sha256, to_vehicle

    try:
        setup, base_dir = load_setup(path)
        vehicle = to_vehicle(setup, base_dir=base_dir)
    except pydantic.ValidationError as exc:
        raise CliError("; ".join(format_errors(exc))) from exc
    except SetupError as exc:
        raise CliError(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot read {path}: {exc.strerror or exc}") from exc
    return vehicle, setup.name, setup_sha256(setup)
