"""Drivelines: AWD torque split, LSD ramps on drive and overrun."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.driveline import SLIP_NEGATIVE, SLIP_POSITIVE
from cornerlab.solver import solve_points
from cornerlab.vehicle import GRAVITY, Differential, Powertrain, Vehicle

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


def _wheel_power(car: Vehicle, pts) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Sum of tau_i Omega_i over the driven wheels, with Omega_i recomputed from the kinematics:
    (1 + kappa) v_x / R_e, R_e = R_0 - (R_0 - R_l) / 3, R_l = R_0 - F_z / k_t."""
    r0, kt = car.tyres.unloaded_radius, car.tyres.vertical_stiffness
    r_loaded = r0 - pts.fz / kt
    r_effective = r0 - (r0 - r_loaded) / 3.0
    v = pts.speed[..., None]
    vx = v * np.cos(pts.beta[..., None]) - pts.yaw_rate[..., None] * car.wheel_y
    vy = v * np.sin(pts.beta[..., None]) + pts.yaw_rate[..., None] * car.wheel_x
    vsx = vx * np.cos(pts.theta) + vy * np.sin(pts.theta)
    omega = (1.0 + pts.kappa) * vsx / r_effective
    np.testing.assert_allclose(pts.wheel_angular_speed, omega, rtol=1e-12)
    driven = slice(2, 4)  # a rear-driven car
    return (pts.wheel_torque[..., driven] * omega[..., driven]).sum(axis=-1)


def test_full_throttle_delivers_the_power_at_the_real_wheel_spin(
    reference_vehicles: dict[str, Vehicle],
) -> None:
    car = reference_vehicles["rwd-gt-car.json"]
    speeds = np.array([120.0, 160.0, 200.0, 250.0, 300.0]) / 3.6
    pts = solve_points(car, speeds, 0.0, 0.0, throttle=1.0)
    assert pts.converged.all()
    power = _wheel_power(car, pts)
    # Power-limited at all these speeds (P / Omega < 6000 N m above ~87 km/h): the wheels take
    # exactly max_power_W. The only error is the torque residual, 1e-10 m g R_0 / 4, i.e. 1e-10
    # relative; 1e-6 leaves room for rounding. (The free-rolling cap P R_0 / V gave 101-108 %.)
    np.testing.assert_allclose(power, car.powertrain.max_power, rtol=1e-6)
    # Slip costs drive force: sum Fx V stays below the power by the slip and radius losses.
    assert np.all(pts.fx.sum(axis=-1) * speeds < car.powertrain.max_power)


def test_torque_limit_below_the_power_limit(reference_vehicles: dict[str, Vehicle]) -> None:
    car = reference_vehicles["rwd-gt-car.json"]
    car = dataclasses.replace(
        car, powertrain=dataclasses.replace(car.powertrain, max_wheel_torque=3000.0)
    )
    speeds = np.array([60.0, 100.0, 140.0, 220.0, 280.0]) / 3.6
    pts = solve_points(car, speeds, 0.0, 0.0, throttle=1.0)
    assert pts.converged.all()
    power = _wheel_power(car, pts)
    torque = pts.wheel_torque[:, 2:].sum(axis=-1)
    # 3000 N m reaches the power limit at Omega_d = P / T = 123 rad/s, about 170 km/h: below it
    # the torque cap binds (to the solver's torque tolerance), above it the power cap.
    low, high = speeds < 170 / 3.6, speeds > 170 / 3.6
    np.testing.assert_allclose(torque[low], 3000.0, rtol=1e-8)
    assert np.all(power[low] < 0.99 * car.powertrain.max_power)
    np.testing.assert_allclose(power[high], car.powertrain.max_power, rtol=1e-6)
    assert np.all(torque[high] < 3000.0)


def test_constant_power_closed_form_with_linear_tyres() -> None:
    """Straight line, full power, linear tyres, no aero, rigid radius (k_t -> infinity): the
    driven wheels' power (F_x + f_r F_z)(1 + kappa) V sums to P, so
    a = P / (m V (1 + kappa)) - f_r g, with kappa from the rear tyres' F_x = C kappa and the
    front wheels rolling against f_r F_z: a quadratic in kappa."""
    c = 150_000.0
    f_r = 0.015
    car = linear_car()
    car = dataclasses.replace(
        car,
        tyres=dataclasses.replace(
            car.tyres, vertical_stiffness=1e15, rolling_resistance_coefficient=f_r
        ),
    )
    m, g = car.mass.total, GRAVITY
    length, h, b = car.wheelbase, car.mass.cg_height, car.cg_to_rear_axle
    p = car.powertrain.max_power
    speeds = np.array([30.0, 50.0, 70.0])
    pts = solve_points(car, speeds, 0.0, 0.0, throttle=1.0)
    assert pts.converged.all()
    # m a = 2 C kappa - f_r F_z,front with F_z,front = m g b / L - m a h / L.
    alpha = 2.0 * c / (1.0 - f_r * h / length)
    beta0 = f_r * m * g - f_r * m * g * b / length / (1.0 - f_r * h / length)
    disc = (alpha + beta0) ** 2 - 4.0 * alpha * (beta0 - p / speeds)
    kappa = (-(alpha + beta0) + np.sqrt(disc)) / (2.0 * alpha)
    expected = p / (m * speeds * (1.0 + kappa)) - f_r * g
    np.testing.assert_allclose(pts.kappa[:, 2], kappa, rtol=1e-8)
    # The residuals hold to 1e-10 m g; k_t = 1e15 N/m leaves R_l / R_0 - 1 ~ 1e-11: 1e-8.
    np.testing.assert_allclose(pts.tangential_accel, expected, rtol=1e-8)
    # The free-rolling cap P R_0 / V would give P / (m V) - f_r g: 2-4 % more here.
    assert np.all(pts.tangential_accel < (p / (m * speeds) - f_r * g) * 0.985)
