"""Pydantic models of the public setup JSON, schema_version 1 (SPEC §3).

Field names are a public contract and carry their units. Every number is finite and bounded;
messages carry the bound (`must be > 0 (got -0.5)`), and cross-field checks (CG between the axles,
roll centres below the sprung CG, a differential on every driven axle, ...) name the field they
reject. `extra="forbid"` everywhere, so a misspelt field is reported by name.
"""

# No `from __future__ import annotations` here: pydantic would evaluate every field's
# annotation from its string (a compile each) as the models are created, ~5 ms of every
# command-line start for the two schema modules.
from typing import Annotated, Any, Literal, Self

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StringConstraints,
    field_validator,
    model_validator,
)

from cornerlab.setup.docstrings import describe_fields
from cornerlab.setup.fields import (
    Bound,
    Fraction,
    Problem,
    custom_error,
    fmt,
    raise_errors,
)
from cornerlab.setup.table_schema import AeroMapTable, FrontAxleTables, RearAxleTables

SCHEMA_VERSION = 1

_STRICT = ConfigDict(strict=True, extra="forbid", defer_build=True)

# Every number has a physical lower and upper bound, wide enough for any road or race vehicle
# from a kart to a haul truck (docs/setup-format.md lists them). Where a quantity must be positive,
# `gt=0` stays beside the physical minimum `ge`, so a sign error reads `must be > 0 (got 0)`
# and a value too small to be a car's reads `must be >= 0.5 (got 1e-12)`.
LengthM = Annotated[float, Bound(gt=0.0, le=10.0)]
WheelbaseM = Annotated[float, Bound(gt=0.0, ge=0.5, le=10.0)]
TrackM = Annotated[float, Bound(gt=0.0, ge=0.5, le=5.0)]
HeightM = Annotated[float, Bound(gt=0.0, ge=0.05, le=3.0)]
UnsprungHeightM = Annotated[float, Bound(gt=0.0, ge=0.05, le=1.5)]
RideHeightM = Annotated[float, Bound(gt=0.0, ge=0.005, le=1.0)]
RollCentreHeightM = Annotated[float, Bound(ge=-0.5, le=1.5)]
CamberDeg = Annotated[float, Bound(ge=-10.0, le=10.0)]
ToeDeg = Annotated[float, Bound(ge=-5.0, le=5.0)]
CamberPerRoll = Annotated[float, Bound(ge=-2.0, le=2.0)]
MotionRatio = Annotated[float, Bound(gt=0.0, ge=0.1, le=5.0)]
RampCoefficient = Annotated[float, Bound(ge=0.0, lt=1.0)]
# Up to a loaded haul truck: the plausibility warnings (`setup.plausibility`) speak up long
# before, at what no circuit car has.
MassKg = Annotated[float, Bound(gt=0.0, ge=50.0, le=1.0e6)]
UnsprungKg = Annotated[float, Bound(ge=0.0, le=1.0e5)]
YawInertiaKgm2 = Annotated[float, Bound(gt=0.0, ge=1.0, le=1.0e6)]
SpringRateNPerM = Annotated[float, Bound(gt=0.0, ge=1.0e3, le=1.0e10)]
"""Up to a rigid link (1e10 N/m); a plausibility warning names anything above 1000 N/mm."""
ArbNmPerDeg = Annotated[float, Bound(ge=0.0, le=1.0e5)]
ChassisNmPerDeg = Annotated[float, Bound(gt=0.0, ge=100.0, le=1.0e7)]
TyreStiffnessNPerRad = Annotated[float, Bound(gt=0.0, ge=1.0e3, le=1.0e7)]
"""Cornering stiffness [N/rad] or longitudinal slip stiffness [N]."""
CamberStiffnessNPerRad = Annotated[float, Bound(ge=0.0, le=1.0e6)]
TyreLoadN = Annotated[float, Bound(gt=0.0, ge=100.0, le=1.0e5)]
Friction = Annotated[float, Bound(gt=0.0, ge=0.1, le=5.0)]
ScalingFactor = Annotated[float, Bound(ge=0.0, le=10.0)]
VerticalStiffnessNPerM = Annotated[float, Bound(gt=0.0, ge=1.0e4, le=1.0e7)]
PowerW = Annotated[float, Bound(gt=0.0, ge=1.0e3, le=1.0e7)]
WheelTorqueNm = Annotated[float, Bound(gt=0.0, ge=10.0, le=2.0e5)]
DiffTorqueNm = Annotated[float, Bound(ge=0.0, le=1.0e5)]
BrakeTorqueNm = Annotated[float, Bound(gt=0.0, ge=100.0, le=1.0e6)]


