"""Pure-slip forces Fx0 (4.E9-4.E18) and Fy0 (4.E19-4.E30; MF 5.2 shifts from its manual).

Each section has its coefficient-only terms (`*_terms`, computed once per tyre, as 0-d arrays:
see `shape.constant`) and an evaluation over 1-D arrays that returns the force, the
intermediate quantities later sections read and, when asked, the partial derivatives with
respect to the load Fz [N], the slip kappa [-], alpha* [rad] and the inclination gamma [rad]
(see `cornerlab.tyre.mf.inputs`). The terms linear in dfz are evaluated together as the rows of
one array. Scaling factors are folded into the coefficients they multiply (the sample files'
factors are 1, so this changes no figure).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cornerlab.tyre.mf.coefficients import MagicFormulaCoefficients
from cornerlab.tyre.mf.inputs import Inputs, PressureFactors
from cornerlab.tyre.mf.shape import (
    ONE,
    ZERO,
    constant,
    sign,
    signed_eps,
    sine_shape,
    sine_shape_partials,
)


def rows(*values: float) -> np.ndarray:
    """A column of constants, one per row of a stacked evaluation."""
    return np.array(values, dtype=float)[:, None]


class LongitudinalTerms(NamedTuple):
    """Coefficient-only terms of Fx0 (0-d arrays)."""

    cx: np.ndarray
    """Shape factor C_x = PCX1 LCX (4.E11)."""
    load_constant: np.ndarray
    """Constant parts of the rows linear in dfz: mu_x, K_xk / Fz, S_Hx, S_Vx / Fz, E_x."""
    load_slope: np.ndarray
    """dfz slopes of those rows."""
    pdx3: np.ndarray
    pkx3: np.ndarray
    pex3: np.ndarray
    ex_positive: np.ndarray
    """(1 - PEX4) LEX: the E_x sign factor for kappa_x >= 0."""
    ex_negative: np.ndarray
    """(1 + PEX4) LEX."""
    # Derivatives with respect to Fz of the load-dependent parts [1/N].
    dmux_dfz: np.ndarray
    dkxk_dfz: np.ndarray
    dgrowth_dfz: np.ndarray
    dshx_dfz: np.ndarray
    dsvx_dfz: np.ndarray
    dex_dfz: np.ndarray
    dex2_dfz: np.ndarray
    minus_2pdx3: np.ndarray
    minus_cx: np.ndarray


def longitudinal_terms(c: MagicFormulaCoefficients) -> LongitudinalTerms:
    """Fx0's coefficient-only terms."""
    shx, svx = c.LHX, c.LVX * c.LMUX
    r = 1.0 / (c.LFZO * c.FNOMIN)  # d dfz / d Fz
    cx = c.PCX1 * c.LCX
    return LongitudinalTerms(
        cx=constant(cx),
        load_constant=rows(c.PDX1, c.PKX1, c.PHX1 * shx, c.PVX1 * svx, c.PEX1),
        load_slope=rows(c.PDX2, c.PKX2, c.PHX2 * shx, c.PVX2 * svx, c.PEX2),
        pdx3=constant(c.PDX3),
        pkx3=constant(c.PKX3),
        pex3=constant(c.PEX3),
        ex_positive=constant((1.0 - c.PEX4) * c.LEX),
        ex_negative=constant((1.0 + c.PEX4) * c.LEX),
        dmux_dfz=constant(c.PDX2 * r),
        dkxk_dfz=constant(c.PKX2 * r),
        dgrowth_dfz=constant(c.PKX3 * r),
        dshx_dfz=constant(c.PHX2 * shx * r),
        dsvx_dfz=constant(c.PVX2 * svx * r),
        dex_dfz=constant(c.PEX2 * r),
        dex2_dfz=constant(2.0 * c.PEX3 * r),
        minus_2pdx3=constant(-2.0 * c.PDX3),
        minus_cx=constant(-cx),
    )


class LongitudinalPartials(NamedTuple):
    """Partials of Fx0 [N/N, N, N/rad] and of K_xk [N/N] (no alpha dependence)."""

    fx0_fz: np.ndarray
    fx0_kappa: np.ndarray
    fx0_gamma: np.ndarray
    kxk_fz: np.ndarray


class PureLongitudinal(NamedTuple):
    """Fx0 and what later sections read."""

    fx0: np.ndarray
    """Pure longitudinal force [N]."""
    kxk: np.ndarray
    """Longitudinal slip stiffness K_xk [N] (4.E15)."""
    partials: LongitudinalPartials | None


