"""Plausibility of a valid setup: soft checks against what circuit cars have, and the derived
values an engineer checks first (wheel rates, ride frequencies, roll stiffness, weight split).

A setup can pass every physical bound of the schema and still be a typing slip: `1450,5` read
as 14505 N m/deg, a mass in grams, a spring in N/m typed as N/mm. These checks never block
(the solver takes any valid setup); they say which value lies outside the range of any circuit
car, from a Formula Student car to a GT or prototype, so the engineer looks twice.

Arithmetic on the setup fields only: no solver, no tyre model (rates are the linear ones; a
spring table overrides them in the solver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cornerlab.setup.schema import Setup
from cornerlab.units import MM_PER_M, RAD_PER_DEG

GRAVITY_MPS2 = 9.80665
"""Standard gravity [m/s^2]."""

# Ranges of circuit cars (karts and Formula Student cars up to GT and prototype cars), with
# a margin; outside them a value is more likely a slip than a car.
MASS_RANGE_KG = (100.0, 2500.0)
"""Total mass with driver: a Formula Student car ~250 kg, a GT car ~1300 kg [kg]."""
CG_HEIGHT_RANGE_M = (0.15, 0.8)
"""CG height above the ground: single-seaters ~0.25 m, touring cars ~0.5 m [m]."""
FRONT_WEIGHT_RANGE = (0.3, 0.7)
"""Static front weight share: mid-engined ~0.4, front-drive touring ~0.62 [-]."""
SPRING_RATE_RANGE_N_PER_M = (5.0e3, 1.0e6)
"""Spring rate: 5 N/mm (soft road-based) to 1000 N/mm (stiffest heave springs) [N/m]."""
ARB_RANGE_NM_PER_DEG = (0.0, 12_000.0)
"""Anti-roll bar's axle roll stiffness: up to ~10 000 N m/deg on a single-seater [N m/deg]."""
RIDE_FREQUENCY_RANGE_HZ = (0.7, 7.0)
"""Ride frequency with the tyre in series: road cars ~1.2 Hz, high-downforce cars ~5 Hz [Hz]."""
YAW_INERTIA_RATIO_RANGE = (0.5, 2.0)
"""Yaw inertia over m a b (the dynamic index): about 0.8 to 1.2 on real cars [-]."""

AXLES = ("front", "rear")


@dataclass(frozen=True)
class SetupWarning:
    """One plausibility warning: the field it is about and a message in engineering units."""

    loc: tuple[str, ...]
    msg: str

    def as_json(self) -> dict[str, object]:
        return {"loc": list(self.loc), "msg": self.msg}


@dataclass(frozen=True)
class AxleValues:
    """Derived values of one axle (linear rates, static loads)."""

    wheel_rate_N_per_m: float
    """Spring rate times motion ratio squared [N/m]."""
    ride_rate_N_per_m: float
    """Wheel rate in series with the tyre's vertical stiffness [N/m]."""
    sprung_corner_mass_kg: float
    """Sprung mass over one wheel of the axle at rest [kg]."""
    ride_frequency_Hz: float
    """sqrt(ride rate / sprung corner mass) / 2 pi [Hz]."""
    spring_roll_stiffness_Nm_per_deg: float
    """Roll stiffness of the springs, wheel rate t^2 / 2 [N m/deg]."""
    roll_stiffness_Nm_per_deg: float
    """Springs plus anti-roll bar (rigid tyres and chassis) [N m/deg]."""
    static_load_N: float
    """Static load of the axle (both wheels), without downforce [N]."""


@dataclass(frozen=True)
class DerivedValues:
    """What a setup sheet shows beside the entered values."""

    front: AxleValues
    rear: AxleValues
    sprung_mass_kg: float
    sprung_cg_height_m: float
    front_weight_share: float
    """Static front axle load / weight [-]."""
    cross_weight_share: float
    """(FL + RR) / total static load; 0.5 for a car without corner-weight offsets [-]."""
    roll_stiffness_front_share: float
    """Front share of the total roll stiffness (springs and bars, rigid tyres) [-]."""
    aero_balance_front: float
    """Front share of the downforce [-]."""
    lift_to_drag: float | None
    """C_L A / C_D A (None without drag) [-]."""
    yaw_inertia_ratio: float
    """I_z / (m a b), the dynamic index [-]."""


