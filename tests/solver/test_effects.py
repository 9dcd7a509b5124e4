"""Effects a race engineer knows, reproduced by the solver (GT car, MF 6.1 tyres)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.solver import solve_points
from cornerlab.vehicle import Differential, Vehicle
from cornerlab.ymd import YmdMetrics, yaw_moment_diagram

from .conftest import DEG, gt_tyre, linear_car

GRID = np.linspace(-8, 8, 33) * DEG


@pytest.fixture(scope="module")
def gt_car() -> Vehicle:
    car = linear_car(gt_tyre(), diff="lsd")
    return dataclasses.replace(
        car, aero=dataclasses.replace(car.aero, downforce_area=2.2, drag_area=0.85)
    )


def with_front_arb(car: Vehicle, nm_per_deg: float) -> Vehicle:
    return dataclasses.replace(
        car, front=dataclasses.replace(car.front, arb_roll_stiffness=nm_per_deg / DEG)
    )


def trim_steer_at(metrics: YmdMetrics, ay: float) -> float:
    """Steer on the primary trim line (smallest |beta| per steer) where it reaches `ay`."""
    primary: dict[float, tuple[float, float]] = {}
    for t in metrics.trim_line:
        if t.lateral_accel > 0 and (t.steer not in primary or abs(t.beta) < primary[t.steer][0]):
            primary[t.steer] = (abs(t.beta), t.lateral_accel)
    steer = np.array(sorted(primary))
    lat = np.array([primary[d][1] for d in steer])
    k = int(np.argmax(lat >= ay))
    assert lat[k] >= ay > lat[k - 1]
    return float(np.interp(ay, lat[k - 1 : k + 1], steer[k - 1 : k + 1]))


def test_stiffer_front_bar_moves_the_trim_line_toward_understeer(gt_car: Vehicle) -> None:
    soft = yaw_moment_diagram(
        with_front_arb(gt_car, 900), 100 / 3.6, GRID, GRID, tangential_accel=0.0
    )[1]
    stiff = yaw_moment_diagram(
        with_front_arb(gt_car, 3000), 100 / 3.6, GRID, GRID, tangential_accel=0.0
    )[1]
    # More front lateral load transfer costs front grip (load sensitivity): at 0.8 g the
    # trimmed car needs more steer, the yaw moment at the limit is more negative (pushing) and
    # the trimmed limit is lower. (At zero ay there is no load transfer to move.)
    # (~0.03 deg more steer here; 0.01 deg is far above the 1e-10 equilibrium noise)
    assert trim_steer_at(stiff, 8.0) > trim_steer_at(soft, 8.0) + 0.01 * DEG
    assert stiff.limit_yaw_moment < soft.limit_yaw_moment - 100.0
    assert stiff.max_trim_ay < soft.max_trim_ay


def test_downforce_raises_the_trimmed_limit_at_speed(gt_car: Vehicle) -> None:
    no_wing = dataclasses.replace(gt_car, aero=dataclasses.replace(gt_car.aero, downforce_area=0.0))
    with_wing = yaw_moment_diagram(gt_car, 200 / 3.6, GRID, GRID, tangential_accel=0.0)[1]
    without = yaw_moment_diagram(no_wing, 200 / 3.6, GRID, GRID, tangential_accel=0.0)[1]
    # 2.2 m^2 of C_L A at 200 km/h adds ~ 4 kN (a third of the car's weight): expect well
    # over 1 m/s^2 more trimmed grip even after load sensitivity.
    assert with_wing.max_trim_ay > without.max_trim_ay + 1.0


def test_locked_rear_adds_an_understeering_moment_under_power(gt_car: Vehicle) -> None:
    results = {}
    for name, diff in {
        "open": Differential("open"),
        "lsd": Differential("lsd", preload=20.0, ramp_coefficient=0.1),
        "locked": Differential("locked"),
    }.items():
        car = dataclasses.replace(gt_car, differential_rear=diff)
        results[name] = solve_points(car, 60 / 3.6, -2 * DEG, 2 * DEG, tangential_accel=2.0)
    for pts in results.values():
        assert pts.converged
        # Moderate ay (0.8 g) under power.
        assert 6.0 < pts.lateral_accel < 9.0
    n = {k: float(v.yaw_moment) for k, v in results.items()}
    # Equal spin makes the slower inner wheel drive harder: a negative (understeering)
    # moment of several hundred N m against the open differential; the clutch LSD slips at its
    # limit and sits between the two.
    assert n["locked"] < n["lsd"] < n["open"]
    assert n["open"] - n["locked"] > 200.0
    assert int(results["lsd"].diff_state[1]) in (2, 3)  # slipping, the paper's second stage


def test_inflation_pressure_reaches_the_mf_pressure_terms() -> None:
    import json

    from cornerlab.setup import parse_setup, to_vehicle

    from .conftest import EXAMPLES

    base = json.loads((EXAMPLES / "rwd-gt-car.json").read_text())
    limits = {}
    for pressure in (None, 220_000.0, 300_000.0):
        data = json.loads(json.dumps(base))
        if pressure is not None:
            for axle in ("front", "rear"):
                data["tyres"][axle]["inflation_pressure_Pa"] = pressure
        car = to_vehicle(parse_setup(data), base_dir=EXAMPLES)
        assert car.tyres.front.inflation_pressure == (pressure or 260_000.0)  # file: 260 kPa
        limits[pressure] = yaw_moment_diagram(
            car, 100 / 3.6, GRID[::2], GRID[::2], tangential_accel=0.0
        )[1].max_trim_ay
    # This MF 6.1 fit gains lateral grip with pressure over 220-300 kPa (PPY terms): the
    # trimmed limit moves by a few tenths of a m/s^2 and in that order.
    assert limits[220_000.0] < limits[None] < limits[300_000.0]
    assert limits[300_000.0] - limits[220_000.0] > 0.1
