"""The quasi-steady lap: closed forms, invariants and the g-g-V it runs on.

Most tests share the GT example's g-g-V (`conftest.gt`). Tolerances are justified where they are
stated; "lookup" errors are those of the g-g-V's tables (≤ 0.25 m/s speed steps, 129 columns in
ρ), an order below the envelope's own interpolation between speeds.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from cornerlab import kinds
from cornerlab.gg import gg_envelopes, longitudinal_limits
from cornerlab.kinds.lap import TrackContext
from cornerlab.lap import LIMITS, lap_states, quasi_steady_lap, run_lap, sector_times
from cornerlab.lap_compare import compare_measured
from cornerlab.lap_envelope import GGV, compute_envelopes, ggv_from_envelopes, throttle_scan
from cornerlab.telemetry import ray_radius
from cornerlab.track import (
    MeasuredLap,
    Track,
    corners,
    read_track,
    track_from_curvature,
    track_sha256,
)
from cornerlab.tyre import LinearTyre
from cornerlab.vehicle import Powertrain, Tyres
from tests.lap.conftest import TRACKS, CarGGV
from tests.vehicles import linear_car


def circle(radius: float, *, right: bool = False, mesh_m: float = 2.0) -> Track:
    k = -1 / radius if right else 1 / radius
    return track_from_curvature([0.0, 2 * math.pi * radius], [k, k], closed=True, mesh_m=mesh_m)


def straight(length: float) -> Track:
    return track_from_curvature([0.0, length], [0.0, 0.0], closed=False)


# -- closed forms ---------------------------------------------------------------------------------
@pytest.mark.parametrize("right", [False, True])
def test_circle_lap_time_is_the_cornering_fixed_point(gt: CarGGV, right: bool) -> None:
    radius = 40.0
    lap = quasi_steady_lap(circle(radius, right=right), gt.default)
    side = 1 if right else 0
    zero = int(np.flatnonzero(gt.default.fractions == 0)[0])

    def excess(v: float) -> float:
        # V² / R against a_y,max(V) of the g-g-V's own PCHIP loops (not its lookup tables).
        return v**2 / radius - gt.default.loop_at(v, side)[1][zero]

    v = brentq(excess, 5.0, 60.0, xtol=1e-12)
    # 0.1 % as asked; the lookup tables reproduce the loops to ~1e-6 here.
    assert lap.lap_time == pytest.approx(2 * math.pi * radius / v, rel=1e-3)
    assert lap.lap_time == pytest.approx(2 * math.pi * radius / v, rel=1e-5)
    assert set(lap.limit) == {"lateral"} and lap.sweeps == 1
    np.testing.assert_allclose(lap.tangential_accel, 0.0)


def test_circle_speed_against_a_fresh_envelope(gt: CarGGV) -> None:
    # The envelope computed at the lap's own speed holds the lap's a_y: the g-g-V's
    # interpolation between its speeds (here 30 and 99 km/h) is good to 0.5 % in a_y there.
    radius = 40.0
    lap = quasi_steady_lap(circle(radius), gt.default)
    v = float(lap.speed[0])
    env = gg_envelopes(gt.vehicle, [v])[0]
    k = env.level_index(0.0)
    assert k is not None
    assert v**2 / radius == pytest.approx(env.level_limits[k][0].lateral_accel, rel=5e-3)


def test_straight_from_rest_matches_an_independent_integration(gt: CarGGV) -> None:
    track = straight(1500.0)
    lap = quasi_steady_lap(track, gt.default, start_speed=0.0)
    # Independent: gg's own pure drive limits every 5 km/h, PCHIP, and an adaptive RK45 of
    # du/ds = 2 a_x(V) in u = V² (regular at rest), held below 5 km/h like the g-g-V.
    speeds = np.arange(5.0, 301.0, 5.0) / 3.6
    drive, _ = longitudinal_limits(gt.vehicle, speeds)
    a = PchipInterpolator(speeds, drive.tangential_accel)

    def rhs(_: float, u: np.ndarray) -> np.ndarray:
        return 2 * a(np.clip(np.sqrt(max(u[0], 0.0)), speeds[0], speeds[-1]))

    sol = solve_ivp(rhs, (0.0, 1500.0), [0.0], rtol=1e-10, atol=1e-8, dense_output=True)
    v_ref = np.sqrt(sol.sol(track.distance)[0])
    moving = track.distance >= 20.0
    # The g-g-V takes the tyre-limited drive limit from its envelopes at 30 and 99 km/h only
    # (0.5 % off gg's value at 60 km/h, where the aero load has grown), the power-limited one
    # from its 2.5 km/h scan: speeds agree to 0.3 %, the time to 1500 m to 0.2 %.
    np.testing.assert_allclose(lap.speed[moving], v_ref[moving], rtol=3e-3)
    t_ref = float(np.sum(np.diff(track.distance) / (0.5 * (v_ref[1:] + v_ref[:-1]))))
    assert lap.lap_time == pytest.approx(t_ref, rel=2e-3)
    assert lap.limit[1] == "drive" and lap.limit[-1] == "powertrain"
    assert lap.speed[0] == 0.0


def _power_limited_car(longitudinal_stiffness: float) -> tuple[GGV, float, float]:
    """A linear-tyre (unlimited grip), no-drag, no-rolling-resistance RWD car whose torque limit
    is out of reach above 2 m/s: only the power limits it. The tyres are vertically rigid so the
    loaded radius is the unloaded one. Returns its g-g-V, power [W] and mass [kg]."""
    tyre = LinearTyre(cornering_stiffness=80_000.0, longitudinal_stiffness=longitudinal_stiffness)
    power, mass = 370_000.0, 1300.0
    car = dataclasses.replace(
        linear_car(),
        tyres=Tyres(tyre, tyre, 1e9, 0.3943, 0.0),
        powertrain=Powertrain("RWD", power, 1e5, 0.0),
    )
    scan = throttle_scan(car)
    assert scan.capped  # no drag: it still accelerates at 600 km/h
    envelopes, notes = compute_envelopes(car, np.array([50.0, 400.0]) / 3.6, ax_levels=3)
    return ggv_from_envelopes(envelopes, scan, warnings=notes), power, mass


def test_constant_power_closed_form() -> None:
    # The power is delivered at the driven wheels' spin V (1 + kappa) (issue 11), so a tyre
    # this stiff (kappa < 5e-5 at 30 m/s) puts m V dV/ds = P within 5e-5: from V0,
    # V(s)^3 = V0^3 + 3 P s / m and t(s) = m (V^2 - V0^2) / 2P.
    ggv, power, mass = _power_limited_car(1.5e8)
    v0 = 30.0
    track = straight(1000.0)
    lap = quasi_steady_lap(track, ggv, start_speed=v0)
    v = np.cbrt(v0**3 + 3 * power * track.distance / mass)
    t = mass * (v**2 - v0**2) / (2 * power)
    # The scan's 2.5 km/h linear interpolation of P / (m V) errs by (dV / V)^2 / 8 < 1e-4, Heun
    # on a 2 m mesh by less: 5e-4 leaves room and still fails a first-order integrator.
    np.testing.assert_allclose(lap.speed, v, rtol=5e-4)
    np.testing.assert_allclose(lap.time[1:], t[1:], rtol=5e-4)
    assert set(lap.limit) == {"powertrain"}


def test_constant_power_with_wheel_slip() -> None:
    # With C_kappa = 150 kN per tyre the driven wheels spin 4 % faster than the car at 30 m/s:
    # the tractive force F = 2 C_kappa kappa then solves F V (1 + kappa) = P, i.e.
    # kappa = (sqrt(1 + 2 P / (C_kappa V)) - 1) / 2, and m V dV/ds = F (0.75 % slower than the
    # slip-free car after 1000 m). Independent: that ODE by RK45; tolerance as above.
    stiffness = 150_000.0
    ggv, power, mass = _power_limited_car(stiffness)
    v0 = 30.0
    track = straight(1000.0)
    lap = quasi_steady_lap(track, ggv, start_speed=v0)

    def rhs(_: float, y: np.ndarray) -> np.ndarray:
        kappa = (np.sqrt(1.0 + 2.0 * power / (stiffness * y[0])) - 1.0) / 2.0
        return 2.0 * stiffness * kappa / (mass * y[0])

    sol = solve_ivp(rhs, (0.0, 1000.0), [v0], rtol=1e-10, atol=1e-10, dense_output=True)
    np.testing.assert_allclose(lap.speed, sol.sol(track.distance)[0], rtol=5e-4)
    slip_free = np.cbrt(v0**3 + 3 * power * track.distance / mass)
    assert lap.speed[-1] < slip_free[-1] * (1 - 5e-3)


# -- invariants -----------------------------------------------------------------------------------
def test_mesh_independence(gt: CarGGV) -> None:
    coarse = quasi_steady_lap(read_track(TRACKS / "circuit.csv", mesh_m=2.0), gt.default)
    fine = quasi_steady_lap(read_track(TRACKS / "circuit.csv", mesh_m=1.0), gt.default)
    assert fine.lap_time == pytest.approx(coarse.lap_time, rel=2e-3)


def test_mirrored_track(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    # Mirroring the track and the car together is exact, whatever the car.
    both = quasi_steady_lap(track.mirrored(), gt.default.mirrored())
    assert both.lap_time == pytest.approx(lap.lap_time, rel=1e-12)
    # The GT car is left-right symmetric, and so are its envelopes at the speeds the lap
    # runs at (the gg mirrors the better side's window), so the mirrored track takes the same
    # time. (An open track run backwards with drive and brake limits swapped need not agree:
    # its start speed becomes an end condition and the lap's free end a start, and the
    # braking and drive envelopes differ in shape, so it is not the same problem.)
    ggv = gt.default
    fast = ggv.speeds >= 0.9 * lap.speed.min()
    assert np.max(np.abs(ggv.lateral[0, fast] - ggv.lateral[1, fast])) < 1e-9
    mirrored = quasi_steady_lap(track.mirrored(), gt.default)
    assert mirrored.lap_time == pytest.approx(lap.lap_time, rel=1e-6)


def test_no_point_leaves_the_envelope(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    ggv = gt.default
    v, ax, ay = lap.speed, lap.tangential_accel, lap.lateral_accel
    side = (ay < 0).astype(int)
    # Against the lookups the lap ran on: exact.
    assert np.all(np.abs(ay) <= ggv.lateral_limit(v, side) * (1 + 1e-12))
    assert np.all(ax <= ggv.drive_limit(v, ay) + 1e-12)
    assert np.all(ax >= ggv.braking_limit(v, ay) - 1e-12)
    # Against the loops interpolated at each node's own speed (ray from the origin of the
    # (a_y, a_t) plane to the loop): within the lookup error, 1e-3.
    usage = []
    for i in range(v.size):
        at, lat = ggv.loop_at(float(v[i]), int(side[i]))
        poly_ay = np.concatenate([lat, -lat[::-1]])
        poly_at = np.concatenate([at, at[::-1]])
        radius = ray_radius(poly_ay, poly_at, np.array([math.atan2(ax[i], abs(ay[i]))]))[0]
        usage.append(math.hypot(ax[i], ay[i]) / radius)
    assert max(usage) <= 1 + 1e-3
    # The lap lives on the boundary: most nodes use the whole envelope.
    assert np.median(usage) > 0.99


def test_closed_and_open_laps(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    # Closed: one sweep pair from the slowest point, start and end speed agree.
    assert lap.closed and lap.sweeps == 1
    assert lap.speed[-1] == pytest.approx(lap.speed[0], rel=1e-12)
    assert lap.speed.min() == pytest.approx(lap.cornering_speed.min(), rel=1e-12)
    assert set(lap.limit) == set(LIMITS) - {"top_speed"}
    # The tightest point of every corner up to 150 m radius is on the cornering limit (the
    # faster ones may be taken below it, the car not reaching that speed between them).
    for c in corners(track):
        if c.radius_m <= 150.0:
            assert lap.limit[int(np.searchsorted(track.distance, c.apex_m))] == "lateral", c
    # Open: the start speed is held, and the lap is slower from rest than on the flying lap.
    opened = dataclasses.replace(track, closed=False)
    from_rest = quasi_steady_lap(opened, gt.default, start_speed=0.0)
    assert from_rest.speed[0] == 0.0 and from_rest.lap_time > lap.lap_time
    flying = quasi_steady_lap(opened, gt.default, start_speed=float(lap.speed[0]))
    # The same start speed and no constraint at the end: at most the closed lap's time.
    assert flying.lap_time <= lap.lap_time * (1 + 1e-12)


def test_braking_into_the_hairpin(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    apex = int(np.argmax(np.abs(track.curvature)))
    before = lap.limit[apex - 60 : apex - 15]
    assert set(before) == {"brakes"}
    assert np.all(lap.tangential_accel[apex - 60 : apex - 15] < -8.0)
    assert np.all(np.diff(lap.speed[apex - 60 : apex - 15]) < 0)


def test_speed_set_against_a_denser_one(gt: CarGGV) -> None:
    # The default speed set (8 envelopes) against it plus every midpoint (15): the lap times of
    # the example tracks agree to 0.2 %, the bound of the mesh test, and an order below what a
    # setup change such as +10 % downforce moves (about 1 %).
    for name in ("circuit", "oval", "skidpad"):
        track = read_track(TRACKS / f"{name}.csv")
        default = quasi_steady_lap(track, gt.default).lap_time
        dense = quasi_steady_lap(track, gt.dense).lap_time
        assert default == pytest.approx(dense, rel=2e-3), name


def test_grip_scale_is_one_scale_on_the_envelope(gt: CarGGV) -> None:
    # On the skidpad V² / R = λ a_y,max(V): with a_y,max almost constant at 75 km/h the lap
    # time scales by about 1 / √λ (downforce makes it a little less).
    track = circle(40.0)
    base = quasi_steady_lap(track, gt.default).lap_time
    slow = quasi_steady_lap(track, gt.default.scaled(0.9)).lap_time
    assert slow / base == pytest.approx(1 / math.sqrt(0.9), rel=5e-3)


# -- sectors, states, measured laps, the result ---------------------------------------------------
def test_sector_times_sum_to_the_lap_time(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    sectors = sector_times(track, lap)
    assert [s["index"] for s in sectors] == [1, 2, 3]
    assert sum(s["time_s"] for s in sectors) == pytest.approx(lap.lap_time, rel=1e-12)
    # Without a sector column: equal thirds by distance.
    oval = read_track(TRACKS / "oval.csv")
    starts = [s["start_m"] for s in sector_times(oval, quasi_steady_lap(oval, gt.default))]
    assert starts == pytest.approx([0.0, oval.length / 3, 2 * oval.length / 3], abs=oval.mesh)


def test_states_along_a_braking_zone_and_corner(gt: CarGGV) -> None:
    full = read_track(TRACKS / "circuit.csv")
    closed = quasi_steady_lap(full, gt.default)
    part = (full.distance >= 600.0) & (full.distance <= 900.0)  # T1: brake, hairpin, exit
    track = track_from_curvature(full.distance[part], full.curvature[part], closed=False)
    lap = quasi_steady_lap(track, gt.default, start_speed=float(closed.speed[part][0]))
    states = lap_states(gt.vehicle, lap, gt.default)
    ok = states["converged"]
    assert states["converged_share"] >= 0.95
    assert set(np.unique(states["target_scale"][ok])) <= {0.995, 0.98, 0.95}
    # The loads carry the weight and the downforce (vertical balance of the solver).
    v = lap.speed[ok]
    aero = 0.5 * 1.2 * 2.2 * v**2
    np.testing.assert_allclose(np.sum(states["fz_N"][ok], axis=1), 1300 * 9.80665 + aero, rtol=1e-6)
    limit = np.array(lap.limit)[ok]
    steer = states["steer_deg"][ok]
    throttle = states["throttle"][ok]
    # The hairpin is a right-hander: the car steers right in it, brakes into it.
    assert np.all(steer[limit == "lateral"] < 0)
    assert np.all(throttle[limit == "brakes"] < 0)
    assert np.all(throttle[limit == "powertrain"] > 0.9)


def test_grip_factor_recovers_a_known_scale(gt: CarGGV) -> None:
    track = read_track(TRACKS / "circuit.csv")
    lap = quasi_steady_lap(track, gt.default)
    driver = quasi_steady_lap(track, gt.default.scaled(0.93))
    rng = np.random.default_rng(3)
    measured = MeasuredLap(
        distance=track.distance * 1.003,  # a logger's odometer runs 0.3 % long
        speed=driver.speed * (1 + rng.normal(0.0, 0.005, driver.speed.size)),
        time=driver.time,
        source="driver.csv",
    )
    out = compare_measured(
        measured, lap, lambda grip: quasi_steady_lap(track, gt.default.scaled(grip))
    )
    assert out["distance_scale"] == pytest.approx(1 / 1.003, rel=1e-12)
    # Zero-mean 0.5 % speed noise on 3000 nodes moves a least-squares scale by far less than
    # the fit's 1e-4 tolerance; the speed trace pins λ to 0.2 %.
    assert out["grip_factor"] == pytest.approx(0.93, abs=2e-3)
    assert out["delta_time_s"][-1] == pytest.approx(driver.lap_time - lap.lap_time, rel=1e-9)
    assert out["fitted"]["lap_time_s"] == pytest.approx(driver.lap_time, rel=2e-3)
    assert out["fitted"]["rms_speed_error_mps"] < out["rms_speed_error_mps"]


def test_lap_kind_writes_the_spec_body(gt: CarGGV) -> None:
    text = (TRACKS / "circuit.csv").read_text()
    sha = track_sha256(text)
    context = TrackContext(vehicle=gt.vehicle, setup_name="GT", track_text={sha: text}.__getitem__)
    speeds = [60.0, 120.0]  # two small envelopes: this checks the plumbing, not the physics
    params = {
        "track_sha256": sha,
        "track_name": "circuit.csv",
        "speeds_kph": speeds,
        "ax_levels": 3,
    }
    result = kinds.run("lap", context, params)
    assert list(result)[:3] == ["kind", "solver_version", "setup"] and list(result)[-1] == "params"
    assert result["kind"] == "lap" and result["setup"]["name"] == "GT"
    assert set(result["track"]) >= {"name", "length_m", "closed", "sha256"}
    assert result["track"]["sha256"] == sha and result["track"]["name"] == "circuit"
    channels = result["channels"]
    track = read_track(TRACKS / "circuit.csv")
    for key in ("distance_m", "time_s", "speed_mps", "ax_mps2", "ay_mps2", "curvature_1pm"):
        assert len(channels[key]) == track.distance.size
    assert set(channels["limit"]) <= set(LIMITS)
    assert result["lap_time_s"] == channels["time_s"][-1] == result["metrics"]["lap_time_s"]
    assert [set(s) for s in result["sectors"]] == [{"index", "start_m", "time_s"}] * 3
    assert "states" not in result and "measured" not in result
    shares = [v for k, v in result["metrics"].items() if k.startswith("time_share_")]
    assert sum(shares) == pytest.approx(1.0)
    # The kind is the physics module's lap: the same inputs give the same numbers.
    direct = run_lap(gt.vehicle, track, speeds=np.array(speeds) / 3.6, ax_levels=3)
    assert result["lap_time_s"] == pytest.approx(direct.lap.lap_time, rel=1e-12)
    assert result["params"]["track_sha256"] == sha and "track_csv" not in result["params"]


def test_lap_kind_errors_name_the_field(gt: CarGGV) -> None:
    plain = kinds.RunContext(vehicle=gt.vehicle)
    with pytest.raises(kinds.ParamError) as caught:
        kinds.run("lap", plain, {"track_sha256": "0" * 64})
    assert caught.value.field == "track_sha256" and "no track store" in str(caught.value)
    with pytest.raises(kinds.ParamError) as caught:
        kinds.run("lap", plain, {"track_csv": "distance_m,curvature_1pm\n0,0\n5,0.5\n"})
    assert caught.value.field == "track_csv"
    assert "track:3: column curvature_1pm: |κ| = 0.5 1/m exceeds" in str(caught.value)
    with pytest.raises(kinds.ParamError) as caught:
        kinds.parse("lap", {"mesh_m": 2.0})
    assert str(caught.value) == "track_sha256 or track_csv is required (give one)"
    # The service checks a job before storing it: the inline track must parse; a stored track
    # is the service's to look up (its track library, issue 13: the check used to refuse a
    # sha256 when the service had none), so the kind's check leaves it alone.
    kind = kinds.get("lap")
    assert kind.check is not None
    kind.check(kind.parse({"track_sha256": "a" * 64}), {})
    with pytest.raises(kinds.ParamError) as caught:
        kind.check(kind.parse({"track_csv": "x_m,y_m\n0,0\n"}), {})
    assert caught.value.field == "track_csv" and "at least 5" in str(caught.value)
    kind.check(kind.parse({"track_csv": (TRACKS / "skidpad.csv").read_text()}), {})


def test_envelopes_past_the_tyre_range_are_said_in_the_warnings(gt: CarGGV) -> None:
    # An envelope flagged tyre_range (the tyre file used beyond its valid range: several roots
    # of the wheel equations) stays in the g-g-V but the lap must say its figures there are not
    # reliable; the GT car's own envelopes are all within range.
    assert not any("tyre_range" in note for note in gt.default.warnings)
    flagged = [
        dataclasses.replace(env, status="tyre_range") if i in (2, 3) else env
        for i, env in enumerate(gt.envelopes)
    ]
    ggv = ggv_from_envelopes(flagged, gt.scan)
    notes = [note for note in ggv.warnings if "tyre_range" in note]
    speeds = sorted(env.speed * 3.6 for env in gt.envelopes)
    assert notes == [
        f"2 envelopes ({speeds[2]:.1f} .. {speeds[3]:.1f} km/h) use the tyre data beyond their "
        "valid range (status tyre_range): their limits, and the lap time there, are not reliable"
    ]