def pure_longitudinal(
    terms: LongitudinalTerms, pf: PressureFactors, x: Inputs, derivatives: bool
) -> PureLongitudinal:
    """Fx0 [N] (4.E9-4.E18)."""
    t, fz, dfz, gamma = terms, x.fz, x.dfz, x.gamma
    mu_poly, kx_poly, shx, svx_poly, ex_poly = t.load_constant + t.load_slope * dfz
    camber = ONE - t.pdx3 * gamma * gamma
    mux_pressure = mu_poly * pf.mux
    mux = mux_pressure * camber  # (4.E13)
    dx = mux * fz  # (4.E12)
    growth = np.exp(t.pkx3 * dfz)
    kxk_pressure = fz * kx_poly * growth
    kxk = kxk_pressure * pf.kxk  # (4.E15)
    denominator = t.cx * dx + signed_eps(dx)
    bx = kxk / denominator  # (4.E16)
    svx = fz * svx_poly  # (4.E18)
    if x.smooth is not None:
        shx = shx * x.smooth
        svx = svx * x.smooth
    kappa_x = x.kappa + shx  # (4.E10)
    ex_sign = np.where(kappa_x >= ZERO, t.ex_positive, t.ex_negative)
    ex_free = (ex_poly + t.pex3 * dfz * dfz) * ex_sign
    ex = np.minimum(ex_free, ONE)  # (4.E14)
    if not derivatives:
        return PureLongitudinal(sine_shape(bx, t.cx, dx, ex, kappa_x) + svx, kxk, None)

    shape = sine_shape_partials(bx, t.cx, dx, ex, kappa_x)
    ddx_dfz = camber * t.dmux_dfz * pf.mux * fz + mux
    ddx_dgamma = mux_pressure * gamma * t.minus_2pdx3 * fz
    dkxk_dfz = (kx_poly + fz * t.dkxk_dfz) * growth * pf.kxk + kxk * t.dgrowth_dfz
    minus_bx_cx = bx * t.minus_cx
    dbx_dfz = (dkxk_dfz + minus_bx_cx * ddx_dfz) / denominator
    dbx_dgamma = minus_bx_cx * ddx_dgamma / denominator
    dsvx_dfz = svx_poly + fz * t.dsvx_dfz
    fx0_shift = shape.d_x * t.dshx_dfz
    if x.smooth is not None:
        fx0_shift = fx0_shift * x.smooth
        dsvx_dfz = dsvx_dfz * x.smooth
    dex_dfz = (t.dex_dfz + t.dex2_dfz * dfz) * ex_sign * (ex_free < ONE)
    fx0_fz = shape.d_d * ddx_dfz + shape.d_b * dbx_dfz + shape.d_e * dex_dfz + fx0_shift + dsvx_dfz
    fx0_gamma = shape.d_d * ddx_dgamma + shape.d_b * dbx_dgamma
    partials = LongitudinalPartials(fx0_fz, shape.d_x, fx0_gamma, dkxk_dfz)
    return PureLongitudinal(shape.value + svx, kxk, partials)


class LateralTerms(NamedTuple):
    """Coefficient-only terms of Fy0 (0-d arrays)."""

    mf52: bool
    """MF 5.2 camber shift (PHY3) instead of MF 6's Kyg0 form."""
    cy: np.ndarray
    """Shape factor C_y = PCY1 LCY (4.E21)."""
    fz0p: np.ndarray
    """Fz0' = LFZO FNOMIN [N] (4.E1)."""
    load_constant: np.ndarray
    """Constant parts of the rows linear in dfz: mu_y, S_Hy, S_Vy / Fz, S_Vyg / (Fz gamma*),
    K_yg0 / Fz, E_y."""
    load_slope: np.ndarray
    pky2: np.ndarray
    pky3: np.ndarray
    pky4: np.ndarray
    pky5: np.ndarray
    phy3: np.ndarray
    """PHY3 LKYC (MF 5.2)."""
    pdy3: np.ndarray
    pey3: np.ndarray
    pey4: np.ndarray
    pey5: np.ndarray
    # Derivatives with respect to Fz of the load-dependent parts [1/N] and other products.
    inverse_fz0p: np.ndarray
    dmuy_dfz: np.ndarray
    dshy_dfz: np.ndarray
    dsvy_dfz: np.ndarray
    dsvyg_dfz: np.ndarray
    dkyg0_dfz: np.ndarray
    dey_dfz: np.ndarray
    minus_pky3: np.ndarray
    minus_pdy3: np.ndarray
    minus_cy: np.ndarray


