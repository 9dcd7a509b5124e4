"""Comparison of results: run conditions, metric deltas against a reference, parameter diffs.

A comparison is only as good as the sameness of its conditions: a 100 km/h diagram against a
200 km/h one differs by more than its setups. Each job's conditions (its kind and normalised
parameters) are reported, and every condition that differs between the jobs gets a warning
(SPEC §7); the metric deltas of such a comparison are marked as not comparable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

# Which condition each job parameter belongs to. Parameters not listed are compared too and
# reported under their own name, so a parameter a new kind adds is never silently ignored.
CONDITION_OF_PARAMETER: dict[str, str] = {
    "speed_kph": "speed",
    "beta_deg": "grid",
    "steer_deg": "grid",
    "rack_mm": "grid",
    "ax_levels": "grid",
    "radius_m": "grid",
    "gain_speed_kph": "grid",
    "mesh_m": "grid",
    "throttle": "throttle mode",
    "tangential_accel_mps2": "throttle mode",
    "method": "method",
    "track_sha256": "track",
    "measured_sha256": "measured lap",
    "closed": "track",
    "start_speed_kph": "track",
    "ay_mps2": "lateral acceleration",
    "ax_mps2": "longitudinal acceleration",
    "parameter": "swept parameter",
    "values": "swept values",
}

# Smallest metric difference that means anything, by unit suffix. The metrics come from
# interpolation along the trim line and from zoomed refinement patches of a 1e-10 equilibrium;
# between two nearly equal setups they scatter by ~1e-5 m/s^2 (issue 15 saw -1.7e-6 g), so a
# difference below these is reported as 0 instead of as float noise (+9e-17 g).
RESOLUTION_BY_SUFFIX: tuple[tuple[str, float], ...] = (
    ("_deg_per_g", 1e-4),
    ("_Nm_per_deg", 1e-2),
    ("_N_per_rad", 1.0),
    ("_mps2", 1e-4),
    ("_mps", 1e-4),
    ("_Nm", 1e-2),
    ("_deg", 1e-4),
    ("_N", 1e-2),
)
RATIO_RESOLUTION = 1e-6
"""Resolution of dimensionless metrics (shares, coefficients) [-]."""

# Metrics where a larger magnitude is better (grip: left-turn values are positive, right-turn
# twins and braking limits negative, so the magnitude decides for both). Balance metrics
# (understeer gradient, limit yaw moment, stability, LLTD) have no better direction.
GRIP_PREFIXES = (
    "max_trim_ay",
    "max_stable_trim_ay",
    "max_ay",
    "lateral_limit",
    "drive_limit",
    "braking_limit",
)
GRIP_INFIXES = ("_limit_ay",)


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested JSON value as `{"dotted.path": leaf}`; list items get their index as a key."""
    if isinstance(value, dict):
        items: dict[str, Any] = {}
        for key, inner in value.items():
            items.update(flatten(inner, f"{prefix}.{key}" if prefix else str(key)))
        return items
    if isinstance(value, list) and value and any(isinstance(v, dict | list) for v in value):
        items = {}
        for index, inner in enumerate(value):
            items.update(flatten(inner, f"{prefix}.{index}" if prefix else str(index)))
        return items
    return {prefix: value}


def parameter_diff(bodies: Sequence[dict[str, Any]]) -> dict[str, list[Any]]:
    """Dotted path -> the value in each body, for every path whose values are not all equal.

    A path missing from a body shows as None there.
    """
    flat = [flatten(body) for body in bodies]
    paths = sorted(set().union(*(f.keys() for f in flat))) if flat else []
    diff: dict[str, list[Any]] = {}
    for path in paths:
        values = [f.get(path) for f in flat]
        if any(v != values[0] for v in values[1:]):
            diff[path] = values
    return diff


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def metric_resolution(name: str) -> float:
    """The smallest meaningful difference of a metric, in its own SI unit."""
    for suffix, resolution in RESOLUTION_BY_SUFFIX:
        if name.endswith(suffix):
            return resolution
    return RATIO_RESOLUTION


def metric_sense(name: str) -> str | None:
    """`"magnitude"` where a larger magnitude is better (grip), None where neither is."""
    if name.startswith(GRIP_PREFIXES) or any(infix in name for infix in GRIP_INFIXES):
        return "magnitude"
    return None


def metric_deltas(
    metrics: Sequence[dict[str, Any]], reference: int = 0
) -> dict[str, dict[str, list[Any]]]:
    """Metric name -> `{"values": [...], "deltas": [...]}` with deltas to the reference job.

    A delta is None where either value is missing or not a finite number, and 0 where it is
    smaller than the metric's resolution (`metric_resolution`).
    """
    flat = [flatten(m) for m in metrics]
    names: list[str] = []
    for f in flat:
        names += [name for name in f if name not in names]
    table: dict[str, dict[str, list[Any]]] = {}
    for name in names:
        values = [f.get(name) for f in flat]
        base = _number(values[reference])
        resolution = metric_resolution(name)
        deltas: list[Any] = []
        for value in values:
            number = _number(value)
            if base is None or number is None:
                deltas.append(None)
                continue
            delta = number - base
            deltas.append(0.0 if abs(delta) < resolution else delta)
        table[name] = {"values": values, "deltas": deltas}
    return table


