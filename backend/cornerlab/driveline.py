"""Powertrain, brakes and differentials: wheel torques from the throttle/brake command u.

u in [-1, 1] is the paper's u_TB: u >= 0 drives with u T_avail through the differentials (the
maximum torque, or the maximum power at the real spin of the driven wheels),
u < 0 brakes with -u times the maximum brake torque split by the front share, and the
differentials carry the engine's overrun torque (if the setup gives one).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.vehicle import Differential, Vehicle

OPEN, LOCKED, SLIP_POSITIVE, SLIP_NEGATIVE = 0, 1, 2, 3
"""Differential states: torques equal; spins equal; clutch slipping with tau_L - tau_R = +limit;
or = -limit."""


OVERRUN_BLEND = 0.05
"""Share of the brake command over which engine braking fades in [-]."""


def drive_spin_weights(vehicle: Vehicle) -> np.ndarray:
    """Weights c_i of the drive spin Omega_d = sum c_i Omega_i, FL..RR [-].

    Each axle's differential carrier turns at the mean spin of its two wheels and receives its
    share of the drive torque, so tau_Sigma Omega_d is the power into the differentials.
    """
    share = front_drive_share(vehicle)
    return np.array([share, share, 1.0 - share, 1.0 - share]) / 2.0


def drive_spin(vehicle: Vehicle, wheel_spin: ArrayLike) -> np.ndarray:
    """Drive spin Omega_d = sum c_i Omega_i of the wheel spins (last axis FL..RR) [rad/s]."""
    return np.asarray(wheel_spin, dtype=float) @ drive_spin_weights(vehicle)


MIN_DRIVE_SPIN = 1e-3
"""Smallest drive spin the power limit divides by [rad/s] (a car at rest)."""


def drive_torque_limit(vehicle: Vehicle, drive_spin: ArrayLike) -> np.ndarray:
    """Total wheel torque the powertrain can deliver, min(T_max, P / Omega_d) [N m].

    The power limit acts at the real spin of the driven wheels, Omega_i = (1 + kappa_i) v_x,i /
    R_e,i, through the drive spin Omega_d (`drive_spin`): the power into the differentials,
    tau_Sigma Omega_d, never exceeds `max_power`. An open or locked differential passes all of it
    to the wheels, sum tau_i Omega_i = tau_Sigma Omega_d; a slipping LSD clutch dissipates
    Delta tau Delta Omega / 2 of it.
    """
    spin = np.maximum(np.asarray(drive_spin, dtype=float), MIN_DRIVE_SPIN)
    p = vehicle.powertrain
    return np.minimum(p.max_wheel_torque, p.max_power / spin)


def drive_torque_limit_slope(vehicle: Vehicle, drive_spin: ArrayLike) -> np.ndarray:
    """d(drive_torque_limit)/d(Omega_d): -P / Omega_d^2 where the power limit binds, else 0
    [N m s/rad]."""
    spin = np.maximum(np.asarray(drive_spin, dtype=float), MIN_DRIVE_SPIN)
    p = vehicle.powertrain
    power_bound = p.max_power / spin < p.max_wheel_torque
    return np.where(power_bound, -p.max_power / spin**2, 0.0)


def front_drive_share(vehicle: Vehicle) -> float:
    """Front share of drive torque by layout [-]."""
    layout = vehicle.powertrain.layout
    if layout == "FWD":
        return 1.0
    if layout == "RWD":
        return 0.0
    return vehicle.powertrain.awd_front_share


@dataclass(frozen=True)
class AxleTorques:
    drive_front: np.ndarray
    """Torque into the front differential, tau_Sigma [N m]."""
    drive_rear: np.ndarray
    """Torque into the rear differential [N m]."""
    brake: np.ndarray
    """Brake torque per wheel, negative (opposing forward spin), last axis FL..RR [N m]."""


def axle_torques(vehicle: Vehicle, throttle: ArrayLike, drive_spin: ArrayLike) -> AxleTorques:
    """Split the command u into differential input torques and wheel brake torques.

    Parameters
    ----------
    vehicle : The vehicle.
    throttle : Command u in [-1, 1] [-].
    drive_spin : Drive spin Omega_d of the wheels (`drive_spin`) [rad/s], for the power limit.
    """
    u = np.asarray(throttle, dtype=float)
    drive = np.maximum(u, 0.0) * drive_torque_limit(vehicle, drive_spin)
    # Closed throttle: the engine drags the driven wheels (overrun). Blended in over
    # u in [-OVERRUN_BLEND, 0] so the command-to-torque map stays continuous for Newton.
    # minimum(maximum()) is np.clip without its Python-level dispatch (every evaluation).
    blend = np.minimum(np.maximum(-u / OVERRUN_BLEND, 0.0), 1.0)
    overrun = vehicle.powertrain.engine_braking_torque * blend
    drive = drive - overrun
    share = front_drive_share(vehicle)
    return AxleTorques(
        drive_front=drive * share, drive_rear=drive * (1 - share), brake=brake_torques(vehicle, u)
    )


def brake_torques(vehicle: Vehicle, throttle: ArrayLike) -> np.ndarray:
    """Brake torque per wheel from the command u, negative, last axis FL..RR [N m]."""
    u = np.asarray(throttle, dtype=float)
    braking = np.maximum(-u, 0.0) * vehicle.brakes.max_torque
    # One product per wheel share: halving is exact, so b fb / 2 = b (fb / 2) to the bit; and
    # b (-s) = -(b s) to the bit, so the shares carry the sign.
    return braking[..., None] * _negative_brake_shares(vehicle.brakes.front_share)


@lru_cache(maxsize=64)
def _negative_brake_shares(fb: float) -> np.ndarray:
    """Minus each wheel's share of the brake torque, FL..RR [-] (read-only: it is shared)."""
    shares = -np.array([fb / 2, fb / 2, (1 - fb) / 2, (1 - fb) / 2])
    shares.flags.writeable = False
    return shares


