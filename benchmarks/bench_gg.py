"""g-g-V speed: the GT reference setup at 60/160/250 km/h with 9 levels (issue 12's case), and a
sweep from 5 km/h to the top speed in 5 km/h steps with the pure-lateral level only, all speeds
in one call and one speed per call (issue 17's test). Run by hand:
`.venv/bin/python benchmarks/bench_gg.py`; figures are wall times in process, min of 3 for the
three-speed case (one run of each sweep: they take tens of seconds)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cornerlab.gg import gg_envelopes, top_speed
from cornerlab.setup import vehicle_from_file
from cornerlab.units import KPH_PER_MPS, MPS_PER_KPH

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "setups"
REPEATS = 3


def main() -> None:
    gt = vehicle_from_file(EXAMPLES / "rwd-gt-car.json")
    speeds = np.array([60.0, 160.0, 250.0]) * MPS_PER_KPH
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        gg_envelopes(gt, speeds, ax_levels=9)
        times.append(time.perf_counter() - t0)
    print(f"GT car g-g-V at 60/160/250 km/h, 9 levels: {min(times):.2f} s (best of {REPEATS})")
    t0 = time.perf_counter()
    v_max = top_speed(gt)
    print(f"  top speed {v_max * KPH_PER_MPS:.1f} km/h in {time.perf_counter() - t0:.2f} s")
    sweep = np.arange(5.0, v_max * KPH_PER_MPS + 1e-9, 5.0) * MPS_PER_KPH
    t0 = time.perf_counter()
    gg_envelopes(gt, sweep, ax_levels=1)
    many = time.perf_counter() - t0
    t0 = time.perf_counter()
    for v in sweep:
        gg_envelopes(gt, [v], ax_levels=1)
    one = time.perf_counter() - t0
    print(
        f"  5 km/h to top speed ({sweep.size} speeds, pure-lateral level): "
        f"{many:.1f} s in one call, {one:.1f} s one speed per call"
    )


if __name__ == "__main__":
    main()
