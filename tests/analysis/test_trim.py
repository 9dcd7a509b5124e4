"""Trim solver: targets met with N = 0, vectorised, flagged beyond the limit, single-track check."""

from __future__ import annotations

import numpy as np
import pytest

from cornerlab.handling import single_track
from cornerlab.solver import THROTTLE_LIMIT, solve_points
from cornerlab.trim import (
    BRANCH_NAMES,
    BRANCH_STABLE,
    BRANCH_UNSTABLE,
    TOLERANCE,
    TRIM_BEYOND_LIMIT,
    TRIM_CONVERGED,
    TRIM_NOT_SOLVED,
    trim,
    trim_circle,
)
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import yaw_moment_diagram
from tests.analysis.conftest import linear_car


def test_targets_are_met_with_zero_yaw_moment(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    ay = np.array([[1.0, 4.0, 8.0], [-2.0, -6.0, 0.0]])
    res = trim(v, 30.0, ay, tangential_accel=np.array([0.0, -2.0, 1.0]))
    assert res.converged.shape == ay.shape and np.all(res.converged)
    assert np.all(res.status == TRIM_CONVERGED)
    # The stopping test: |ay - target| / g and |N| / (m g L) below the tolerance.
    np.testing.assert_allclose(res.points.lateral_accel, ay, atol=TOLERANCE * GRAVITY)
    scale = v.mass.total * GRAVITY * v.wheelbase
    assert np.all(np.abs(res.points.yaw_moment) < TOLERANCE * scale)
    np.testing.assert_allclose(res.points.tangential_accel[0], [0.0, -2.0, 1.0], atol=1e-8)
    # A symmetric car turns left and right with mirrored steer.
    mirror = trim(v, 30.0, -ay, tangential_accel=np.array([0.0, -2.0, 1.0]))
    np.testing.assert_allclose(mirror.steer, -res.steer, atol=1e-6)


def test_beyond_the_limit_is_flagged_not_raised(vehicles: dict[str, Vehicle]) -> None:
    res = trim(vehicles["fwd-touring-car"], 25.0, np.array([5.0, 30.0]))
    assert res.converged.tolist() == [True, False]
    assert res.status[1] != TRIM_CONVERGED
    assert np.isnan(res.steer[1]) and np.isnan(res.points.lateral_accel[1])


def test_more_drive_than_the_powertrain_has_is_named(vehicles: dict[str, Vehicle]) -> None:
    # 4 m/s^2 of drive at 250 km/h needs about 1.2 MW; the GT car has 370 kW.
    res = trim(vehicles["rwd-gt-car"], 250 / 3.6, 2.0, tangential_accel=4.0)
    assert not res.converged
    assert res.status == TRIM_NOT_SOLVED and res.point_status == THROTTLE_LIMIT


def test_fixed_throttle_solves_the_tangential_acceleration(vehicles: dict[str, Vehicle]) -> None:
    res = trim(vehicles["rwd-gt-car"], 40.0, 6.0, throttle=0.5)
    assert res.converged
    assert res.points.throttle == pytest.approx(0.5, abs=1e-12)
    assert res.points.tangential_accel > 0


def test_circle_holds_the_yaw_rate_of_its_radius() -> None:
    v = linear_car()
    speed = np.array([8.0, 15.0, 20.0])
    res = trim_circle(v, 60.0, speed)
    assert np.all(res.converged)
    # r = V / R and ay = V r = V^2 / R on a circle, to the trim tolerance.
    np.testing.assert_allclose(res.points.yaw_rate, speed / 60.0, rtol=1e-6)


def test_steer_follows_the_single_track_model() -> None:
    # The linear car has load-independent tyres and nothing the single-track model leaves out, so
    # at constant speed delta = L / R + K ay with K from the axle stiffnesses; what is left is the
    # track-width kinematics of the four wheels (inner and outer slip angles), O((t / 2R)^2).
    v = linear_car()
    st = single_track(v)
    speed, ay = 30.0, np.array([1.0, 2.0, 3.0])
    res = trim(v, speed, ay)
    expected = np.arctan(v.wheelbase * ay / speed**2) + st.understeer_gradient * ay
    np.testing.assert_allclose(res.steer, expected, rtol=2e-3)
    with pytest.raises(ValueError, match="radius"):
        trim_circle(v, -5.0, 10.0)


SPEED_120 = 120 / 3.6


def _n_beta(v: Vehicle, beta: float, steer: float) -> float:
    """dN/d(beta) at fixed steer by a central difference of solved points [N m/rad]."""
    h = 1e-4
    pts = solve_points(v, SPEED_120, np.array([beta - h, beta + h]), steer, tangential_accel=0.0)
    assert pts.converged.all()
    return float((pts.yaw_moment[1] - pts.yaw_moment[0]) / (2 * h))


def test_trims_beyond_the_stable_branch_are_found_on_the_unstable_one(
    vehicles: dict[str, Vehicle],
) -> None:
    # Issue 11: the GT car's YMD at 120 km/h holds trims up to ~11.35 m/s^2, its stable branch
    # ends near 10.94 m/s^2. At 11.3 m/s^2 the only trims are drifting ones (beta ~ -6 deg).
    v = vehicles["rwd-gt-car"]
    res = trim(v, SPEED_120, 11.3)
    assert res.converged and res.status == TRIM_CONVERGED
    assert res.branch == BRANCH_UNSTABLE and BRANCH_NAMES[int(res.branch)] == "unstable"
    assert res.points.lateral_accel == pytest.approx(11.3, abs=TOLERANCE * GRAVITY)
    assert abs(res.points.yaw_moment) < TOLERANCE * v.mass.total * GRAVITY * v.wheelbase
    # The branch is the sign of dN/d(beta) at fixed steer: a forward difference of 1e-5 rad
    # against a central one of 1e-4 rad, both far inside the trim line's curvature: 2 %.
    n_beta = _n_beta(v, float(res.beta), float(res.steer))
    assert n_beta < 0
    assert float(res.stability) == pytest.approx(n_beta, rel=0.02)
    # Newton from the kinematic guess alone walks the stable branch and finds nothing here.
    alone = trim(v, SPEED_120, 11.3, search=False)
    assert not alone.converged


def test_the_stable_trim_is_answered_and_the_other_reported(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    res = trim(v, SPEED_120, 10.9)
    assert res.converged and res.branch == BRANCH_STABLE
    assert _n_beta(v, float(res.beta), float(res.steer)) > 0
    assert res.other_branch
    # The other trim holds the same target with N = 0, on the unstable branch.
    other = solve_points(v, SPEED_120, res.other_beta, res.other_steer, tangential_accel=0.0)
    assert other.lateral_accel == pytest.approx(10.9, abs=TOLERANCE * GRAVITY)
    assert abs(other.yaw_moment) < TOLERANCE * v.mass.total * GRAVITY * v.wheelbase
    assert _n_beta(v, float(res.other_beta), float(res.other_steer)) < 0
    assert abs(res.other_beta) > abs(res.beta) + np.radians(2.0)


def test_beyond_the_maximum_trimmed_ay_names_the_limit(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    res = trim(v, SPEED_120, np.array([11.5, -11.5]))
    assert not res.converged.any()
    assert np.all(res.status == TRIM_BEYOND_LIMIT)
    # The limit is the YMD's maximum trimmed ay: here a 0.1 deg grid around the drifting trims
    # (the search refines its coarse grid to 0.5 deg x 0.1-0.3 deg cells: 0.2 % of the value).
    beta = np.radians(np.linspace(-8.5, -4.5, 41))
    steer = np.radians(np.linspace(-1.0, 4.0, 51))
    _, metrics = yaw_moment_diagram(v, SPEED_120, beta, steer, tangential_accel=0.0)
    assert res.max_trim_ay[0] == pytest.approx(metrics.max_trim_ay, rel=2e-3)
    assert res.max_trim_ay[1] == pytest.approx(-res.max_trim_ay[0], rel=1e-9)
    # Just below the limit the trim is found (on the unstable branch).
    below = trim(v, SPEED_120, 0.998 * metrics.max_trim_ay)
    assert below.converged and below.branch == BRANCH_UNSTABLE


def test_wt_reports_the_branch_and_the_limit(vehicles: dict[str, Vehicle]) -> None:
    from cornerlab import compute

    v = vehicles["rwd-gt-car"]
    held = compute.run("wt", v, {"speed_kph": 120.0, "ay_mps2": 11.3})
    assert held["solver_status"] == "converged"
    assert held["solver"]["trim"]["branch"] == "unstable"
    beyond = compute.run("wt", v, {"speed_kph": 120.0, "ay_mps2": 11.5})
    assert beyond["solver"] is None
    assert beyond["solver_status"] == "beyond_max_trim_ay"
    assert 11.3 < beyond["solver_max_trim_ay_mps2"] < 11.5
