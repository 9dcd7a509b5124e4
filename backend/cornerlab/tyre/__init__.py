"""Tyre models (SPEC §4): linear, simple Magic Formula, Pacejka MF 5.2/6.1/6.2 (.tir files)."""

from cornerlab.tyre.base import Side, TyreDerivatives, TyreForces, TyreModel, TyrePartials
from cornerlab.tyre.linear import LinearTyre
from cornerlab.tyre.magic_formula import DEFAULT_USE_MODE, MagicFormulaTyre, UseMode
from cornerlab.tyre.simple_mf import SimpleMagicFormulaTyre
from cornerlab.tyre.tir import TirError, TirFile, load_tir, parse_tir, sha256_of_text

__all__ = [
    "DEFAULT_USE_MODE",
    "LinearTyre",
    "MagicFormulaTyre",
    "Side",
    "SimpleMagicFormulaTyre",
    "TirError",
    "TirFile",
    "TyreDerivatives",
    "TyreForces",
    "TyreModel",
    "TyrePartials",
    "UseMode",
    "load_tir",
    "parse_tir",
    "sha256_of_text",
]
