"""The paper's nonlinear chassis: tables replacing linear coefficients, rack input, wheel lift."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.setup import load_setup, to_vehicle
from cornerlab.solver import solve_points
from cornerlab.solver.core import model_states
from cornerlab.solver.model import PointInputs, VehicleModel
from cornerlab.tables import Table1D, Table2D
from cornerlab.vehicle import AeroMap, AxleTables, Vehicle
from cornerlab.ymd import yaw_moment_diagram

from .conftest import DEG, EXAMPLES

GRID = np.linspace(-8, 8, 17) * DEG


def load(name: str) -> Vehicle:
    setup, base = load_setup(EXAMPLES / name)
    return to_vehicle(setup, base_dir=base)


@pytest.fixture(scope="module")
def gt() -> Vehicle:
    car = load("rwd-gt-car.json")
    # Static ride heights so an aero map can be read (they do not change the linear model).
    geometry = dataclasses.replace(
        car.geometry, static_ride_height_front=0.055, static_ride_height_rear=0.075
    )
    return dataclasses.replace(car, geometry=geometry)


@pytest.fixture(scope="module")
def tabled() -> Vehicle:
    return load("gt-car-tabled.json")


def linear_tables(car: Vehicle) -> Vehicle:
    """The same car with every spring, bar, roll centre and the aero map given as tables that
    equal the linear coefficients."""
    travel = np.array([-0.2, 0.0, 0.2])
    roll = np.array([-0.3, 0.0, 0.3])
    axles = []
    for axle in (car.front, car.rear):
        tables = AxleTables(
            spring_force=Table1D(travel, axle.wheel_rate * travel, "spring"),
            arb_moment=Table1D(roll, axle.arb_roll_stiffness * roll, "arb"),
            roll_centre_height=Table1D(travel, np.full(3, axle.roll_centre_height), "rc"),
        )
        axles.append(dataclasses.replace(axle, tables=tables))
    rh_f = np.array([0.0, 0.2])
    rh_r = np.array([0.0, 0.3])
    amap = AeroMap(
        downforce_area=Table2D(rh_f, rh_r, np.full((2, 2), car.aero.downforce_area), "cla"),
        balance_front=Table2D(rh_f, rh_r, np.full((2, 2), car.aero.balance_front), "bal"),
        drag_area=Table2D(rh_f, rh_r, np.full((2, 2), car.aero.drag_area), "cda"),
    )
    return dataclasses.replace(
        car, front=axles[0], rear=axles[1], aero=dataclasses.replace(car.aero, map=amap)
    )


def test_tables_equal_to_the_linear_coefficients_give_the_linear_results(gt: Vehicle) -> None:
    speeds = np.array([60.0, 200.0])[:, None, None] / 3.6
    lin = solve_points(gt, speeds, GRID[None, :, None], GRID[None, None, :], tangential_accel=0.0)
    tab = solve_points(
        linear_tables(gt), speeds, GRID[None, :, None], GRID[None, None, :], tangential_accel=0.0
    )
    assert np.array_equal(lin.converged, tab.converged)
    # The tabled chassis is solved by Newton instead of the closed form; on linear tables it is
    # exact to rounding, so the equilibria agree far inside the 1e-9.
    for field in ("lateral_accel", "yaw_moment", "fz", "roll", "kappa", "alpha"):
        a, b = getattr(lin, field), getattr(tab, field)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.nanmax(np.abs(a)), err_msg=field)


def with_spring(car: Vehicle, spring: Table1D) -> Vehicle:
    axles = [
        dataclasses.replace(a, tables=AxleTables(spring_force=spring))
        for a in (car.front, car.rear)
    ]
    return dataclasses.replace(car, front=axles[0], rear=axles[1])


def test_bump_stop_caps_roll(gt: Vehicle) -> None:
    travel = np.array([-0.1, 0.0, 0.006, 0.03, 0.1])
    k = gt.front.wheel_rate
    soft = Table1D(travel, k * travel, "linear spring")
    # Same spring plus a bump stop engaging at 6 mm bump, 20x the wheel rate beyond it.
    force = k * travel + np.where(travel > 0.006, 20 * k * (travel - 0.006), 0.0)
    stopped = Table1D(travel, force, "spring with bump stop")
    a = solve_points(with_spring(gt, soft), 100 / 3.6, -3 * DEG, 4 * DEG, tangential_accel=0.0)
    b = solve_points(with_spring(gt, stopped), 100 / 3.6, -3 * DEG, 4 * DEG, tangential_accel=0.0)
    assert a.converged and b.converged
    assert a.lateral_accel > 8.0  # well into the corner: ~1 g
    # Without the stop the outer front wheel travels ~ 11 mm at 1 g; with it, it barely passes
    # 6 mm and the body rolls markedly less.
    assert a.wheel_travel[1] > 0.009
    assert b.wheel_travel[1] < 0.0075
    # (the tyres keep their own roll compliance, so roll drops by ~20 %, not to zero)
    assert b.roll < 0.9 * a.roll


def test_camber_gain_changes_the_limit(gt: Vehicle) -> None:
    travel = np.array([-0.06, 0.0, 0.06])
    static = gt.rear.static_camber
    # Rear camber gain of -1 deg per 10 mm of bump (relative to the body) against none.
    gained = dataclasses.replace(
        gt.rear,
        tables=AxleTables(camber=Table1D(travel, static - travel / 0.01 * DEG, "rear camber")),
    )
    fixed = dataclasses.replace(
        gt.rear, tables=AxleTables(camber=Table1D(travel, np.full(3, static), "rear camber"))
    )
    m1 = yaw_moment_diagram(
        dataclasses.replace(gt, rear=gained), 100 / 3.6, GRID, GRID, tangential_accel=0.0
    )[1]
    m2 = yaw_moment_diagram(
        dataclasses.replace(gt, rear=fixed), 100 / 3.6, GRID, GRID, tangential_accel=0.0
    )[1]
    # The outer rear wheel keeps its camber to the ground with the gain and loses it without:
    # more rear grip, so a more negative (stabler, pushing) limit moment and a different
    # trimmed limit (a few hundredths of a g: camber thrust is a small share of Fy).
    assert m1.limit_yaw_moment < m2.limit_yaw_moment - 50.0
    assert abs(m1.max_trim_ay - m2.max_trim_ay) > 0.02


def test_aero_map_pitch_sensitivity_changes_high_speed_balance(gt: Vehicle) -> None:
    rh_f = np.array([0.02, 0.055, 0.09])
    rh_r = np.array([0.04, 0.075, 0.11])
    cla = np.full((3, 3), gt.aero.downforce_area)
    flat = np.full((3, 3), gt.aero.balance_front)
    # Balance moves forward 1 % per mm as the front drops (a splitter near the ground).
    pitchy = gt.aero.balance_front - (rh_f[:, None] - 0.055) * 10.0 + 0 * rh_r[None, :]
    maps = {
        name: dataclasses.replace(
            gt,
            aero=dataclasses.replace(
                gt.aero,
                map=AeroMap(Table2D(rh_f, rh_r, cla, "cla"), Table2D(rh_f, rh_r, bal, "bal")),
            ),
        )
        for name, bal in (("flat", flat), ("pitchy", pitchy))
    }
    pts = {k: solve_points(v, 250 / 3.6, 0.0, 0.0, tangential_accel=0.0) for k, v in maps.items()}
    # At 250 km/h the downforce (~ 6.4 kN) squats the front: with the pitch-sensitive map the
    # balance (and so the front axle load) moves forward.
    dff = {k: float(p.fz[0] + p.fz[1]) for k, p in pts.items()}
    assert dff["pitchy"] > dff["flat"] + 50.0
    m = {
        k: yaw_moment_diagram(v, 250 / 3.6, GRID, GRID, tangential_accel=0.0)[1]
        for k, v in maps.items()
    }
    assert m["pitchy"].limit_yaw_moment > m["flat"].limit_yaw_moment


def test_rack_ymd_matches_road_wheel_ymd(tabled: Vehicle) -> None:
    model = VehicleModel(tabled)
    rack = np.linspace(-0.03, 0.03, 7)
    steer = model.steer_from_rack(rack)
    by_rack = solve_points(
        model, 100 / 3.6, GRID[:, None], None, rack=rack[None, :], tangential_accel=0.0
    )
    by_steer = solve_points(model, 100 / 3.6, GRID[:, None], steer[None, :], tangential_accel=0.0)
    # The road-wheel input is converted to the rack travel giving the same mean angle at zero
    # travel (inverse of a 2001-point sampling of the table: ~1e-9 m of rack), then the same
    # equations are solved.
    np.testing.assert_allclose(by_steer.rack, by_rack.rack, atol=1e-8)
    np.testing.assert_allclose(
        by_steer.yaw_moment,
        by_rack.yaw_moment,
        rtol=0,
        atol=1e-5 * np.nanmax(np.abs(by_rack.yaw_moment)),
    )
    # Left and right wheels come from the table with its left/right asymmetry (Ackermann-like):
    # at +30 mm the inner (left) wheel turns more than the outer.
    theta = by_rack.theta[8, -1]
    assert theta[0] > theta[1] > 0


def test_tabled_example_converges_over_rack_grid(tabled: Vehicle) -> None:
    model = VehicleModel(tabled)
    rack = np.linspace(-0.03, 0.03, 13)
    speeds = np.array([60.0, 100.0, 160.0, 200.0])[:, None, None] / 3.6
    pts = solve_points(
        model, speeds, GRID[None, :, None], None, rack=rack[None, None, :], tangential_accel=0.0
    )
    share = pts.converged.mean(axis=(1, 2))
    assert np.all(share >= 0.99), share


def test_out_of_range_table_lookup_is_flagged(gt: Vehicle) -> None:
    travel = np.array([-0.01, 0.0, 0.01])
    narrow = Table1D(travel, gt.front.wheel_rate * travel, "narrow spring")
    pts = solve_points(
        with_spring(gt, narrow),
        100 / 3.6,
        np.array([0.0, -3 * DEG]),
        np.array([0.0, 4 * DEG]),
        tangential_accel=0.0,
    )
    assert pts.converged.all()
    # Straight ahead the travel stays inside +-10 mm; at 1 g the outer wheel goes beyond and the
    # point says so (clamped, not extrapolated).
    assert not pts.table_clamped[0]
    assert pts.table_clamped[1]


def test_lifted_wheel_is_flagged_and_the_equilibrium_continues(gt: Vehicle) -> None:
    # A very stiff front bar and a raised CG (0.55 m) lift the inner front wheel at 1 g.
    stiff = dataclasses.replace(gt.front, arb_roll_stiffness=20_000 / DEG)
    car = dataclasses.replace(
        gt,
        front=stiff,
        aero=dataclasses.replace(gt.aero, downforce_area=0.0),
        mass=dataclasses.replace(gt.mass, cg_height=0.55),
    )
    pts = solve_points(car, 60 / 3.6, -4 * DEG, np.linspace(2, 8, 7) * DEG, tangential_accel=0.0)
    lifted = pts.wheel_lift[:, 0]
    assert lifted.any()
    assert np.all(pts.converged[lifted])
    assert np.all(pts.fz[lifted, 0] == 0.0)
    # The rest of the weight stands on three wheels.
    np.testing.assert_allclose(pts.fz[lifted].sum(axis=-1), car.mass.total * 9.80665, rtol=1e-12)


def _inputs(model: VehicleModel, beta: np.ndarray, steer: np.ndarray) -> PointInputs:
    """Target-accel points at 30 m/s and a_t = 0 (rack from the steer table)."""
    m = beta.size
    return PointInputs(
        np.full(m, 30.0), beta, steer, model.rack_from_steer(steer), np.zeros(m), np.zeros(m), True
    )


def _first_stage(model: VehicleModel, m: int) -> np.ndarray:
    """The first stage's differential states of m points."""
    return np.zeros((m, 2), dtype=int) + model_states(model)


