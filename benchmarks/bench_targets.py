"""Every target of issue 12 in one run, min of 3, with the machine-independent ratio.

Prints, for the RWD GT reference setup at 100 km/h (beta, steer +-8 deg) unless said otherwise:

- one whole-car tyre evaluation (four tyres, forces only) at 41 x 41 points, and the grid
  solve's time over it: tyre-evaluation equivalents per converged point (target <= 12);
- the 41 x 41 grid solve and full YMD per point (<= 20 and <= 30 us), the tabled GT car over the
  plain one (<= 1.25 x), an 11 x 11 grid's per-point cost over an 81 x 81 one's (<= 3 x);
- `cornerlab ymd` 41 x 41 and one point, wall time with interpreter start and byte code cached
  (<= 0.6 / 0.35 s);
- g-g-V at 60/160/250 km/h, 9 levels, in process (<= 1.5 s);
- a sweep's cost per added 17 x 17 setup (<= 15 ms);
- peak traced memory of an 81 x 81 YMD above the imports (<= 50 MiB);
- with `--service`: the service on a warm pool, 41 x 41 POST to downloaded result (<= 0.5 s);
- with `--dask`: a 1,000-setup 17 x 17 study on a two-worker Dask LocalCluster, end to end
  (cluster start-up excluded, one run: <= 15 s).

Run by hand: `.venv/bin/python benchmarks/bench_targets.py [--service] [--dask]`. The load
average is printed before and after: the machine is shared, so read the ratios first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab.gg import gg_envelopes
from cornerlab.setup import vehicle_from_file
from cornerlab.solver import solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.units import MPS_PER_KPH, RAD_PER_DEG
from cornerlab.vehicle import Vehicle
from cornerlab.ymd import yaw_moment_diagram

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "setups"
SETUP = EXAMPLES / "rwd-gt-car.json"
SPEED = 100.0 * MPS_PER_KPH
REPEATS = 3
CLI = [sys.executable, "-c", "import sys; from cornerlab.cli import main; sys.exit(main())"]
SWEEP_YMD = {
    "speed_kph": 160.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "tangential_accel_mps2": 0.0,
}
SWEEP_PARAMETER = "suspension.front.arb_roll_stiffness_Nm_per_deg"


CLOCK = time.perf_counter
"""The in-process figures' clock: wall time, or with `--cpu` this thread's CPU time (on a shared
or noisy virtual machine the time the process is descheduled does not count)."""


def best_of(fn: Any, repeats: int | None = None, clock: Any = None) -> float:
    clock = clock or CLOCK
    times = []
    for _ in range(repeats or REPEATS):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)


def grid(count: int) -> np.ndarray:
    return np.linspace(-8.0, 8.0, count) * RAD_PER_DEG


def grid_solve(vehicle: Vehicle | VehicleModel, count: int, generic: bool = False) -> Any:
    """The count x count grid; with `generic` as flat arrays, which are no product grid: every
    point starts from the generic guess (no continuation, `solve_flat`)."""
    g = grid(count)
    if generic:
        beta, steer = (a.reshape(-1) for a in np.meshgrid(g, g, indexing="ij"))
        return solve_points(vehicle, SPEED, beta, steer, tangential_accel=0.0)
    return solve_points(vehicle, SPEED, g[:, None], g[None, :], tangential_accel=0.0)


def tyre_evaluation(model: VehicleModel, count: int) -> float:
    """Seconds of one whole-car tyre evaluation (four tyres, forces) at count^2 points, at the
    converged states of the grid."""
    pts = grid_solve(model, count)
    ok = pts.converged.reshape(-1)
    fz = pts.fz.reshape(-1, 4)[ok]
    reps = int(np.ceil(count**2 / max(fz.shape[0], 1)))
    take = slice(0, count**2)
    fz = np.tile(fz, (reps, 1))[take]
    kappa = np.tile(pts.kappa.reshape(-1, 4)[ok], (reps, 1))[take]
    alpha = np.tile(pts.alpha.reshape(-1, 4)[ok], (reps, 1))[take]
    gamma = np.tile(pts.gamma.reshape(-1, 4)[ok], (reps, 1))[take]
    speed = np.full_like(fz, SPEED)
    return best_of(lambda: model._tyres(fz, kappa, alpha, gamma, speed, False), 7)


def evaluation_counts(
    vehicle: Vehicle, count: int, generic: bool = False
) -> tuple[float, float, float]:
    """Per converged point of a count^2 grid solve: rows through the tyre models (one row =
    one car, four wheels), rows of equation evaluations (tyres or their linearisation), and
    the number of evaluation calls (the fixed cost's multiplier)."""
    model = VehicleModel(vehicle)
    tyre_rows = [0]
    rows = [0, 0]
    tyres, evaluate = model._tyres, model.evaluate

    def counted_tyres(fz: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        tyre_rows[0] += fz.shape[0]
        return tyres(fz, *args, **kwargs)

    def counted_evaluate(x: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        rows[0] += x.shape[0]
        rows[1] += 1
        return evaluate(x, *args, **kwargs)

    model._tyres = counted_tyres  # type: ignore[method-assign]
    model.evaluate = counted_evaluate  # type: ignore[method-assign]
    converged = max(int(grid_solve(model, count, generic).converged.sum()), 1)
    return tyre_rows[0] / converged, rows[0] / converged, float(rows[1])


def cli_ymd(one_point: bool, pycache: str) -> float:
    """Wall seconds of `cornerlab ymd`, interpreter start included, with byte code cached as
    an installed package has it (in `pycache`, written by a first run)."""
    g = ["--beta-deg=1", "--steer-deg=2"] if one_point else ["--beta-deg=-8:8:41"]
    if not one_point:
        g.append("--steer-deg=-8:8:41")
    args = [*CLI, "ymd", str(SETUP), "--speed-kph", "100", *g]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = pycache

    def run() -> None:
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env=env)

    run()
    return best_of(run, clock=time.perf_counter)  # a subprocess: wall time always


def sweep_per_setup() -> float:
    """Seconds per added 17 x 17 setup: (9-value sweep - 1-value sweep) / 8."""
    from cornerlab import kinds

    body = json.loads(SETUP.read_text())
    context = kinds.RunContext(setup=body, base_dir=SETUP.parent)

    def run(values: list[float]) -> None:
        kinds.run("sweep", context, {**SWEEP_YMD, "parameter": SWEEP_PARAMETER, "values": values})

    run([900.0])
    one = best_of(lambda: run([900.0]))
    many = best_of(lambda: run(list(np.linspace(500.0, 1300.0, 9))))
    return (many - one) / 8.0


def peak_memory() -> float:
    """Peak traced MiB of an 81 x 81 YMD (tracemalloc follows numpy's buffers)."""
    gt = vehicle_from_file(SETUP)
    g = grid(81)
    yaw_moment_diagram(gt, SPEED, g[:1], g[:1], tangential_accel=0.0)
    tracemalloc.start()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    yaw_moment_diagram(gt, SPEED, g, g, tangential_accel=0.0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return (peak - base) / 2**20


def dask_study() -> tuple[float, float, int]:
    """A 1,000-setup 17 x 17 YMD study (lhs over two parameters) on a two-worker LocalCluster:
    wall seconds end to end, cluster start-up seconds, samples done."""
    import dask
    import distributed

    from cornerlab.parallel import DaskExecutor
    from cornerlab.study import study_result

    spec = {
        "parameters": [
            {"path": SWEEP_PARAMETER, "min": 300.0, "max": 1500.0},
            {"path": "aero.balance_front", "min": 0.36, "max": 0.50},
        ],
        "design": "lhs",
        "samples": 1000,
        "seed": 1,
        "analysis": {"kind": "ymd", "params": SWEEP_YMD},
        "outputs": ["max_trim_ay_mps2", "limit_yaw_moment_Nm"],
        "tornado": False,
    }
    t0 = time.perf_counter()
    # As the deployed workers run (docker-compose.yml): without the statistical profiler.
    dask.config.set({"distributed.worker.profile.enabled": False})
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    client.run(lambda: __import__("cornerlab.study"))
    startup = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        result = study_result(
            json.loads(SETUP.read_text()),
            spec,
            base_dir=SETUP.parent,
            executor=DaskExecutor(client),
        )
        wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    return wall, startup, int(result["summary"]["done"])


def row(what: str, figure: str, target: str) -> None:
    print(f"  {what:<52} {figure:>14}   {target}")


def main() -> None:
    global CLOCK, REPEATS
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--service", action="store_true", help="also time the service")
    parser.add_argument("--dask", action="store_true", help="also run the 1,000-setup study")
    parser.add_argument(
        "--cpu", action="store_true", help="in-process figures in thread CPU time, not wall"
    )
    parser.add_argument("--repeats", type=int, default=REPEATS, help="runs per figure (min)")
    args = parser.parse_args()
    if args.cpu:
        CLOCK = time.thread_time
    REPEATS = args.repeats
    load_before = os.getloadavg()
    gt = vehicle_from_file(SETUP)
    tabled = vehicle_from_file(EXAMPLES / "gt-car-tabled.json")
    model = VehicleModel(gt)
    g41 = grid(41)

    tyre41 = tyre_evaluation(model, 41)
    solve41 = best_of(lambda: grid_solve(gt, 41))
    pts = grid_solve(gt, 41)
    converged = int(pts.converged.sum())
    ymd41 = best_of(lambda: yaw_moment_diagram(gt, SPEED, g41, g41, tangential_accel=0.0))
    solve_tabled = best_of(lambda: grid_solve(tabled, 41))
    ymd_tabled = best_of(lambda: yaw_moment_diagram(tabled, SPEED, g41, g41, tangential_accel=0.0))
    tyre_rows, eval_rows, eval_calls = evaluation_counts(gt, 41)
    generic41 = best_of(lambda: grid_solve(gt, 41, generic=True))
    generic_counts = evaluation_counts(gt, 41, generic=True)
    small = best_of(lambda: grid_solve(gt, 11)) / 121
    large = best_of(lambda: grid_solve(gt, 81)) / 81**2
    speeds = np.array([60.0, 160.0, 250.0]) * MPS_PER_KPH
    gg = best_of(lambda: gg_envelopes(gt, speeds, ax_levels=9))
    sweep = sweep_per_setup()
    memory = peak_memory()
    with tempfile.TemporaryDirectory() as pycache:
        cli_big = cli_ymd(one_point=False, pycache=pycache)
        cli_one = cli_ymd(one_point=True, pycache=pycache)
    service = None
    if args.service:
        sys.path.insert(0, str(Path(__file__).parent))
        import bench_service

        service = bench_service.service_figure()
    study = dask_study() if args.dask else None
    load_after = os.getloadavg()

    n = 41**2
    print(
        f"issue 12 targets, GT car at 100 km/h, min of {REPEATS}"
        f"{' (in-process figures in thread CPU time)' if args.cpu else ''}; load average "
        f"{load_before[0]:.1f} before, {load_after[0]:.1f} after ({os.cpu_count()} cores)"
    )
    row("whole-car tyre evaluation, 41 x 41 points", f"{tyre41 * 1e3:.2f} ms", "")
    row(
        "tyre-evaluation equivalents per converged point",
        f"{solve41 / tyre41 * n / converged:.1f}",
        "<= 12",
    )
    row("  (grid solve / tyre evaluation, all points)", f"{solve41 / tyre41:.1f}", "")
    row(
        "  (41 x 41 per conv. point: tyre rows, eval. rows; calls)",
        f"{tyre_rows:.1f}, {eval_rows:.1f}; {eval_calls:.0f}",
        "",
    )
    row(
        f"41 x 41 grid solve per point ({converged / n:.1%} conv.)",
        f"{solve41 / n * 1e6:.1f} us",
        "<= 20 us",
    )
    row(
        "  (the same points from generic starts: per point; rows)",
        f"{generic41 / n * 1e6:.1f} us; {generic_counts[0]:.1f}, {generic_counts[1]:.1f}; "
        f"{generic_counts[2]:.0f}",
        "",
    )
    row("41 x 41 full YMD per point", f"{ymd41 / n * 1e6:.1f} us", "<= 30 us")
    row("tabled / plain, grid solve", f"{solve_tabled / solve41:.2f} x", "<= 1.25 x")
    row("tabled / plain, full YMD", f"{ymd_tabled / ymd41:.2f} x", "<= 1.25 x")
    row("11 x 11 over 81 x 81, per point", f"{small / large:.2f} x", "<= 3 x")
    row(
        "  (11 x 11, 81 x 81 per point)",
        f"{small * 1e6:.0f}, {large * 1e6:.0f} us",
        "",
    )
    row("cornerlab ymd 41 x 41 (wall)", f"{cli_big:.3f} s", "<= 0.6 s")
    row("cornerlab ymd, one point (wall)", f"{cli_one:.3f} s", "<= 0.35 s")
    if service is not None:
        row("service 41 x 41 POST -> result (warm pool)", f"{service:.3f} s", "<= 0.5 s")
    row("g-g-V 60/160/250 km/h, 9 levels, in process", f"{gg:.2f} s", "<= 1.5 s")
    row("sweep: per added 17 x 17 setup", f"{sweep * 1e3:.1f} ms", "<= 15 ms")
    row("peak memory of an 81 x 81 YMD above imports", f"{memory:.1f} MiB", "<= 50 MiB")
    if study is not None:
        wall, startup, done = study
        row(
            f"1,000-setup 17 x 17 study, 2 Dask workers ({done} done)",
            f"{wall:.1f} s",
            f"<= 15 s (start-up {startup:.1f} s excl.)",
        )


if __name__ == "__main__":
    main()
