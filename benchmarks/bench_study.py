"""Study machinery overhead: a 1,000-sample `lhs` study of 17 x 17 YMD metrics on a two-worker
Dask LocalCluster, against the time of the same analyses run directly.

Prints, for the GT reference setup at 160 km/h (four setup parameters: both anti-roll bars, aero
balance, CG position):

- the single-setup time: one 17 x 17 YMD of the base in this process (best of 3), and the mean
  direct cost of a sample (setup validation, `to_vehicle`, the YMD) over a spread subset of the
  design, wall and CPU time, measured before and after the study;
- the cost of one sample stage by stage, thread CPU time, min of 5 (`breakdown`): writing the
  parameters into the setup JSON, validation, `to_vehicle`, `VehicleModel`, the grid solve,
  metrics with their refining solves, the kind's wrapping (parameters, result, scalars) and
  pickling a chunk and its outcomes;
- the study end to end on the cluster (cluster start-up excluded), its wall time per sample,
  and the CPU time it took: every worker process's (`getrusage`, Dask's own work included) plus
  this process's (client, scheduler, the base run, the sensitivity analysis);
- the overhead of the study machinery: the CPU time beyond that of the analyses themselves
  (each sample's thread CPU time inside `study.evaluate`) over the latter (target <= 10 %),
  and the CPU per sample against the direct run (machinery and contention together). CPU time,
  because on a shared machine the wall time of two workers mostly measures the other users'
  load (printed too).

Run by hand: `.venv/bin/python benchmarks/bench_study.py [--samples 1000] [--workers 2]`.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab import compute
from cornerlab.parallel import DaskExecutor
from cornerlab.setup import parse_setup, to_vehicle
from cornerlab.study import check_study_spec, design_values, prepare, study_result
from cornerlab.sweep import set_parameter

SETUP_PATH = Path(__file__).resolve().parents[1] / "examples" / "setups" / "rwd-gt-car.json"
YMD = {
    "speed_kph": 160.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "tangential_accel_mps2": 0.0,
}
PARAMETERS = [
    {"path": "suspension.front.arb_roll_stiffness_Nm_per_deg", "min": 300.0, "max": 1500.0},
    {"path": "suspension.rear.arb_roll_stiffness_Nm_per_deg", "min": 200.0, "max": 1000.0},
    {"path": "aero.balance_front", "min": 0.36, "max": 0.50},
    {"path": "mass.cg_to_front_axle_m", "min": 1.25, "max": 1.55},
]
OUTPUTS = [
    "max_trim_ay_mps2",
    "limit_yaw_moment_Nm",
    "understeer_gradient_deg_per_g",
    "stability_Nm_per_deg",
]
IDLE_S = 10.0
"""Seconds the idle cluster's CPU use is measured for."""
SUBSET = 100
"""Design samples timed directly (spread over the design; their cost varies with the setup)."""


def setup() -> dict[str, Any]:
    body: dict[str, Any] = json.loads(SETUP_PATH.read_text())
    return body


def direct_cost(rows: np.ndarray) -> tuple[float, float]:
    """Mean wall and CPU time of validating, converting and solving each row's setup in this
    process [s]."""
    wall, cpu = [], []
    for row in rows:
        start, start_cpu = time.perf_counter(), time.process_time()
        body = setup()
        for spec, value in zip(PARAMETERS, row, strict=True):
            body = set_parameter(body, spec["path"], float(value))
        vehicle = to_vehicle(
            parse_setup(body, base_dir=SETUP_PATH.parent), base_dir=SETUP_PATH.parent
        )
        compute.run("ymd", vehicle, YMD)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return float(np.mean(wall)), float(np.mean(cpu))


def _stage(fn: Any, repeats: int = 5) -> float:
    """Min thread CPU time of `fn()` [s]."""
    times = []
    for _ in range(repeats):
        start = time.thread_time()
        fn()
        times.append(time.thread_time() - start)
    return min(times)


