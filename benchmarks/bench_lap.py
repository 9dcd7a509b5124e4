"""Lap time on a known path: the cost of each stage, one run.

Prints, for the GT reference setup on the example circuit (`examples/tracks/circuit.csv`,
5.94 km): the full-throttle scan (d(V) and top speed), the g-g envelopes of the default speed
set, the g-g-V's tables (best of 3), the lap itself on a 2 m mesh (best of 5, and per km),
`--states` (the trims of every node); then the wall time of the command line, `cornerlab lap`
with and without `--states`, including interpreter start and imports. Run by hand:
`.venv/bin/python benchmarks/bench_lap.py`. Times are the best of the repeats; the machine's
other load moves them, so compare the stages of one run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from cornerlab.lap import lap_states, quasi_steady_lap
from cornerlab.lap_envelope import (
    compute_envelopes,
    ggv_from_envelopes,
    lap_speeds,
    throttle_scan,
)
from cornerlab.setup import vehicle_from_file
from cornerlab.track import read_track

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "examples" / "setups" / "rwd-gt-car.json"
TRACK = ROOT / "examples" / "tracks" / "circuit.csv"
LAP_REPEATS = 5


def timed(fn):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    vehicle = vehicle_from_file(SETUP)
    track = read_track(TRACK)
    scan, t_scan = timed(lambda: throttle_scan(vehicle))
    speeds = lap_speeds(scan.top_speed)
    (envelopes, notes), t_env = timed(lambda: compute_envelopes(vehicle, speeds))
    # The first build also imports scipy.interpolate: the best of three is the tables' cost.
    builds = [timed(lambda: ggv_from_envelopes(envelopes, scan, warnings=notes)) for _ in range(3)]
    ggv = builds[0][0]
    t_tables = min(t for _, t in builds)
    laps = [timed(lambda: quasi_steady_lap(track, ggv)) for _ in range(LAP_REPEATS)]
    lap = laps[0][0]
    t_lap = min(t for _, t in laps)
    _, t_states = timed(lambda: lap_states(vehicle, lap, ggv))
    nodes = track.distance.size
    print(f"GT car on {TRACK.name}: {track.length:.0f} m, {nodes} nodes at {track.mesh:.3f} m")
    print(f"  lap time {lap.lap_time:.3f} s; top speed {scan.top_speed * 3.6:.1f} km/h")
    print(f"  full-throttle scan ({scan.speed.size} speeds)     {t_scan:7.2f} s")
    print(
        f"  envelopes ({len(envelopes)} of {speeds.size} speeds, 9 levels) {t_env:7.2f} s "
        f"({t_env / max(len(envelopes), 1):.2f} s per speed)"
    )
    print(f"  g-g-V tables (best of 3)               {t_tables * 1e3:7.1f} ms")
    print(
        f"  lap (best of {LAP_REPEATS})                         {t_lap * 1e3:7.1f} ms "
        f"({t_lap * 1e3 / (track.length / 1000):.1f} ms per km, "
        f"{t_lap / nodes * 1e6:.1f} us per node)"
    )
    print(f"  states ({nodes} trims)                  {t_states:7.2f} s")
    for note in notes:
        print(f"  note: {note}")
    script = Path(sys.executable).with_name("cornerlab")
    cli = [str(script), "lap", str(SETUP), "--track", str(TRACK)]
    for extra in ([], ["--states"]):
        t0 = time.perf_counter()
        subprocess.run([*cli, *extra, "--out", "/dev/null"], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        print(f"  cornerlab lap {' '.join(extra) or '(no states)':12s}        {wall:7.2f} s wall")


if __name__ == "__main__":
    main()
