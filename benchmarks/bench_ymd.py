"""YMD solver speed: vectorised fast path against the per-point reference path, one run.

Prints, for the GT reference setup on a 41 x 41 grid (beta, steer +-8 deg) at 100 km/h:
the wall time of the vectorised YMD in-process, the per-point time of the fast and of the
reference path, and their ratio; then the cost of the kinematic/spring/aero tables (the tabled
GT example against the linear one). Run by hand: `.venv/bin/python benchmarks/bench_ymd.py`.
Figures are ratios measured in the same run, since machines are noisy.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cornerlab.setup import load_setup, to_vehicle
from cornerlab.solver import solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.vehicle import Vehicle
from cornerlab.ymd import yaw_moment_diagram

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "setups"
SPEED = 100 / 3.6
GRID = np.radians(np.linspace(-8, 8, 41))
REPEATS = 3
REFERENCE_POINTS = 60  # a spread subset of the grid: the reference path is ~100x slower


def load(name: str) -> Vehicle:
    setup, base = load_setup(EXAMPLES / name)
    return to_vehicle(setup, base_dir=base)


def best_of(fn, repeats: int = REPEATS) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    gt = load("rwd-gt-car.json")
    n = GRID.size**2
    wall = best_of(lambda: yaw_moment_diagram(gt, SPEED, GRID, GRID, tangential_accel=0.0))
    pts, metrics = yaw_moment_diagram(gt, SPEED, GRID, GRID, tangential_accel=0.0)
    solve_only = best_of(
        lambda: solve_points(gt, SPEED, GRID[:, None], GRID[None, :], tangential_accel=0.0)
    )

    rng = np.random.default_rng(0)
    pick = rng.choice(n, REFERENCE_POINTS, replace=False)
    b, d = np.meshgrid(GRID, GRID, indexing="ij")
    model = VehicleModel(gt)
    t0 = time.perf_counter()
    ref = solve_points(
        model, SPEED, b.ravel()[pick], d.ravel()[pick], tangential_accel=0.0, method="reference"
    )
    ref_per_point = (time.perf_counter() - t0) / REFERENCE_POINTS
    fast_per_point = solve_only / n
    agree = np.nanmax(
        np.abs(ref.yaw_moment - pts.yaw_moment.ravel()[pick]) / np.nanmax(np.abs(pts.yaw_moment))
    )

    print(f"GT car, 41 x 41 YMD at 100 km/h, constant speed (a_t = 0), best of {REPEATS}")
    print(
        f"  vectorised YMD wall time        {wall:8.3f} s  ({pts.converged.mean():.1%} converged)"
    )
    print(f"  of which the grid solve         {solve_only:8.3f} s  (metrics: trim, limits, K)")
    print(f"  fast path per point             {fast_per_point * 1e3:8.3f} ms")
    print(
        f"  reference path per point        {ref_per_point * 1e3:8.3f} ms  (of {REFERENCE_POINTS})"
    )
    print(f"  ratio reference / fast          {ref_per_point / fast_per_point:8.0f} x")
    print(f"  largest |N| difference / max|N| {agree:8.1e}")
    print(f"  max trimmed ay {metrics.max_trim_ay:.2f} m/s^2")

    tabled_path = EXAMPLES / "gt-car-tabled.json"
    if tabled_path.exists():
        tabled = load("gt-car-tabled.json")
        wall_t = best_of(
            lambda: yaw_moment_diagram(tabled, SPEED, GRID, GRID, tangential_accel=0.0)
        )
        solve_t = best_of(
            lambda: solve_points(tabled, SPEED, GRID[:, None], GRID[None, :], tangential_accel=0.0)
        )
        pts_t, _ = yaw_moment_diagram(tabled, SPEED, GRID, GRID, tangential_accel=0.0)
        print(f"Tabled GT car (kinematics, springs, ARB, aero map), same grid, best of {REPEATS}")
        share = pts_t.converged.mean()
        print(f"  vectorised YMD wall time        {wall_t:8.3f} s  ({share:.1%} converged)")
        print(f"  cost of the tables, YMD         {wall_t / wall - 1:+8.1%}")
        print(f"  cost of the tables, grid solve  {solve_t / solve_only - 1:+8.1%}")


if __name__ == "__main__":
    main()
