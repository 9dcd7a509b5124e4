"""`cornerlab track` and `cornerlab lap`: summaries, the result JSON, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cornerlab.cli import main
from cornerlab.track import read_track
from tests.lap.conftest import SETUPS, TRACKS

GT = str(SETUPS / "rwd-gt-car.json")


def test_track_command(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "k.csv"
    assert main(["track", str(TRACKS / "circuit.csv"), "--mesh-m", "4", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "circuit: curvature track" in text and "closed" in text
    assert "13 corners, tightest radius 15.0 m" in text
    # The file holds the 4 m mesh's nodes: read on the same mesh, they come back.
    mesh = read_track(TRACKS / "circuit.csv", mesh_m=4.0)
    again = read_track(out, mesh_m=4.0)
    assert again.distance == pytest.approx(mesh.distance, abs=1e-5)
    assert main(["track", str(TRACKS / "straight.csv"), "--open"]) == 0
    assert "0 corners, tightest radius none (straight)" in capsys.readouterr().out


def test_track_command_errors(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("distance_m,curvature_1pm\n0,0\n10,0.01\n5,0\n")
    assert main(["track", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        f"cornerlab track: {bad}:4: column distance_m: 5 does not increase (previous 10 on line 3)"
    )
    assert main(["track", str(TRACKS / "circuit.csv"), "--mesh-m", "0"]) == 2
    assert "--mesh-m must be within [0.1, 50]" in capsys.readouterr().err


def test_lap_command(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "lap.json"
    # A driver circling the skidpad at a steady 60 km/h, logged against distance.
    log = tmp_path / "driver.csv"
    rows = [f"{s:.1f},60.0" for s in range(0, 252)]
    log.write_text("distance_m,speed_kph\n" + "\n".join(rows) + "\n")
    args = ["lap", GT, "--track", str(TRACKS / "skidpad.csv"), "--speeds-kph", "60,90"]
    assert main([*args, "--ax-levels", "3", "--measured", str(log), "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["kind"] == "lap" and result["track"]["name"] == "skidpad"
    assert result["setup"]["name"] == "RWD GT car" and len(result["setup"]["sha256"]) == 64
    assert result["params"]["speeds_kph"] == pytest.approx([60.0, 90.0])
    assert set(result["channels"]["limit"]) == {"lateral"}
    summary = capsys.readouterr().out
    assert f"{result['lap_time_s']:.3f} s" in summary and "sectors: 1:" in summary
    # The steady 60 km/h driver is slower than the car's limit on the circle: a grip factor
    # below 1 whose lap runs at 60 km/h, V² / R = λ a_y,max(V).
    measured = result["measured"]
    assert measured["source"] == "driver.csv" and measured["lap_time_s"] > result["lap_time_s"]
    assert 0.5 < measured["grip_factor"] < 1.0
    assert measured["fitted"]["speed_mps"][0] == pytest.approx(60 / 3.6, rel=2e-3)
    assert f"grip factor {measured['grip_factor']:.3f}" in summary


def test_lap_command_errors(capsys: pytest.CaptureFixture) -> None:
    skid = str(TRACKS / "skidpad.csv")
    assert main(["lap", GT, "--track", skid, "--mesh-m", "0.01"]) == 2
    assert "cornerlab lap: --mesh-m" in capsys.readouterr().err
    assert main(["lap", GT, "--track", skid, "--start-speed-kph", "900"]) == 2
    err = capsys.readouterr().err
    assert "cornerlab lap: --start-speed-kph must be within [0, 500] (got 900)" in err
    assert main(["lap", GT, "--track", skid, "--speeds-kph", "60"]) == 2
    assert "--speeds-kph must have 2 to 20 values (got 1)" in capsys.readouterr().err
    assert main(["lap", GT, "--track", str(TRACKS / "missing.csv")]) == 2
    assert "missing.csv: cannot read" in capsys.readouterr().err
