"""Trim solver: targets met with N = 0, vectorised, flagged beyond the limit, single-track check."""

from __future__ import annotations

import numpy as np
import pytest

from cornerlab.handling import single_track
from cornerlab.solver import THROTTLE_LIMIT
from cornerlab.trim import TOLERANCE, TRIM_CONVERGED, TRIM_NOT_SOLVED, trim, trim_circle
from cornerlab.vehicle import GRAVITY, Vehicle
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
