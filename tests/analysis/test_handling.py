"""Handling summary: single-track figures against their formulas, the circular test on the full
model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cornerlab import compute
from cornerlab.handling import circular_test, single_track, static_wheel_loads, yaw_rate_gain
from cornerlab.tyre import LinearTyre
from cornerlab.vehicle import GRAVITY, Vehicle
from tests.analysis.conftest import linear_car


def test_single_track_of_the_linear_car() -> None:
    v = linear_car()
    st = single_track(v)
    # Two 80 kN/rad tyres per axle; the finite difference of a linear Fy is exact to rounding.
    assert st.cornering_stiffness_front == pytest.approx(160_000.0, rel=1e-9)
    assert st.cornering_stiffness_rear == pytest.approx(160_000.0, rel=1e-9)
    # b / L = 1.222 / 2.6 and K = (m / L)(b / C_F - a / C_R) = (1300 / 2.6)(1.222 - 1.378) / 160000.
    assert st.weight_front == pytest.approx(1.222 / 2.6, rel=1e-12)
    assert st.understeer_gradient == pytest.approx(1300 / 2.6 * (1.222 - 1.378) / 160_000, rel=1e-9)
    # The CG sits behind the middle (a > b) and both axles are equal: the car oversteers and has
    # a critical speed instead of a characteristic one.
    assert st.understeer_gradient < 0
    assert np.isnan(st.characteristic_speed(2.6))
    assert st.critical_speed(2.6) == pytest.approx(np.sqrt(-2.6 / st.understeer_gradient))
    loads = static_wheel_loads(v)
    assert float(np.sum(loads)) == pytest.approx(1300 * GRAVITY, rel=1e-12)


def test_yaw_rate_gain_peaks_at_the_characteristic_speed() -> None:
    length, k = 2.6, 0.004  # an understeering car, K in rad/(m/s^2)
    v_char = np.sqrt(length / k)
    speeds = np.linspace(1.0, 3 * v_char, 3001)
    gain = yaw_rate_gain(length, k, speeds)
    # d/dV [(V / L) / (1 + K V^2 / L)] = 0 at V^2 = L / K, where the gain is V / (2 L).
    assert speeds[np.argmax(gain)] == pytest.approx(v_char, rel=2e-3)
    assert np.max(gain) == pytest.approx(v_char / (2 * length), rel=1e-6)
    # Neutral steer: r / delta = V / L; oversteer: unstable (NaN) beyond the critical speed.
    np.testing.assert_allclose(yaw_rate_gain(length, 0.0, speeds), speeds / length)
    assert np.isnan(yaw_rate_gain(length, -k, 2 * v_char))


def test_softer_front_tyres_make_the_car_understeer() -> None:
    soft = LinearTyre(cornering_stiffness=50_000.0, longitudinal_stiffness=150_000.0)
    v = linear_car()
    v = dataclasses.replace(v, tyres=dataclasses.replace(v.tyres, front=soft))
    st = single_track(v)
    assert st.understeer_gradient > 0
    assert np.isfinite(st.characteristic_speed(v.wheelbase))


@pytest.mark.parametrize(("radius", "tolerance"), [(40.0, 0.03), (100.0, 0.005)])
def test_circular_test_matches_the_single_track_model(radius: float, tolerance: float) -> None:
    # The linear car's full model differs from the bicycle only by the track-width kinematics,
    # O((t / 2R)^2): ~2 % at 40 m, ~0.1 % at 100 m.
    v = linear_car()
    circle = circular_test(v, radius)
    st = single_track(v)
    assert circle.understeer_gradient == pytest.approx(st.understeer_gradient, rel=tolerance)
    # At ay -> 0 the steer is the Ackermann angle L / R.
    low = circle.lateral_accel < 0.25 * GRAVITY
    intercept = np.polyfit(circle.lateral_accel[low], circle.steer[low], 1)[1]
    assert intercept == pytest.approx(np.arctan(v.wheelbase / radius), rel=5e-3)
    np.testing.assert_allclose(circle.speed, np.sqrt(circle.lateral_accel * radius))


def test_circular_test_of_the_reference_cars(vehicles: dict[str, Vehicle]) -> None:
    result = compute.run("handling", vehicles["fwd-touring-car"], {"radius_m": [40]})
    circle = result["circular"][0]
    ay = np.array(circle["ay_mps2"])
    steer = np.array(circle["steer_deg"])
    assert np.all(np.diff(ay) > 0)
    # A front-heavy front-driver understeers: steer grows with ay (full model and single track).
    assert circle["understeer_gradient_deg_per_g"] > 0
    assert result["understeer_gradient_deg_per_g"] > 0
    assert steer[-1] > steer[0]
    # The limit of a road car on street tyres: between 0.7 and 1.3 g.
    assert 0.7 * GRAVITY < circle["limit_ay_mps2"] < 1.3 * GRAVITY
    assert circle["limit_ay_mps2"] == pytest.approx(ay[-1])
    assert result["critical_speed_mps"] is None and result["characteristic_speed_mps"] > 0
    assert result["metrics"]["circle_40m_limit_ay_mps2"] == circle["limit_ay_mps2"]


def test_handling_params_name_the_field() -> None:
    with pytest.raises(compute.ParamError) as err:
        compute.check_params("handling", {"radius_m": [40, 1e6]})
    assert err.value.field == "radius_m[1]"
    assert compute.check_params("handling", {})["radius_m"] == [40.0, 100.0]


def test_handling_csv_has_one_row_per_circle_point(vehicles: dict[str, Vehicle]) -> None:
    result = compute.run("handling", vehicles["rwd-gt-car"], {"radius_m": [100]})
    lines = compute.result_to_csv(result).splitlines()
    assert len(lines) - 1 == len(result["circular"][0]["ay_mps2"])
    assert lines[0].startswith("radius_m,ay_mps2")
