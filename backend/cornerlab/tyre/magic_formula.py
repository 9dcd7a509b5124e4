"""Pacejka Magic Formula 5.2 / 6.1 / 6.2 from a TNO/Adams `.tir` property file (SPEC §4).

Steady-state pure and combined slip Fx, Fy, Mz, rolling resistance My and overturning Mx, with
load, camber and inflation-pressure dependence and every scaling factor, after Pacejka (2012)
"Tyre and Vehicle Dynamics", 3rd ed., Section 4.3.2 and Appendix 3, in the variant implemented by
MFeval (Marco Furlan Tassara) and its Julia port MFeval.jl, against which it is validated
(`tests/tyre/test_tyre_reference.py`, figures in `docs/tyres.md`). Turn slip and transient
terms are not modelled (steady state). MF 6.2 differs from 6.1 only in the loaded and effective
rolling radius and contact-patch equations, none of which enter these steady-state forces, so
both use the same equations here. Axes are ISO-W (TYDEX-W), as in the `.tir` files.

Use modes follow MFeval's `useMode` digits (see `UseMode`); the default 221 is the mode of the
reference outputs: no limit checks or low-speed reduction, alpha* = tan(alpha), gamma* =
sin(gamma), combined slip, no turn slip.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre._common import check_side, unloaded_to_zero
from cornerlab.tyre.base import Side, TyreForces
from cornerlab.tyre.tir import TirError, TirFile, parse_tir, read_tir_text, sha256_of_text

DEFAULT_USE_MODE = 221
"""MFeval useMode used when none is given (the mode of the validation data)."""

# Pacejka's small number (4.E6a): protects the B-factor and Kya denominators.
_EPS = 1e-6

# FITTYP values read as MF 5.2 (PAC2002 / MF-Tyre 5.x), MF 6.1 and MF 6.2.
_FITTYP_52 = frozenset({5, 6, 21, 52})
_FITTYP_61 = frozenset({61})
_FITTYP_62 = frozenset({62})

# Coefficients a file must define (named in the error when absent); the rest default to 0,
# scaling factors to 1, PKY4 to 2 (the fixed value of older MF versions), RCX1/RCY1 to 1.
_REQUIRED = (
    "PCX1", "PDX1", "PKX1",
    "PCY1", "PDY1", "PKY1", "PKY2",
    "QBZ1", "QCZ1", "QDZ1",
)  # fmt: skip
_DEFAULTS_NOT_ZERO = {"PKY4": 2.0, "RCX1": 1.0, "RCY1": 1.0}

# Pressure terms: when any is non-zero the file must give NOMPRES.
_PRESSURE_TERMS = (
    "PPX1", "PPX2", "PPX3", "PPX4", "PPY1", "PPY2", "PPY3", "PPY4", "PPY5",
    "PPZ1", "PPZ2", "PPMX1", "QSY8",
)  # fmt: skip

# TNO scaling factors of terms this steady-state model does not have (rejected as overrides so
# that nobody expects them to change the forces).
_NO_STEADY_STATE_EFFECT = frozenset(
    {"LSGKP", "LSGAL", "LCZ", "LMP", "LGYR", "LMUV", "LGAX", "LTRZ", "LSGGA"}
)

# MF 5.2 camber scaling names and the MF 6 factor each stands for.
_MF52_ALIASES = {"LGAY": "LKYC", "LGAZ": "LKZC"}

_SI_UNITS = {
    "LENGTH": {"meter", "metre", "m"},
    "FORCE": {"newton", "n"},
    "ANGLE": {"radian", "radians", "rad"},
    "MASS": {"kg", "kilogram"},
    "TIME": {"second", "seconds", "s", "sec"},
    "PRESSURE": {"pascal", "pa"},
}


@dataclass(frozen=True)
class UseMode:
    """MFeval's three-digit `useMode`, decoded.

    Hundreds digit: 1 = limit checks (inputs clamped to the file's FZMAX, KPUMIN..KPUMAX,
    ALPMIN..ALPMAX, CAMMIN..CAMMAX, PRESMIN..PRESMAX ranges; FZMIN floor for Mz; low-speed
    reduction below VXLOW), 2 = none. Tens digit: 1 = alpha and gamma used as given,
    2 = alpha* = tan(alpha), gamma* = sin(gamma). Units digit: 1 = no turn slip (2, turn slip,
    is not supported: steady state).
    """

    code: int
    limits: bool
    alpha_star: bool

    @classmethod
    def from_code(cls, code: int) -> UseMode:
        """Decode `code` (111, 121, 211 or 221); ValueError naming the digit otherwise."""
        if isinstance(code, bool) or not isinstance(code, int | np.integer):
            raise ValueError(f"use_mode must be a three-digit integer such as 221 (got {code!r})")
        code = int(code)
        hundreds, tens, units = code // 100, (code // 10) % 10, code % 10
        if not 111 <= code <= 222 or hundreds not in (1, 2) or tens not in (1, 2):
            raise ValueError(f"use_mode must have digits 1 or 2, e.g. 221 (got {code})")
        if units == 2:
            raise ValueError(
                f"use_mode {code}: turn slip (units digit 2) is not supported; use {code - 1}"
            )
        if units != 1:
            raise ValueError(f"use_mode must have digits 1 or 2, e.g. 221 (got {code})")
        return cls(code=code, limits=hundreds == 1, alpha_star=tens == 2)


@dataclass(frozen=True)
class MagicFormulaCoefficients:
    """The coefficients the equations read, extracted once from a `.tir` file (names as in
    the file; scaling overrides applied)."""

    FNOMIN: float
    """Nominal load Fz0 [N]."""
    UNLOADED_RADIUS: float
    """Unloaded radius R0 [m]."""
    LONGVL: float
    """Reference speed V0 [m/s]."""
    VXLOW: float
    """Low-speed threshold [m/s] (limit-check modes)."""
    NOMPRES: float
    """Nominal pressure [Pa] (1 when the file has no pressure terms)."""
    FZMIN: float
    FZMAX: float
    KPUMIN: float
    KPUMAX: float
    ALPMIN: float
    ALPMAX: float
    CAMMIN: float
    CAMMAX: float
    PRESMIN: float
    PRESMAX: float
    # Scaling factors (1 when absent).
    LFZO: float
    LCX: float
    LMUX: float
    LEX: float
    LKX: float
    LHX: float
    LVX: float
    LCY: float
    LMUY: float
    LEY: float
    LKY: float
    LKYC: float
    LKZC: float
    LHY: float
    LVY: float
    LTR: float
    LRES: float
    LXAL: float
    LYKA: float
    LVYKA: float
    LS: float
    LMX: float
    LVMX: float
    LMY: float
    # Longitudinal force.
    PCX1: float
    PDX1: float
    PDX2: float
    PDX3: float
    PEX1: float
    PEX2: float
    PEX3: float
    PEX4: float
    PKX1: float
    PKX2: float
    PKX3: float
    PHX1: float
    PHX2: float
    PVX1: float
    PVX2: float
    PPX1: float
    PPX2: float
    PPX3: float
    PPX4: float
    RBX1: float
    RBX2: float
    RBX3: float
    RCX1: float
    REX1: float
    REX2: float
    RHX1: float
    # Overturning moment.
    QSX1: float
    QSX2: float
    QSX3: float
    QSX4: float
    QSX5: float
    QSX6: float
    QSX7: float
    QSX8: float
    QSX9: float
    QSX10: float
    QSX11: float
    QSX12: float
    QSX13: float
    QSX14: float
    PPMX1: float
    # Lateral force.
    PCY1: float
    PDY1: float
    PDY2: float
    PDY3: float
    PEY1: float
    PEY2: float
    PEY3: float
    PEY4: float
    PEY5: float
    PKY1: float
    PKY2: float
    PKY3: float
    PKY4: float
    PKY5: float
    PKY6: float
    PKY7: float
    PHY1: float
    PHY2: float
    PHY3: float
    PVY1: float
    PVY2: float
    PVY3: float
    PVY4: float
    PPY1: float
    PPY2: float
    PPY3: float
    PPY4: float
    PPY5: float
    RBY1: float
    RBY2: float
    RBY3: float
    RBY4: float
    RCY1: float
    REY1: float
    REY2: float
    RHY1: float
    RHY2: float
    RVY1: float
    RVY2: float
    RVY3: float
    RVY4: float
    RVY5: float
    RVY6: float
    # Rolling resistance moment.
    QSY1: float
    QSY2: float
    QSY3: float
    QSY4: float
    QSY5: float
    QSY6: float
    QSY7: float
    QSY8: float
    # Aligning moment.
    QBZ1: float
    QBZ2: float
    QBZ3: float
    QBZ4: float
    QBZ5: float
    QBZ9: float
    QBZ10: float
    QCZ1: float
    QDZ1: float
    QDZ2: float
    QDZ3: float
    QDZ4: float
    QDZ6: float
    QDZ7: float
    QDZ8: float
    QDZ9: float
    QDZ10: float
    QDZ11: float
    QEZ1: float
    QEZ2: float
    QEZ3: float
    QEZ4: float
    QEZ5: float
    QHZ1: float
    QHZ2: float
    QHZ3: float
    QHZ4: float
    PPZ1: float
    PPZ2: float
    SSZ1: float
    SSZ2: float
    SSZ3: float
    SSZ4: float


_COEFFICIENT_NAMES = tuple(f.name for f in fields(MagicFormulaCoefficients))
_SCALING_NAMES = frozenset(n for n in _COEFFICIENT_NAMES if n.startswith("L") and n != "LONGVL")
_LIMIT_DEFAULTS = {
    "FZMIN": 0.0,
    "FZMAX": np.inf,
    "KPUMIN": -np.inf,
    "KPUMAX": np.inf,
    "ALPMIN": -np.inf,
    "ALPMAX": np.inf,
    "CAMMIN": -np.inf,
    "CAMMAX": np.inf,
    "PRESMIN": 0.0,
    "PRESMAX": np.inf,
}


def formula_version(tir: TirFile) -> tuple[int, str]:
    """(FITTYP, "5.2" | "6.1" | "6.2") of a property file.

    FITTYP 5, 6, 21 and 52 are read as MF 5.2; a file without FITTYP whose
    PROPERTY_FILE_FORMAT is PAC2002 (or MF_05) is MF 5.2 with FITTYP reported as 6.
    """
    if "FITTYP" in tir:
        value = tir.number("FITTYP")
        line = tir.line_of("FITTYP")
        if value != int(value):
            raise TirError(f"{tir.source}:{line}: FITTYP must be an integer (got {value:g})")
        fittyp = int(value)
        if fittyp in _FITTYP_52:
            return fittyp, "5.2"
        if fittyp in _FITTYP_61:
            return fittyp, "6.1"
        if fittyp in _FITTYP_62:
            return fittyp, "6.2"
        raise TirError(
            f"{tir.source}:{line}: FITTYP {fittyp} is not supported (5, 6, 21, 52, 61 or 62)"
        )
    file_format = (tir.string("PROPERTY_FILE_FORMAT") or "").upper()
    if file_format in {"PAC2002", "MF_05", "MF05"}:
        return 6, "5.2"
    raise TirError(
        f"{tir.source}: no FITTYP and PROPERTY_FILE_FORMAT is {file_format or 'absent'!s}; "
        "cannot tell the Magic Formula version"
    )


def _check_units(tir: TirFile) -> None:
    section = tir.sections.get("UNITS", {})
    for key, value in section.items():
        allowed = _SI_UNITS.get(key)
        if allowed is not None and str(value).lower() not in allowed:
            line = tir.line_numbers.get(("UNITS", key))
            raise TirError(
                f"{tir.source}:{line}: unit {key} = {value!r} is not supported; "
                f"only SI files are read ({sorted(allowed)[0]})"
            )


def extract_coefficients(
    tir: TirFile, scaling: Mapping[str, float] | None = None
) -> MagicFormulaCoefficients:
    """Coefficients of `tir` with `scaling` overrides applied.

    Raises
    ------
    TirError : a required coefficient is missing or not a number (named, with its line).
    ValueError : an override names an unknown scaling factor or is not finite.
    """
    _check_units(tir)
    version = formula_version(tir)[1]
    for name in ("FNOMIN", "UNLOADED_RADIUS", *_REQUIRED):
        if name not in tir:
            raise TirError(f"{tir.source}: missing {name}, needed by the MF {version} equations")
    defaults: dict[str, float] = {**_LIMIT_DEFAULTS, "LONGVL": 16.7, "VXLOW": 1.0, "NOMPRES": 1.0}
    values: dict[str, float] = {}
    for name in _COEFFICIENT_NAMES:
        if name in _SCALING_NAMES:
            # MF 5.2 files name the camber scaling factors LGAY / LGAZ.
            alias = next((a for a, target in _MF52_ALIASES.items() if target == name), None)
            if name not in tir and alias is not None and alias in tir:
                values[name] = tir.number(alias)
                continue
            default = 1.0
        else:
            default = defaults.get(name, _DEFAULTS_NOT_ZERO.get(name, 0.0))
        values[name] = tir.number(name, default)
    if any(values[n] != 0.0 for n in _PRESSURE_TERMS) and "NOMPRES" not in tir:
        raise TirError(f"{tir.source}: missing NOMPRES, needed by the pressure terms")
    if (values["QSY3"] != 0.0 or values["QSY4"] != 0.0) and "LONGVL" not in tir:
        raise TirError(f"{tir.source}: missing LONGVL, needed by QSY3/QSY4 (My)")
    for name in ("FNOMIN", "UNLOADED_RADIUS", "NOMPRES", "LONGVL", "VXLOW", "LFZO"):
        if not values[name] > 0:
            line = tir.line_of(name)
            raise TirError(f"{tir.source}:{line}: {name} must be > 0 (got {values[name]:g})")
    for name, value in (scaling or {}).items():
        key = _MF52_ALIASES.get(name.upper(), name.upper())
        if key in _NO_STEADY_STATE_EFFECT:
            raise ValueError(
                f"scaling: {name!r} scales a transient, turn-slip or radius term and has no "
                "effect on the steady-state forces"
            )
        if key not in _SCALING_NAMES:
            raise ValueError(
                f"scaling: unknown scaling factor {name!r} "
                f"(known: {', '.join(sorted(_SCALING_NAMES | set(_MF52_ALIASES)))})"
            )
        number = float(value)
        if not np.isfinite(number):
            raise ValueError(f"scaling: {name} must be finite (got {value!r})")
        if key in ("LFZO", "LMUX", "LMUY") and not number > 0:
            raise ValueError(f"scaling: {name} must be > 0 (got {number:g})")
        values[key] = number
    return MagicFormulaCoefficients(**values)


def _sign(x: np.ndarray) -> np.ndarray:
    # MFeval's sign with sign(0) = +1, so the B-factor denominators never vanish.
    return np.where(x >= 0.0, 1.0, -1.0)


def _weighting(b: np.ndarray, c: float, e: np.ndarray, x: np.ndarray | float) -> np.ndarray:
    """cos(C atan(B x - E (B x - atan(B x)))): the combined-slip weighting shape."""
    bx = b * x
    return np.cos(c * np.arctan(bx - e * (bx - np.arctan(bx))))


def _magic(b: np.ndarray, c: float, d: np.ndarray, e: np.ndarray, x: np.ndarray) -> np.ndarray:
    """D sin(C atan(B x - E (B x - atan(B x))))."""
    bx = b * x
    return d * np.sin(c * np.arctan(bx - e * (bx - np.arctan(bx))))


def evaluate(
    c: MagicFormulaCoefficients,
    mf52: bool,
    mode: UseMode,
    fz: np.ndarray,
    kappa: np.ndarray,
    alpha: np.ndarray,
    gamma: np.ndarray,
    pressure: np.ndarray,
    speed: np.ndarray,
    moments: bool,
    rolling_resistance: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Fx, Fy, Mz, My, Mx) of the tyre described by `c`, left as in the file (no mirroring).

    Inputs are broadcast float arrays: load [N] (>= 0), slip [-], slip angle [rad],
    inclination [rad], pressure [Pa] (> 0), forward speed [m/s] (>= 0). Equation numbers
    refer to Pacejka (2012) Appendix 3 (4.E..) and Besselink et al. (2010) (A..).
    """
    raw_kappa = kappa
    smooth: np.ndarray | None = None
    fz_mz = fz
    if mode.limits:
        # Low-speed reduction below VXLOW, then saturation to the file's ranges (MFeval 1xx).
        low = speed <= c.VXLOW
        if np.any(low):
            ratio = speed / c.VXLOW
            kappa = np.where(low, kappa * ratio, kappa)
            smooth = np.where(low, 1.0 - 0.5 * (1.0 + np.cos(np.pi * ratio)), 1.0)
        speed_sum = speed + np.abs(np.tan(alpha) * speed)
        alpha = np.where(speed_sum < c.VXLOW, alpha * speed_sum / c.VXLOW, alpha)
        alpha = np.clip(alpha, c.ALPMIN, c.ALPMAX)
        gamma = np.clip(gamma, c.CAMMIN, c.CAMMAX)
        fz = np.clip(fz, 0.0, c.FZMAX)
        pressure = np.clip(pressure, c.PRESMIN, c.PRESMAX)
        kappa = np.clip(kappa, c.KPUMIN, c.KPUMAX)
        fz_mz = np.maximum(fz, c.FZMIN)

    fz0 = c.FNOMIN
    fz0p = c.LFZO * fz0  # (4.E1)
    dfz = (fz - fz0p) / fz0p  # (4.E2a)
    dpi = (pressure - c.NOMPRES) / c.NOMPRES  # (4.E2b)
    if mode.alpha_star:
        alpha_s = np.tan(alpha)  # (4.E3), forward speed
        gamma_s = np.sin(gamma)  # (4.E4)
    else:
        alpha_s = alpha
        gamma_s = gamma
    gamma_s2 = gamma_s * gamma_s

    # Pure longitudinal slip (4.E9-4.E18).
    cx = c.PCX1 * c.LCX
    mux = (
        (c.PDX1 + c.PDX2 * dfz)
        * (1.0 + c.PPX3 * dpi + c.PPX4 * dpi * dpi)
        * (1.0 - c.PDX3 * gamma * gamma)
        * c.LMUX
    )
    dx = mux * fz
    kxk = (
        fz
        * (c.PKX1 + c.PKX2 * dfz)
        * np.exp(c.PKX3 * dfz)
        * (1.0 + c.PPX1 * dpi + c.PPX2 * dpi * dpi)
        * c.LKX
    )
    bx = kxk / (cx * dx + _EPS * _sign(dx))
    shx = (c.PHX1 + c.PHX2 * dfz) * c.LHX
    svx = fz * (c.PVX1 + c.PVX2 * dfz) * c.LVX * c.LMUX
    if smooth is not None:
        shx = shx * smooth
        svx = svx * smooth
    kappa_x = kappa + shx
    ex = np.minimum(
        (c.PEX1 + c.PEX2 * dfz + c.PEX3 * dfz * dfz) * (1.0 - c.PEX4 * _sign(kappa_x)) * c.LEX, 1.0
    )
    fx0 = _magic(bx, cx, dx, ex, kappa_x) + svx

    # Pure lateral slip (4.E19-4.E30; MF 5.2 shifts from the MF-Tyre 5.2 manual).
    load_ratio = fz / fz0p
    kya = (
        c.PKY1
        * fz0p
        * (1.0 + c.PPY1 * dpi)
        * (1.0 - c.PKY3 * np.abs(gamma_s))
        * np.sin(
            c.PKY4 * np.arctan(load_ratio / ((c.PKY2 + c.PKY5 * gamma_s2) * (1.0 + c.PPY2 * dpi)))
        )
        * c.LKY
    )
    kya_p = kya + _EPS * _sign(kya)  # (4.E39)
    svyg = fz * (c.PVY3 + c.PVY4 * dfz) * gamma_s * c.LKYC * c.LMUY  # (4.E28)
    shy_pure = (c.PHY1 + c.PHY2 * dfz) * c.LHY
    if mf52:
        shy = shy_pure + c.PHY3 * gamma_s * c.LKYC
    else:
        kyg0 = fz * (c.PKY6 + c.PKY7 * dfz) * (1.0 + c.PPY5 * dpi) * c.LKYC  # (4.E30)
        shy = shy_pure + (kyg0 * gamma_s - svyg) / kya_p  # (4.E27)
    svy_pure = fz * (c.PVY1 + c.PVY2 * dfz) * c.LVY * c.LMUY
    svy = svy_pure + svyg  # (4.E29)
    if smooth is not None:
        shy = shy * smooth
        svy = svy * smooth
    alpha_y = alpha_s + shy
    cy = c.PCY1 * c.LCY
    muy_g0 = (c.PDY1 + c.PDY2 * dfz) * (1.0 + c.PPY3 * dpi + c.PPY4 * dpi * dpi) * c.LMUY
    muy = muy_g0 * (1.0 - c.PDY3 * gamma_s2)  # (4.E23)
    dy = muy * fz
    ey = np.minimum(
        (c.PEY1 + c.PEY2 * dfz)
        * (1.0 + c.PEY5 * gamma_s2 - (c.PEY3 + c.PEY4 * gamma_s) * _sign(alpha_y))
        * c.LEY,
        1.0,
    )
    by = kya / (cy * dy + _EPS * _sign(dy))
    fy0 = _magic(by, cy, dy, ey, alpha_y) + svy

    # Combined slip (4.E50-4.E67).
    exa = np.minimum(c.REX1 + c.REX2 * dfz, 1.0)
    bxa = (c.RBX1 + c.RBX3 * gamma_s2) * np.cos(np.arctan(c.RBX2 * kappa)) * c.LXAL
    gxa = _weighting(bxa, c.RCX1, exa, alpha_s + c.RHX1) / _weighting(bxa, c.RCX1, exa, c.RHX1)
    fx = gxa * fx0
    shyk = c.RHY1 + c.RHY2 * dfz
    eyk = np.minimum(c.REY1 + c.REY2 * dfz, 1.0)
    byk = (c.RBY1 + c.RBY4 * gamma_s2) * np.cos(np.arctan(c.RBY2 * (alpha_s - c.RBY3))) * c.LYKA
    gyk = _weighting(byk, c.RCY1, eyk, kappa + shyk) / _weighting(byk, c.RCY1, eyk, shyk)
    dvyk = (
        muy * fz * (c.RVY1 + c.RVY2 * dfz + c.RVY3 * gamma_s) * np.cos(np.arctan(c.RVY4 * alpha_s))
    )
    svyk = dvyk * np.sin(c.RVY5 * np.arctan(c.RVY6 * kappa)) * c.LVYKA
    if smooth is not None:
        svyk = svyk * smooth
    fy = gyk * fy0 + svyk

    # Rolling resistance (A48 for MF 6.x; MF-Tyre 5.2 manual), with MFeval's low-load and
    # low-speed handling.
    if rolling_resistance:
        fz_my = fz if c.FZMIN <= 0.0 else np.where(fz < c.FZMIN, fz * fz / c.FZMIN, fz)
        v_ratio = speed / c.LONGVL
        base = c.QSY1 + c.QSY2 * fx / fz0 + c.QSY3 * np.abs(v_ratio) + c.QSY4 * v_ratio**4
        if mf52:
            my = -c.UNLOADED_RADIUS * fz_my * c.LMY * base
        else:
            my = (
                -c.UNLOADED_RADIUS
                * fz0
                * c.LMY
                * (base + (c.QSY5 + c.QSY6 * fz_my / fz0) * gamma * gamma)
                * (fz_my / fz0) ** c.QSY7
                * (pressure / c.NOMPRES) ** c.QSY8
            )
        # Near-locked or reversed spin (kappa <= VXLOW / Vx - 1, includes Vx = 0): MFeval
        # fades My to zero at kappa = -1 and reverses it beyond; skipped when no element is there.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            high = c.VXLOW / speed - 1.0
            special = raw_kappa <= high
            if np.any(special):
                low_limit = -1.0 - c.VXLOW - high
                in_band = special & (raw_kappa >= low_limit)
                reduction = np.sin(0.5 * np.pi * (raw_kappa + 1.0) / (high + 1.0))
                my = np.where(in_band, my * reduction, np.where(raw_kappa < low_limit, -my, my))
                my = np.where(speed == 0.0, 0.0, my)
    else:
        my = np.zeros_like(fx)

    if not moments:
        zeros = np.zeros_like(fx)
        return fx, fy, zeros, my, zeros

    # Overturning moment (TNO manual form, as MFeval).
    fz_mx = fz if c.FZMIN <= 0.0 else np.where(fz < c.FZMIN, fz * (fz / c.FZMIN) ** 2, fz)
    fy_n = fy / fz0
    r0 = c.UNLOADED_RADIUS
    mx = r0 * fz_mx * c.LMX * (
        c.QSX1 * c.LVMX
        - c.QSX2 * gamma * (1.0 + c.PPMX1 * dpi)
        + c.QSX3 * fy_n
        + c.QSX4
        * np.cos(c.QSX5 * np.arctan((c.QSX6 * fz_mx / fz0) ** 2))
        * np.sin(c.QSX7 * gamma + c.QSX8 * np.arctan(c.QSX9 * fy_n))
        + c.QSX10 * np.arctan(c.QSX11 * fz_mx / fz0) * gamma
    ) + r0 * c.LMX * (
        fy * (c.QSX13 + c.QSX14 * np.abs(gamma)) - fz_mx * c.QSX12 * gamma * np.abs(gamma)
    )

    # Aligning moment (4.E31-4.E49, combined 4.E71-4.E78 with A54-A60 as MFeval).
    vc = np.hypot(speed, np.tan(alpha) * speed)
    cos_alpha_p = np.clip(speed / (vc + _EPS), -1.0, 1.0)  # cos(alpha'), (4.E6)
    alpha_r = alpha_s + shy + svy / kya_p  # (4.E37, 4.E38)
    alpha_t = alpha_s + c.QHZ1 + c.QHZ2 * dfz + (c.QHZ3 + c.QHZ4 * dfz) * gamma_s  # (4.E34)
    bt = (
        (c.QBZ1 + c.QBZ2 * dfz + c.QBZ3 * dfz * dfz)
        * (1.0 + c.QBZ4 * gamma + c.QBZ5 * np.abs(gamma))
        * c.LKY
        / c.LMUY
    )  # (A58)
    ct = c.QCZ1
    dt = (
        (c.QDZ1 + c.QDZ2 * dfz)
        * (1.0 - c.PPZ1 * dpi)
        * (1.0 + c.QDZ3 * gamma + c.QDZ4 * gamma * gamma)
        * fz_mz
        * (r0 / fz0p)
        * c.LTR
    )  # (A60)
    et = np.minimum(
        (c.QEZ1 + c.QEZ2 * dfz + c.QEZ3 * dfz * dfz)
        * (1.0 + (c.QEZ4 + c.QEZ5 * gamma_s) * (2.0 / np.pi) * np.arctan(bt * ct * alpha_t)),
        1.0,
    )
    br = c.QBZ9 * c.LKY / c.LMUY + c.QBZ10 * by * cy  # (4.E45)
    dr = (
        fz_mz
        * r0
        * (
            (c.QDZ6 + c.QDZ7 * dfz) * c.LRES
            + (
                (c.QDZ8 + c.QDZ9 * dfz) * (1.0 + c.PPZ2 * dpi)
                + (c.QDZ10 + c.QDZ11 * dfz) * np.abs(gamma_s)
            )
            * gamma_s
            * c.LKZC
        )
        * c.LMUY
        * np.cos(alpha_s)
    )  # (4.E47)
    slip_term = (kxk / kya_p) ** 2 * kappa * kappa
    alpha_r_eq = np.arctan(np.sqrt(np.tan(alpha_r) ** 2 + slip_term)) * _sign(alpha_r)  # (A54)
    alpha_t_eq = np.arctan(np.sqrt(np.tan(alpha_t) ** 2 + slip_term)) * _sign(alpha_t)  # (A55)
    s = r0 * (c.SSZ1 + c.SSZ2 * fy_n + (c.SSZ3 + c.SSZ4 * dfz) * gamma) * c.LS  # (A56)
    mzr = dr * np.cos(np.arctan(br * alpha_r_eq))  # (4.E75), Cr = 1
    # MFeval scales the trail by LFZO to match the TNO solver.
    bt_at = bt * alpha_t_eq
    t = dt * np.cos(ct * np.arctan(bt_at - et * (bt_at - np.arctan(bt_at)))) * cos_alpha_p * c.LFZO
    if smooth is not None:
        t = t * smooth
        mzr = mzr * smooth
    if mf52:
        mz = -t * (fy - svyk) + mzr + s * fx
    else:
        # Fy' of (4.E74): Fy0 at zero camber, weighted by Gyk.
        kya0 = (
            c.PKY1
            * fz0p
            * (1.0 + c.PPY1 * dpi)
            * np.sin(c.PKY4 * np.arctan(load_ratio / (c.PKY2 * (1.0 + c.PPY2 * dpi))))
            * c.LKY
        )
        alpha_y0 = alpha_s + shy_pure
        dy0 = muy_g0 * fz
        ey0 = np.minimum((c.PEY1 + c.PEY2 * dfz) * (1.0 - c.PEY3 * _sign(alpha_y0)) * c.LEY, 1.0)
        by0 = kya0 / (cy * dy0 + _EPS * _sign(dy0))
        fy0_g0 = _magic(by0, cy, dy0, ey0, alpha_y0) + svy_pure
        mz = -t * (gyk * fy0_g0) + mzr + s * fx
    return fx, fy, mz, my, mx


