"""Study machinery overhead: a 1,000-sample `lhs` study of 17 x 17 YMD metrics on a two-worker
Dask LocalCluster, against the time of the same analyses run directly.

Prints, for the GT reference setup at 160 km/h (four setup parameters: both anti-roll bars, aero
balance, CG position):

- the single-setup time: one 17 x 17 YMD of the base in this process (best of 3), and the mean
  direct cost of a sample (setup validation, `to_vehicle`, the YMD) over a spread subset of the
  design, measured before and after the study (the machine may be shared: the two bracket it);
- the study end to end on the cluster (cluster start-up excluded), its wall time per sample
  and the worker time per sample (wall x workers / samples);
- the overhead of the study machinery: worker time per sample over the direct cost per sample,
  minus 1 (target <= 10 %), and the time of the sensitivity analysis alone.

Run by hand: `.venv/bin/python benchmarks/bench_study.py [--samples 1000] [--workers 2]`.
"""

from __future__ import annotations

import argparse
import json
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
SUBSET = 24
"""Design samples timed directly (spread over the design)."""


def setup() -> dict[str, Any]:
    body: dict[str, Any] = json.loads(SETUP_PATH.read_text())
    return body


def direct_cost(rows: np.ndarray) -> float:
    """Mean time of validating, converting and solving each row's setup in this process [s]."""
    times = []
    for row in rows:
        start = time.perf_counter()
        body = setup()
        for spec, value in zip(PARAMETERS, row, strict=True):
            body = set_parameter(body, spec["path"], float(value))
        vehicle = to_vehicle(
            parse_setup(body, base_dir=SETUP_PATH.parent), base_dir=SETUP_PATH.parent
        )
        compute.run("ymd", vehicle, YMD)
        times.append(time.perf_counter() - start)
    return float(np.mean(times))


def main() -> None:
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

    start = time.perf_counter()
    cluster = distributed.LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    # Import the solver on every worker before the clock starts, as a long-lived cluster has.
    client.run(lambda: __import__("cornerlab.study"))
    startup = time.perf_counter() - start
    try:
        executor = DaskExecutor(client)
        start = time.perf_counter()
        result = study_result(setup(), spec, base_dir=SETUP_PATH.parent, executor=executor)
        wall = time.perf_counter() - start
    finally:
        client.close()
        cluster.close()
    after = direct_cost(subset)

    n = result["summary"]["samples"]
    per_sample_wall = wall / n
    worker_time = wall * args.workers / n
    direct = 0.5 * (before + after)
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
        f"(start-up {startup:.1f} s, excluded)"
    )
    print(f"  single-setup YMD (base, in-process, best of 3) {min(single):8.3f} s")
    print(
        f"  direct cost per sample (validate, convert, YMD; mean of {SUBSET}) "
        f"{before:.3f} s before, {after:.3f} s after the study"
    )
    print(f"  study end to end                               {wall:8.1f} s")
    print(f"  wall time per sample                           {per_sample_wall:8.3f} s")
    print(f"  worker time per sample (wall x workers / n)    {worker_time:8.3f} s")
    overhead = (worker_time / direct - 1) * 100
    print(
        f"  overhead of the study machinery                {overhead:+7.1f} %"
        "  (worker time per sample / direct cost - 1)"
    )
    print(f"  speed-up over one process                      {n * direct / wall:8.2f} x")
    print(f"  sensitivity (SRC + HDMR Sobol, {len(OUTPUTS)} outputs)     {sens_time:8.2f} s")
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
