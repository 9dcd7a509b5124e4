"""Chassis equilibrium: each tyre deflects by its wheel's whole load change (issue 11)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab.suspension import LoadState, chassis_loads, sprung_mass, suspension_roll_stiffness
from cornerlab.tables import Table1D
from cornerlab.vehicle import GRAVITY, Vehicle

from .conftest import EXAMPLES

AY = np.array([-9.0, -3.0, 2.0, 6.0, 10.0])
AX = np.array([2.0, -6.0, 0.0, 3.0, -1.0])
SPEED = np.full(AY.size, 40.0)


@pytest.fixture(scope="module")
def gt() -> Vehicle:
    from cornerlab.setup import vehicle_from_file

    return vehicle_from_file(EXAMPLES / "rwd-gt-car.json")


def with_roll_centre_table(car: Vehicle) -> Vehicle:
    """Roll centres migrating with heave (and so a chassis solved by Newton)."""
    travel = np.array([-0.1, 0.0, 0.1])
    axles = []
    for axle in (car.front, car.rear):
        rc = axle.roll_centre_height + np.array([-0.03, 0.0, 0.02])
        tables = dataclasses.replace(
            axle.tables or _empty_tables(), roll_centre_height=Table1D(travel, rc, "rc")
        )
        axles.append(dataclasses.replace(axle, tables=tables))
    return dataclasses.replace(car, front=axles[0], rear=axles[1])


def _empty_tables():  # type: ignore[no-untyped-def]
    from cornerlab.vehicle import AxleTables

    return AxleTables()


@pytest.mark.parametrize("tabled", [False, True])
def test_each_tyre_deflects_by_its_whole_load_change(gt: Vehicle, tabled: bool) -> None:
    car = with_roll_centre_table(gt) if tabled else gt
    state = chassis_loads(car, AX, AY, SPEED, np.ones(AY.size))
    assert not state.wheel_lift.any()
    kt = car.tyres.vertical_stiffness
    # The linear chassis is a closed form (rounding only); the tabled one is converged to
    # 1e-12 rad and 1e-6 N m, far below 1e-10 rad.
    tol = 1e-10
    fz = state.fz
    for axle, track, suspension_roll in (
        (car.front, car.front.track, state.suspension_roll_front),
        (car.rear, car.rear.track, state.suspension_roll_rear),
    ):
        pair = slice(0, 2) if axle is car.front else slice(2, 4)
        left, right = fz[:, pair].T
        # Body roll = the axle's roll on its tyres (right tyre compressed by its extra load over
        # k_t, the left one relieved) + the body's roll on the springs of that axle.
        on_tyres = (right - left) / (kt * track)
        np.testing.assert_allclose(state.roll, on_tyres + suspension_roll, rtol=0, atol=tol)
    # The springs and bars carry the elastic moment: K_s phi_s = dF_e t (linear springs).
    if not tabled:
        for axle, elastic, sroll in (
            (car.front, state.elastic_front, state.suspension_roll_front),
            (car.rear, state.elastic_rear, state.suspension_roll_rear),
        ):
            np.testing.assert_allclose(
                suspension_roll_stiffness(axle) * sroll, elastic * axle.track, rtol=1e-12
            )
    # Roll equilibrium of the sprung mass about the roll axis (gravity term with the body roll):
    # M_F + M_R = m_s ay d + m_s g d phi, d with the roll centres at the solved heave.
    s = sprung_mass(car)
    if tabled:
        heights = []
        for axle, pair in ((car.front, slice(0, 2)), (car.rear, slice(2, 4))):
            assert axle.tables is not None and axle.tables.roll_centre_height is not None
            heave = state.wheel_travel[:, pair].mean(axis=1)
            heights.append(axle.tables.roll_centre_height(heave)[0])
        share = s.cg_to_front_axle / car.wheelbase
        d = s.cg_height - (heights[0] + (heights[1] - heights[0]) * share)
    else:
        d = s.roll_arm
    moment = state.elastic_front * car.front.track + state.elastic_rear * car.rear.track
    expected = s.mass * AY * d + s.mass * GRAVITY * d * state.roll
    np.testing.assert_allclose(moment, expected, rtol=1e-9)


def test_rigid_tyres_roll_on_the_springs_only(gt: Vehicle) -> None:
    # The SPEC section 6 closed form (rigid tyres) stays the reference it is: no roll on tyres.
    state = chassis_loads(gt, AX, AY, SPEED, np.ones(AY.size), tyre_compliance=False)
    np.testing.assert_allclose(state.roll, state.suspension_roll_front, rtol=1e-12)
    np.testing.assert_allclose(state.roll, state.suspension_roll_rear, rtol=1e-12)
    # With tyres the body rolls more, by the tyres' share of the whole transfer.
    compliant = chassis_loads(gt, AX, AY, SPEED, np.ones(AY.size))
    assert np.all(np.abs(compliant.roll) > np.abs(state.roll))


def test_roll_centres_carry_each_axles_own_lateral_force(gt: Vehicle) -> None:
    """Off the trim line the rig holds a yaw moment N: the front axle's lateral force is
    (m ay b + n) / L, not m ay b / L, and its roll centre carries that force less the unsprung
    inertia (the paper's geometric transfer). The loads of solved YMD points are rebuilt from
    their own tyre forces."""
    from cornerlab.solver import solve_points
    from cornerlab.suspension import roll_centre_forces

    beta = np.radians([-6.0, -3.0, 0.0, 2.0])[:, None]
    steer = np.radians([-2.0, 1.0, 4.0, 7.0])[None, :]
    pts = solve_points(gt, 30.0, beta, steer, tangential_accel=0.0)
    assert pts.converged.all()
    ay = pts.ay_vehicle.ravel()
    ax = pts.ax_vehicle.ravel()
    n = pts.fy.reshape(-1, 4) @ gt.wheel_x
    # Off trim the lateral forces' yaw moment n reaches kN m: the force shift n / L is many
    # times the solver's tolerance.
    assert np.max(np.abs(n)) > 1000.0
    cos_beta = np.cos(np.broadcast_to(beta, pts.converged.shape)).ravel()
    speed = np.full(ay.size, 30.0)
    own = chassis_loads(
        gt, ax, ay, speed, cos_beta, roll_centre_force=roll_centre_forces(gt, ay, n)
    )
    # Same chassis equilibrium, n from the converged forces (residual 1e-10 m g L): 1e-6 N.
    np.testing.assert_allclose(own.fz, pts.fz.reshape(-1, 4), rtol=0, atol=1e-6)
    # The axle-share form (n = 0) misplaces the load by up to 250 N at these points.
    share = chassis_loads(gt, ax, ay, speed, cos_beta)
    assert np.max(np.abs(share.fz - own.fz)) > 50.0
    # The front roll-centre force is the front tyres' lateral force less the unsprung inertia,
    # up to the lateral drag the tyres also carry (kept out of the split): its front share.
    front, _ = roll_centre_forces(gt, ay, n)
    excess = pts.fy.reshape(-1, 4).sum(axis=1) - gt.mass.total * ay
    direct = pts.fy.reshape(-1, 4)[:, :2].sum(axis=1) - gt.mass.unsprung_front * ay
    np.testing.assert_allclose(front, direct - excess * gt.cg_to_rear_axle / gt.wheelbase)


def _tabled_base() -> tuple[Vehicle, np.ndarray, np.ndarray, LoadState]:
    """The tabled example car, five body slips and roll-centre forces, and its chassis solved
    there (with the linearisation the first-order loads start from)."""
    from cornerlab.setup import vehicle_from_file
    from cornerlab.suspension import roll_centre_forces

    car = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    cos_beta = np.cos(np.radians([-5.0, 2.0, 0.0, 3.0, -1.0]))
    n = np.array([800.0, -1500.0, 0.0, 2500.0, -300.0])
    base = chassis_loads(
        car, AX, AY, SPEED, cos_beta, roll_centre_force=roll_centre_forces(car, AY, n)
    )
    assert base.linearisation is not None
    return car, cos_beta, n, base


def test_first_order_loads_follow_the_solved_chassis() -> None:
    """The first-order response of a tabled chassis (springs, bars, roll centres and aero map
    read at the solution) to small changes of ax, ay and the roll-centre forces equals the
    change of a full solve, as the Jacobian's columns need it."""
    from cornerlab.suspension import chassis_start, first_order_loads, roll_centre_forces

    car, cos_beta, n, base = _tabled_base()
    # Steps of 1e-5 relative: the loads move by ~1e-2 N, the attitude by ~1e-7, far above the
    # chassis tolerance (1e-6 N, 1e-12 rad), while the second-order error stays ~1e-5 of the
    # change and no table breakpoint lies in between.
    ax, ay, n2 = AX * (1 + 1e-5) + 1e-5, AY * (1 - 1e-5), n + 0.05
    forces = roll_centre_forces(car, ay, n2)
    solved = chassis_loads(
        car, ax, ay, SPEED, cos_beta, warm=chassis_start(base), roll_centre_force=forces
    )
    linear = first_order_loads(
        car, base.linearisation, ax, ay, SPEED, cos_beta, roll_centre_force=forces
    )
    assert linear.linearisation is None
    for name in ("fz", "roll", "wheel_travel", "heave_front", "heave_rear", "drag"):
        change = getattr(solved, name) - getattr(base, name)
        error = getattr(linear, name) - getattr(solved, name)
        # 1e-3 of the largest change: far above the second-order error and the chassis
        # tolerance, far below the change itself (a missing input path errs by all of it).
        assert np.max(np.abs(change)) > 0.0, name
        assert np.max(np.abs(error)) <= 1e-3 * np.max(np.abs(change)), name
    # Through the solve's own entry point (a warm start carrying its linearisation).
    via = chassis_loads(
        car,
        ax,
        ay,
        SPEED,
        cos_beta,
        warm=chassis_start(base),
        roll_centre_force=forces,
        first_order=True,
    )
    np.testing.assert_array_equal(via.fz, linear.fz)


def test_tabled_chassis_of_no_points() -> None:
    """No points: empty loads, and an empty linearisation and first-order response."""
    from cornerlab.setup import vehicle_from_file
    from cornerlab.suspension import first_order_loads

    car = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    none = np.zeros(0)
    state = chassis_loads(car, none, none, none, none)
    assert state.fz.shape == (0, 4)
    assert state.linearisation is not None
    assert first_order_loads(car, state.linearisation, none, none, none, none).fz.shape == (0, 4)


def test_first_order_loads_of_copies_equal_those_of_each_row() -> None:
    """The outer Jacobian's columns are copies of every point (rows 0..m-1, then again): their
    first-order loads, which take each point's chassis Jacobian once for all its copies, equal
    bit for bit those of the same rows taken one by one (no copy pattern)."""
    from cornerlab.suspension import first_order_loads, roll_centre_forces

    car, cos_beta, n, base = _tabled_base()
    m = AY.size
    rows = np.tile(np.arange(m), 3)
    copies = base.linearisation.rows(rows)
    assert getattr(copies, "tiled", None) is base.linearisation
    # The same rows, without the copy pattern (a mask-free gather of another order, put back).
    order = np.argsort(rows, kind="stable")
    single = base.linearisation.rows(rows[order])
    assert getattr(single, "tiled", None) is None
    step = np.repeat([1e-4, -2e-4, 3e-4], m)
    ax, ay = AX[rows] + step, AY[rows] - step
    forces = roll_centre_forces(car, ay, n[rows] + 1e3 * step)
    speed, cb = SPEED[rows], cos_beta[rows]
    tiled = first_order_loads(car, copies, ax, ay, speed, cb, roll_centre_force=forces)
    each = first_order_loads(
        car,
        single,
        ax[order],
        ay[order],
        speed[order],
        cb[order],
        roll_centre_force=(forces[0][order], forces[1][order]),
    )
    for name in ("fz", "roll", "wheel_travel", "heave_front", "heave_rear", "drag"):
        np.testing.assert_array_equal(getattr(tiled, name)[order], getattr(each, name), name)
