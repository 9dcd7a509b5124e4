"""Plausibility warnings and the derived values of a setup sheet (`cornerlab.setup.plausibility`,
`cornerlab.setup.sheet`), and `cornerlab validate` printing the warnings."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from cornerlab.cli import main
from cornerlab.setup import parse_setup, to_vehicle
from cornerlab.setup.plausibility import derived_values, plausibility_warnings
from cornerlab.setup.sheet import setup_sheet
from cornerlab.weight_transfer import linear_breakdown
from tests.setup.conftest import EXAMPLES, SETUPS, example_data, example_path, set_path
from tests.setup.test_validate_cli import write

# Derived values are a few products and one square root of the entered numbers: they match
# the hand computation to rounding.
ROUNDING = 1e-12


def _setup(data: dict[str, Any]) -> Any:
    # Table CSVs are read relative to the examples folder.
    return parse_setup(data, base_dir=SETUPS)


@pytest.mark.parametrize("name", EXAMPLES)
def test_reference_setups_are_plausible(name: str) -> None:
    assert plausibility_warnings(_setup(example_data(name))) == []


@pytest.mark.parametrize(
    ("path", "value", "loc", "text"),
    [
        # Issue 15's three: a 130 t car, a 1.6 million N/mm spring, 1450,5 read as 14505.
        ("mass.total_kg", 130_000.0, ("mass", "total_kg"), "total mass 130000 kg is more"),
        (
            "suspension.front.spring_rate_N_per_m",
            1.6e9,
            ("suspension", "front", "spring_rate_N_per_m"),
            "front spring rate 1600000 N/mm is more than any circuit car has (5 to 1000 N/mm)",
        ),
        (
            "suspension.rear.arb_roll_stiffness_Nm_per_deg",
            14_505.0,
            ("suspension", "rear", "arb_roll_stiffness_Nm_per_deg"),
            "rear anti-roll bar 14505 N·m/deg is more",
        ),
        ("mass.cg_height_m", 1.2, ("mass", "cg_height_m"), "CG height 1200 mm is more"),
        ("mass.cg_to_front_axle_m", 0.3, ("mass", "cg_to_front_axle_m"), "front weight share"),
    ],
)
def test_implausible_values_are_named(
    path: str, value: float, loc: tuple[str, ...], text: str
) -> None:
    setup = _setup(set_path(example_data("rwd-gt-car"), path, value))
    warnings = plausibility_warnings(setup)
    assert loc in [w.loc for w in warnings]
    assert any(w.loc == loc and text in w.msg for w in warnings), [w.msg for w in warnings]


def test_a_soft_spring_warns_about_the_ride_frequency() -> None:
    # 5.5 N/mm is a plausible spring on its own but gives the 1300 kg car ~0.6 Hz at the rear.
    setup = _setup(set_path(example_data("rwd-gt-car"), "suspension.rear.spring_rate_N_per_m", 1e4))
    messages = [w.msg for w in plausibility_warnings(setup)]
    assert any(m.startswith("rear ride frequency 0.") and "Hz is less" in m for m in messages)


def test_derived_values_of_the_gt_car() -> None:
    data = example_data("rwd-gt-car")
    derived = derived_values(_setup(data))
    m, g, s = data["mass"], data["geometry"], data["suspension"]
    wheel = s["front"]["spring_rate_N_per_m"] * s["front"]["motion_ratio"] ** 2
    assert derived.front.wheel_rate_N_per_m == pytest.approx(102_400.0, rel=ROUNDING)
    tyre = data["tyres"]["vertical_stiffness_N_per_m"]
    ride = wheel * tyre / (wheel + tyre)
    assert derived.front.ride_rate_N_per_m == pytest.approx(ride, rel=ROUNDING)
    # Sprung mass over a front wheel: sprung mass times its rear-axle lever over L, halved.
    sprung = m["total_kg"] - m["unsprung_front_kg"] - m["unsprung_rear_kg"]
    sprung_a = (m["total_kg"] * m["cg_to_front_axle_m"] - m["unsprung_rear_kg"] * 2.6) / sprung
    corner = sprung * (2.6 - sprung_a) / 2.6 / 2
    assert derived.front.sprung_corner_mass_kg == pytest.approx(corner, rel=ROUNDING)
    frequency = math.sqrt(ride / corner) / (2 * math.pi)
    assert derived.front.ride_frequency_Hz == pytest.approx(frequency, rel=ROUNDING)
    springs = wheel * g["track_front_m"] ** 2 / 2 * math.pi / 180
    assert derived.front.roll_stiffness_Nm_per_deg == pytest.approx(springs + 900.0, rel=ROUNDING)
    total = derived.front.roll_stiffness_Nm_per_deg + derived.rear.roll_stiffness_Nm_per_deg
    assert derived.roll_stiffness_front_share == pytest.approx(
        derived.front.roll_stiffness_Nm_per_deg / total, rel=ROUNDING
    )
    # b / L = 1.222 / 2.6, as `cornerlab validate` prints it (47.0 % front).
    assert derived.front_weight_share == pytest.approx(1.222 / 2.6, rel=ROUNDING)
    assert derived.cross_weight_share == pytest.approx(0.5, rel=ROUNDING)
    assert derived.lift_to_drag == pytest.approx(2.2 / 0.85, rel=ROUNDING)


def test_sheet_lltd_is_the_closed_form_at_any_ay() -> None:
    setup = _setup(example_data("fwd-touring-car"))
    vehicle = to_vehicle(setup, base_dir=SETUPS)
    sheet = setup_sheet(setup, vehicle)
    # The linear form's distribution does not depend on the condition: the breakdown at
    # 120 km/h and 0.8 g gives the sheet's value to rounding.
    other = linear_breakdown(vehicle, 120 / 3.6, 0.8 * 9.80665)
    assert sheet["derived"]["lltd_front"] == pytest.approx(other.lltd_front, rel=ROUNDING)
    assert 0.0 < sheet["derived"]["lltd_front"] < 1.0
    assert sheet["warnings"] == []


def test_validate_prints_warnings_and_still_exits_0(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    data = set_path(example_data("rwd-gt-car"), "mass.total_kg", 130_000.0)
    code = main(["validate", str(write(tmp_path, data))])
    captured = capsys.readouterr()
    assert code == 0 and captured.err == ""
    lines = [line for line in captured.out.splitlines() if line.startswith("warning: mass.total")]
    assert lines == [
        "warning: mass.total_kg: total mass 130000 kg is more than any circuit car has "
        "(100 to 2500 kg): check the value and its unit"
    ]
    assert main(["validate", str(example_path("rwd-gt-car"))]) == 0
    assert "warning: mass" not in capsys.readouterr().out
