"""Powertrain, brakes and differentials: wheel torques from the throttle/brake command u.

u in [-1, 1] is the paper's u_TB: u >= 0 drives with u T_avail(V) through the differentials,
u < 0 brakes with -u times the maximum brake torque split by the front share, and the
differentials carry the engine's overrun torque (if the setup gives one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.vehicle import Differential, Vehicle

OPEN, LOCKED, SLIP_POSITIVE, SLIP_NEGATIVE = 0, 1, 2, 3
"""Differential states: torques equal; spins equal; clutch slipping with tau_L - tau_R = +limit;
or = -limit."""


OVERRUN_BLEND = 0.05
"""Share of the brake command over which engine braking fades in [-]."""


def available_drive_torque(vehicle: Vehicle, speed: ArrayLike) -> np.ndarray:
    """Total wheel torque the powertrain can deliver, min(T_max, P R_0 / V) [N m].

    The power limit uses the wheel spin of a free-rolling unloaded wheel, V / R_0.
    """
    v = np.maximum(np.asarray(speed, dtype=float), 1e-3)
    p = vehicle.powertrain
    return np.minimum(p.max_wheel_torque, p.max_power * vehicle.tyres.unloaded_radius / v)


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


def axle_torques(vehicle: Vehicle, throttle: ArrayLike, speed: ArrayLike) -> AxleTorques:
    """Split the command u into differential input torques and wheel brake torques."""
    u = np.asarray(throttle, dtype=float)
    drive = np.maximum(u, 0.0) * available_drive_torque(vehicle, speed)
    # Closed throttle: the engine drags the driven wheels (overrun). Blended in over
    # u in [-OVERRUN_BLEND, 0] so the command-to-torque map stays continuous for Newton.
    overrun = vehicle.powertrain.engine_braking_torque * np.clip(-u / OVERRUN_BLEND, 0.0, 1.0)
    drive = drive - overrun
    share = front_drive_share(vehicle)
    braking = np.maximum(-u, 0.0) * vehicle.brakes.max_torque
    fb = vehicle.brakes.front_share
    brake = -np.stack(
        [braking * fb / 2, braking * fb / 2, braking * (1 - fb) / 2, braking * (1 - fb) / 2],
        axis=-1,
    )
    return AxleTorques(drive_front=drive * share, drive_rear=drive * (1 - share), brake=brake)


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
