"""One entry point for every computation the command line and the service run.

`run(kind, vehicle, params)` returns the result JSON of SPEC §7, so a REST job and the command
line give identical bodies for the same input. Parameters are checked up front by
`check_params`, which names the offending field.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab.cli.common import to_jsonable
from cornerlab.progress import Cancelled, JobCancelled, Progress, check_cancelled
from cornerlab.vehicle import Vehicle

KINDS = ("ymd", "solve", "gg", "wt", "handling", "sweep")
ANALYSIS_KINDS = ("gg", "wt", "handling")
"""Kinds with their own parameters (no beta/steer grid, no throttle)."""
MAX_GG_SPEEDS = 12
MAX_AX_LEVELS = 41
MAX_RADII = 6
MAX_ANGLE_DEG = 45.0
MAX_SPEED_KPH = 500.0
MAX_RACK_MM = 200.0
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


class ParamError(ValueError):
    """A job parameter is missing or out of bounds; `field` names it."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field} {message}")
        self.field = field
        self.message = message


def _number(
    params: dict[str, Any],
    key: str,
    lo: float,
    hi: float,
    *,
    default: Any = None,
    required: bool = True,
) -> float | None:
    if key not in params or params[key] is None:
        if required and default is None:
            raise ParamError(key, "is required")
        return default
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamError(key, f"must be a number (got {value!r})")
    value = float(value)
    if not np.isfinite(value) or not lo <= value <= hi:
        raise ParamError(key, f"must be within [{lo:g}, {hi:g}] (got {value:g})")
    return value


def _range(
    params: dict[str, Any], key: str, lo: float, hi: float, max_count: int = 401
) -> dict[str, Any]:
    spec = params.get(key)
    if spec is None:
        raise ParamError(key, "is required")
    if isinstance(spec, int | float) and not isinstance(spec, bool):
        spec = {"start": spec, "stop": spec, "count": 1}
    if not isinstance(spec, dict):
        raise ParamError(key, "must be {start, stop, count}")
    unknown = set(spec) - {"start", "stop", "count"}
    if unknown:
        raise ParamError(f"{key}.{sorted(unknown)[0]}", "is not a range field (start, stop, count)")
    try:
        start = _number(spec, "start", lo, hi)
        stop = _number(spec, "stop", lo, hi)
    except ParamError as exc:
        raise ParamError(f"{key}.{exc.field}", exc.message) from exc
    count = spec.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= max_count:
        raise ParamError(
            f"{key}.count", f"must be an integer within [1, {max_count}] (got {count!r})"
        )
    if count == 1 and start != stop:
        raise ParamError(f"{key}.count", "must be >= 2 when start != stop")
    return {"start": start, "stop": stop, "count": count}


def _longitudinal(params: dict[str, Any], out: dict[str, Any]) -> None:
    has_u = params.get("throttle") is not None
    has_a = params.get("tangential_accel_mps2") is not None
    if has_u and has_a:
        raise ParamError("throttle", "and tangential_accel_mps2 are exclusive: give one")
    if has_u:
        out["throttle"] = _number(params, "throttle", -1.0, 1.0)
        out["tangential_accel_mps2"] = None
    else:
        out["throttle"] = None
        out["tangential_accel_mps2"] = _number(
            params, "tangential_accel_mps2", -30.0, 30.0, default=0.0, required=False
        )


