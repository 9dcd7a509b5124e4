"""The LSD second stage inside the first stage's Newton call (the fast path)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cornerlab import records
from cornerlab.driveline import LOCKED
from cornerlab.solver import core, solve_points
from cornerlab.solver.model import PointInputs, VehicleModel
from cornerlab.vehicle import Vehicle

from .conftest import DEG


@pytest.fixture(scope="module")
def grid(reference_vehicles: dict[str, Vehicle]) -> tuple[VehicleModel, PointInputs]:
    """The RWD GT car (rear LSD) at 100 km/h over beta, steer +-8 deg: inside and beyond the
    locking limit."""
    model = VehicleModel(reference_vehicles["rwd-gt-car.json"])
    g = np.linspace(-8.0, 8.0, 9) * DEG
    beta, steer = (a.reshape(-1) for a in np.meshgrid(g, g, indexing="ij"))
    m = beta.size
    nan = np.full(m, np.nan)
    return model, PointInputs(np.full(m, 100 / 3.6), beta, steer, nan, nan, np.zeros(m), True)


def test_second_stage_in_the_first_call_equals_a_run_of_its_own(
    grid: tuple[VehicleModel, PointInputs],
) -> None:
    model, inputs = grid
    m = inputs.speed.size
    x0 = model.initial_guess(inputs)
    state = np.zeros((m, 2), dtype=int) + core.model_states(model)
    merged = core.newton(model, inputs, x0, state, lsd_stages=True)
    # The two stages as separate calls: locked; then, where the locked torque difference
    # exceeds the limit, slipping from the locked solution; then from free-rolling wheels
    # where that failed or a wheel's torque falls with its slip.
    locked = core.newton(model, inputs, x0, state)
    assert locked.evaluation is not None
    new_state, over = core._lsd_violations(model, locked.evaluation, locked.diff_state)
    idx = np.flatnonzero(over & locked.converged)
    assert idx.size > 0  # the grid reaches beyond the locking limit
    sub = records.take(inputs, idx)
    second = core.newton(model, sub, locked.x[idx], new_state[idx])
    retry = np.flatnonzero(
        ~second.converged | core._falling_torque(model, second.evaluation, idx.size)
    )
    if retry.size:
        again = core.newton(
            model,
            records.take(sub, retry),
            core._free_rolling(locked.x[idx[retry]]),
            new_state[idx[retry]],
        )
        core._merge(second, retry, again, only_converged=False)
    core._merge(locked, idx, second, only_converged=False)
    assert merged.second_stage is not None
    np.testing.assert_array_equal(merged.second_stage, over & locked.converged)
    np.testing.assert_array_equal(merged.diff_state, locked.diff_state)
    np.testing.assert_array_equal(merged.status, locked.status)
    np.testing.assert_array_equal(merged.iterations, locked.iterations)
    # The same steps per point; only which points share a numpy call differs, which moves the
    # last bits of a sum or a product (a point alone and in a batch differ by ~1e-15).
    scale = np.maximum(np.abs(locked.x).max(axis=0), 1.0)
    np.testing.assert_allclose(merged.x / scale, locked.x / scale, rtol=0.0, atol=1e-12)


def test_second_stage_costs_no_newton_call_of_its_own(
    grid: tuple[VehicleModel, PointInputs], monkeypatch: pytest.MonkeyPatch
) -> None:
    model, inputs = grid
    calls: list[int] = []
    solve = core.solve_newton

    def counted(system: Any, x0: np.ndarray, **kwargs: Any) -> Any:
        calls.append(x0.shape[0])
        return solve(system, x0, **kwargs)

    monkeypatch.setattr(core, "solve_newton", counted)
    g = np.linspace(-8.0, 8.0, 9) * DEG
    pts = solve_points(model, 100 / 3.6, g[:, None], g[None, :], tangential_accel=0.0)
    # Every point has its equilibrium, some with the clutch slipping: one call solved them all
    # (a closed-form chassis calls no Newton iteration of its own).
    assert pts.converged.all()
    assert np.any(pts.diff_state[..., 1] != LOCKED)
    assert calls == [inputs.speed.size]
