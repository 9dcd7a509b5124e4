"""Aerodynamic loads: downforce split by balance (or an aero map at the ride heights), drag."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.vehicle import Aero


@dataclass(frozen=True)
class AeroLoads:
    downforce_front: np.ndarray
    """Downforce on the front axle [N]."""
    downforce_rear: np.ndarray
    """Downforce on the rear axle [N]."""
    drag: np.ndarray
    """Drag along the velocity, a magnitude [N]."""
    out_of_range: np.ndarray
    """True where an aero-map lookup was clamped to the map's range."""


def dynamic_pressure(air_density: float, speed: ArrayLike) -> np.ndarray:
    """Dynamic pressure q = rho V^2 / 2 [Pa]."""
    v = np.asarray(speed, dtype=float)
    return 0.5 * air_density * v * v


def aero_loads(
    aero: Aero,
    speed: ArrayLike,
    ride_height_front: ArrayLike | None = None,
    ride_height_rear: ArrayLike | None = None,
) -> AeroLoads:
    """Downforce per axle and drag at speed.

    Parameters
    ----------
    aero : Aero coefficients.
    speed : Air speed V (no wind) [m/s].
    ride_height_front, ride_height_rear : Ride heights [m], used only with an aero map.
    """
    q = dynamic_pressure(aero.air_density, speed)
    if aero.map is not None and ride_height_front is not None and ride_height_rear is not None:
        cla, out1 = aero.map.downforce_area(ride_height_front, ride_height_rear)
        bal, out2 = aero.map.balance_front(ride_height_front, ride_height_rear)
        out = out1 | out2
        if aero.map.drag_area is not None:
            cda, out3 = aero.map.drag_area(ride_height_front, ride_height_rear)
            out = out | out3
        else:
            cda = np.full_like(cla, aero.drag_area)
    else:
        cla = np.full_like(q, aero.downforce_area)
        bal = np.full_like(q, aero.balance_front)
        cda = np.full_like(q, aero.drag_area)
        out = np.zeros(q.shape, dtype=bool)
    downforce = q * cla
    return AeroLoads(
        downforce_front=downforce * bal,
        downforce_rear=downforce * (1.0 - bal),
        drag=q * cda,
        out_of_range=np.broadcast_to(out, q.shape),
    )
