"""Plain-value entry points over the job kinds (`cornerlab.kinds`), for scripts and tests.

`run(kind, vehicle, params)` returns the result JSON of SPEC §7 as plain Python values, the body
the command line writes and a REST job stores for the same input. Each function is one call
into the registry; the kinds themselves (parameters, physics, serialisers) live in
`cornerlab.kinds`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from cornerlab import kinds
from cornerlab.kinds import ParamError, RunContext
from cornerlab.progress import Cancelled, JobCancelled, Progress
from cornerlab.results import to_jsonable
from cornerlab.setup import parse_setup
from cornerlab.setup import setup_sha256 as canonical_sha256
from cornerlab.vehicle import Vehicle

KINDS = kinds.KIND_MODULES
result_to_csv = kinds.result_to_csv

__all__ = [
    "KINDS",
    "JobCancelled",
    "ParamError",
    "check_params",
    "grid_points",
    "result_to_csv",
    "run",
    "run_sweep",
]


def check_params(kind: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Normalised parameters of a job; raises ParamError naming the field."""
    return kinds.parse(kind, params).normalised()


def grid_points(kind: str, params: Mapping[str, Any]) -> int:
    """Number of operating points a job solves (checked against the service's limit)."""
    return kinds.points(kind, params)


def run(
    kind: str,
    vehicle: Vehicle,
    params: Mapping[str, Any],
    *,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """Run a computation on a vehicle and return its result JSON (plain Python types)."""
    context = RunContext(
        vehicle=vehicle,
        setup_name=setup_name,
        setup_sha256=setup_sha256,
        progress=progress,
        cancelled=cancelled,
    )
    plain: dict[str, Any] = to_jsonable(kinds.run(kind, context, params))
    return plain


def run_sweep(
    setup: Mapping[str, Any],
    params: Mapping[str, Any],
    *,
    tyre_text: Callable[[str], str] | None = None,
    base_dir: str | Path | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """The `sweep` kind, which takes the setup JSON (it changes the setup); `setup.sha256` of
    the result defaults to the base setup's canonical hash."""
    context = RunContext(
        setup=setup,
        base_dir=base_dir,
        tyre_text=tyre_text,
        setup_name=setup_name,
        setup_sha256=setup_sha256 or canonical_sha256(parse_setup(dict(setup), base_dir=base_dir)),
        progress=progress,
        cancelled=cancelled,
    )
    plain: dict[str, Any] = to_jsonable(kinds.run("sweep", context, params))
    return plain
