"""The small interface every tyre model implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

Side = Literal["left", "right"]


@dataclass(frozen=True)
class TyreForces:
    """Forces and moments at the contact centre in ISO-W (TYDEX-W) wheel axes.

    Every array has the broadcast shape of the inputs.
    """

    fx: np.ndarray
    """Longitudinal force [N]."""
    fy: np.ndarray
    """Lateral force [N]."""
    mz: np.ndarray
    """Aligning moment [N m] (zeros when not requested)."""
    my: np.ndarray
    """Rolling resistance moment [N m] (negative when rolling forward, ISO)."""
    mx: np.ndarray
    """Overturning moment [N m] (zeros when the model has none or it was not requested)."""


@runtime_checkable
class TyreModel(Protocol):
    """A steady-state tyre: forces from load, slips, inclination, pressure and speed."""

    @property
    def has_rolling_resistance(self) -> bool:
        """True when the model computes My itself (else the vehicle's coefficient is used)."""
        ...

    def forces(
        self,
        fz: ArrayLike,
        kappa: ArrayLike,
        alpha: ArrayLike,
        gamma: ArrayLike,
        *,
        pressure: ArrayLike | None = None,
        speed: ArrayLike | None = None,
        side: Side = "left",
        moments: bool = True,
    ) -> TyreForces:
        """Elementwise tyre forces.

        Parameters
        ----------
        fz : Vertical load [N] (>= 0; zero load gives zero forces).
        kappa : Practical longitudinal slip [-], positive when driving.
        alpha : Slip angle [rad], ISO-W (positive alpha gives negative Fy for PKY1 < 0).
        gamma : Inclination angle [rad], ISO-W.
        pressure : Inflation pressure [Pa]; None = the model's nominal pressure.
        speed : Longitudinal speed of the contact centre [m/s]; None = the model's reference.
        side : Wheel side; a model described for the other side is mirrored
            (Fy(a, k, g) -> -Fy(-a, k, -g), Mz and Mx likewise, Fx and My unchanged).
        moments : False skips Mz and Mx (zeros), for solver iterations; My is always computed.
        """
        ...