def derived_values(setup: Setup) -> DerivedValues:
    """Wheel and ride rates, ride frequencies, roll stiffness split and static weight split."""
    m, geometry = setup.mass, setup.geometry
    wheelbase = geometry.wheelbase_m
    a = m.cg_to_front_axle_m
    b = wheelbase - a
    sprung = m.total_kg - m.unsprung_front_kg - m.unsprung_rear_kg
    sprung_a, sprung_height = setup.sprung_cg()
    sprung_axle = {
        "front": sprung * (wheelbase - sprung_a) / wheelbase,
        "rear": sprung * sprung_a / wheelbase,
    }
    static = {
        "front": m.total_kg * GRAVITY_MPS2 * b / wheelbase,
        "rear": m.total_kg * GRAVITY_MPS2 * a / wheelbase,
    }
    tracks = {"front": geometry.track_front_m, "rear": geometry.track_rear_m}
    tyre_rate = setup.tyres.vertical_stiffness_N_per_m
    axles: dict[str, AxleValues] = {}
    for axle in AXLES:
        suspension = getattr(setup.suspension, axle)
        wheel_rate = suspension.spring_rate_N_per_m * suspension.motion_ratio**2
        ride_rate = wheel_rate * tyre_rate / (wheel_rate + tyre_rate)
        corner_mass = sprung_axle[axle] / 2.0
        # NaN, not an exception, for a sprung CG the schema lets sit outside the wheelbase.
        frequency = (
            math.sqrt(ride_rate / corner_mass) / (2.0 * math.pi) if corner_mass > 0 else math.nan
        )
        springs = wheel_rate * tracks[axle] ** 2 / 2.0 * RAD_PER_DEG
        axles[axle] = AxleValues(
            wheel_rate_N_per_m=wheel_rate,
            ride_rate_N_per_m=ride_rate,
            sprung_corner_mass_kg=corner_mass,
            ride_frequency_Hz=frequency,
            spring_roll_stiffness_Nm_per_deg=springs,
            roll_stiffness_Nm_per_deg=springs + suspension.arb_roll_stiffness_Nm_per_deg,
            static_load_N=static[axle],
        )
    total_roll = axles["front"].roll_stiffness_Nm_per_deg + axles["rear"].roll_stiffness_Nm_per_deg
    aero = setup.aero
    return DerivedValues(
        front=axles["front"],
        rear=axles["rear"],
        sprung_mass_kg=sprung,
        sprung_cg_height_m=sprung_height,
        front_weight_share=b / wheelbase,
        # The schema has no corner weights: each axle's load splits equally left and right.
        cross_weight_share=(static["front"] / 2 + static["rear"] / 2) / (m.total_kg * GRAVITY_MPS2),
        roll_stiffness_front_share=axles["front"].roll_stiffness_Nm_per_deg / total_roll,
        aero_balance_front=aero.balance_front,
        lift_to_drag=aero.downforce_area_m2 / aero.drag_area_m2 if aero.drag_area_m2 > 0 else None,
        yaw_inertia_ratio=m.yaw_inertia_kgm2 / (m.total_kg * a * b),
    )


def _g(value: float) -> str:
    """Four significant digits, without an exponent below 1e7 (14505, not 1.45e+04)."""
    text = f"{value:.4g}"
    if "e+" in text and abs(value) < 1e7:
        text = str(round(value))
    return text


def _outside(value: float, bounds: tuple[float, float]) -> bool:
    return math.isfinite(value) and not bounds[0] <= value <= bounds[1]


def plausibility_warnings(setup: Setup) -> list[SetupWarning]:
    """Values outside what any circuit car has; messages in engineering units. Never raises."""
    warnings: list[SetupWarning] = []
    m = setup.mass
    derived = derived_values(setup)

    def check(
        loc: tuple[str, ...],
        what: str,
        value: float,
        bounds: tuple[float, float],
        unit: str,
        scale: float = 1.0,
    ) -> None:
        if _outside(value, bounds):
            low, high = bounds[0] * scale, bounds[1] * scale
            shown = value * scale
            side = "more" if value > bounds[1] else "less"
            unit_text = f" {unit}" if unit else ""
            warnings.append(
                SetupWarning(
                    loc,
                    f"{what} {_g(shown)}{unit_text} is {side} than any circuit car has "
                    f"({_g(low)} to {_g(high)}{unit_text}): check the value and its unit",
                )
            )

    check(("mass", "total_kg"), "total mass", m.total_kg, MASS_RANGE_KG, "kg")
    check(("mass", "cg_height_m"), "CG height", m.cg_height_m, CG_HEIGHT_RANGE_M, "mm", MM_PER_M)
    check(
        ("mass", "cg_to_front_axle_m"),
        "static front weight share",
        derived.front_weight_share,
        FRONT_WEIGHT_RANGE,
        "%",
        100.0,
    )
    check(
        ("mass", "yaw_inertia_kgm2"),
        "yaw inertia over m·a·b",
        derived.yaw_inertia_ratio,
        YAW_INERTIA_RATIO_RANGE,
        "",
    )
    for axle in AXLES:
        suspension = getattr(setup.suspension, axle)
        loc = ("suspension", axle)
        check(
            (*loc, "spring_rate_N_per_m"),
            f"{axle} spring rate",
            suspension.spring_rate_N_per_m,
            SPRING_RATE_RANGE_N_PER_M,
            "N/mm",
            1.0 / MM_PER_M,
        )
        check(
            (*loc, "arb_roll_stiffness_Nm_per_deg"),
            f"{axle} anti-roll bar",
            suspension.arb_roll_stiffness_Nm_per_deg,
            ARB_RANGE_NM_PER_DEG,
            "N·m/deg",
        )
        values: AxleValues = getattr(derived, axle)
        # The ride frequency follows from the spring, the motion ratio and the mass: reported
        # at the spring, the value engineers change to set it.
        check(
            (*loc, "spring_rate_N_per_m"),
            f"{axle} ride frequency",
            values.ride_frequency_Hz,
            RIDE_FREQUENCY_RANGE_HZ,
            "Hz",
        )
    return warnings
