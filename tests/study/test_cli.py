"""`cornerlab study` and `cornerlab optimise`: result files, summaries, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from cornerlab.results import to_jsonable
from cornerlab.setup import load_setup
from cornerlab.study import study_result
from tests.study.conftest import FRONT_ARB, GT, REAR_ARB, gt, ymd_analysis

CORNERLAB = Path(sys.executable).with_name("cornerlab")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(CORNERLAB), *args], capture_output=True, text=True, timeout=600, check=False
    )


def _write(tmp_path: Path, name: str, body: Any) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(body))
    return path


STUDY = {
    "parameters": [
        {"path": FRONT_ARB, "min": 500.0, "max": 1300.0, "count": 2},
        {"path": REAR_ARB, "values": [300.0, 900.0]},
    ],
    "analysis": ymd_analysis(),
    "outputs": ["max_trim_ay_mps2", "limit_yaw_moment_Nm"],
}


def test_study_command_writes_the_result_of_the_library_call(tmp_path: Path) -> None:
    out = tmp_path / "study.json"
    spec = _write(tmp_path, "spec.json", STUDY)
    done = _cli("study", str(GT), "--spec", str(spec), "--out", str(out), "--workers", "2")
    assert done.returncode == 0, done.stderr
    written = json.loads(out.read_text())
    assert written["runner"] == "local"
    expected = to_jsonable(study_result(gt(), STUDY, base_dir=GT.parent))
    # Samples and sensitivity equal the in-process run (the executor changes no number).
    assert written["samples"] == expected["samples"]
    assert written["sensitivity"] == expected["sensitivity"]
    lines = done.stdout.splitlines()
    assert lines[0].startswith("Study of 2 parameters on RWD GT car (grid, 4 samples, ymd)")
    assert lines[1].lstrip().startswith("max_trim_ay_mps2 [R²")
    assert lines[-1] == f"written to {out}"
    assert done.stderr == ""  # no progress bar when stderr is not a terminal


def test_optimise_command_writes_the_best_setup_next_to_it(tmp_path: Path) -> None:
    spec = {
        "parameters": [{"path": "aero.balance_front", "min": 0.38, "max": 0.46}],
        "analysis": ymd_analysis(),
        "objective": {"output": "max_trim_ay_mps2", "sense": "max"},
        "constraints": [{"output": "understeer_gradient_deg_per_g", "min": 0.3, "max": 1.5}],
        "budget": 6,
        "batch": 3,
    }
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    out = tmp_path / "opt.json"
    best_path = folder / "best.json"
    done = _cli(
        "optimise",
        str(GT),
        "--spec",
        str(_write(tmp_path, "opt-spec.json", spec)),
        "--out",
        str(out),
        "--best-setup",
        str(best_path),
        "--workers",
        "1",
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    assert result["kind"] == "optimise" and len(result["evaluations"]) == 6
    assert result["runner"] == "serial"
    # The written setup loads from its own folder: its tyre path was rebased.
    setup, _ = load_setup(best_path)
    assert setup.aero.balance_front == result["best"]["values"]["aero.balance_front"]
    assert "aero.balance_front: 0.42 -> " in done.stdout
    assert "best is evaluation" in done.stdout


def test_bad_input_is_one_line_naming_the_field(tmp_path: Path) -> None:
    bad = dict(STUDY, parameters=[{"path": FRONT_ARB, "min": -5.0, "max": 500.0, "count": 2}])
    done = _cli("study", str(GT), "--spec", str(_write(tmp_path, "bad.json", bad)))
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip() == (
        f"cornerlab study: --spec parameters[0].min (-5) makes the setup invalid: "
        f"{FRONT_ARB} must be >= 0 (got -5)"
    )
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    done = _cli("optimise", str(GT), "--spec", str(broken))
    assert done.returncode == 2
    assert done.stderr.startswith(f"cornerlab optimise: --spec {broken}: invalid JSON at line 1")
    done = _cli("study", str(GT), "--spec", str(broken.with_name("missing.json")))
    assert done.returncode == 2 and "cannot read" in done.stderr
    done = _cli(
        "study", str(GT), "--spec", str(_write(tmp_path, "ok.json", STUDY)), "--workers", "0"
    )
    assert done.returncode == 2 and "--workers must be >= 1 (got 0)" in done.stderr
