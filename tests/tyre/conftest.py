"""Shared paths and helpers of the tyre tests (no data outside the repository)."""

from __future__ import annotations

import copy
import csv
from pathlib import Path

import numpy as np

from cornerlab.tyre import MagicFormulaTyre, TirFile

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "data" / "tyre_reference"
EXAMPLE_TYRES = REPO / "examples" / "tyres"
ALL_EXAMPLE_TIR = sorted(EXAMPLE_TYRES.glob("*/*.tir")) + sorted(REFERENCE.glob("*.tir"))

MF61_REFERENCE_TIR = REFERENCE / "MagicFormula61_Parameters.tir"
SEDAN_REFERENCE_TIR = REFERENCE / "Sedan_Pac02Tire.tir"
MF61_EXAMPLE_TIR = EXAMPLE_TYRES / "mfeval" / "MagicFormula61_Parameters.tir"
MF52_EXAMPLE_TIR = EXAMPLE_TYRES / "mfeval" / "MagicFormula52_Parameters.tir"
SEDAN_CHRONO_TIR = EXAMPLE_TYRES / "chrono" / "Sedan_Pac02Tire.tir"


def read_reference(name: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(set labels, column -> values) of `<name>.mfeval_jl_excerpt.csv`."""
    with (REFERENCE / f"{name}.mfeval_jl_excerpt.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    labels = np.array([row["set"] for row in rows])
    columns = {key: np.array([float(row[key]) for row in rows]) for key in rows[0] if key != "set"}
    return labels, columns


def with_coefficients(tyre_file: TirFile, **values: float) -> TirFile:
    """A copy of `tyre_file` with the given properties set (in the section that has them, or in
    a new [EDITED] section)."""
    edited = copy.deepcopy(tyre_file)
    for key, value in values.items():
        found = edited.locate(key)
        section = found[0] if found is not None else "EDITED"
        edited.sections.setdefault(section, {})[key] = value
    return edited


def without(tyre_file: TirFile, *keys: str) -> TirFile:
    """A copy of `tyre_file` without the given properties."""
    edited = copy.deepcopy(tyre_file)
    for key in keys:
        for entries in edited.sections.values():
            entries.pop(key, None)
    return edited


def symmetric_mf61() -> MagicFormulaTyre:
    """The MF 6.1 reference tyre with every term that breaks left/right symmetry at zero
    camber set to zero (ply steer, conicity, asymmetric curvatures, residual-torque offsets)."""
    base = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR).tir
    zeroed = {
        name: 0.0
        for name in (
            "PHY1", "PHY2", "PHY3", "PVY1", "PVY2", "PEY3", "RHX1", "RBY3", "RVY1", "RVY2",
            "RVY3", "QHZ1", "QHZ2", "QEZ4", "QDZ6", "QDZ7", "SSZ1", "QSX1",
        )
    }  # fmt: skip
    return MagicFormulaTyre(with_coefficients(base, **zeroed))
