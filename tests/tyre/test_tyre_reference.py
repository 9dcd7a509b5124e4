"""Validation against MFeval.jl (useMode 221) outputs: every row of both reference CSV files.

Tolerance (the issue's acceptance criterion): each of Fx, Fy, Mz, My and Mx within 0.1 % of that
quantity's peak magnitude in the file. The implementation follows the same equations, so the
observed errors are at round-off level (~1e-13 % of peak); 0.1 % leaves room only for
platform-dependent libm differences, not for a wrong term.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cornerlab.tyre import MagicFormulaTyre
from tests.tyre.conftest import (
    MF61_EXAMPLE_TIR,
    MF61_REFERENCE_TIR,
    SEDAN_CHRONO_TIR,
    SEDAN_REFERENCE_TIR,
    read_reference,
)

TOLERANCE_OF_PEAK = 1e-3
QUANTITIES = (("Fx", "fx"), ("Fy", "fy"), ("Mz", "mz"), ("My", "my"), ("Mx", "mx"))

# (reference CSV, property file, side to evaluate). MFeval ignores TYRESIDE: it evaluates the
# coefficients as written. The canonical files are LEFT (no TYRESIDE / 'LEFT'); the MFeval sample
# with TYRESIDE 'RIGHT' has the same coefficients, so evaluated on its own side ("right", no
# mirroring) it must reproduce the same rows. Chrono's original PAC2002 file (no FITTYP, no
# combined-slip/My/Mx keys, PKY4 absent) must match the canonical rewrite.
CASES = [
    ("MagicFormula61_Parameters", MF61_REFERENCE_TIR, "left"),
    ("MagicFormula61_Parameters", MF61_EXAMPLE_TIR, "right"),
    ("Sedan_Pac02Tire", SEDAN_REFERENCE_TIR, "left"),
    ("Sedan_Pac02Tire", SEDAN_CHRONO_TIR, "left"),
]


def worst_errors(name: str, tir: Path, side: str) -> dict[str, float]:
    """Worst |ours - MFeval| per quantity, as a fraction of the quantity's peak |value|."""
    _labels, ref = read_reference(name)
    tyre = MagicFormulaTyre.from_file(tir, use_mode=221)
    assert tyre.side == side
    out = tyre.forces(
        ref["fz"], ref["kappa"], ref["alpha"], ref["gamma"],
        pressure=ref["pressure"], speed=ref["vx"], side=side,
    )  # fmt: skip
    worst = {}
    for column, attribute in QUANTITIES:
        peak = float(np.max(np.abs(ref[column])))
        error = np.abs(getattr(out, attribute) - ref[column])
        worst[column] = float(np.max(error) / peak) if peak > 0 else float(np.max(error))
    return worst


def test_reference_files_cover_sweeps_and_random_points() -> None:
    # The criterion is "every row": make sure both kinds of rows are there and in use.
    for name in ("MagicFormula61_Parameters", "Sedan_Pac02Tire"):
        labels, ref = read_reference(name)
        assert set(labels) == {"random", "kappa_sweep", "alpha_sweep"}
        assert len(labels) >= 120
        assert np.all(np.isfinite(ref["Fy"]))


@pytest.mark.parametrize(("name", "tir", "side"), CASES, ids=lambda v: getattr(v, "name", v))
def test_every_row_within_tenth_of_a_percent_of_peak(name: str, tir: Path, side: str) -> None:
    worst = worst_errors(name, tir, side)
    _labels, ref = read_reference(name)
    for column, _attribute in QUANTITIES:
        if np.max(np.abs(ref[column])) == 0.0:
            # The Sedan file has no My / Mx coefficients: MFeval gives exactly zero, so must we.
            assert worst[column] == 0.0, column
        else:
            assert worst[column] <= TOLERANCE_OF_PEAK, (column, worst[column])


def test_sedan_has_no_moments_and_mf61_has_them() -> None:
    sedan = MagicFormulaTyre.from_file(SEDAN_REFERENCE_TIR)
    mf61 = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    assert not sedan.has_rolling_resistance and not sedan.has_overturning_moment
    assert mf61.has_rolling_resistance and mf61.has_overturning_moment
    assert (sedan.version, sedan.fittyp) == ("5.2", 6)
    assert (mf61.version, mf61.fittyp) == ("6.1", 61)
