"""`cornerlab validate`: exit 0 and a summary, or exit 2 and one line per problem."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from cornerlab.cli import main
from tests.setup.conftest import EXAMPLES, REPO, example_data, example_path, set_path


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str], list[str]]:
    code = main(["validate", *args])
    captured = capsys.readouterr()
    return code, captured.out.splitlines(), captured.err.splitlines()


def write(tmp_path: Path, data: dict[str, Any], name: str = "setup.json") -> Path:
    # Next to a copy of the tyre folder layout, so relative tir_file paths still resolve.
    setups = tmp_path / "setups"
    setups.mkdir(exist_ok=True)
    if not (tmp_path / "tyres").exists():
        shutil.copytree(REPO / "examples" / "tyres", tmp_path / "tyres")
    path = setups / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_are_valid(capsys: pytest.CaptureFixture[str], name: str) -> None:
    code, out, err = run(capsys, str(example_path(name)))
    assert code == 0 and err == []
    assert out[0].startswith(f"{example_data(name)['name']}: valid (schema_version 1, sha256 ")
    assert any(line.startswith("front tyre: mf ") and "FITTYP 61" in line for line in out)


def test_summary_of_the_gt_car(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, str(example_path("rwd-gt-car")))
    assert code == 0
    # b / L = 1.222 / 2.6 = 47.0 % on the front axle.
    assert "mass 1300 kg, weight distribution 47.0 % front / 53.0 % rear" in out[1]
    assert out[2] == "wheel rates 102.4 / 101.2 N/mm front / rear, layout RWD"
    assert "MF 6.1" in out[3] and "FNOMIN 6752 N" in out[3]
    assert out[-1] == "tables: none"


def test_summary_lists_the_tables(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, str(example_path("gt-car-tabled")))
    assert code == 0
    assert "suspension.front.tables.steer" in out[-2] and "aero.map" in out[-2]
    # The map is built to match the scalar aero values at the static ride heights.
    assert out[-1] == (
        "aero map at the static ride heights 55/75 mm: C_L A 2.199 m^2, balance 0.420 "
        "(scalar 2.2, 0.42)"
    )


def test_one_line_per_problem(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    data = set_path(example_data("rwd-gt-car"), "suspension.rear.motion_ratio", -0.5)
    data = set_path(data, "mass.totl_kg", 1.0)
    code, out, err = run(capsys, str(write(tmp_path, data)))
    assert code == 2 and out == []
    assert err == [
        "mass.totl_kg is not a known field (misspelt?)",
        "suspension.rear.motion_ratio must be > 0 (got -0.5)",
    ]


def test_missing_tyre_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    data = set_path(example_data("rwd-gt-car"), "tyres.front.tir_file", "../tyres/none.tir")
    code, _, err = run(capsys, str(write(tmp_path, data)))
    assert code == 2 and len(err) == 1
    assert err[0].startswith("tyres.front.tir_file cannot read ")


def test_invalid_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"schema_version": 1,\n  "name": }\n', encoding="utf-8")
    code, out, err = run(capsys, str(path))
    assert code == 2 and out == []
    assert err == [f"{path}: invalid JSON at line 2 column 11: Expecting value"]


def test_missing_setup_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, str(tmp_path / "nope.json"))
    assert code == 2 and len(err) == 1 and "cannot read" in err[0]


def test_tyre_dir_resolves_sha256(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    tir = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"
    digest = hashlib.sha256(tir.read_bytes()).hexdigest()
    data = set_path(example_data("rwd-gt-car"), "tyres.rear", {"model": "mf", "tir_sha256": digest})
    path = write(tmp_path, data)
    code, _, err = run(capsys, str(path))
    assert code == 2
    assert err == ["tyres.rear.tir_sha256 cannot be resolved: no tyre library here (use tir_file)"]
    code, out, err = run(capsys, str(path), "--tyre-dir", str(tmp_path / "tyres"))
    assert code == 0 and err == []
    assert out[4].startswith(f"rear tyre: mf sha256 {digest} (FITTYP 61")
