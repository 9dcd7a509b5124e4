"""Inputs of the Magic Formula equations (MFeval's parse-inputs and basic-variables step).

Use-mode limit checks and the low-speed reduction, the normalised load and pressure increments
dfz and dpi (4.E2a, 4.E2b), alpha* and gamma* (4.E3, 4.E4), and the pressure factors, which
depend on the coefficients and the pressure only: computed once per tyre for its inflation
pressure, per call only when a pressure is given.

The equations' partial derivatives are taken with respect to the effective load, slip and
inclination and with respect to alpha*; `Inputs.chain_*` carry the derivatives of those with
respect to the values the caller gave (1 when absent), applied once to the final partials.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cornerlab.tyre.mf.coefficients import MagicFormulaCoefficients, UseMode
from cornerlab.tyre.mf.shape import ONE, TWO, constant


class PressureFactors(NamedTuple):
    """The pressure-dependent factors of the equations [-]: 0-d arrays for one pressure,
    1-D arrays for one pressure per element.

    Where a scaling factor multiplies the same product it is folded in here (the files' scaling
    factors are 1, so this changes no figure of the reference data).
    """

    mux: np.ndarray
    """(1 + PPX3 dpi + PPX4 dpi²) LMUX (4.E13)."""
    kxk: np.ndarray
    """(1 + PPX1 dpi + PPX2 dpi²) LKX (4.E15)."""
    kya: np.ndarray
    """PKY1 Fz0' (1 + PPY1 dpi) LKY (4.E25)."""
    kya_pky2: np.ndarray
    """1 + PPY2 dpi (4.E25)."""
    kyg0: np.ndarray
    """(1 + PPY5 dpi) LKYC (4.E30)."""
    muy: np.ndarray
    """(1 + PPY3 dpi + PPY4 dpi²) LMUY (4.E23)."""
    kya0_pky2: np.ndarray
    """PKY2 (1 + PPY2 dpi)."""
    trail: np.ndarray
    """1 - PPZ1 dpi (4.E42)."""
    residual_torque: np.ndarray
    """1 + PPZ2 dpi (4.E47)."""
    overturning: np.ndarray
    """1 + PPMX1 dpi (Mx)."""
    rolling: np.ndarray
    """(p / NOMPRES)^QSY8 (A48)."""


def pressure_factors(
    c: MagicFormulaCoefficients, pressure: np.ndarray | float, mode: UseMode
) -> PressureFactors:
    """The pressure factors at `pressure` [Pa] (clamped to PRESMIN..PRESMAX in limit modes),
    from dpi = (p - NOMPRES) / NOMPRES (4.E2b)."""
    p = np.asarray(pressure, dtype=float)
    if mode.limits:
        p = np.clip(p, c.PRESMIN, c.PRESMAX)
    dpi = (p - c.NOMPRES) / c.NOMPRES
    fz0p = c.LFZO * c.FNOMIN
    factors = (
        (1.0 + c.PPX3 * dpi + c.PPX4 * dpi * dpi) * c.LMUX,
        (1.0 + c.PPX1 * dpi + c.PPX2 * dpi * dpi) * c.LKX,
        c.PKY1 * fz0p * (1.0 + c.PPY1 * dpi) * c.LKY,
        1.0 + c.PPY2 * dpi,
        (1.0 + c.PPY5 * dpi) * c.LKYC,
        (1.0 + c.PPY3 * dpi + c.PPY4 * dpi * dpi) * c.LMUY,
        c.PKY2 * (1.0 + c.PPY2 * dpi),
        1.0 - c.PPZ1 * dpi,
        1.0 + c.PPZ2 * dpi,
        1.0 + c.PPMX1 * dpi,
        (p / c.NOMPRES) ** c.QSY8,
    )
    # One pressure: 0-d arrays (numpy scalars are slower operands, see `shape.constant`).
    return PressureFactors(*(np.asarray(value, dtype=float) for value in factors))


class Inputs(NamedTuple):
    """The inputs the equations read, as 1-D arrays (speed a float or such an array)."""

    alpha_star: bool
    """True when alpha* = tan(alpha) and gamma* = sin(gamma) (use-mode tens digit 2)."""
    fz: np.ndarray
    """Vertical load [N] (clamped to [0, FZMAX] in limit modes)."""
    kappa: np.ndarray
    """Longitudinal slip [-] (low-speed reduced and clamped in limit modes)."""
    alpha: np.ndarray
    """Slip angle [rad] (low-speed reduced and clamped in limit modes)."""
    gamma: np.ndarray
    """Inclination angle [rad] (clamped in limit modes)."""
    raw_kappa: np.ndarray
    """Longitudinal slip as given [-] (My's locked-wheel fade reads it)."""
    speed: np.ndarray
    """Forward speed [m/s] (0-d for one speed)."""
    dfz: np.ndarray
    """Normalised load increment (Fz - Fz0') / Fz0' (4.E2a)."""
    alpha_s: np.ndarray
    """alpha* [rad]: tan(alpha) or alpha (4.E3)."""
    gamma_s: np.ndarray
    """gamma* [rad]: sin(gamma) or gamma (4.E4)."""
    gamma_s2: np.ndarray
    """gamma*² [rad²]."""
    fz_mz: np.ndarray
    """Load in the aligning moment [N]: Fz, raised to FZMIN in limit modes."""
    smooth: np.ndarray | None
    """Low-speed fade of the shifts and of Mz [-] (limit modes below VXLOW), else None."""
    dgamma_s: np.ndarray
    """dgamma*/dgamma [-]."""
    dgamma_s2: np.ndarray
    """d(gamma*²)/dgamma [rad]."""
    dtan_alpha: np.ndarray
    """d tan(alpha)/d alpha* [1/rad] (1 when alpha* = tan(alpha))."""
    dfz_mz: np.ndarray
    """d fz_mz / d fz [-]."""
    chain_fz: np.ndarray | None
    """d fz / d(given Fz) [-], None when 1."""
    chain_kappa: np.ndarray | None
    """d kappa / d(given kappa) [-], None when 1."""
    chain_alpha: np.ndarray | None
    """d alpha* / d(given alpha) [-], None when 1."""
    chain_gamma: np.ndarray | None
    """d gamma / d(given gamma) [-], None when 1."""