class Mass(BaseModel):
    model_config = _STRICT

    total_kg: MassKg
    cg_to_front_axle_m: LengthM
    """Distance a from the CG to the front axle, strictly inside the wheelbase [m]."""
    cg_height_m: HeightM
    yaw_inertia_kgm2: YawInertiaKgm2
    unsprung_front_kg: UnsprungKg
    """Both front corners together; with the rear, less than the total [kg]."""
    unsprung_rear_kg: UnsprungKg
    unsprung_cg_height_front_m: UnsprungHeightM
    unsprung_cg_height_rear_m: UnsprungHeightM


class Geometry(BaseModel):
    model_config = _STRICT

    wheelbase_m: WheelbaseM
    track_front_m: TrackM
    track_rear_m: TrackM
    static_ride_height_front_m: RideHeightM | None = None
    """Extension: static front ride height, required with `aero.map` [m]."""
    static_ride_height_rear_m: RideHeightM | None = None
    """Extension: static rear ride height, required with `aero.map` [m]."""


class AxleSetup(BaseModel):
    model_config = _STRICT

    spring_rate_N_per_m: SpringRateNPerM
    motion_ratio: MotionRatio
    """Spring travel / wheel travel; wheel rate = spring rate * motion_ratio^2 [-]."""
    arb_roll_stiffness_Nm_per_deg: ArbNmPerDeg
    roll_centre_height_m: RollCentreHeightM
    """Above the ground, below the sprung-mass CG [m]."""
    static_camber_deg: CamberDeg
    """Chassis convention: negative = wheel top inboard, same sign on both sides [deg]."""
    static_toe_deg: ToeDeg
    """Positive toe-in [deg]."""
    camber_per_roll_deg_per_deg: CamberPerRoll
    """Inclination change to the ground per degree of body roll, toward the outside [-]."""


class FrontAxleSetup(AxleSetup):
    tables: FrontAxleTables | None = None


class RearAxleSetup(AxleSetup):
    tables: RearAxleTables | None = None


class Suspension(BaseModel):
    model_config = _STRICT

    front: FrontAxleSetup
    rear: RearAxleSetup
    chassis_torsional_stiffness_Nm_per_deg: ChassisNmPerDeg | None = None
    """Null = rigid chassis [N m/deg]."""


class LinearTyreSetup(BaseModel):
    """Linear tyre: Fy = -C_alpha * alpha (+ camber thrust), Fx = C_kappa * kappa; no saturation."""

    model_config = _STRICT

    model: Literal["linear"]
    cornering_stiffness_N_per_rad: TyreStiffnessNPerRad
    """Positive magnitude C_alpha [N/rad]."""
    longitudinal_stiffness_N: TyreStiffnessNPerRad
    camber_stiffness_N_per_rad: CamberStiffnessNPerRad | None = None


class SimpleMagicFormulaTyreSetup(BaseModel):
    """Four-coefficient Magic Formula per direction, load-sensitive friction, friction ellipse."""

    model_config = _STRICT

    model: Literal["simple_mf"]
    nominal_load_N: TyreLoadN
    mu_x: Friction
    """Peak longitudinal friction coefficient at the nominal load [-]."""
    mu_y: Friction
    """Peak lateral friction coefficient at the nominal load [-]."""
    load_sensitivity: Annotated[float, Bound(ge=-1.0, le=1.0)]
    """lambda in mu = mu0 (1 + lambda (Fz - Fz0) / Fz0); negative = grip falls with load, the
    usual case (about -0.1 to -0.3) [-]."""
    cornering_stiffness_N_per_rad: TyreStiffnessNPerRad
    longitudinal_stiffness_N: TyreStiffnessNPerRad
    camber_stiffness_N_per_rad: CamberStiffnessNPerRad | None = None
    shape_factor_x: Annotated[float, Bound(gt=0.0, lt=2.0)] = 1.65
    shape_factor_y: Annotated[float, Bound(gt=0.0, lt=2.0)] = 1.3
    curvature_factor_x: Annotated[float, Bound(ge=-10.0, le=1.0)] = 0.0
    curvature_factor_y: Annotated[float, Bound(ge=-10.0, le=1.0)] = 0.0


