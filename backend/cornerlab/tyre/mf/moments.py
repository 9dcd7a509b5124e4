"""Moments: rolling resistance My (A48; MF-Tyre 5.2 manual), overturning Mx (TNO manual form)
and aligning Mz (4.E31-4.E49, combined 4.E71-4.E78 with Besselink et al. A54-A60), as MFeval.

Partial derivatives (with respect to the load [N], the slip [-], alpha* [rad] and the
inclination [rad], see `cornerlab.tyre.mf.inputs`) are given for My and Mz; Mx has none.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cornerlab.tyre.mf.coefficients import MagicFormulaCoefficients
from cornerlab.tyre.mf.combined_slip import Combined
from cornerlab.tyre.mf.inputs import Inputs, PressureFactors
from cornerlab.tyre.mf.pure_slip import PureLateral, PureLongitudinal
from cornerlab.tyre.mf.shape import (
    EPS,
    ONE,
    TWO,
    ZERO,
    constant,
    cos_atan,
    cosine_shape,
    cosine_shape_partials,
    sign,
    signed_eps,
    sine_shape,
    sine_shape_partials,
)

_HALF_PI = constant(0.5 * np.pi)
_TWO_OVER_PI = constant(2.0 / np.pi)


class MomentPartials(NamedTuple):
    """Partials of one moment [N m per unit of Fz, kappa, alpha*, gamma]."""

    fz: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    gamma: np.ndarray
    kappa_given: np.ndarray | None = None
    """d/d(kappa as given) of the locked-wheel fade, added after the chain rule (My only)."""


class RollingTerms(NamedTuple):
    """Coefficient-only terms of My (0-d arrays)."""

    mf52: bool
    fz0: np.ndarray
    """FNOMIN [N]."""
    fzmin: float
    """FZMIN [N] (My fades as Fz² / FZMIN below it)."""
    scale: np.ndarray
    """-R0 LMY (MF 5.2) or -R0 FNOMIN LMY (MF 6) [m] or [N m]."""
    qsy1: np.ndarray
    qsy2: np.ndarray
    qsy3: np.ndarray
    qsy4: np.ndarray
    qsy5: np.ndarray
    qsy6: np.ndarray
    qsy7: np.ndarray
    longvl: np.ndarray
    vxlow: np.ndarray
    minus_one_minus_vxlow: np.ndarray
    """-1 - VXLOW: where the locked-wheel fade ends."""
    two_over_fzmin: np.ndarray
    qsy2_over_fz0: np.ndarray
    qsy6_over_fz0: np.ndarray
    # Which terms the file has (Python bools: a comparison of 0-d arrays costs a ufunc call).
    has_qsy2: bool
    has_speed: bool
    """QSY3 or QSY4 non-zero."""
    has_camber: bool
    """QSY5 or QSY6 non-zero (MF 6's camber term of My)."""


def rolling_terms(c: MagicFormulaCoefficients, mf52: bool) -> RollingTerms:
    """My's coefficient-only terms."""
    r0 = c.UNLOADED_RADIUS
    return RollingTerms(
        mf52=mf52,
        fz0=constant(c.FNOMIN),
        fzmin=c.FZMIN,
        scale=constant(-r0 * c.LMY if mf52 else -r0 * c.FNOMIN * c.LMY),
        qsy1=constant(c.QSY1),
        qsy2=constant(c.QSY2),
        qsy3=constant(c.QSY3),
        qsy4=constant(c.QSY4),
        qsy5=constant(c.QSY5),
        qsy6=constant(c.QSY6),
        qsy7=constant(c.QSY7),
        longvl=constant(c.LONGVL),
        vxlow=constant(c.VXLOW),
        minus_one_minus_vxlow=constant(-1.0 - c.VXLOW),
        two_over_fzmin=constant(2.0 / c.FZMIN if c.FZMIN > 0.0 else 0.0),
        qsy2_over_fz0=constant(c.QSY2 / c.FNOMIN),
        qsy6_over_fz0=constant(c.QSY6 / c.FNOMIN),
        has_qsy2=c.QSY2 != 0.0,
        has_speed=c.QSY3 != 0.0 or c.QSY4 != 0.0,
        has_camber=c.QSY5 != 0.0 or c.QSY6 != 0.0,
    )


def rolling_resistance(
    terms: RollingTerms,
    pf: PressureFactors,
    x: Inputs,
    comb: Combined,
    derivatives: bool,
) -> tuple[np.ndarray, MomentPartials | None]:
    """Rolling resistance moment My [N m] (negative when rolling forward), with MFeval's
    low-load and locked-wheel handling."""
    t, fz, gamma = terms, x.fz, x.gamma
    dfz_my: np.ndarray = ONE
    if t.fzmin <= 0.0:
        fz_my = fz
    else:
        below = fz < t.fzmin
        fz_my = np.where(below, fz * fz / t.fzmin, fz)
        if derivatives:
            dfz_my = np.where(below, t.two_over_fzmin * fz, ONE)
    # Terms with a zero coefficient are skipped (adding the zero they give changes no value).
    base = t.qsy1
    if t.has_qsy2:
        base = base + t.qsy2 * comb.fx / t.fz0
    if t.has_speed:
        # |V / V0| = V / V0: the speed is >= 0 (checked by the caller).
        v_ratio = x.speed / t.longvl
        v_ratio2 = v_ratio * v_ratio
        base = base + t.qsy3 * v_ratio + t.qsy4 * (v_ratio2 * v_ratio2)
    if t.mf52:
        scaled_load = t.scale * fz_my
        my = scaled_load * base
    else:
        load_n = fz_my / t.fz0
        camber_base = base
        if t.has_camber:
            camber_base = base + (t.qsy5 + t.qsy6 * fz_my / t.fz0) * gamma * gamma
        load_power = load_n**t.qsy7
        my = t.scale * camber_base * load_power * pf.rolling

    partials: MomentPartials | None = None
    # One errstate for the partials' 1 / Fz and the fade's VXLOW / V (Fz = 0 and V = 0 give
    # inf there, handled after): entering it costs as much as a few numpy calls.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if derivatives:
            cp = comb.partials
            assert cp is not None
            if t.mf52:
                dmy_dfz = t.scale * dfz_my * base
                if dmy_dfz.shape != fz.shape:  # all three 0-d (np.full: a third of broadcast_to)
                    dmy_dfz = np.full(fz.shape, dmy_dfz)
                if t.has_qsy2:
                    factor = scaled_load * t.qsy2_over_fz0
                    partials = MomentPartials(
                        dmy_dfz + factor * cp.fx_fz,
                        factor * cp.fx_kappa,
                        factor * cp.fx_alpha,
                        factor * cp.fx_gamma,
                    )
                else:
                    zero = np.zeros(fz.shape)
                    partials = MomentPartials(dmy_dfz, zero, zero, zero)
            else:
                # My = s B(Fz, Fx, gamma) (Fz / Fz0)^QSY7 pressure factor.
                outer = t.scale * load_power * pf.rolling
                # d (Fz/Fz0)^QSY7 / dFz = QSY7 (Fz/Fz0)^QSY7 / Fz; Fz = 0 is zeroed by the caller.
                dmy_dfz = my * t.qsy7 / fz_my
                if t.has_camber:
                    dmy_dfz = dmy_dfz + outer * t.qsy6_over_fz0 * gamma * gamma
                    dmy_dgamma = outer * TWO * (t.qsy5 + t.qsy6 * fz_my / t.fz0) * gamma
                else:
                    # Without QSY5 and QSY6 the camber terms are exactly zero.
                    dmy_dgamma = np.zeros(fz.shape)
                if dfz_my is not ONE:
                    dmy_dfz = dmy_dfz * dfz_my
                if t.has_qsy2:
                    factor = outer * t.qsy2_over_fz0
                    partials = MomentPartials(
                        dmy_dfz + factor * cp.fx_fz,
                        factor * cp.fx_kappa,
                        factor * cp.fx_alpha,
                        dmy_dgamma + factor * cp.fx_gamma,
                    )
                else:
                    zero = np.zeros(fz.shape)
                    partials = MomentPartials(dmy_dfz, zero, zero, dmy_dgamma)

        # Near-locked or reversed spin (kappa <= VXLOW / Vx - 1, includes Vx = 0): MFeval fades My
        # to zero at kappa = -1 and reverses it beyond; skipped when no element is there.
        kappa = x.raw_kappa
        high = t.vxlow / x.speed - ONE
        special = kappa <= high
        if np.count_nonzero(special):
            low_limit = t.minus_one_minus_vxlow - high
            in_band = special & (kappa >= low_limit)
            reversed_ = kappa < low_limit
            standstill = np.asarray(x.speed == ZERO)
            angle = _HALF_PI * (kappa + ONE) / (high + ONE)
            reduction = np.sin(angle)
            my_full = my

            def fade(value: np.ndarray) -> np.ndarray:
                faded = np.where(in_band, value * reduction, np.where(reversed_, -value, value))
                return np.where(standstill, ZERO, faded)

            my = fade(my)
            if partials is not None:
                given = my_full * np.cos(angle) * (_HALF_PI / (high + ONE))
                partials = MomentPartials(
                    fade(partials.fz),
                    fade(partials.kappa),
                    fade(partials.alpha),
                    fade(partials.gamma),
                    np.where(in_band & ~standstill, given, ZERO),
                )
    return my, partials


class OverturningTerms(NamedTuple):
    """Coefficient-only terms of Mx (0-d arrays)."""

    has_camber_terms: bool
    """QSX12, QSX13 or QSX14 non-zero (a Python bool: tested once per call)."""
    fz0: np.ndarray
    fzmin: float
    r0_lmx: np.ndarray
    """R0 LMX [m]."""
    qsx1: np.ndarray
    """QSX1 LVMX."""
    qsx2: np.ndarray
    qsx3: np.ndarray
    qsx4: np.ndarray
    qsx5: np.ndarray
    qsx6: np.ndarray
    qsx7: np.ndarray
    qsx8: np.ndarray
    qsx9: np.ndarray
    qsx10: np.ndarray
    qsx11: np.ndarray
    qsx12: np.ndarray
    qsx13: np.ndarray
    qsx14: np.ndarray


def overturning_terms(c: MagicFormulaCoefficients) -> OverturningTerms:
    """Mx's coefficient-only terms."""
    q = [constant(getattr(c, f"QSX{i}")) for i in range(2, 15)]
    return OverturningTerms(
        c.QSX12 != 0.0 or c.QSX13 != 0.0 or c.QSX14 != 0.0,
        constant(c.FNOMIN), c.FZMIN, constant(c.UNLOADED_RADIUS * c.LMX),
        constant(c.QSX1 * c.LVMX), *q,
    )  # fmt: skip


def _square(x: np.ndarray) -> np.ndarray:
    return x * x  # numpy's x ** 2, bit for bit


def overturning_moment(
    terms: OverturningTerms, pf: PressureFactors, x: Inputs, fy: np.ndarray
) -> np.ndarray:
    """Overturning moment Mx [N m] (TNO manual form, as MFeval), from the lateral force [N]."""
    t, fz, gamma = terms, x.fz, x.gamma
    if t.fzmin <= 0.0:
        fz_mx = fz
    else:
        ratio = fz / t.fzmin
        fz_mx = np.where(fz < t.fzmin, fz * (ratio * ratio), fz)
    fy_n = fy / t.fz0
    mx = (
        t.r0_lmx
        * fz_mx
        * (
            t.qsx1
            - t.qsx2 * gamma * pf.overturning
            + t.qsx3 * fy_n
            + t.qsx4
            * np.cos(t.qsx5 * np.arctan(_square(t.qsx6 * fz_mx / t.fz0)))
            * np.sin(t.qsx7 * gamma + t.qsx8 * np.arctan(t.qsx9 * fy_n))
            + t.qsx10 * np.arctan(t.qsx11 * fz_mx / t.fz0) * gamma
        )
    )
    if t.has_camber_terms:
        abs_gamma = np.abs(gamma)
        mx = mx + t.r0_lmx * (
            fy * (t.qsx13 + t.qsx14 * abs_gamma) - fz_mx * t.qsx12 * gamma * abs_gamma
        )
    return mx


class AligningTerms(NamedTuple):
    """Coefficient-only terms of Mz (0-d arrays)."""

    mf52: bool
    fz0: np.ndarray
    """FNOMIN [N]."""
    fz0p: np.ndarray
    """Fz0' [N]."""
    load_constant: np.ndarray
    """Constant parts of the rows linear in dfz: S_Ht's QHZ2 dfz, its camber factor, B_t, D_t,
    E_t, D_r's three factors, s's camber factor, E_y at zero camber."""
    load_slope: np.ndarray
    qhz1: np.ndarray
    qbz3: np.ndarray
    """QBZ3 LKY / LMUY."""
    qbz4: np.ndarray
    qbz5: np.ndarray
    qcz1: np.ndarray
    qdz3: np.ndarray
    qdz4: np.ndarray
    trail_scale: np.ndarray
    """R0 / Fz0' LTR [m/N]."""
    qez3: np.ndarray
    qez4: np.ndarray
    qez5: np.ndarray
    br_constant: np.ndarray
    """QBZ9 LKY / LMUY."""
    qbz10: np.ndarray
    residual_scale: np.ndarray
    """R0 LMUY [m]."""
    cy: np.ndarray
    ssz1: np.ndarray
    ssz2: np.ndarray
    s_scale: np.ndarray
    """R0 LS [m]."""
    lfzo: np.ndarray
    pky4: np.ndarray
    ey0_positive: np.ndarray
    """1 - PEY3: E_y's sign factor at zero camber for alpha_y >= 0."""
    ey0_negative: np.ndarray
    """1 + PEY3."""
    # Derivatives with respect to Fz of the load-dependent rows [1/N] and other products.
    load_slope_fz: tuple[np.ndarray, ...]
    """load_slope / Fz0', one value per row."""
    dbt2_dfz: np.ndarray
    """2 QBZ3 LKY / LMUY / Fz0'."""
    det2_dfz: np.ndarray
    """2 QEZ3 / Fz0'."""
    ddt_dgamma2: np.ndarray
    """2 QDZ4."""
    qez5_two_over_pi: np.ndarray
    qbz10_cy: np.ndarray
    s_fy: np.ndarray
    """R0 LS SSZ2 / FNOMIN [m/N]."""
    s_dfz: np.ndarray
    """R0 LS SSZ4 / Fz0' [m/N]."""
    inverse_fz0p: np.ndarray
    minus_cy: np.ndarray


def aligning_terms(c: MagicFormulaCoefficients, mf52: bool) -> AligningTerms:
    """Mz's coefficient-only terms (scaling factors folded into the products they multiply)."""
    bt, dr = c.LKY / c.LMUY, c.LKZC
    fz0p = c.LFZO * c.FNOMIN
    r = 1.0 / fz0p
    slope = [
        c.QHZ2, c.QHZ4, c.QBZ2 * bt, c.QDZ2, c.QEZ2, c.QDZ7 * c.LRES, c.QDZ9 * dr,
        c.QDZ11 * dr, c.SSZ4, c.PEY2 * c.LEY,
    ]  # fmt: skip
    constant_part = [
        0.0, c.QHZ3, c.QBZ1 * bt, c.QDZ1, c.QEZ1, c.QDZ6 * c.LRES, c.QDZ8 * dr, c.QDZ10 * dr,
        c.SSZ3, c.PEY1 * c.LEY,
    ]  # fmt: skip
    s_scale = c.UNLOADED_RADIUS * c.LS
    return AligningTerms(
        mf52=mf52,
        fz0=constant(c.FNOMIN),
        fz0p=constant(fz0p),
        load_constant=np.array(constant_part)[:, None],
        load_slope=np.array(slope)[:, None],
        qhz1=constant(c.QHZ1),
        qbz3=constant(c.QBZ3 * bt),
        qbz4=constant(c.QBZ4),
        qbz5=constant(c.QBZ5),
        qcz1=constant(c.QCZ1),
        qdz3=constant(c.QDZ3),
        qdz4=constant(c.QDZ4),
        trail_scale=constant(c.UNLOADED_RADIUS / fz0p * c.LTR),
        qez3=constant(c.QEZ3),
        qez4=constant(c.QEZ4),
        qez5=constant(c.QEZ5),
        br_constant=constant(c.QBZ9 * c.LKY / c.LMUY),
        qbz10=constant(c.QBZ10),
        residual_scale=constant(c.UNLOADED_RADIUS * c.LMUY),
        cy=constant(c.PCY1 * c.LCY),
        ssz1=constant(c.SSZ1),
        ssz2=constant(c.SSZ2),
        s_scale=constant(s_scale),
        lfzo=constant(c.LFZO),
        pky4=constant(c.PKY4),
        ey0_positive=constant(1.0 - c.PEY3),
        ey0_negative=constant(1.0 + c.PEY3),
        load_slope_fz=tuple(constant(value * r) for value in slope),
        dbt2_dfz=constant(2.0 * c.QBZ3 * bt * r),
        det2_dfz=constant(2.0 * c.QEZ3 * r),
        ddt_dgamma2=constant(2.0 * c.QDZ4),
        qez5_two_over_pi=constant(c.QEZ5 * (2.0 / np.pi)),
        qbz10_cy=constant(c.QBZ10 * c.PCY1 * c.LCY),
        s_fy=constant(s_scale * c.SSZ2 / c.FNOMIN),
        s_dfz=constant(s_scale * c.SSZ4 * r),
        inverse_fz0p=constant(r),
        minus_cy=constant(-c.PCY1 * c.LCY),
    )


def _equivalent_angle(
    tan: np.ndarray, slip_term: np.ndarray, angle: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(alpha_eq, d alpha_eq / d angle, d alpha_eq / d slip_term) of
    alpha_eq = atan(sqrt(tan²(angle) + slip_term)) sign(angle) (A54, A55), tan = tan(angle)."""
    tan2 = tan * tan
    root = np.sqrt(tan2 + slip_term)
    angle_sign = sign(angle)
    value = np.arctan(root) * angle_sign
    # d/droot atan(root) = 1 / (1 + root²); droot = (tan (1 + tan²) dangle + dslip / 2) / root.
    # Where root = 0 (angle = 0 and no slip term) alpha_eq = angle locally: slope 1 in angle.
    at_zero = root == ZERO
    k = angle_sign / ((ONE + root * root) * (root + at_zero))
    return value, k * tan * (ONE + tan2) + at_zero, k * _HALF


_HALF = constant(0.5)


def aligning_moment(
    terms: AligningTerms,
    pf: PressureFactors,
    x: Inputs,
    lon: PureLongitudinal,
    lat: PureLateral,
    comb: Combined,
    derivatives: bool,
) -> tuple[np.ndarray, MomentPartials | None]:
    """Aligning moment Mz [N m] under combined slip (4.E31-4.E49, 4.E71-4.E78, A54-A60)."""
    t, fz, dfz, fz_mz = terms, x.fz, x.dfz, x.fz_mz
    alpha_s, gamma, gs, kappa, speed = x.alpha_s, x.gamma, x.gamma_s, x.kappa, x.speed
    sht_load, sht_camber, bt_poly, dt_poly, et_poly, dr6, dr8, dr10, s_camber, ey0_poly = (
        t.load_constant + t.load_slope * dfz
    )
    tan_alpha = alpha_s if x.alpha_star else np.tan(x.alpha)
    # Vc = hypot(V, V tan(alpha)) = V sqrt(1 + tan²) for V >= 0; the root is reused by the
    # partials.
    tan_root = np.sqrt(ONE + tan_alpha * tan_alpha)
    vc = speed * tan_root
    # cos(alpha') of (4.E6); V / (Vc + eps) lies in [0, 1) for V >= 0, so MFeval's clip to
    # [-1, 1] never acts.
    cos_alpha_p = speed / (vc + EPS)
    svy_kya = lat.svy / lat.kya_p
    alpha_r = alpha_s + lat.shy + svy_kya  # (4.E37, 4.E38)
    alpha_t = alpha_s + t.qhz1 + sht_load + sht_camber * gs  # (4.E34)
    abs_gamma = np.abs(gamma)
    bt_camber = ONE + t.qbz4 * gamma + t.qbz5 * abs_gamma
    bt_load = bt_poly + t.qbz3 * dfz * dfz
    bt = bt_load * bt_camber  # (A58)
    ct = t.qcz1
    dt_pressure = dt_poly * pf.trail
    dt_camber = ONE + t.qdz3 * gamma + t.qdz4 * gamma * gamma
    dt_load = dt_pressure * dt_camber * fz_mz
    dt = dt_load * t.trail_scale  # (A60)
    et_load = et_poly + t.qez3 * dfz * dfz
    et_y = bt * ct * alpha_t
    et_atan = np.arctan(et_y)
    et_camber_factor = (t.qez4 + t.qez5 * gs) * _TWO_OVER_PI
    et_camber = ONE + et_camber_factor * et_atan
    et_free = et_load * et_camber
    et = np.minimum(et_free, ONE)  # (4.E44)
    br = t.br_constant + t.qbz10 * lat.by * t.cy  # (4.E45)
    abs_gs = np.abs(gs)
    dr_inner = dr6 + (dr8 * pf.residual_torque + dr10 * abs_gs) * gs
    dr_load = fz_mz * t.residual_scale * dr_inner
    cos_alpha_s = np.cos(alpha_s)
    dr = dr_load * cos_alpha_s  # (4.E47)
    kxk_kya = lon.kxk / lat.kya_p
    kxk_kya2 = kxk_kya * kxk_kya
    slip_term = kxk_kya2 * kappa * kappa
    tan_r, tan_t = np.tan(alpha_r), np.tan(alpha_t)
    if derivatives:
        alpha_r_eq, ar_angle, ar_slip = _equivalent_angle(tan_r, slip_term, alpha_r)
        alpha_t_eq, at_angle, at_slip = _equivalent_angle(tan_t, slip_term, alpha_t)
    else:
        alpha_r_eq = np.arctan(np.sqrt(tan_r * tan_r + slip_term)) * sign(alpha_r)  # (A54)
        alpha_t_eq = np.arctan(np.sqrt(tan_t * tan_t + slip_term)) * sign(alpha_t)  # (A55)
    fy = comb.fy
    s = t.s_scale * (t.ssz1 + t.ssz2 * (fy / t.fz0) + s_camber * gamma)  # (A56)
    mzr_z = br * alpha_r_eq
    mzr_cos = cos_atan(mzr_z)
    mzr = dr * mzr_cos  # (4.E75), Cr = 1
    # MFeval scales the trail by LFZO to match the TNO solver.
    if derivatives:
        trail_shape = cosine_shape_partials(bt, ct, et, alpha_t_eq)
        trail_cos = trail_shape.value
    else:
        trail_cos = cosine_shape(bt, ct, et, alpha_t_eq)
    trail_base = dt * trail_cos
    trail = trail_base * cos_alpha_p * t.lfzo
    if x.smooth is not None:
        trail = trail * x.smooth
        mzr = mzr * x.smooth
    if t.mf52:
        force = fy - comb.svyk
    else:
        # Fy' of (4.E74): Fy0 at zero camber, weighted by Gyk.
        kya0_r = lat.load_ratio / pf.kya0_pky2
        kya0_angle = t.pky4 * np.arctan(kya0_r)
        kya0 = pf.kya * np.sin(kya0_angle)
        alpha_y0 = alpha_s + lat.shy_pure
        dy0 = lat.muy_g0 * fz
        ey0_sign = np.where(alpha_y0 >= ZERO, t.ey0_positive, t.ey0_negative)
        ey0_free = ey0_poly * ey0_sign
        ey0 = np.minimum(ey0_free, ONE)
        by0_den = t.cy * dy0 + signed_eps(dy0)
        by0 = kya0 / by0_den
        if derivatives:
            fy0_shape = sine_shape_partials(by0, t.cy, dy0, ey0, alpha_y0)
            fy0_g0 = fy0_shape.value + lat.svy_pure
        else:
            fy0_g0 = sine_shape(by0, t.cy, dy0, ey0, alpha_y0) + lat.svy_pure
        force = comb.gyk * fy0_g0
    mz = -trail * force + mzr + s * comb.fx
    if not derivatives:
        return mz, None

    lon_p, lat_p, comb_p = lon.partials, lat.partials, comb.partials
    assert lon_p is not None and lat_p is not None and comb_p is not None
    slope = t.load_slope_fz
    dgs, dfz_mz = x.dgamma_s, x.dfz_mz
    # cos(alpha') = V / (hypot(V, V tan) + eps): d/dtan = -cos(alpha')² tan / sqrt(1 + tan²).
    dcos_alpha_p = (-cos_alpha_p * cos_alpha_p * tan_alpha / tan_root) * x.dtan_alpha
    # alpha_r and alpha_t (both of slope 1 in alpha*).
    ar_fz = lat_p.shy_fz + (lat_p.svy_fz - svy_kya * lat_p.kya_fz) / lat.kya_p
    ar_gamma = lat_p.shy_gamma + (lat_p.svy_gamma - svy_kya * lat_p.kya_gamma) / lat.kya_p
    at_fz = slope[0] + slope[1] * gs
    at_gamma = sht_camber * dgs
    # B_t, D_t, E_t, B_r, D_r.
    bt_fz = (slope[2] + t.dbt2_dfz * dfz) * bt_camber
    bt_gamma = bt_load * (t.qbz4 + t.qbz5 * np.sign(gamma))
    dt_fz = (slope[3] * pf.trail * dt_camber * fz_mz + dt_pressure * dt_camber * dfz_mz) * (
        t.trail_scale
    )
    dt_gamma = dt_pressure * (t.qdz3 + t.ddt_dgamma2 * gamma) * fz_mz * t.trail_scale
    et_mask = et_free < ONE
    et_slope = et_load * et_camber_factor * ct / (ONE + et_y * et_y)
    et_fz = (
        (slope[4] + t.det2_dfz * dfz) * et_camber + et_slope * (bt_fz * alpha_t + bt * at_fz)
    ) * et_mask
    et_alpha = et_slope * bt * et_mask
    et_gamma = (
        et_load * t.qez5_two_over_pi * dgs * et_atan
        + et_slope * (bt_gamma * alpha_t + bt * at_gamma)
    ) * et_mask
    br_fz = t.qbz10_cy * lat_p.by_fz
    br_gamma = t.qbz10_cy * lat_p.by_gamma
    dr_inner_fz = slope[5] + (slope[6] * pf.residual_torque + slope[7] * abs_gs) * gs
    dr_fz = (dfz_mz * dr_inner + fz_mz * dr_inner_fz) * t.residual_scale * cos_alpha_s
    dr_inner_gamma = (dr8 * pf.residual_torque + TWO * dr10 * abs_gs) * dgs
    dr_gamma = fz_mz * t.residual_scale * dr_inner_gamma * cos_alpha_s
    dr_alpha = -dr_load * np.sin(alpha_s)
    # (K_xk / K_ya)² kappa² and the equivalent angles.
    kxk_kya_fz = (lon_p.kxk_fz - kxk_kya * lat_p.kya_fz) / lat.kya_p
    kxk_kya_gamma = -kxk_kya * lat_p.kya_gamma / lat.kya_p
    two_ratio_kappa2 = TWO * kxk_kya * kappa * kappa
    st_fz = two_ratio_kappa2 * kxk_kya_fz
    st_kappa = TWO * kxk_kya2 * kappa
    st_gamma = two_ratio_kappa2 * kxk_kya_gamma
    areq_fz = ar_angle * ar_fz + ar_slip * st_fz
    areq_kappa = ar_slip * st_kappa
    areq_gamma = ar_angle * ar_gamma + ar_slip * st_gamma
    ateq_fz = at_angle * at_fz + at_slip * st_fz
    ateq_kappa = at_slip * st_kappa
    ateq_gamma = at_angle * at_gamma + at_slip * st_gamma
    # s (A56).
    s_fz = t.s_fy * comb_p.fy_fz + t.s_dfz * gamma
    s_kappa = t.s_fy * comb_p.fy_kappa
    s_alpha = t.s_fy * comb_p.fy_alpha
    s_gamma = t.s_fy * comb_p.fy_gamma + t.s_scale * s_camber
    # Mzr = D_r cos(atan(B_r alpha_r,eq)): d cos(atan z) = -z cos³(atan z) dz.
    mzr_dz = -dr * mzr_z * mzr_cos * mzr_cos * mzr_cos
    mzr_br = mzr_dz * br
    mzr_fz = dr_fz * mzr_cos + mzr_dz * br_fz * alpha_r_eq + mzr_br * areq_fz
    mzr_kappa = mzr_br * areq_kappa
    mzr_alpha = dr_alpha * mzr_cos + mzr_br * ar_angle
    mzr_gamma = dr_gamma * mzr_cos + mzr_dz * br_gamma * alpha_r_eq + mzr_br * areq_gamma
    # t = D_t G(B_t, C_t, E_t, alpha_t,eq) cos(alpha') LFZO.
    tw_bt = trail_shape.d_u * alpha_t_eq
    tw_x = trail_shape.d_u * bt
    tw_e = trail_shape.d_e
    trail_factor = cos_alpha_p * t.lfzo
    dt_w = dt * trail_factor
    trail_fz = dt_fz * trail_cos * trail_factor + dt_w * (
        tw_bt * bt_fz + tw_x * ateq_fz + tw_e * et_fz
    )
    trail_kappa = dt_w * tw_x * ateq_kappa
    trail_alpha = dt_w * (tw_x * at_angle + tw_e * et_alpha) + trail_base * dcos_alpha_p * t.lfzo
    trail_gamma = dt_gamma * trail_cos * trail_factor + dt_w * (
        tw_bt * bt_gamma + tw_x * ateq_gamma + tw_e * et_gamma
    )
    if x.smooth is not None:
        trail_fz, trail_kappa = trail_fz * x.smooth, trail_kappa * x.smooth
        trail_alpha, trail_gamma = trail_alpha * x.smooth, trail_gamma * x.smooth
        mzr_fz, mzr_kappa = mzr_fz * x.smooth, mzr_kappa * x.smooth
        mzr_alpha, mzr_gamma = mzr_alpha * x.smooth, mzr_gamma * x.smooth
    # The force the trail multiplies.
    if t.mf52:
        force_fz = comb_p.fy_fz - comb_p.svyk_fz
        force_kappa = comb_p.fy_kappa - comb_p.svyk_kappa
        force_alpha = comb_p.fy_alpha - comb_p.svyk_alpha
        force_gamma = comb_p.fy_gamma - comb_p.svyk_gamma
    else:
        # Fy0 at zero camber depends on the load and the slip angle only.
        kya0_fz = (
            pf.kya * np.cos(kya0_angle) * t.pky4 / (ONE + kya0_r * kya0_r) * t.inverse_fz0p
        ) / pf.kya0_pky2
        dy0_fz = lat_p.muy_g0_fz * fz + lat.muy_g0
        ey0_fz = slope[9] * ey0_sign * (ey0_free < ONE)
        by0_fz = (kya0_fz + by0 * t.minus_cy * dy0_fz) / by0_den
        fy0_g0_fz = (
            fy0_shape.d_d * dy0_fz
            + fy0_shape.d_b * by0_fz
            + fy0_shape.d_e * ey0_fz
            + fy0_shape.d_x * lat_p.shy_pure_fz
            + lat_p.svy_pure_fz
        )
        gyk = comb.gyk
        force_fz = comb_p.gyk_fz * fy0_g0 + gyk * fy0_g0_fz
        force_kappa = comb_p.gyk_kappa * fy0_g0
        force_alpha = comb_p.gyk_alpha * fy0_g0 + gyk * fy0_shape.d_x
        force_gamma = comb_p.gyk_gamma * fy0_g0
    fx = comb.fx
    partials = MomentPartials(
        mzr_fz - trail_fz * force - trail * force_fz + s_fz * fx + s * comb_p.fx_fz,
        mzr_kappa - trail_kappa * force - trail * force_kappa + s_kappa * fx + s * comb_p.fx_kappa,
        mzr_alpha - trail_alpha * force - trail * force_alpha + s_alpha * fx + s * comb_p.fx_alpha,
        mzr_gamma - trail_gamma * force - trail * force_gamma + s_gamma * fx + s * comb_p.fx_gamma,
    )
    return mz, partials
