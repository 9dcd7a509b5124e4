"""Shared helpers: the example setups and a way to break one field at a time."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
SETUPS = REPO / "examples" / "setups"
EXAMPLES = ("rwd-gt-car", "fwd-touring-car", "formula-student", "gt-car-tabled")


def example_path(name: str) -> Path:
    return SETUPS / f"{name}.json"


def example_data(name: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(example_path(name).read_text(encoding="utf-8"))
    return data


def set_path(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of `data` with the dotted `path` set to `value` (DELETE removes it)."""
    out = copy.deepcopy(data)
    *parents, last = path.split(".")
    node = out
    for key in parents:
        node = node[key]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return out


DELETE = object()


@pytest.fixture
def gt_car() -> dict[str, Any]:
    return example_data("rwd-gt-car")
