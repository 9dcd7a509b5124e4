"""From the public setup JSON to the solver's `Vehicle` (SI units, radians).

`load_setup` reads a file (CSV tables relative to it are inlined), `parse_setup` validates a
dict, `to_vehicle` converts and loads the tyre models, `setup_sha256` identifies a setup in
results.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cornerlab import tyre as tyre_models
from cornerlab.setup.errors import SetupError
from cornerlab.setup.schema import (
    AxleSetup,
    LinearTyreSetup,
    MagicFormulaTyreSetup,
    Setup,
    SimpleMagicFormulaTyreSetup,
)
from cornerlab.setup.table_schema import FrontAxleTables, RearAxleTables
from cornerlab.tyre import TyreModel
from cornerlab.tyre.magic_formula import DEFAULT_USE_MODE, UseMode
from cornerlab.tyre.tir import TirError, TirFile, parse_tir, read_tir_text, sha256_of_text
from cornerlab.vehicle import (
    Aero,
    AeroMap,
    AxleSuspension,
    AxleTables,
    Brakes,
    Differential,
    FrontKinematicTables,
    Geometry,
    MassProperties,
    Powertrain,
    Steering,
    Tyres,
    Vehicle,
)

DEG = math.pi / 180.0
"""Radians per degree."""
MM = 1e-3
"""Metres per millimetre."""

TyreTextLookup = Callable[[str], str]
"""Returns the .tir text stored under a sha256; raises KeyError (or LookupError) if unknown."""


def _reject_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    seen: dict[str, Any] = {}
    for key, value in pairs:
        if key in seen:
            raise ValueError(f"duplicate key {key!r} in one JSON object")
        seen[key] = value
    return seen


def read_setup_json(path: str | Path) -> Any:
    """The JSON value of a setup file; SetupError (field "") naming the file and the position."""
    file_path = Path(path)
    try:
        text = file_path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise SetupError("", f"{file_path}: cannot read: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise SetupError("", f"{file_path}: not UTF-8 text ({exc.reason})") from exc
    try:
        return json.loads(text, object_pairs_hook=_reject_duplicate_keys)
    except json.JSONDecodeError as exc:
        raise SetupError(
            "", f"{file_path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from exc
    except ValueError as exc:
        raise SetupError("", f"{file_path}: {exc}") from exc


def parse_setup(data: Any, *, base_dir: str | Path | None = None) -> Setup:
    """Validate a setup; raises pydantic.ValidationError (see `format_errors`).

    Parameters
    ----------
    data : The decoded JSON object.
    base_dir : Directory that `{"csv": path}` tables are relative to; None (the REST service)
        rejects CSV references, so stored setups are self-contained.
    """
    context = {"base_dir": Path(base_dir)} if base_dir is not None else None
    return Setup.model_validate(data, context=context)


def load_setup(path: str | Path) -> tuple[Setup, Path]:
    """Read and validate a setup file; returns the setup and its directory (for tyre files).

    Raises SetupError for an unreadable file or invalid JSON, pydantic.ValidationError for
    schema violations.
    """
    file_path = Path(path)
    base_dir = file_path.resolve().parent
    return parse_setup(read_setup_json(file_path), base_dir=base_dir), base_dir


def setup_sha256(setup: Setup) -> str:
    """Hex SHA-256 of the canonical JSON of a setup (sorted keys, no spaces, defaults filled)."""
    canonical = json.dumps(
        setup.model_dump(mode="json"), sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def _read_tir_text(path: Path, field: str) -> str:
    try:
        return read_tir_text(path)
    except OSError as exc:
        raise SetupError(field, f"cannot read {path}: {exc.strerror}") from exc


def _mf_tyre(
    spec: MagicFormulaTyreSetup,
    axle: str,
    base_dir: Path | None,
    tyre_text: TyreTextLookup | None,
) -> TyreModel:
    prefix = f"tyres.{axle}"
    if spec.tir_file is not None:
        field = f"{prefix}.tir_file"
        if base_dir is None:
            raise SetupError(
                field,
                "needs the setup file's directory to be read; setups without a file refer to "
                "tyres by tir_sha256",
            )
        path = base_dir / spec.tir_file
        text = _read_tir_text(path, field)
        source = str(path)
    else:
        assert spec.tir_sha256 is not None  # the schema requires exactly one of the two
        field = f"{prefix}.tir_sha256"
        if tyre_text is None:
            raise SetupError(field, "cannot be resolved: no tyre library here (use tir_file)")
        try:
            text = tyre_text(spec.tir_sha256)
        except (LookupError, SetupError) as exc:
            raise SetupError(field, f"is not in the tyre library ({spec.tir_sha256})") from exc
        source = f"sha256:{spec.tir_sha256}"
    use_mode = DEFAULT_USE_MODE
    if spec.use_mode is not None:
        try:
            UseMode.from_code(spec.use_mode)
        except ValueError as exc:
            raise SetupError(f"{prefix}.use_mode", str(exc).removeprefix("use_mode ")) from exc
        use_mode = spec.use_mode
    scaling = tuple(spec.scaling.items()) if spec.scaling is not None else None
    try:
        model = _mf_model(text, source, scaling, use_mode, spec.inflation_pressure_Pa)
    except TirError as exc:
        raise SetupError(field, f"is not a usable tyre property file: {exc}") from exc
    except ValueError as exc:
        raise SetupError(f"{prefix}.scaling", str(exc).removeprefix("scaling: ")) from exc
    if spec.tir_sha256 is not None and model.sha256 != spec.tir_sha256:
        if _latin1_sha256(text) != spec.tir_sha256:
            # Results record the hash as the tyre's identity: a library returning other text
            # would make them irreproducible.
            raise SetupError(field, f"resolved to a text whose sha256 is {model.sha256}")
        # The service keys a file by the bytes uploaded, and an old file is Latin-1 there. A
        # copy carries that hash: the cached model is shared by the vehicles of other setups.
        model = copy.copy(model)
        model.sha256 = spec.tir_sha256
    return model


@functools.lru_cache(maxsize=16)
def _parsed_tir(text: str, source: str) -> tuple[TirFile, str]:
    """A `.tir` text parsed, and its sha256, kept for the last few texts: a sweep or study
    builds a vehicle per setup from the same files (the parsed file is only read)."""
    return parse_tir(text, source=source), sha256_of_text(text)


@functools.lru_cache(maxsize=16)
def _mf_model(
    text: str,
    source: str,
    scaling: tuple[tuple[str, float], ...] | None,
    use_mode: int,
    inflation_pressure: float | None,
) -> tyre_models.MagicFormulaTyre:
    """The Magic Formula model of a `.tir` text with a setup's scaling, use mode and pressure
    [Pa], kept for the last few: its coefficients and coefficient-only terms cost ~1 ms per
    tyre, ten times validating and converting the rest of a setup, and the setups of a sweep
    or study share their tyres. The model is only read once built (the vehicles of several
    setups may share it).

    Raises
    ------
    TirError : the file is not a usable Magic Formula file.
    ValueError : a scaling factor is unknown or out of range.
    """
    tir, sha256 = _parsed_tir(text, source)
    model = tyre_models.MagicFormulaTyre(
        tir,
        scaling=dict(scaling) if scaling is not None else None,
        use_mode=use_mode,
        sha256=sha256,
    )
    if inflation_pressure is not None:
        # The schema bounds the pressure (>= 10 kPa), so the model's own check cannot fail.
        model.inflation_pressure = inflation_pressure
    return model


def _latin1_sha256(text: str) -> str | None:
    """sha256 of `text` encoded as Latin-1, or None when it is not Latin-1 text."""
    try:
        return hashlib.sha256(text.encode("latin-1")).hexdigest()
    except UnicodeEncodeError:
        return None


def _tyre(
    spec: LinearTyreSetup | SimpleMagicFormulaTyreSetup | MagicFormulaTyreSetup,
    axle: str,
    base_dir: Path | None,
    tyre_text: TyreTextLookup | None,
) -> TyreModel:
    if isinstance(spec, MagicFormulaTyreSetup):
        return _mf_tyre(spec, axle, base_dir, tyre_text)
    if isinstance(spec, LinearTyreSetup):
        return tyre_models.LinearTyre(
            cornering_stiffness=spec.cornering_stiffness_N_per_rad,
            longitudinal_stiffness=spec.longitudinal_stiffness_N,
            camber_stiffness=spec.camber_stiffness_N_per_rad or 0.0,
        )
    return tyre_models.SimpleMagicFormulaTyre(
        nominal_load=spec.nominal_load_N,
        mu_x=spec.mu_x,
        mu_y=spec.mu_y,
        load_sensitivity=spec.load_sensitivity,
        cornering_stiffness=spec.cornering_stiffness_N_per_rad,
        longitudinal_stiffness=spec.longitudinal_stiffness_N,
        camber_stiffness=spec.camber_stiffness_N_per_rad or 0.0,
        shape_factor_x=spec.shape_factor_x,
        shape_factor_y=spec.shape_factor_y,
        curvature_factor_x=spec.curvature_factor_x,
        curvature_factor_y=spec.curvature_factor_y,
    )


def _front_kinematics(
    tables: FrontAxleTables, axle: AxleSetup, prefix: str
) -> FrontKinematicTables | None:
    if tables.steer is None and tables.camber is None and tables.toe is None:
        return None

    def build(name: str, column: str, offset: float) -> Any:
        table = getattr(tables, name)
        if table is None:
            return None
        return table.table_2d(
            column,
            f"{prefix}.{name}",
            x_scale=MM,
            y_scale=MM,
            z_scale=DEG,
            z_offset=offset,
        )

    camber, toe = axle.static_camber_deg * DEG, axle.static_toe_deg * DEG
    return FrontKinematicTables(
        steer_left=build("steer", "steer_deg", 0.0),
        camber_left=build("camber", "camber_change_deg", camber),
        toe_left=build("toe", "toe_change_deg", toe),
        steer_right=build("steer_right", "steer_deg", 0.0),
        camber_right=build("camber_right", "camber_change_deg", camber),
        toe_right=build("toe_right", "toe_change_deg", toe),
    )


def _axle_tables(
    tables: FrontAxleTables | RearAxleTables | None, axle: AxleSetup, prefix: str
) -> AxleTables | None:
    if tables is None:
        return None
    camber = toe = None
    kinematics = None
    if isinstance(tables, RearAxleTables):
        if tables.camber is not None:
            camber = tables.camber.table_1d(
                "camber_change_deg",
                f"{prefix}.camber",
                x_scale=MM,
                y_scale=DEG,
                y_offset=axle.static_camber_deg * DEG,
            )
        if tables.toe is not None:
            toe = tables.toe.table_1d(
                "toe_change_deg",
                f"{prefix}.toe",
                x_scale=MM,
                y_scale=DEG,
                y_offset=axle.static_toe_deg * DEG,
            )
    else:
        kinematics = _front_kinematics(tables, axle, prefix)
    spring = arb = rc = None
    if tables.spring_force is not None:
        spring = tables.spring_force.table_1d(
            "force_N", f"{prefix}.spring_force", x_scale=MM, y_scale=1.0
        )
    if tables.arb_moment is not None:
        arb = tables.arb_moment.table_1d(
            "moment_Nm", f"{prefix}.arb_moment", x_scale=DEG, y_scale=1.0
        )
    if tables.roll_centre_height is not None:
        rc = tables.roll_centre_height.table_1d(
            "roll_centre_height_change_mm",
            f"{prefix}.roll_centre_height",
            x_scale=MM,
            y_scale=MM,
            y_offset=axle.roll_centre_height_m,
        )
    if all(t is None for t in (camber, toe, spring, arb, rc, kinematics)):
        return None
    return AxleTables(
        camber=camber,
        toe=toe,
        spring_force=spring,
        arb_moment=arb,
        roll_centre_height=rc,
        kinematics=kinematics,
    )


def _axle(axle: AxleSetup, tables: AxleTables | None, track: float) -> AxleSuspension:
    return AxleSuspension(
        track=track,
        wheel_rate=axle.spring_rate_N_per_m * axle.motion_ratio**2,
        arb_roll_stiffness=axle.arb_roll_stiffness_Nm_per_deg / DEG,
        roll_centre_height=axle.roll_centre_height_m,
        static_camber=axle.static_camber_deg * DEG,
        static_toe=axle.static_toe_deg * DEG,
        camber_per_roll=axle.camber_per_roll_deg_per_deg,
        tables=tables,
    )


def _aero(setup: Setup) -> Aero:
    a = setup.aero
    aero_map = None
    if a.map is not None:
        grid = {"x_scale": MM, "y_scale": MM, "z_scale": 1.0}
        aero_map = AeroMap(
            downforce_area=a.map.table_2d("downforce_area_m2", "aero.map.downforce_area", **grid),
            balance_front=a.map.table_2d("balance_front", "aero.map.balance_front", **grid),
            drag_area=(
                a.map.table_2d("drag_area_m2", "aero.map.drag_area", **grid)
                if a.map.drag_area_m2 is not None
                else None
            ),
        )
    return Aero(
        downforce_area=a.downforce_area_m2,
        drag_area=a.drag_area_m2,
        balance_front=a.balance_front,
        air_density=a.air_density_kg_per_m3,
        centre_of_pressure_height=a.centre_of_pressure_height_m,
        map=aero_map,
    )


def _differential(setup: Setup, axle: str) -> Differential | None:
    spec = getattr(setup.differential, axle)
    if spec is None:
        return None
    return Differential(
        type=spec.type,
        preload=spec.preload_Nm,
        ramp_coefficient=spec.ramp_coefficient,
        coast_ramp_coefficient=spec.coast_ramp_coefficient,
    )


def to_vehicle(
    setup: Setup,
    *,
    base_dir: str | Path | None = None,
    tyre_text: TyreTextLookup | None = None,
) -> Vehicle:
    """The solver's vehicle for a validated setup.

    Parameters
    ----------
    setup : A validated setup (`parse_setup` / `load_setup`).
    base_dir : Directory `tir_file` paths are relative to (the setup file's directory).
    tyre_text : Look-up of .tir text by sha256 for `tir_sha256` tyres (the service's library).

    Raises
    ------
    SetupError : a tyre file is missing, unreadable or unusable, or a sha256 is unknown; the
        field is `tyres.front.tir_file` (or `tir_sha256`, `scaling`, `use_mode`).

    Vehicles whose setups name the same `.tir` text with the same scaling, use mode and
    pressure share one Magic Formula model: treat a vehicle's tyres as read-only.
    """
    directory = Path(base_dir) if base_dir is not None else None
    m, g, s = setup.mass, setup.geometry, setup.suspension
    front_tyre = _tyre(setup.tyres.front, "front", directory, tyre_text)
    rear_tyre = _tyre(setup.tyres.rear, "rear", directory, tyre_text)
    hashes: list[str] = []
    for model in (front_tyre, rear_tyre):
        digest = getattr(model, "sha256", None)
        if isinstance(digest, str) and digest not in hashes:
            hashes.append(digest)
    rack = setup.steering.rack_travel_mm_per_rev
    torsion = s.chassis_torsional_stiffness_Nm_per_deg
    return Vehicle(
        name=setup.name,
        mass=MassProperties(
            total=m.total_kg,
            cg_to_front_axle=m.cg_to_front_axle_m,
            cg_height=m.cg_height_m,
            yaw_inertia=m.yaw_inertia_kgm2,
            unsprung_front=m.unsprung_front_kg,
            unsprung_rear=m.unsprung_rear_kg,
            unsprung_cg_height_front=m.unsprung_cg_height_front_m,
            unsprung_cg_height_rear=m.unsprung_cg_height_rear_m,
        ),
        geometry=Geometry(
            wheelbase=g.wheelbase_m,
            static_ride_height_front=g.static_ride_height_front_m,
            static_ride_height_rear=g.static_ride_height_rear_m,
        ),
        front=_axle(
            s.front,
            _axle_tables(s.front.tables, s.front, "suspension.front.tables"),
            g.track_front_m,
        ),
        rear=_axle(
            s.rear,
            _axle_tables(s.rear.tables, s.rear, "suspension.rear.tables"),
            g.track_rear_m,
        ),
        chassis_torsional_stiffness=torsion / DEG if torsion is not None else None,
        tyres=Tyres(
            front=front_tyre,
            rear=rear_tyre,
            vertical_stiffness=setup.tyres.vertical_stiffness_N_per_m,
            unloaded_radius=setup.tyres.unloaded_radius_m,
            rolling_resistance_coefficient=setup.tyres.rolling_resistance_coefficient,
        ),
        steering=Steering(
            ratio=setup.steering.ratio,
            ackermann_percent=setup.steering.ackermann_percent,
            rack_travel_per_handwheel=rack * MM / (2.0 * math.pi) if rack is not None else None,
        ),
        aero=_aero(setup),
        powertrain=Powertrain(
            layout=setup.powertrain.layout,
            max_power=setup.powertrain.max_power_W,
            max_wheel_torque=setup.powertrain.max_wheel_torque_Nm,
            awd_front_share=setup.powertrain.front_share,
            engine_braking_torque=setup.powertrain.engine_braking_torque_Nm,
        ),
        differential_front=_differential(setup, "front"),
        differential_rear=_differential(setup, "rear"),
        brakes=Brakes(
            max_torque=setup.brakes.max_torque_Nm,
            front_share=setup.brakes.front_share,
        ),
        tyre_hashes=tuple(hashes),
    )


def vehicle_from_file(path: str | Path, *, tyre_text: TyreTextLookup | None = None) -> Vehicle:
    """`load_setup` then `to_vehicle` with the file's directory."""
    setup, base_dir = load_setup(path)
    return to_vehicle(setup, base_dir=base_dir, tyre_text=tyre_text)


__all__ = [
    "load_setup",
    "parse_setup",
    "read_setup_json",
    "setup_sha256",
    "to_vehicle",
    "vehicle_from_file",
]