def lateral_terms(c: MagicFormulaCoefficients, mf52: bool) -> LateralTerms:
    """Fy0's coefficient-only terms."""
    svy, svyg = c.LVY * c.LMUY, c.LKYC * c.LMUY
    r = 1.0 / (c.LFZO * c.FNOMIN)
    cy = c.PCY1 * c.LCY
    return LateralTerms(
        mf52=mf52,
        cy=constant(cy),
        fz0p=constant(c.LFZO * c.FNOMIN),
        load_constant=rows(
            c.PDY1, c.PHY1 * c.LHY, c.PVY1 * svy, c.PVY3 * svyg, c.PKY6, c.PEY1 * c.LEY
        ),
        load_slope=rows(
            c.PDY2, c.PHY2 * c.LHY, c.PVY2 * svy, c.PVY4 * svyg, c.PKY7, c.PEY2 * c.LEY
        ),
        pky2=constant(c.PKY2),
        pky3=constant(c.PKY3),
        pky4=constant(c.PKY4),
        pky5=constant(c.PKY5),
        phy3=constant(c.PHY3 * c.LKYC),
        pdy3=constant(c.PDY3),
        pey3=constant(c.PEY3),
        pey4=constant(c.PEY4),
        pey5=constant(c.PEY5),
        inverse_fz0p=constant(r),
        dmuy_dfz=constant(c.PDY2 * r),
        dshy_dfz=constant(c.PHY2 * c.LHY * r),
        dsvy_dfz=constant(c.PVY2 * svy * r),
        dsvyg_dfz=constant(c.PVY4 * svyg * r),
        dkyg0_dfz=constant(c.PKY7 * r),
        dey_dfz=constant(c.PEY2 * c.LEY * r),
        minus_pky3=constant(-c.PKY3),
        minus_pdy3=constant(-c.PDY3),
        minus_cy=constant(-cy),
    )


class LateralPartials(NamedTuple):
    """Partials of Fy0 and of the intermediates the aligning moment reads (no kappa
    dependence): each `<q>_fz`, `<q>_alpha` (per alpha*), `<q>_gamma`."""

    fy0_fz: np.ndarray
    fy0_alpha: np.ndarray
    fy0_gamma: np.ndarray
    kya_fz: np.ndarray
    kya_gamma: np.ndarray
    shy_fz: np.ndarray
    shy_gamma: np.ndarray
    svy_fz: np.ndarray
    svy_gamma: np.ndarray
    by_fz: np.ndarray
    by_gamma: np.ndarray
    dy_fz: np.ndarray
    dy_gamma: np.ndarray
    shy_pure_fz: np.ndarray
    svy_pure_fz: np.ndarray
    muy_g0_fz: np.ndarray


class PureLateral(NamedTuple):
    """Fy0 and what later sections read."""

    fy0: np.ndarray
    """Pure lateral force [N]."""
    kya_p: np.ndarray
    """Cornering stiffness K_ya plus its signed epsilon [N/rad] (4.E39)."""
    shy: np.ndarray
    """Horizontal shift S_Hy [rad]."""
    shy_pure: np.ndarray
    """S_Hy without camber [rad]."""
    svy: np.ndarray
    """Vertical shift S_Vy [N]."""
    svy_pure: np.ndarray
    """S_Vy without camber [N]."""
    by: np.ndarray
    """Stiffness factor B_y [1/rad]."""
    muy_g0: np.ndarray
    """Friction coefficient mu_y at zero camber [-]."""
    dy: np.ndarray
    """Peak factor D_y = mu_y Fz [N]."""
    load_ratio: np.ndarray
    """Fz / Fz0' [-]."""
    partials: LateralPartials | None


