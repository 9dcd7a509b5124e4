"""Property tests (issue 17): every kind's physics over its parameters within their bounds, on
the example setups. No exception, ever; every point, target or envelope that has no answer says
why with a status.

The bounds are the job parameters' (speeds 1-500 km/h, angles +-45 deg, throttle +-1, a_t
+-30 m/s^2, ay and ax +-50 m/s^2, radii 5-5000 m, 1-41 tangential levels), written here so the
test does not depend on how the job layer checks them. Example counts are bounded: each example
is a solve of its own.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cornerlab.gg import gg_envelopes
from cornerlab.handling import circular_test, single_track, yaw_rate_gain
from cornerlab.setup import vehicle_from_file
from cornerlab.solver import CONVERGED, STATUS_NAMES, OperatingPoints, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.trim import BRANCH_NAMES, TRIM_CONVERGED, TRIM_STATUS_NAMES, trim
from cornerlab.units import MPS_PER_KPH, RAD_PER_DEG
from cornerlab.vehicle import Vehicle
from cornerlab.weight_transfer import linear_breakdown, solver_breakdown
from cornerlab.ymd import yaw_moment_diagram

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "setups"
SETUPS = ("rwd-gt-car", "fwd-touring-car", "formula-student", "gt-car-tabled")
MAX_SPEED_KPH = 500.0
MAX_ANGLE_DEG = 45.0
MAX_ACCEL = 30.0
MAX_WT_ACCEL = 50.0
MAX_LEVELS = 41

SETTINGS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
"""Bounded and reproducible: a fixed example sequence, no per-example deadline (a solve takes
up to seconds on a loaded machine)."""


@cache
def vehicle(name: str) -> Vehicle:
    return vehicle_from_file(EXAMPLES / f"{name}.json")


setups = st.sampled_from(SETUPS)
speeds_kph = st.one_of(st.sampled_from([1.0, 5.0, MAX_SPEED_KPH]), st.floats(1.0, MAX_SPEED_KPH))
angles = st.floats(-MAX_ANGLE_DEG, MAX_ANGLE_DEG)
throttles = st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(-1.0, 1.0))
accels = st.one_of(st.sampled_from([-MAX_ACCEL, 0.0, MAX_ACCEL]), st.floats(-MAX_ACCEL, MAX_ACCEL))
longitudinal = st.one_of(
    st.builds(lambda u: {"throttle": u}, throttles),
    st.builds(lambda a: {"tangential_accel": a}, accels),
)


@st.composite
def axes(draw: st.DrawFn, lo: float, hi: float, max_count: int = 4) -> np.ndarray:
    """A range {start, stop, count} within [lo, hi], in either direction; one point where
    count is 1 (start = stop)."""
    count = draw(st.integers(1, max_count))
    start = draw(st.floats(lo, hi))
    stop = start if count == 1 else draw(st.floats(lo, hi).filter(lambda x: x != start))
    return np.linspace(start, stop, count)


def assert_points_say_why(pts: OperatingPoints) -> None:
    """Every point is converged with finite values, or NaN with a known failure status."""
    assert set(np.unique(pts.status)) <= set(STATUS_NAMES)
    np.testing.assert_array_equal(pts.converged, pts.status == CONVERGED)
    ok = pts.converged
    assert np.all(np.isfinite(pts.lateral_accel[ok])) and np.all(np.isfinite(pts.fz[ok]))
    assert np.all(np.isnan(pts.lateral_accel[~ok])) and np.all(np.isnan(pts.yaw_moment[~ok]))


def steer_inputs(name: str, steer_deg: np.ndarray, rack_share: float | None) -> dict:
    """Road-wheel angles, or for the tabled car (with rack_share) rack travel within the steer
    table's range: a rack beyond it is bad input (an error naming the range), not a point."""
    if rack_share is None or name != "gt-car-tabled":
        return {"steer": steer_deg * RAD_PER_DEG}
    model = VehicleModel(vehicle(name))
    return {"rack": rack_share * model.rack_axis[-1] * steer_deg / MAX_ANGLE_DEG}


