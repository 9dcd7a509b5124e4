"""The solver's typed vehicle description: SI units, radians, no boundary models.

`cornerlab.setup` converts the public setup JSON (SPEC §3) into these dataclasses; the physics
modules only ever see them. Wheels are ordered FL, FR, RL, RR everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cornerlab.tables import Table1D, Table2D
from cornerlab.tyre import TyreModel

DriveLayout = Literal["FWD", "RWD", "AWD"]
DifferentialType = Literal["open", "locked", "lsd"]

GRAVITY = 9.80665
"""Standard acceleration of gravity [m/s^2]."""


@dataclass(frozen=True)
class MassProperties:
    total: float
    """Total vehicle mass m [kg]."""
    cg_to_front_axle: float
    """Distance a from the CG to the front axle [m]."""
    cg_height: float
    """CG height h above the ground [m]."""
    yaw_inertia: float
    """Yaw moment of inertia I_z [kg m^2]."""
    unsprung_front: float
    """Unsprung mass of the front axle, both corners [kg]."""
    unsprung_rear: float
    """Unsprung mass of the rear axle, both corners [kg]."""
    unsprung_cg_height_front: float
    """Front unsprung CG height [m]."""
    unsprung_cg_height_rear: float
    """Rear unsprung CG height [m]."""


@dataclass(frozen=True)
class FrontKinematicTables:
    """Front off-line kinematics: wheel travel [m] x rack travel [m] -> angle [rad].

    Tables describe the left wheel; the right wheel uses the mirror image unless its own tables are
    given: right(travel, rack) = left(travel, -rack), with the steer angle negated. Positive wheel
    travel is bump (wheel moves up relative to the body); positive rack travel steers left.
    Camber and toe tables include the static value (they read static_camber / static_toe at zero
    travel and zero rack); the steer table reads 0 there.
    """

    steer_left: Table2D | None = None
    """Road-wheel steer angle of the left wheel, positive to the left [rad]."""
    camber_left: Table2D | None = None
    """Chassis-convention camber of the left wheel relative to the body [rad]."""
    toe_left: Table2D | None = None
    """Toe of the left wheel, positive toe-in [rad]."""
    steer_right: Table2D | None = None
    camber_right: Table2D | None = None
    toe_right: Table2D | None = None


@dataclass(frozen=True)
class AxleTables:
    """Optional nonlinear characteristics of one axle; each overrides a linear coefficient."""

    camber: Table1D | None = None
    """Wheel travel [m] -> chassis-convention camber relative to the body [rad] (rear axle);
    static camber included (reads static_camber at zero travel)."""
    toe: Table1D | None = None
    """Wheel travel [m] -> toe, positive toe-in [rad] (rear axle); static toe included."""
    spring_force: Table1D | None = None
    """Wheel travel [m] -> vertical force at the wheel from spring and bump stop [N], zero at
    static, positive in bump (wheel-rate basis, motion ratio included)."""
    arb_moment: Table1D | None = None
    """Axle roll angle [rad] -> anti-roll-bar moment [N m], same sign as the roll, 0 at 0."""
    roll_centre_height: Table1D | None = None
    """Axle heave, positive in bump [m] -> roll-centre height [m] (reads roll_centre_height at
    zero heave)."""
    kinematics: FrontKinematicTables | None = None
    """Front axle: wheel travel x rack travel tables."""


@dataclass(frozen=True)
class AxleSuspension:
    track: float
    """Track width t [m]."""
    wheel_rate: float
    """Vertical wheel rate of one corner k_w = spring rate * motion_ratio^2 [N/m]."""
    arb_roll_stiffness: float
    """Axle roll stiffness added by the anti-roll bar [N m/rad]."""
    roll_centre_height: float
    """Roll-centre height above the ground [m]."""
    static_camber: float
    """Static camber, chassis convention (negative = top inboard) [rad]."""
    static_toe: float
    """Static toe, positive toe-in [rad]."""
    camber_per_roll: float
    """Inclination change to the ground per unit body roll, toward the outside [rad/rad]."""
    tables: AxleTables | None = None


@dataclass(frozen=True)
class Tyres:
    front: TyreModel
    rear: TyreModel
    vertical_stiffness: float
    """Tyre vertical stiffness k_t [N/m]."""
    unloaded_radius: float
    """Unloaded radius R_0 [m]."""
    rolling_resistance_coefficient: float
    """Rolling resistance coefficient f_r [-], used where the tyre model has no My."""


@dataclass(frozen=True)
class Steering:
    ratio: float
    """Handwheel angle / mean road-wheel angle [-]."""
    ackermann_percent: float
    """0 = parallel steer, 100 = full Ackermann [%]."""
    rack_travel_per_handwheel: float | None = None
    """Rack travel per handwheel angle [m/rad], when known."""


@dataclass(frozen=True)
class AeroMap:
    """Aero coefficients against front and rear ride height [m]."""

    downforce_area: Table2D
    """C_L A against (front ride height, rear ride height) [m^2]."""
    balance_front: Table2D
    """Front share of downforce against (front ride height, rear ride height) [-]."""
    drag_area: Table2D | None = None
    """C_D A against (front ride height, rear ride height) [m^2]."""


@dataclass(frozen=True)
class Aero:
    downforce_area: float
    """C_L A, positive = downforce [m^2]."""
    drag_area: float
    """C_D A [m^2]."""
    balance_front: float
    """Share of downforce on the front axle [-]."""
    air_density: float
    """Air density rho [kg/m^3]."""
    centre_of_pressure_height: float
    """Height of the aero force application point [m]."""
    map: AeroMap | None = None


@dataclass(frozen=True)
class Powertrain:
    layout: DriveLayout
    max_power: float
    """Maximum power at the wheels [W]."""
    max_wheel_torque: float
    """Maximum total wheel torque [N m]."""
    awd_front_share: float
    """Front share of drive torque for AWD [-]."""
    engine_braking_torque: float = 0.0
    """Overrun torque at the driven wheels with the throttle closed [N m] (u < 0)."""


@dataclass(frozen=True)
class Differential:
    type: DifferentialType
    preload: float = 0.0
    """LSD preload P_D [N m]."""
    ramp_coefficient: float = 0.0
    """LSD ramp coefficient on drive C_D [-]."""
    coast_ramp_coefficient: float | None = None
    """LSD ramp coefficient on overrun [-]; None = the drive value."""


@dataclass(frozen=True)
class Brakes:
    max_torque: float
    """Maximum brake torque, all four wheels [N m]."""
    front_share: float
    """Front share of brake torque f_B [-]."""


@dataclass(frozen=True)
class Geometry:
    wheelbase: float
    """Wheelbase L [m]."""
    static_ride_height_front: float | None = None
    """Static front ride height [m] (needed by an aero map)."""
    static_ride_height_rear: float | None = None
    """Static rear ride height [m] (needed by an aero map)."""


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass: MassProperties
    geometry: Geometry
    front: AxleSuspension
    rear: AxleSuspension
    chassis_torsional_stiffness: float | None
    """Chassis torsional stiffness K_c [N m/rad]; None = rigid."""
    tyres: Tyres
    steering: Steering
    aero: Aero
    powertrain: Powertrain
    differential_front: Differential | None
    differential_rear: Differential | None
    brakes: Brakes
    tyre_hashes: tuple[str, ...] = field(default=())
    """sha256 of every tyre property file the vehicle uses."""

    @property
    def wheelbase(self) -> float:
        return self.geometry.wheelbase

    @property
    def cg_to_rear_axle(self) -> float:
        return self.geometry.wheelbase - self.mass.cg_to_front_axle

    @property
    def wheel_x(self) -> np.ndarray:
        """Longitudinal wheel-centre positions [a, a, -b, -b] [m]."""
        a = self.mass.cg_to_front_axle
        b = self.cg_to_rear_axle
        return np.array([a, a, -b, -b])

    @property
    def wheel_y(self) -> np.ndarray:
        """Lateral wheel-centre positions [tF/2, -tF/2, tR/2, -tR/2] [m]."""
        tf, tr = self.front.track, self.rear.track
        return np.array([tf / 2, -tf / 2, tr / 2, -tr / 2])
