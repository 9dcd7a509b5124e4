"""The result layer's shared parts: the provenance block, JSON conversion and packing.

A kind's serialiser (`cornerlab.kinds`) returns its SPEC §7 keys with numpy arrays inside;
`to_jsonable` turns that into plain JSON values once, converting each array whole (NaN and inf
become null). The command line writes their `json.dumps` and the worker `pack`s them into the
JSON text and its compressed form the service stores, so both carry the same bytes.
"""

from __future__ import annotations

import json
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cornerlab import SOLVER_VERSION

ZLIB_LEVEL = 1
"""Compression of stored results: level 1 packs a 41 x 41 YMD (1.78 MB of JSON) 2.5x in about
20 ms, a tenth of level 6's time, which would store it only 12 % smaller."""


def provenance(kind: str, *, name: str, sha256: str, tyre_sha256: Sequence[str]) -> dict[str, Any]:
    """The first keys of every result: `kind`, `solver_version` and the `setup` it ran on."""
    return {
        "kind": kind,
        "solver_version": SOLVER_VERSION,
        "setup": {"name": name, "sha256": sha256, "tyre_sha256": list(tyre_sha256)},
    }


def _array(values: np.ndarray) -> Any:
    if values.dtype.kind == "f":
        finite = np.isfinite(values)
        if finite.all():
            return values.tolist()
        out = values.astype(object)
        out[~finite] = None
        return out.tolist()
    if values.dtype.kind in "biu":
        return values.tolist()
    # Object and string arrays hold few elements (status names, limit labels).
    return to_jsonable(values.tolist())


def to_jsonable(value: Any) -> Any:
    """Plain JSON values: numpy arrays and scalars converted, NaN and inf as None."""
    if isinstance(value, np.ndarray):
        return _array(value)
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        return number if math.isfinite(number) else None
    return value


def dumps(result: Any) -> str:
    """The result JSON text, as the command line writes it and the service stores it."""
    return json.dumps(to_jsonable(result), allow_nan=False)


@dataclass(frozen=True)
class Packed:
    """A result as stored: its JSON text, compressed, and what the database indexes."""

    text: bytes
    """UTF-8 JSON, the bytes `cornerlab` writes with `--out` (without the final newline)."""
    compressed: bytes
    """`text` compressed with zlib at ZLIB_LEVEL."""
    kind: str
    solver_version: str
    metrics: dict[str, Any]


def pack(plain: dict[str, Any]) -> Packed:
    """Serialise and compress a result of plain JSON values (`to_jsonable`), once."""
    text = json.dumps(plain, allow_nan=False).encode("utf-8")
    metrics = plain.get("metrics")
    return Packed(
        text=text,
        compressed=zlib.compress(text, ZLIB_LEVEL),
        kind=str(plain.get("kind", "")),
        solver_version=str(plain.get("solver_version", "")),
        metrics=metrics if isinstance(metrics, dict) else {},
    )
