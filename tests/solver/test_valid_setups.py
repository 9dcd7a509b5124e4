"""Property: a setup the schema accepts never makes the solver raise.

Setups are drawn by `tests.setup.strategies.valid_setups` with every field anywhere within its
bounds, tables included. Each is converted as the service converts it and solved over a small
grid of speed, body slip, steer and throttle, and over a target tangential acceleration: no
exception, and every point either converged (finite, wheel loads consistent with the lift
flags) or NaN with a failure status. The number of examples is bounded for `make test`
(`CORNERLAB_PROPERTY_EXAMPLES`, default 30, derandomised so a run is reproducible); set it
higher to search further.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings

from cornerlab.setup import Setup, parse_setup, to_vehicle
from cornerlab.solver import CONVERGED, STATUS_NAMES, solve_points
from cornerlab.solver.model import VehicleModel
from tests.setup.strategies import valid_setups

EXAMPLES = int(os.environ.get("CORNERLAB_PROPERTY_EXAMPLES", "30"))
PROPERTY = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=os.environ.get("CORNERLAB_PROPERTY_RANDOM", "") == "",
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# One call solves every combination (throttle broadcasts too): the cost of a setup is its
# slowest point, so more points add little and more calls add a lot.
SPEED_MPS = np.array([3.0, 40.0])[:, None, None, None]
BETA_RAD = np.array([-0.12, 0.05])[None, :, None, None]
STEER_RAD = np.array([-0.08, 0.15])[None, None, :, None]
THROTTLE = np.array([-1.0, 0.0, 0.6])[None, None, None, :]


def _walk_bounds(schema: dict[str, Any], defs: dict[str, Any], path: str, out: list[str]) -> None:
    """Paths of every number without a lower or upper bound, list without a length limit,
    and string without a length limit or a fixed set of values."""
    if "$ref" in schema:
        _walk_bounds(defs[schema["$ref"].rsplit("/", 1)[-1]], defs, path, out)
        return
    for key in ("anyOf", "oneOf", "allOf"):
        for option in schema.get(key, []):
            _walk_bounds(option, defs, path, out)
    kind = schema.get("type")
    if {"const", "enum"} & set(schema):
        return
    if kind in ("number", "integer"):
        low = "minimum" in schema or "exclusiveMinimum" in schema
        high = "maximum" in schema or "exclusiveMaximum" in schema
        if not (low and high):
            out.append(path)
    elif kind == "array":
        if "maxItems" not in schema:
            out.append(path)
        _walk_bounds(schema.get("items", {}), defs, f"{path}[]", out)
    elif kind == "string":
        if "maxLength" not in schema:
            out.append(path)
    elif kind == "object":
        if "additionalProperties" in schema and isinstance(schema["additionalProperties"], dict):
            if "maxProperties" not in schema:
                out.append(path)
            _walk_bounds(schema["additionalProperties"], defs, f"{path}.*", out)
        for name, child in schema.get("properties", {}).items():
            _walk_bounds(child, defs, f"{path}.{name}".lstrip("."), out)


def test_every_setup_field_has_a_lower_and_an_upper_bound() -> None:
    schema = Setup.model_json_schema()
    unbounded: list[str] = []
    _walk_bounds(schema, schema.get("$defs", {}), "", unbounded)
    assert unbounded == [], unbounded


def _check_points(points: Any, label: str) -> None:
    converged = np.asarray(points.converged)
    status = np.asarray(points.status)
    assert converged.shape == status.shape, label
    assert set(np.unique(status).tolist()) <= set(STATUS_NAMES), label
    assert np.array_equal(converged, status == CONVERGED), label
    good = converged
    for name in ("lateral_accel", "yaw_moment", "tangential_accel", "roll", "throttle"):
        values = np.asarray(getattr(points, name))
        assert np.all(np.isfinite(values[good])), (label, name)
        assert np.all(np.isnan(values[~good])), (label, name)
    fz = np.asarray(points.fz)
    lift = np.asarray(points.wheel_lift)
    assert np.all(np.isfinite(fz[good])), label
    # A converged wheel either carries load or is flagged lifted: no silent near-zero wheel.
    carried = fz[good] > 0.0
    assert np.all(carried | lift[good]), (label, fz[good][~(carried | lift[good])])


@PROPERTY
@given(valid_setups())
def test_valid_setups_never_raise_in_the_solver(
    drawn: tuple[dict[str, Any], dict[str, str]],
) -> None:
    body, tyres = drawn
    setup = parse_setup(body)
    vehicle = to_vehicle(setup, tyre_text=tyres.__getitem__)
    model = VehicleModel(vehicle)
    steer: Any = STEER_RAD
    if model.steer_table is not None:
        # With a steer table, ask for road-wheel angles the table reaches (others are refused
        # up front as arguments, not per point).
        low, high = model.mean_steer_axis[0], model.mean_steer_axis[-1]
        steer = np.clip(STEER_RAD, 0.9 * low, 0.9 * high)
    points = solve_points(model, SPEED_MPS, BETA_RAD, steer, throttle=THROTTLE)
    _check_points(points, "throttle")
    targets = solve_points(model, SPEED_MPS, BETA_RAD, steer, tangential_accel=1.5)
    _check_points(targets, "a_t 1.5")


def test_steer_tables_at_the_least_rise_build_and_invert() -> None:
    """Left and right steer tables rising by twice the schema's least step (2e-6 deg: 60.000001
    - 60 rounds just under 1e-6) over the longest segment of the stroke: the model builds (its
    2,001 samples of the mean angle still rise) and rack_from_steer inverts steer_from_rack."""
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "setups" / "rwd-gt-car.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    table = {
        "wheel_travel_mm": [-10.0, 0.0, 10.0],
        "rack_travel_mm": [-10.0, 0.0, 10.0, 200.0],
        "steer_deg": [[low, 0.0, 60.0, 60.000002] for low in (-6.5, -6.0, -5.5)],
    }
    data["suspension"]["front"]["tables"] = {"steer": table, "steer_right": table}
    model = VehicleModel(to_vehicle(parse_setup(data), base_dir=path.parent))
    assert np.all(np.diff(model.mean_steer_axis) > 0.0)
    rack = np.array([-0.009, 0.0, 0.005, 0.1, 0.199])
    # The inversion is linear between samples of a piecewise-linear curve, so it is exact up
    # to rounding; on the flat last segment (2e-6 deg over 190 mm, d(rack)/d(steer) ~5e6 m/rad)
    # a few ulps of the ~1 rad angle are ~1e-9 m of rack: 1e-6 m leaves a margin of ~1000.
    back = model.rack_from_steer(model.steer_from_rack(rack))
    np.testing.assert_allclose(back, rack, atol=1e-6)