def metric_table(
    metrics: Sequence[dict[str, Any]], reference: int = 0
) -> dict[str, dict[str, Any]]:
    """`metric_deltas` with, per metric, the delta in percent of the reference's magnitude,
    `better` (`"better"`, `"worse"`, `"same"` where the metric has a better direction, else
    None) and the resolution below which a delta is 0."""
    table: dict[str, dict[str, Any]] = {}
    for name, entry in metric_deltas(metrics, reference).items():
        resolution = metric_resolution(name)
        sense = metric_sense(name)
        base = _number(entry["values"][reference])
        percents: list[float | None] = []
        verdicts: list[str | None] = []
        for delta in entry["deltas"]:
            if base is None or delta is None:
                percents.append(None)
                verdicts.append(None)
                continue
            percents.append(100.0 * delta / abs(base) if abs(base) >= resolution else None)
            if sense is None:
                verdicts.append(None)
            elif delta == 0.0:
                verdicts.append("same")
            else:
                verdicts.append("better" if abs(base + delta) > abs(base) else "worse")
        table[name] = {**entry, "percent": percents, "better": verdicts, "resolution": resolution}
    return table


def lap_conditions(params: dict[str, Any], track_sha256: str | None) -> dict[str, Any]:
    """A lap job's parameters as conditions: its track by the sha256 its result was stored with
    (a file's text given inline counts as the stored file of the same text), a measured lap's
    text by its sha256, names of files left out (the same file under two names is the same
    track)."""
    from cornerlab.track import track_sha256 as text_sha256

    out = {k: v for k, v in params.items() if k not in ("track_csv", "measured_csv")}
    out.pop("track_name", None)
    out.pop("measured_name", None)
    if track_sha256 is not None:
        out["track_sha256"] = track_sha256
    if params.get("measured_csv") is not None:
        out["measured_sha256"] = text_sha256(str(params["measured_csv"]))
    return out


@dataclass(frozen=True)
class JobConditions:
    """What a result was computed under: its kind, parameters and solver version."""

    job_id: int
    kind: str
    params: dict[str, Any]
    solver_version: str | None

    def as_json(self) -> dict[str, Any]:
        return {"kind": self.kind, **self.params, "solver_version": self.solver_version}


def _describe(key: str, value: Any) -> str:
    """A parameter value as a short text for a warning (`100 km/h`, `-8..8 (17)`)."""
    if value is None:
        return "none"
    if isinstance(value, dict) and {"start", "stop", "count"} <= set(value):
        return f"{value['start']:g}..{value['stop']:g} ({value['count']})"
    if isinstance(value, list):
        return "/".join(_describe(key, v) for v in value)
    if isinstance(value, float):
        text = f"{value:g}"
    else:
        text = str(value)
    if key.endswith("_kph"):
        return f"{text} km/h"
    if key.endswith("_mps2"):
        return f"{text} m/s²"
    if key.endswith("_m"):
        return f"{text} m"
    return text


def _throttle_mode(params: dict[str, Any]) -> str | None:
    if "throttle" not in params and "tangential_accel_mps2" not in params:
        return None
    if params.get("throttle") is not None:
        return f"fixed throttle {params['throttle']:g}"
    accel = params.get("tangential_accel_mps2")
    return f"tangential acceleration {accel or 0.0:g} m/s²"


def condition_warnings(jobs: Sequence[JobConditions]) -> list[dict[str, Any]]:
    """One warning per condition that differs between the jobs (SPEC §7).

    Each is `{"condition": "speed", "parameters": ["speed_kph"], "values": [...], "msg"}` with
    the value of every job in order, so a client can show which job differs.
    """
    warnings: list[dict[str, Any]] = []

    def add(condition: str, parameters: list[str], values: list[Any], texts: list[str]) -> None:
        listing = ", ".join(
            f"{text} (job {job.job_id})" for job, text in zip(jobs, texts, strict=True)
        )
        warnings.append(
            {
                "condition": condition,
                "parameters": parameters,
                "values": values,
                "msg": f"{condition} differs: {listing}",
            }
        )

    kinds = [job.kind for job in jobs]
    if len(set(kinds)) > 1:
        add("kind", ["kind"], kinds, kinds)
    grouped: dict[str, list[str]] = {}
    keys: list[str] = []
    for job in jobs:
        keys += [key for key in job.params if key not in keys]
    for key in keys:
        grouped.setdefault(CONDITION_OF_PARAMETER.get(key, key), []).append(key)
    for condition, parameters in grouped.items():
        if condition == "throttle mode":
            modes = [_throttle_mode(job.params) for job in jobs]
            if len(set(modes)) > 1:
                add(condition, parameters, modes, [m or "none" for m in modes])
            continue
        values = [{key: job.params.get(key) for key in parameters} for job in jobs]
        if all(v == values[0] for v in values[1:]):
            continue
        texts = [
            ", ".join(
                _describe(key, v[key])
                if len(parameters) == 1
                else f"{key} {_describe(key, v[key])}"
                for key in parameters
                if key in job.params
            )
            or "none"
            for job, v in zip(jobs, values, strict=True)
        ]
        shown = [v[parameters[0]] for v in values] if len(parameters) == 1 else values
        add(condition, parameters, shown, texts)
    versions = [job.solver_version for job in jobs]
    if len(set(versions)) > 1:
        add("solver version", ["solver_version"], versions, [str(v) for v in versions])
    return warnings
