"""Wheel loads from the roll, heave and pitch equilibrium of the sprung mass.

Lateral transfer per axle is split as in SPEC §6: unsprung (m_u ay h_u / t), geometric through
the roll centre (m_s,axle ay h_rc / t) and elastic through springs and anti-roll bars
(K_axle phi / t), with phi from Gillespie's roll equilibrium about the roll axis including the
gravity term m_s g d phi. Longitudinal transfer comes from the inertia force at the CG and the
drag at the centre of pressure. The same function gives the closed form of the weight-transfer
breakdown (rigid tyres) and the solver's wheel loads, where each tyre deflects by its wheel's
whole load change: the axle rolls on its tyres by 2 (dF_u + dF_g + dF_e) / (k_t t).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cornerlab import records
from cornerlab.caching import by_identity
from cornerlab.newton import Near, Step
from cornerlab.newton import newton as solve_newton
from cornerlab.tables import (
    Table1D,
    Table2D,
    TableSet1D,
    bilinear_stack,
    locate_many,
    table_set,
)
from cornerlab.vehicle import GRAVITY, AxleSuspension, Vehicle


@dataclass(frozen=True)
class SprungMass:
    """Sprung-mass properties derived from the setup."""

    mass: float
    """Sprung mass m_s [kg]."""
    cg_to_front_axle: float
    """Distance a_s from the sprung CG to the front axle [m]."""
    cg_height: float
    """Sprung CG height h_s [m]."""
    roll_axis_height: float
    """Roll-axis height under the sprung CG [m]."""

    @property
    def roll_arm(self) -> float:
        """Sprung CG height above the roll axis d [m]."""
        return self.cg_height - self.roll_axis_height


def sprung_mass(vehicle: Vehicle) -> SprungMass:
    """Sprung mass, its CG position and the roll-axis height under it."""
    m = vehicle.mass
    length = vehicle.wheelbase
    a = m.cg_to_front_axle
    b = length - a
    ms = m.total - m.unsprung_front - m.unsprung_rear
    # Moments about the CG: the unsprung masses sit at the axles.
    x_s = (m.unsprung_rear * b - m.unsprung_front * a) / ms
    a_s = a - x_s
    h_s = (
        m.total * m.cg_height
        - m.unsprung_front * m.unsprung_cg_height_front
        - m.unsprung_rear * m.unsprung_cg_height_rear
    ) / ms
    hf, hr = vehicle.front.roll_centre_height, vehicle.rear.roll_centre_height
    h_ra = hf + (hr - hf) * a_s / length
    return SprungMass(mass=ms, cg_to_front_axle=a_s, cg_height=h_s, roll_axis_height=h_ra)


def suspension_roll_stiffness(axle: AxleSuspension) -> float:
    """Axle roll stiffness of springs and anti-roll bar, K = k_w t^2 / 2 + K_arb [N m/rad]."""
    return axle.wheel_rate * axle.track**2 / 2.0 + axle.arb_roll_stiffness


def tyre_roll_stiffness(vertical_stiffness: float, track: float) -> float:
    """Roll stiffness of a pair of tyres, k_t t^2 / 2 [N m/rad]."""
    return vertical_stiffness * track**2 / 2.0


def _series(*stiffness: float) -> float:
    compliance = sum(1.0 / k for k in stiffness if np.isfinite(k))
    return 1.0 / compliance


@dataclass(frozen=True)
class RollStiffness:
    front: float
    """Effective front roll stiffness seen by the sprung mass [N m/rad]."""
    rear: float
    """Effective rear roll stiffness seen by the sprung mass [N m/rad]."""
    suspension_front: float
    """Front springs + anti-roll bar [N m/rad]."""
    suspension_rear: float
    """Rear springs + anti-roll bar [N m/rad]."""


def roll_stiffness(vehicle: Vehicle, *, tyre_compliance: bool) -> RollStiffness:
    """Per-axle roll stiffness with tyres and a compliant chassis in series.

    A chassis torsion spring K_c between the axles contributes K_c L / a_s in series with the
    front axle and K_c L / b_s with the rear (SPEC §6).
    """
    ks_f = suspension_roll_stiffness(vehicle.front)
    ks_r = suspension_roll_stiffness(vehicle.rear)
    parts_f = [ks_f]
    parts_r = [ks_r]
    if tyre_compliance:
        kt = vehicle.tyres.vertical_stiffness
        parts_f.append(tyre_roll_stiffness(kt, vehicle.front.track))
        parts_r.append(tyre_roll_stiffness(kt, vehicle.rear.track))
    kc = vehicle.chassis_torsional_stiffness
    if kc is not None:
        s = sprung_mass(vehicle)
        length = vehicle.wheelbase
        parts_f.append(kc * length / s.cg_to_front_axle)
        parts_r.append(kc * length / (length - s.cg_to_front_axle))
    return RollStiffness(
        front=_series(*parts_f),
        rear=_series(*parts_r),
        suspension_front=ks_f,
        suspension_rear=ks_r,
    )


@dataclass(frozen=True)
class LoadState:
    """Wheel loads and the chassis attitude at a set of operating points."""

    fz: np.ndarray
    """Wheel loads FL, FR, RL, RR, last axis [N]."""
    roll: np.ndarray
    """Body roll about +x (ISO; positive = body leans right, outward in a left turn) [rad]."""
    suspension_roll_front: np.ndarray
    """Roll of the body relative to the front axle [rad]."""
    suspension_roll_rear: np.ndarray
    """Roll of the body relative to the rear axle [rad]."""
    heave_front: np.ndarray
    """Change of front ride height from static, negative = lower [m]."""
    heave_rear: np.ndarray
    """Change of rear ride height from static, negative = lower [m]."""
    wheel_travel: np.ndarray
    """Suspension travel per wheel relative to static, positive in bump, last axis [m]."""
    unsprung_front: np.ndarray
    """Front unsprung lateral transfer to the right wheel [N]."""
    unsprung_rear: np.ndarray
    geometric_front: np.ndarray
    """Front geometric (roll-centre) lateral transfer to the right wheel [N]."""
    geometric_rear: np.ndarray
    elastic_front: np.ndarray
    """Front elastic lateral transfer to the right wheel [N]."""
    elastic_rear: np.ndarray
    longitudinal_transfer: np.ndarray
    """Load moved from the front to the rear axle [N]."""
    axle_load_front: np.ndarray
    """Front axle load [N]."""
    axle_load_rear: np.ndarray
    """Rear axle load [N]."""
    wheel_lift: np.ndarray
    """True per wheel where the load would be negative (wheel lifted, load zero), last axis."""
    tipped: np.ndarray
    """True where both inner wheels lift: no roll equilibrium on the tyres."""
    table_clamped: np.ndarray
    """True where a spring, anti-roll-bar, roll-centre or aero-map table was read outside its
    range (clamped)."""
    downforce_front: np.ndarray
    """Aero downforce on the front axle [N]."""
    downforce_rear: np.ndarray
    """Aero downforce on the rear axle [N]."""
    drag: np.ndarray
    """Aero drag along the velocity [N]."""
    ride_height_front: np.ndarray
    """Front ride height [m] (NaN when the setup gives no static ride height)."""
    ride_height_rear: np.ndarray
    """Rear ride height [m] (NaN when the setup gives no static ride height)."""
    linearisation: ChassisLinearisation | None = None
    """The chassis solve these loads come from, for a first-order response about them
    (`chassis_loads(first_order=True)`); None for the closed form and first-order loads."""


@dataclass(frozen=True)
class ChassisStart:
    """What a chassis solve starts from (`chassis_loads(warm=...)`): the attitude of a nearby
    solution, the fields of `LoadState` its unknowns are made of. Taking only these (not the
    whole LoadState) keeps the outer Newton's warm starts cheap."""

    roll: np.ndarray
    suspension_roll_front: np.ndarray
    suspension_roll_rear: np.ndarray
    wheel_travel: np.ndarray
    heave_front: np.ndarray
    heave_rear: np.ndarray
    linearisation: ChassisLinearisation | None = None
    """The nearby solution's chassis solve, when it had one (see `LoadState.linearisation`)."""


START_FIELDS = tuple(f.name for f in dataclasses.fields(ChassisStart) if f.name != "linearisation")
"""The LoadState fields a chassis solve starts from."""


def chassis_start(loads: LoadState | ChassisStart, index: Any = None) -> ChassisStart:
    """The starting attitude of `loads` (its rows `index`, all with None), with its chassis
    linearisation where it has one."""
    lin = loads.linearisation
    if index is None:
        return ChassisStart(
            **{name: getattr(loads, name) for name in START_FIELDS}, linearisation=lin
        )
    return ChassisStart(
        **{name: getattr(loads, name)[index] for name in START_FIELDS},
        linearisation=None if lin is None else lin.rows(index),
    )


