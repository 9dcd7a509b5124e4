"""First job after `cornerlab serve` starts against the next ones (issue 15: five times slower).

Starts the service on a free port with a fresh SQLite file and the reference setups, waits
2 s (as a user opening the dashboard would), then runs the same small YMD three times one after
the other and prints each job's wall time from submit to done, and the first's ratio to the
best of the others. Repeats the whole start `STARTS` times and prints the minimum of each.
Run by hand: `.venv/bin/python benchmarks/bench_first_job.py`.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
CORNERLAB = Path(sys.executable).with_name("cornerlab")
STARTS = 5
JOBS = 3
PARAMS = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -6.0, "stop": 6.0, "count": 5},
    "steer_deg": {"start": -6.0, "stop": 6.0, "count": 5},
}


def _port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def one_start() -> list[float]:
    with tempfile.TemporaryDirectory() as tmp:
        port = _port()
        process = subprocess.Popen(
            [
                str(CORNERLAB),
                "serve",
                "--port",
                str(port),
                "--database-url",
                f"sqlite:///{tmp}/bench.db",
                "--load-examples",
                str(REPO / "examples" / "setups"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        url = f"http://127.0.0.1:{port}"
        try:
            with httpx.Client(base_url=url, timeout=60) as client:
                while True:
                    try:
                        if client.get("/api/health").status_code == 200:
                            break
                    except httpx.HTTPError:
                        time.sleep(0.1)
                time.sleep(2.0)
                setup = client.get("/api/setups").json()["data"][0]["id"]
                times = []
                for _ in range(JOBS):
                    t0 = time.perf_counter()
                    job = client.post(
                        "/api/jobs", json={"setup_id": setup, "kind": "ymd", "params": PARAMS}
                    ).json()
                    while client.get(f"/api/jobs/{job['id']}").json()["status"] != "done":
                        time.sleep(0.02)
                    times.append(time.perf_counter() - t0)
                return times
        finally:
            os.killpg(process.pid, signal.SIGTERM)
            process.wait(timeout=30)


def main() -> None:
    runs = [one_start() for _ in range(STARTS)]
    first = min(r[0] for r in runs)
    later = min(min(r[1:]) for r in runs)
    for k, run in enumerate(runs):
        print(f"start {k + 1}: " + ", ".join(f"{t:.2f} s" for t in run))
    print(f"first job {first:.2f} s, later jobs {later:.2f} s (min of {STARTS} starts)")
    print(f"first / later: {first / later:.1f}")


if __name__ == "__main__":
    main()
