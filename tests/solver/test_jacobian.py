"""The Newton Jacobian built from the tyres' analytic partials against central differences of
the full equations, and one tyre call per car against one per axle."""

from __future__ import annotations

import numpy as np
import pytest

from cornerlab.setup import vehicle_from_file
from cornerlab.solver.core import _jacobian, model_states
from cornerlab.solver.model import N_UNKNOWNS, PointInputs, VehicleModel

from .conftest import DEG, EXAMPLES

SPEED = 100 / 3.6


def _points(model: VehicleModel, target_accel: bool) -> tuple[PointInputs, np.ndarray]:
    """Nine points in the linear range and near the limit, at a state off the solution."""
    beta = np.repeat(np.array([-4.0, 0.5, 5.0]) * DEG, 3)
    steer = np.tile(np.array([-3.0, 1.0, 4.0]) * DEG, 3)
    m = beta.size
    speed = np.full(m, SPEED)
    rack = model.rack_from_steer(steer) if model.steer_table is not None else np.full(m, np.nan)
    inputs = PointInputs(speed, beta, steer, rack, np.full(m, 0.2), np.zeros(m), target_accel)
    x = model.initial_guess(inputs)
    x[:, 2:6] = np.array([0.01, -0.005, 0.02, 0.015])
    x[:, 6] = 0.02 * model.moment_scale
    return inputs, x


@pytest.mark.parametrize("name", ["rwd-gt-car.json", "gt-car-tabled.json"])
@pytest.mark.parametrize("target_accel", [True, False])
def test_jacobian_matches_central_differences(name: str, target_accel: bool) -> None:
    model = VehicleModel(vehicle_from_file(EXAMPLES / name))
    inputs, x = _points(model, target_accel)
    state = np.zeros((x.shape[0], 2), dtype=int) + model_states(model)
    ev0 = model.evaluate(x, inputs, state, partials=True)
    jac, _ = _jacobian(model, x, inputs, state, ev0)
    numeric = np.empty_like(jac)
    for col in range(N_UNKNOWNS):
        unit = model.moment_scale if col == 6 else 1.0
        h = 1e-5 * np.maximum(unit, np.abs(x[:, col]))
        up, down = x.copy(), x.copy()
        up[:, col] += h
        down[:, col] -= h
        diff = (
            model.evaluate(up, inputs, state).residual
            - model.evaluate(down, inputs, state).residual
        )
        numeric[:, :, col] = diff / (2 * h[:, None])
    # Both are scaled residuals per unit of each unknown. The analytic columns difference the
    # non-tyre parts forward with 1e-7 steps and hold the tyre's speed parameter (a column of
    # r moves the wheels' speeds, which MF 6.1 uses only through its low-speed terms); the
    # central differences err by O(h^2). 1e-4 of each row's largest entry covers both, and
    # is far below the 1e-2 a Jacobian missing a chain-rule term (a load or camber path)
    # would show.
    scale = np.max(np.abs(numeric), axis=2, keepdims=True)
    assert np.all(np.abs(jac - numeric) <= 1e-4 * scale)


def test_one_tyre_call_per_car_equals_one_per_axle() -> None:
    model = VehicleModel(vehicle_from_file(EXAMPLES / "rwd-gt-car.json"))
    assert model.shared_tyre
    rng = np.random.default_rng(1)
    m = 50
    fz = rng.uniform(500.0, 8000.0, (m, 4))
    kappa = rng.uniform(-0.1, 0.1, (m, 4))
    alpha = rng.uniform(-0.15, 0.15, (m, 4))
    gamma = rng.uniform(-0.05, 0.05, (m, 4))
    speed = np.full((m, 4), SPEED)
    shared = model._tyres(fz, kappa, alpha, gamma, speed, True, partials=True)
    model.shared_tyre = False
    apart = model._tyres(fz, kappa, alpha, gamma, speed, True, partials=True)
    # Elementwise the same operations; only the array lengths differ (numpy's vector loops may
    # round a transcendental function's last bit differently in their tails).
    for a, b in zip(shared[:4], apart[:4], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-9)
    assert shared[4] is not None and apart[4] is not None
    for a, b in zip(
        (shared[4].forces, shared[4].partials), (apart[4].forces, apart[4].partials), strict=True
    ):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-9)


@pytest.mark.parametrize("name", ["rwd-gt-car.json", "fwd-touring-car.json"])
def test_slip_columns_equal_the_residuals_of_one_wheel(name: str) -> None:
    """The slip-ratio columns formed entry by entry equal `residuals(linear_only=True)` of one
    wheel's partials at a time, for every differential state (open, locked, both slipping)."""
    model = VehicleModel(vehicle_from_file(EXAMPLES / name))
    rng = np.random.default_rng(12)
    m = 8
    partials = [rng.normal(scale=1e4, size=(m, 4)) for _ in range(5)]
    speed = rng.uniform(0.05, 60.0, m)
    state = np.stack([np.arange(m) % 4, (np.arange(m) + 1) % 4], axis=-1)
    columns = model.slip_columns(*partials, speed, state)
    zero = np.zeros(m)
    for wheel in range(4):
        e = np.zeros(4)
        e[wheel] = 1.0
        one = [d * e for d in partials]
        expected = model.residuals(
            *one, zero, zero, zero, zero, speed, zero, zero, state, linear_only=True
        )
        # The same operations on the same numbers (each sum holds one term): equal exactly.
        np.testing.assert_array_equal(columns[:, :, wheel], expected)
