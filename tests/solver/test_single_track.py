"""With linear tyres and small angles the solver reduces to the linear single-track model."""

from __future__ import annotations

import numpy as np

from cornerlab.solver import solve_points
from cornerlab.tyre import LinearTyre
from cornerlab.ymd import yaw_moment_diagram

from .conftest import DEG, linear_car

C_TYRE = 80_000.0  # [N/rad] per tyre
SPEED = 27.78  # [m/s]


def single_track(
    beta: np.ndarray,
    delta: np.ndarray,
    c_f: float,
    c_r: float,
    a: float,
    b: float,
    m: float,
    v: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Linear single-track ay and yaw moment with ISO slip angles (Fy = -C alpha)."""
    r = (c_f * delta - (c_f + c_r) * beta) / (m * v + (a * c_f - b * c_r) / v)
    fy_f = -c_f * (beta + a * r / v - delta)
    fy_r = -c_r * (beta - b * r / v)
    return v * r, a * fy_f - b * fy_r


def test_ymd_matches_single_track_point_by_point() -> None:
    car = linear_car()
    beta = np.linspace(-0.5, 0.5, 7) * DEG
    delta = np.linspace(-0.5, 0.5, 7) * DEG
    pts = solve_points(car, SPEED, beta[:, None], delta[None, :], throttle=0.0)
    assert pts.converged.all()
    a, b = car.mass.cg_to_front_axle, car.cg_to_rear_axle
    ay, n = single_track(
        beta[:, None], delta[None, :], 2 * C_TYRE, 2 * C_TYRE, a, b, car.mass.total, SPEED
    )
    # Below 0.5 deg the four-wheel model differs from the single track only by second-order
    # terms: cos/atan of the angles (~(0.01 rad)^2 = 1e-4) and the r*y/V spread between left and
    # right wheels, which cancels to first order; 1e-3 of the largest value bounds both.
    np.testing.assert_allclose(pts.lateral_accel, ay, rtol=0, atol=1e-3 * np.abs(ay).max())
    np.testing.assert_allclose(pts.yaw_moment, n, rtol=0, atol=1e-3 * np.abs(n).max())


def test_understeer_gradient_matches_linear_theory() -> None:
    # A front-light car with a stiffer rear axle understeers; a softer rear oversteers.
    for c_f, c_r in ((60_000.0, 90_000.0), (90_000.0, 60_000.0)):
        car = linear_car(
            front_tyre=LinearTyre(cornering_stiffness=c_f, longitudinal_stiffness=150_000.0),
            rear_tyre=LinearTyre(cornering_stiffness=c_r, longitudinal_stiffness=150_000.0),
        )
        # 15 m/s keeps the oversteering car well below its critical speed (33 m/s), so every
        # iso-steer line crosses N = 0 inside the grid.
        grid = np.linspace(-1.0, 1.0, 9) * DEG
        _, metrics = yaw_moment_diagram(car, 15.0, 3 * grid, grid, throttle=0.0)
        a, b, m, length = car.mass.cg_to_front_axle, car.cg_to_rear_axle, car.mass.total, 2.6
        expected = (m / length) * (b / (2 * c_f) - a / (2 * c_r))  # [rad/(m/s^2)]
        # The trim line is interpolated linearly between grid points of a linear model, so the
        # only error is the small-angle one (< 0.1 %); 0.5 % leaves margin for the fit.
        np.testing.assert_allclose(metrics.understeer_gradient, expected, rtol=5e-3)


def test_stable_trim_limit_of_an_understeering_linear_car_is_its_trim_limit() -> None:
    car = linear_car(
        front_tyre=LinearTyre(cornering_stiffness=60_000.0, longitudinal_stiffness=150_000.0),
        rear_tyre=LinearTyre(cornering_stiffness=90_000.0, longitudinal_stiffness=150_000.0),
    )
    grid = np.linspace(-1.0, 1.0, 9) * DEG
    _, metrics = yaw_moment_diagram(car, 15.0, 3 * grid, grid, throttle=0.0)
    # An understeering linear car is statically stable everywhere (dN/d(beta) > 0 with ISO
    # signs), so its stable and overall trimmed limits are the same trim point.
    assert all(t.stability > 0 for t in metrics.trim_line)
    assert metrics.max_stable_trim_ay == metrics.max_trim_ay
    assert metrics.max_stable_trim_ay_right == metrics.max_trim_ay_right
