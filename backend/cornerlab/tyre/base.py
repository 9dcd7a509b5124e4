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


@dataclass(frozen=True)
class TyrePartials:
    """Partial derivatives of one force or moment Q with respect to the four inputs of
    `TyreModel.forces`, each array in the broadcast shape of the inputs."""

    fz: np.ndarray
    """dQ/dFz [Q/N] (e.g. [N/N] for a force)."""
    kappa: np.ndarray
    """dQ/dkappa [Q] (per unit slip)."""
    alpha: np.ndarray
    """dQ/dalpha [Q/rad]."""
    gamma: np.ndarray
    """dQ/dgamma [Q/rad]."""


@dataclass(frozen=True)
class TyreDerivatives:
    """Partial derivatives of the forces and moments of one `forces_and_derivatives` call.

    Read `derivatives.fy.alpha` as dFy/dalpha [N/rad]. Speed and pressure are parameters, not
    variables: there are no partials with respect to them. Mx has none (the solver never needs
    them).
    """

    fx: TyrePartials
    """Partials of Fx [N/N, N, N/rad, N/rad]."""
    fy: TyrePartials
    """Partials of Fy [N/N, N, N/rad, N/rad]."""
    my: TyrePartials
    """Partials of My [N m/N, N m, N m/rad, N m/rad] (zeros when the model has no My)."""
    mz: TyrePartials
    """Partials of Mz [N m/N, N m, N m/rad, N m/rad] (zeros when moments=False, like Mz)."""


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

    def forces_and_derivatives(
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
    ) -> tuple[TyreForces, TyreDerivatives]:
        """`forces` and its analytic partial derivatives, computed in the same pass.

        The forces are those `forces` returns with the same arguments, bit for bit. The partials
        are those of exactly these functions of (Fz, kappa, alpha, gamma):

        - they include the mirroring for `side`: with Fy_R(a, k, g) = -Fy_L(-a, k, -g),
          dFy_R/dalpha = +dFy_L/dalpha at (-a, k, -g) and dFy_R/dkappa = -dFy_L/dkappa; Fx and
          My keep their kappa and Fz partials and change the sign of their alpha and gamma ones;
        - an input clamped by the model (MF use-mode limit checks, FZMAX, the low-speed
          reduction) contributes through the clamped function: zero past a clamp;
        - a lifted wheel (Fz <= 0) has all partials zero;
        - at a kink (a sign switch such as sign(alpha_y), |gamma|, E capped at 1) the partial is
          that of the branch the value is computed on; there a central difference straddles two
          branches.

        A solver that evaluates a right wheel through the left model with negated alpha and
        gamma and negates Fy and Mz (as `VehicleModel._tyres` does) applies the same rule itself:
        d(-Fy(-a, k, -g))/da = dFy/dalpha(-a, k, -g), d/dk and d/dFz change sign.
        """
        ...
