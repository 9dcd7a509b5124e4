"""The job kinds, one module each, and the registry the command line, the service and the
worker share.

    from cornerlab import kinds
    result = kinds.run("ymd", kinds.RunContext(vehicle=vehicle), {"speed_kph": 100, ...})

A kind module defines `KIND` (a `Kind`: parameters model, point count, computation, serialiser,
CSV rows, result model) and is listed in `KIND_MODULES`; modules are imported when first asked
for, so a command imports only the kind it runs. docs/kinds.md tells how to add one.
"""

from __future__ import annotations

import csv
import importlib
import io
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from cornerlab.kinds.base import Kind, KindParams, ParamError, Problem, RunContext

KIND_MODULES = ("ymd", "solve", "gg", "wt", "handling", "sweep", "lap")
"""Module names under cornerlab.kinds, one per kind; each defines `KIND` of that name."""

__all__ = [
    "KIND_MODULES",
    "Kind",
    "KindParams",
    "ParamError",
    "Problem",
    "RunContext",
    "all_kinds",
    "get",
    "parse",
    "points",
    "result_to_csv",
    "run",
]


def get(name: str) -> Kind[Any, Any]:
    """The kind called `name`; ParamError at `kind` for an unknown name."""
    if name not in KIND_MODULES:
        raise ParamError(("kind",), f"must be one of {', '.join(KIND_MODULES)} (got {name!r})")
    kind: Kind[Any, Any] = importlib.import_module(f"cornerlab.kinds.{name}").KIND
    return kind


def all_kinds() -> list[Kind[Any, Any]]:
    """Every kind, in the order of KIND_MODULES."""
    return [get(name) for name in KIND_MODULES]


def parse(name: str, params: Mapping[str, Any] | BaseModel) -> KindParams:
    """Validated parameters of a kind (ParamError naming every problem)."""
    parsed: KindParams = get(name).parse(params)
    return parsed


def points(name: str, params: Mapping[str, Any] | BaseModel) -> int:
    """Operating points a job of this kind solves, about."""
    kind = get(name)
    return int(kind.points(kind.parse(params)))


def run(name: str, context: RunContext, params: Mapping[str, Any] | BaseModel) -> dict[str, Any]:
    """Run a kind: the result JSON of SPEC §7 (numpy arrays inside; `cornerlab.results` packs
    it)."""
    return get(name).run(params, context)


def result_to_csv(result: Mapping[str, Any]) -> str:
    """A result JSON (plain values) as CSV, with the rows its kind gives: one per grid point
    (YMD), per envelope point (g-g), per circular-test point (handling), per value (sweep), or
    one row."""
    rows = get(str(result.get("kind"))).csv_rows(result)
    fields = list(dict.fromkeys(key for row in rows for key in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()
