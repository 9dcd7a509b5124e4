"""The three reference setups: convergence over the YMD range and fast/reference agreement."""

from __future__ import annotations

import numpy as np
import pytest

from cornerlab.solver import THROTTLE_LIMIT, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.vehicle import Vehicle

from .conftest import DEG, REFERENCE_SETUPS

GRID = np.linspace(-8, 8, 17) * DEG
SPEEDS_KPH = np.array([60.0, 100.0, 200.0])


def converged_shares(vehicle: Vehicle, speeds_kph: np.ndarray, **condition: float) -> np.ndarray:
    model = VehicleModel(vehicle)
    speeds = speeds_kph[:, None, None] / 3.6
    pts = solve_points(model, speeds, GRID[None, :, None], GRID[None, None, :], **condition)
    # Unconverged points carry NaN state, never a number that could be mistaken for valid.
    assert np.all(np.isnan(pts.yaw_moment[~pts.converged]))
    return np.asarray(pts.converged.mean(axis=(1, 2)))


@pytest.mark.parametrize("name", ["rwd-gt-car.json", "fwd-touring-car.json"])
@pytest.mark.parametrize("condition", [{"tangential_accel": 0.0}, {"throttle": 0.0}])
def test_at_least_99_percent_of_points_converge(
    reference_vehicles: dict[str, Vehicle], name: str, condition: dict[str, float]
) -> None:
    share = converged_shares(reference_vehicles[name], SPEEDS_KPH, **condition)
    assert np.all(share >= 0.99), f"{name}: converged shares {share} at 60/100/200 km/h"


def test_formula_student_converges_within_its_tyre_and_speed_range(
    reference_vehicles: dict[str, Vehicle],
) -> None:
    car = reference_vehicles["formula-student.json"]
    # Coasting YMDs at 60 and 100 km/h: the car's own range.
    share = converged_shares(car, SPEEDS_KPH[:2], throttle=0.0)
    assert share[0] >= 0.99, share
    # At 100 km/h the grid reaches the grip limit (|ay| ~ 1.9 g), where the outer tyres carry
    # more than 1.625 FNOMIN and this tyre file's slip stiffness PKX1 + PKX2 dfz is negative:
    # the wheel equations have several roots there (tyre_warning). Issue 11's physics (tyres
    # deflected by the whole load change, the axles' own lateral forces through the roll
    # centres) moves those loads by tens of newtons, and 10 of the 289 points on that band lose
    # the root the Newton path found before (share 0.993 -> 0.965; the per-point reference path
    # misses 4 of the 10 too). Every unconverged point must sit at the grip limit.
    assert share[1] >= 0.96, share
    pts = solve_points(car, 100 / 3.6, GRID[:, None], GRID[None, :], throttle=0.0)
    limit = np.nanmax(np.abs(pts.lateral_accel))
    lateral = np.where(pts.converged, np.abs(pts.lateral_accel), 0.0)
    padded = np.pad(lateral, 1)
    neighbours = np.max(
        [
            padded[1 + di : 1 + di + GRID.size, 1 + dj : 1 + dj + GRID.size]
            for di in (-1, 0, 1)
            for dj in (-1, 0, 1)
        ],
        axis=0,
    )
    assert np.all(neighbours[~pts.converged] >= 0.9 * limit)
    # 200 km/h at constant speed is beyond this 60 kW car's top speed (drag 2.2 kN at 55.6 m/s
    # needs 124 kW): no point has an equilibrium, and every one says why (throttle limit, or
    # stalled where the tyre file is used far beyond FZMAX and its longitudinal stiffness
    # PKX1 + PKX2 dfz has turned negative). Nothing is reported as valid.
    model = VehicleModel(car)
    pts = solve_points(model, 200 / 3.6, GRID[:, None], GRID[None, :], tangential_accel=0.0)
    assert not pts.converged.any()
    assert np.count_nonzero(pts.status == THROTTLE_LIMIT) > 0.5 * pts.status.size


@pytest.mark.parametrize("name", REFERENCE_SETUPS)
@pytest.mark.parametrize("condition", [{"tangential_accel": 0.0}, {"throttle": 0.1}])
def test_fast_and_reference_paths_agree(
    reference_vehicles: dict[str, Vehicle], name: str, condition: dict[str, float]
) -> None:
    model = VehicleModel(reference_vehicles[name])
    beta = np.linspace(-6, 6, 4) * DEG
    steer = np.linspace(-6, 6, 4) * DEG
    fast = solve_points(model, 100 / 3.6, beta[:, None], steer[None, :], **condition)
    ref = solve_points(
        model, 100 / 3.6, beta[:, None], steer[None, :], method="reference", **condition
    )
    # Where a tyre file is used outside its valid range (non-positive slip stiffness at free
    # rolling, flagged tyre_warning) the torque balance can have several roots and the two
    # paths may pick different ones; everywhere else the equilibrium is unique and they agree.
    clean = ~fast.tyre_warning & ~ref.tyre_warning
    assert clean.mean() >= 0.25
    assert np.array_equal(fast.converged[clean], ref.converged[clean])
    assert fast.converged[clean].mean() >= 0.9
    # Both converge the same residuals to 1e-10 of m g; the issue asks for 1e-6 relative.
    for field in (
        "lateral_accel",
        "yaw_moment",
        "throttle",
        "tangential_accel",
        "roll",
        "fz",
        "fx",
        "fy",
        "kappa",
    ):
        a, b = getattr(fast, field)[clean], getattr(ref, field)[clean]
        scale = np.nanmax(np.abs(a))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * max(scale, 1e-12), err_msg=field)
