"""Tracks: the three input forms, resampling, smoothing, and an error for each bad file."""

from __future__ import annotations

import math
import runpy
from pathlib import Path

import numpy as np
import pytest

from cornerlab.track import (
    MAX_CURVATURE,
    TrackError,
    corners,
    curvature_csv,
    parse_track,
    read_track,
    resample,
    track_from_curvature,
)
from tests.lap.conftest import TRACKS


def circle_centreline(radius: float, spacing: float, *, noise: float = 0.0) -> str:
    """A counter-clockwise circle in the TUMFTM layout (header as a comment, first point not
    repeated), with optional seeded position noise [m]."""
    n = round(2 * math.pi * radius / spacing)
    a = np.arange(n) * 2 * math.pi / n
    rng = np.random.default_rng(7)
    x = radius * np.cos(a) + rng.normal(0, noise, n) if noise else radius * np.cos(a)
    y = radius * np.sin(a) + rng.normal(0, noise, n) if noise else radius * np.sin(a)
    rows = [f"{p:.5f},{q:.5f},5.0,5.0" for p, q in zip(x, y, strict=True)]
    return "# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "\n".join(rows) + "\n"


# -- the example tracks ---------------------------------------------------------------------------
def test_example_tracks_are_what_the_generator_writes(tmp_path: Path) -> None:
    # The examples are written by the project's own script, not hand-edited or downloaded.
    runpy.run_path(str(TRACKS / "make_tracks.py"), run_name="make_tracks")["main"](tmp_path)
    for name in ("skidpad", "oval", "circuit", "straight"):
        assert (tmp_path / f"{name}.csv").read_bytes() == (TRACKS / f"{name}.csv").read_bytes()


def test_example_circuit() -> None:
    track = read_track(TRACKS / "circuit.csv")
    assert track.form == "curvature" and track.closed
    assert 5000 < track.length < 6500  # "some 5 km"
    # The generator closes the path exactly (heading -360 deg, end on the start); the
    # trapezoidal positions of a 2 m mesh close it to millimetres.
    assert track.turn == pytest.approx(-2 * math.pi, abs=1e-4)
    assert math.hypot(track.x[-1] - track.x[0], track.y[-1] - track.y[0]) < 0.05
    found = corners(track)
    assert len(found) == 13
    radii = sorted(c.radius_m for c in found)
    assert radii[0] == pytest.approx(15.0, rel=1e-6) and radii[-1] > 200  # slow and fast
    assert [s for s in np.unique(track.sector)] == [1, 2, 3]
    assert track.warnings == ()


def test_example_skidpad_oval_straight() -> None:
    skid = read_track(TRACKS / "skidpad.csv")
    assert skid.length == pytest.approx(2 * math.pi * 40.0, rel=1e-5)
    # A constant κ is kept exactly by the cell means.
    np.testing.assert_allclose(skid.curvature, 1 / 40.0, rtol=1e-12)
    oval = read_track(TRACKS / "oval.csv")
    assert oval.form == "centreline" and len(corners(oval)) == 2
    # Its 80 m arcs: the spline through points 5 m apart and the 5 m Gaussian keep the radius
    # within 1 % (the design's spirals are 20 m long, so the arc middles are clean).
    arc = oval.curvature[oval.curvature > 0.9 / 80.0]
    assert np.median(arc) == pytest.approx(1 / 80.0, rel=0.01)
    assert oval.turn == pytest.approx(2 * math.pi, abs=1e-3)
    straight = read_track(TRACKS / "straight.csv", closed=False)
    assert straight.length == 1000.0 and not straight.closed and corners(straight) == []
    # Left closed, the straight warns that a circuit turns through 360 degrees.
    assert any("--open" in w for w in read_track(TRACKS / "straight.csv").warnings)


# -- resampling -----------------------------------------------------------------------------------
def test_resampling_keeps_the_heading_of_every_corner() -> None:
    # A 90 deg corner of 20 m radius with a curvature step: the cell means turn the path by the
    # profile's own heading change whatever the mesh.
    s = np.array([0.0, 100.0, 100.0 + 1e-6, 100.0 + 10 * math.pi, 100.0 + 10 * math.pi + 1e-6])
    s = np.append(s, 250.0)
    k = np.array([0.0, 0.0, 0.05, 0.05, 0.0, 0.0])
    for mesh in (0.5, 2.0, 7.0):
        t = resample(s, k, closed=False, mesh_m=mesh)
        assert t.turn == pytest.approx(math.pi / 2, rel=1e-6)
        assert t.mesh <= mesh and t.distance[-1] == pytest.approx(250.0)


