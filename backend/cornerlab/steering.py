"""Steering: road-wheel angles from the mean front angle (Ackermann) and static toe."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def ackermann_angles(
    mean_steer: ArrayLike, wheelbase: float, track: float, ackermann_percent: float
) -> tuple[np.ndarray, np.ndarray]:
    """Left and right road-wheel steer angles with a share of Ackermann geometry.

    The pair keeps the mean equal to `mean_steer`; the inner wheel turns more by
    ``p/2 * (delta_in - delta_out)`` of full Ackermann, delta = atan(L / (R -+ t/2)) with
    R = L / tan(mean_steer).

    Parameters
    ----------
    mean_steer : Mean front road-wheel angle delta, positive to the left [rad].
    wheelbase : Wheelbase L [m].
    track : Front track t [m].
    ackermann_percent : 0 = parallel, 100 = full Ackermann [%].

    Returns
    -------
    (left, right) road-wheel angles [rad].
    """
    delta = np.asarray(mean_steer, dtype=float)
    tan_d = np.tan(delta)
    half = 0.5 * track * tan_d
    # Both atan terms carry the sign of delta; their difference is >= 0 for either turn
    # direction, so the left wheel always gets +spread and the right wheel -spread.
    spread = (
        0.5
        * (ackermann_percent / 100.0)
        * (
            np.arctan(wheelbase * tan_d / (wheelbase - half))
            - np.arctan(wheelbase * tan_d / (wheelbase + half))
        )
    )
    return delta + spread, delta - spread


def toe_angles(toe_in: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Steer-angle contributions of toe-in for the (left, right) wheels [rad].

    Toe-in points both wheels toward the centreline: the left wheel turns right (negative),
    the right wheel turns left (positive).
    """
    toe = np.asarray(toe_in, dtype=float)
    return -toe, toe
