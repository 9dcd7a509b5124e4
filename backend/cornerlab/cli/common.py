"""Helpers shared by the command modules: ranges, JSON output, errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np


class CliError(Exception):
    """Bad input on the command line; the message names the field."""


def parse_range(text: str, field: str) -> np.ndarray:
    """A value `V` or an inclusive range `start:stop:count` (`-8:8:17`) as a 1-D array."""
    # numpy is imported by the commands, after `main` has chosen its threads.
    import numpy as np

    parts = text.split(":")
    try:
        if len(parts) == 1:
            values = np.array([float(parts[0])])
        elif len(parts) == 3:
            start, stop = float(parts[0]), float(parts[1])
            count = int(parts[2])
            if count < 1:
                raise CliError(f"{field} count must be >= 1 (got {count})")
            values = np.linspace(start, stop, count)
        else:
            raise CliError(f"{field} must be a number or start:stop:count (got {text!r})")
    except ValueError as exc:
        raise CliError(f"{field} must be a number or start:stop:count (got {text!r})") from exc
    if not np.all(np.isfinite(values)):
        raise CliError(f"{field} must be finite (got {text!r})")
    return values


def parse_list(text: str, field: str) -> np.ndarray:
    """A comma-separated list of numbers (`60,100,160`)."""
    import numpy as np

    try:
        values = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError as exc:
        raise CliError(f"{field} must be a comma-separated list of numbers (got {text!r})") from exc
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise CliError(f"{field} must be a comma-separated list of finite numbers (got {text!r})")
    return values


def write_json(result: dict[str, Any], out: str | None) -> None:
    """Write a result (plain JSON values, `cornerlab.results.to_jsonable`) to `out` (a path) or
    to stdout."""
    text = json.dumps(result, allow_nan=False)
    if out:
        Path(out).write_text(text + "\n", encoding="utf-8")
    else:
        sys.stdout.write(text + "\n")