def test_closed_track_node_n_is_node_0() -> None:
    t = read_track(TRACKS / "circuit.csv", mesh_m=3.0)
    assert t.curvature[-1] == t.curvature[0] and t.sector[-1] == t.sector[-2]
    assert t.distance.size - 1 == math.ceil(t.length / 3.0)


def test_curvature_csv_round_trip(tmp_path: Path) -> None:
    t = read_track(TRACKS / "circuit.csv")
    path = tmp_path / "resampled.csv"
    path.write_text(curvature_csv(t))
    again = read_track(path)
    # The same mesh spacing again: the cell means of a piecewise-linear κ between nodes differ
    # from the node values by the curvature's second difference, so the corners are kept
    # (heading to 1e-6) and every node to a few per cent of the largest |κ|.
    assert again.length == pytest.approx(t.length, rel=1e-9)
    assert again.turn == pytest.approx(t.turn, abs=1e-6)
    assert np.max(np.abs(again.curvature - t.curvature)) < 0.05 * np.max(np.abs(t.curvature))
    assert np.array_equal(again.sector, t.sector)


def test_mirrored_track() -> None:
    t = read_track(TRACKS / "circuit.csv")
    m = t.mirrored()
    assert np.array_equal(m.curvature, -t.curvature) and m.turn == pytest.approx(-t.turn)
    assert [c.turn_deg for c in corners(m)] == pytest.approx([-c.turn_deg for c in corners(t)])


# -- centreline smoothing --------------------------------------------------------------------------
def test_centreline_circle_radius() -> None:
    exact = parse_track(circle_centreline(50.0, 5.0), path="circle.csv")
    assert exact.length == pytest.approx(2 * math.pi * 50.0, rel=1e-4)
    np.testing.assert_allclose(exact.curvature, 1 / 50.0, rtol=1e-3)
    # 2 cm of position noise on points 5 m apart: the raw spline curvature swings by tens of
    # per cent; the 5 m Gaussian keeps every node within 10 % and the mean within 0.5 %.
    noisy = parse_track(circle_centreline(50.0, 5.0, noise=0.02), path="circle.csv")
    assert np.max(np.abs(noisy.curvature * 50.0 - 1)) < 0.10
    assert np.mean(noisy.curvature) * 50.0 == pytest.approx(1.0, rel=5e-3)
    raw = parse_track(circle_centreline(50.0, 5.0, noise=0.02), smoothing_length_m=0.0)
    assert np.max(np.abs(raw.curvature * 50.0 - 1)) > 0.2  # what the smoothing is for


def test_centreline_with_a_repeated_first_point_and_a_plain_header() -> None:
    text = circle_centreline(30.0, 4.0).splitlines()
    body = [*text[1:], text[1]]  # the first point again at the end
    t = parse_track("x_m,y_m\n" + "\n".join(r.rsplit(",", 2)[0] for r in body))
    assert t.length == pytest.approx(2 * math.pi * 30.0, rel=1e-3)


def test_open_centreline() -> None:
    x = np.linspace(0, 300, 61)
    text = "x_m,y_m\n" + "\n".join(f"{a},{0.001 * a**2}" for a in x)
    t = parse_track(text, closed=False)
    assert not t.closed and t.length == pytest.approx(
        float(np.sum(np.hypot(np.diff(x), np.diff(0.001 * x**2)))), rel=1e-4
    )


# -- logged laps ----------------------------------------------------------------------------------
def logged_circle(radius: float, speed_kph: float, *, yaw: bool = False) -> str:
    """A logged lap of a circle at constant speed, 10 Hz, with time, speed in km/h, ay in g
    (or the yaw rate in deg/s)."""
    v = speed_kph / 3.6
    n = round(2 * math.pi * radius / v * 10)
    rows = []
    for i in range(n + 1):
        if yaw:
            rows.append(f"{i / 10:.2f},{speed_kph:.3f},{math.degrees(v / radius):.6f}")
        else:
            rows.append(f"{i / 10:.2f},{speed_kph:.3f},{v**2 / radius / 9.80665:.6f}")
    header = "time_s,speed_kph,yaw_rate_degps" if yaw else "time [s],speed [km/h],ay [g]"
    return "# logged\n" + header + "\n" + "\n".join(rows) + "\n"


@pytest.mark.parametrize("yaw", [False, True])
def test_logged_lap_curvature_and_measured_trace(yaw: bool) -> None:
    t = parse_track(logged_circle(60.0, 72.0, yaw=yaw), path="log.csv")
    assert t.form == "logged"
    # κ = ay / V² (or r / V) of a constant circle: exact up to the 6-digit log values.
    np.testing.assert_allclose(t.curvature, 1 / 60.0, rtol=1e-5)
    # The log holds whole 0.1 s samples: its distance is V times its last time stamp.
    assert t.length == pytest.approx(20.0 * round(2 * math.pi * 60.0 / 20.0 * 10) / 10, rel=1e-9)
    assert t.measured is not None and t.measured.time is not None
    np.testing.assert_allclose(t.measured.speed, 20.0, rtol=1e-6)