@SETTINGS
@given(
    setups,
    speeds_kph,
    axes(-MAX_ANGLE_DEG, MAX_ANGLE_DEG),
    axes(-MAX_ANGLE_DEG, MAX_ANGLE_DEG),
    longitudinal,
    st.one_of(st.none(), st.floats(0.0, 1.0)),
)
def test_ymd_never_raises(name, speed, beta, steer, condition, rack_share) -> None:  # type: ignore[no-untyped-def]
    v = vehicle(name)
    second = steer_inputs(name, steer, rack_share)
    pts, metrics = yaw_moment_diagram(
        v,
        speed * MPS_PER_KPH,
        beta * RAD_PER_DEG,
        second.get("steer", np.zeros(0)),
        rack=second.get("rack"),
        **condition,
    )
    assert pts.converged.shape == (beta.size, steer.size)
    assert_points_say_why(pts)
    # Metrics are numbers or NaN, never an error; a trimmed limit comes from converged points.
    if np.isfinite(metrics.max_trim_ay):
        assert np.any(pts.converged)


@SETTINGS
@given(setups, speeds_kph, angles, angles, longitudinal)
def test_solve_never_raises(name, speed, beta, steer, condition) -> None:  # type: ignore[no-untyped-def]
    pts = solve_points(
        vehicle(name), speed * MPS_PER_KPH, beta * RAD_PER_DEG, steer * RAD_PER_DEG, **condition
    )
    assert_points_say_why(pts)


GG_STATUSES = {"ok", "beyond_top_speed", "no_lateral_trim", "no_trim"}
LIMITS = {"tyres", "powertrain", "brakes", "steering", None}


@settings(SETTINGS, max_examples=6)
@given(
    setups,
    st.lists(speeds_kph, min_size=1, max_size=3),
    st.one_of(st.sampled_from([1, 2]), st.integers(1, 5)),
)
def test_gg_never_raises(name, speed_list, levels) -> None:  # type: ignore[no-untyped-def]
    assert levels <= MAX_LEVELS
    envelopes = gg_envelopes(vehicle(name), np.array(speed_list) * MPS_PER_KPH, ax_levels=levels)
    assert len(envelopes) == len(speed_list)
    for env in envelopes:
        assert env.status in GG_STATUSES
        assert (env.reason is None) == (env.status == "ok")
        assert set(env.limit) <= LIMITS
        assert len(env.tangential_accel) == len(env.side) == len(env.limit)
        if env.status == "ok":
            assert np.isfinite(env.drive_limit) and np.isfinite(env.braking_limit)


@settings(SETTINGS, max_examples=12)
@given(
    setups,
    speeds_kph,
    st.floats(-MAX_WT_ACCEL, MAX_WT_ACCEL),
    st.one_of(st.just(0.0), st.floats(-MAX_WT_ACCEL, MAX_WT_ACCEL)),
)
def test_wt_never_raises(name, speed, ay, ax) -> None:  # type: ignore[no-untyped-def]
    v = vehicle(name)
    linear = linear_breakdown(v, speed * MPS_PER_KPH, ay, ax)
    assert np.all(np.isfinite(linear.wheel_loads))
    solved = solver_breakdown(v, speed * MPS_PER_KPH, ay, ax)
    assert solved.status.split(" ")[0] in TRIM_STATUS_NAMES.values()
    assert (solved.breakdown is not None) == solved.converged
    assert solved.branch in BRANCH_NAMES.values()


@settings(SETTINGS, max_examples=8)
@given(setups, st.lists(speeds_kph, min_size=1, max_size=3), st.floats(-MAX_WT_ACCEL, MAX_WT_ACCEL))
def test_trim_never_raises(name, speed_list, ay) -> None:  # type: ignore[no-untyped-def]
    res = trim(vehicle(name), np.array(speed_list) * MPS_PER_KPH, ay)
    assert set(np.unique(res.status)) <= set(TRIM_STATUS_NAMES)
    np.testing.assert_array_equal(res.converged, res.status == TRIM_CONVERGED)
    assert np.all(np.isfinite(res.beta[res.converged]))
    assert np.all(np.isnan(res.beta[~res.converged]))
    assert set(np.unique(res.branch)) <= set(BRANCH_NAMES)


@settings(SETTINGS, max_examples=5)
@given(
    setups,
    st.one_of(st.sampled_from([5.0, 5000.0]), st.floats(5.0, 5000.0)),
    st.lists(speeds_kph, min_size=1, max_size=5),
)
def test_handling_never_raises(name, radius, gain_speeds) -> None:  # type: ignore[no-untyped-def]
    v = vehicle(name)
    track = single_track(v)
    speeds = np.array(gain_speeds) * MPS_PER_KPH
    gain = yaw_rate_gain(v.wheelbase, track.understeer_gradient, speeds)
    assert gain.shape == (len(gain_speeds),)
    circle = circular_test(v, radius)
    # Every point of the steer curve is a converged trim; the limit is the last of them.
    assert np.all(np.isfinite(circle.steer))
    assert np.isnan(circle.limit) or circle.limit == circle.lateral_accel[-1]