def pure_lateral(
    terms: LateralTerms, pf: PressureFactors, x: Inputs, derivatives: bool
) -> PureLateral:
    """Fy0 [N] (4.E19-4.E30)."""
    t, fz, dfz, gs, gs2 = terms, x.fz, x.dfz, x.gamma_s, x.gamma_s2
    muy_poly, shy_pure, svy_poly, svyg_poly, kyg0_poly, ey_poly = (
        t.load_constant + t.load_slope * dfz
    )
    load_ratio = fz / t.fz0p
    kya_camber = pf.kya * (ONE - t.pky3 * np.abs(gs))
    kya_q = (t.pky2 + t.pky5 * gs2) * pf.kya_pky2
    kya_r = load_ratio / kya_q
    kya_angle = t.pky4 * np.arctan(kya_r)
    kya_sin = np.sin(kya_angle)
    kya = kya_camber * kya_sin  # (4.E25)
    kya_p = kya + signed_eps(kya)  # (4.E39)
    fz_svyg = fz * svyg_poly
    svyg = fz_svyg * gs  # (4.E28)
    if t.mf52:
        shy = shy_pure + t.phy3 * gs
    else:
        kyg0 = fz * kyg0_poly * pf.kyg0  # (4.E30)
        shy_camber = (kyg0 * gs - svyg) / kya_p
        shy = shy_pure + shy_camber  # (4.E27)
    svy_pure = fz * svy_poly
    svy = svy_pure + svyg  # (4.E29)
    if x.smooth is not None:
        shy = shy * x.smooth
        svy = svy * x.smooth
    alpha_y = x.alpha_s + shy  # (4.E20)
    muy_g0 = muy_poly * pf.muy
    muy_camber = ONE - t.pdy3 * gs2
    muy = muy_g0 * muy_camber  # (4.E23)
    dy = muy * fz  # (4.E22)
    sign_y = sign(alpha_y)
    ey_camber = ONE + t.pey5 * gs2 - (t.pey3 + t.pey4 * gs) * sign_y
    ey_free = ey_poly * ey_camber
    ey = np.minimum(ey_free, ONE)  # (4.E24)
    denominator = t.cy * dy + signed_eps(dy)
    by = kya / denominator  # (4.E26)
    if not derivatives:
        fy0 = sine_shape(by, t.cy, dy, ey, alpha_y) + svy
        return PureLateral(
            fy0, kya_p, shy, shy_pure, svy, svy_pure, by, muy_g0, dy, load_ratio, None
        )

    shape = sine_shape_partials(by, t.cy, dy, ey, alpha_y)
    dgs, dgs2 = x.dgamma_s, x.dgamma_s2
    # K_ya = pf.kya (1 - PKY3 |g|) sin(PKY4 atan(q)), q = (Fz / Fz0') / ((PKY2 + PKY5 g²) p).
    dkya_dq = kya_camber * t.pky4 * np.cos(kya_angle) / (ONE + kya_r * kya_r)
    dkya_dfz = dkya_dq * t.inverse_fz0p / kya_q
    dkya_dgamma = pf.kya * t.minus_pky3 * np.sign(gs) * kya_sin * dgs - (
        dkya_dq * kya_r / kya_q * t.pky5 * pf.kya_pky2 * dgs2
    )
    dsvyg_dfz = (svyg_poly + fz * t.dsvyg_dfz) * gs
    dsvyg_dgamma = fz_svyg * dgs
    if t.mf52:
        dshy_dfz = np.full(fz.shape, t.dshy_dfz)  # a third of np.broadcast_to's cost
        dshy_dgamma = t.phy3 * dgs
    else:
        dkyg0_dfz = (kyg0_poly + fz * t.dkyg0_dfz) * pf.kyg0
        dshy_dfz = (dkyg0_dfz * gs - dsvyg_dfz - shy_camber * dkya_dfz) / kya_p + t.dshy_dfz
        dshy_dgamma = (kyg0 * dgs - dsvyg_dgamma - shy_camber * dkya_dgamma) / kya_p
    dsvy_pure_dfz = svy_poly + fz * t.dsvy_dfz
    dsvy_dfz = dsvy_pure_dfz + dsvyg_dfz
    dsvy_dgamma = dsvyg_dgamma
    if x.smooth is not None:
        dshy_dfz = dshy_dfz * x.smooth
        dshy_dgamma = dshy_dgamma * x.smooth
        dsvy_dfz = dsvy_dfz * x.smooth
        dsvy_dgamma = dsvy_dgamma * x.smooth
    dmuy_g0_dfz = t.dmuy_dfz * pf.muy
    ddy_dfz = muy_camber * dmuy_g0_dfz * fz + muy
    ddy_dgamma = muy_g0 * t.minus_pdy3 * fz * dgs2
    ey_free_mask = ey_free < ONE
    dey_dfz = ey_camber * t.dey_dfz * ey_free_mask
    dey_dgamma = ey_poly * (t.pey5 * dgs2 - t.pey4 * sign_y * dgs) * ey_free_mask
    minus_by_cy = by * t.minus_cy
    dby_dfz = (dkya_dfz + minus_by_cy * ddy_dfz) / denominator
    dby_dgamma = (dkya_dgamma + minus_by_cy * ddy_dgamma) / denominator
    fy0_fz = (
        shape.d_d * ddy_dfz
        + shape.d_b * dby_dfz
        + shape.d_e * dey_dfz
        + shape.d_x * dshy_dfz
        + dsvy_dfz
    )
    fy0_gamma = (
        shape.d_d * ddy_dgamma
        + shape.d_b * dby_dgamma
        + shape.d_e * dey_dgamma
        + shape.d_x * dshy_dgamma
        + dsvy_dgamma
    )
    partials = LateralPartials(
        fy0_fz, shape.d_x, fy0_gamma, dkya_dfz, dkya_dgamma, dshy_dfz, dshy_dgamma,
        dsvy_dfz, dsvy_dgamma, dby_dfz, dby_dgamma, ddy_dfz, ddy_dgamma, t.dshy_dfz,
        dsvy_pure_dfz, dmuy_g0_dfz,
    )  # fmt: skip
    fy0 = shape.value + svy
    return PureLateral(
        fy0, kya_p, shy, shy_pure, svy, svy_pure, by, muy_g0, dy, load_ratio, partials
    )
