"""Equilibrium, symmetry and kinematics of solved points with Magic Formula tyres."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.solver import CONVERGED, solve_points
from cornerlab.vehicle import GRAVITY, Vehicle

from .conftest import DEG, gt_tyre, linear_car


@pytest.fixture(scope="module")
def gt_car() -> Vehicle:
    tyre = gt_tyre()
    car = linear_car(tyre, diff="lsd")
    return dataclasses.replace(
        car,
        aero=dataclasses.replace(car.aero, downforce_area=2.2, drag_area=0.85),
        front=dataclasses.replace(
            car.front, static_camber=-3.8 * DEG, static_toe=-0.05 * DEG, camber_per_roll=0.6
        ),
        rear=dataclasses.replace(
            car.rear, static_camber=-3.0 * DEG, static_toe=0.15 * DEG, camber_per_roll=0.7
        ),
        steering=dataclasses.replace(car.steering, ackermann_percent=10.0),
    )


GRID = np.linspace(-6, 6, 9) * DEG
SPEED = 100 / 3.6


@pytest.fixture(scope="module")
def solved(gt_car: Vehicle):  # type: ignore[no-untyped-def]
    return solve_points(gt_car, SPEED, GRID[:, None], GRID[None, :], tangential_accel=0.0)


def test_all_points_converge(solved) -> None:  # type: ignore[no-untyped-def]
    assert np.all(solved.status == CONVERGED)


def test_wheel_loads_sum_to_weight_plus_downforce(gt_car: Vehicle, solved) -> None:  # type: ignore[no-untyped-def]
    downforce = 0.5 * 1.2 * 2.2 * SPEED**2
    total = solved.fz.sum(axis=-1)
    # The load model is closed-form: the sum holds to rounding.
    np.testing.assert_allclose(total, gt_car.mass.total * GRAVITY + downforce, rtol=1e-12)


def test_lateral_balance_perpendicular_to_velocity(gt_car: Vehicle, solved) -> None:  # type: ignore[no-untyped-def]
    b = solved.beta[..., None]
    f_perp = (-solved.fx * np.sin(b) + solved.fy * np.cos(b)).sum(axis=-1)
    m_v_r = gt_car.mass.total * SPEED * solved.yaw_rate
    # Converged to 1e-10 of m g; allow 1e-8 m g (0.1 mN) for the final evaluation's rounding.
    np.testing.assert_allclose(f_perp, m_v_r, rtol=0, atol=1e-8 * gt_car.mass.total * GRAVITY)
    np.testing.assert_allclose(solved.lateral_accel, SPEED * solved.yaw_rate, rtol=1e-12)


def test_yaw_moment_recomputed_from_wheel_forces(gt_car: Vehicle, solved) -> None:  # type: ignore[no-untyped-def]
    x, y = gt_car.wheel_x, gt_car.wheel_y
    n = (x * solved.fy - y * solved.fx + solved.mz).sum(axis=-1)
    np.testing.assert_allclose(solved.yaw_moment, n, rtol=1e-12, atol=1e-9)


def test_slip_angles_follow_wheel_centre_kinematics(gt_car: Vehicle, solved) -> None:  # type: ignore[no-untyped-def]
    x, y = gt_car.wheel_x, gt_car.wheel_y
    r = solved.yaw_rate[..., None]
    b = solved.beta[..., None]
    vx = SPEED * np.cos(b) - r * y
    vy = SPEED * np.sin(b) + r * x
    th = solved.theta
    alpha = np.arctan((-vx * np.sin(th) + vy * np.cos(th)) / (vx * np.cos(th) + vy * np.sin(th)))
    np.testing.assert_allclose(solved.alpha, alpha, rtol=0, atol=1e-12)
    # Rear wheels use the rear track: their lateral offsets are +-tR/2, not +-tF/2.
    assert y[2] == pytest.approx(gt_car.rear.track / 2)


def test_symmetric_car_gives_antisymmetric_diagram(solved) -> None:  # type: ignore[no-untyped-def]
    # Mirroring the tyre file for the right wheels keeps the car symmetric even with the
    # file's conicity and ply-steer terms: N(-beta, -delta) = -N(beta, delta).
    n = solved.yaw_moment
    ay = solved.lateral_accel
    np.testing.assert_allclose(n[::-1, ::-1], -n, rtol=0, atol=1e-6 * np.abs(n).max())
    np.testing.assert_allclose(ay[::-1, ::-1], -ay, rtol=0, atol=1e-6 * np.abs(ay).max())


@pytest.mark.parametrize("shape", [(), (12,), (3, 4)])
def test_vectorised_equals_scalar_path(gt_car: Vehicle, shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(len(shape))
    beta = rng.uniform(-5, 5, shape) * DEG
    steer = rng.uniform(-5, 5, shape) * DEG
    speed = rng.uniform(15, 60, shape)
    pts = solve_points(gt_car, speed, beta, steer, tangential_accel=0.5)
    assert pts.yaw_moment.shape == shape
    assert pts.fz.shape == (*shape, 4)
    for idx in np.ndindex(shape):
        one = solve_points(gt_car, speed[idx], beta[idx], steer[idx], tangential_accel=0.5)
        # Same equations, same tolerance: the batch and the single point converge to the same
        # root within the solver's tolerance (residual < 1e-10 of m g).
        np.testing.assert_allclose(pts.yaw_moment[idx], one.yaw_moment, rtol=1e-7, atol=1e-6)
        np.testing.assert_allclose(pts.lateral_accel[idx], one.lateral_accel, rtol=1e-8)


def test_point_without_equilibrium_is_flagged_not_raised(gt_car: Vehicle) -> None:
    # Full throttle at 40 km/h: 6000 N m at the rear wheels exceeds their grip, so the wheels
    # spin up and there is no steady state; the neighbouring coasting point still solves.
    pts = solve_points(gt_car, 40 / 3.6, 0.0, 0.0, throttle=np.array([1.0, 0.0]))
    assert not pts.converged[0]
    assert pts.status[0] != CONVERGED
    assert np.isnan(pts.lateral_accel[0]) and np.isnan(pts.fz[0]).all()
    assert pts.converged[1]


def test_target_acceleration_beyond_the_powertrain_is_flagged(gt_car: Vehicle) -> None:
    # 370 kW cannot give 8 m/s^2 at 200 km/h (that needs ~ 1300 kg * 8 * 55.6 = 580 kW).
    pts = solve_points(gt_car, 200 / 3.6, 0.0, 0.0, tangential_accel=8.0)
    assert not pts.converged
    assert np.isnan(pts.throttle)


def test_bad_inputs_raise_with_the_field_name(gt_car: Vehicle) -> None:
    with pytest.raises(ValueError, match="speed"):
        solve_points(gt_car, -1.0, 0.0, 0.0, throttle=0.0)
    with pytest.raises(ValueError, match="throttle"):
        solve_points(gt_car, 20.0, 0.0, 0.0, throttle=1.5)
    with pytest.raises(ValueError, match="exactly one"):
        solve_points(gt_car, 20.0, 0.0, 0.0)


def test_negative_camber_thrusts_point_inboard_and_cancel(gt_car: Vehicle) -> None:
    # Straight ahead, no toe: each front tyre's camber thrust points inboard (left wheel to
    # the right, right wheel to the left) and the pair cancels (SPEC §2 camber convention).
    car = dataclasses.replace(
        gt_car,
        front=dataclasses.replace(gt_car.front, static_camber=-3.0 * DEG, static_toe=0.0),
        rear=dataclasses.replace(gt_car.rear, static_camber=0.0, static_toe=0.0),
    )
    pts = solve_points(car, 30.0, 0.0, 0.0, throttle=0.0)
    assert pts.converged
    fl, fr = float(pts.fy[0]), float(pts.fy[1])
    assert fl < -100.0 and fr > 100.0  # ~3 deg of camber: several hundred N each
    # The mirrored right tyre makes the car exactly symmetric: the thrusts cancel to rounding.
    assert fl + fr == pytest.approx(0.0, abs=1e-6 * abs(fl))
    assert abs(float(pts.yaw_rate)) < 1e-9


def test_body_roll_moves_the_outer_wheel_toward_positive_camber(gt_car: Vehicle) -> None:
    # Left turn: the body leans right (roll > 0) and the outer (right) wheels gain camber
    # (their inclination to the ground grows by camber_per_roll * roll), the inner ones lose it.
    pts = solve_points(gt_car, 100 / 3.6, -1 * DEG, 2 * DEG, tangential_accel=0.0)
    assert pts.lateral_accel > 3.0 and pts.roll > 0.0
    static = np.array([-1, 1, -1, 1]) * np.array(
        [gt_car.front.static_camber] * 2 + [gt_car.rear.static_camber] * 2
    )
    gain = np.array([gt_car.front.camber_per_roll] * 2 + [gt_car.rear.camber_per_roll] * 2)
    np.testing.assert_allclose(pts.gamma, static + gain * pts.roll, rtol=0, atol=1e-12)
    # Right-wheel chassis camber = its ISO inclination: more positive than static.
    assert pts.gamma[1] > static[1] and pts.gamma[3] > static[3]