def chassis_iterates(vehicle: Vehicle) -> bool:
    """True when the chassis equilibrium is an iteration (tables or an aero map), which a warm
    start helps; False for the closed form, which ignores one."""
    return vehicle.aero.map is not None or has_suspension_tables(vehicle)


def _distribute(
    fz_front: np.ndarray,
    fz_rear: np.ndarray,
    total_f: np.ndarray,
    total_r: np.ndarray,
    tf: float,
    tr: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wheel loads from axle loads and lateral transfers, with wheel lift.

    A lifted inner wheel caps its axle's transfer at half the axle load; with a rigid chassis the
    rest of the roll moment goes through the other axle (equilibrium on three wheels).
    """
    cap_f = 0.5 * np.maximum(fz_front, 0.0)
    cap_r = 0.5 * np.maximum(fz_rear, 0.0)
    if (np.abs(total_f) <= cap_f).all() and (np.abs(total_r) <= cap_r).all():
        # No wheel lifts (and nothing is NaN): both excesses are zero, the caps clip nothing
        # and nothing tips, so the transfers stand as they are.
        tipped = np.zeros(total_f.shape, dtype=bool)
    else:
        total_f, total_r, tipped = _lift_transfers(total_f, total_r, cap_f, cap_r, tf, tr)
    # Written column by column (np.stack costs some ten Python calls per evaluation).
    fz = np.empty((*total_f.shape, 4))
    half_f = 0.5 * fz_front
    half_r = 0.5 * fz_rear
    np.subtract(half_f, total_f, out=fz[..., 0])
    np.add(half_f, total_f, out=fz[..., 1])
    np.subtract(half_r, total_r, out=fz[..., 2])
    np.add(half_r, total_r, out=fz[..., 3])
    lift = np.zeros(fz.shape, dtype=bool)
    lift[..., 0] = total_f >= cap_f * (1 - 1e-12)
    lift[..., 1] = total_f <= -cap_f * (1 - 1e-12)
    lift[..., 2] = total_r >= cap_r * (1 - 1e-12)
    lift[..., 3] = total_r <= -cap_r * (1 - 1e-12)
    return np.maximum(fz, 0.0, out=fz), lift, tipped


def _lift_transfers(
    total_f: np.ndarray,
    total_r: np.ndarray,
    cap_f: np.ndarray,
    cap_r: np.ndarray,
    tf: float,
    tr: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_distribute`'s lateral transfers capped at half their axle loads [N], the excess moved
    to the other axle, and where even that leaves a transfer above its cap (tipped)."""
    excess_f = np.sign(total_f) * np.maximum(np.abs(total_f) - cap_f, 0.0)
    excess_r = np.sign(total_r) * np.maximum(np.abs(total_r) - cap_r, 0.0)
    total_f = total_f - excess_f + excess_r * tr / tf
    total_r = total_r - excess_r + excess_f * tf / tr
    tipped = (np.abs(total_f) > cap_f * (1 + 1e-12)) | (np.abs(total_r) > cap_r * (1 + 1e-12))
    # minimum(maximum()) is np.clip without its Python-level dispatch (two per evaluation).
    total_f = np.minimum(np.maximum(total_f, -cap_f), cap_f)
    total_r = np.minimum(np.maximum(total_r, -cap_r), cap_r)
    return total_f, total_r, tipped


def tyre_roll(
    vehicle: Vehicle, track: float, transfer: ArrayLike, tyre_compliance: bool = True
) -> np.ndarray:
    """Axle roll on its tyres from a lateral transfer dF to the right wheel, 2 dF / (k_t t)
    [rad] (zero with rigid tyres): the right tyre deflects by dF / k_t more, the left by less."""
    if not tyre_compliance:
        return np.zeros_like(np.asarray(transfer, dtype=float))
    return 2.0 * np.asarray(transfer, dtype=float) / (vehicle.tyres.vertical_stiffness * track)


def _ground_stiffness(vehicle: Vehicle, axle: AxleSuspension, tyre_compliance: bool) -> float:
    """Vertical stiffness of one corner to the ground (wheel rate and tyre in series) [N/m]."""
    if not tyre_compliance:
        return axle.wheel_rate
    return _series(axle.wheel_rate, vehicle.tyres.vertical_stiffness)


def wheel_loads(
    vehicle: Vehicle,
    ax: ArrayLike,
    ay: ArrayLike,
    downforce_front: ArrayLike,
    downforce_rear: ArrayLike,
    drag_x: ArrayLike,
    *,
    tyre_compliance: bool = True,
    roll_centre_force: tuple[ArrayLike, ArrayLike] | None = None,
) -> LoadState:
    """Wheel loads at steady accelerations (linear springs and anti-roll bars).

    Parameters
    ----------
    vehicle : The vehicle.
    ax, ay : CG acceleration in vehicle axes [m/s^2] (ay > 0 in a left turn).
    downforce_front, downforce_rear : Aero downforce per axle [N].
    drag_x : Drag component along -x (a positive number slows the car) [N].
    tyre_compliance : Include the tyres' vertical stiffness in series (the solver does; the
        closed form of SPEC §6 uses rigid tyres).
    roll_centre_force : Lateral force through the front and rear roll centres [N]; default
        each axle's share of the sprung mass' inertia force, m_s,axle ay (SPEC §6).

    Returns
    -------
    LoadState. Transfer terms are the load moved to the right wheels (the outer wheels in a left
    turn); loads sum to m g + downforce.
    """
    ax_, ay_, dff, dfr, dx = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (ax, ay, downforce_front, downforce_rear, drag_x))
    )
    return _closed_form(vehicle, ax_, ay_, dff, dfr, dx, tyre_compliance, roll_centre_force)


@dataclass(frozen=True)
class _ClosedForm:
    """The vehicle-only terms of `wheel_loads`, each formed as it writes them."""

    mass: float
    length: float
    cg_height: float
    centre_of_pressure_height: float
    track_front: float
    track_rear: float
    static_front: float
    """m g b / L [N]."""
    static_rear: float
    sprung: SprungMass
    sprung_front: float
    """Sprung mass' share on the front axle, m_s (L - a_s) / L [kg]."""
    sprung_rear: float
    stiffness: RollStiffness
    roll_denominator: float
    """K_F + K_R - m_s g d [N m/rad]."""
    tyre_roll_front: float | None
    """k_t t of `tyre_roll` [N] (None with rigid tyres)."""
    tyre_roll_rear: float | None
    heave_front: float
    """Twice the corner's stiffness to the ground [N/m]."""
    heave_rear: float
    bump_front: float
    """Twice the wheel rate [N/m]."""
    bump_rear: float


@by_identity
def _closed_form_constants(vehicle: Vehicle, tyre_compliance: bool) -> _ClosedForm:
    """`_ClosedForm` of a vehicle, formed once: the closed form runs on every evaluation."""
    m = vehicle.mass
    length = vehicle.wheelbase
    a = m.cg_to_front_axle
    b = length - a
    tf, tr = vehicle.front.track, vehicle.rear.track
    s = sprung_mass(vehicle)
    k = roll_stiffness(vehicle, tyre_compliance=tyre_compliance)
    kt = vehicle.tyres.vertical_stiffness
    constants = _ClosedForm(
        mass=m.total,
        length=length,
        cg_height=m.cg_height,
        centre_of_pressure_height=vehicle.aero.centre_of_pressure_height,
        track_front=tf,
        track_rear=tr,
        static_front=m.total * GRAVITY * b / length,
        static_rear=m.total * GRAVITY * a / length,
        sprung=s,
        sprung_front=s.mass * (length - s.cg_to_front_axle) / length,
        sprung_rear=s.mass * s.cg_to_front_axle / length,
        stiffness=k,
        roll_denominator=k.front + k.rear - s.mass * GRAVITY * s.roll_arm,
        tyre_roll_front=kt * tf if tyre_compliance else None,
        tyre_roll_rear=kt * tr if tyre_compliance else None,
        heave_front=2.0 * _ground_stiffness(vehicle, vehicle.front, tyre_compliance),
        heave_rear=2.0 * _ground_stiffness(vehicle, vehicle.rear, tyre_compliance),
        bump_front=2.0 * vehicle.front.wheel_rate,
        bump_rear=2.0 * vehicle.rear.wheel_rate,
    )
    return constants


