"""A study job over REST against the same study in process: the cost of the service path.

    .venv/bin/python benchmarks/bench_service_study.py [--samples 100] [--workers 2] [--repeat 3]

Runs an `lhs` study of 17 x 17 YMD metrics (front bar, aero balance) as a job of a `cornerlab
serve` of its own (`CORNERLAB_WORKERS` slots, all taken by the study: a pool of that many
processes in the job's process), from `POST /api/jobs` to the downloaded result, and the same
spec through `cornerlab.study.study_result` on a `ProcessExecutor` of as many workers; prints
the wall times (min of `--repeat`), the per-sample cost and one 17 x 17 YMD's time. Say whether
the machine was shared.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]
SETUP = REPO / "examples" / "setups" / "rwd-gt-car.json"
GRID = {"start": -8.0, "stop": 8.0, "count": 17}
YMD = {"speed_kph": 100.0, "beta_deg": GRID, "steer_deg": GRID, "tangential_accel_mps2": 0.0}


def spec(samples: int) -> dict[str, Any]:
    return {
        "parameters": [
            {"path": "suspension.front.arb_roll_stiffness_Nm_per_deg", "min": 300, "max": 1500},
            {"path": "aero.balance_front", "min": 0.38, "max": 0.46},
        ],
        "design": "lhs",
        "samples": samples,
        "seed": 1,
        "analysis": {"kind": "ymd", "params": YMD},
        "outputs": ["max_trim_ay_mps2", "understeer_gradient_deg_per_g"],
        "tornado": False,
    }


def serve(tmp: Path, workers: int) -> tuple[subprocess.Popen[bytes], str]:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    process = subprocess.Popen(
        [
            str(Path(sys.executable).with_name("cornerlab")),
            "serve",
            "--port",
            str(port),
            "--database-url",
            f"sqlite:///{tmp / 'bench.db'}",
            "--load-examples",
            str(SETUP.parent),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "CORNERLAB_WORKERS": str(workers)},
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/api/health", timeout=2).status_code == 200:
                return process, url
        except httpx.HTTPError:
            time.sleep(0.3)
    raise RuntimeError("the service did not come up")


def rest_job(client: httpx.Client, setup_id: int, kind: str, params: dict[str, Any]) -> float:
    start = time.perf_counter()
    posted = client.post("/api/jobs", json={"setup_id": setup_id, "kind": kind, "params": params})
    posted.raise_for_status()
    job_id = posted.json()["id"]
    while client.get(f"/api/jobs/{job_id}").json()["status"] in ("queued", "running"):
        time.sleep(0.05)
    client.get(f"/api/jobs/{job_id}/result").raise_for_status()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from cornerlab import compute
    from cornerlab.parallel import ProcessExecutor
    from cornerlab.setup import vehicle_from_file
    from cornerlab.study import study_result

    vehicle = vehicle_from_file(SETUP)
    compute.run("ymd", vehicle, YMD)  # warm
    single = min(_timed(lambda: compute.run("ymd", vehicle, YMD)) for _ in range(args.repeat))
    body = json.loads(SETUP.read_text())
    local = []
    with ProcessExecutor(args.workers) as executor:
        # Warm the pool (its workers import the solver on their first task), as the service's
        # forkserver is warm.
        study_result(body, spec(4), base_dir=SETUP.parent, executor=executor)
        for _ in range(args.repeat):
            local.append(
                _timed(
                    lambda: study_result(
                        body, spec(args.samples), base_dir=SETUP.parent, executor=executor
                    )
                )
            )
    with tempfile.TemporaryDirectory() as tmp:
        process, url = serve(Path(tmp), args.workers)
        try:
            with httpx.Client(base_url=url, timeout=120) as client:
                setups = client.get("/api/setups").json()["data"]
                gt = next(s["id"] for s in setups if s["name"] == "RWD GT car")
                rest_job(client, gt, "ymd", YMD)  # warm the worker pool
                study = spec(args.samples)
                rest = [rest_job(client, gt, "study", study) for _ in range(args.repeat)]
        finally:
            process.terminate()
            process.wait(timeout=60)
    n = args.samples + 1
    print(f"one 17 x 17 YMD in process: {single:.3f} s (min of {args.repeat})")
    print(
        f"study of {args.samples} samples (+ base), {args.workers} workers: in process "
        f"{min(local):.1f} s ({min(local) / n * args.workers:.3f} s per sample per worker), "
        f"over REST {min(rest):.1f} s ({min(rest) / n * args.workers:.3f} s per sample per "
        f"worker); REST / in process {min(rest) / min(local):.3f}"
    )
    print(f"load average {os.getloadavg()[0]:.1f}")


def _timed(fn: Any) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
