"""`cornerlab tyre` through cornerlab.cli.main."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cornerlab.cli import main
from cornerlab.tyre import MagicFormulaTyre
from tests.tyre.conftest import MF61_EXAMPLE_TIR

OUTPUTS = ("fx_N", "fy_N", "mz_Nm", "my_Nm", "mx_Nm")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict, str]:
    code = main(["tyre", *argv])
    captured = capsys.readouterr()
    body = json.loads(captured.out) if code == 0 and captured.out else {}
    return code, body, captured.err


@pytest.mark.parametrize("form", ["equals", "separate"])
def test_alpha_range_matches_the_model(capsys: pytest.CaptureFixture[str], form: str) -> None:
    alpha = ["--alpha-deg=-6:6:13"] if form == "equals" else ["--alpha-deg", "-6:6:13"]
    code, body, _err = run(
        capsys, str(MF61_EXAMPLE_TIR), "--fz-N", "5000", *alpha, "--kappa", "-0.02",
        "--gamma-deg", "-1.5", "--speed-mps", "30",
    )  # fmt: skip
    assert code == 0
    tyre = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR)
    expected = tyre.forces(
        5000.0, -0.02, np.radians(np.linspace(-6, 6, 13)), np.radians(-1.5), speed=30.0,
        side="right",  # the file's own side by default
    )  # fmt: skip
    for key, field in zip(OUTPUTS, ("fx", "fy", "mz", "my", "mx"), strict=True):
        assert len(body[key]) == 13
        # JSON keeps float64 round-trip precision: equal values.
        assert body[key] == getattr(expected, field).tolist()
    assert body["inputs"]["alpha_deg"][0] == -6.0 and body["inputs"]["fz_N"] == [5000.0] * 13
    assert body["tyre"]["use_mode"] == 221 and body["tyre"]["side"] == "right"


def test_other_side_and_out_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "tyre.json"
    common = [str(MF61_EXAMPLE_TIR), "--fz-N=1000:7000:4", "--alpha-deg", "3", "--gamma-deg", "1"]
    code, _body, _err = run(capsys, *common, "--side", "left", "--out", str(out))
    assert code == 0
    left = json.loads(out.read_text())
    code, right, _err = run(capsys, *common[:3], "-3", "--gamma-deg", "-1")
    assert code == 0
    # Mirror image: Fy(a, g) on the left = -Fy(-a, -g) on the file's (right) side.
    assert left["fy_N"] == [-v for v in right["fy_N"]]
    assert left["fx_N"] == right["fx_N"]


def test_two_ranges_are_rejected_naming_both(capsys: pytest.CaptureFixture[str]) -> None:
    code, _body, err = run(
        capsys, str(MF61_EXAMPLE_TIR), "--fz-N", "1000:5000:3", "--alpha-deg=-2:2:3"
    )
    assert code == 2
    assert "--fz-N and --alpha-deg" in err and len(err.strip().splitlines()) == 1


def test_bad_file_gives_one_line_with_file_and_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    bad = tmp_path / "bad.tir"
    bad.write_text("[MODEL]\nFITTYP = 61\n[VERTICAL]\nFNOMIN 4000\n")
    code, _body, err = run(capsys, str(bad), "--fz-N", "4000", "--alpha-deg", "1")
    assert code == 2
    assert err.strip().splitlines() == [
        f"cornerlab tyre: {bad}:4: expected KEY = value (got 'FNOMIN 4000')"
    ]


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--fz-N", "-5", "--alpha-deg", "1"], "--fz-N must be >= 0"),
        (["--fz-N", "4000", "--alpha-deg", "1:2"], "--alpha-deg must be a number or start:stop"),
        (["--fz-N", "4000", "--alpha-deg", "1", "--use-mode", "222"], "--use-mode: use_mode 222"),
        (["--fz-N", "4000", "--alpha-deg", "1", "--speed-mps", "-1"], "--speed-mps must be >= 0"),
    ],
)  # fmt: skip
def test_bad_arguments_name_the_field(
    capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str
) -> None:
    code, _body, err = run(capsys, str(MF61_EXAMPLE_TIR), *argv)
    assert code == 2 and fragment in err


def test_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _body, err = run(capsys, str(tmp_path / "none.tir"), "--fz-N", "1", "--alpha-deg", "0")
    assert code == 2 and "cannot read" in err
