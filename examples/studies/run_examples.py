"""The worked examples of studies and optimisation (issue 14), run by hand; prints figures.

    .venv/bin/python examples/studies/run_examples.py [--workers 2] [--seeds 1,2,3] [--only 1,2,3,4]

1. Aero balance and CG position of the GT car for the most trimmed lateral acceleration at
   160 km/h with the understeer gradient in [0.5, 1.5] deg/g (`aero-balance-cg-*.json`): a
   21 x 21 grid study, then every optimisation method from several seeds, each compared with the
   grid's best feasible point.
2. The driver input (body slip and steer of a `solve` point, yaw moment within ±5 N m) for the
   most steady lateral acceleration at 100 km/h (`driver-input-optimise.json`), against the
   YMD's maximum trimmed ay on a 17 x 17 grid and on a grid three times finer.
3. A 5 x 5 front x rear anti-roll bar grid (`anti-roll-bar-grid.json`): every sample against a
   separate YMD of that setup.
4. The comparison that chose the default method: example 1 with an active constraint
   (K >= 0.8 deg/g), and with both bars as discrete blades.

Times are wall times on this machine (note whether it was shared); evaluations are counted by
the optimiser.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path
from typing import Any

from cornerlab import compute
from cornerlab.optimise import optimise_result
from cornerlab.parallel import Executor, make_executor
from cornerlab.results import to_jsonable
from cornerlab.setup import parse_setup, to_vehicle
from cornerlab.study import study_result
from cornerlab.sweep import set_parameter

HERE = Path(__file__).resolve().parent
SETUP_PATH = HERE.parent / "setups" / "rwd-gt-car.json"
METHODS = ("tpe", "differential_evolution", "cobyqa")


def load(name: str) -> dict[str, Any]:
    body: dict[str, Any] = json.loads((HERE / name).read_text())
    return body


def setup() -> dict[str, Any]:
    body: dict[str, Any] = json.loads(SETUP_PATH.read_text())
    return body


def timed(fn: Any) -> tuple[Any, float]:
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def optimise(spec: dict[str, Any], executor: Executor) -> tuple[dict[str, Any], float]:
    result, seconds = timed(
        lambda: optimise_result(setup(), spec, base_dir=SETUP_PATH.parent, executor=executor)
    )
    return to_jsonable(result), seconds


def first_within(result: dict[str, Any], output: str, target: float, share: float) -> int | None:
    """Index of the first feasible evaluation within `share` of `target` (a maximum)."""
    for e in result["evaluations"]:
        value = e["outputs"][output]
        if e["feasible"] and value is not None and value >= target * (1.0 - share):
            return int(e["index"])
    return None


def example_1(executor: Executor, seeds: list[int]) -> None:
    print("1. aero balance x CG position, GT car, 160 km/h, K in [0.5, 1.5] deg/g")
    grid, seconds = timed(
        lambda: study_result(
            setup(),
            load("aero-balance-cg-grid.json"),
            base_dir=SETUP_PATH.parent,
            executor=executor,
        )
    )
    grid = to_jsonable(grid)
    feasible = [
        s
        for s in grid["samples"]
        if s["status"] == "done" and 0.5 <= s["outputs"]["understeer_gradient_deg_per_g"] <= 1.5
    ]
    best = max(feasible, key=lambda s: s["outputs"]["max_trim_ay_mps2"])
    target = best["outputs"]["max_trim_ay_mps2"]
    n = grid["summary"]["samples"]
    print(
        f"   grid {n} samples ({grid['summary']['evaluations']} evaluations with the tornado) "
        f"in {seconds:.1f} s ({seconds / grid['summary']['evaluations']:.3f} s each): best "
        f"feasible {target:.4f} m/s^2 at {best['values']}, K "
        f"{best['outputs']['understeer_gradient_deg_per_g']:.3f} deg/g"
    )
    for name, entry in grid["sensitivity"].items():
        bars = ", ".join(f"{b['path']} {b['effect']:+.3g}" for b in entry["tornado"])
        print(
            f"   {name}: SRC rank {entry['regression']['rank']}, R² "
            f"{entry['regression']['r2']:.2f}; tornado {bars}"
        )
    for method in METHODS:
        for seed in seeds:
            spec = load("aero-balance-cg-optimise.json") | {"method": method, "seed": seed}
            result, seconds = optimise(spec, executor)
            value = result["best"]["outputs"]["max_trim_ay_mps2"]
            hit = first_within(result, "max_trim_ay_mps2", target, 0.005)
            close = first_within(result, "max_trim_ay_mps2", target, 0.0005)
            print(
                f"   {method:22s} seed {seed}: {value:.4f} ({(value / target - 1) * 100:+.3f} % "
                f"of the grid's best), feasible {result['best']['feasible']}, "
                f"{result['summary']['evaluations']} evaluations ({result['stop_reason']}), "
                f"within 0.5 % from evaluation {hit}, within 0.05 % from {close}, "
                f"{seconds:.1f} s; "
                f"at {_short(result['best']['values'])}"
            )


def example_2(executor: Executor, seeds: list[int]) -> None:
    print("2. driver input for the most steady lateral acceleration, GT car, 100 km/h")
    vehicle = to_vehicle(
        parse_setup(setup(), base_dir=SETUP_PATH.parent), base_dir=SETUP_PATH.parent
    )
    values = {}
    for count in (17, 49):
        params = {
            "speed_kph": 100.0,
            "beta_deg": {"start": -8.0, "stop": 8.0, "count": count},
            "steer_deg": {"start": -8.0, "stop": 8.0, "count": count},
            "tangential_accel_mps2": 0.0,
        }
        ymd, seconds = timed(lambda params=params: compute.run("ymd", vehicle, params))
        values[count] = ymd["metrics"]["max_trim_ay_mps2"]
        print(
            f"   YMD {count} x {count}: max trimmed ay {values[count]:.4f} m/s^2 ({seconds:.2f} s)"
        )
    tolerance = abs(values[17] - values[49])
    print(f"   refinement tolerance |17x17 - 49x49| = {tolerance:.4f} m/s^2")
    for method in METHODS:
        for seed in seeds:
            spec = load("driver-input-optimise.json") | {"method": method, "seed": seed}
            result, seconds = optimise(spec, executor)
            best = result["best"]
            ay = best["outputs"]["ay_mps2"]
            hit = None
            for e in result["evaluations"]:
                if e["feasible"] and abs(e["outputs"]["ay_mps2"] - values[49]) <= tolerance:
                    hit = e["index"]
                    break
            print(
                f"   {method:22s} seed {seed}: ay {ay:.4f} (YMD 49x49 {ay - values[49]:+.4f}), "
                f"N {best['outputs']['yaw_moment_Nm']:+.2f} N m, feasible {best['feasible']}, "
                f"{result['summary']['evaluations']} evaluations ({result['stop_reason']}), "
                f"within tolerance from evaluation {hit}, {seconds:.1f} s; at "
                f"{_short(best['values'])}"
            )


def example_3(executor: Executor) -> None:
    print("3. front x rear anti-roll bar grid, GT car, 100 km/h")
    spec = load("anti-roll-bar-grid.json")
    result, seconds = timed(
        lambda: study_result(setup(), spec, base_dir=SETUP_PATH.parent, executor=executor)
    )
    result = to_jsonable(result)
    worst = 0.0
    for sample in result["samples"]:
        body = copy.deepcopy(setup())
        for path, value in sample["values"].items():
            body = set_parameter(body, path, value)
        vehicle = to_vehicle(
            parse_setup(body, base_dir=SETUP_PATH.parent), base_dir=SETUP_PATH.parent
        )
        alone = to_jsonable(compute.run("ymd", vehicle, spec["analysis"]["params"]))["metrics"]
        for name, value in sample["outputs"].items():
            if value != alone[name]:
                worst = max(worst, abs(value - alone[name]))
    print(
        f"   {result['summary']['samples']} samples in {seconds:.1f} s; largest difference "
        f"from a separate YMD: {worst:g}"
    )
    for name, entry in result["sensitivity"].items():
        print(f"   {name}: SRC {_short(entry['regression']['src'])}")


def example_4(executor: Executor, seeds: list[int]) -> None:
    """The method comparison beyond the worked examples: an active constraint, and bar blades
    (discrete) with the two continuous parameters."""
    print("4. method comparison: example 1 with K >= 0.8 deg/g (active), and with bar blades")
    active = load("aero-balance-cg-optimise.json") | {
        "constraints": [{"output": "understeer_gradient_deg_per_g", "min": 0.8, "max": 1.5}]
    }
    blades = load("aero-balance-cg-optimise.json")
    blades["parameters"] = blades["parameters"] + [
        {
            "path": "suspension.front.arb_roll_stiffness_Nm_per_deg",
            "values": [300.0, 600.0, 900.0, 1200.0, 1500.0],
        },
        {
            "path": "suspension.rear.arb_roll_stiffness_Nm_per_deg",
            "values": [200.0, 400.0, 600.0, 800.0, 1000.0],
        },
    ]
    for label, base_spec, methods in (
        ("K >= 0.8", active, METHODS),
        ("blades", blades, ("tpe", "differential_evolution")),
    ):
        for method in methods:
            for seed in seeds:
                spec = base_spec | {"method": method, "seed": seed}
                result, seconds = optimise(spec, executor)
                best = result["best"]
                print(
                    f"   {label:9s} {method:22s} seed {seed}: "
                    f"{best['outputs']['max_trim_ay_mps2']:.4f}, K "
                    f"{best['outputs']['understeer_gradient_deg_per_g']:.3f}, feasible "
                    f"{best['feasible']}, best at evaluation {best['index']} of "
                    f"{result['summary']['evaluations']} ({result['stop_reason']}), "
                    f"{seconds:.1f} s; at {_short(best['values'])}"
                )


def _short(values: dict[str, float]) -> str:
    return ", ".join(f"{'.'.join(k.split('.')[-2:])}={v:.4g}" for k, v in values.items())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--only", default="1,2,3,4")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    only = {int(s) for s in args.only.split(",")}
    executor = make_executor(args.workers)
    print(f"executor: {executor.name}, {executor.workers} workers")
    try:
        if 1 in only:
            example_1(executor, seeds)
        if 2 in only:
            example_2(executor, seeds)
        if 3 in only:
            example_3(executor)
        if 4 in only:
            example_4(executor, seeds)
    finally:
        executor.close()


if __name__ == "__main__":
    main()