def breakdown(context: Any, row: np.ndarray, chunk: int) -> list[tuple[str, float]]:
    """Thread CPU seconds of each stage of one sample (`study.evaluate`), and of pickling a
    chunk of `chunk` samples and their outcomes, per sample."""
    import pickle

    from cornerlab import kinds
    from cornerlab.kinds import ymd as ymd_kind
    from cornerlab.solver import solve_points
    from cornerlab.solver.model import VehicleModel
    from cornerlab.study import Chunk, evaluate, result_scalars, sample_setup
    from cornerlab.units import RAD_PER_DEG, kph_to_mps
    from cornerlab.ymd import yaw_moment_diagram

    values = tuple(float(v) for v in row)
    body = sample_setup(context.setup, context.parameters, values)
    checked = parse_setup(body)
    tyres = context.tyres

    def convert() -> Any:
        return to_vehicle(checked, tyre_text=lambda sha: tyres[sha.lower()])

    vehicle = convert()
    speed = float(kph_to_mps(YMD["speed_kph"]))
    grid = np.linspace(-8.0, 8.0, 17) * RAD_PER_DEG
    model = VehicleModel(vehicle)
    params = kinds.parse("ymd", context.params)
    solved = ymd_kind.diagram(params, kinds.RunContext(vehicle=vehicle))
    result = kinds.run("ymd", kinds.RunContext(vehicle=vehicle), context.params)
    grid_solve = _stage(
        lambda: solve_points(model, speed, grid[:, None], grid[None, :], tangential_accel=0.0), 3
    )
    whole = _stage(lambda: yaw_moment_diagram(vehicle, speed, grid, grid, tangential_accel=0.0), 3)
    outcomes = [evaluate(context, values)] * chunk
    task = Chunk(context, (values,) * chunk)

    def ship() -> None:
        # What a process executor or Dask does: the task there, the outcomes back.
        pickle.loads(pickle.dumps(task))
        pickle.loads(pickle.dumps(outcomes))

    return [
        (
            "parameters into the setup JSON",
            _stage(lambda: sample_setup(context.setup, context.parameters, values)),
        ),
        ("setup validation (parse_setup)", _stage(lambda: parse_setup(body))),
        ("to_vehicle", _stage(convert)),
        ("VehicleModel", _stage(lambda: VehicleModel(vehicle))),
        ("17 x 17 grid solve", grid_solve),
        ("metrics and their refining solves", whole - grid_solve),
        (
            "kind: parameters, result JSON, scalars",
            _stage(lambda: kinds.parse("ymd", context.params))
            + _stage(lambda: ymd_kind.serialise(solved, params, kinds.RunContext(vehicle=vehicle)))
            + _stage(lambda: result_scalars(result)),
        ),
        (
            f"pickling a chunk of {chunk} and its outcomes",
            _stage(ship) / chunk,
        ),
    ]


def _worker_cpu() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_SELF)
    return float(usage.ru_utime + usage.ru_stime)


