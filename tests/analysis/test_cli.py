"""`cornerlab gg`, `wt`, `handling` and `telemetry`: result JSON, summaries, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cornerlab import compute
from cornerlab.cli import main
from cornerlab.setup import vehicle_from_file
from tests.analysis.conftest import EXAMPLES, TELEMETRY

FS = str(EXAMPLES / "formula-student.json")
GT = str(EXAMPLES / "rwd-gt-car.json")


def test_wt_command_writes_the_job_result(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "wt.json"
    assert main(["wt", GT, "--speed-kph", "100", "--ay-mps2", "8", "--out", str(out)]) == 0
    written = json.loads(out.read_text())
    # The command line and a REST job call the same compute.run: identical bodies.
    job = compute.run("wt", vehicle_from_file(GT), {"speed_kph": 100.0, "ay_mps2": 8.0})
    assert written["linear"] == job["linear"] and written["solver"] == job["solver"]
    assert written["setup"]["name"] == "RWD GT car" and len(written["setup"]["sha256"]) == 64
    summary = capsys.readouterr().out
    assert "LLTD" in summary and str(out) in summary


def test_gg_command_with_telemetry(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "gg.json"
    args = [
        "gg",
        FS,
        "--speed-kph",
        "60,80",
        "--ax-levels",
        "1",
        "--telemetry",
        str(TELEMETRY),
        "--accel-unit",
        "g",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    result = json.loads(out.read_text())
    assert result["kind"] == "gg" and [e["speed_kph"] for e in result["envelopes"]] == [60, 80]
    # One level (a_t = 0): braking, left, drive, right.
    assert [e["side"] for e in result["envelopes"]] == [["braking", "left", "drive", "right"]] * 2
    t = result["telemetry"]
    assert t["samples"] == 221 and len(t["usage"]) == 221 and t["units"]["ax"] == "g"
    summary = capsys.readouterr().out
    assert "lateral" in summary and "usage median" in summary

    # The same overlay on the saved result.
    again = tmp_path / "again.json"
    assert main(["telemetry", str(out), str(TELEMETRY), "--out", str(again)]) == 0
    assert json.loads(again.read_text())["telemetry"]["usage"] == t["usage"]


def test_handling_command(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "h.json"
    assert main(["handling", GT, "--radius-m", "100", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["kind"] == "handling" and [c["radius_m"] for c in result["circular"]] == [100]
    assert "circle R 100 m" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["wt", GT, "--speed-kph", "100", "--ay-mps2", "80"], "ay_mps2 must be within"),
        (["wt", GT, "--speed-kph", "1:2:3", "--ay-mps2", "8"], "--speed-kph must be one value"),
        (["gg", GT, "--speed-kph", "60,fast"], "--speed-kph must be a comma-separated"),
        (["gg", GT, "--speed-kph", "60", "--ax-levels", "99"], "ax_levels must be an integer"),
        (["handling", GT, "--radius-m", "0"], "radius_m[0] must be within"),
        (["telemetry", str(TELEMETRY), str(TELEMETRY)], "is not JSON"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(
    args: list[str], words: str, capsys: pytest.CaptureFixture
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err


def test_bad_telemetry_names_the_column(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    gg = tmp_path / "gg.json"
    gg.write_text(
        json.dumps(
            {
                "kind": "gg",
                "setup": {"name": "x"},
                "envelopes": [
                    {"speed_mps": 20.0, "ax_mps2": [-10, 0, 8, 0], "ay_mps2": [0, 9, 0, -9]}
                ],
            }
        )
    )
    log = tmp_path / "log.csv"
    log.write_text("ax_g,speed_kph\n0.1,50\n")
    assert main(["telemetry", str(gg), str(log)]) == 2
    assert "telemetry ay: no ay column" in capsys.readouterr().err
