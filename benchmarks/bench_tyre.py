"""Tyre evaluation cost: fixed cost per call, cost per element, and the cost of the partials.

For each model (the MF 6.1, MF 5.2 and MF 6.2 sample files, the simple and the linear tyre) it
times `forces` with the moments (the default call) and without (the solver's call), and
`forces_and_derivatives` the same two ways, at 1 element and at 4,096 elements. The fixed cost is
the time of a one-element call less one element's cost; the cost per element is the slope between
the two sizes. Times are the CPU time of the timing thread (`time.thread_time`), so that time the
process spends descheduled on the shared 2-core machine does not count; each figure is the
minimum over 3 rounds of a loop of calls, and the ratios are taken within the run.

`--baseline REV` also measures the calls of git revision REV (its `backend/` exported to
a temporary directory and timed in a subprocess), interleaved round by round with this tree's, so
that both see the same load.

`--derivatives` prints instead the agreement of the analytic partials with finite differences
(`cornerlab.tyre.checks.derivative_errors`): the worst relative error of each partial on each
sample `.tir` file, over the grid of `tests/tyre/test_tyre_derivatives.py` (use mode 221, both
sides, 20 m/s).

Run by hand: `.venv/bin/python benchmarks/bench_tyre.py [--baseline REV | --derivatives]`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from functools import partial
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REPEATS = 3
SMALL, LARGE = 1, 4096
SOLVER_SIZE = 2 * 41 * 41  # one axle's two wheels over a 41 x 41 grid
CALL_TIME = 0.1  # CPU seconds per timed loop, so that a one-element loop has ~1,000 calls


def models() -> dict[str, Any]:
    from cornerlab.tyre import LinearTyre, MagicFormulaTyre, SimpleMagicFormulaTyre

    tyres = REPO / "examples" / "tyres" / "mfeval"
    reference = REPO / "tests" / "data" / "tyre_reference"
    return {
        "mf61": MagicFormulaTyre.from_file(reference / "MagicFormula61_Parameters.tir"),
        "mf52": MagicFormulaTyre.from_file(tyres / "MagicFormula52_Parameters.tir"),
        "mf62": MagicFormulaTyre.from_file(tyres / "MagicFormula62_Parameters.tir"),
        "pac2002": MagicFormulaTyre.from_file(reference / "Sedan_Pac02Tire.tir"),
        "simple_mf": SimpleMagicFormulaTyre(
            nominal_load=4000.0,
            mu_x=1.5,
            mu_y=1.4,
            load_sensitivity=-0.1,
            cornering_stiffness=80000.0,
            longitudinal_stiffness=1e5,
            camber_stiffness=3000.0,
        ),
        "linear": LinearTyre(80000.0, 1e5, 3000.0),
    }


def inputs(size: int, nominal_load: float) -> tuple[np.ndarray, ...]:
    """Combined-slip operating points with camber, as the solver sends them."""
    rng = np.random.default_rng(0)
    return (
        rng.uniform(0.3, 1.8, size) * nominal_load,
        rng.uniform(-0.15, 0.15, size),
        rng.uniform(-0.2, 0.2, size),
        rng.uniform(-0.06, 0.06, size),
        rng.uniform(10.0, 60.0, size),
    )


def seconds_per_call(call: Callable[[], object]) -> float:
    """CPU seconds per call of the best of a few loops of about CALL_TIME."""
    call()
    start = time.thread_time()
    count = 0
    while time.thread_time() - start < 0.02:
        call()
        count += 1
    number = max(1, int(count * CALL_TIME / 0.02))
    best = float("inf")
    for _ in range(2):
        start = time.thread_time()
        for _ in range(number):
            call()
        best = min(best, (time.thread_time() - start) / number)
    return best


def measure() -> dict[str, dict[str, float]]:
    """name -> {"<what>_<tag>_<size>": seconds per call}."""
    figures: dict[str, dict[str, float]] = {}
    for name, tyre in models().items():
        row: dict[str, float] = {}
        nominal = getattr(tyre, "nominal_load", 4000.0)
        for size in (SMALL, LARGE, SOLVER_SIZE):
            fz, kappa, alpha, gamma, speed = inputs(size, nominal)
            for moments in (True, False):
                tag = "moments" if moments else "solver"
                args = (fz, kappa, alpha, gamma)
                options = {"speed": speed, "moments": moments}
                row[f"forces_{tag}_{size}"] = seconds_per_call(
                    partial(tyre.forces, *args, **options)
                )
                if hasattr(tyre, "forces_and_derivatives"):
                    row[f"derivatives_{tag}_{size}"] = seconds_per_call(
                        partial(tyre.forces_and_derivatives, *args, **options)
                    )
        figures[name] = row
    return figures


def fixed_and_slope(row: dict[str, float], what: str) -> tuple[float, float]:
    """(fixed cost, cost per element) [s] of `what` from the two sizes."""
    small, large = row[f"{what}_{SMALL}"], row[f"{what}_{LARGE}"]
    slope = (large - small) / (LARGE - SMALL)
    return small - SMALL * slope, slope


def measure_revision(tree: Path) -> dict[str, dict[str, float]]:
    """`measure` run in a subprocess on the exported backend `tree`."""
    done = subprocess.run(
        [sys.executable, __file__, "--json"],
        check=True,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
    )
    result: dict[str, dict[str, float]] = json.loads(done.stdout)
    return result


def best(rounds: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """The minimum of each figure over the rounds."""
    return {
        name: {key: min(r[name][key] for r in rounds) for key in rounds[0][name]}
        for name in rounds[0]
    }


def report(figures: dict[str, dict[str, float]], before: dict[str, dict[str, float]]) -> None:
    us = 1e6
    print(f"Tyre evaluation, CPU time, min of {REPEATS} rounds (speed given, pressure nominal);")
    print(f"fixed = 1-element call less one element, per element = slope {SMALL} to {LARGE}")
    for name, row in figures.items():
        print(f"\n{name}")
        for tag, label in (("moments", "with Mz, Mx"), ("solver", "moments=False")):
            fixed, slope = fixed_and_slope(row, f"forces_{tag}")
            line = f"  forces ({label:13s})  fixed {fixed * us:7.1f} us  {slope * us:6.3f} us/elem"
            if name in before:
                old_fixed, old_slope = fixed_and_slope(before[name], f"forces_{tag}")
                line += (
                    f"   before {old_fixed * us:6.1f} us {old_slope * us:6.3f} us/elem"
                    f"  (x{old_fixed / fixed:.1f} fixed, x{old_slope / slope:.2f} per element)"
                )
            print(line)
            if f"derivatives_{tag}_{SMALL}" in row:
                d_fixed, d_slope = fixed_and_slope(row, f"derivatives_{tag}")
                at_solver = row[f"derivatives_{tag}_{SOLVER_SIZE}"]
                ratio_solver = at_solver / row[f"forces_{tag}_{SOLVER_SIZE}"]
                line = (
                    f"  + derivatives ({label:9s})  fixed {d_fixed * us:7.1f} us  "
                    f"{d_slope * us:6.3f} us/elem   / forces: x{d_fixed / fixed:.2f} fixed, "
                    f"x{d_slope / slope:.2f} per element, x{ratio_solver:.2f} at {SOLVER_SIZE}"
                )
                if name in before:
                    old_fixed, old_slope = fixed_and_slope(before[name], f"derivatives_{tag}")
                    line += (
                        f"   before {old_fixed * us:6.1f} us {old_slope * us:6.3f} us/elem"
                        f"  (x{old_fixed / d_fixed:.1f} fixed, x{old_slope / d_slope:.2f} per "
                        "element)"
                    )
                print(line)


def derivative_table() -> None:
    """Worst relative error per partial per sample file (analytic vs finite differences)."""
    from cornerlab.tyre import MagicFormulaTyre
    from cornerlab.tyre.checks import derivative_errors

    files = sorted((REPO / "examples" / "tyres").glob("*/*.tir"))
    files += sorted((REPO / "tests" / "data" / "tyre_reference").glob("*.tir"))
    quantities, variables = ("fx", "fy", "my", "mz"), ("fz", "kappa", "alpha", "gamma")
    header = " ".join(f"d{q}/d{v}"[:9].rjust(9) for q in quantities for v in variables)
    print(f"{'file (MF version)':50s} {header}")
    for path in files:
        tyre = MagicFormulaTyre.from_file(path)
        loads = np.array([0.3, 0.7, 1.0, 1.4, 2.0]) * tyre.nominal_load
        kappas = [0.0, 0.02, -0.02, 0.08, -0.08, 0.25, -0.25]
        alphas = [0.0, 0.01, -0.01, 0.05, -0.05, 0.15, -0.15, 0.4, -0.4]
        gammas = [0.01, -0.01, 0.04, -0.04, 0.08, -0.08]
        points = [g.ravel() for g in np.meshgrid(loads, kappas, alphas, gammas, indexing="ij")]
        worst: dict[tuple[str, str], float] = {}
        for side in ("left", "right"):
            for key, error in derivative_errors(tyre, *points, speed=20.0, side=side).items():
                worst[key] = max(worst.get(key, 0.0), error)
        cells = " ".join(f"{worst[(q, v)]:9.1e}" for q in quantities for v in variables)
        name = f"{path.parent.name}/{path.name} ({tyre.version})"
        print(f"{name:50s} {cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", metavar="REV", help="also time revision REV's forces")
    parser.add_argument("--json", action="store_true", help="print the raw figures as JSON")
    parser.add_argument(
        "--derivatives", action="store_true", help="print the finite-difference agreement"
    )
    args = parser.parse_args()
    if args.derivatives:
        derivative_table()
        return
    if args.json:
        print(json.dumps(measure()))
        return
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline:
            archive = subprocess.run(
                ["git", "-C", str(REPO), "archive", "--format=tar", args.baseline, "backend"],
                check=True,
                capture_output=True,
            ).stdout
            with tarfile.open(fileobj=BytesIO(archive)) as tar:
                tar.extractall(tmp, filter="data")
        now, then = [], []
        for _ in range(REPEATS):
            now.append(measure())
            if args.baseline:
                then.append(measure_revision(Path(tmp) / "backend"))
    report(best(now), best(then) if then else {})


if __name__ == "__main__":
    main()