POSITIVE_SCALING = frozenset({"LFZO", "LMUX", "LMUY", "LKX", "LKY", "LCX", "LCY"})
"""Scaling factors that divide or set the peak and slope: a zero would remove the force."""

ScalingName = Annotated[str, StringConstraints(pattern=r"^L[A-Z0-9_]+$", max_length=20)]
Sha256 = Annotated[str, StringConstraints(pattern=r"^[0-9a-f]{64}$", max_length=64)]


class MagicFormulaTyreSetup(BaseModel):
    """Pacejka MF 5.2/6.1/6.2 from a .tir file: `tir_file` (relative to the setup file) or
    `tir_sha256` (a file of the service's tyre library), exactly one of them."""

    model_config = _STRICT

    model: Literal["mf"]
    tir_file: Annotated[str, StringConstraints(min_length=1, max_length=1000)] | None = None
    tir_sha256: Sha256 | None = None
    scaling: Annotated[dict[ScalingName, ScalingFactor], Field(max_length=100)] | None = None
    """Overrides of the file's scaling factors, e.g. {"LMUY": 0.9}; in [0, 10] (0 switches a
    term off), and > 0 for the friction, stiffness and shape factors listed in
    `POSITIVE_SCALING` [-]."""
    use_mode: Annotated[int, Field(ge=100, le=999)] | None = None
    """MFeval useMode digits (111, 121, 211 or 221, checked with the file); None = the tyre
    package's default."""
    inflation_pressure_Pa: Annotated[float, Bound(gt=0.0, ge=1.0e4, le=1.0e6)] | None = None
    """Inflation pressure the MF pressure terms use (extension); None = the file's INFLPRES
    (else NOMPRES) [Pa]."""

    @model_validator(mode="after")
    def _positive_scaling(self) -> Self:
        raise_errors(
            "MagicFormulaTyreSetup",
            [
                (("scaling", name), "out_of_bounds", f"must be > 0 (got {fmt(value)})", value)
                for name, value in (self.scaling or {}).items()
                if name in POSITIVE_SCALING and not value > 0.0
            ],
        )
        return self

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        if (self.tir_file is None) == (self.tir_sha256 is None):
            given = "both were given" if self.tir_file is not None else "neither was given"
            raise_errors(
                "MagicFormulaTyreSetup",
                [
                    (
                        ("tir_file",),
                        "tyre_source",
                        f"or tir_sha256: give one ({given})",
                        None,
                    )
                ],
            )
        return self


TyreSetup = Annotated[
    LinearTyreSetup | SimpleMagicFormulaTyreSetup | MagicFormulaTyreSetup,
    Field(discriminator="model"),
]
TYRE_MODELS = ("linear", "simple_mf", "mf")


class TyresSetup(BaseModel):
    model_config = _STRICT

    front: TyreSetup
    rear: TyreSetup
    vertical_stiffness_N_per_m: VerticalStiffnessNPerM
    unloaded_radius_m: Annotated[float, Bound(gt=0.0, ge=0.1, le=2.0)]
    rolling_resistance_coefficient: Annotated[float, Bound(ge=0.0, le=0.1)]


class SteeringSetup(BaseModel):
    model_config = _STRICT

    ratio: Annotated[float, Bound(gt=0.0, ge=1.0, le=100.0)]
    """Handwheel angle / mean road-wheel angle [-]."""
    ackermann_percent: Annotated[float, Bound(ge=-100.0, le=200.0)]
    """0 = parallel, 100 = full Ackermann, negative = anti-Ackermann [%]."""
    rack_travel_mm_per_rev: Annotated[float, Bound(gt=0.0, ge=5.0, le=500.0)] | None = None
    """Extension: rack travel per handwheel revolution (steering with a rack table) [mm]."""


class AeroSetup(BaseModel):
    model_config = _STRICT

    downforce_area_m2: Annotated[float, Bound(ge=-20.0, le=20.0)]
    """C_L A; positive = downforce, negative = lift [m^2]."""
    drag_area_m2: Annotated[float, Bound(ge=0.0, le=20.0)]
    balance_front: Fraction
    air_density_kg_per_m3: Annotated[float, Bound(gt=0.0, ge=0.3, le=2.0)]
    centre_of_pressure_height_m: Annotated[float, Bound(ge=0.0, le=3.0)]
    map: AeroMapTable | None = None


