"""g-g-V envelopes: the pure-lateral point is the YMD's maximum trimmed ay, and the envelopes
carry the powertrain, brake, load-transfer and aero effects they should."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from cornerlab import compute
from cornerlab.aero import aero_loads
from cornerlab.gg import CANDIDATE_COMMAND, STEER_LOCK_DEG, gg_envelopes, top_speed
from cornerlab.solver import solve_points
from cornerlab.vehicle import GRAVITY, Vehicle
from tests.analysis.conftest import DEG, linear_car

SPEEDS_KPH = [60.0, 160.0, 250.0]
LEVELS = 5


@pytest.fixture(scope="module")
def gt(vehicles: dict[str, Vehicle]) -> dict[str, Any]:
    return compute.run("gg", vehicles["rwd-gt-car"], {"speed_kph": SPEEDS_KPH, "ax_levels": LEVELS})


def _envelopes(result: dict[str, Any]) -> list[dict[str, Any]]:
    return result["envelopes"]


def test_pure_lateral_point_is_the_ymd_max_trimmed_ay(
    gt: dict[str, Any], vehicles: dict[str, Vehicle]
) -> None:
    for env in _envelopes(gt):
        level = next(lv for lv in env["levels"] if lv["tangential_accel_mps2"] == 0.0)
        for side, metric in (("left", "max_trim_ay_mps2"), ("right", "max_trim_ay_right_mps2")):
            grid = level[side]
            ymd = compute.run(
                "ymd",
                vehicles["rwd-gt-car"],
                {
                    "speed_kph": env["speed_mps"] * 3.6,
                    "beta_deg": grid["beta_deg"],
                    "steer_deg": grid["steer_deg"],
                    "tangential_accel_mps2": 0.0,
                },
            )
            expected = ymd["metrics"][metric]
            # The same grid, given in km/h and degrees: the inputs round-trip with 1e-16 relative
            # errors, which move a smooth trim ay by far less than 1e-9.
            assert grid["ay_mps2"] == pytest.approx(expected, rel=1e-9)
            key = "lateral_limit_mps2" if side == "left" else "lateral_limit_right_mps2"
            assert env[key] == pytest.approx(expected, rel=1e-9)
            points = zip(env["ax_mps2"], env["ay_mps2"], env["side"], strict=True)
            pure = [ay for ax, ay, s in points if ax == 0.0 and s == side]
            assert pure == [pytest.approx(expected, rel=1e-9)]


def test_envelope_is_a_closed_loop_around_the_origin(gt: dict[str, Any]) -> None:
    for env in _envelopes(gt):
        n = 2 * LEVELS + 2
        assert len(env["ax_mps2"]) == len(env["ay_mps2"]) == len(env["limit"]) == n
        side = env["side"]
        assert side[0] == "braking" and side[LEVELS + 1] == "drive"
        assert set(side[1 : LEVELS + 1]) == {"left"} and set(side[LEVELS + 2 :]) == {"right"}
        ax = np.array(env["ax_mps2"], dtype=float)
        ay = np.array([np.nan if a is None else a for a in env["ay_mps2"]], dtype=float)
        # Braking limit < levels (ascending on the left) < drive limit.
        assert ax[0] < 0 < ax[LEVELS + 1]
        assert np.all(np.diff(ax[: LEVELS + 2]) > 0)
        assert ay[0] == 0.0 and ay[LEVELS + 1] == 0.0
        assert np.all(ay[1 : LEVELS + 1] > 0) and np.all(ay[LEVELS + 2 :] < 0)
        # A left-right symmetric car: the right side mirrors the left (the windows are mirror
        # images and each point converges to 1e-10), so to 1e-6 relative.
        np.testing.assert_allclose(ay[LEVELS + 2 :], -ay[1 : LEVELS + 1][::-1], rtol=1e-6)


def test_power_limits_the_drive_side_at_speed(
    gt: dict[str, Any], vehicles: dict[str, Vehicle]
) -> None:
    v = vehicles["rwd-gt-car"]
    drive = [env["drive_limit_mps2"] for env in _envelopes(gt)]
    assert drive[0] > drive[1] > drive[2] > 0
    fast = _envelopes(gt)[2]
    assert fast["drive_limit"] == "powertrain"
    speed = fast["speed_mps"]
    aero = aero_loads(v.aero, speed)
    # The straight-line point at full throttle is where the powertrain-limited drive limit sits.
    point = solve_points(v, speed, 0.0, 0.0, throttle=1.0)
    r0 = v.tyres.unloaded_radius
    r_loaded = r0 - point.fz / v.tyres.vertical_stiffness
    r_effective = r0 - (r0 - r_loaded) / 3.0
    free = v.tyres.front.forces(
        point.fz, 0.0, 0.0, point.gamma * [1, -1, 1, -1], speed=speed, side="left"
    )
    rolling = float(np.sum(-free.my / r_loaded))
    # The power reaches the ground at the real spin of the driven (rear) wheels,
    # tau = P R_e / ((1 + kappa) V), as a force tau / R_l.
    traction = (
        v.powertrain.max_power * r_effective[2] / ((1.0 + point.kappa[2]) * speed * r_loaded[2])
    )
    expected = (traction - float(aero.drag) - rolling) / v.mass.total
    # Power over speed less drag and the tyres' rolling resistance at free rolling; left out is
    # the rolling resistance's growth with slip, well under 0.1 m/s^2. Until issue 11 the
    # expectation was P / V - drag - f_r W (2.060 m/s^2 against the free-rolling power cap's
    # 2.014); with the power at the real wheel spin the limit is 1.888 m/s^2 and this
    # expectation 1.89 m/s^2.
    assert fast["drive_limit_mps2"] == pytest.approx(expected, abs=0.1)


def test_downforce_widens_the_envelope_with_speed(gt: dict[str, Any]) -> None:
    env = _envelopes(gt)
    lateral = [e["lateral_limit_mps2"] for e in env]
    braking = [e["braking_limit_mps2"] for e in env]
    assert lateral[0] < lateral[1] < lateral[2]
    assert braking[0] > braking[1] > braking[2]
    # 2.2 m^2 of downforce area at 250 km/h adds half the car's weight in load: at least +25 %.
    assert lateral[2] > 1.25 * lateral[0]


def test_no_downforce_no_widening(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    flat = dataclasses.replace(v, aero=dataclasses.replace(v.aero, downforce_area=0.0))
    result = compute.run("gg", flat, {"speed_kph": [60, 200], "ax_levels": 1})
    slow, fast = (e["lateral_limit_mps2"] for e in result["envelopes"])
    # Without downforce only the tyres' speed terms and the drag's load shift change the grip:
    # within 5 %, against +25 % and more with the wing.
    assert fast == pytest.approx(slow, rel=0.05)


def test_limits_name_their_cause(gt: dict[str, Any]) -> None:
    for env in _envelopes(gt):
        for limit, axle, throttle in zip(
            env["limit"], env["limit_axle"], env["throttle"], strict=True
        ):
            assert limit in ("tyres", "powertrain", "brakes", None)
            # An axle is named exactly where the tyres limit.
            assert (axle in ("front", "rear")) == (limit == "tyres")
            if limit == "powertrain":
                assert throttle >= CANDIDATE_COMMAND
            if limit == "brakes":
                assert throttle <= -CANDIDATE_COMMAND
        assert env["braking_limit"] == "tyres"
    # At 60 km/h the rear-driven car spins its rear tyres before it runs out of torque.
    slow = _envelopes(gt)[0]
    assert slow["drive_limit"] == "tyres"
    assert slow["limit_axle"][slow["side"].index("drive")] == "rear"


def test_combined_slip_costs_lateral_grip(gt: dict[str, Any]) -> None:
    for env in _envelopes(gt):
        lateral = env["lateral_limit_mps2"]
        for ax, ay, side in zip(env["ax_mps2"], env["ay_mps2"], env["side"], strict=True):
            limit = env["drive_limit_mps2"] if ax > 0 else env["braking_limit_mps2"]
            if side == "left" and ay is not None and abs(ax) >= 0.5 * abs(limit):
                # Using half the longitudinal grip or more leaves less than the pure lateral.
                assert ay < lateral


def test_front_driver_saturates_its_front_axle_on_drive(vehicles: dict[str, Vehicle]) -> None:
    result = compute.run("gg", vehicles["fwd-touring-car"], {"speed_kph": [60], "ax_levels": 3})
    env = result["envelopes"][0]
    drive = env["side"].index("drive")
    assert env["limit"][drive] == "tyres" and env["limit_axle"][drive] == "front"
    assert 0.6 * GRAVITY < env["lateral_limit_mps2"] < 1.3 * GRAVITY
    assert result["metrics"]["lateral_limit_60kph_mps2"] == env["lateral_limit_mps2"]


def test_above_top_speed_there_is_no_constant_speed_point(vehicles: dict[str, Vehicle]) -> None:
    # 60 kW against 1.2 m^2 of drag area: the Formula Student car cannot hold 160 km/h.
    result = compute.run("gg", vehicles["formula-student"], {"speed_kph": [160], "ax_levels": 1})
    env = result["envelopes"][0]
    # Full throttle still decelerates it: the "drive" limit is the least deceleration it holds,
    # the powertrain's; the envelope is a loop below ax = 0 with no pure-lateral point.
    assert env["drive_limit"] == "powertrain"
    assert env["braking_limit_mps2"] < env["drive_limit_mps2"] < 0
    assert max(env["ax_mps2"]) < 0
    assert env["lateral_limit_mps2"] is None
    assert env["ay_mps2"][1] > 0 and env["ay_mps2"][3] < 0


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({}, "speed_kph"),
        ({"speed_kph": [60, 0]}, "speed_kph[1]"),
        ({"speed_kph": [60], "ax_levels": 2.5}, "ax_levels"),
        ({"speed_kph": list(range(10, 140, 10))}, "speed_kph"),
    ],
)
def test_gg_params_name_the_field(params: dict[str, Any], field: str) -> None:
    with pytest.raises(compute.ParamError) as err:
        compute.check_params("gg", params)
    assert err.value.field == field


def test_gg_job_size_is_bounded() -> None:
    small = compute.grid_points("gg", {"speed_kph": [60, 100, 160]})
    large = compute.grid_points("gg", {"speed_kph": list(range(20, 260, 20)), "ax_levels": 41})
    # The service's default limit is 20000 points per job: the default g-g-V fits, the largest
    # request does not.
    assert small < 20_000 < large


def test_csv_has_one_row_per_envelope_point(gt: dict[str, Any]) -> None:
    lines = compute.result_to_csv(gt).splitlines()
    header = lines[0].split(",")
    assert len(lines) - 1 == sum(len(e["ay_mps2"]) for e in _envelopes(gt))
    assert {"speed_mps", "ax_mps2", "ay_mps2", "limit", "limit_axle"} <= set(header)
    assert "levels" not in header


def test_usage_of_the_example_lap_over_the_gt_envelopes(gt: dict[str, Any]) -> None:
    from cornerlab.telemetry import envelope_usage, read_telemetry
    from tests.analysis.conftest import TELEMETRY

    stats = envelope_usage(gt["envelopes"], read_telemetry(TELEMETRY)).statistics()
    # The synthetic lap was written at 0.8-1.25 g in corners and braking zones, inside the GT
    # car's envelope (1.05-1.5 g lateral, 1.1-1.8 g braking), and near zero on the straights.
    assert stats["valid"] == 221
    assert 0.3 < stats["median_usage"] < stats["p95_usage"] < 1.1


def test_progress_rises_and_cancel_stops(vehicles: dict[str, Vehicle]) -> None:
    from cornerlab.progress import JobCancelled

    v = vehicles["formula-student"]
    seen: list[float] = []
    compute.run("gg", v, {"speed_kph": [60], "ax_levels": 1}, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and 0 < seen[0] < 1
    # Cancelled once the first progress is reported: stops inside the computation.
    calls: list[float] = []
    with pytest.raises(JobCancelled):
        compute.run(
            "gg",
            v,
            {"speed_kph": [60, 80], "ax_levels": 3},
            progress=calls.append,
            cancelled=lambda: len(calls) > 0,
        )
    assert 0 < len(calls) and max(calls) < 1.0


def test_more_power_lifts_a_powertrain_limited_point(
    gt: dict[str, Any], vehicles: dict[str, Vehicle]
) -> None:
    # At 250 km/h the drive-side level next to the power limit is the powertrain's: with ten
    # times the power the same grid trims more ay; its neighbour at a_t = 0 is the tyres'.
    fast = _envelopes(gt)[2]
    drive = fast["side"].index("drive")
    assert fast["limit"][drive - 1] == "powertrain"
    assert fast["limit"][fast["ax_mps2"].index(0.0)] == "tyres"
    v = vehicles["rwd-gt-car"]
    strong = dataclasses.replace(
        v, powertrain=dataclasses.replace(v.powertrain, max_power=10 * v.powertrain.max_power)
    )
    level = next(
        lv for lv in fast["levels"] if lv["tangential_accel_mps2"] == fast["ax_mps2"][drive - 1]
    )
    params = {
        "speed_kph": 250.0,
        "beta_deg": level["left"]["beta_deg"],
        "steer_deg": level["left"]["steer_deg"],
        "tangential_accel_mps2": level["tangential_accel_mps2"],
    }
    more = compute.run("ymd", strong, params)["metrics"]["max_trim_ay_mps2"]
    assert more > 1.005 * fast["ay_mps2"][drive - 1]


def test_top_speed_balances_power_against_drag() -> None:
    """Linear tyres, rigid radius, no rolling resistance or downforce: at the top speed the rear
    tyres carry the drag, F_x = D / 2 = C kappa each, and the wheels take the power at their
    spin (1 + kappa) V / R: D (1 + D / (2 C)) V = P, a scalar equation in V."""
    from scipy.optimize import brentq

    car = linear_car()
    car = dataclasses.replace(
        car,
        aero=dataclasses.replace(car.aero, drag_area=0.8),
        tyres=dataclasses.replace(car.tyres, vertical_stiffness=1e15),
    )
    c = 150_000.0
    q = 0.5 * car.aero.air_density * car.aero.drag_area

    def balance(v: float) -> float:
        drag = q * v * v
        return drag * (1.0 + drag / (2.0 * c)) * v - car.powertrain.max_power

    expected = brentq(balance, 10.0, 150.0, xtol=1e-12)
    # Bracketed to 2 mm/s and interpolated linearly in a_t: the interpolation error is
    # (h^2 / 8) a'' / a' ~ 1e-8 m/s; 1e-7 relative.
    assert top_speed(car) == pytest.approx(expected, rel=1e-7)
    # Without drag nothing stops the car within the searched range.
    assert np.isnan(top_speed(linear_car()))


def test_envelopes_beyond_the_top_speed_say_why(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["rwd-gt-car"]
    v_max = top_speed(v)
    below, above = gg_envelopes(v, [0.9 * v_max, 1.1 * v_max], ax_levels=3)
    assert below.status == "ok" and below.reason is None and below.drive_limit > 0
    assert above.status == "beyond_top_speed" and "top speed" in str(above.reason)
    # Above the top speed full throttle still decelerates the car; braking works as before.
    assert above.drive_limit < 0 and above.braking_limit < above.drive_limit
    result = compute.run("gg", v, {"speed_kph": [100.0], "ax_levels": 1})
    assert result["top_speed_kph"] == pytest.approx(v_max * 3.6, rel=1e-12)
    assert result["envelopes"][0]["status"] == "ok"


def test_walking_pace_is_limited_by_the_steering_lock(vehicles: dict[str, Vehicle]) -> None:
    v = vehicles["fwd-touring-car"]
    env = gg_envelopes(v, [15 / 3.6], ax_levels=1)[0]
    m = env.side.index("left")
    # At 15 km/h the grip would need a circle far tighter than 40 deg of steer turns: the
    # trim sits on the lock, and ay = V^2 / R stays well below the tyres' ~1 g.
    assert env.limit[m] == "steering" and env.axle[m] is None
    assert abs(env.steer[m]) == pytest.approx(np.radians(STEER_LOCK_DEG), rel=0.02)
    assert 0.1 * GRAVITY < env.lateral_accel[m] < 0.6 * GRAVITY


def test_steer_beyond_a_steer_table_is_a_point_status() -> None:
    from cornerlab.setup import vehicle_from_file
    from cornerlab.solver import STEER_RANGE
    from tests.analysis.conftest import EXAMPLES

    tabled = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    # The tabled car's steer table spans +-24 deg of mean road-wheel angle (+-40 mm of rack).
    pts = solve_points(tabled, 20.0, 0.0, np.radians([2.0, 30.0]), tangential_accel=0.0)
    assert pts.converged.tolist() == [True, False]
    assert pts.status[1] == STEER_RANGE and np.isnan(pts.yaw_moment[1])


def test_pure_lateral_limit_near_the_top_speed_is_the_powertrains() -> None:
    from cornerlab.setup import vehicle_from_file
    from cornerlab.ymd import ymd_metrics
    from tests.analysis.conftest import EXAMPLES

    tabled = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    kph = np.arange(285.0, 301.0)
    envs = gg_envelopes(tabled, kph / 3.6, ax_levels=1)
    left = np.array([env.lateral_accel[env.side.index("left")] for env in envs])
    right = np.array([env.lateral_accel[env.side.index("right")] for env in envs])
    for env in envs:
        for side in ("left", "right"):
            m = env.side.index(side)
            # Holding a_t = 0 in a corner this close to the top speed takes all the power.
            assert env.limit[m] == "powertrain" and env.throttle[m] == 1.0
    # A symmetric car: the same limit both ways (full-throttle roots to ~1e-11 m/s^2).
    np.testing.assert_allclose(right, -left, atol=1e-9)
    # Falling with speed toward the top speed (the power left for cornering falls), and
    # smooth: each 1 km/h step within 1.5x of the one before (they grow by at most 16 % here
    # as the limit steepens toward the top speed; a level losing the powertrain's label fell
    # 1.9 m/s^2 in one step and rose again in the next).
    steps = np.diff(left)
    assert np.all(steps < 0.0)
    ratio = steps[1:] / steps[:-1]
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio
    # A fine YMD (0.01 deg of beta, 0.004 deg of steer, off the root's own values) around the
    # limit holds no trim above it and falls short of it by less than two steer columns' ay
    # change along its trim line: its last crossing lies where the column beyond has a point
    # failing with the throttle limit, and the root lies before the next column's crossing.
    picked = [1, 6, 11, 15]
    for k in picked:
        env = envs[k]
        m = env.side.index("left")
        beta = env.beta[m] + (np.arange(-50, 51) * 0.01 + 0.0037) * DEG
        steer = env.steer[m] + (np.arange(-25, 26) * 0.004 + 0.0013) * DEG
        pts = solve_points(tabled, env.speed, beta[:, None], steer[None, :], tangential_accel=0.0)
        metrics = ymd_metrics(beta, steer, pts, tabled, env.speed)
        columns: dict[float, float] = {}
        for t in metrics.trim_line:
            if t.lateral_accel > 0:
                columns[t.steer] = max(columns.get(t.steer, -np.inf), t.lateral_accel)
        by_steer = [columns[s] for s in sorted(columns)]
        j = int(np.argmax(by_steer))
        column_step = by_steer[j] - by_steer[j - 1]
        gap = left[k] - metrics.max_trim_ay
        assert -1e-9 <= gap <= 2.0 * column_step, (kph[k], gap, column_step)
