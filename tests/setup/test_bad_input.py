"""Every class of bad setup is rejected with one line naming the field path and the bound."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pydantic
import pytest

from cornerlab.setup import (
    SetupError,
    format_errors,
    load_setup,
    parse_setup,
    to_vehicle,
)
from cornerlab.setup.errors import field_path
from tests.setup.conftest import DELETE, SETUPS, example_data, set_path

GT = example_data("rwd-gt-car")
TABLED = json.loads(json.dumps(example_data("gt-car-tabled")))
SPRING = {
    "wheel_travel_mm": [-40.0, -20.0, 0.0, 20.0, 40.0],
    "force_N": [-4000.0, -2000.0, 0.0, 2000.0, 4200.0],
}
AERO_MAP = {
    "ride_height_front_mm": [40.0, 70.0],
    "ride_height_rear_mm": [60.0, 90.0],
    "downforce_area_m2": [[2.0, 2.2], [1.9, 2.1]],
    "balance_front": [[0.45, 0.42], [0.41, 0.39]],
}


def problems(data: dict[str, Any], base_dir: Path | None = None) -> list[str]:
    with pytest.raises(pydantic.ValidationError) as info:
        parse_setup(data, base_dir=base_dir)
    return format_errors(info.value)


def with_tables(axle: str, tables: dict[str, Any]) -> dict[str, Any]:
    return set_path(GT, f"suspension.{axle}.tables", tables)


CASES: list[tuple[str, dict[str, Any], str]] = [
    (
        "negative mass",
        set_path(GT, "mass.total_kg", -1300.0),
        "mass.total_kg must be > 0 (got -1300)",
    ),
    (
        "CG behind the rear axle",
        set_path(GT, "mass.cg_to_front_axle_m", 2.8),
        "mass.cg_to_front_axle_m must be < geometry.wheelbase_m (2.6) so that the CG lies between "
        "the axles (got 2.8)",
    ),
    (
        "CG ahead of the front axle",
        set_path(GT, "mass.cg_to_front_axle_m", 0.0),
        "mass.cg_to_front_axle_m must be > 0 (got 0)",
    ),
    (
        "motion ratio < 0",
        set_path(GT, "suspension.rear.motion_ratio", -0.5),
        "suspension.rear.motion_ratio must be > 0 (got -0.5)",
    ),
    (
        "motion ratio = 0",
        set_path(GT, "suspension.front.motion_ratio", 0.0),
        "suspension.front.motion_ratio must be > 0 (got 0)",
    ),
    (
        "track = 0",
        set_path(GT, "geometry.track_front_m", 0.0),
        "geometry.track_front_m must be > 0 (got 0)",
    ),
    (
        "track < 0",
        set_path(GT, "geometry.track_rear_m", -1.6),
        "geometry.track_rear_m must be > 0 (got -1.6)",
    ),
    (
        "balance > 1",
        set_path(GT, "aero.balance_front", 1.2),
        "aero.balance_front must be <= 1 (got 1.2)",
    ),
    (
        "balance < 0",
        set_path(GT, "aero.balance_front", -0.1),
        "aero.balance_front must be >= 0 (got -0.1)",
    ),
    (
        "unsprung >= total",
        set_path(set_path(GT, "mass.unsprung_front_kg", 700.0), "mass.unsprung_rear_kg", 700.0),
        "mass.total_kg must be > mass.unsprung_front_kg + mass.unsprung_rear_kg (1400) (got 1300)",
    ),
    (
        "negative unsprung",
        set_path(GT, "mass.unsprung_rear_kg", -5.0),
        "mass.unsprung_rear_kg must be >= 0 (got -5)",
    ),
    (
        "unsprung CG height",
        set_path(GT, "mass.unsprung_cg_height_front_m", 1.8),
        "mass.unsprung_cg_height_front_m must be <= 1.5 (got 1.8)",
    ),
    (
        "unknown field",
        set_path(GT, "mass.totl_kg", 1300.0),
        "mass.totl_kg is not a known field (misspelt?)",
    ),
    (
        "missing field",
        set_path(GT, "geometry.wheelbase_m", DELETE),
        "geometry.wheelbase_m is required",
    ),
    ("schema_version 2", set_path(GT, "schema_version", 2), "schema_version must be 1 (got 2)"),
    (
        "schema_version as text",
        set_path(GT, "schema_version", "1"),
        "schema_version must be 1 (got '1')",
    ),
    (
        "number as text",
        set_path(GT, "mass.total_kg", "1300"),
        "mass.total_kg must be a number (got '1300')",
    ),
    (
        "NaN",
        set_path(GT, "suspension.front.spring_rate_N_per_m", math.nan),
        "suspension.front.spring_rate_N_per_m must be finite (got nan)",
    ),
    (
        "RC above the sprung CG",
        set_path(GT, "suspension.front.roll_centre_height_m", 0.5),
        "suspension.front.roll_centre_height_m must be < the sprung-mass CG height 0.43 m, else "
        "the roll moment arm is negative (got 0.5)",
    ),
    (
        "camber beyond 10 deg",
        set_path(GT, "suspension.rear.static_camber_deg", -12.0),
        "suspension.rear.static_camber_deg must be >= -10 (got -12)",
    ),
    (
        "toe beyond 5 deg",
        set_path(GT, "suspension.front.static_toe_deg", 6.0),
        "suspension.front.static_toe_deg must be <= 5 (got 6)",
    ),
    (
        "camber per roll",
        set_path(GT, "suspension.front.camber_per_roll_deg_per_deg", 2.5),
        "suspension.front.camber_per_roll_deg_per_deg must be <= 2 (got 2.5)",
    ),
    (
        "negative ARB",
        set_path(GT, "suspension.rear.arb_roll_stiffness_Nm_per_deg", -1.0),
        "suspension.rear.arb_roll_stiffness_Nm_per_deg must be >= 0 (got -1)",
    ),
    (
        "chassis stiffness 0",
        set_path(GT, "suspension.chassis_torsional_stiffness_Nm_per_deg", 0.0),
        "suspension.chassis_torsional_stiffness_Nm_per_deg must be > 0 (got 0)",
    ),
    (
        "rolling resistance",
        set_path(GT, "tyres.rolling_resistance_coefficient", 0.2),
        "tyres.rolling_resistance_coefficient must be <= 0.1 (got 0.2)",
    ),
    (
        "ackermann",
        set_path(GT, "steering.ackermann_percent", 250.0),
        "steering.ackermann_percent must be <= 200 (got 250)",
    ),
    (
        "air density",
        set_path(GT, "aero.air_density_kg_per_m3", 0.0),
        "aero.air_density_kg_per_m3 must be > 0 (got 0)",
    ),
    (
        "layout",
        set_path(GT, "powertrain.layout", "4WD"),
        "powertrain.layout must be 'FWD', 'RWD' or 'AWD' (got '4WD')",
    ),
    (
        "share contradicts RWD",
        set_path(GT, "powertrain.awd_front_share", 0.3),
        "powertrain.awd_front_share must be 0 for layout RWD (got 0.3)",
    ),
    (
        "AWD without share",
        set_path(set_path(GT, "powertrain.layout", "AWD"), "powertrain.awd_front_share", DELETE),
        "powertrain.awd_front_share is required for layout AWD",
    ),
    (
        "driven axle without differential",
        set_path(GT, "differential", {}),
        "differential.rear is required: layout RWD drives the rear axle",
    ),
    (
        "differential on an undriven axle",
        set_path(GT, "differential.front", {"type": "open"}),
        "differential.front must be absent: layout RWD does not drive the front axle",
    ),
    (
        "ramp coefficient 1",
        set_path(GT, "differential.rear.ramp_coefficient", 1.0),
        "differential.rear.ramp_coefficient must be < 1 (got 1)",
    ),
    (
        "differential type",
        set_path(GT, "differential.rear.type", "viscous"),
        "differential.rear.type must be 'open', 'locked' or 'lsd' (got 'viscous')",
    ),
    (
        "brake share",
        set_path(GT, "brakes.front_share", 1.5),
        "brakes.front_share must be <= 1 (got 1.5)",
    ),
    (
        "brake torque",
        set_path(GT, "brakes.max_torque_Nm", 0.0),
        "brakes.max_torque_Nm must be > 0 (got 0)",
    ),
    (
        "tyre model",
        set_path(GT, "tyres.front.model", "pacejka"),
        "tyres.front.model must be one of 'linear', 'simple_mf', 'mf' (got 'pacejka')",
    ),
    (
        "tyre without a source",
        set_path(GT, "tyres.front.tir_file", DELETE),
        "tyres.front.tir_file or tir_sha256: give one (neither was given)",
    ),
    (
        "tyre with two sources",
        set_path(GT, "tyres.rear.tir_sha256", "a" * 64),
        "tyres.rear.tir_file or tir_sha256: give one (both were given)",
    ),
    (
        "negative scaling",
        set_path(GT, "tyres.front.scaling", {"LMUY": -0.9}),
        "tyres.front.scaling.LMUY must be >= 0 (got -0.9)",
    ),
    (
        "zero friction scaling",
        set_path(GT, "tyres.front.scaling", {"LMUX": 0.0}),
        "tyres.front.scaling.LMUX must be > 0 (got 0)",
    ),
    (
        "linear tyre stiffness",
        set_path(
            GT,
            "tyres.rear",
            {
                "model": "linear",
                "cornering_stiffness_N_per_rad": -1.0,
                "longitudinal_stiffness_N": 1e5,
            },
        ),
        "tyres.rear.cornering_stiffness_N_per_rad must be > 0 (got -1)",
    ),
    (
        "aero map without static ride heights",
        set_path(GT, "aero.map", AERO_MAP),
        "geometry.static_ride_height_front_m is required when aero.map is given",
    ),
    (
        "aero map not covering the static ride height",
        set_path(
            set_path(
                set_path(GT, "aero.map", AERO_MAP), "geometry.static_ride_height_front_m", 0.035
            ),
            "geometry.static_ride_height_rear_m",
            0.075,
        ),
        "aero.map.ride_height_front_mm must cover the static front ride height 35 mm "
        "(geometry.static_ride_height_front_m; got 40 to 70)",
    ),
    (
        "aero map balance cell",
        set_path(
            set_path(
                set_path(
                    GT, "aero.map", {**AERO_MAP, "balance_front": [[0.45, 1.42], [0.41, 0.39]]}
                ),
                "geometry.static_ride_height_front_m",
                0.055,
            ),
            "geometry.static_ride_height_rear_m",
            0.075,
        ),
        "aero.map.balance_front[0][1] must be <= 1 (got 1.42)",
    ),
    (
        "non-monotonic axis",
        with_tables(
            "front",
            {"spring_force": {**SPRING, "wheel_travel_mm": [-40.0, -20.0, 0.0, -5.0, 40.0]}},
        ),
        "suspension.front.tables.spring_force.wheel_travel_mm[3] must be strictly increasing "
        "(got -5 after 0)",
    ),
    (
        "NaN cell",
        with_tables(
            "front",
            {"spring_force": {**SPRING, "force_N": [-4000.0, -2000.0, 0.0, math.nan, 4200.0]}},
        ),
        "suspension.front.tables.spring_force.force_N[3] must be finite (got nan)",
    ),
    (
        "travel range not covering static",
        with_tables(
            "rear",
            {
                "spring_force": {
                    "wheel_travel_mm": [5.0, 20.0, 40.0],
                    "force_N": [0.0, 2000.0, 4200.0],
                }
            },
        ),
        "suspension.rear.tables.spring_force.wheel_travel_mm must cover 0, the static position "
        "(got 5 to 40)",
    ),
    (
        "spring force not zero at static",
        with_tables(
            "rear",
            {"spring_force": {**SPRING, "force_N": [-3000.0, -1000.0, 1000.0, 3000.0, 5000.0]}},
        ),
        "suspension.rear.tables.spring_force.force_N must be 0 at the static position "
        "(0 wheel_travel_mm; got 1000)",
    ),
    (
        "spring force decreasing",
        with_tables(
            "rear", {"spring_force": {**SPRING, "force_N": [-4000.0, -2000.0, 0.0, 2000.0, 1500.0]}}
        ),
        "suspension.rear.tables.spring_force.force_N[4] must increase with wheel_travel_mm "
        "(got 1500 after 2000)",
    ),
    (
        "table length mismatch",
        with_tables(
            "front", {"arb_moment": {"roll_deg": [-2.0, 0.0, 2.0], "moment_Nm": [-1000.0, 0.0]}}
        ),
        "suspension.front.tables.arb_moment.moment_Nm must have 3 values, one per roll_deg "
        "breakpoint (got 2)",
    ),
    (
        "2-D row length",
        with_tables(
            "front",
            {
                "steer": {
                    "wheel_travel_mm": [-10.0, 10.0],
                    "rack_travel_mm": [-10.0, 0.0, 10.0],
                    "steer_deg": [[-6.0, 0.0, 6.0], [-6.0, 6.0]],
                }
            },
        ),
        "suspension.front.tables.steer.steer_deg[1] must have 3 values, one per rack_travel_mm "
        "breakpoint (got 2)",
    ),
    (
        "2-D zero at static",
        with_tables(
            "front",
            {
                "camber": {
                    "wheel_travel_mm": [-10.0, 10.0],
                    "rack_travel_mm": [-10.0, 10.0],
                    "camber_change_deg": [[0.5, 0.5], [0.5, 0.5]],
                }
            },
        ),
        "suspension.front.tables.camber.camber_change_deg must be 0 at the static position "
        "(0 wheel_travel_mm and 0 rack_travel_mm; got 0.5)",
    ),
    (
        "right table without the left one",
        with_tables(
            "front",
            {
                "toe_right": {
                    "wheel_travel_mm": [-10.0, 10.0],
                    "rack_travel_mm": [-10.0, 10.0],
                    "toe_change_deg": [[0.1, 0.1], [-0.1, -0.1]],
                }
            },
        ),
        "suspension.front.tables.toe_right needs the left-wheel table `toe` too (the right one "
        "only overrides its mirror image)",
    ),
    (
        "rack table on the rear axle",
        with_tables(
            "rear",
            {
                "steer": {
                    "wheel_travel_mm": [-10.0, 10.0],
                    "rack_travel_mm": [-10.0, 10.0],
                    "steer_deg": [[-6.0, 6.0], [-6.0, 6.0]],
                }
            },
        ),
        "suspension.rear.tables.steer is not a known field (misspelt?)",
    ),
    (
        "CSV reference without a setup file",
        with_tables("front", {"spring_force": {"csv": "tables/gt-front-spring.csv"}}),
        "suspension.front.tables.spring_force.csv is read relative to a setup file; inline the "
        "table where there is none",
    ),
    # Issue 16: values that used to validate and then crash or fool the solver (ZeroDivisionError
    # in suspension.py, LinAlgError, a wheel at 0.029 N not flagged lifted) are no car.
    (
        "track of 1e-308 m",
        set_path(GT, "geometry.track_front_m", 1e-308),
        "geometry.track_front_m must be >= 0.5 (got 1e-308)",
    ),
    (
        "track of 1e-12 m",
        set_path(GT, "geometry.track_rear_m", 1e-12),
        "geometry.track_rear_m must be >= 0.5 (got 1e-12)",
    ),
    (
        "motion ratio of 1e-308",
        set_path(GT, "suspension.front.motion_ratio", 1e-308),
        "suspension.front.motion_ratio must be >= 0.1 (got 1e-308)",
    ),
    (
        "unloaded radius of 1e-308 m",
        set_path(GT, "tyres.unloaded_radius_m", 1e-308),
        "tyres.unloaded_radius_m must be >= 0.1 (got 1e-308)",
    ),
    (
        "a sign error still reads as one",
        set_path(GT, "geometry.track_front_m", 0.0),
        "geometry.track_front_m must be > 0 (got 0)",
    ),
    (
        "mass beyond any vehicle",
        set_path(GT, "mass.total_kg", 2.0e6),
        "mass.total_kg must be <= 1000000 (got 2000000)",
    ),
    (
        "breakpoints closer than a micrometre",
        with_tables(
            "front",
            {
                "spring_force": {
                    "wheel_travel_mm": [-40.0, -20.0, 0.0, 0.0005, 40.0],
                    "force_N": [-4000.0, -2000.0, 0.0, 2000.0, 4200.0],
                }
            },
        ),
        "suspension.front.tables.spring_force.wheel_travel_mm[3] must be at least 0.001 after the "
        "breakpoint before (got 0.0005 after 0)",
    ),
    (
        "steer table that does not increase with rack travel",
        with_tables(
            "front",
            {
                "steer": {
                    "wheel_travel_mm": [-10.0, 10.0],
                    "rack_travel_mm": [-10.0, 0.0, 10.0],
                    "steer_deg": [[-6.0, 0.0, 6.0], [6.0, 0.0, -6.0]],
                }
            },
        ),
        "suspension.front.tables.steer.steer_deg[1][1] must increase with rack_travel_mm (got 0 "
        "after 6)",
    ),
    (
        # A rise that rounds away in radians: the solver could not invert the mean steer angle.
        "steer table rising by less than a millionth of a degree",
        with_tables(
            "front",
            {
                "steer": {
                    "wheel_travel_mm": [-10.0, 0.0, 10.0],
                    "rack_travel_mm": [-10.0, 0.0, 10.0],
                    "steer_deg": [[-6.0, 0.0, 6.0], [-6.0, 0.0, 5e-320], [-6.0, 0.0, 6.0]],
                }
            },
        ),
        "suspension.front.tables.steer.steer_deg[1][2] must be at least 1e-06 more than the value "
        "before it along rack_travel_mm (got 4.999944336e-320 after 0)",
    ),
    (
        "table longer than 200 breakpoints",
        with_tables(
            "front",
            {
                "spring_force": {
                    "wheel_travel_mm": [float(i) for i in range(-150, 151)],
                    "force_N": [100.0 * i for i in range(-150, 151)],
                }
            },
        ),
        "suspension.front.tables.spring_force.wheel_travel_mm List should have at most 200 items "
        "after validation, not 301",
    ),
]


@pytest.mark.parametrize(("data", "line"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_setup_names_field_and_bound(data: dict[str, Any], line: str) -> None:
    assert line in problems(data)


def test_pydantic_messages_carry_the_bound() -> None:
    # The REST service returns pydantic's detail as-is: msg alone must state the bound.
    with pytest.raises(pydantic.ValidationError) as info:
        parse_setup(set_path(GT, "suspension.rear.motion_ratio", -0.5))
    (error,) = info.value.errors()
    assert error["loc"] == ("suspension", "rear", "motion_ratio")
    assert error["msg"] == "must be > 0 (got -0.5)"


def test_several_problems_are_reported_together() -> None:
    data = set_path(set_path(GT, "mass.total_kg", -1.0), "brakes.front_share", 2.0)
    assert problems(data) == [
        "mass.total_kg must be > 0 (got -1)",
        "brakes.front_share must be <= 1 (got 2)",
    ]


def test_field_path_drops_the_tyre_tag_and_formats_indices() -> None:
    assert field_path(("tyres", "front", "mf", "tir_file")) == "tyres.front.tir_file"
    assert field_path(("aero", "map", "balance_front", 2, 3)) == "aero.map.balance_front[2][3]"


def test_missing_tyre_file_names_the_field(tmp_path: Path) -> None:
    data = set_path(GT, "tyres.front.tir_file", "../tyres/missing.tir")
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS)
    assert info.value.field == "tyres.front.tir_file"
    assert "cannot read" in str(info.value) and "missing.tir" in str(info.value)


def test_unreadable_tyre_file_names_the_field(tmp_path: Path) -> None:
    (tmp_path / "broken.tir").write_text("this is not a property file\n", encoding="utf-8")
    linear = {
        "model": "linear",
        "cornering_stiffness_N_per_rad": 8e4,
        "longitudinal_stiffness_N": 1e5,
    }
    data = set_path(set_path(GT, "tyres.rear.tir_file", "broken.tir"), "tyres.front", linear)
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=tmp_path)
    assert info.value.field == "tyres.rear.tir_file"
    assert str(info.value).startswith("tyres.rear.tir_file is not a usable tyre property file")


def test_tir_file_needs_a_directory() -> None:
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(GT))
    assert info.value.field == "tyres.front.tir_file"


def test_unknown_sha256_names_the_field() -> None:
    data = set_path(GT, "tyres.front", {"model": "mf", "tir_sha256": "0" * 64})
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS, tyre_text={}.__getitem__)
    assert info.value.field == "tyres.front.tir_sha256"
    assert "is not in the tyre library" in str(info.value)
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS)
    assert info.value.field == "tyres.front.tir_sha256"
    # A library answering with some other text is caught by the hash.
    tir = (SETUPS / "../tyres/mfeval/MagicFormula61_Parameters.tir").read_text(encoding="utf-8")
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS, tyre_text=lambda sha256: tir)
    assert info.value.field == "tyres.front.tir_sha256"
    assert "resolved to a text whose sha256 is " in str(info.value)


def test_unknown_scaling_factor_names_the_field() -> None:
    data = set_path(GT, "tyres.front.scaling", {"LMUZZ": 0.9})
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS)
    assert info.value.field == "tyres.front.scaling"
    assert "LMUZZ" in str(info.value)


def test_unsupported_use_mode_names_the_field() -> None:
    data = set_path(GT, "tyres.rear.use_mode", 333)
    with pytest.raises(SetupError) as info:
        to_vehicle(parse_setup(data), base_dir=SETUPS)
    assert info.value.field == "tyres.rear.use_mode"


def test_invalid_json_names_the_position(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{"schema_version": 1,\n "name": "x" "mass": {}}\n', encoding="utf-8")
    with pytest.raises(SetupError) as info:
        load_setup(path)
    # The second "key" starts in column 14 of line 2.
    assert "bad.json: invalid JSON at line 2 column 14: Expecting ',' delimiter" in str(info.value)


def test_duplicate_json_key_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "dup.json"
    path.write_text('{"schema_version": 1, "schema_version": 1}', encoding="utf-8")
    with pytest.raises(SetupError, match="duplicate key 'schema_version'"):
        load_setup(path)


def test_csv_table_problems_name_the_table(tmp_path: Path) -> None:
    data = with_tables("front", {"spring_force": {"csv": "spring.csv"}})
    assert problems(data, tmp_path) == [
        "suspension.front.tables.spring_force.csv cannot read spring.csv: No such file or directory"
    ]
    (tmp_path / "spring.csv").write_text("wheel_travel_m,force_N\n-0.01,-100\n0,0\n")
    assert problems(data, tmp_path) == [
        "suspension.front.tables.spring_force.csv spring.csv has columns wheel_travel_m, "
        "force_N; expected wheel_travel_mm, force_N"
    ]
    (tmp_path / "spring.csv").write_text("wheel_travel_mm,force_N\n-10,-100\n0,zero\n")
    assert problems(data, tmp_path) == [
        "suspension.front.tables.spring_force.csv spring.csv: row 3, column 2: 'zero' is not "
        "a number"
    ]
    # Values read from CSV are validated like inline ones, with the same paths.
    (tmp_path / "spring.csv").write_text("wheel_travel_mm,force_N\n-10,-100\n0,0\n10,nan\n")
    assert problems(data, tmp_path) == [
        "suspension.front.tables.spring_force.force_N[2] must be finite (got nan)"
    ]


def test_tabled_example_is_valid_and_its_mutations_are_not() -> None:
    setup, _ = load_setup(SETUPS / "gt-car-tabled.json")
    inline = setup.model_dump(mode="json")
    bad = set_path(inline, "geometry.static_ride_height_rear_m", 0.130)
    assert problems(bad) == [
        "aero.map.ride_height_rear_mm must cover the static rear ride height 130 mm "
        "(geometry.static_ride_height_rear_m; got 50 to 120)"
    ]
    assert TABLED["aero"]["map"] == {"csv": "tables/gt-aero-map.csv"}