class MagicFormulaTyre:
    """A Pacejka Magic Formula tyre read from a `.tir` property file.

    Parameters
    ----------
    tir : Parsed property file (`load_tir` / `parse_tir`).
    scaling : Overrides of the file's scaling factors, e.g. `{"LMUY": 0.9}` (MF 5.2 names
        LGAY/LGAZ stand for LKYC/LKZC).
    use_mode : MFeval useMode digits (`UseMode`); default 221.
    sha256 : Hash of the file text, when known.

    Attributes
    ----------
    unloaded_radius : Unloaded radius R0 (UNLOADED_RADIUS) [m].
    nominal_load : Nominal load FNOMIN [N].
    nominal_pressure : Nominal inflation pressure NOMPRES [Pa]; None when the file has none.
    inflation_pressure : INFLPRES (else NOMPRES) [Pa]; used when `forces` gets no pressure.
    reference_speed : LONGVL [m/s]; used when `forces` gets no speed.
    side : "left" or "right" from TYRESIDE (left when absent).
    fittyp : FITTYP (6 for a PAC2002 file without one).
    version : "5.2", "6.1" or "6.2".
    vertical_stiffness : VERTICAL_STIFFNESS [N/m]; None when absent.
    coefficients : The `MagicFormulaCoefficients` the equations read.
    """

    def __init__(
        self,
        tir: TirFile,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
        sha256: str | None = None,
    ) -> None:
        self.tir = tir
        self.use_mode = UseMode.from_code(use_mode)
        self.fittyp, self.version = formula_version(tir)
        self.coefficients = extract_coefficients(tir, scaling)
        self.scaling = dict(scaling or {})
        self.sha256 = sha256
        c = self.coefficients
        self.unloaded_radius = c.UNLOADED_RADIUS
        self.nominal_load = c.FNOMIN
        self.reference_speed = c.LONGVL
        self.nominal_pressure: float | None = tir.number("NOMPRES") if "NOMPRES" in tir else None
        if "INFLPRES" in tir:
            self.inflation_pressure = tir.number("INFLPRES")
        else:
            self.inflation_pressure = c.NOMPRES
        if not self.inflation_pressure > 0:
            raise TirError(f"{tir.source}:{tir.line_of('INFLPRES')}: INFLPRES must be > 0")
        self.vertical_stiffness: float | None = (
            tir.number("VERTICAL_STIFFNESS") if "VERTICAL_STIFFNESS" in tir else None
        )
        side_text = (tir.string("TYRESIDE") or "LEFT").strip().upper()
        if side_text not in ("LEFT", "RIGHT"):
            raise TirError(
                f"{tir.source}:{tir.line_of('TYRESIDE')}: TYRESIDE must be LEFT or RIGHT "
                f"(got {side_text!r})"
            )
        self.side: Side = "left" if side_text == "LEFT" else "right"
        self._mf52 = self.version == "5.2"
        self._has_my = any(getattr(c, f"QSY{i}") != 0.0 for i in range(1, 7))
        self._has_mx = any(getattr(c, f"QSX{i}") != 0.0 for i in range(1, 15))

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
    ) -> MagicFormulaTyre:
        """Read a `.tir` file (TirError with the line number when malformed); `sha256` is that
        of the text, as `sha256_of_text` (the service's key for the same file)."""
        text = read_tir_text(path)
        tir = parse_tir(text, source=str(path))
        return cls(tir, scaling=scaling, use_mode=use_mode, sha256=sha256_of_text(text))

    @classmethod
    def from_text(
        cls,
        text: str,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
        source: str = "<tir>",
    ) -> MagicFormulaTyre:
        """Build from the text of a `.tir` file; `source` names it in error messages."""
        tir = parse_tir(text, source=source)
        return cls(tir, scaling=scaling, use_mode=use_mode, sha256=sha256_of_text(text))

    def with_scaling(self, scaling: Mapping[str, float]) -> MagicFormulaTyre:
        """A copy with further scaling overrides (merged over the current ones)."""
        merged = {**self.scaling, **scaling}
        return MagicFormulaTyre(self.tir, merged, self.use_mode.code, self.sha256)

    @property
    def has_rolling_resistance(self) -> bool:
        """True when the file has rolling-resistance coefficients (a non-zero QSY1..QSY6)."""
        return self._has_my

    @property
    def has_overturning_moment(self) -> bool:
        """True when the file has overturning-moment coefficients (a non-zero QSX1..QSX14)."""
        return self._has_mx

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
        """Elementwise forces and moments in ISO-W axes (see `TyreModel.forces`).

        Parameters
        ----------
        fz : Vertical load [N]; Fz <= 0 gives exactly zero forces and moments.
        kappa : Longitudinal slip [-], positive when driving.
        alpha : Slip angle [rad].
        gamma : Inclination angle [rad].
        pressure : Inflation pressure [Pa] (> 0); None = `inflation_pressure`.
        speed : Forward speed of the wheel centre [m/s] (>= 0); None = `reference_speed`.
        side : Side the wheel is on; the other side than the file's is mirrored.
        moments : False skips Mz and Mx (zeros).
        """
        check_side(side)
        fz_a = np.asarray(fz, dtype=float)
        kappa_a = np.asarray(kappa, dtype=float)
        alpha_a = np.asarray(alpha, dtype=float)
        gamma_a = np.asarray(gamma, dtype=float)
        p_a = np.asarray(self.inflation_pressure if pressure is None else pressure, dtype=float)
        v_a = np.asarray(self.reference_speed if speed is None else speed, dtype=float)
        if np.any(p_a <= 0.0):
            raise ValueError(f"pressure must be > 0 Pa (got min {np.min(p_a):g})")
        if np.any(v_a < 0.0):
            raise ValueError(f"speed must be >= 0 m/s (got min {np.min(v_a):g}); no reversing")
        fz_a, kappa_a, alpha_a, gamma_a, p_a, v_a = np.broadcast_arrays(
            fz_a, kappa_a, alpha_a, gamma_a, p_a, v_a
        )
        mirror = side != self.side
        if mirror:
            alpha_a = -alpha_a
            gamma_a = -gamma_a
        loaded = fz_a > 0.0
        fx, fy, mz, my, mx = evaluate(
            self.coefficients,
            self._mf52,
            self.use_mode,
            np.where(loaded, fz_a, 0.0),
            kappa_a,
            alpha_a,
            gamma_a,
            p_a,
            v_a,
            moments,
            self._has_my,
        )
        if mirror:
            fy, mz, mx = -fy, -mz, -mx
        if not self._has_mx:
            mx = np.zeros_like(fx)
        return unloaded_to_zero(loaded, fx, fy, mz, my, mx)


__all__ = [
    "DEFAULT_USE_MODE",
    "MagicFormulaCoefficients",
    "MagicFormulaTyre",
    "UseMode",
    "evaluate",
    "extract_coefficients",
    "formula_version",
]
