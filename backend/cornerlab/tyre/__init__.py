"""Tyre models (SPEC §4): linear, simple Magic Formula, and Pacejka MF 5.2/6.1/6.2 from .tir files."""

from cornerlab.tyre.base import Side, TyreForces, TyreModel

__all__ = ["Side", "TyreForces", "TyreModel"]
