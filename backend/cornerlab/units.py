"""Unit conversions at the public boundary (SPEC §2): degrees, km/h and millimetres.

The solver works in SI with angles in radians; setups, results and the command line carry
degrees, km/h and mm. Every conversion goes through these names, so a factor is written once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEG_PER_RAD = 180.0 / math.pi
"""Degrees per radian [deg/rad]."""
RAD_PER_DEG = math.pi / 180.0
"""Radians per degree [rad/deg]."""
KPH_PER_MPS = 3.6
"""km/h per m/s [(km/h)/(m/s)]."""
MPS_PER_KPH = 1.0 / 3.6
"""m/s per km/h [(m/s)/(km/h)]."""
MM_PER_M = 1000.0
"""Millimetres per metre [mm/m]."""
M_PER_MM = 1.0e-3
"""Metres per millimetre [m/mm]."""


def _scale(value: ArrayLike, factor: float) -> float | NDArray[np.float64]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value) * factor
    return np.asarray(value, dtype=float) * factor


def deg_to_rad(angle_deg: ArrayLike) -> float | NDArray[np.float64]:
    """Angle [deg] -> [rad]; a Python number stays a float, anything else becomes an array."""
    return _scale(angle_deg, RAD_PER_DEG)


def rad_to_deg(angle_rad: ArrayLike) -> float | NDArray[np.float64]:
    """Angle [rad] -> [deg]."""
    return _scale(angle_rad, DEG_PER_RAD)


def kph_to_mps(speed_kph: ArrayLike) -> float | NDArray[np.float64]:
    """Speed [km/h] -> [m/s] (a division by 3.6, bit for bit what results were made with)."""
    if isinstance(speed_kph, int | float) and not isinstance(speed_kph, bool):
        return float(speed_kph) / KPH_PER_MPS
    return np.asarray(speed_kph, dtype=float) / KPH_PER_MPS


def mps_to_kph(speed_mps: ArrayLike) -> float | NDArray[np.float64]:
    """Speed [m/s] -> [km/h]."""
    return _scale(speed_mps, KPH_PER_MPS)


def mm_to_m(length_mm: ArrayLike) -> float | NDArray[np.float64]:
    """Length [mm] -> [m]."""
    return _scale(length_mm, M_PER_MM)


def m_to_mm(length_m: ArrayLike) -> float | NDArray[np.float64]:
    """Length [m] -> [mm]."""
    return _scale(length_m, MM_PER_M)
