"""Coefficient extraction, formula version and use mode of a Magic Formula `.tir` file.

The first step of an evaluation (MFeval's parameter and `useMode` parsing): which equations a file
asks for (FITTYP: MF 5.2, 6.1 or 6.2), the coefficients those equations read (with defaults and
scaling overrides), and the use-mode digits that select limit checks and alpha* / gamma*.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from cornerlab.tyre.tir import TirError, TirFile

DEFAULT_USE_MODE = 221
"""MFeval useMode used when none is given (the mode of the validation data)."""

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