def test_first_order_wheel_angles_follow_the_kinematic_tables(tabled: Vehicle) -> None:
    """The Jacobian's columns take the wheel angles to first order from the tables' slopes at
    the base evaluation: at travels and a roll 1e-6 m and 1e-7 rad away they equal the
    tables' own lookup (bilinear cells: linear in the travel at a fixed rack)."""
    model = VehicleModel(tabled)
    beta = np.array([-4.0, 0.0, 3.0, 6.0]) * DEG
    steer = np.array([2.0, -3.0, 5.0, 1.0]) * DEG
    inputs = _inputs(model, beta, steer)
    x = model.initial_guess(inputs)
    x[:, 0] *= 1.5  # a yaw rate that rolls the car: travel on every wheel
    ev = model.evaluate(x, inputs, _first_stage(model, beta.size), partials=True)
    lin = ev.loads.linearisation
    assert lin is not None and lin.kinematics is not None
    moved = dataclasses.replace(
        ev.loads,
        wheel_travel=ev.loads.wheel_travel + np.array([1e-6, -2e-6, 1.5e-6, -1e-6]),
        roll=ev.loads.roll + 1e-7,
    )
    theta, gamma, clamped = model.kinematics(inputs, moved)
    first = model._first_order_kinematics(lin.kinematics, moved)
    # Within a cell the lookup is linear in the travel: equal to rounding (1e-15 rad); a
    # missing slope would err by ~1e-7 rad.
    np.testing.assert_allclose(first[0], theta, rtol=0, atol=1e-13)
    np.testing.assert_allclose(first[1], gamma, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(first[2], clamped)
    # And the travel moved the angles (the comparison is not trivially equal).
    assert np.max(np.abs(theta - ev.theta)) > 1e-9


def test_table_set_reads_as_each_table(tabled: Vehicle) -> None:
    """One lookup of the chassis' 1-D tables gives each table's own value, segment slope and
    clamping, bit for bit: at random points in and beyond their ranges, and within a few ulps
    of every breakpoint (where the shifted search key alone could pick the neighbour)."""
    from cornerlab.tables import TableSet1D

    tables = []
    for axle in (tabled.front, tabled.rear):
        t = axle.tables
        assert t is not None
        tables += [t.spring_force, t.arb_moment, t.roll_centre_height]
    assert all(t is not None for t in tables)
    table_set = TableSet1D(tables)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    near = np.array([-3e-15, -1e-15, -1e-17, 0.0, 1e-17, 1e-15, 3e-15])
    columns = []
    for t in tables:
        assert t is not None
        span = t.x[-1] - t.x[0]
        inside = rng.uniform(t.x[0] - 0.2 * span, t.x[-1] + 0.2 * span, 500)
        columns.append(np.concatenate([(t.x[:, None] + near).ravel(), inside]))
    size = min(c.size for c in columns)
    x = np.stack([c[:size] for c in columns], axis=1)
    value, slope, out = table_set.value_and_slope(x)
    for k, t in enumerate(tables):
        assert t is not None
        own = t.value_and_slope(x[:, k])
        np.testing.assert_array_equal(value[:, k], own[0])
        np.testing.assert_array_equal(slope[:, k], own[1])
        np.testing.assert_array_equal(out[:, k], own[2])
    # The row layout (table k in row k) reads the same numbers.
    rows = table_set.value_and_slope_rows(np.ascontiguousarray(x.T))
    for got, want in zip(rows, (value, slope, out), strict=True):
        np.testing.assert_array_equal(got, want.T)
    # A diverged state (NaN) reads NaN, flagged as clamped, without a warning.
    value, _, out = table_set.value_and_slope(np.full((1, len(tables)), np.nan))
    assert np.all(np.isnan(value)) and np.all(out)


def test_bilinear_stack_reads_as_the_corner_form(tabled: Vehicle) -> None:
    """The aero maps in the cells' polynomial form give the corner form's values and partial
    derivatives (zero across a clamped edge) and its clamping: at random points in and beyond
    the grid and on every breakpoint. The two forms round differently: equal to 1e-12 of each
    map's range (float64 rounding of a few products is ~1e-16 of it)."""
    from cornerlab.tables import BilinearStack, locate_many

    amap = tabled.aero.map
    assert amap is not None and amap.drag_area is not None
    tables = [amap.downforce_area, amap.balance_front, amap.drag_area]
    t = tables[0]
    rng = np.random.default_rng(5)
    sx, sy = np.ptp(t.x), np.ptp(t.y)
    gx, gy = np.meshgrid(t.x, t.y, indexing="ij")
    x = np.concatenate([rng.uniform(t.x[0] - 0.2 * sx, t.x[-1] + 0.2 * sx, 2000), gx.ravel()])
    y = np.concatenate([rng.uniform(t.y[0] - 0.2 * sy, t.y[-1] + 0.2 * sy, 2000), gy.ravel()])
    value, dx, dy, out = BilinearStack(tables)(x, y)
    located, clamped = locate_many(tables, x, y)
    np.testing.assert_array_equal(out, clamped)
    for k, (table, corners) in enumerate(zip(tables, located, strict=True)):
        want_dx, want_dy = corners.gradient()
        scale = np.ptp(table.z)
        np.testing.assert_allclose(value[k], corners.value(), rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(dx[k], want_dx, rtol=0, atol=1e-12 * scale / sx)
        np.testing.assert_allclose(dy[k], want_dy, rtol=0, atol=1e-12 * scale / sy)


def test_each_rear_wheel_takes_its_own_toe_from_the_table(tabled: Vehicle) -> None:
    """In roll the two rear wheels sit at opposite travels, so a bump-steer (toe) curve steers
    each by its own toe-in: theta_RL = -toe(z_RL), theta_RR = +toe(z_RR) (toe-in turns a left
    wheel right), and the axle's roll steer (theta_RL + theta_RR) / 2 is half the curve's rise
    across the two travels (the example's curve: +0.044 deg at +20 mm, -0.036 deg at -20 mm)."""
    model = VehicleModel(tabled)
    toe = tabled.rear.tables.toe
    assert toe is not None
    steer = np.array([1.0, 2.0, 3.0]) * DEG
    inputs = _inputs(model, np.zeros(3), steer)
    loads = model.evaluate(model.initial_guess(inputs), inputs, _first_stage(model, 3)).loads
    # A left turn's roll: left wheels in droop, right wheels in bump, three amplitudes.
    z = np.array([0.01, 0.02, 0.03])[:, None] * np.array([-1.0, 1.0, -1.0, 1.0])
    theta, _, _ = model.kinematics(inputs, dataclasses.replace(loads, wheel_travel=z))
    toe_rl, _ = toe(z[:, 2])
    toe_rr, _ = toe(z[:, 3])
    # The same lookup and one subtraction: equal to rounding.
    np.testing.assert_allclose(theta[:, 2], -toe_rl, rtol=0, atol=1e-15)
    np.testing.assert_allclose(theta[:, 3], toe_rr, rtol=0, atol=1e-15)
    roll_steer = 0.5 * (theta[:, 2] + theta[:, 3])
    # At 20 mm: (0.044 + 0.036) / 2 = 0.040 deg of rear steer to the left (into the turn);
    # a right wheel copying the left wheel's toe would give exactly zero.
    assert roll_steer[1] == pytest.approx(0.040 * DEG, rel=1e-9)
    assert np.all(np.diff(roll_steer) > 0.0)


def test_a_symmetric_tabled_car_turns_the_same_both_ways(tabled: Vehicle) -> None:
    """The example's tables describe a symmetric car (the right wheels the mirror image of the
    left), so a grid symmetric in beta and steer gives the same trimmed limit in either turn:
    to the solver's tolerance (1e-10 m g on forces, ~1e-9 relative after interpolation along
    the trim line). A right wheel that took its left neighbour's toe made the car asymmetric."""
    _, metrics = yaw_moment_diagram(tabled, 40.0, GRID, GRID, tangential_accel=0.0)
    assert np.isfinite(metrics.max_trim_ay) and metrics.max_trim_ay > 5.0
    assert metrics.max_trim_ay == pytest.approx(-metrics.max_trim_ay_right, rel=1e-8)
