"""Wheel loads from the roll, heave and pitch equilibrium of the sprung mass.

Lateral transfer per axle is split as in SPEC §6: unsprung (m_u ay h_u / t), geometric through
the roll centre (m_s,axle ay h_rc / t) and elastic through springs and anti-roll bars
(K_axle phi / t), with phi from Gillespie's roll equilibrium about the roll axis including the
gravity term m_s g d phi. Longitudinal transfer comes from the inertia force at the CG and the
drag at the centre of pressure. The same function gives the closed form of the weight-transfer
breakdown (rigid tyres) and the solver's wheel loads (tyre vertical compliance in series).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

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

    Returns
    -------
    LoadState. Transfer terms are the load moved to the right wheels (the outer wheels in a left
    turn); loads sum to m g + downforce.
    """
    m = vehicle.mass
    length = vehicle.wheelbase
    a = m.cg_to_front_axle
    b = length - a
    ax_, ay_, dff, dfr, dx = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (ax, ay, downforce_front, downforce_rear, drag_x))
    )
    tf, tr = vehicle.front.track, vehicle.rear.track
    hp = vehicle.aero.centre_of_pressure_height

    # Pitch: inertia at the CG and drag at the centre of pressure move load rearward.
    long_transfer = (m.total * ax_ * m.cg_height + dx * hp) / length
    fz_front = m.total * GRAVITY * b / length + dff - long_transfer
    fz_rear = m.total * GRAVITY * a / length + dfr + long_transfer

    s = sprung_mass(vehicle)
    ms_front = s.mass * (length - s.cg_to_front_axle) / length
    ms_rear = s.mass * s.cg_to_front_axle / length
    unsprung_f = m.unsprung_front * ay_ * m.unsprung_cg_height_front / tf
    unsprung_r = m.unsprung_rear * ay_ * m.unsprung_cg_height_rear / tr
    geometric_f = ms_front * ay_ * vehicle.front.roll_centre_height / tf
    geometric_r = ms_rear * ay_ * vehicle.rear.roll_centre_height / tr

    k = roll_stiffness(vehicle, tyre_compliance=tyre_compliance)
    d = s.roll_arm
    roll = s.mass * ay_ * d / (k.front + k.rear - s.mass * GRAVITY * d)
    elastic_f = k.front * roll / tf
    elastic_r = k.rear * roll / tr

    total_f = unsprung_f + geometric_f + elastic_f
    total_r = unsprung_r + geometric_r + elastic_r
    # A lifted inner wheel caps its axle's transfer at half the axle load; with a rigid chassis
    # the rest of the roll moment goes through the other axle (equilibrium on three wheels).
    cap_f = 0.5 * np.maximum(fz_front, 0.0)
    cap_r = 0.5 * np.maximum(fz_rear, 0.0)
    excess_f = np.sign(total_f) * np.maximum(np.abs(total_f) - cap_f, 0.0)
    excess_r = np.sign(total_r) * np.maximum(np.abs(total_r) - cap_r, 0.0)
    total_f = total_f - excess_f + excess_r * tr / tf
    total_r = total_r - excess_r + excess_f * tf / tr
    tipped = (np.abs(total_f) > cap_f * (1 + 1e-12)) | (np.abs(total_r) > cap_r * (1 + 1e-12))
    total_f = np.clip(total_f, -cap_f, cap_f)
    total_r = np.clip(total_r, -cap_r, cap_r)

    fz = np.stack(
        [
            0.5 * fz_front - total_f,
            0.5 * fz_front + total_f,
            0.5 * fz_rear - total_r,
            0.5 * fz_rear + total_r,
        ],
        axis=-1,
    )
    lift = np.zeros(fz.shape, dtype=bool)
    lift[..., 0] = total_f >= cap_f * (1 - 1e-12)
    lift[..., 1] = total_f <= -cap_f * (1 - 1e-12)
    lift[..., 2] = total_r >= cap_r * (1 - 1e-12)
    lift[..., 3] = total_r <= -cap_r * (1 - 1e-12)
    fz = np.maximum(fz, 0.0)

    # Ride heights: each axle's load change over its corner stiffness to the ground.
    static_f = m.total * GRAVITY * b / length
    static_r = m.total * GRAVITY * a / length
    heave_f = -(fz_front - static_f) / (
        2.0 * _ground_stiffness(vehicle, vehicle.front, tyre_compliance)
    )
    heave_r = -(fz_rear - static_r) / (
        2.0 * _ground_stiffness(vehicle, vehicle.rear, tyre_compliance)
    )
    # Suspension deflection relative to the axles (for kinematics): the elastic roll moment
    # over the springs' own roll stiffness, and the axle load change over the wheel rate.
    sroll_f = elastic_f * tf / k.suspension_front
    sroll_r = elastic_r * tr / k.suspension_rear
    bump_f = (fz_front - static_f) / (2.0 * vehicle.front.wheel_rate)
    bump_r = (fz_rear - static_r) / (2.0 * vehicle.rear.wheel_rate)
    travel = np.stack(
        [
            bump_f - 0.5 * tf * sroll_f,
            bump_f + 0.5 * tf * sroll_f,
            bump_r - 0.5 * tr * sroll_r,
            bump_r + 0.5 * tr * sroll_r,
        ],
        axis=-1,
    )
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
    )