def _inside(x: np.ndarray, low: float, high: float) -> np.ndarray:
    """1.0 where `x` lies in [low, high] (np.clip passes it through), else 0.0."""
    return ((x >= low) & (x <= high)).astype(float)


def prepare_inputs(
    c: MagicFormulaCoefficients,
    mode: UseMode,
    fz: np.ndarray,
    kappa: np.ndarray,
    alpha: np.ndarray,
    gamma: np.ndarray,
    speed: np.ndarray,
    derivatives: bool,
) -> Inputs:
    """Inputs of the equations from 1-D load [N] (>= 0), slip [-], slip angle [rad],
    inclination [rad] and speed [m/s] (>= 0; 0-d or 1-D)."""
    raw_kappa = kappa
    smooth: np.ndarray | None = None
    fz_mz = fz
    dfz_mz: np.ndarray = ONE
    chain_fz = chain_kappa = chain_gamma = chain_alpha_limit = None
    if mode.limits:
        # Low-speed reduction below VXLOW, then saturation to the file's ranges (MFeval 1xx).
        low = np.asarray(speed <= c.VXLOW)
        chain_kappa_speed: np.ndarray | float = 1.0
        if low.any():
            ratio = speed / c.VXLOW
            kappa = np.where(low, kappa * ratio, kappa)
            smooth = np.where(low, 1.0 - 0.5 * (1.0 + np.cos(np.pi * ratio)), 1.0)
            chain_kappa_speed = np.where(low, ratio, 1.0)
        tan_alpha = np.tan(alpha)
        speed_sum = speed + np.abs(tan_alpha * speed)
        slow = speed_sum < c.VXLOW
        if derivatives:
            # d/dalpha of alpha (V + |tan(alpha) V|) / VXLOW.
            growth = np.sign(tan_alpha * speed) * speed * (1.0 + tan_alpha * tan_alpha)
            reduced = np.where(slow, (speed_sum + alpha * growth) / c.VXLOW, 1.0)
        alpha = np.where(slow, alpha * speed_sum / c.VXLOW, alpha)
        if derivatives:
            chain_alpha_limit = reduced * _inside(alpha, c.ALPMIN, c.ALPMAX)
            chain_gamma = _inside(gamma, c.CAMMIN, c.CAMMAX)
            chain_fz = _inside(fz, 0.0, c.FZMAX)
            chain_kappa = chain_kappa_speed * _inside(kappa, c.KPUMIN, c.KPUMAX)
        alpha = np.clip(alpha, c.ALPMIN, c.ALPMAX)
        gamma = np.clip(gamma, c.CAMMIN, c.CAMMAX)
        fz = np.clip(fz, 0.0, c.FZMAX)
        kappa = np.clip(kappa, c.KPUMIN, c.KPUMAX)
        fz_mz = np.maximum(fz, c.FZMIN)
        if derivatives:
            dfz_mz = (fz >= c.FZMIN).astype(float)

    fz0p = constant(c.LFZO * c.FNOMIN)  # (4.E1)
    dfz = (fz - fz0p) / fz0p  # (4.E2a)
    dgamma_s: np.ndarray = ONE
    dtan_alpha: np.ndarray = ONE
    chain_alpha = chain_alpha_limit
    if mode.alpha_star:
        alpha_s = np.tan(alpha)  # (4.E3), forward speed
        gamma_s = np.sin(gamma)  # (4.E4)
        if derivatives:
            dgamma_s = np.cos(gamma)
            chain_alpha = ONE + alpha_s * alpha_s
            if chain_alpha_limit is not None:
                chain_alpha = chain_alpha * chain_alpha_limit
    else:
        alpha_s = alpha
        gamma_s = gamma
        if derivatives:
            tan_alpha = np.tan(alpha)
            dtan_alpha = ONE + tan_alpha * tan_alpha
    gamma_s2 = gamma_s * gamma_s
    dgamma_s2 = TWO * gamma_s * dgamma_s if derivatives else ONE
    return Inputs(
        mode.alpha_star, fz, kappa, alpha, gamma, raw_kappa, speed, dfz, alpha_s, gamma_s,
        gamma_s2, fz_mz, smooth, dgamma_s, dgamma_s2, dtan_alpha, dfz_mz, chain_fz, chain_kappa,
        chain_alpha, chain_gamma,
    )  # fmt: skip