def test_synthetic_telemetry_log_reads_as_a_logged_track() -> None:
    log = TRACKS.parent / "telemetry" / "synthetic-gt-lap.csv"
    t = read_track(log, closed=False)
    assert t.form == "logged" and t.length > 1000
    assert np.max(np.abs(t.curvature)) < MAX_CURVATURE


# -- errors ---------------------------------------------------------------------------------------
def _error(text: str, **options: object) -> TrackError:
    with pytest.raises(TrackError) as info:
        parse_track(text, path="bad.csv", **options)  # type: ignore[arg-type]
    return info.value


def test_error_too_few_points() -> None:
    e = _error("distance_m,curvature_1pm\n0,0\n")
    assert (e.path, e.line) == ("bad.csv", 2) and "at least 2" in str(e)
    e = _error("x_m,y_m\n0,0\n1,0\n1,1\n")
    assert "at least 5" in str(e) and str(e).startswith("bad.csv:4:")
    e = _error("time_s,speed_kph,ay_g\n0,100,0.1\n1,100,0.1\n")
    assert "at least 10" in str(e)


def test_error_non_increasing_distance() -> None:
    e = _error("# c\ndistance_m,curvature_1pm\n0,0\n10,0.01\n10,0.02\n20,0\n")
    assert (e.line, e.column) == (5, "distance_m")
    assert str(e) == "bad.csv:5: column distance_m: 10 does not increase (previous 10 on line 4)"


def test_error_open_centreline_when_closed() -> None:
    x = np.linspace(0, 300, 31)
    text = "x_m,y_m\n" + "\n".join(f"{a},0" for a in x)
    e = _error(text)
    assert e.line == 32 and e.column == "x_m,y_m"
    assert "does not close" in str(e) and "300.0 m from the first" in str(e)
    assert "--open" in str(e)
    assert parse_track(text, closed=False).length == pytest.approx(300.0, rel=1e-6)


def test_error_curvature_beyond_a_third() -> None:
    e = _error("distance_m,curvature_1pm\n0,0\n5,0.5\n10,0\n")
    assert (e.line, e.column) == (3, "curvature_1pm")
    assert "0.5 1/m exceeds 0.3333 1/m" in str(e) and "radius of 2 m" in str(e)
    # A centreline with a 2 m radius bend: named at the source point nearest the bend.
    a = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    text = "x_m,y_m\n" + "\n".join(f"{2 * math.cos(b)},{2 * math.sin(b)}" for b in a)
    e = _error(text)
    assert e.column == "x_m,y_m" and e.line is not None and 2 <= e.line <= 41


def test_error_nan_and_text_cells() -> None:
    e = _error("distance_m,curvature_1pm\n0,0\n5,nan\n10,0\n")
    assert (e.line, e.column) == (3, "curvature_1pm") and "not a finite number" in str(e)
    e = _error("x_m,y_m\n0,0\n1,x\n")
    assert (e.line, e.column) == (3, "y_m") and "'x' is not a number" in str(e)


def test_error_bad_sector_and_unknown_header_and_units() -> None:
    e = _error("distance_m,curvature_1pm,sector\n0,0,1\n5,0,3\n10,0,3\n")
    assert (e.line, e.column) == (3, "sector")
    e = _error("a,b\n1,2\n")
    assert e.line == 1 and "names no track form" in str(e)
    e = _error("time_s,speed [mph],ay_g\n" + "\n".join(f"{i},50,0.1" for i in range(12)))
    assert e.column == "speed [mph]" and "unit 'mph'" in str(e)
    e = _error("time_s,speed,ay_g\n" + "\n".join(f"{i},250,0.1" for i in range(12)))
    assert "looks like km/h" in str(e)
    e = _error("")
    assert "empty" in str(e)


def test_track_from_curvature_checks_like_a_file() -> None:
    with pytest.raises(TrackError, match="does not increase"):
        track_from_curvature([0, 10, 5], [0, 0, 0], closed=False)
    with pytest.raises(TrackError, match="exceeds"):
        track_from_curvature([0, 10], [0, 1.0], closed=False)


def test_read_track_names_an_unreadable_file(tmp_path: Path) -> None:
    with pytest.raises(TrackError, match="cannot read"):
        read_track(tmp_path / "missing.csv")
