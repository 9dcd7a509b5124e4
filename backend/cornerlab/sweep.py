"""Parameter sweep: one setup parameter over a list of values, the YMD metrics at each.

The `sweep` job kind of SPEC §7. Each value is written into a copy of the setup JSON at a dotted
path (`suspension.front.arb_roll_stiffness_Nm_per_deg`), the copy is validated like any setup
(so a value outside a field's bounds is refused with the setup's own message), converted to a
Vehicle and its yaw moment diagram solved; only the scalar metrics are kept, so an engineer
sees e.g. the limit yaw moment against front anti-roll bar stiffness.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pydantic

from cornerlab import SOLVER_VERSION
from cornerlab.compute import ParamError, check_params, grid_points
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.setup import SetupError, format_errors, parse_setup, to_vehicle
from cornerlab.setup import setup_sha256 as canonical_sha256
from cornerlab.setup.schema import Setup

MAX_SWEEP_VALUES = 25
"""Most values one sweep may take (each is a full YMD)."""
SWEEP_KEYS = ("parameter", "values")
"""Parameters of the sweep itself; every other key is a YMD parameter (`compute.check_params`)."""
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
_MISSING = object()

__all__ = [
    "MAX_SWEEP_VALUES",
    "check_sweep_params",
    "set_parameter",
    "sweep_points",
    "sweep_result",
    "sweep_setups",
]


def _values(spec: Any) -> list[float]:
    """`[v0, v1, ...]` or `{"start", "stop", "count"}` as a list of finite floats."""
    if spec is None:
        raise ParamError("values", "is required (a list of numbers or {start, stop, count})")
    if isinstance(spec, dict):
        unknown = set(spec) - {"start", "stop", "count"}
        if unknown:
            raise ParamError(
                f"values.{sorted(unknown)[0]}", "is not a range field (start, stop, count)"
            )
        ends = []
        for key in ("start", "stop"):
            value = spec.get(key)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise ParamError(f"values.{key}", f"must be a finite number (got {value!r})")
            ends.append(float(value))
        count = spec.get("count")
        if (
            isinstance(count, bool)
            or not isinstance(count, int)
            or not (2 <= count <= MAX_SWEEP_VALUES)
        ):
            raise ParamError(
                "values.count", f"must be an integer within [2, {MAX_SWEEP_VALUES}] (got {count!r})"
            )
        start, stop = ends
        return [start + (stop - start) * n / (count - 1) for n in range(count)]
    if not isinstance(spec, list | tuple):
        raise ParamError(
            "values", f"must be a list of numbers or {{start, stop, count}} (got {spec!r})"
        )
    if not 1 <= len(spec) <= MAX_SWEEP_VALUES:
        raise ParamError("values", f"must have 1 to {MAX_SWEEP_VALUES} values (got {len(spec)})")
    out = []
    for n, value in enumerate(spec):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ParamError(f"values[{n}]", f"must be a finite number (got {value!r})")
        out.append(float(value))
    return out


def check_sweep_params(params: dict[str, Any]) -> dict[str, Any]:
    """Normalised sweep parameters: `parameter`, `values` (a list) and the YMD parameters.

    Raises
    ------
    ParamError : naming `parameter`, `values` (`values[i]`, `values.count`) or a YMD field.
        Whether the path exists in a setup is checked by `sweep_setups`.
    """
    parameter = params.get("parameter")
    if not isinstance(parameter, str) or not _PATH.fullmatch(parameter):
        raise ParamError(
            "parameter",
            "must be the dotted path of a numeric setup field, e.g. "
            f"'suspension.front.arb_roll_stiffness_Nm_per_deg' (got {parameter!r})",
        )
    values = _values(params.get("values"))
    ymd = check_params("ymd", {k: v for k, v in params.items() if k not in SWEEP_KEYS})
    return {"parameter": parameter, "values": values, **ymd}


def sweep_points(params: dict[str, Any]) -> int:
    """Operating points a sweep solves: values x the YMD grid."""
    p = check_sweep_params(params)
    return len(p["values"]) * grid_points("ymd", p)


def _lookup(data: Any, parts: list[str]) -> Any:
    node = data
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


def _check_numeric(setup_dict: dict[str, Any], parameter: str, base: Setup) -> None:
    """The path names a number of the setup (given in its JSON or filled in by a default)."""
    parts = parameter.split(".")
    value = _lookup(setup_dict, parts)
    if value is _MISSING:
        # An optional field the JSON leaves out still has its default in the validated setup.
        value = _lookup(base.model_dump(mode="json"), parts)
    if value is _MISSING:
        known = _lookup(base.model_dump(mode="json"), parts[:-1])
        hint = ""
        if isinstance(known, dict):
            hint = f"; {'.'.join(parts[:-1]) or 'the setup'} has " + ", ".join(sorted(known))
        raise ParamError("parameter", f"{parameter!r} is not a field of this setup{hint}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        shown = (
            "an object"
            if isinstance(value, dict)
            else "a list"
            if isinstance(value, list)
            else repr(value)
        )
        raise ParamError("parameter", f"{parameter!r} is not a number in this setup (got {shown})")


def set_parameter(setup_dict: dict[str, Any], parameter: str, value: float) -> dict[str, Any]:
    """A deep copy of the setup JSON with `value` at the dotted path (missing objects created)."""
    out = copy.deepcopy(setup_dict)
    parts = parameter.split(".")
    node = out
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value
    return out


def sweep_setups(
    setup_dict: dict[str, Any], params: dict[str, Any], *, base_dir: str | Path | None = None
) -> tuple[Setup, list[Setup]]:
    """The validated base setup and the setup of each sweep value.

    Raises
    ------
    ParamError : `parameter` is not a numeric field of the setup, or `values[i]` makes the setup
        invalid (the message carries the setup's own error, naming the field and the bound).
    pydantic.ValidationError : the base setup itself is invalid.
    """
    p = check_sweep_params(params)
    base = parse_setup(setup_dict, base_dir=base_dir)
    _check_numeric(setup_dict, p["parameter"], base)
    setups = []
    for n, value in enumerate(p["values"]):
        try:
            setups.append(
                parse_setup(set_parameter(setup_dict, p["parameter"], value), base_dir=base_dir)
            )
        except pydantic.ValidationError as exc:
            raise ParamError(
                f"values[{n}]",
                f"({value:g}) makes the setup invalid: " + "; ".join(format_errors(exc)),
            ) from exc
    return base, setups


def _scalar(value: Any) -> bool:
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def sweep_result(
    setup_dict: dict[str, Any],
    params: dict[str, Any],
    *,
    tyre_text: Callable[[str], str] | None = None,
    base_dir: str | Path | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """The sweep result JSON (numpy values inside; see cli.common.to_jsonable).

    Parameters
    ----------
    setup_dict : The setup JSON (SPEC §3) the sweep starts from.
    params : `parameter` (dotted path), `values` (list or `{start, stop, count}`) and the YMD
        parameters (`speed_kph`, `beta_deg`, `steer_deg` or `rack_mm`, `throttle` or
        `tangential_accel_mps2`, `method`).
    tyre_text : Look-up of .tir text by sha256 (setups that name tyres by `tir_sha256`).
    base_dir : Directory of the setup file (`tir_file` and CSV tables are relative to it).
    setup_name, setup_sha256 : Recorded under `setup`; default: the base setup's name and
        `cornerlab.setup.setup_sha256`.
    progress, cancelled : Progress in [0, 1] over the whole sweep; cancel check.

    Returns
    -------
    `{"kind": "sweep", "solver_version", "setup", "parameter", "values", "metrics": {name:
    [one per value]}, "summary": {"converged_share": [...]}, "params"}`; the metrics are the
    scalar YMD metrics (SPEC §7), None where a value's diagram has none.
    """
    from cornerlab.ymd import ymd_result

    p = check_sweep_params(params)
    base, setups = sweep_setups(setup_dict, p, base_dir=base_dir)
    count = len(setups)
    speed = p["speed_kph"] / 3.6

    def axis(spec: dict[str, Any]) -> np.ndarray:
        # As compute.run builds YMD axes, so a sweep value equals the plain YMD bit for bit.
        return np.linspace(spec["start"], spec["stop"], spec["count"])

    names: list[str] = []
    per_value: list[dict[str, Any]] = []
    converged: list[float] = []
    tyre_hashes: list[str] = []
    for n, (value, setup) in enumerate(zip(p["values"], setups, strict=True)):
        check_cancelled(cancelled)
        try:
            vehicle = to_vehicle(setup, base_dir=base_dir, tyre_text=tyre_text)
        except SetupError as exc:
            raise ParamError(f"values[{n}]", f"({value:g}) cannot be used: {exc}") from exc
        if n == 0:
            tyre_hashes = list(vehicle.tyre_hashes)

        def step(fraction: float, n: int = n) -> None:
            if progress is not None:
                progress((n + min(max(fraction, 0.0), 1.0)) / count)

        ymd = ymd_result(
            vehicle,
            speed,
            axis(p["beta_deg"]),
            axis(p["steer_deg"]) if "steer_deg" in p else [],
            throttle=p["throttle"],
            tangential_accel=p["tangential_accel_mps2"],
            method=p["method"],
            progress=step,
            cancelled=cancelled,
            rack_mm=axis(p["rack_mm"]) if "rack_mm" in p else None,
        )
        metrics = {k: v for k, v in ymd["metrics"].items() if _scalar(v)}
        names += [k for k in metrics if k not in names]
        per_value.append(metrics)
        converged.append(ymd["summary"]["converged_share"])
    return {
        "kind": "sweep",
        "solver_version": SOLVER_VERSION,
        "setup": {
            "name": setup_name or base.name,
            "sha256": setup_sha256 or canonical_sha256(base),
            "tyre_sha256": tyre_hashes,
        },
        "parameter": p["parameter"],
        "values": p["values"],
        "metrics": {name: [m.get(name) for m in per_value] for name in names},
        "summary": {"converged_share": converged},
        "params": p,
    }
