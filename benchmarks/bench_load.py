"""Read latency under load: 20 clients on the read endpoints while two large YMD jobs run.

Starts `cornerlab serve` (2 workers, a throw-away SQLite file, the reference setups loaded) on a
free loopback port, submits two 81 x 81 YMD jobs with the point-by-point reference method (so
both workers stay busy for the whole run), then lets 20 client threads, each with its own
keep-alive connection, cycle for 60 s through the read endpoints the dashboard uses: the setup
library, a setup, its revisions, the job list, a job, the results, the tyre library, health. It
also holds 50 idle event streams open on one of the running jobs (they cost nothing now: pushed
by the supervisor). Prints the request count, errors (any non-2xx or transport error) and the
p50/p95/p99 latency per endpoint and overall.

Run by hand: `.venv/bin/python benchmarks/bench_load.py [--seconds 60] [--clients 20]`. Every
request goes to 127.0.0.1 only, the loops are bounded by the duration, and the server is
stopped at the end.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-c", "import sys; from cornerlab.cli import main; sys.exit(main())"]
GRID = {"start": -10.0, "stop": 10.0, "count": 81}
IDLE_STREAMS = 50


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(tmp: str) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {**os.environ, "CORNERLAB_WORKERS": "2", "CORNERLAB_MAX_EVENT_STREAMS_PER_CLIENT": "100"}
    server = subprocess.Popen(
        [
            *CLI,
            "serve",
            "--port",
            str(port),
            "--database-url",
            f"sqlite:///{tmp}/load.db",
            "--load-examples",
            str(ROOT / "examples" / "setups"),
        ],
        env=env,
        cwd=tmp,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/api/health", timeout=2).status_code == 200:
                return server, url
        except httpx.HTTPError:
            time.sleep(0.2)
    server.kill()
    raise RuntimeError("cornerlab serve did not come up")


def hold_stream(url: str, stop: threading.Event) -> None:
    try:
        with httpx.stream("GET", url, timeout=None) as stream:
            for _ in stream.iter_lines():
                if stop.is_set():
                    return
    except httpx.HTTPError:
        pass


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--clients", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        server, url = start_server(tmp)
        stop = threading.Event()
        try:
            with httpx.Client(base_url=url, timeout=60) as client:
                setup_id = client.get("/api/setups").json()["data"][0]["id"]
                jobs = [
                    client.post(
                        "/api/jobs",
                        json={
                            "setup_id": setup_id,
                            "kind": "ymd",
                            "params": {
                                "speed_kph": 100.0 + 10 * k,
                                "beta_deg": GRID,
                                "steer_deg": GRID,
                                "method": "reference",
                            },
                        },
                    )
                    .raise_for_status()
                    .json()["id"]
                    for k in range(2)
                ]
                deadline = time.monotonic() + 60
                while any(client.get(f"/api/jobs/{j}").json()["status"] != "running" for j in jobs):
                    if time.monotonic() > deadline:
                        raise RuntimeError("the two jobs did not both start")
                    time.sleep(0.1)
            streams = [
                threading.Thread(
                    target=hold_stream, args=(f"{url}/api/jobs/{jobs[0]}/events", stop), daemon=True
                )
                for _ in range(IDLE_STREAMS)
            ]
            for stream in streams:
                stream.start()
            paths = [
                "/api/setups",
                f"/api/setups/{setup_id}",
                f"/api/setups/{setup_id}/revisions",
                "/api/jobs",
                f"/api/jobs/{jobs[0]}",
                "/api/results",
                "/api/tyres",
                "/api/health",
            ]
            latencies: dict[str, list[float]] = defaultdict(list)
            errors: list[str] = []
            lock = threading.Lock()
            end = time.monotonic() + args.seconds

            def reader(k: int) -> None:
                own: dict[str, list[float]] = defaultdict(list)
                with httpx.Client(base_url=url, timeout=30) as http:
                    n = k
                    while time.monotonic() < end:
                        path = paths[n % len(paths)]
                        n += 1
                        t0 = time.perf_counter()
                        try:
                            response = http.get(path)
                            ok = response.is_success
                        except httpx.HTTPError as exc:
                            ok, response = False, None
                            with lock:
                                errors.append(f"{path}: {type(exc).__name__}")
                        own[path].append(time.perf_counter() - t0)
                        if not ok and response is not None:
                            with lock:
                                errors.append(f"{path}: {response.status_code}")
                with lock:
                    for path, values in own.items():
                        latencies[path].extend(values)

            readers = [threading.Thread(target=reader, args=(k,)) for k in range(args.clients)]
            for thread in readers:
                thread.start()
            for thread in readers:
                thread.join()
            with httpx.Client(base_url=url, timeout=30) as client:
                states = [client.get(f"/api/jobs/{j}").json()["status"] for j in jobs]
        finally:
            stop.set()
            os.killpg(server.pid, signal.SIGINT)
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)

    def line(name: str, values: list[float]) -> str:
        ms = np.asarray(values) * 1000.0
        p50, p95, p99 = np.percentile(ms, [50, 95, 99])
        return f"{name:<32} {ms.size:>7} {p50:>8.1f} {p95:>8.1f} {p99:>8.1f}"

    everything = [v for values in latencies.values() for v in values]
    print(
        f"{args.clients} clients for {args.seconds:.0f} s on the read endpoints, two 81 x 81 "
        f"reference YMD jobs running (still {states} at the end), {IDLE_STREAMS} idle event "
        f"streams open; cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}"
    )
    print(f"{'endpoint':<32} {'requests':>7} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8}")
    for path in sorted(latencies):
        print(line(path, latencies[path]))
    print(line("all", everything))
    print(f"errors: {len(errors)}" + (f" (first: {errors[:5]})" if errors else ""))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
