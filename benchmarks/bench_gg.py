"""g-g-V speed: the GT reference setup at 60/160/250 km/h with 9 levels (issue 12's case), and a
sweep from 5 km/h to the top speed in 5 km/h steps with the pure-lateral level only, all speeds
in one call and one speed per call (issue 17's test). Run by hand:
`.venv/bin/python benchmarks/bench_gg.py [--quick]`; the three-speed case prints CPU and wall
time in process, min of 3, with the solver calls, points and model evaluations of one run
(--quick stops there; the sweeps are one run each: they take tens of seconds)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab import solver
from cornerlab.gg import gg_envelopes, top_speed
from cornerlab.setup import vehicle_from_file
from cornerlab.solver.model import VehicleModel
from cornerlab.units import KPH_PER_MPS, MPS_PER_KPH

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "setups"
REPEATS = 3


def _counted(run: Callable[[], Any]) -> dict[str, int]:
    """Solver calls (`solve_flat`), their points and model evaluations (calls, rows) of `run`."""
    counts = {"solver calls": 0, "points": 0, "evaluations": 0, "evaluated rows": 0}
    solve_flat, evaluate = solver.solve_flat, VehicleModel.evaluate

    def counting_solve(model: Any, inputs: Any, *args: Any, **kwargs: Any) -> Any:
        counts["solver calls"] += 1
        counts["points"] += inputs.speed.size
        return solve_flat(model, inputs, *args, **kwargs)

    def counting_evaluate(self: Any, x: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        counts["evaluations"] += 1
        counts["evaluated rows"] += x.shape[0]
        return evaluate(self, x, *args, **kwargs)

    solver.solve_flat = counting_solve  # type: ignore[assignment]
    VehicleModel.evaluate = counting_evaluate  # type: ignore[method-assign]
    try:
        run()
    finally:
        solver.solve_flat = solve_flat
        VehicleModel.evaluate = evaluate  # type: ignore[method-assign]
    return counts


def main() -> None:
    gt = vehicle_from_file(EXAMPLES / "rwd-gt-car.json")
    speeds = np.array([60.0, 160.0, 250.0]) * MPS_PER_KPH
    cpu, wall = [], []
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter(), time.process_time()
        gg_envelopes(gt, speeds, ax_levels=9)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    print(
        f"GT car g-g-V at 60/160/250 km/h, 9 levels: {min(cpu):.2f} s CPU, {min(wall):.2f} s "
        f"wall (min of {REPEATS}; target <= 1.5 s)"
    )
    counts = _counted(lambda: gg_envelopes(gt, speeds, ax_levels=9))
    print("  " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if "--quick" in sys.argv:
        return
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