class PowertrainSetup(BaseModel):
    model_config = _STRICT

    layout: Literal["FWD", "RWD", "AWD"]
    max_power_W: PowerW
    max_wheel_torque_Nm: WheelTorqueNm
    awd_front_share: Fraction | None = None
    """Front share of drive torque: required for AWD; for RWD it must be 0 and for FWD 1 when
    given (the default) [-]."""
    engine_braking_torque_Nm: DiffTorqueNm = 0.0
    """Overrun torque at the driven wheels with the throttle closed (extension), fed through
    the differentials whenever u < 0; it lets the LSD's coast ramp act [N m]."""

    @model_validator(mode="after")
    def _share_matches_layout(self) -> Self:
        fixed = {"RWD": 0.0, "FWD": 1.0}.get(self.layout)
        share = self.awd_front_share
        if fixed is None and share is None:
            raise_errors(
                "PowertrainSetup",
                [(("awd_front_share",), "required", "is required for layout AWD", None)],
            )
        if fixed is not None and share is not None and share != fixed:
            raise_errors(
                "PowertrainSetup",
                [
                    (
                        ("awd_front_share",),
                        "layout",
                        f"must be {fmt(fixed)} for layout {self.layout} (got {fmt(share)})",
                        share,
                    )
                ],
            )
        return self

    @property
    def front_share(self) -> float:
        """Front share of the drive torque with the layout's default applied [-]."""
        if self.awd_front_share is not None:
            return self.awd_front_share
        return 1.0 if self.layout == "FWD" else 0.0


class DifferentialSetup(BaseModel):
    model_config = _STRICT

    type: Literal["open", "locked", "lsd"]
    preload_Nm: DiffTorqueNm = 0.0
    """LSD preload P_D [N m]."""
    ramp_coefficient: RampCoefficient = 0.0
    """LSD ramp coefficient C_D on drive: |tau1 - tau2| <= P_D + C_D (tau1 + tau2) [-]."""
    coast_ramp_coefficient: RampCoefficient | None = None
    """Extension: ramp coefficient on overrun; None = `ramp_coefficient` [-]."""


class DifferentialsSetup(BaseModel):
    model_config = _STRICT

    front: DifferentialSetup | None = None
    rear: DifferentialSetup | None = None


class BrakesSetup(BaseModel):
    model_config = _STRICT

    max_torque_Nm: BrakeTorqueNm
    front_share: Fraction


def _schema_version_is_1(value: Any) -> Any:
    if type(value) is not int or value != SCHEMA_VERSION:
        raise custom_error(
            "schema_version", f"must be {SCHEMA_VERSION} (got {value!r})", expected=SCHEMA_VERSION
        )
    return value


