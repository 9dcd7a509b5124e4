"""The result layer: arrays converted whole (NaN and inf as null), one serialisation, packing."""

from __future__ import annotations

import json
import math
import zlib
from typing import Any

import numpy as np
import pytest

from cornerlab import SOLVER_VERSION
from cornerlab.results import Packed, dumps, pack, provenance, to_jsonable


def reference(value: Any) -> Any:
    """The element-by-element conversion the service and the command line used to run."""
    if isinstance(value, dict):
        return {str(k): reference(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [reference(v) for v in value]
    if isinstance(value, np.ndarray):
        return reference(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def sample() -> dict[str, Any]:
    rng = np.random.default_rng(7)
    grid = rng.normal(size=(5, 4, 4))
    grid[1, 2, 3] = np.nan
    grid[4, 0, 0] = -np.inf
    return {
        "kind": "ymd",
        "grid": {"beta_deg": np.linspace(-2, 2, 5), "rack_mm": None, "method": "fast"},
        "points": {
            "ay": grid[..., 0],
            "finite": rng.normal(size=(5, 4)),
            "converged": rng.normal(size=(5, 4)) > 0,
            "iterations": rng.integers(0, 9, size=(5, 4)),
            "status": np.array([["converged", "stalled"]] * 2, dtype=object),
            "zero_d": np.float64(np.nan),
            "minus_zero": np.array([-0.0, 0.0]),
        },
        "wheels": {"fz_N": grid},
        "metrics": {"a": np.float64(1.5), "b": float("nan"), "n": np.int64(3), "t": (1.0, np.inf)},
        "levels": [{"ay": np.array([1.0, np.nan])}, np.bool_(True)],
        "empty": np.zeros((0, 4)),
        3: "key",
    }


def test_to_jsonable_equals_the_element_walk() -> None:
    data = sample()
    converted = to_jsonable(data)
    assert converted == reference(data)
    # Same types too: Python floats, bools and ints, None for NaN and inf.
    assert json.dumps(converted, allow_nan=False) == json.dumps(reference(data), allow_nan=False)
    assert converted["wheels"]["fz_N"][1][2][3] is None and converted["points"]["ay"][4][0] is None
    assert converted["points"]["zero_d"] is None and converted["metrics"]["t"] == [1.0, None]
    assert type(converted["points"]["converged"][0][0]) is bool
    assert type(converted["points"]["iterations"][0][0]) is int
    assert math.copysign(1.0, converted["points"]["minus_zero"][0]) == -1.0


def test_pack_is_one_serialisation_of_the_command_line_text() -> None:
    data = sample()
    packed = pack(to_jsonable(data))
    assert isinstance(packed, Packed)
    assert packed.text == dumps(data).encode("utf-8")
    assert zlib.decompress(packed.compressed) == packed.text
    assert packed.kind == "ymd" and packed.metrics == {
        "a": 1.5,
        "b": None,
        "n": 3,
        "t": [1.0, None],
    }
    assert len(packed.compressed) < len(packed.text)


def test_provenance_heads_every_result() -> None:
    head = provenance("gg", name="car", sha256="ab", tyre_sha256=("x", "y"))
    assert head == {
        "kind": "gg",
        "solver_version": SOLVER_VERSION,
        "setup": {"name": "car", "sha256": "ab", "tyre_sha256": ["x", "y"]},
    }


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_scalar_is_null(value: float) -> None:
    assert dumps({"x": value, "y": np.array([value])}) == '{"x": null, "y": [null]}'