def check_params(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    """Normalised parameters of a job; raises ParamError naming the field."""
    if kind not in KINDS:
        raise ParamError("kind", f"must be one of {', '.join(KINDS)} (got {kind!r})")
    if not isinstance(params, dict):
        raise ParamError("params", "must be an object")
    if kind in ANALYSIS_KINDS:
        return _analysis_params(kind, params)
    if kind == "sweep":
        from cornerlab.sweep import check_sweep_params

        return check_sweep_params(params)
    out: dict[str, Any] = {"speed_kph": _number(params, "speed_kph", 1.0, MAX_SPEED_KPH)}
    method = params.get("method", "fast")
    if method not in ("fast", "reference"):
        raise ParamError("method", f"must be 'fast' or 'reference' (got {method!r})")
    out["method"] = method
    _longitudinal(params, out)
    if kind == "ymd":
        out["beta_deg"] = _range(params, "beta_deg", -MAX_ANGLE_DEG, MAX_ANGLE_DEG)
        has_rack = params.get("rack_mm") is not None
        if has_rack and params.get("steer_deg") is not None:
            raise ParamError("rack_mm", "and steer_deg are exclusive: give one")
        if has_rack:
            out["rack_mm"] = _range(params, "rack_mm", -MAX_RACK_MM, MAX_RACK_MM)
        else:
            out["steer_deg"] = _range(params, "steer_deg", -MAX_ANGLE_DEG, MAX_ANGLE_DEG)
    elif kind == "solve":
        out["beta_deg"] = _number(params, "beta_deg", -MAX_ANGLE_DEG, MAX_ANGLE_DEG)
        out["steer_deg"] = _number(params, "steer_deg", -MAX_ANGLE_DEG, MAX_ANGLE_DEG)
    return out


def _number_list(
    params: dict[str, Any],
    key: str,
    lo: float,
    hi: float,
    max_count: int,
    default: list[float] | None = None,
) -> list[float]:
    """A number or a list of numbers, each within [lo, hi]."""
    value = params.get(key)
    if value is None:
        if default is None:
            raise ParamError(key, "is required")
        return list(default)
    items = value if isinstance(value, list | tuple) else [value]
    if not 1 <= len(items) <= max_count:
        raise ParamError(key, f"must have 1 to {max_count} values (got {len(items)})")
    out = []
    for n, item in enumerate(items):
        out.append(_number({f"{key}[{n}]": item}, f"{key}[{n}]", lo, hi))
    return [float(v) for v in out if v is not None]


def _integer(params: dict[str, Any], key: str, lo: int, hi: int, default: int) -> int:
    value = params.get(key, default)
    if value is None:
        return default
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParamError(key, f"must be an integer within [{lo}, {hi}] (got {value!r})")
    return value


def _analysis_params(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    """Parameters of the g-g, weight-transfer and handling kinds."""
    if kind == "gg":
        return {
            "speed_kph": _number_list(params, "speed_kph", 1.0, MAX_SPEED_KPH, MAX_GG_SPEEDS),
            "ax_levels": _integer(params, "ax_levels", 1, MAX_AX_LEVELS, 9),
        }
    if kind == "wt":
        return {
            "speed_kph": _number(params, "speed_kph", 1.0, MAX_SPEED_KPH),
            "ay_mps2": _number(params, "ay_mps2", -50.0, 50.0),
            "ax_mps2": _number(params, "ax_mps2", -50.0, 50.0, default=0.0, required=False),
        }
    from cornerlab.handling import DEFAULT_GAIN_SPEEDS_KPH, DEFAULT_RADII_M

    return {
        "radius_m": _number_list(
            params, "radius_m", 5.0, 5000.0, MAX_RADII, default=list(DEFAULT_RADII_M)
        ),
        "gain_speed_kph": _number_list(
            params, "gain_speed_kph", 1.0, MAX_SPEED_KPH, 101, default=list(DEFAULT_GAIN_SPEEDS_KPH)
        ),
    }


def _analysis_points(kind: str, p: dict[str, Any]) -> int:
    """Operating points an analysis job solves, roughly (for the service's limit)."""
    if kind == "gg":
        from cornerlab.gg import points_per_level

        return int(len(p["speed_kph"]) * (p["ax_levels"] * points_per_level() + 100))
    if kind == "wt":
        return 100
    from cornerlab.handling import CIRCLE_MAX_G, CIRCLE_STEP_G

    # Three operating points per trim iteration, a few iterations per circle target.
    return int(len(p["radius_m"]) * CIRCLE_MAX_G / CIRCLE_STEP_G * 3 * 5)


def _run_analysis(
    kind: str,
    vehicle: Vehicle,
    p: dict[str, Any],
    *,
    setup_name: str,
    setup_sha256: str,
    progress: Progress | None,
    cancelled: Cancelled | None,
) -> dict[str, Any]:
    if kind == "gg":
        from cornerlab.gg import gg_result

        return gg_result(
            vehicle,
            np.asarray(p["speed_kph"]) / 3.6,
            ax_levels=p["ax_levels"],
            setup_name=setup_name,
            setup_sha256=setup_sha256,
            progress=progress,
            cancelled=cancelled,
        )
    if kind == "wt":
        from cornerlab.weight_transfer import wt_result

        return wt_result(
            vehicle,
            p["speed_kph"] / 3.6,
            p["ay_mps2"],
            p["ax_mps2"],
            setup_name=setup_name,
            setup_sha256=setup_sha256,
        )
    from cornerlab.handling import handling_result

    return handling_result(
        vehicle,
        radii=p["radius_m"],
        gain_speeds=np.asarray(p["gain_speed_kph"]) / 3.6,
        setup_name=setup_name,
        setup_sha256=setup_sha256,
        progress=progress,
        cancelled=cancelled,
    )


def grid_points(kind: str, params: dict[str, Any]) -> int:
    """Number of operating points a job solves (checked against the service's limit)."""
    p = check_params(kind, params)
    if kind in ANALYSIS_KINDS:
        return _analysis_points(kind, p)
    if kind == "sweep":
        # Each value is a full YMD over the same grid.
        return len(p["values"]) * grid_points("ymd", p)
    if kind == "ymd":
        second = p["rack_mm"] if "rack_mm" in p else p["steer_deg"]
        return int(p["beta_deg"]["count"] * second["count"])
    return 1


def _axis(spec: dict[str, Any]) -> np.ndarray:
    return np.linspace(spec["start"], spec["stop"], spec["count"])


def run(
    kind: str,
    vehicle: Vehicle,
    params: dict[str, Any],
    *,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """Run a computation and return its result JSON (plain Python types)."""
    from cornerlab.solve import solve_result
    from cornerlab.ymd import ymd_result

    p = check_params(kind, params)
    check_cancelled(cancelled)
    if kind == "sweep":
        raise ParamError("kind", "sweep changes the setup itself: call run_sweep(setup, params)")
    if kind in ANALYSIS_KINDS:
        result = _run_analysis(
            kind,
            vehicle,
            p,
            setup_name=setup_name,
            setup_sha256=setup_sha256,
            progress=progress,
            cancelled=cancelled,
        )
        result["params"] = p
        if progress is not None:
            progress(1.0)
        return to_jsonable(result)
    speed = p["speed_kph"] / 3.6
    if kind == "ymd" and "rack_mm" in p:
        from cornerlab.solver.model import VehicleModel

        try:
            VehicleModel(vehicle).steer_from_rack(_axis(p["rack_mm"]) / 1000.0)
        except ValueError as exc:
            raise ParamError("rack_mm", f"cannot be used with this setup: {exc}") from exc
    if kind == "ymd":
        result = ymd_result(
            vehicle,
            speed,
            _axis(p["beta_deg"]),
            _axis(p["steer_deg"]) if "steer_deg" in p else [],
            throttle=p["throttle"],
            tangential_accel=p["tangential_accel_mps2"],
            method=p["method"],
            setup_name=setup_name,
            setup_sha256=setup_sha256,
            progress=progress,
            cancelled=cancelled,
            rack_mm=_axis(p["rack_mm"]) if "rack_mm" in p else None,
        )
    else:
        result = solve_result(
            vehicle,
            speed,
            p["beta_deg"],
            p["steer_deg"],
            throttle=p["throttle"],
            tangential_accel=p["tangential_accel_mps2"],
            method=p["method"],
            setup_name=setup_name,
            setup_sha256=setup_sha256,
        )
    result["params"] = p
    if progress is not None:
        progress(1.0)
    return to_jsonable(result)


def run_sweep(
    setup: dict[str, Any],
    params: dict[str, Any],
    *,
    tyre_text: Callable[[str], str] | None = None,
    base_dir: str | Path | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """The `sweep` kind: it takes the setup JSON, not a Vehicle (see `cornerlab.sweep`)."""
    from cornerlab.sweep import sweep_result

    result = sweep_result(
        setup,
        params,
        tyre_text=tyre_text,
        base_dir=base_dir,
        setup_name=setup_name,
        setup_sha256=setup_sha256,
        progress=progress,
        cancelled=cancelled,
    )
    if progress is not None:
        progress(1.0)
    return to_jsonable(result)


def _flatten(prefix: str, value: Any, row: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, row)
    else:
        row[prefix] = value


WHEELS = ("FL", "FR", "RL", "RR")


def result_to_csv(result: dict[str, Any]) -> str:
    """A result as CSV: one row per grid point (YMD), per envelope point (g-g), per
    circular-test point (handling) or one row."""
    buf = io.StringIO()
    rows: list[dict[str, Any]] = []
    kind = result.get("kind")
    if kind == "ymd":
        betas = result["grid"]["beta_deg"]
        steers = result["grid"]["steer_deg"]
        for i, b in enumerate(betas):
            for j, d in enumerate(steers):
                row: dict[str, Any] = {"beta_deg": b, "steer_deg": d}
                for key, grid in result["points"].items():
                    row[key] = grid[i][j]
                for key, grid in result["wheels"].items():
                    for w, name in enumerate(WHEELS):
                        row[f"{key}_{name}"] = grid[i][j][w]
                rows.append(row)
    elif kind == "sweep":
        for n, value in enumerate(result["values"]):
            row = {result["parameter"]: value}
            for key, series in result["metrics"].items():
                row[key] = series[n]
            rows.append(row)
    elif kind == "gg":
        for env in result["envelopes"]:
            # Per-point columns only (an envelope also lists its levels).
            keys = [
                k for k, v in env.items() if isinstance(v, list) and len(v) == len(env["ay_mps2"])
            ]
            for n in range(len(env["ay_mps2"])):
                row = {"speed_mps": env["speed_mps"]}
                for k in keys:
                    row[k] = env[k][n]
                rows.append(row)
    elif kind == "handling":
        # The steady-state circular test, one row per trimmed point.
        for circle in result["circular"]:
            keys = [k for k, v in circle.items() if isinstance(v, list)]
            for n in range(len(circle["ay_mps2"])):
                row = {"radius_m": circle["radius_m"]}
                for k in keys:
                    row[k] = circle[k][n]
                rows.append(row)
    else:
        row = {}
        _flatten("", {k: v for k, v in result.items() if k not in ("setup",)}, row)
        flat: dict[str, Any] = {}
        for k, v in row.items():
            if isinstance(v, list):
                for n, item in enumerate(v):
                    flat[f"{k}[{n}]"] = item
            else:
                flat[k] = v
        rows.append(flat)
    fields: list[str] = []
    for r in rows:
        for k in r:
            if k not in fields:
                fields.append(k)
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: "" if v is None else v for k, v in r.items()})
    return buf.getvalue()
