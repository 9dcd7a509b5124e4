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

KIND_MODULES = ("ymd", "solve", "gg", "wt", "handling", "sweep", "study", "optimise", "lap")
"""Module names under cornerlab.kinds, one per kind; each defines `KIND` of that name."""

__all__ = [
    "KIND_MODULES",
    "Kind",
    "KindParams",
    "ParamError",
    "Problem",
    "RunContext",
    "all_kinds",
    "csv_metadata",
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


def csv_metadata(result: Mapping[str, Any], **extra: Any) -> list[str]:
    """`# key: value` lines that say what a CSV export is: its kind, setup, solver version and
    the parameters it ran with (the speed and conditions among them), plus `extra` (e.g. the
    job and revision the service knows). Spreadsheets and pandas (`comment="#"`) skip them."""
    import json

    setup = result.get("setup") or {}
    items: dict[str, Any] = {
        "result": result.get("kind"),
        "setup": setup.get("name"),
        "setup_sha256": setup.get("sha256"),
        **extra,
        "solver_version": result.get("solver_version"),
        "params": json.dumps(result.get("params"), separators=(",", ":"), sort_keys=True),
    }
    # One line per item: a name with a line break must not start a data row.
    return [f"# {key}: {' '.join(str(value).split())}" for key, value in items.items() if value]


def result_to_csv(result: Mapping[str, Any], *, metadata: Mapping[str, Any] | None = None) -> str:
    """A result JSON (plain values) as CSV, with the rows its kind gives: one per grid point
    (YMD), per envelope point (g-g), per circular-test point (handling), per value (sweep), or
    one row. With `metadata` (possibly empty), `csv_metadata` lines come first."""
    rows = get(str(result.get("kind"))).csv_rows(result)
    fields = list(dict.fromkeys(key for row in rows for key in row))
    buf = io.StringIO()
    if metadata is not None:
        buf.writelines(line + "\n" for line in csv_metadata(result, **metadata))
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()