class Setup(BaseModel):
    """A complete car setup, schema_version 1 (SPEC §3)."""

    model_config = ConfigDict(strict=True, extra="forbid", defer_build=True, title="Setup")

    schema_version: Literal[1]
    name: Annotated[str, StringConstraints(min_length=1, max_length=200)]
    notes: Annotated[str, StringConstraints(max_length=10_000)] = ""
    mass: Mass
    geometry: Geometry
    suspension: Suspension
    tyres: TyresSetup
    steering: SteeringSetup
    aero: AeroSetup
    powertrain: PowertrainSetup
    differential: DifferentialsSetup
    brakes: BrakesSetup

    @field_validator("schema_version", mode="before")
    @classmethod
    def _check_version(cls, value: Any) -> Any:
        return _schema_version_is_1(value)

    @model_validator(mode="after")
    def _cross_checks(self) -> Self:
        errors = [
            *self._mass_errors(),
            *self._roll_centre_errors(),
            *self._driveline_errors(),
            *self._aero_map_errors(),
        ]
        raise_errors("Setup", errors)
        return self

    def sprung_cg(self) -> tuple[float, float]:
        """(distance from the front axle, height) of the sprung-mass CG [m]."""
        m = self.mass
        sprung = m.total_kg - m.unsprung_front_kg - m.unsprung_rear_kg
        x = m.total_kg * m.cg_to_front_axle_m - m.unsprung_rear_kg * self.geometry.wheelbase_m
        h = (
            m.total_kg * m.cg_height_m
            - m.unsprung_front_kg * m.unsprung_cg_height_front_m
            - m.unsprung_rear_kg * m.unsprung_cg_height_rear_m
        )
        return x / sprung, h / sprung

    def _mass_errors(self) -> list[Problem]:
        m, wheelbase = self.mass, self.geometry.wheelbase_m
        errors: list[Problem] = []
        if m.cg_to_front_axle_m >= wheelbase:
            errors.append(
                (
                    ("mass", "cg_to_front_axle_m"),
                    "cg_position",
                    f"must be < geometry.wheelbase_m ({fmt(wheelbase)}) so that the CG lies "
                    f"between the axles (got {fmt(m.cg_to_front_axle_m)})",
                    m.cg_to_front_axle_m,
                )
            )
        unsprung = m.unsprung_front_kg + m.unsprung_rear_kg
        if unsprung >= m.total_kg:
            errors.append(
                (
                    ("mass", "total_kg"),
                    "unsprung",
                    f"must be > mass.unsprung_front_kg + mass.unsprung_rear_kg ({fmt(unsprung)}) "
                    f"(got {fmt(m.total_kg)})",
                    m.total_kg,
                )
            )
        if errors:
            return errors
        x_sprung, h_sprung = self.sprung_cg()
        if not 0.0 < x_sprung < wheelbase:
            errors.append(
                (
                    ("mass", "cg_to_front_axle_m"),
                    "cg_position",
                    f"puts the sprung-mass CG {fmt(x_sprung)} m behind the front axle, outside "
                    f"the wheelbase (0, {fmt(wheelbase)}) (got {fmt(m.cg_to_front_axle_m)})",
                    m.cg_to_front_axle_m,
                )
            )
        if h_sprung <= 0.0:
            errors.append(
                (
                    ("mass", "cg_height_m"),
                    "cg_height",
                    f"puts the sprung-mass CG at {fmt(h_sprung)} m, not above the ground "
                    f"(got {fmt(m.cg_height_m)})",
                    m.cg_height_m,
                )
            )
        return errors

    def _roll_centre_errors(self) -> list[Problem]:
        m = self.mass
        if m.unsprung_front_kg + m.unsprung_rear_kg >= m.total_kg:
            return []
        _, h_sprung = self.sprung_cg()
        errors: list[Problem] = []
        for axle in ("front", "rear"):
            height = getattr(self.suspension, axle).roll_centre_height_m
            if height >= h_sprung:
                errors.append(
                    (
                        ("suspension", axle, "roll_centre_height_m"),
                        "roll_centre",
                        f"must be < the sprung-mass CG height {h_sprung:.4g} m, else the roll "
                        f"moment arm is negative (got {fmt(height)})",
                        height,
                    )
                )
        return errors

    def _driveline_errors(self) -> list[Problem]:
        driven = {
            "FWD": ("front",),
            "RWD": ("rear",),
            "AWD": ("front", "rear"),
        }[self.powertrain.layout]
        errors: list[Problem] = []
        for axle in ("front", "rear"):
            given = getattr(self.differential, axle) is not None
            if axle in driven and not given:
                errors.append(
                    (
                        ("differential", axle),
                        "required",
                        f"is required: layout {self.powertrain.layout} drives the {axle} axle",
                        None,
                    )
                )
            elif axle not in driven and given:
                errors.append(
                    (
                        ("differential", axle),
                        "layout",
                        f"must be absent: layout {self.powertrain.layout} does not drive the "
                        f"{axle} axle",
                        None,
                    )
                )
        return errors

    def _aero_map_errors(self) -> list[Problem]:
        table = self.aero.map
        if table is None:
            return []
        errors: list[Problem] = []
        for end, axis in (
            ("front", table.ride_height_front_mm),
            ("rear", table.ride_height_rear_mm),
        ):
            static = getattr(self.geometry, f"static_ride_height_{end}_m")
            if static is None:
                errors.append(
                    (
                        ("geometry", f"static_ride_height_{end}_m"),
                        "required",
                        "is required when aero.map is given",
                        None,
                    )
                )
            elif not axis[0] <= static * 1000.0 <= axis[-1]:
                errors.append(
                    (
                        ("aero", "map", f"ride_height_{end}_mm"),
                        "table",
                        f"must cover the static {end} ride height {fmt(static * 1000.0)} mm "
                        f"(geometry.static_ride_height_{end}_m; got {fmt(axis[0])} to "
                        f"{fmt(axis[-1])})",
                        None,
                    )
                )
        return errors


# The attribute docstrings as field descriptions, before any model builds its schema.
describe_fields(__name__)
