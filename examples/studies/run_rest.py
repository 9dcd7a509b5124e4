"""The worked examples of issue 14 over REST, run by hand; prints figures.

    .venv/bin/python examples/studies/run_rest.py [--url http://127.0.0.1:8000] [--workers 2]
        [--dask tcp://host:8786] [--only 1,2,3]

Without `--url` it starts `cornerlab serve` of its own on a temporary SQLite file with the
reference setups loaded (`--workers` local slots, or `--dask` a scheduler's cluster), and stops
it at the end. Every computation is a job submitted to `POST /api/jobs`, followed to its end and
read from `GET /api/jobs/{id}/result`, as the dashboard does:

1. Aero balance and CG position of the GT car for the most trimmed lateral acceleration at
   160 km/h with the understeer gradient in [0.5, 1.5] deg/g: the 21 x 21 grid study
   (`aero-balance-cg-grid.json`) and the optimisation (`aero-balance-cg-optimise.json`),
   whose best setup is then stored as a revision of a copy of the car (`best-setup`).
2. The driver input of the highest steady lateral acceleration at 100 km/h
   (`driver-input-optimise.json`) against the YMD's maximum trimmed a_y (17 x 17, and 49 x 49
   for the YMD's own refinement tolerance).
3. The 5 x 5 front x rear anti-roll bar grid (`anti-roll-bar-grid.json`): every sample against
   a separate `ymd` job of a setup with that sample's bars.

Times are wall times of the jobs (submit to end) on this machine; say whether it was shared.
"""

from __future__ import annotations

import argparse
import copy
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

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
US = "understeer_gradient_deg_per_g"
AY = "max_trim_ay_mps2"


def load(name: str) -> dict[str, Any]:
    body: dict[str, Any] = json.loads((HERE / name).read_text())
    return body


class Service:
    """`cornerlab serve` on a temporary database, with the reference setups."""

    def __init__(self, workers: int, dask: str | None) -> None:
        self.dir = tempfile.TemporaryDirectory(prefix="cornerlab-rest-")
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            self.port = sock.getsockname()[1]
        env = {**os.environ, "CORNERLAB_WORKERS": str(workers)}
        if dask:
            env["CORNERLAB_DASK_SCHEDULER"] = dask
        self.log = open(Path(self.dir.name) / "serve.log", "wb")
        self.process = subprocess.Popen(
            [
                str(Path(sys.executable).with_name("cornerlab")),
                "serve",
                "--port",
                str(self.port),
                "--database-url",
                f"sqlite:///{Path(self.dir.name) / 'rest.db'}",
                "--load-examples",
                str(REPO / "examples" / "setups"),
            ],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env=env,
        )
        self.url = f"http://127.0.0.1:{self.port}"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/api/health", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.3)
        raise RuntimeError("the service did not come up")

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(timeout=60)
        self.log.close()
        self.dir.cleanup()


class Rest:
    def __init__(self, url: str) -> None:
        self.client = httpx.Client(base_url=url, timeout=120)

    def setup_id(self, name: str) -> int:
        setups = self.client.get("/api/setups", params={"limit": 1000}).json()["data"]
        return int(next(s["id"] for s in setups if s["name"] == name))

    def run(self, setup_id: int, kind: str, params: dict[str, Any]) -> tuple[dict[str, Any], Any]:
        """Submit a job, wait for its end; its result and its wall time [s]."""
        start = time.perf_counter()
        posted = self.client.post(
            "/api/jobs", json={"setup_id": setup_id, "kind": kind, "params": params}
        )
        posted.raise_for_status()
        job_id = posted.json()["id"]
        while True:
            job = self.client.get(f"/api/jobs/{job_id}").json()
            if job["status"] not in ("queued", "running"):
                break
            time.sleep(0.25)
        seconds = time.perf_counter() - start
        if job["status"] != "done":
            raise RuntimeError(f"job {job_id} {job['status']}: {job['error']}")
        result = self.client.get(f"/api/jobs/{job_id}/result").json()
        result["_job_id"] = job_id
        return result, seconds

    def copy_of(self, setup_id: int, changes: dict[str, float]) -> int:
        body = copy.deepcopy(self.client.get(f"/api/setups/{setup_id}").json()["latest"]["setup"])
        for path, value in changes.items():
            *parents, leaf = path.split(".")
            node = body
            for key in parents:
                node = node[key]
            node[leaf] = value
        created = self.client.post("/api/setups", json={"setup": body, "note": "run_rest.py"})
        created.raise_for_status()
        return int(created.json()["id"])


