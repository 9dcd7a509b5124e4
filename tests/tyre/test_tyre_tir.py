"""The .tir reader and the construction of a MagicFormulaTyre from a file."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from cornerlab.tyre import MagicFormulaTyre, TirError, load_tir, parse_tir, sha256_of_text
from cornerlab.tyre.magic_formula import formula_version
from tests.tyre.conftest import (
    ALL_EXAMPLE_TIR,
    MF52_EXAMPLE_TIR,
    MF61_EXAMPLE_TIR,
    MF61_REFERENCE_TIR,
    SEDAN_CHRONO_TIR,
    with_coefficients,
    without,
)

SAMPLE = """$----------------------------------------------------------------units
[UNITS]
LENGTH                   = 'meter'
FORCE                    = 'newton'
ANGLE                    = 'radian'
MASS                     = 'kg'
TIME                     = 'second'
[MODEL]
! a whole-line comment
PROPERTY_FILE_FORMAT     = 'PAC2002'        $ comment after a string
TYRESIDE                 = 'LEFT'
COMMENT_WITH_DOLLAR      = 'price $5'       $ the first $ is quoted
[INERTIA]
MASS                     = 9.3              $Tyre Mass
[SHAPE]
{radial width}
 1.0    0.0
 0.9    1.0
[VERTICAL]
FNOMIN                   = 4.85D+03
MY_OWN_KEY               = 42
"""


def test_sections_comments_strings_and_tables() -> None:
    tir = parse_tir(SAMPLE, "sample.tir")
    assert tir.units == {
        "LENGTH": "meter", "FORCE": "newton", "ANGLE": "radian", "MASS": "kg", "TIME": "second",
    }  # fmt: skip
    assert tir.string("PROPERTY_FILE_FORMAT") == "PAC2002"
    assert tir.string("COMMENT_WITH_DOLLAR") == "price $5"
    # MASS is both a unit and the tyre mass: the property look-up skips [UNITS].
    assert tir.number("MASS") == 9.3
    assert tir.sections["UNITS"]["MASS"] == "kg"
    assert tir.tables["SHAPE"] == [(1.0, 0.0), (0.9, 1.0)]
    assert tir.number("FNOMIN") == 4850.0  # Fortran exponent
    assert tir.number("my_own_key") == 42.0  # unknown keys kept, case-insensitive
    assert tir.line_of("FNOMIN") == 20
    assert formula_version(tir) == (6, "5.2")  # PAC2002 without FITTYP


def test_crlf_and_tabs_are_read() -> None:
    text = "[MODEL]\r\nFITTYP\t=\t61\t$ version\r\n[VERTICAL]\r\nFNOMIN = 1000\r\n"
    tir = parse_tir(text)
    assert tir.number("FITTYP") == 61.0 and tir.number("FNOMIN") == 1000.0


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("[MODEL]\nFITTYP = 61\nthis is not a property\n", 3, "expected KEY = value"),
        ("[MODEL]\nTYRESIDE = 'LEFT\n", 2, "unterminated"),
        ("FITTYP = 61\n[MODEL]\n", 1, "before any [SECTION]"),
        ("[MODEL]\nFITTYP = 61\nFITTYP = 62\n", 3, "repeated in [MODEL] (first on line 2)"),
        ("[MODEL\nFITTYP = 61\n", 1, "malformed section header"),
        ("[MODEL]\nFITTYP =\n", 2, "has no value"),
        ("[MODEL]\nFITTYP = 6 1\n", 2, "cannot read the value of FITTYP"),
    ],
)
def test_malformed_files_name_the_line(text: str, line: int, fragment: str) -> None:
    with pytest.raises(TirError) as info:
        parse_tir(text, "bad.tir")
    assert str(info.value).startswith(f"bad.tir:{line}:")
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    "value", ["nan", "NaN", "inf", "-inf", "+Infinity", "1e309", "-1e309", "1.0D+309"]
)
def test_non_finite_numbers_are_refused_naming_key_file_and_line(value: str) -> None:
    # issue 16 item 8: such a file parsed and gave NaN forces; the reader refuses it at once.
    text = MF61_REFERENCE_TIR.read_text().replace("PDY1 = ", f"PDY1 = {value} $ was ", 1)
    line = 1 + next(i for i, row in enumerate(text.splitlines()) if row.startswith("PDY1 ="))
    with pytest.raises(TirError) as info:
        parse_tir(text, "upload.tir")
    assert str(info.value) == (f"upload.tir:{line}: PDY1 must be a finite number (got {value!r})")
    with pytest.raises(TirError, match=rf"^upload.tir:{line}: PDY1 must be a finite number"):
        MagicFormulaTyre.from_text(text, source="upload.tir")


def test_non_finite_numbers_are_refused_in_any_key_and_table_row() -> None:
    # Not only coefficients: a key no model reads, and a bare table row.
    with pytest.raises(TirError, match=r"^t.tir:2: MY_OWN_KEY must be a finite number"):
        parse_tir("[MODEL]\nMY_OWN_KEY = inf\n", "t.tir")
    with pytest.raises(TirError, match=r"^t.tir:3: table row values must be finite numbers"):
        parse_tir("[SHAPE]\n{radial width}\n 1.0 nan\n", "t.tir")
    # Large finite numbers are still numbers.
    assert parse_tir("[MODEL]\nFZMAX = 1e308\n").number("FZMAX") == 1e308


def test_every_example_file_parses_and_builds() -> None:
    versions = {}
    for path in ALL_EXAMPLE_TIR:
        tyre = MagicFormulaTyre.from_file(path)
        versions[path.name] = tyre.version
        assert tyre.nominal_load > 0 and tyre.unloaded_radius > 0
    assert versions["MagicFormula52_Parameters.tir"] == "5.2"
    assert versions["MagicFormula62_Parameters.tir"] == "6.2"
    assert versions["mf_185_80R14.tir"] == "5.2"


@pytest.mark.parametrize(
    ("fittyp", "version"),
    [(5, "5.2"), (6, "5.2"), (21, "5.2"), (52, "5.2"), (61, "6.1"), (62, "6.2")],
)
def test_fittyp_values(fittyp: int, version: str) -> None:
    tir = with_coefficients(load_tir(MF61_REFERENCE_TIR), FITTYP=float(fittyp))
    assert formula_version(tir) == (fittyp, version)


def test_unsupported_fittyp_and_missing_version() -> None:
    tir = load_tir(MF61_REFERENCE_TIR)
    with pytest.raises(TirError, match=r":8: FITTYP 7 is not supported"):
        formula_version(with_coefficients(tir, FITTYP=7.0))
    with pytest.raises(TirError, match="no FITTYP"):
        formula_version(without(tir, "FITTYP"))


def test_attributes_of_the_mf61_sample() -> None:
    tyre = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR)
    assert tyre.side == "right"  # TYRESIDE 'RIGHT'
    assert tyre.unloaded_radius == 0.3943
    assert tyre.nominal_load == 6752.0
    assert tyre.nominal_pressure == 260000.0
    assert tyre.vertical_stiffness == pytest.approx(314931.2969)
    assert tyre.fittyp == 61
    assert MagicFormulaTyre.from_file(SEDAN_CHRONO_TIR).nominal_pressure is None
    assert MagicFormulaTyre.from_file(MF52_EXAMPLE_TIR).side == "left"  # no TYRESIDE


def test_missing_needed_coefficient_is_named() -> None:
    tir = load_tir(MF61_REFERENCE_TIR)
    with pytest.raises(TirError, match=r"missing PKY1, needed by the MF 6\.1 equations"):
        MagicFormulaTyre(without(tir, "PKY1"))
    with pytest.raises(TirError, match="missing NOMPRES, needed by the pressure terms"):
        MagicFormulaTyre(without(tir, "NOMPRES"))


def test_non_numeric_coefficient_names_key_and_line() -> None:
    text = MF61_REFERENCE_TIR.read_text().replace("PCX1 = 1.5482e0", "PCX1 = abc")
    line = 1 + text.splitlines().index("PCX1 = abc")
    with pytest.raises(TirError, match=rf"^x.tir:{line}: PCX1 must be a number"):
        MagicFormulaTyre.from_text(text, source="x.tir")


def test_non_si_units_are_rejected_with_the_line() -> None:
    text = MF61_REFERENCE_TIR.read_text().replace("ANGLE = 'radians'", "ANGLE = 'degrees'")
    with pytest.raises(TirError, match=r"^u.tir:4: unit ANGLE = 'degrees' is not supported"):
        MagicFormulaTyre.from_text(text, source="u.tir")


def test_scaling_overrides() -> None:
    base = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    scaled = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LMUY": 0.9})
    alpha = np.linspace(-0.5, 0.5, 4001)
    peak = np.max(np.abs(base.forces(6752.0, 0.0, alpha, 0.0).fy))
    peak_scaled = np.max(np.abs(scaled.forces(6752.0, 0.0, alpha, 0.0).fy))
    # D_y and the vertical shifts scale with LMUY and the cornering stiffness does not, so the
    # peak scales by 0.9; a 0.25 mrad grid puts the sampled peaks within 1e-4 of the true ones.
    assert peak_scaled / peak == pytest.approx(0.9, rel=1e-4)
    # Small-slip stiffness is set by Kya (LKY), not by LMUY: within 0.5 % at 0.1 deg.
    small = np.radians(0.1)
    fy_base = base.forces(6752.0, 0.0, small, 0.0).fy - base.forces(6752.0, 0.0, 0.0, 0.0).fy
    fy_scaled = scaled.forces(6752.0, 0.0, small, 0.0).fy - scaled.forces(6752.0, 0.0, 0.0, 0.0).fy
    assert fy_scaled == pytest.approx(fy_base, rel=5e-3)


def test_unknown_or_bad_scaling_is_rejected_naming_the_key() -> None:
    with pytest.raises(ValueError, match="unknown scaling factor 'LMUZ'"):
        MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LMUZ": 1.0})
    with pytest.raises(ValueError, match="'LSGKP' scales a transient"):
        MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LSGKP": 2.0})
    with pytest.raises(ValueError, match="LMUY must be > 0"):
        MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LMUY": 0.0})
    with pytest.raises(ValueError, match="LFZO must be finite"):
        MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LFZO": float("nan")})


@pytest.mark.parametrize("code", [222, 122, 321, 231, 2210, 21])
def test_bad_use_modes(code: int) -> None:
    with pytest.raises(ValueError, match="use_mode"):
        MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, use_mode=code)


def test_sha256_and_from_text_match_from_file() -> None:
    text = MF61_EXAMPLE_TIR.read_bytes().decode("utf-8")  # line endings kept
    assert sha256_of_text(text) == hashlib.sha256(text.encode("utf-8")).hexdigest()
    from_text = MagicFormulaTyre.from_text(text, source="library")
    from_file = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR)
    assert from_text.sha256 == from_file.sha256 == sha256_of_text(text)
    a = from_text.forces(5000.0, 0.05, 0.05, 0.02)
    b = from_file.forces(5000.0, 0.05, 0.05, 0.02)
    assert (a.fx, a.fy, a.mz) == (b.fx, b.fy, b.mz)