def axle_torques_slope(
    vehicle: Vehicle, throttle: ArrayLike, drive_spin: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """d(tau_Sigma)/d(Omega_d) of the front and the rear differential [N m s/rad]."""
    u = np.asarray(throttle, dtype=float)
    total = np.maximum(u, 0.0) * drive_torque_limit_slope(vehicle, drive_spin)
    share = front_drive_share(vehicle)
    return total * share, total * (1.0 - share)


def locking_limit_slope(diff: Differential, axle_torque: ArrayLike) -> np.ndarray:
    """d(locking_limit)/d(tau_Sigma) [-] (zero for open and locked differentials)."""
    t = np.asarray(axle_torque, dtype=float)
    if diff.type != "lsd":
        return np.zeros_like(t)
    coast = (
        diff.ramp_coefficient
        if diff.coast_ramp_coefficient is None
        else diff.coast_ramp_coefficient
    )
    return np.where(t >= 0, diff.ramp_coefficient, -coast)


def locking_limit(diff: Differential, axle_torque: ArrayLike) -> np.ndarray:
    """Largest torque difference the LSD sustains locked, P_D + C_D |tau_Sigma| [N m].

    The ramp coefficient acts on drive, the coast ramp coefficient on overrun (tau_Sigma < 0).
    Open differentials have no locking torque; locked ones an infinite one.
    """
    t = np.asarray(axle_torque, dtype=float)
    if diff.type == "open":
        return np.zeros_like(t)
    if diff.type == "locked":
        return np.full_like(t, np.inf)
    coast = (
        diff.ramp_coefficient
        if diff.coast_ramp_coefficient is None
        else diff.coast_ramp_coefficient
    )
    ramp = np.where(t >= 0, diff.ramp_coefficient, coast)
    return diff.preload + ramp * np.abs(t)


def initial_state(diff: Differential | None) -> int:
    """First-stage differential state: open stays open; locked and LSD start locked (paper)."""
    if diff is None or diff.type == "open":
        return OPEN
    return LOCKED