def _closed_form(
    vehicle: Vehicle,
    ax_: np.ndarray,
    ay_: np.ndarray,
    dff: np.ndarray,
    dfr: np.ndarray,
    dx: np.ndarray,
    tyre_compliance: bool,
    roll_centre_force: tuple[ArrayLike, ArrayLike] | None,
    *,
    drag: np.ndarray | None = None,
    static_ride_heights: tuple[float | None, float | None] | None = None,
) -> LoadState:
    """`wheel_loads` on arrays of one shape; with the drag [N] and the static ride heights
    [m] (the chassis solve's), the state's drag and ride heights (NaN without)."""
    c = _closed_form_constants(vehicle, tyre_compliance)
    m = vehicle.mass
    length = c.length
    tf, tr = c.track_front, c.track_rear

    # Pitch: inertia at the CG and drag at the centre of pressure move load rearward.
    long_transfer = (c.mass * ax_ * c.cg_height + dx * c.centre_of_pressure_height) / length
    fz_front = c.static_front + dff - long_transfer
    fz_rear = c.static_rear + dfr + long_transfer

    s = c.sprung
    unsprung_f = m.unsprung_front * ay_ * m.unsprung_cg_height_front / tf
    unsprung_r = m.unsprung_rear * ay_ * m.unsprung_cg_height_rear / tr
    rc_f, rc_r = (
        (c.sprung_front * ay_, c.sprung_rear * ay_)
        if roll_centre_force is None
        else roll_centre_force
    )
    geometric_f = np.asarray(rc_f, dtype=float) * vehicle.front.roll_centre_height / tf
    geometric_r = np.asarray(rc_r, dtype=float) * vehicle.rear.roll_centre_height / tr

    k = c.stiffness
    d = s.roll_arm
    # Each tyre deflects by its wheel's whole load change (the paper's inner loop), so the
    # unsprung and geometric transfer roll the axle on its tyres too: per axle
    # phi = M / K_eff + phi_0 with phi_0 = 2 (dF_u + dF_g) / (k_t t) and M the elastic moment
    # (`tyre_roll`).
    transfer_f = unsprung_f + geometric_f
    transfer_r = unsprung_r + geometric_r
    if c.tyre_roll_front is None or c.tyre_roll_rear is None:
        phi0_f, phi0_r = np.zeros_like(transfer_f), np.zeros_like(transfer_r)
    else:
        phi0_f = 2.0 * transfer_f / c.tyre_roll_front
        phi0_r = 2.0 * transfer_r / c.tyre_roll_rear
    roll = (s.mass * ay_ * d + k.front * phi0_f + k.rear * phi0_r) / c.roll_denominator
    elastic_f = k.front * (roll - phi0_f) / tf
    elastic_r = k.rear * (roll - phi0_r) / tr

    fz, lift, tipped = _distribute(
        fz_front, fz_rear, transfer_f + elastic_f, transfer_r + elastic_r, tf, tr
    )

    # Ride heights: each axle's load change over its corner stiffness to the ground.
    change_f = fz_front - c.static_front
    change_r = fz_rear - c.static_rear
    heave_f = -change_f / c.heave_front
    heave_r = -change_r / c.heave_rear
    # Suspension deflection relative to the axles (for kinematics): the elastic roll moment
    # over the springs' own roll stiffness, and the axle load change over the wheel rate.
    sroll_f = elastic_f * tf / k.suspension_front
    sroll_r = elastic_r * tr / k.suspension_rear
    bump_f = change_f / c.bump_front
    bump_r = change_r / c.bump_rear
    half_f = 0.5 * tf * sroll_f
    half_r = 0.5 * tr * sroll_r
    travel = np.empty((*half_f.shape, 4))
    np.subtract(bump_f, half_f, out=travel[..., 0])
    np.add(bump_f, half_f, out=travel[..., 1])
    np.subtract(bump_r, half_r, out=travel[..., 2])
    np.add(bump_r, half_r, out=travel[..., 3])
    if static_ride_heights is None:
        ride_front = ride_rear = np.full(fz_front.shape, np.nan)
    else:
        ride_front = _static_plus(static_ride_heights[0], heave_f)
        ride_rear = _static_plus(static_ride_heights[1], heave_r)
    return LoadState(
        fz=fz,
        roll=roll,
        suspension_roll_front=sroll_f,
        suspension_roll_rear=sroll_r,
        heave_front=heave_f,
        heave_rear=heave_r,
        wheel_travel=travel,
        unsprung_front=unsprung_f,
        unsprung_rear=unsprung_r,
        geometric_front=geometric_f,
        geometric_rear=geometric_r,
        elastic_front=elastic_f,
        elastic_rear=elastic_r,
        longitudinal_transfer=long_transfer,
        axle_load_front=fz_front,
        axle_load_rear=fz_rear,
        wheel_lift=lift,
        tipped=tipped,
        table_clamped=np.zeros(fz_front.shape, dtype=bool),
        downforce_front=dff,
        downforce_rear=dfr,
        drag=np.full(fz_front.shape, np.nan) if drag is None else drag,
        ride_height_front=ride_front,
        ride_height_rear=ride_rear,
    )