def example_1(rest: Rest, gt: int) -> None:
    grid, grid_s = rest.run(gt, "study", load("aero-balance-cg-grid.json"))
    feasible = [
        s for s in grid["samples"] if s["status"] == "done" and 0.5 <= s["outputs"][US] <= 1.5
    ]
    top = max(feasible, key=lambda s: s["outputs"][AY])
    print(
        f"1. grid study: {grid['summary']['evaluations']} evaluations in {grid_s:.0f} s "
        f"({grid['runner']}); best feasible {top['outputs'][AY]:.4f} m/s^2 at {top['values']}, "
        f"K {top['outputs'][US]:.3f} deg/g"
    )
    spec = load("aero-balance-cg-optimise.json")
    car = rest.copy_of(gt, {})
    opt, opt_s = rest.run(car, "optimise", spec)
    best = opt["best"]
    share = 100 * (best["outputs"][AY] / top["outputs"][AY] - 1)
    print(
        f"   optimise ({opt['method']}): {opt['summary']['evaluations']} evaluations in "
        f"{opt_s:.0f} s; best {best['outputs'][AY]:.4f} m/s^2 ({share:+.2f} % of the grid's) at "
        f"{best['values']}, K {best['outputs'][US]:.3f} deg/g, feasible {best['feasible']}"
    )
    stored = rest.client.post(f"/api/jobs/{opt['_job_id']}/best-setup", json={})
    stored.raise_for_status()
    revision = stored.json()
    print(f"   best setup stored: setup {car} revision {revision['revision']}: {revision['note']}")


def example_2(rest: Rest, gt: int) -> None:
    ymd = {}
    for count in (17, 49):
        axis = {"start": -8.0, "stop": 8.0, "count": count}
        params = {
            "speed_kph": 100.0,
            "beta_deg": axis,
            "steer_deg": axis,
            "tangential_accel_mps2": 0.0,
        }
        ymd[count] = rest.run(gt, "ymd", params)[0]["metrics"][AY]
    tolerance = abs(ymd[17] - ymd[49])
    opt, seconds = rest.run(gt, "optimise", load("driver-input-optimise.json"))
    best = opt["best"]
    print(
        f"2. driver input ({opt['method']}): {opt['summary']['evaluations']} evaluations in "
        f"{seconds:.0f} s; ay {best['outputs']['ay_mps2']:.4f} m/s^2 at {best['values']} "
        f"(N {best['outputs']['yaw_moment_Nm']:.2f} N m); YMD max trimmed ay {ymd[17]:.4f} "
        f"(17 x 17), {ymd[49]:.4f} (49 x 49): difference "
        f"{abs(best['outputs']['ay_mps2'] - ymd[49]):.4f} against the tolerance {tolerance:.4f}"
    )


def example_3(rest: Rest, gt: int) -> None:
    spec = load("anti-roll-bar-grid.json")
    study, seconds = rest.run(gt, "study", spec)
    same = 0
    start = time.perf_counter()
    for sample in study["samples"]:
        ymd, _ = rest.run(rest.copy_of(gt, sample["values"]), "ymd", spec["analysis"]["params"])
        same += all(ymd["metrics"][k] == v for k, v in sample["outputs"].items())
    print(
        f"3. bar grid: {study['summary']['evaluations']} evaluations in {seconds:.0f} s "
        f"({study['runner']}); {same} of {len(study['samples'])} samples identical to a "
        f"separate ymd job ({time.perf_counter() - start:.0f} s for those)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", help="a running service (default: start one)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dask", help="a Dask scheduler for the service started here")
    parser.add_argument("--only", default="1,2,3")
    args = parser.parse_args()
    service = None if args.url else Service(args.workers, args.dask)
    rest = Rest(args.url if service is None else service.url)
    try:
        gt = rest.setup_id("RWD GT car")
        examples = {"1": example_1, "2": example_2, "3": example_3}
        for key in args.only.split(","):
            examples[key.strip()](rest, gt)
    finally:
        if service is not None:
            service.stop()


if __name__ == "__main__":
    main()
