"""Weight-transfer breakdown: the closed form against hand-computed cases and the load model,
and the trimmed solver against the closed form at small lateral acceleration."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab import compute
from cornerlab.aero import aero_loads
from cornerlab.suspension import wheel_loads
from cornerlab.vehicle import GRAVITY, AxleSuspension, MassProperties, Vehicle
from cornerlab.weight_transfer import linear_breakdown, solver_breakdown
from tests.analysis.conftest import REFERENCE_SETUPS, linear_car

HAND_TOL = 1e-9
"""The hand values below are written to 13+ significant digits; only float rounding remains."""


def hand_car(chassis: float | None = None) -> Vehicle:
    """Round numbers: m 1000 kg, a 1.2 m, L 2.5 m, h 0.5 m; unsprung 60/40 kg at 0.3 m;
    tracks 1.6/1.5 m; roll centres 0.05/0.10 m; wheel rates 25/30 kN/m; bars 18000/6250 N m/rad
    (so K_F = 25000 * 1.6^2 / 2 + 18000 = 50000 and K_R = 30000 * 1.5^2 / 2 + 6250 = 40000)."""
    car = linear_car()
    return dataclasses.replace(
        car,
        mass=MassProperties(1000.0, 1.2, 0.5, 1500.0, 60.0, 40.0, 0.3, 0.3),
        geometry=dataclasses.replace(car.geometry, wheelbase=2.5),
        front=AxleSuspension(1.6, 25_000.0, 18_000.0, 0.05, 0.0, 0.0, 0.0),
        rear=AxleSuspension(1.5, 30_000.0, 6_250.0, 0.10, 0.0, 0.0, 0.0),
        chassis_torsional_stiffness=chassis,
    )


def test_closed_form_hand_case_rigid_chassis() -> None:
    # m_s = 900 kg; a_s = (1000 * 1.2 - 40 * 2.5) / 900 = 1.2222 m; h_s = (500 - 18 - 12) / 900
    # = 0.52222 m; roll axis under the sprung CG 0.05 + 0.05 a_s / L = 0.074444 m, d = 0.447778 m.
    # phi / ay = 900 d / (90000 - 900 g d) = 0.0046834368543229 rad per m/s^2; at ay = 5 m/s^2
    # that is 1.34171 deg.
    b = linear_breakdown(hand_car(), 30.0, 5.0, 2.0)
    assert b.roll_gradient == pytest.approx(0.004683436854322896, rel=HAND_TOL)
    assert np.degrees(b.roll) == pytest.approx(1.3417058268436426, rel=HAND_TOL)
    # Unsprung 60 * 5 * 0.3 / 1.6 and 40 * 5 * 0.3 / 1.5; geometric with m_s,F = 900 b_s / L =
    # 460 kg and m_s,R = 440 kg: 460 * 5 * 0.05 / 1.6 and 440 * 5 * 0.1 / 1.5; elastic K phi / t.
    assert b.front.unsprung == pytest.approx(56.25, rel=HAND_TOL)
    assert b.rear.unsprung == pytest.approx(40.0, rel=HAND_TOL)
    assert b.front.geometric == pytest.approx(71.875, rel=HAND_TOL)
    assert b.rear.geometric == pytest.approx(146.66666666666666, rel=HAND_TOL)
    assert b.front.elastic == pytest.approx(731.7870084879526, rel=HAND_TOL)
    assert b.rear.elastic == pytest.approx(624.4582472430528, rel=HAND_TOL)
    # Longitudinal: 1000 * 2 * 0.5 / 2.5 = 400 N to the rear (no aero on this car).
    assert b.longitudinal_transfer == pytest.approx(400.0, rel=HAND_TOL)
    expected = [1489.8169915120477, 3209.6410084879526, 1742.4710860902806, 3364.7209139097195]
    np.testing.assert_allclose(b.wheel_loads, expected, rtol=HAND_TOL)
    assert b.lltd_front == pytest.approx(0.5145978505694031, rel=HAND_TOL)


def test_closed_form_hand_case_compliant_chassis() -> None:
    # K_c = 20000 N m/rad: front 1 / (1/50000 + a_s / (K_c L)) = 22500, rear
    # 1 / (1/40000 + b_s / (K_c L)) = 19780.22 N m/rad; phi / ay = 0.0105144680066695.
    b = linear_breakdown(hand_car(chassis=20_000.0), 30.0, 5.0, 2.0)
    assert b.roll_gradient == pytest.approx(0.01051446800666948, rel=HAND_TOL)
    assert b.front.elastic == pytest.approx(22500.0 * b.roll / 1.6, rel=HAND_TOL)
    assert b.front.elastic == pytest.approx(739.2985317189479, rel=HAND_TOL)
    assert b.rear.elastic == pytest.approx(693.2616268133723, rel=HAND_TOL)
    assert b.lltd_front == pytest.approx(0.49642179623451993, rel=HAND_TOL)
    # A softer chassis moves the elastic transfer toward the softer-connected (rear) axle.
    assert b.lltd_front < linear_breakdown(hand_car(), 30.0, 5.0, 2.0).lltd_front


@pytest.mark.parametrize("name", REFERENCE_SETUPS)
@pytest.mark.parametrize(
    ("speed", "ay", "ax"), [(20.0, 3.0, 0.0), (45.0, -8.0, -5.0), (70.0, 12.0, 2.0)]
)
def test_closed_form_is_the_rigid_tyre_load_model(
    vehicles: dict[str, Vehicle], name: str, speed: float, ay: float, ax: float
) -> None:
    # Two independent codings of the same formulas: agreement to float rounding.
    v = vehicles[name]
    b = linear_breakdown(v, speed, ay, ax)
    aero = aero_loads(v.aero, speed)
    state = wheel_loads(
        v, ax, ay, aero.downforce_front, aero.downforce_rear, aero.drag, tyre_compliance=False
    )
    # The cases stay below wheel lift, where the load model would cap the transfer.
    assert not np.any(state.wheel_lift)
    np.testing.assert_allclose(b.wheel_loads, state.fz, rtol=1e-10)
    sign = np.sign(ay)
    assert b.front.elastic == pytest.approx(sign * float(state.elastic_front), rel=1e-10)
    assert b.rear.geometric == pytest.approx(sign * float(state.geometric_rear), rel=1e-10)
    assert b.roll == pytest.approx(float(state.roll), rel=1e-10)
    assert b.longitudinal_transfer == pytest.approx(float(state.longitudinal_transfer), rel=1e-10)


def test_compliant_chassis_matches_load_model() -> None:
    v = hand_car(chassis=20_000.0)
    b = linear_breakdown(v, 10.0, 5.0, 2.0)
    state = wheel_loads(v, 2.0, 5.0, 0.0, 0.0, 0.0, tyre_compliance=False)
    np.testing.assert_allclose(b.wheel_loads, state.fz, rtol=1e-10)


def test_right_turn_mirrors_left_turn(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    left = linear_breakdown(v, 30.0, 6.0)
    right = linear_breakdown(v, 30.0, -6.0)
    # Transfer is the load moved to the outer wheels: the same positive number in both turns.
    assert right.front.total == pytest.approx(left.front.total, rel=1e-12)
    assert left.front.total > 0
    np.testing.assert_allclose(right.wheel_loads, left.wheel_loads[[1, 0, 3, 2]], rtol=1e-12)
    assert right.roll == pytest.approx(-left.roll, rel=1e-12)


def test_stiffer_front_bar_moves_transfer_forward(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    stiffer = dataclasses.replace(
        v, front=dataclasses.replace(v.front, arb_roll_stiffness=2 * v.front.arb_roll_stiffness)
    )
    base, stiff = linear_breakdown(v, 30.0, 8.0), linear_breakdown(stiffer, 30.0, 8.0)
    assert stiff.lltd_front > base.lltd_front
    assert stiff.roll < base.roll
    # Total transfer is fixed by m ay h plus the small gravity term m_s g d phi, which shrinks
    # with roll: the sum changes by less than 1 %.
    assert stiff.front.total + stiff.rear.total == pytest.approx(
        base.front.total + base.rear.total, rel=0.01
    )


def _with_tyres_in_series(v: Vehicle) -> Vehicle:
    """The same car with each axle's bar softened so that springs + bar equal springs + bar in
    series with the tyres' roll stiffness k_t t^2 / 2: the closed form then models the tyre
    compliance the solver includes."""

    def axle(a: AxleSuspension) -> AxleSuspension:
        k_susp = a.wheel_rate * a.track**2 / 2 + a.arb_roll_stiffness
        k_tyre = v.tyres.vertical_stiffness * a.track**2 / 2
        k_series = 1.0 / (1.0 / k_susp + 1.0 / k_tyre)
        return dataclasses.replace(a, arb_roll_stiffness=k_series - a.wheel_rate * a.track**2 / 2)

    return dataclasses.replace(v, front=axle(v.front), rear=axle(v.rear))


@pytest.mark.parametrize("name", REFERENCE_SETUPS)
def test_solver_agrees_with_closed_form_at_small_ay(
    vehicles: dict[str, Vehicle], name: str
) -> None:
    v = vehicles[name]
    speed, ay = 20.0, 1.0
    solved = solver_breakdown(v, speed, ay, 0.0)
    assert solved.converged and solved.breakdown is not None
    s = solved.breakdown
    assert abs(solved.yaw_moment) < 1e-4 * v.mass.total * GRAVITY * v.wheelbase
    rigid = linear_breakdown(v, speed, ay)
    # Unsprung and geometric transfer depend on ay alone; the solver's vehicle-axis ay differs
    # from V r by cos(beta) - 1 and a_t sin(beta), beta < 0.5 deg here: 1e-3 covers it.
    assert s.front.unsprung == pytest.approx(rigid.front.unsprung, rel=1e-3)
    assert s.rear.geometric == pytest.approx(rigid.rear.geometric, rel=1e-3)
    # The solver adds the tyres' vertical compliance in series with the suspension, which the
    # rigid closed form leaves out: it rolls more (tyre deflection) but the wheel loads move by
    # well under 1 % of the static load at 0.1 g.
    assert s.roll > rigid.roll
    np.testing.assert_allclose(s.wheel_loads, rigid.wheel_loads, rtol=0.01)
    # With the tyres put in series by hand, the closed form reproduces the solver's roll and
    # elastic split; what is left is the roll-dependent camber and the ay/ax projection, < 1 %.
    compliant = linear_breakdown(_with_tyres_in_series(v), speed, ay)
    assert s.roll == pytest.approx(compliant.roll, rel=0.01)
    assert s.front.elastic == pytest.approx(compliant.front.elastic, rel=0.01)
    assert s.rear.elastic == pytest.approx(compliant.rear.elastic, rel=0.01)
    assert s.lltd_front == pytest.approx(compliant.lltd_front, abs=0.005)


def test_solver_loads_balance_weight_and_downforce(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    speed = 50.0
    solved = solver_breakdown(v, speed, 12.0, -3.0)
    assert solved.breakdown is not None
    aero = aero_loads(v.aero, speed)
    total = v.mass.total * GRAVITY + float(aero.downforce_front + aero.downforce_rear)
    # Heave equilibrium of the solved point, to the solver's residual tolerance.
    assert float(np.sum(solved.breakdown.wheel_loads)) == pytest.approx(total, rel=1e-8)
    # Vehicle-axis ay of a trim with V r = 12 and a_t = -3 m/s^2 at body slip beta.
    beta = solved.beta
    expected_ay = 12.0 * np.cos(beta) - 3.0 * np.sin(beta)
    assert solved.breakdown.lateral_accel == pytest.approx(expected_ay, rel=1e-6)


def test_no_trim_is_reported_not_raised(vehicles: dict[str, Vehicle]) -> None:
    # 108 km/h = 30 m/s, 40 m/s^2 of lateral acceleration: beyond any trim of the touring car.
    result = compute.run("wt", vehicles["fwd-touring-car"], {"speed_kph": 108.0, "ay_mps2": 40.0})
    assert result["solver"] is None
    assert result["solver_status"] != "converged"
    assert result["linear"]["front"]["total_N"] > 0


def test_wt_job_result_has_the_spec_keys(vehicles: dict[str, Vehicle]) -> None:
    result = compute.run("wt", vehicles["formula-student"], {"speed_kph": 60, "ay_mps2": 9.0})
    for key in ("linear", "solver"):
        b = result[key]
        for axle in ("front", "rear"):
            assert set(b[axle]) == {"unsprung_N", "geometric_N", "elastic_N", "total_N"}
            assert b[axle]["total_N"] == pytest.approx(
                b[axle]["unsprung_N"] + b[axle]["geometric_N"] + b[axle]["elastic_N"], rel=1e-12
            )
        for field in (
            "lltd_front",
            "roll_deg",
            "roll_gradient_deg_per_g",
            "longitudinal_transfer_N",
        ):
            assert isinstance(b[field], float)
        assert len(b["wheel_loads_N"]) == 4
    assert result["params"] == {"speed_kph": 60.0, "ay_mps2": 9.0, "ax_mps2": 0.0}


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"ay_mps2": 3.0}, "speed_kph"),
        ({"speed_kph": 60}, "ay_mps2"),
        ({"speed_kph": 60, "ay_mps2": 3.0, "ax_mps2": "x"}, "ax_mps2"),
        ({"speed_kph": 900, "ay_mps2": 3.0}, "speed_kph"),
    ],
)
def test_wt_params_name_the_field(params: dict, field: str) -> None:
    with pytest.raises(compute.ParamError) as err:
        compute.check_params("wt", params)
    assert err.value.field == field


def test_solver_breakdown_is_the_solved_equilibrium_with_tables() -> None:
    # The GT car with spring, bar and roll-centre tables and a ride-height aero map: the split
    # comes from the same chassis equilibrium as the solved wheel loads, so the loads rebuilt
    # from its axle loads and transfers are the solver's, to the chassis iteration's 1e-6 N.
    from cornerlab.setup import vehicle_from_file
    from tests.analysis.conftest import EXAMPLES

    v = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    solved = solver_breakdown(v, 40.0, 10.0, 0.0)
    assert solved.converged and solved.breakdown is not None
    s = solved.breakdown
    front = 0.5 * (s.wheel_loads[0] + s.wheel_loads[1])
    rear = 0.5 * (s.wheel_loads[2] + s.wheel_loads[3])
    rebuilt = [
        front - s.front.total,
        front + s.front.total,
        rear - s.rear.total,
        rear + s.rear.total,
    ]
    np.testing.assert_allclose(s.wheel_loads, rebuilt, atol=1e-3)
    # Downforce from the map at the solved ride heights: the loads carry weight plus downforce.
    total = v.mass.total * GRAVITY + s.downforce_front + s.downforce_rear
    assert float(np.sum(s.wheel_loads)) == pytest.approx(total, rel=1e-8)
