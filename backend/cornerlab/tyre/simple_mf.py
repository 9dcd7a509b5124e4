"""The simple Magic Formula tyre (SPEC §4 `simple_mf`).

Per direction the four-coefficient Magic Formula F = D sin(C atan(B s - E (B s - atan(B s))))
with a load-sensitive peak D = mu Fz and a slip stiffness proportional to the load; the two
directions are combined on the friction ellipse through a normalised combined slip.

Equations, with Fz0 the nominal load and dfz = (Fz - Fz0) / Fz0:

    mu_x(Fz) = mu_x0 max(1 + lambda dfz, 0.1)        (lambda = load_sensitivity; same for mu_y)
    D_x = mu_x(Fz) Fz,   K_x = C_kappa0 Fz / Fz0,    B_x = K_x / (C_x D_x)
    D_y = mu_y(Fz) Fz,   K_y = C_alpha0 Fz / Fz0,    B_y = K_y / (C_y D_y)
    alpha_eq = alpha + (C_gamma0 / C_alpha0) gamma   (camber as an equivalent slip angle)
    s_x = B_x kappa,  s_y = B_y alpha_eq,  rho = sqrt(s_x^2 + s_y^2)   (normalised slips)
    g(rho; C, E) = sin(C atan(rho - E (rho - atan(rho))))
    Fx = D_x g(rho; C_x, E_x) s_x / rho,   Fy = -D_y g(rho; C_y, E_y) s_y / rho

For pure slip (s_y = 0 or s_x = 0) this is the ordinary Magic Formula in that direction; at
small slip Fx -> K_x kappa and Fy -> -K_y alpha - C_gamma gamma Fz / Fz0. Because |g| <= 1,
(Fx / D_x)^2 + (Fy / D_y)^2 = g^2 <= 1: the resultant always stays inside the friction ellipse
with semi-axes D_x and D_y (a Kamm circle when mu_x = mu_y). The grip factor is floored at
0.1 so a strongly negative load sensitivity never makes the friction vanish or change sign.
Mz, My and Mx are zero (the vehicle's rolling-resistance coefficient applies).

Partials: with h(rho) = g(rho) / rho, Fx = D_x h_x(rho) s_x gives
dFx = dD_x h_x s_x + D_x (h_x'(rho) drho s_x + h_x ds_x), drho = (s_x ds_x + s_y ds_y) / rho,
h'(rho) = (g'(rho) - h(rho)) / rho (zero at rho = 0, where h is even), and likewise Fy. The load
enters D (dD/dFz = mu + Fz dmu/dFz) and B = K / (C D) ~ 1 / mu(Fz); past the grip floor dmu/dFz = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre._common import (
    broadcast_inputs,
    check_side,
    unloaded_derivatives_to_zero,
    unloaded_to_zero,
    zero_partials,
)
from cornerlab.tyre.base import Side, TyreDerivatives, TyreForces, TyrePartials

MIN_GRIP_FACTOR = 0.1
"""Floor of 1 + load_sensitivity * dfz [-]."""

# Below this normalised slip the ratio s/rho is replaced by its limit (the forces are zero
# there to machine precision anyway).
_TINY_SLIP = 1e-300


@dataclass(frozen=True)
class SimpleMagicFormulaTyre:
    """Simple Magic Formula tyre; see the module docstring for the equations."""

    nominal_load: float
    """Nominal load Fz0 [N]."""
    mu_x: float
    """Peak longitudinal friction coefficient at the nominal load [-]."""
    mu_y: float
    """Peak lateral friction coefficient at the nominal load [-]."""
    load_sensitivity: float
    """lambda in mu = mu0 (1 + lambda (Fz - Fz0) / Fz0) [-]; negative = grip falls with load."""
    cornering_stiffness: float
    """Cornering stiffness at the nominal load, positive magnitude [N/rad]."""
    longitudinal_stiffness: float
    """Longitudinal slip stiffness at the nominal load [N]."""
    camber_stiffness: float = 0.0
    """Camber stiffness at the nominal load [N/rad]; positive inclination gives negative Fy."""
    shape_factor_x: float = 1.65
    """Magic Formula C of Fx [-], in (0, 2)."""
    shape_factor_y: float = 1.3
    """Magic Formula C of Fy [-], in (0, 2)."""
    curvature_factor_x: float = 0.0
    """Magic Formula E of Fx [-], <= 1."""
    curvature_factor_y: float = 0.0
    """Magic Formula E of Fy [-], <= 1."""

    def __post_init__(self) -> None:
        checks: list[tuple[str, bool, str]] = [
            ("nominal_load", self.nominal_load > 0.0, "> 0 N"),
            ("mu_x", self.mu_x > 0.0, "> 0"),
            ("mu_y", self.mu_y > 0.0, "> 0"),
            ("load_sensitivity", -1.0 <= self.load_sensitivity <= 1.0, "in [-1, 1]"),
            ("cornering_stiffness", self.cornering_stiffness > 0.0, "> 0 N/rad"),
            ("longitudinal_stiffness", self.longitudinal_stiffness > 0.0, "> 0 N"),
            ("camber_stiffness", self.camber_stiffness >= 0.0, ">= 0 N/rad"),
            ("shape_factor_x", 0.0 < self.shape_factor_x < 2.0, "in (0, 2)"),
            ("shape_factor_y", 0.0 < self.shape_factor_y < 2.0, "in (0, 2)"),
            ("curvature_factor_x", self.curvature_factor_x <= 1.0, "<= 1"),
            ("curvature_factor_y", self.curvature_factor_y <= 1.0, "<= 1"),
        ]
        for name, ok, bound in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise ValueError(f"simple_mf tyre: {name} must be {bound} (got {value!r})")

    @property
    def has_rolling_resistance(self) -> bool:
        """False: the vehicle's rolling-resistance coefficient applies."""
        return False

    def friction(self, fz: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Peak friction coefficients (mu_x, mu_y) at load `fz` [N]."""
        dfz = (np.asarray(fz, dtype=float) - self.nominal_load) / self.nominal_load
        grip = np.maximum(1.0 + self.load_sensitivity * dfz, MIN_GRIP_FACTOR)
        return self.mu_x * grip, self.mu_y * grip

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
        """Elementwise forces (see `TyreModel.forces`); pressure and speed are ignored.

        The model is its own mirror image (Fy is odd in alpha and gamma together), so `side`
        changes nothing.
        """
        return self._evaluate(fz, kappa, alpha, gamma, side, derivatives=False)[0]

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
        forces, derivatives = self._evaluate(fz, kappa, alpha, gamma, side, derivatives=True)
        assert derivatives is not None
        return forces, derivatives

    def _evaluate(
        self,
        fz: ArrayLike,
        kappa: ArrayLike,
        alpha: ArrayLike,
        gamma: ArrayLike,
        side: Side,
        derivatives: bool,
    ) -> tuple[TyreForces, TyreDerivatives | None]:
        """Forces, and their partials when `derivatives` (see the module docstring)."""
        check_side(side)
        fz_a, kappa_a, alpha_a, gamma_a = broadcast_inputs(fz, kappa, alpha, gamma)
        loaded = fz_a > 0.0
        load = np.where(loaded, fz_a, 0.0)
        mux, muy = self.friction(load)
        fz0 = self.nominal_load
        cx, cy = self.shape_factor_x, self.shape_factor_y
        ex, ey = self.curvature_factor_x, self.curvature_factor_y
        # B = K / (C D) with K and D both proportional to Fz: no division by the load.
        bx = self.longitudinal_stiffness / (cx * mux * fz0)
        by = self.cornering_stiffness / (cy * muy * fz0)
        camber_ratio = self.camber_stiffness / self.cornering_stiffness
        alpha_eq = alpha_a + camber_ratio * gamma_a
        sx = bx * kappa_a
        sy = by * alpha_eq
        rho = np.hypot(sx, sy)
        safe_rho = np.maximum(rho, _TINY_SLIP)
        atan_rho = np.arctan(rho)
        wx = rho - ex * (rho - atan_rho)
        wy = rho - ey * (rho - atan_rho)
        gx = np.sin(cx * np.arctan(wx))
        gy = np.sin(cy * np.arctan(wy))
        # g(rho) / rho -> C as rho -> 0; use the limit where rho is exactly zero.
        moving = rho > 0.0
        hx = np.where(moving, gx / safe_rho, cx)
        hy = np.where(moving, gy / safe_rho, cy)
        fx = mux * load * hx * sx
        fy = -muy * load * hy * sy
        zeros = np.zeros_like(fx)
        forces = unloaded_to_zero(loaded, fx, fy, zeros, zeros, zeros)
        if not derivatives:
            return forces, None

        # d ln(mu) / dFz = -d ln(B) / dFz [1/N]; zero past the grip floor.
        free = 1.0 + self.load_sensitivity * (load - fz0) / fz0 > MIN_GRIP_FACTOR
        grip_slope = np.where(free, self.load_sensitivity / fz0, 0.0)  # d grip / dFz [1/N]
        relative_slope = grip_slope / (mux / self.mu_x)
        # g'(rho) = C cos(C atan w) / (1 + w²) (1 - E + E / (1 + rho²)); (h rho)' = g', so
        # h'(rho) / rho = (g' - h) / rho², finite at 0 (h is even); below 1e-100, where rho²
        # underflows, the terms it multiplies (of order rho²) are nil anyway.
        through = 1.0 / (1.0 + rho * rho)
        dgx = cx * np.cos(cx * np.arctan(wx)) / (1.0 + wx * wx) * (1.0 - ex + ex * through)
        dgy = cy * np.cos(cy * np.arctan(wy)) / (1.0 + wy * wy) * (1.0 - ey + ey * through)
        curving = rho > 1e-100
        rho2 = np.where(curving, rho * rho, 1.0)
        hx_curve = np.where(curving, (dgx - hx) / rho2, 0.0)  # h_x'(rho) / rho
        hy_curve = np.where(curving, (dgy - hy) / rho2, 0.0)
        dx_load = mux * load
        dy_load = muy * load
        # With ds_x = (-s_x dln(mu), B_x, 0, 0) and ds_y = (-s_y dln(mu), 0, B_y, B_y C_g / C_a)
        # per (Fz, kappa, alpha, gamma), and drho = -rho dln(mu) in Fz:
        fx_alpha = dx_load * hx_curve * sx * sy * by
        fy_alpha = -dy_load * by * (hy_curve * sy * sy + hy)
        fx_p = TyrePartials(
            (mux + load * self.mu_x * grip_slope) * hx * sx - dx_load * sx * relative_slope * dgx,
            dx_load * bx * (hx_curve * sx * sx + hx),
            fx_alpha,
            fx_alpha * camber_ratio,
        )
        fy_p = TyrePartials(
            -(muy + load * self.mu_y * grip_slope) * hy * sy + dy_load * sy * relative_slope * dgy,
            -dy_load * hy_curve * sx * sy * bx,
            fy_alpha,
            fy_alpha * camber_ratio,
        )
        shape = fx.shape
        d = TyreDerivatives(fx_p, fy_p, zero_partials(shape), zero_partials(shape))
        return forces, unloaded_derivatives_to_zero(loaded, d)
