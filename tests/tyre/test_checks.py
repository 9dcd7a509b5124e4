"""Load-range checks of tyre files: where their own coefficients turn unphysical."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cornerlab.cli import main
from cornerlab.tyre import MagicFormulaTyre
from cornerlab.tyre.checks import load_range_warnings

ROOT = Path(__file__).resolve().parents[2]
TYRES = ROOT / "examples" / "tyres"


def test_fsae_default_file_has_negative_longitudinal_stiffness_above_1625_n() -> None:
    tyre = MagicFormulaTyre.from_file(TYRES / "mfeval-4.0" / "FSAE_Defaults.tir")
    (warning,) = load_range_warnings(tyre, 2000.0)
    # Kx = Fz (PKX1 + PKX2 dfz) with PKX1 = 50, PKX2 = -80: zero at dfz = 0.625, i.e.
    # Fz = 1.625 FNOMIN = 1625 N; the 400-sample grid up to 2000 N resolves it to 5 N.
    low = float(re.search(r"loads (\d+) to", warning).group(1))  # type: ignore[union-attr]
    assert low == pytest.approx(1625.0, abs=5.0)
    assert "longitudinal" in warning


@pytest.mark.parametrize(
    "name", ["mfeval/MagicFormula61_Parameters.tir", "mfeval-4.0/PacejkaBook_Defaults.tir"]
)
def test_fitted_files_are_sound_up_to_three_times_nominal_load(name: str) -> None:
    tyre = MagicFormulaTyre.from_file(TYRES / name)
    assert load_range_warnings(tyre, 3.0 * tyre.nominal_load) == []


def test_validate_prints_the_warning(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(ROOT / "examples" / "setups" / "formula-student.json")]) == 0
    out = capsys.readouterr().out
    assert "warning: tyres.front: longitudinal slip stiffness" in out
    assert main(["validate", str(ROOT / "examples" / "setups" / "rwd-gt-car.json")]) == 0
    assert "warning" not in capsys.readouterr().out
