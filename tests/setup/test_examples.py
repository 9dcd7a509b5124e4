"""The example setups validate, convert to the solver's SI/radian Vehicle, and hash stably."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from cornerlab.setup import Setup, load_setup, parse_setup, setup_sha256, to_vehicle
from cornerlab.tyre import LinearTyre, MagicFormulaTyre, SimpleMagicFormulaTyre
from cornerlab.vehicle import Vehicle
from tests.setup.conftest import EXAMPLES, SETUPS, example_data, example_path, set_path


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_validate_and_convert(name: str) -> None:
    setup, base_dir = load_setup(example_path(name))
    vehicle = to_vehicle(setup, base_dir=base_dir)
    assert isinstance(vehicle, Vehicle)
    assert base_dir == SETUPS.resolve()
    assert isinstance(vehicle.tyres.front, MagicFormulaTyre)
    # Both axles of every example use one property file, recorded once.
    assert len(vehicle.tyre_hashes) == 1


def test_gt_car_hand_computed_values() -> None:
    setup, base_dir = load_setup(example_path("rwd-gt-car"))
    v = to_vehicle(setup, base_dir=base_dir)
    # Exact-arithmetic values carry only float rounding: 1e-12 relative.
    rel = 1e-12
    assert v.front.wheel_rate == pytest.approx(160000.0 * 0.8**2, rel=rel)  # 102400 N/m
    assert v.rear.wheel_rate == pytest.approx(101250.0, rel=rel)  # 180000 * 0.75^2
    assert v.mass.cg_to_front_axle == 1.378
    assert v.cg_to_rear_axle == pytest.approx(1.222, rel=rel)
    # 900 and 500 N m/deg in N m/rad (x 180/pi), to the 8 digits written here.
    assert v.front.arb_roll_stiffness == pytest.approx(51566.2016, rel=1e-8)
    assert v.rear.arb_roll_stiffness == pytest.approx(28647.8898, rel=1e-8)
    assert v.front.static_camber == pytest.approx(math.radians(-3.8), rel=rel)
    assert v.rear.static_toe == pytest.approx(math.radians(0.15), rel=rel)
    assert v.front.camber_per_roll == 0.6
    assert v.front.track == 1.65 and v.rear.track == 1.62
    assert v.chassis_torsional_stiffness is None
    assert v.powertrain.layout == "RWD" and v.powertrain.awd_front_share == 0.0
    assert v.powertrain.max_power == 370000.0
    assert v.differential_front is None
    assert v.differential_rear is not None
    assert v.differential_rear.type == "lsd"
    assert v.differential_rear.preload == 100.0
    assert v.differential_rear.ramp_coefficient == 0.45
    assert v.differential_rear.coast_ramp_coefficient is None
    assert v.brakes.front_share == 0.6
    assert v.aero.balance_front == 0.42 and v.aero.map is None
    assert v.front.tables is None
    tir = SETUPS / "../tyres/mfeval/MagicFormula61_Parameters.tir"
    assert v.tyre_hashes == (hashlib.sha256(tir.read_bytes()).hexdigest(),)
    assert v.tyres.front.fittyp == 61  # type: ignore[attr-defined]


def test_fwd_touring_car_layout_defaults() -> None:
    setup, base_dir = load_setup(example_path("fwd-touring-car"))
    v = to_vehicle(setup, base_dir=base_dir)
    assert v.powertrain.awd_front_share == 1.0
    assert v.differential_rear is None
    assert v.differential_front is not None and v.differential_front.preload == 60.0
    # Weight distribution: b / L = 1.584 / 2.64 = 60 % front.
    assert v.cg_to_rear_axle / v.wheelbase == pytest.approx(0.6, rel=1e-12)


def test_formula_student_scaling_reaches_the_tyre() -> None:
    setup, base_dir = load_setup(example_path("formula-student"))
    v = to_vehicle(setup, base_dir=base_dir)
    assert v.tyres.front.scaling == {"LMUX": 0.5, "LMUY": 0.5}  # type: ignore[attr-defined]
    unscaled = to_vehicle(
        parse_setup(set_path(example_data("formula-student"), "tyres.front.scaling", None)),
        base_dir=base_dir,
    )
    # The peak lateral force (D and the LMUY-scaled vertical shift) is proportional to LMUY:
    # halving it halves the peak of an alpha sweep; 1 % covers the sweep's 0.005 rad spacing.
    alpha = np.linspace(-0.4, 0.4, 161)
    peak = np.abs(v.tyres.front.forces(1000.0, 0.0, alpha, 0.0, moments=False).fy).max()
    peak_unscaled = np.abs(
        unscaled.tyres.front.forces(1000.0, 0.0, alpha, 0.0, moments=False).fy
    ).max()
    assert float(peak / peak_unscaled) == pytest.approx(0.5, rel=0.01)


def test_tabled_gt_car_tables_in_solver_units() -> None:
    setup, base_dir = load_setup(example_path("gt-car-tabled"))
    v = to_vehicle(setup, base_dir=base_dir)
    assert v.geometry.static_ride_height_front == 0.055
    assert v.steering.rack_travel_per_handwheel == pytest.approx(0.060 / (2 * math.pi), rel=1e-12)
    front, rear = v.front.tables, v.rear.tables
    assert front is not None and rear is not None
    spring = front.spring_force
    assert spring is not None and spring.name == "suspension.front.tables.spring_force"
    # mm -> m on the axis, force unchanged: the CSV row 30 mm -> 4006.3 N.
    value, clamped = spring(0.030)
    assert float(value) == 4006.3 and not bool(clamped)
    # Near static the table's slope is the linear wheel rate to within the 0.4 %/mm
    # progression over the 10 mm segment (~2 %).
    assert float(spring.slope(0.005)) == pytest.approx(v.front.wheel_rate, rel=0.03)
    kin = front.kinematics
    assert kin is not None and kin.steer_left is not None and kin.camber_left is not None
    assert kin.steer_right is None  # mirrored by the solver
    assert float(kin.steer_left(0.0, 0.040)[0]) == pytest.approx(math.radians(27.84), rel=1e-12)
    # Change tables become absolute angles: at the static position they read the static value.
    assert float(kin.camber_left(0.0, 0.0)[0]) == pytest.approx(v.front.static_camber, abs=1e-15)
    assert kin.toe_left is not None
    assert float(kin.toe_left(0.0, 0.0)[0]) == pytest.approx(v.front.static_toe, abs=1e-15)
    assert rear.camber is not None
    assert float(rear.camber(0.0)[0]) == pytest.approx(v.rear.static_camber, abs=1e-15)
    assert rear.roll_centre_height is not None
    assert float(rear.roll_centre_height(0.020)[0]) == pytest.approx(0.09 - 0.0256, abs=1e-15)
    arb = rear.arb_moment
    assert arb is not None
    # 1 deg -> 515 N m in the table: the slope near 0 is 515 N m/deg in N m/rad.
    assert float(arb.slope(0.001)) == pytest.approx(515.0 / math.radians(1.0), rel=1e-12)
    aero = v.aero.map
    assert aero is not None and aero.drag_area is not None
    # At the static ride heights the map reproduces the scalar values to the 4 decimals the
    # map is tabulated with.
    assert float(aero.balance_front(0.055, 0.075)[0]) == pytest.approx(0.42, abs=1e-4)
    assert float(aero.downforce_area(0.055, 0.075)[0]) == pytest.approx(2.2, abs=2e-3)
    # Pitch sensitivity: dropping the front 10 mm moves the balance forward.
    assert float(aero.balance_front(0.045, 0.075)[0]) > float(aero.balance_front(0.055, 0.075)[0])


def test_linear_and_simple_mf_tyres_convert(gt_car: dict) -> None:
    linear = {
        "model": "linear",
        "cornering_stiffness_N_per_rad": 80000.0,
        "longitudinal_stiffness_N": 150000.0,
    }
    data = set_path(gt_car, "tyres.front", linear)
    v = to_vehicle(parse_setup(data), base_dir=SETUPS)
    assert isinstance(v.tyres.front, LinearTyre)
    # Fy = -C alpha for the linear model (SPEC §2), exact.
    assert float(v.tyres.front.forces(4000.0, 0.0, 0.01, 0.0).fy) == pytest.approx(-800.0)
    # Only the rear's property file is recorded.
    assert len(v.tyre_hashes) == 1
    simple = {
        "model": "simple_mf",
        "nominal_load_N": 4000.0,
        "mu_x": 1.5,
        "mu_y": 1.4,
        "load_sensitivity": -0.2,
        "cornering_stiffness_N_per_rad": 90000.0,
        "longitudinal_stiffness_N": 160000.0,
    }
    v = to_vehicle(parse_setup(set_path(data, "tyres.rear", simple)), base_dir=SETUPS)
    assert isinstance(v.tyres.rear, SimpleMagicFormulaTyre)
    assert v.tyres.rear.shape_factor_y == 1.3 and v.tyres.rear.curvature_factor_x == 0.0
    assert v.tyre_hashes == ()
    # At the nominal load the peak friction is mu_y; at twice the load it drops by 20 %.
    mu_x, mu_y = v.tyres.rear.friction(np.array([4000.0, 8000.0]))
    np.testing.assert_allclose(mu_x, [1.5, 1.2], rtol=1e-12)
    np.testing.assert_allclose(mu_y, [1.4, 1.12], rtol=1e-12)


def test_sha256_lookup_for_stored_setups(gt_car: dict) -> None:
    tir = (SETUPS / "../tyres/mfeval/MagicFormula61_Parameters.tir").read_text(encoding="utf-8")
    digest = hashlib.sha256(tir.encode("utf-8")).hexdigest()
    stored = set_path(gt_car, "tyres.front", {"model": "mf", "tir_sha256": digest})
    stored = set_path(stored, "tyres.rear", {"model": "mf", "tir_sha256": digest})
    v = to_vehicle(parse_setup(stored), tyre_text={digest: tir}.__getitem__)
    assert v.tyre_hashes == (digest,)


def test_setup_sha256_is_canonical(gt_car: dict) -> None:
    reference = setup_sha256(parse_setup(gt_car))
    reordered = dict(reversed(list(gt_car.items())))
    assert setup_sha256(parse_setup(reordered)) == reference
    # 1300 and 1300.0 are the same setup.
    assert setup_sha256(parse_setup(set_path(gt_car, "mass.total_kg", 1300))) == reference
    changed = set_path(gt_car, "suspension.front.motion_ratio", 0.81)
    assert setup_sha256(parse_setup(changed)) != reference
    assert len(reference) == 64 and int(reference, 16) >= 0


def test_csv_tables_are_inlined_so_the_hash_follows_their_content(tmp_path: Path) -> None:
    setup, _ = load_setup(example_path("gt-car-tabled"))
    assert setup.aero.map is not None and setup.aero.map.drag_area_m2 is not None
    copy_dir = tmp_path / "setups"
    (copy_dir / "tables").mkdir(parents=True)
    for name in ("gt-front-spring.csv", "gt-aero-map.csv"):
        text = (SETUPS / "tables" / name).read_text(encoding="utf-8")
        if name == "gt-front-spring.csv":
            text = text.replace("4006.3", "4100.0")
        (copy_dir / "tables" / name).write_text(text, encoding="utf-8")
    (copy_dir / "gt.json").write_text(example_path("gt-car-tabled").read_text(encoding="utf-8"))
    edited, _ = load_setup(copy_dir / "gt.json")
    assert setup_sha256(edited) != setup_sha256(setup)
    table = edited.suspension.front.tables
    assert table is not None and table.spring_force is not None
    assert 4100.0 in table.spring_force.force_N


def test_json_schema_is_published() -> None:
    schema = Setup.model_json_schema()
    mass = schema["$defs"]["Mass"]["properties"]
    assert mass["total_kg"]["exclusiveMinimum"] == 0.0
    assert schema["$defs"]["AeroSetup"]["properties"]["balance_front"]["maximum"] == 1.0
    tyre = schema["$defs"]["TyresSetup"]["properties"]["front"]
    assert set(tyre["discriminator"]["mapping"]) == {"linear", "simple_mf", "mf"}
    assert schema["properties"]["schema_version"]["const"] == 1
    assert "additionalProperties" in schema["$defs"]["Mass"]


def test_model_dump_round_trips() -> None:
    # The inlined tabled setup is self-contained: its dump validates without a base directory
    # (as the service stores it) and compares equal.
    setup, _ = load_setup(example_path("gt-car-tabled"))
    again = parse_setup(setup.model_dump(mode="json"))
    assert again == setup
    assert setup_sha256(again) == setup_sha256(setup)
