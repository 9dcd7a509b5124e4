"""Wall time around the solver: the command line and the service, one run, min of 3.

Prints for the RWD GT reference setup at 100 km/h (beta, steer -10..10 deg):

- `cornerlab ymd` on a 41 x 41 grid and on one point, interpreter start included, beside a bare
  `python -c pass` of the same interpreter (the floor);
- the service on a warm worker pool: `POST /api/jobs` of the 41 x 41 YMD to the downloaded result
  (polling every 20 ms), after one warm-up job;
- in process: packing the 41 x 41 result as the worker does (`cornerlab.results`: convert the
  arrays, serialise, compress).

Run by hand: `.venv/bin/python benchmarks/bench_service.py`. It starts `cornerlab serve` on a
free loopback port with a throw-away SQLite database; the code under test is whatever `cornerlab`
the interpreter imports (set PYTHONPATH to time another tree).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "examples" / "setups" / "rwd-gt-car.json"
REPEATS = 3
GRID = {"start": -10.0, "stop": 10.0, "count": 41}
CLI = [sys.executable, "-c", "import sys; from cornerlab.cli import main; sys.exit(main())"]


def best_of(fn, repeats: int = REPEATS) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def run(args: list[str]) -> None:
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def service_round_trip(client: httpx.Client, setup_id: int) -> float:
    """POST a 41 x 41 YMD, poll until done, download the result; seconds."""
    body = {
        "setup_id": setup_id,
        "kind": "ymd",
        "params": {"speed_kph": 100.0, "beta_deg": GRID, "steer_deg": GRID},
    }
    t0 = time.perf_counter()
    job = client.post("/api/jobs", json=body).raise_for_status().json()
    while job["status"] not in ("done", "failed", "cancelled"):
        time.sleep(0.02)
        job = client.get(f"/api/jobs/{job['id']}").raise_for_status().json()
    if job["status"] != "done":
        raise RuntimeError(f"job {job['id']} {job['status']}: {job['error']}")
    client.get(f"/api/jobs/{job['id']}/result").raise_for_status()
    return time.perf_counter() - t0


def service_figure() -> float:
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "CORNERLAB_POLL_INTERVAL_S": "0.02"}
        server = subprocess.Popen(
            [
                *CLI,
                "serve",
                "--port",
                str(port),
                "--database-url",
                f"sqlite:///{tmp}/bench.db",
                "--load-examples",
                str(ROOT / "examples" / "setups"),
                "--workers",
                "2",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60) as client:
                for _ in range(600):
                    try:
                        client.get("/api/health").raise_for_status()
                        break
                    except httpx.HTTPError:
                        time.sleep(0.1)
                setups = client.get("/api/setups").raise_for_status().json()["data"]
                setup_id = next(s["id"] for s in setups if s["name"] == "RWD GT car")
                service_round_trip(client, setup_id)  # warm the worker pool
                return min(service_round_trip(client, setup_id) for _ in range(REPEATS))
        finally:
            server.terminate()
            server.wait(timeout=30)


def packing_figure() -> tuple[float, int, int] | None:
    """Seconds the worker spends packing the 41 x 41 result (convert, serialise, compress), its
    JSON and stored sizes; None for a tree without the result layer."""
    try:
        from cornerlab import kinds
        from cornerlab.results import pack, to_jsonable
    except ImportError:
        return None
    from cornerlab.setup import load_setup, to_vehicle

    setup, base = load_setup(SETUP)
    context = kinds.RunContext(vehicle=to_vehicle(setup, base_dir=base))
    params = {"speed_kph": 100.0, "beta_deg": GRID, "steer_deg": GRID}
    result = kinds.run("ymd", context, params)
    seconds = best_of(lambda: pack(to_jsonable(result)))
    packed = pack(to_jsonable(result))
    return seconds, len(packed.text), len(packed.compressed)


def ymd_grid(count: int = 41) -> list[str]:
    if count == 1:
        return ["--beta-deg=1", "--steer-deg=2"]
    return ["--beta-deg=-10:10:41", "--steer-deg=-10:10:41"]


def main() -> None:
    python = best_of(lambda: run([sys.executable, "-c", "pass"]))
    big = best_of(lambda: run([*CLI, "ymd", str(SETUP), "--speed-kph", "100", *ymd_grid()]))
    one = best_of(lambda: run([*CLI, "ymd", str(SETUP), "--speed-kph", "100", *ymd_grid(1)]))
    packing = packing_figure()
    service = service_figure()
    print(json.dumps({"load_average_1min": os.getloadavg()[0]}))
    print(f"python -c pass                        {python:6.3f} s")
    print(f"cornerlab ymd 41 x 41 (wall)          {big:6.3f} s")
    print(f"cornerlab ymd one point (wall)        {one:6.3f} s")
    if packing is not None:
        seconds, size, stored = packing
        print(f"pack 41 x 41 result (JSON + zlib)     {seconds:6.3f} s  ({size} B -> {stored} B)")
    print(f"service 41 x 41 POST -> result (warm) {service:6.3f} s")


if __name__ == "__main__":
    main()
