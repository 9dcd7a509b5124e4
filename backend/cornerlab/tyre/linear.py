"""The linear tyre (SPEC §4 `linear`): no load dependence, no saturation; for checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre._common import broadcast_inputs, check_side, unloaded_to_zero, zero_partials
from cornerlab.tyre.base import Side, TyreDerivatives, TyreForces, TyrePartials


@dataclass(frozen=True)
class LinearTyre:
    """Fx = C_kappa kappa, Fy = -C_alpha alpha - C_gamma gamma (ISO-W), Mz = My = Mx = 0.

    The model is its own mirror image (Fy is odd in alpha and gamma together), so `side`
    changes nothing. Fz <= 0 (a lifted wheel) gives zero forces. Its partials are the
    stiffnesses (dFx/dkappa = C_kappa, dFy/dalpha = -C_alpha, dFy/dgamma = -C_gamma) on a loaded
    wheel and zero on a lifted one.
    """

    cornering_stiffness: float
    """Cornering stiffness C_alpha, a positive magnitude [N/rad]."""
    longitudinal_stiffness: float
    """Longitudinal slip stiffness C_kappa [N] (force per unit slip)."""
    camber_stiffness: float = 0.0
    """Camber stiffness C_gamma [N/rad]; positive inclination gives negative Fy."""

    def __post_init__(self) -> None:
        for name in ("cornering_stiffness", "longitudinal_stiffness"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"linear tyre: {name} must be > 0 (got {value!r})")
        if not (math.isfinite(self.camber_stiffness) and self.camber_stiffness >= 0.0):
            raise ValueError(
                f"linear tyre: camber_stiffness must be >= 0 (got {self.camber_stiffness!r})"
            )

    @property
    def has_rolling_resistance(self) -> bool:
        """False: the vehicle's rolling-resistance coefficient applies."""
        return False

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
        """Elementwise forces (see `TyreModel.forces`); pressure and speed are ignored."""
        check_side(side)
        fz_a, kappa_a, alpha_a, gamma_a = broadcast_inputs(fz, kappa, alpha, gamma)
        fx = self.longitudinal_stiffness * kappa_a
        fy = -self.cornering_stiffness * alpha_a - self.camber_stiffness * gamma_a
        zeros = np.zeros_like(fx)
        return unloaded_to_zero(fz_a > 0.0, fx, fy, zeros, zeros, zeros)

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
        """`forces` and its partials (see `TyreModel.forces_and_derivatives`)."""
        forces = self.forces(fz, kappa, alpha, gamma, side=side, moments=moments)
        fz_a = np.broadcast_to(np.asarray(fz, dtype=float), forces.fx.shape)
        load = (fz_a > 0.0).astype(float)
        shape = load.shape
        fx = TyrePartials(np.zeros(shape), self.longitudinal_stiffness * load, np.zeros(shape),
                          np.zeros(shape))  # fmt: skip
        fy = TyrePartials(np.zeros(shape), np.zeros(shape), -self.cornering_stiffness * load,
                          -self.camber_stiffness * load)  # fmt: skip
        return forces, TyreDerivatives(fx, fy, zero_partials(shape), zero_partials(shape))
