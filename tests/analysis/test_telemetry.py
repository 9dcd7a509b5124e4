"""Measured data: CSV import with units and clear errors, ray radius, envelope usage."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cornerlab.telemetry import (
    Telemetry,
    TelemetryError,
    envelope_usage,
    ray_radius,
    read_telemetry,
    usage_json,
)
from cornerlab.vehicle import GRAVITY
from tests.analysis.conftest import TELEMETRY


def test_example_log_is_read_in_si() -> None:
    log = read_telemetry(TELEMETRY)
    assert log.columns == {"ax": "ax_g", "ay": "ay_g", "speed": "speed_kph"}
    assert log.units == {"ax": "g", "ay": "g", "speed": "kph"}
    # First data row: 80.00 km/h, ax -0.0203 g, ay 0.8570 g.
    assert log.speed[0] == pytest.approx(80.0 / 3.6, rel=1e-12)
    assert log.lateral_accel[0] == pytest.approx(0.8570 * GRAVITY, rel=1e-12)
    assert log.longitudinal_accel[0] == pytest.approx(-0.0203 * GRAVITY, rel=1e-12)
    assert log.speed.size == 221 and log.skipped_rows == 0


def test_header_forms_delimiters_and_chosen_columns() -> None:
    text = "t;Speed (km/h);Long Accel [m/s^2];ay [g]\n0;100;2.0;0.5\n0.1;101;;0.4\n"
    log = read_telemetry(text, ax_column="Long Accel [m/s^2]")
    assert log.units == {"ax": "mps2", "ay": "g", "speed": "kph"}
    assert log.longitudinal_accel.tolist() == [2.0]
    assert log.skipped_rows == 1  # the row with an empty ax cell
    chosen = read_telemetry(
        "a,b,c\n1,2,30\n0.5,1,31\n", ax_column="a", ay_column="b", speed_column="c", accel_unit="g"
    )
    assert chosen.lateral_accel[0] == pytest.approx(2 * GRAVITY)


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        ("", "telemetry", "empty"),
        ("# only a comment\n", "telemetry", "empty"),
        ("ax_g,ay_g,speed_kph\n", "telemetry", "no data rows"),
        ("ax_g,speed_kph\n0.1,50\n", "ay", "no ay column"),
        ("ax_g,ay_g,speed_kph\n0.1,abc,50\n", "ay_g", "row 2"),
        ("ax_g,ay_g,speed_kph\n0.1,9.5,50\n", "ay_g", "look"),
        ("ax,ay,speed\n0.1,0.9,20\n-0.8,0.2,25\n", "accel_unit", "looks like g"),
        ("ax_mps2,ay_mps2,speed\n1,9,150\n", "speed", "km/h"),
        ("ax_mps2,ay_mps2,speed_kph\n1,9,-5\n", "speed_kph", ">= 0"),
        ("ax [furlong],ay_g,speed_kph\n1,1,5\n", "ax [furlong]", "unit"),
    ],
)
def test_bad_logs_name_the_column(text: str, field: str, words: str) -> None:
    with pytest.raises(TelemetryError) as err:
        read_telemetry(text if "\n" in text else text + "\n\n")
    assert err.value.field == field
    assert words in err.value.message


def test_unit_option_contradicting_the_header_is_an_error() -> None:
    with pytest.raises(TelemetryError) as err:
        read_telemetry("ax_g,ay_g,speed_kph\n0.1,0.9,50\n", accel_unit="mps2")
    assert err.value.field == "accel_unit" and "contradicts" in err.value.message
    with pytest.raises(TelemetryError) as missing:
        read_telemetry(TELEMETRY, ay_column="lat")
    assert missing.value.field == "ay_column"


def test_missing_file_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(TelemetryError, match="cannot read"):
        read_telemetry(tmp_path / "none.csv")


def test_ray_radius_of_simple_polygons() -> None:
    # A square of half-width 1: 1 along the axes, sqrt(2) along the diagonals.
    ay = np.array([1.0, -1.0, -1.0, 1.0])
    ax = np.array([1.0, 1.0, -1.0, -1.0])
    theta = np.array([0.0, np.pi / 2, np.pi / 4, -3 * np.pi / 4])
    np.testing.assert_allclose(ray_radius(ay, ax, theta), [1.0, 1.0, np.sqrt(2), np.sqrt(2)])
    # A regular 720-gon of radius 2 is a circle to 1 - cos(pi / 720) = 1e-5.
    phi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    r = ray_radius(2 * np.cos(phi), 2 * np.sin(phi), np.linspace(-3, 3, 7))
    np.testing.assert_allclose(r, 2.0, rtol=1e-5)
    # Missing vertices are dropped; a ray from outside that misses the polygon gives NaN.
    with_gap = ray_radius(
        np.array([1.0, np.nan, -1.0, -1.0, 1.0]),
        np.array([1.0, 5.0, 1.0, -1.0, -1.0]),
        np.array([0.0]),
    )
    assert with_gap[0] == pytest.approx(1.0)
    assert np.isnan(ray_radius(ay + 5.0, ax, np.array([np.pi]))[0])


def _circle(speed: float, radius: float, n: int = 720) -> dict[str, Any]:
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return {
        "speed_mps": speed,
        "ay_mps2": list(radius * np.cos(phi)),
        "ax_mps2": list(radius * np.sin(phi)),
    }


def test_usage_interpolates_the_envelope_in_speed() -> None:
    envelopes = [_circle(40.0, 12.0), _circle(20.0, 8.0)]  # unsorted on purpose
    log = Telemetry(
        longitudinal_accel=np.array([0.0, 3.0, -4.0, 0.0, 0.0]),
        lateral_accel=np.array([8.0, 4.0, 0.0, 6.0, -20.0]),
        speed=np.array([20.0, 30.0, 30.0, 10.0, 50.0]),
        columns={},
        units={},
    )
    u = envelope_usage(envelopes, log)
    # At 30 m/s the radius is halfway between 8 and 12: 10; below 20 and above 40 it is clamped.
    expected = [1.0, 5.0 / 10.0, 4.0 / 10.0, 6.0 / 8.0, 20.0 / 12.0]
    np.testing.assert_allclose(u.usage, expected, rtol=1e-4)  # 720-gon: 1e-5 from a circle
    assert u.outside_speed_range == 2
    assert u.speed_bin.tolist() == [0, 0, 0, 0, 1]  # nearest of (20, 40); 30 is a tie -> 20
    stats = u.statistics()
    assert stats["median_usage"] == pytest.approx(np.median(expected), rel=1e-4)
    assert stats["p95_usage"] == pytest.approx(np.percentile(expected, 95), rel=1e-4)
    assert stats["above_envelope_share"] == pytest.approx(0.2)
    block = usage_json(log, u, source="x.csv")
    assert [b["samples"] for b in block["bins"]] == [4, 1]
    assert block["samples"] == 5 and block["source"] == "x.csv"
