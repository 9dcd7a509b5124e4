"""Drivelines: AWD torque split, LSD ramps on drive and overrun."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.driveline import SLIP_NEGATIVE, SLIP_POSITIVE
from cornerlab.solver import solve_points
from cornerlab.vehicle import Differential, Powertrain, Vehicle

from .conftest import DEG, gt_tyre, linear_car


@pytest.fixture(scope="module")
def gt_car() -> Vehicle:
    return linear_car(gt_tyre(), diff="lsd")


def test_awd_splits_drive_torque_by_the_front_share(gt_car: Vehicle) -> None:
    car = dataclasses.replace(
        gt_car,
        powertrain=Powertrain("AWD", 370_000.0, 6000.0, 0.4),
        differential_front=Differential("open"),
        differential_rear=Differential("open"),
    )
    pts = solve_points(car, 100 / 3.6, -1 * DEG, np.array([0.0, 1.0]) * DEG, tangential_accel=3.0)
    assert pts.converged.all()
    front = pts.wheel_torque[:, :2].sum(axis=-1)
    rear = pts.wheel_torque[:, 2:].sum(axis=-1)
    # A fixed centre split: 40 % of the drive torque reaches the front axle (to the solver's
    # torque tolerance, 1e-10 of m g R_0 / 4).
    np.testing.assert_allclose(front / (front + rear), 0.4, rtol=1e-8)
    # Open differentials give each wheel of an axle the same torque, even in a corner.
    np.testing.assert_allclose(pts.wheel_torque[1, 0], pts.wheel_torque[1, 1], rtol=1e-8)


def test_coast_ramp_acts_on_overrun(gt_car: Vehicle) -> None:
    powertrain = dataclasses.replace(gt_car.powertrain, engine_braking_torque=600.0)
    results = {}
    for coast in (0.0, 0.8):
        car = dataclasses.replace(
            gt_car,
            powertrain=powertrain,
            differential_rear=Differential("lsd", 20.0, 0.45, coast_ramp_coefficient=coast),
        )
        results[coast] = solve_points(car, 80 / 3.6, -2 * DEG, 2.5 * DEG, throttle=-0.2)
    for pts in results.values():
        assert pts.converged
        assert pts.tangential_accel < 0  # braking with the engine on overrun
        # The differential carries the overrun torque (negative at the rear wheels).
        assert pts.wheel_torque[2:].sum() == pytest.approx(-600.0, rel=1e-6)
    # On overrun the locking limit is P_D + C_coast |tau_Sigma|: 20 N m with coast ramp 0 and
    # 20 + 0.8 * 600 = 500 N m with 0.8. The locked axle would need a ~1 kN m difference here, so
    # the clutch slips at exactly its limit in both cases, and the stronger coupling of the
    # inner and outer wheels changes the yaw moment by several hundred N m.
    for coast, limit in ((0.0, 20.0), (0.8, 500.0)):
        pts = results[coast]
        assert int(pts.diff_state[1]) in (SLIP_POSITIVE, SLIP_NEGATIVE)
        difference = abs(float(pts.wheel_torque[2] - pts.wheel_torque[3]))
        assert difference == pytest.approx(limit, rel=1e-6)
    assert abs(float(results[0.8].yaw_moment - results[0.0].yaw_moment)) > 300.0