def main() -> None:
    import dask
    import distributed

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    spec = {
        "parameters": PARAMETERS,
        "design": "lhs",
        "samples": args.samples,
        "seed": args.seed,
        "analysis": {"kind": "ymd", "params": YMD},
        "outputs": OUTPUTS,
        "tornado": False,
    }
    s = check_study_spec(spec)
    prepared = prepare(setup(), s.parameters, s.analysis, s.outputs, base_dir=SETUP_PATH.parent)
    rows = design_values(prepared.context.parameters, "lhs", args.samples, args.seed)
    subset = rows[np.linspace(0, len(rows) - 1, SUBSET).astype(int)]

    base_vehicle = to_vehicle(
        parse_setup(setup(), base_dir=SETUP_PATH.parent), base_dir=SETUP_PATH.parent
    )
    compute.run("ymd", base_vehicle, YMD)  # warm caches and imports
    single = []
    for _ in range(3):
        start = time.perf_counter()
        compute.run("ymd", base_vehicle, YMD)
        single.append(time.perf_counter() - start)
    before = direct_cost(subset)
    from cornerlab.study import chunk_size

    chunk = chunk_size(min(single), args.samples, args.workers)
    stages = breakdown(prepared.context, rows[len(rows) // 2], chunk)
    load_before = os.getloadavg()[0]

    start = time.perf_counter()
    # As the deployed workers run (docker-compose.yml): without the statistical profiler.
    dask.config.set({"distributed.worker.profile.enabled": False})
    cluster = distributed.LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    # Import the solver on every worker before the clock starts, as a long-lived cluster has.
    client.run(lambda: __import__("cornerlab.study"))
    startup = time.perf_counter() - start
    try:
        executor = DaskExecutor(client)
        # The cluster's own activity while idle (event loops, heartbeats): it grows with the
        # wall time, which the other users of a shared machine stretch.
        idle_workers = sum(client.run(_worker_cpu).values())
        idle_start = time.process_time()
        time.sleep(IDLE_S)
        idle_rate = (
            sum(client.run(_worker_cpu).values()) - idle_workers + time.process_time() - idle_start
        ) / IDLE_S
        workers_before = sum(client.run(_worker_cpu).values())
        start, start_cpu = time.perf_counter(), time.process_time()
        inside: list[float] = []
        result = study_result(
            setup(),
            spec,
            base_dir=SETUP_PATH.parent,
            executor=executor,
            on_sample=lambda index, outcome: inside.append(outcome.cpu_seconds),
        )
        wall = time.perf_counter() - start
        parent_cpu = time.process_time() - start_cpu
        workers_cpu = sum(client.run(_worker_cpu).values()) - workers_before
    finally:
        client.close()
        cluster.close()
    load_after = os.getloadavg()[0]
    after = direct_cost(subset)

    n = result["summary"]["samples"]
    direct_wall = 0.5 * (before[0] + after[0])
    direct_cpu = 0.5 * (before[1] + after[1])
    study_cpu = (workers_cpu + parent_cpu) / n
    values = np.array([[smp["values"][p["path"]] for p in PARAMETERS] for smp in result["samples"]])
    found = np.array(
        [
            [np.nan if smp["outputs"][o] is None else smp["outputs"][o] for o in OUTPUTS]
            for smp in result["samples"]
        ]
    )
    from cornerlab.study import sensitivity

    start = time.perf_counter()
    sensitivity(prepared.context.parameters, OUTPUTS, values, found, None, sampled=True, seed=1)
    sens_time = time.perf_counter() - start

    print(
        f"GT car, {n}-sample lhs study of 17 x 17 YMD metrics at 160 km/h, "
        f"{len(PARAMETERS)} parameters, Dask LocalCluster of {args.workers} workers "
        f"(start-up {startup:.1f} s, excluded); load average {load_before:.1f} before, "
        f"{load_after:.1f} after ({os.cpu_count()} cores)"
    )
    print(f"  single-setup YMD (base, in-process, best of 3)  {min(single):8.3f} s")
    print(
        f"  direct cost per sample (validate, convert, YMD; mean of {SUBSET}): wall "
        f"{before[0]:.3f} / {after[0]:.3f} s, CPU {before[1]:.3f} / {after[1]:.3f} s "
        "(before / after the study)"
    )
    print("  one sample stage by stage (thread CPU, min of 5; the solves min of 3):")
    for name, seconds in stages:
        print(f"    {name:<44} {seconds * 1e3:9.3f} ms")
    print(f"    {'sum':<44} {sum(t for _, t in stages) * 1e3:9.3f} ms")
    print(f"  study end to end (wall)                         {wall:8.1f} s")
    print(f"  wall time per sample                            {wall / n:8.3f} s")
    print(f"  speed-up over one process (direct wall)         {n * direct_wall / wall:8.2f} x")
    analysis_cpu = float(np.sum(inside)) / n
    print(
        f"  CPU per sample: the analyses in the workers {analysis_cpu:.3f} s "
        f"({(analysis_cpu / direct_cpu - 1) * 100:+.0f} % against in-process: two busy workers "
        "share the cores with each other and the other users)"
    )
    print(
        f"    + the rest of the worker processes (Dask) {workers_cpu / n - analysis_cpu:.4f} s"
        f" + this process (client, scheduler, base run, sensitivity) {parent_cpu / n:.4f} s"
        f" = {study_cpu:.3f} s"
    )
    machinery = (study_cpu - analysis_cpu) / analysis_cpu * 100
    idle = idle_rate * wall / n
    # On a machine of its own the study would take about n x (analysis CPU) / workers.
    dedicated_wall = n * analysis_cpu / args.workers
    per_task = study_cpu - analysis_cpu - idle
    dedicated = (per_task + idle_rate * dedicated_wall / n) / analysis_cpu * 100
    print(
        f"  overhead of the study machinery                 {machinery:+7.1f} %"
        "  (CPU beyond the analyses / CPU of the analyses)"
    )
    print(
        f"    of which the idle cluster's own activity       {idle / analysis_cpu * 100:+7.1f} %"
        f"  ({idle_rate:.3f} CPU s/s over the {wall:.0f} s wall time)"
    )
    rest = per_task / analysis_cpu * 100
    print(f"    the rest (tasks, transfers, base, sensitivity) {rest:+7.1f} %")
    print(
        f"  projected on a dedicated machine                {dedicated:+7.1f} %"
        f"  (idle activity over {dedicated_wall:.0f} s)"
    )
    print(
        f"  CPU per sample against the direct run           "
        f"{(study_cpu / direct_cpu - 1) * 100:+7.1f} %  (machinery and contention together)"
    )
    print(f"  sensitivity (SRC + HDMR Sobol, {len(OUTPUTS)} outputs)      {sens_time:8.2f} s")
    print(
        f"  samples done {result['summary']['done']}, without output "
        f"{result['summary']['missing_output']}, failed {result['summary']['failed']}"
    )
    for name in OUTPUTS[:2]:
        entry = result["sensitivity"][name]
        sobol = entry["sobol"]
        st = ", ".join(
            f"{path.split('.', 1)[-1]} {value:.2f}"
            for path, value in (sobol or {}).get("ST", {}).items()
        )
        print(f"  {name}: R² {entry['regression']['r2']:.2f}; total Sobol indices: {st}")


if __name__ == "__main__":
    main()
