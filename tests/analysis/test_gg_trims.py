"""The g-g's shortcuts give what the long way gives: the maximum trimmed ay located on whole
arrays is the YMD's, a trim's states are the solved points at its (beta, steer), and the trim at
full throttle that holds a level's a_t is the trim at its ay."""

from __future__ import annotations

import numpy as np
import pytest

from cornerlab.gg import _best_trims
from cornerlab.solver import solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.trim import trim, trim_tangential
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import ymd_metrics

DEG = np.pi / 180


@pytest.mark.parametrize(
    ("speed", "tangential_accel", "steer_deg"),
    [(16.7, 0.0, 12.0), (44.4, -9.0, 6.0), (69.4, 1.0, 3.0)],
)
def test_located_trims_are_the_ymd_maxima(
    vehicles: dict[str, Vehicle], speed: float, tangential_accel: float, steer_deg: float
) -> None:
    v = vehicles["rwd-gt-car"]
    beta = np.linspace(-18.0, 18.0, 13) * DEG
    steer = np.linspace(-steer_deg, steer_deg, 15) * DEG
    pts = solve_points(v, speed, beta[:, None], steer[None, :], tangential_accel=tangential_accel)
    metrics = ymd_metrics(beta, steer, pts, v, speed)
    left, right = _best_trims(beta, steer, pts)
    for value, got in ((metrics.max_trim_ay, left), (metrics.max_trim_ay_right, right)):
        assert np.isfinite(value) and got is not None
        expected = next(t for t in metrics.trim_line if t.lateral_accel == value)
        # The same crossings by the same arithmetic: the same numbers to the bit.
        assert got == expected


def test_trim_states_are_the_solved_points(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["fwd-touring-car"]
    ay = np.array([2.0, 6.0, 8.5, -7.0])
    for search in (False, True):
        res = trim(v, 30.0, ay, tangential_accel=0.5, search=search)
        assert np.all(res.converged)
        again = solve_points(v, 30.0, res.beta, res.steer, tangential_accel=0.5)
        # One point solved in another batch: the same equations and iterations, so the same
        # state to rounding (far below the solver's 1e-10 residual).
        for name in ("lateral_accel", "yaw_moment", "throttle", "fz", "kappa"):
            np.testing.assert_allclose(
                getattr(res.points, name), getattr(again, name), rtol=1e-12, atol=1e-9
            )
        assert np.array_equal(res.points.status, again.status)


def test_full_throttle_trim_holding_a_t_is_the_trim_at_its_ay(
    vehicles: dict[str, Vehicle],
) -> None:
    v = vehicles["rwd-gt-car"]
    model = VehicleModel(v)
    speed, ay = 69.4, np.array([9.0, -11.0])
    at_ay = trim(model, speed, ay, throttle=1.0, tolerance=1e-10, search=False)
    assert np.all(at_ay.converged)
    level = at_ay.points.tangential_accel
    held = trim_tangential(
        model,
        speed,
        level,
        throttle=1.0,
        beta0=at_ay.beta + 0.5 * DEG,
        steer0=at_ay.steer - 0.2 * DEG,
        tolerance=1e-10,
    )
    assert np.all(held.converged)
    scale = v.mass.total * GRAVITY * v.wheelbase
    assert np.all(np.abs(held.points.yaw_moment) < 1e-10 * scale)
    np.testing.assert_allclose(held.points.tangential_accel, level, atol=1e-10 * GRAVITY)
    np.testing.assert_allclose(held.points.throttle, 1.0)
    # Both trims meet their targets to 1e-10 g; a_t changes with ay at ~0.1 m/s^2 per m/s^2,
    # so their ay agree to ~1e-8 m/s^2 and their (beta, steer) to far below 1e-6 rad.
    np.testing.assert_allclose(held.points.lateral_accel, ay, atol=1e-6)
    np.testing.assert_allclose(held.beta, at_ay.beta, atol=1e-6)
    np.testing.assert_allclose(held.steer, at_ay.steer, atol=1e-6)