def roll_centre_forces(
    vehicle: Vehicle, ay: ArrayLike, lateral_moment: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Lateral force through the front and rear roll centres [N].

    Each axle's own lateral force less its unsprung inertia, F_y,axle - m_u,axle ay. With the
    axle forces F_y,F + F_y,R = m ay and a F_y,F - b F_y,R = n (the lateral forces' yaw moment
    about the CG), that is m_s,F ay + n / L and m_s,R ay - n / L: on the trim line of a car
    whose tyres make no other yaw moment (n = 0) each axle's share of the sprung inertia force.

    Parameters
    ----------
    vehicle : The vehicle.
    ay : Lateral acceleration in vehicle axes [m/s^2].
    lateral_moment : Yaw moment of the tyres' lateral forces about the CG, sum x_i F_y,i [N m].
    """
    length, sprung_front, sprung_rear = _sprung_shares(vehicle)
    a_y = np.asarray(ay, dtype=float)
    shift = np.asarray(lateral_moment, dtype=float) / length
    front = sprung_front * a_y + shift
    rear = sprung_rear * a_y - shift
    return front, rear


@by_identity
def _sprung_shares(vehicle: Vehicle) -> tuple[float, float, float]:
    """Wheelbase L [m] and the sprung mass' shares on the front and rear axles,
    m_s (L - a_s) / L and m_s a_s / L [kg], formed once per vehicle (every evaluation asks)."""
    s = sprung_mass(vehicle)
    length = vehicle.wheelbase
    return (
        length,
        s.mass * (length - s.cg_to_front_axle) / length,
        s.mass * s.cg_to_front_axle / length,
    )


def has_suspension_tables(vehicle: Vehicle) -> bool:
    """True when a spring, anti-roll-bar or roll-centre table replaces a linear coefficient."""
    for axle in (vehicle.front, vehicle.rear):
        t = axle.tables
        if t is not None and (
            t.spring_force is not None
            or t.arb_moment is not None
            or t.roll_centre_height is not None
        ):
            return True
    return False


TABLE_ITERATIONS = 40
CHASSIS_TOLERANCE = np.array([1e-6, 1e-6, 1e-12, 1e-6, 1e-12, 1e-12, 1e-12])
"""Chassis equilibrium with tables: converged when the moment and heave residuals are within a
micro-newton(-metre) and the roll and ride-height ones (angles, lengths) within 1e-12, far below
the outer solver's tolerance (1e-10 m g on forces); the rows of `ChassisSystem`."""


@dataclass(frozen=True)
class AxleJacobian:
    """One axle's rows of the chassis Jacobian (its heave, roll and ride-height rows) and its
    columns of the moment row. Unknowns per axle: suspension roll phi_s and bump z."""

    heave_roll: np.ndarray
    """d(heave)/d(phi_s): the spring moment's travel asymmetry [N/rad]."""
    heave_bump: np.ndarray
    """d(heave)/d(z): both springs' rate [N/m]."""
    heave_ride_front: np.ndarray
    """d(heave)/d(rh_F): the aero load change with the front ride height [N/m]."""
    heave_ride_rear: np.ndarray
    roll_roll: np.ndarray
    """d(roll compliance)/d(phi_s) [-]."""
    roll_bump: np.ndarray
    """d(roll compliance)/d(z) [rad/m]."""
    ride_front: np.ndarray
    """d(this axle's ride height row)/d(rh_F) [-]."""
    ride_rear: np.ndarray
    """d(this axle's ride height row)/d(rh_R) [-]."""
    moment_roll: np.ndarray
    """d(moment balance)/d(phi_s) [N m/rad]."""
    moment_bump: np.ndarray
    """d(moment balance)/d(z) [N m/m]."""


@dataclass(frozen=True)
class ChassisJacobian:
    """The Jacobian of `ChassisSystem`, entry by entry where it is not zero (the structure of
    `chassis_newton_step`): rows moment, heave_F, roll_F, heave_R, roll_R, ride_F, ride_R over
    the unknowns phi, phi_sF, z_F, phi_sR, z_R, rh_F, rh_R; d(roll_i)/d(phi) = -1 and
    d(ride_i)/d(z_i) = 1 are implied."""

    moment_phi: np.ndarray
    """d(moment balance)/d(phi): the gravity term -m_s g d [N m/rad]."""
    front: AxleJacobian
    rear: AxleJacobian


def chassis_newton_step(j: ChassisJacobian, b: np.ndarray) -> np.ndarray:
    """Solve the chassis Newton system J dx = b by eliminating its known sparsity.

    Unknowns [phi, phi_sF, z_F, phi_sR, z_R, rh_F, rh_R]; rows moment balance (phi, both axles'
    roll and bump), heave per axle (own roll and bump, both ride heights), roll compliance per
    axle (phi, own roll and bump), ride height per axle (own bump, both ride heights).
    Eliminating ride heights, then roll per axle, then the two bumps leaves one scalar equation
    in phi: about three times faster than a batched dense solve. `b` may have leading axes
    before the points' (several right-hand sides per point, (c, k, 7)), `j`'s entries (k,).
    """
    f, r = j.front, j.rear
    b0, b1, b2, b3, b4, b5, b6 = (b[..., k] for k in range(7))
    # Ride-height rows: h = H^-1 (b56 - z).
    det_h = f.ride_front * r.ride_rear - f.ride_rear * r.ride_front
    h0f = (r.ride_rear * b5 - f.ride_rear * b6) / det_h
    h0r = (f.ride_front * b6 - r.ride_front * b5) / det_h
    gff, gfr = -r.ride_rear / det_h, f.ride_rear / det_h
    grf, grr = r.ride_front / det_h, -f.ride_front / det_h
    # Roll rows: phi_s = (b + phi - J z) / J_ps. The heave rows then read
    # c_F z_F + c_R z_R + c_phi phi = e.
    c1f = (
        -f.heave_roll * f.roll_bump / f.roll_roll
        + f.heave_bump
        + f.heave_ride_front * gff
        + f.heave_ride_rear * grf
    )
    c1r = f.heave_ride_front * gfr + f.heave_ride_rear * grr
    c1p = f.heave_roll / f.roll_roll
    e1 = b1 - f.heave_roll * b2 / f.roll_roll - f.heave_ride_front * h0f - f.heave_ride_rear * h0r
    c3r = (
        -r.heave_roll * r.roll_bump / r.roll_roll
        + r.heave_bump
        + r.heave_ride_front * gfr
        + r.heave_ride_rear * grr
    )
    c3f = r.heave_ride_front * gff + r.heave_ride_rear * grf
    c3p = r.heave_roll / r.roll_roll
    e3 = b3 - r.heave_roll * b4 / r.roll_roll - r.heave_ride_front * h0f - r.heave_ride_rear * h0r
    det_m = c1f * c3r - c1r * c3f
    zf0, zfp = (c3r * e1 - c1r * e3) / det_m, (c1r * c3p - c3r * c1p) / det_m
    zr0, zrp = (c1f * e3 - c3f * e1) / det_m, (c3f * c1p - c1f * c3p) / det_m
    pf0, pfp = (b2 - f.roll_bump * zf0) / f.roll_roll, (1.0 - f.roll_bump * zfp) / f.roll_roll
    pr0, prp = (b4 - r.roll_bump * zr0) / r.roll_roll, (1.0 - r.roll_bump * zrp) / r.roll_roll
    # The moment row: one equation in phi.
    slope = (
        j.moment_phi
        + f.moment_roll * pfp
        + f.moment_bump * zfp
        + r.moment_roll * prp
        + r.moment_bump * zrp
    )
    phi = (
        b0 - f.moment_roll * pf0 - f.moment_bump * zf0 - r.moment_roll * pr0 - r.moment_bump * zr0
    ) / slope
    zf, zr = zf0 + zfp * phi, zr0 + zrp * phi
    out = np.empty_like(b)
    out[..., 0] = phi
    out[..., 1] = pf0 + pfp * phi
    out[..., 2] = zf
    out[..., 3] = pr0 + prp * phi
    out[..., 4] = zr
    out[..., 5] = h0f + gff * zf + gfr * zr
    out[..., 6] = h0r + grf * zf + grr * zr
    return out


_EVALUATION_FIELDS = (
    ("residual", 7),
    ("downforce_front", 1),
    ("downforce_rear", 1),
    ("drag", 1),
    ("longitudinal_transfer", 1),
    ("load_change", 2),
    ("moment", 2),
    ("roll_centre", 2),
    ("roll_centre_slope", 2),
    ("spring_slope_left", 2),
    ("spring_slope_right", 2),
    ("arb_slope", 2),
    ("aero_slope", 6),
    ("roll_arm", 1),
    ("clamped", 1),
)
"""The quantities of a `ChassisEvaluation` and their numbers of columns, in order."""


def _columns() -> tuple[dict[str, Any], int]:
    """Each quantity's column (one wide) or columns (a slice) in `ChassisEvaluation.data`, and
    their total."""
    columns: dict[str, Any] = {}
    column = 0
    for name, width in _EVALUATION_FIELDS:
        columns[name] = slice(column, column + width) if width > 1 else column
        column += width
    return columns, column


_COLUMNS, _EVALUATION_WIDTH = _columns()


@dataclass
class ChassisEvaluation:
    """The chassis equations at a state of k points, packed in one array: the Newton iteration
    takes, stores and scatters its points' rows as one array, not fifteen, and a solve's
    linearisation stores it as it is (`ChassisLinearisation`)."""

    data: np.ndarray
    """(k, 33): the quantities below, in the columns `_COLUMNS` gives (bool as 0 / 1)."""

    @classmethod
    def empty(cls, k: int) -> ChassisEvaluation:
        """An evaluation of k points to write, laid out by column (column-major): written and
        read a contiguous column at a time (a (k, 33) array in row order is looped row by
        row)."""
        return cls(np.empty((_EVALUATION_WIDTH, k)).T)

    @property
    def residual(self) -> np.ndarray:
        """(k, 7) rows moment, heave_F, roll_F, heave_R, roll_R, ride_F, ride_R [N m, N, rad,
        N, rad, m, m]."""
        return self.data[:, _COLUMNS["residual"]]

    @property
    def downforce_front(self) -> np.ndarray:
        """Aero downforce on the front axle [N]."""
        return self.data[:, _COLUMNS["downforce_front"]]

    @property
    def downforce_rear(self) -> np.ndarray:
        """Aero downforce on the rear axle [N]."""
        return self.data[:, _COLUMNS["downforce_rear"]]

    @property
    def drag(self) -> np.ndarray:
        """Aero drag along the velocity [N]."""
        return self.data[:, _COLUMNS["drag"]]

    @property
    def longitudinal_transfer(self) -> np.ndarray:
        """Load moved from the front to the rear axle [N]."""
        return self.data[:, _COLUMNS["longitudinal_transfer"]]

    @property
    def load_change(self) -> np.ndarray:
        """(k, 2) axle load change from static, front and rear [N]."""
        return self.data[:, _COLUMNS["load_change"]]

    @property
    def moment(self) -> np.ndarray:
        """(k, 2) elastic moment of springs and bar per axle [N m]."""
        return self.data[:, _COLUMNS["moment"]]

    @property
    def roll_centre(self) -> np.ndarray:
        """(k, 2) roll-centre height per axle [m]."""
        return self.data[:, _COLUMNS["roll_centre"]]

    @property
    def roll_centre_slope(self) -> np.ndarray:
        """(k, 2) d(roll-centre height)/d(heave) per axle [-]."""
        return self.data[:, _COLUMNS["roll_centre_slope"]]

    @property
    def spring_slope_left(self) -> np.ndarray:
        """(k, 2) left spring rate per axle at its travel [N/m]."""
        return self.data[:, _COLUMNS["spring_slope_left"]]

    @property
    def spring_slope_right(self) -> np.ndarray:
        """(k, 2) right spring rate per axle at its travel [N/m]."""
        return self.data[:, _COLUMNS["spring_slope_right"]]

    @property
    def arb_slope(self) -> np.ndarray:
        """(k, 2) anti-roll-bar rate per axle at its roll [N m/rad]."""
        return self.data[:, _COLUMNS["arb_slope"]]

    @property
    def aero_slope(self) -> np.ndarray:
        """(k, 6): d(downforce_F, downforce_R, drag)/d(rh_F, rh_R), in that order [N/m]."""
        return self.data[:, _COLUMNS["aero_slope"]]

    @property
    def roll_arm(self) -> np.ndarray:
        """d = h_s - h_ra at the solved roll-centre heights [m]."""
        return self.data[:, _COLUMNS["roll_arm"]]

    @property
    def clamped(self) -> np.ndarray:
        """True where a table was read outside its range."""
        return self.data[:, _COLUMNS["clamped"]] != 0.0


_INPUTS = slice(7 + _EVALUATION_WIDTH, 7 + _EVALUATION_WIDTH + 4)
"""Columns of `ChassisLinearisation.data` holding the inputs: ax, ay, roll-centre forces F,
R (after the state's 7 and the evaluation's)."""


_WHEEL_OF_SETTING = np.array([0, 1, 0, 1, 2, 3, 0, 1, 2, 3])
"""The wheel whose travel moves each wheel setting (front steer left, right; toe and camber
FL, FR, RL, RR)."""


@dataclass(frozen=True)
class KinematicLinearisation:
    """An evaluation's wheel settings from the kinematic tables (front steer angles, toe-in
    and camber per wheel), their slopes against their own wheel's travel and the travels they
    were read at, packed in one array: the Jacobian's columns take the wheel angles to first
    order from them (`solver.model`)."""

    data: np.ndarray
    """(M, 25): settings (10) [rad], slopes (10) [rad/m], wheel travel (4) [m], clamped (1)."""

    @classmethod
    def pack(
        cls, values: np.ndarray, slopes: np.ndarray, travel: np.ndarray, clamped: np.ndarray
    ) -> KinematicLinearisation:
        return cls(np.concatenate([values, slopes, travel, clamped[:, None]], axis=1))

    def at(self, travel: np.ndarray) -> np.ndarray:
        """The settings (M, 10) at other wheel travels (M, 4) [m], to first order."""
        d = self.data
        change = (travel - d[:, 20:24])[:, _WHEEL_OF_SETTING]
        return d[:, :10] + d[:, 10:20] * change

    @property
    def clamped(self) -> np.ndarray:
        """(M,) True where a table was read outside its range."""
        return self.data[:, 24] != 0.0


@dataclass(frozen=True)
class ChassisLinearisation:
    """A chassis solve of M points at its last state, what its first-order response to other
    accelerations and roll-centre forces needs (`chassis_loads(first_order=True)`), packed in
    one array: the outer Newton takes and scatters it with its evaluations, one row per point.
    """

    data: np.ndarray
    """(M, k): the state u of `ChassisSystem` (7), the fields of its `ChassisEvaluation`
    there, and the inputs ax, ay [m/s^2] and roll-centre forces front, rear [N]."""
    kinematics: KinematicLinearisation | None = None
    """The wheel settings of the evaluation these loads entered, where the model added them
    (kinematic tables)."""

    def rows(self, index: Any) -> ChassisLinearisation:
        """The linearisation of the points `index` (np.take: a row gather several times faster
        than indexing)."""
        if np.asarray(index).dtype.kind not in "iu":  # a mask or a slice
            return records.take(self, index)
        kin = self.kinematics
        taken = ChassisLinearisation(
            np.take(self.data, index, axis=0),
            None if kin is None else KinematicLinearisation(np.take(kin.data, index, axis=0)),
        )
        m, size = self.data.shape[0], np.size(index)
        if (
            m
            and size > m
            and size % m == 0
            and np.array_equal(index, np.tile(np.arange(m), size // m))
        ):
            # Copies of every point, block by block (the outer Jacobian's columns): the
            # first-order response takes their chassis Jacobian once (`first_order_loads`).
            # An attribute, not a field: a record taken or scattered from this one is not.
            object.__setattr__(taken, "tiled", self)
        return taken

    @classmethod
    def pack(
        cls,
        state: np.ndarray,
        ev: ChassisEvaluation,
        inputs: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> ChassisLinearisation:
        m = state.shape[0]
        parts = [state, ev.data]
        parts += [np.broadcast_to(np.asarray(v, dtype=float), (m,))[:, None] for v in inputs]
        return cls(np.concatenate(parts, axis=1, dtype=float))

    @property
    def state(self) -> np.ndarray:
        """(M, 7) unknowns at the solution."""
        return self.data[:, :7]

    def evaluation(self) -> ChassisEvaluation:
        """The chassis equations at the solution (their slopes give the Jacobian)."""
        return ChassisEvaluation(self.data[:, 7 : 7 + _EVALUATION_WIDTH])

    @property
    def inputs(self) -> tuple[np.ndarray, ...]:
        """ax, ay [m/s^2] and the roll-centre forces front, rear [N] of the solve."""
        d = self.data
        return tuple(d[:, k] for k in range(_INPUTS.start, _INPUTS.stop))


class ChassisSystem:
    """The chassis equilibrium with tables (nonlinear springs, anti-roll bars, roll-centre
    migration, aero map at the solved ride heights) of M points as a `NewtonSystem`
    (cornerlab.newton).

    Unknowns u = [phi, phi_sF, z_F, phi_sR, z_R, rh_F, rh_R]: per axle the suspension roll phi_s
    and bump z (S(z - phi_s t/2) + S(z + phi_s t/2) = dF_axle; elastic moment
    M = (S_R - S_L) t/2 + A(phi_s) through tyres and chassis segment in series,
    phi = phi_s + c M + 2 (dF_u + dF_g) / (k_t t), the tyres deflected by the whole transfer),
    the body roll phi (M_F + M_R = m_s ay d + m_s g d phi) and the two ride heights
    (rh = rh_static - z - dF/(2 k_t), the aero map read at rh). The Jacobian is analytic
    (`ChassisJacobian`), the step a structured elimination (`chassis_newton_step`).
    """

    # The vehicle's constants (`_chassis_constants`).
    length: float
    tracks: tuple[float, float]
    hp: float
    static: tuple[float, float]
    kt: float
    rh_static: tuple[float, float]
    ride_height_known: bool
    sprung: SprungMass
    sprung_per_axle: tuple[float, float]
    compliance: list[float]
    tyre_roll_per_transfer: tuple[float, float]
    table_set: TableSet1D | None
    tabled_columns: np.ndarray
    linear_columns: np.ndarray
    linear_slope: np.ndarray
    linear_offset: np.ndarray
    aero_stacked: bool

    def __init__(
        self,
        vehicle: Vehicle,
        ax: np.ndarray,
        ay: np.ndarray,
        speed: np.ndarray,
        cos_beta: np.ndarray,
        tyre_compliance: bool,
        roll_centre_force: tuple[np.ndarray, np.ndarray] | None,
    ) -> None:
        self.vehicle = vehicle
        self.ax, self.ay, self.cos_beta = ax, ay, cos_beta
        self.tyre_compliance = tyre_compliance
        self.roll_centre_force_given = roll_centre_force
        # The vehicle's own constants, formed once per vehicle (a solve builds a system per
        # chassis call, hundreds per YMD).
        vars(self).update(_chassis_constants(vehicle, tyre_compliance))
        self.q = 0.5 * vehicle.aero.air_density * speed * speed
        m = vehicle.mass
        tf, tr = self.tracks
        self.inertia_transfer = m.total * ax * m.cg_height / self.length
        self.unsprung = (
            m.unsprung_front * ay * m.unsprung_cg_height_front / tf,
            m.unsprung_rear * ay * m.unsprung_cg_height_rear / tr,
        )
        ms_axle = self.sprung_per_axle
        self.rc_force = (
            (ms_axle[0] * ay, ms_axle[1] * ay) if roll_centre_force is None else roll_centre_force
        )

    # -- aero ---------------------------------------------------------------------------------
    def _aero(
        self,
        rh_f: np.ndarray,
        rh_r: np.ndarray,
        index: np.ndarray,
        slopes: np.ndarray | None = None,
    ) -> tuple[Any, ...]:
        """Downforce per axle, drag, their ride-height derivatives (k, 6) (written into
        `slopes` where given), clamped mask."""
        aero = self.vehicle.aero
        q = self.q[index]
        n = index.size
        if slopes is None:
            slopes = np.empty((n, 6))
        if aero.map is None:
            dff = q * aero.downforce_area * aero.balance_front
            dfr = q * aero.downforce_area * (1.0 - aero.balance_front)
            slopes[:] = 0.0
            return dff, dfr, q * aero.drag_area, slopes, np.zeros(n, dtype=bool)
        amap = aero.map
        tables = [amap.downforce_area, amap.balance_front]
        if amap.drag_area is not None:
            tables.append(amap.drag_area)
        # One cell search and gather for the maps on shared breakpoints (as the examples'),
        # else one per map; both give the same numbers to rounding.
        if self.aero_stacked:
            value, gx, gy, out = bilinear_stack(tables)(rh_f, rh_r)
        else:
            located, out = locate_many(tables, rh_f, rh_r)
            value = np.stack([c.value() for c in located])
            grads = [c.gradient() for c in located]
            gx = np.stack([g[0] for g in grads])
            gy = np.stack([g[1] for g in grads])
        # Rows per map (C_L A, balance, C_D A): values and slopes against rh_F, rh_R.
        cla, bal = value[0], value[1]
        cda = value[2] if amap.drag_area is not None else np.full(n, aero.drag_area)
        # d(q C_L A bal) per ride height; the rear share's is the rest of d(q C_L A).
        for col, g in ((0, gx), (1, gy)):
            front = q * (g[0] * bal + cla * g[1])
            slopes[:, col] = front
            slopes[:, 2 + col] = q * g[0] - front
            slopes[:, 4 + col] = q * g[2] if amap.drag_area is not None else 0.0 * front
        lift = q * cla
        front = lift * bal
        return front, lift - front, q * cda, slopes, out

    def _characteristics(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The axles' characteristics at the state u, value, slope and clamped (8, k): per
        axle (front, then rear) the left and right springs at their travels z -+ t phi_s / 2,
        the anti-roll bar at phi_s and the roll centre at z. The tables among them are read in
        one lookup (`TableSet1D`), the linear coefficients formed. A row per characteristic:
        an (k, 8) array would be looped row by row, eight elements at a time."""
        n = u.shape[0]
        x = np.empty((8, n))
        for i in range(2):
            ps, z = u[:, 1 + 2 * i], u[:, 2 + 2 * i]
            half = 0.5 * self.tracks[i] * ps
            x[4 * i] = z - half
            x[4 * i + 1] = z + half
            x[4 * i + 2] = ps
            x[4 * i + 3] = z
        tabled, linear = self.tabled_columns, self.linear_columns
        if linear.size == 0:
            assert self.table_set is not None
            return self.table_set.value_and_slope_rows(x)
        value = np.empty((8, n))
        slope = np.empty((8, n))
        out = np.zeros((8, n), dtype=bool)
        lx = x[linear]
        value[linear] = self.linear_offset[:, None] + self.linear_slope[:, None] * lx
        slope[linear] = self.linear_slope[:, None]
        if self.table_set is not None:
            value[tabled], slope[tabled], out[tabled] = self.table_set.value_and_slope_rows(
                x[tabled]
            )
        return value, slope, out

    # -- NewtonSystem -------------------------------------------------------------------------
    def initial_state(self, warm: LoadState | ChassisStart | None) -> np.ndarray:
        """Unknowns (M, 7) from a nearby solution `warm`, else from the linear solution."""
        n = self.ax.size
        rh_static = self.rh_static
        u = np.empty((n, 7))
        if warm is not None:
            u[:, 0] = warm.roll
            u[:, 1] = warm.suspension_roll_front
            u[:, 2] = warm.wheel_travel[:, :2].mean(axis=1)
            u[:, 3] = warm.suspension_roll_rear
            u[:, 4] = warm.wheel_travel[:, 2:].mean(axis=1)
            u[:, 5] = rh_static[0] + warm.heave_front
            u[:, 6] = rh_static[1] + warm.heave_rear
            return u
        index = np.arange(n)
        dff, dfr, drag, _, _ = self._aero(np.full(n, rh_static[0]), np.full(n, rh_static[1]), index)
        lin = wheel_loads(
            self.vehicle,
            self.ax,
            self.ay,
            dff,
            dfr,
            drag * self.cos_beta,
            tyre_compliance=self.tyre_compliance,
            roll_centre_force=self.roll_centre_force_given,
        )
        u[:, 0] = lin.roll
        u[:, 1] = lin.suspension_roll_front
        u[:, 2] = lin.wheel_travel[:, :2].mean(axis=1)
        u[:, 3] = lin.suspension_roll_rear
        u[:, 4] = lin.wheel_travel[:, 2:].mean(axis=1)
        u[:, 5] = rh_static[0] + lin.heave_front
        u[:, 6] = rh_static[1] + lin.heave_rear
        return u

    def evaluate(
        self, u: np.ndarray, index: np.ndarray, near: Near[ChassisEvaluation] | None
    ) -> ChassisEvaluation:
        s, length = self.sprung, self.length
        ay, cos_beta = self.ay[index], self.cos_beta[index]
        n = index.size
        phi = u[:, 0]
        ev = ChassisEvaluation.empty(n)
        data = ev.data
        dff, dfr, drag, _, aero_out = self._aero(
            u[:, 5], u[:, 6], index, slopes=data[:, _COLUMNS["aero_slope"]]
        )
        long_transfer = self.inertia_transfer[index] + drag * cos_beta * self.hp / length
        change = (dff - long_transfer, dfr + long_transfer)
        res = data[:, _COLUMNS["residual"]]
        value, slope, out = self._characteristics(u)
        moments = []
        for i in range(2):
            t = self.tracks[i]
            ps, z = u[:, 1 + 2 * i], u[:, 2 + 2 * i]
            c = 4 * i
            sl, sr, ab, h_rc = value[c], value[c + 1], value[c + 2], value[c + 3]
            moment = (sr - sl) * t / 2.0 + ab
            row = 1 + 2 * i
            res[:, row] = sl + sr - change[i]
            direct = self.unsprung[i][index] + self.rc_force[i][index] * h_rc / t
            res[:, row + 1] = (
                ps + self.compliance[i] * moment + self.tyre_roll_per_transfer[i] * direct - phi
            )
            # Ride height: static less suspension bump less tyre deflection.
            res[:, 5 + i] = u[:, 5 + i] - (self.rh_static[i] - z - change[i] / (2.0 * self.kt))
            moments.append(moment)
        rc = (value[3], value[7])
        h_ra = rc[0] + (rc[1] - rc[0]) * s.cg_to_front_axle / length
        d = s.cg_height - h_ra
        res[:, 0] = moments[0] + moments[1] - s.mass * GRAVITY * d * phi - s.mass * ay * d
        columns = (
            ("downforce_front", dff),
            ("downforce_rear", dfr),
            ("drag", drag),
            ("longitudinal_transfer", long_transfer),
            ("roll_arm", d),
            ("clamped", aero_out | np.any(out, axis=0)),
        )
        for name, column in columns:
            data[:, _COLUMNS[name]] = column
        for name, pair in (("load_change", change), ("moment", moments)):
            first = _COLUMNS[name].start
            data[:, first], data[:, first + 1] = pair
        # Per axle (front, rear) the characteristics' rows 4 apart.
        for name, rows in (
            ("roll_centre", value[3::4]),
            ("roll_centre_slope", slope[3::4]),
            ("spring_slope_left", slope[0::4]),
            ("spring_slope_right", slope[1::4]),
            ("arb_slope", slope[2::4]),
        ):
            first = _COLUMNS[name].start
            data[:, first], data[:, first + 1] = rows
        return ev

    def norm(self, evaluation: ChassisEvaluation) -> np.ndarray:
        """The largest residual over its tolerance: below 1 exactly where every row is within
        CHASSIS_TOLERANCE (inf where not finite)."""
        res = np.abs(evaluation.residual)
        inside = np.all(res < CHASSIS_TOLERANCE, axis=1)
        with np.errstate(invalid="ignore"):
            ratio = np.max(res / CHASSIS_TOLERANCE, axis=1)
        ratio = np.where(np.isfinite(ratio), ratio, np.inf)
        return np.where(inside, np.minimum(ratio, 0.5), np.maximum(ratio, 1.0))

    def jacobian(
        self, u: np.ndarray, evaluation: ChassisEvaluation, index: np.ndarray
    ) -> ChassisJacobian:
        s, length, kt = self.sprung, self.length, self.kt
        ev = evaluation
        phi = u[:, 0]
        ay, cos_beta = self.ay[index], self.cos_beta[index]
        grads = [ev.aero_slope[:, k] for k in range(6)]
        # d(change)/d(rh_F), d(change)/d(rh_R) for each axle.
        dlong = (grads[4] * cos_beta * self.hp / length, grads[5] * cos_beta * self.hp / length)
        dchange = (
            (grads[0] - dlong[0], grads[1] - dlong[1]),
            (grads[2] + dlong[0], grads[3] + dlong[1]),
        )
        axles = []
        for i in range(2):
            t = self.tracks[i]
            dsl, dsr, dab = (
                ev.spring_slope_left[:, i],
                ev.spring_slope_right[:, i],
                ev.arb_slope[:, i],
            )
            rc_slope = ev.roll_centre_slope[:, i]
            dm_dps = (dsr + dsl) * t * t / 4.0 + dab
            dm_dz = (dsr - dsl) * t / 2.0
            # The roll arm d = h_s - h_ra moves with heave where a roll-centre table is given.
            share = s.cg_to_front_axle / length if i == 1 else 1.0 - s.cg_to_front_axle / length
            axles.append(
                AxleJacobian(
                    heave_roll=dm_dz,
                    heave_bump=dsl + dsr,
                    heave_ride_front=-dchange[i][0],
                    heave_ride_rear=-dchange[i][1],
                    roll_roll=1.0 + self.compliance[i] * dm_dps,
                    roll_bump=(
                        self.compliance[i] * dm_dz
                        + self.tyre_roll_per_transfer[i] * self.rc_force[i][index] * rc_slope / t
                    ),
                    ride_front=(1.0 if i == 0 else 0.0) + dchange[i][0] / (2.0 * kt),
                    ride_rear=(1.0 if i == 1 else 0.0) + dchange[i][1] / (2.0 * kt),
                    moment_roll=dm_dps,
                    moment_bump=dm_dz + s.mass * (GRAVITY * phi + ay) * share * rc_slope,
                )
            )
        return ChassisJacobian(
            moment_phi=-s.mass * GRAVITY * ev.roll_arm, front=axles[0], rear=axles[1]
        )

    def step(self, u: np.ndarray, evaluation: ChassisEvaluation, index: np.ndarray) -> Step:
        return Step(chassis_newton_step(self.jacobian(u, evaluation, index), -evaluation.residual))

    # -- outputs ------------------------------------------------------------------------------
    def load_state(
        self, u: np.ndarray, ev: ChassisEvaluation, moved: dict[str, np.ndarray] | None = None
    ) -> LoadState:
        """Wheel loads and attitude at the state u with its evaluation `ev`, the quantities of
        `moved` (by name) in place of ev's (no copy of the evaluation for a few)."""
        tf, tr = self.tracks
        n = u.shape[0]
        values = moved or {}

        def get(name: str) -> np.ndarray:
            value = values.get(name)
            return getattr(ev, name) if value is None else value

        change, moment, roll_centre = get("load_change"), get("moment"), get("roll_centre")
        fz_axle = (self.static[0] + change[:, 0], self.static[1] + change[:, 1])
        elastic = (moment[:, 0] / tf, moment[:, 1] / tr)
        geometric = (
            self.rc_force[0] * roll_centre[:, 0] / tf,
            self.rc_force[1] * roll_centre[:, 1] / tr,
        )
        fz, lift, tipped = _distribute(
            fz_axle[0],
            fz_axle[1],
            self.unsprung[0] + geometric[0] + elastic[0],
            self.unsprung[1] + geometric[1] + elastic[1],
            tf,
            tr,
        )
        travel = np.stack(
            [
                u[:, 2] - 0.5 * tf * u[:, 1],
                u[:, 2] + 0.5 * tf * u[:, 1],
                u[:, 4] - 0.5 * tr * u[:, 3],
                u[:, 4] + 0.5 * tr * u[:, 3],
            ],
            axis=-1,
        )
        known = self.ride_height_known
        return LoadState(
            fz=fz,
            roll=u[:, 0],
            suspension_roll_front=u[:, 1],
            suspension_roll_rear=u[:, 3],
            heave_front=u[:, 5] - self.rh_static[0],
            heave_rear=u[:, 6] - self.rh_static[1],
            wheel_travel=travel,
            unsprung_front=self.unsprung[0],
            unsprung_rear=self.unsprung[1],
            geometric_front=geometric[0],
            geometric_rear=geometric[1],
            elastic_front=elastic[0],
            elastic_rear=elastic[1],
            longitudinal_transfer=get("longitudinal_transfer"),
            axle_load_front=fz_axle[0],
            axle_load_rear=fz_axle[1],
            wheel_lift=lift,
            tipped=tipped,
            table_clamped=ev.clamped,
            downforce_front=get("downforce_front"),
            downforce_rear=get("downforce_rear"),
            drag=get("drag"),
            ride_height_front=u[:, 5] if known else np.full(n, np.nan),
            ride_height_rear=u[:, 6] if known else np.full(n, np.nan),
        )


@by_identity
def _chassis_constants(vehicle: Vehicle, tyre_compliance: bool) -> dict[str, Any]:
    """The attributes of a `ChassisSystem` that depend on the vehicle only, formed once."""
    m = vehicle.mass
    length = vehicle.wheelbase
    a = m.cg_to_front_axle
    b = length - a
    tf, tr = vehicle.front.track, vehicle.rear.track
    kt = vehicle.tyres.vertical_stiffness if tyre_compliance else np.inf
    g = vehicle.geometry
    s = sprung_mass(vehicle)
    compliance = [0.0, 0.0]
    kc = vehicle.chassis_torsional_stiffness
    for i, axle in enumerate((vehicle.front, vehicle.rear)):
        if tyre_compliance:
            compliance[i] += 1.0 / tyre_roll_stiffness(vehicle.tyres.vertical_stiffness, axle.track)
        if kc is not None:
            arm = s.cg_to_front_axle if i == 0 else length - s.cg_to_front_axle
            compliance[i] += arm / (kc * length)
    # The columns of `_characteristics`: each a table, or a linear coefficient.
    reads: list[tuple[Table1D | None, float, float]] = []
    for axle in (vehicle.front, vehicle.rear):
        t = axle.tables
        spring = None if t is None else t.spring_force
        reads += [(spring, axle.wheel_rate, 0.0)] * 2
        reads.append((None if t is None else t.arb_moment, axle.arb_roll_stiffness, 0.0))
        reads.append((None if t is None else t.roll_centre_height, 0.0, axle.roll_centre_height))
    tables = [table for table, _, _ in reads if table is not None]
    amap = vehicle.aero.map
    constants: dict[str, Any] = {
        "length": length,
        "tracks": (tf, tr),
        "hp": vehicle.aero.centre_of_pressure_height,
        "static": (m.total * GRAVITY * b / length, m.total * GRAVITY * a / length),
        "kt": kt,
        "rh_static": (
            g.static_ride_height_front if g.static_ride_height_front is not None else 0.0,
            g.static_ride_height_rear if g.static_ride_height_rear is not None else 0.0,
        ),
        "ride_height_known": (
            g.static_ride_height_front is not None and g.static_ride_height_rear is not None
        ),
        "sprung": s,
        "sprung_per_axle": (
            s.mass * (length - s.cg_to_front_axle) / length,
            s.mass * s.cg_to_front_axle / length,
        ),
        "compliance": compliance,
        # Axle roll on the tyres per newton of transfer to the right wheel, 2 / (k_t t)
        # [rad/N]: the tyres deflect by the whole load change, unsprung and geometric transfer
        # included.
        "tyre_roll_per_transfer": (2.0 / (kt * tf), 2.0 / (kt * tr)),
        "table_set": table_set(tables) if tables else None,
        "tabled_columns": np.array([k for k, r in enumerate(reads) if r[0] is not None], int),
        "linear_columns": np.array([k for k, r in enumerate(reads) if r[0] is None], int),
        "linear_slope": np.array([r[1] for r in reads if r[0] is None]),
        "linear_offset": np.array([r[2] for r in reads if r[0] is None]),
        # True when the aero maps share their breakpoints (one cell search for all).
        "aero_stacked": amap is not None
        and _same_axes(
            [amap.downforce_area, amap.balance_front]
            + ([amap.drag_area] if amap.drag_area is not None else [])
        ),
    }
    return constants


def _same_axes(tables: list[Table2D]) -> bool:
    """True when the tables share their breakpoints."""
    first = tables[0]
    return all(np.array_equal(t.x, first.x) and np.array_equal(t.y, first.y) for t in tables[1:])


def _linear_chassis(
    vehicle: Vehicle,
    ax: np.ndarray,
    ay: np.ndarray,
    speed: np.ndarray,
    cos_beta: np.ndarray,
    tyre_compliance: bool,
    roll_centre_force: tuple[np.ndarray, np.ndarray] | None,
) -> LoadState:
    """The chassis without tables or an aero map: the closed form `wheel_loads` with the aero
    loads at speed."""
    aero = vehicle.aero
    q = 0.5 * aero.air_density * speed * speed
    drag = q * aero.drag_area
    dff = q * aero.downforce_area * aero.balance_front
    dfr = q * aero.downforce_area * (1.0 - aero.balance_front)
    arrays: tuple[np.ndarray, ...] = (ax, ay, dff, dfr, drag * cos_beta)
    shape = ax.shape
    if any(a.shape != shape for a in arrays):
        arrays = tuple(np.broadcast_arrays(*arrays))
    ax_, ay_, dff_, dfr_, dx = arrays
    # The closed form with the aero terms written in directly: no NaN fill, no copy of the state.
    g = vehicle.geometry
    return _closed_form(
        vehicle,
        ax_,
        ay_,
        dff_,
        dfr_,
        dx,
        tyre_compliance,
        roll_centre_force,
        drag=drag,
        static_ride_heights=(g.static_ride_height_front, g.static_ride_height_rear),
    )


def _force_rows(
    roll_centre_force: tuple[np.ndarray, np.ndarray] | None, idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """The rows `idx` of both axles' roll-centre forces (None stays None)."""
    if roll_centre_force is None:
        return None
    return roll_centre_force[0][idx], roll_centre_force[1][idx]


def chassis_loads(
    vehicle: Vehicle,
    ax: np.ndarray,
    ay: np.ndarray,
    speed: np.ndarray,
    cos_beta: np.ndarray,
    *,
    tyre_compliance: bool = True,
    warm: LoadState | ChassisStart | None = None,
    roll_centre_force: tuple[np.ndarray, np.ndarray] | None = None,
    first_order: bool = False,
) -> LoadState:
    """The solver's chassis equilibrium: wheel loads, attitude and aero loads at steady
    accelerations (flat arrays of M points).

    Without tables or an aero map this is the closed form `wheel_loads`. Otherwise the batched
    7 x 7 Newton iteration of `ChassisSystem` (full steps, each point until it has converged,
    so that its result does not depend on the points sharing the call), from `warm` (a
    nearby solution, as in the outer Newton's perturbations) or from the linear solution.
    `roll_centre_force` replaces each axle's share of the sprung inertia force m_s,axle ay as
    the lateral force through its roll centre [N] (see `wheel_loads`).

    With `first_order`, where `warm` carries its solve's linearisation, the equilibrium is
    taken to first order about it instead (`first_order_loads`, no table lookup): what a
    Jacobian column, a perturbation of 1e-7 of the warm start's inputs, needs.
    """
    if not chassis_iterates(vehicle):
        return _linear_chassis(vehicle, ax, ay, speed, cos_beta, tyre_compliance, roll_centre_force)
    if first_order and warm is not None and warm.linearisation is not None:
        return first_order_loads(
            vehicle,
            warm.linearisation,
            ax,
            ay,
            speed,
            cos_beta,
            tyre_compliance=tyre_compliance,
            roll_centre_force=roll_centre_force,
        )
    system = ChassisSystem(vehicle, ax, ay, speed, cos_beta, tyre_compliance, roll_centre_force)
    result = solve_newton(
        system,
        system.initial_state(warm),
        tolerance=1.0,
        max_iterations=TABLE_ITERATIONS,
        damping="line_search",
        halvings=0,
        active_set=True,
    )
    final = result.evaluation
    if final is None:  # no points
        final = system.evaluate(result.x, np.arange(0), None)
    state = dataclasses.replace(
        system.load_state(result.x, final),
        linearisation=ChassisLinearisation.pack(
            result.x, final, (ax, ay, system.rc_force[0], system.rc_force[1])
        ),
    )
    # A warm start can land where a clamped table is flat (no stiffness) and the iteration
    # does not recover: those points start again from the linear solution.
    if warm is not None and not np.all(result.converged):
        idx = np.flatnonzero(~result.converged)
        again = chassis_loads(
            vehicle,
            ax[idx],
            ay[idx],
            speed[idx],
            cos_beta[idx],
            tyre_compliance=tyre_compliance,
            roll_centre_force=_force_rows(roll_centre_force, idx),
        )
        state = records.scatter(state, idx, again)
    return state


def first_order_loads(
    vehicle: Vehicle,
    linearisation: ChassisLinearisation,
    ax: np.ndarray,
    ay: np.ndarray,
    speed: np.ndarray,
    cos_beta: np.ndarray,
    *,
    tyre_compliance: bool = True,
    roll_centre_force: tuple[np.ndarray, np.ndarray] | None = None,
) -> LoadState:
    """The chassis equilibrium at accelerations and roll-centre forces near those of a solve,
    to first order about it (implicit function theorem), at the same speed and beta.

    The inputs enter the residuals R of `ChassisSystem` linearly at a fixed state, so their
    change dR is exact; the state moves by du = -J^-1 dR with J the Jacobian at the solution,
    and the loads follow from the table slopes there. Rows where J is singular (a flat clamped
    table) are solved instead, from the linearisation's state.

    Parameters
    ----------
    vehicle : The vehicle of the solve.
    linearisation : The solve's `LoadState.linearisation` (one row per point here).
    ax, ay : CG accelerations in vehicle axes [m/s^2].
    speed, cos_beta : CG speed [m/s] and cos(beta) [-], those of the solve.
    tyre_compliance, roll_centre_force : As in `chassis_loads`.
    """
    ax0, ay0, rc_front, rc_rear = linearisation.inputs
    base = ChassisSystem(vehicle, ax0, ay0, speed, cos_beta, tyre_compliance, (rc_front, rc_rear))
    new = ChassisSystem(vehicle, ax, ay, speed, cos_beta, tyre_compliance, roll_centre_force)
    u, ev = linearisation.state, linearisation.evaluation()
    n = u.shape[0]
    tracks, kt = base.tracks, base.kt
    d_transfer = new.inertia_transfer - base.inertia_transfer
    d_change = (-d_transfer, d_transfer)
    d_res = np.empty((7, n)).T  # by row, as `ChassisSystem.evaluate`'s residual
    d_res[:, 0] = -base.sprung.mass * (ay - ay0) * ev.roll_arm
    for i in range(2):
        d_direct = (new.unsprung[i] - base.unsprung[i]) + (
            new.rc_force[i] - base.rc_force[i]
        ) * ev.roll_centre[:, i] / tracks[i]
        d_res[:, 1 + 2 * i] = -d_change[i]
        d_res[:, 2 + 2 * i] = base.tyre_roll_per_transfer[i] * d_direct
        d_res[:, 5 + i] = d_change[i] / (2.0 * kt)
    tiled: ChassisLinearisation | None = getattr(linearisation, "tiled", None)
    m = n if tiled is None else tiled.data.shape[0]
    if tiled is not None and _tiles(speed, m) and _tiles(cos_beta, m):
        # Copies of m points: their Jacobian once, and every copy's step from it (the rows'
        # blocks as a leading axis of the right-hand side).
        ax_m, ay_m, rc_front_m, rc_rear_m = tiled.inputs
        at_m = ChassisSystem(
            vehicle,
            ax_m,
            ay_m,
            speed[:m],
            cos_beta[:m],
            tyre_compliance,
            (rc_front_m, rc_rear_m),
        )
        jac = at_m.jacobian(tiled.state, tiled.evaluation(), np.arange(m))
        b = (-d_res.T).reshape(7, n // m, m).transpose(1, 2, 0)
        du = chassis_newton_step(jac, b).transpose(2, 0, 1).reshape(7, n).T
    else:
        du = chassis_newton_step(base.jacobian(u, ev, np.arange(n)), -d_res)
    x = u + du
    moment = ev.moment.copy()
    roll_centre = ev.roll_centre.copy()
    for i in range(2):
        t = tracks[i]
        dsl, dsr = ev.spring_slope_left[:, i], ev.spring_slope_right[:, i]
        d_ps, d_z = du[:, 1 + 2 * i], du[:, 2 + 2 * i]
        moment[:, i] += ((dsr + dsl) * t * t / 4.0 + ev.arb_slope[:, i]) * d_ps
        moment[:, i] += (dsr - dsl) * t / 2.0 * d_z
        roll_centre[:, i] += ev.roll_centre_slope[:, i] * d_z
    slope = ev.aero_slope
    d_rh_f, d_rh_r = du[:, 5], du[:, 6]
    dff = ev.downforce_front + slope[:, 0] * d_rh_f + slope[:, 1] * d_rh_r
    dfr = ev.downforce_rear + slope[:, 2] * d_rh_f + slope[:, 3] * d_rh_r
    drag = ev.drag + slope[:, 4] * d_rh_f + slope[:, 5] * d_rh_r
    long_transfer = new.inertia_transfer + drag * cos_beta * new.hp / new.length
    # The slopes stay the solve's, and so does the residual: R + dR + J du = R to first order.
    moved = {
        "downforce_front": dff,
        "downforce_rear": dfr,
        "drag": drag,
        "longitudinal_transfer": long_transfer,
        "load_change": np.stack([dff - long_transfer, dfr + long_transfer], axis=-1),
        "moment": moment,
        "roll_centre": roll_centre,
    }
    state = new.load_state(x, ev, moved)
    singular = ~np.all(np.isfinite(du), axis=1)
    if np.any(singular):
        idx = np.flatnonzero(singular)
        start = ChassisStart(*(getattr(base.load_state(u, ev), f)[idx] for f in START_FIELDS))
        solved = chassis_loads(
            vehicle,
            ax[idx],
            ay[idx],
            speed[idx],
            cos_beta[idx],
            tyre_compliance=tyre_compliance,
            warm=start,
            roll_centre_force=_force_rows(roll_centre_force, idx),
        )
        state = records.scatter(state, idx, dataclasses.replace(solved, linearisation=None))
    return state


def _tiles(values: np.ndarray, m: int) -> bool:
    """True when `values` (n,) is its first m values repeated."""
    n = values.size
    return n % m == 0 and bool(np.all(values.reshape(n // m, m) == values[:m]))


def _static_plus(static: float | None, change: np.ndarray) -> np.ndarray:
    return static + change if static is not None else np.full(change.shape, np.nan)
