"""Study and optimise jobs over REST on both runners: samples in parallel chunks (the local
runner's slots as a pool of the job's own, or the Dask cluster the job runs on), progress per
sample, a cancel that keeps the finished samples, the best setup stored as a revision, and the
worked examples of issue 14 in small.

The service runs in this process (uvicorn in a thread) with the runner given to it, so the
tests can see the local job's process group and use an in-process Dask LocalCluster.
"""

from __future__ import annotations

import copy
import json
import os
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import distributed
import httpx
import pytest
import uvicorn

from cornerlab.service.app import create_app
from cornerlab.service.db import migrate, session_scope
from cornerlab.service.jobs import execute
from cornerlab.service.runner import DaskRunner, LocalRunner, Runner
from cornerlab.service.seed import load_examples
from cornerlab.service.settings import Settings
from tests.service.conftest import ALEMBIC_DIR, EXAMPLES, free_port, wait_for

FRONT_ARB = "suspension.front.arb_roll_stiffness_Nm_per_deg"
REAR_ARB = "suspension.rear.arb_roll_stiffness_Nm_per_deg"
BALANCE = "aero.balance_front"
CG = "mass.cg_to_front_axle_m"
US = "understeer_gradient_deg_per_g"
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "tangential_accel_mps2": 0.0,
}
"""A 9 x 9 diagram: cheap, with a trim line and a limit."""
BAR_GRID = {
    "parameters": [
        {"path": FRONT_ARB, "min": 300.0, "max": 1500.0, "count": 3},
        {"path": REAR_ARB, "min": 200.0, "max": 1000.0, "count": 2},
    ],
    "design": "grid",
    "analysis": {"kind": "ymd", "params": SMALL_YMD},
    "outputs": ["max_trim_ay_mps2", "limit_yaw_moment_Nm", US, "stability_Nm_per_deg"],
    "tornado": False,
}
"""Worked example 3 in small: a 3 x 2 front x rear bar grid."""
LONG_STUDY = {
    "parameters": [{"path": FRONT_ARB, "min": 300.0, "max": 1500.0}],
    "design": "lhs",
    "samples": 400,
    "seed": 3,
    "analysis": {"kind": "ymd", "params": SMALL_YMD},
    "outputs": ["max_trim_ay_mps2"],
    "tornado": False,
}
"""Long enough (minutes) to be cancelled while it runs."""


def _balance_cg(budget: int, low: float = 0.35, **changes: Any) -> dict[str, Any]:
    return {
        "parameters": [
            {"path": BALANCE, "min": low, "max": 0.55},
            {"path": CG, "min": 1.2, "max": 1.6},
        ],
        "analysis": {"kind": "ymd", "params": {**SMALL_YMD, "speed_kph": 160.0}},
        "objective": {"output": "max_trim_ay_mps2", "sense": "max"},
        "constraints": [{"output": US, "min": 0.5, "max": 1.5}],
        "budget": budget,
        "seed": 2,
        "method": "tpe",
        **changes,
    }


@dataclass
class Live:
    url: str
    client: httpx.Client
    runner: Runner
    setup_id: int

    def submit(self, kind: str, params: dict[str, Any], setup_id: int | None = None) -> int:
        body = {"setup_id": setup_id or self.setup_id, "kind": kind, "params": params}
        posted = self.client.post("/api/jobs", json=body)
        assert posted.status_code == 202, posted.text
        return int(posted.json()["id"])

    def run(self, kind: str, params: dict[str, Any], setup_id: int | None = None) -> Any:
        job = wait_for(self.client, self.submit(kind, params, setup_id), timeout=600)
        assert job["status"] == "done", job
        return job, self.client.get(f"/api/jobs/{job['id']}/result").json()


def _serve(tmp: Path, runner: Runner, workers: int) -> Iterator[Live]:
    url = f"sqlite:///{tmp / 'studies.db'}"
    migrate(url, ALEMBIC_DIR)
    settings = Settings(database_url=url, workers=workers, cancel_grace_s=30.0)
    app = create_app(settings, runner=runner)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    with session_scope(app.state.sessions) as session:
        load_examples(session, EXAMPLES)
    base = f"http://127.0.0.1:{port}"
    with httpx.Client(base_url=base, timeout=60) as client:
        setups = client.get("/api/setups").json()["data"]
        gt = next(s["id"] for s in setups if s["name"] == "RWD GT car")
        try:
            yield Live(url=base, client=client, runner=runner, setup_id=gt)
        finally:
            server.should_exit = True
            thread.join(timeout=60)


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    runner = LocalRunner(workers=2, job_function=execute)
    yield from _serve(tmp_path_factory.mktemp("local"), runner, workers=2)


@pytest.fixture(scope="module")
def dask(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        runner = DaskRunner(cluster.scheduler_address, execute, max_in_flight=4)
        yield from _serve(tmp_path_factory.mktemp("dask"), runner, workers=2)


@pytest.fixture(params=["local", "dask"])
def live(request: pytest.FixtureRequest) -> Live:
    served: Live = request.getfixturevalue(request.param)
    return served


def _events(live: Live, job_id: int, out: list[tuple[str, dict[str, Any]]]) -> None:
    with httpx.stream("GET", f"{live.url}/api/jobs/{job_id}/events", timeout=600) as stream:
        name = ""
        for line in stream.iter_lines():
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                out.append((name, json.loads(line.removeprefix("data: "))))


def _revision_with(live: Live, changes: dict[str, float]) -> int:
    """A new setup: the GT car with `changes` (dotted setup paths) written in; its id."""
    body = copy.deepcopy(live.client.get(f"/api/setups/{live.setup_id}").json()["latest"]["setup"])
    for path, value in changes.items():
        *parents, leaf = path.split(".")
        node = body
        for key in parents:
            node = node[key]
        node[leaf] = value
    created = live.client.post("/api/setups", json={"setup": body, "note": "bar sample"})
    assert created.status_code == 201, created.text
    return int(created.json()["id"])


def test_bar_grid_runs_in_chunks_with_progress_and_equals_separate_ymd_jobs(live: Live) -> None:
    job_id = live.submit("study", BAR_GRID)
    received: list[tuple[str, dict[str, Any]]] = []
    follower = threading.Thread(target=_events, args=(live, job_id, received))
    follower.start()
    job = wait_for(live.client, job_id, timeout=600)
    follower.join(timeout=60)
    assert job["status"] == "done", job
    result = live.client.get(f"/api/jobs/{job_id}/result").json()
    # Local: the job took both slots and ran its chunks on a pool of two processes of its own;
    # Dask: the job's task submitted them to its cluster.
    assert result["runner"] == ("dask" if isinstance(live.runner, DaskRunner) else "local")
    assert result["cancelled"] is False and result["summary"]["done"] == 6
    progress = [data["progress"] for name, data in received if name == "progress"]
    assert received[-1][0] == "end" and received[-1][1]["status"] == "done"
    # Progress per finished sample: more than one step, never backwards.
    assert len(set(progress)) >= 2 and progress == sorted(progress)
    # Worked example 3: a sample's outputs are those of a separate YMD job of that setup.
    for sample in (result["samples"][0], result["samples"][-1]):
        setup_id = _revision_with(live, sample["values"])
        _, ymd = live.run("ymd", SMALL_YMD, setup_id)
        assert {k: ymd["metrics"][k] for k in sample["outputs"]} == sample["outputs"]


def test_a_cancelled_study_ends_cancelled_with_its_finished_samples(live: Live) -> None:
    job_id = live.submit("study", LONG_STUDY)
    deadline = time.monotonic() + 300
    while live.client.get(f"/api/jobs/{job_id}").json()["progress"] < 0.02:
        assert time.monotonic() < deadline, "no progress"
        time.sleep(0.2)
    assert live.client.post(f"/api/jobs/{job_id}/cancel").status_code == 200
    job = wait_for(live.client, job_id, timeout=120)
    assert job["status"] == "cancelled" and job["result"] is not None, job
    response = live.client.get(f"/api/jobs/{job_id}/result")
    assert response.status_code == 200
    result = response.json()
    statuses = [s["status"] for s in result["samples"]]
    assert result["cancelled"] is True
    assert 0 < statuses.count("done") < len(statuses) and "cancelled" in statuses
    assert statuses.count("done") == result["summary"]["done"]
    # Nothing of it runs on: the slots are free for the next job, at once.
    started = time.monotonic()
    live.run("ymd", SMALL_YMD)
    assert time.monotonic() - started < 60
    if isinstance(live.runner, DaskRunner):
        with distributed.Client(live.runner._client.scheduler.address) as client:
            assert not any(client.processing().values())


def _group(pid: int) -> set[int]:
    """Live processes (not zombies) of process group `pid`."""
    members = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z" and int(fields[2]) == pid:
            members.add(int(entry))
    return members


def test_a_killed_study_takes_its_pool_down(local: Live) -> None:
    runner = local.runner
    assert isinstance(runner, LocalRunner)
    job_id = local.submit("study", LONG_STUDY)
    deadline = time.monotonic() + 300
    while local.client.get(f"/api/jobs/{job_id}").json()["progress"] < 0.02:
        assert time.monotonic() < deadline, "no progress"
        time.sleep(0.2)
    pid = runner.pids()[job_id]
    assert pid is not None
    group = _group(pid)
    # The job, its pool's forkserver and its two pool workers.
    assert len(group) >= 3, group
    runner.kill(job_id)
    deadline = time.monotonic() + 30
    while _group(pid):
        assert time.monotonic() < deadline, _group(pid)
        time.sleep(0.1)
    job = wait_for(local.client, job_id, timeout=60)
    assert job["status"] == "cancelled"


def test_optimise_job_and_its_best_setup_stored_as_a_revision(live: Live) -> None:
    # A copy of the GT car takes the revision (the other tests run on the GT car itself); its
    # balance (0.42) is outside the box, so the best is never the base setup.
    setup_id = _revision_with(live, {})
    job, result = live.run("optimise", _balance_cg(budget=8, low=0.44), setup_id)
    assert result["runner"] == ("dask" if isinstance(live.runner, DaskRunner) else "local")
    assert result["cancelled"] is False and len(result["evaluations"]) <= 8
    best = result["best"]
    before = live.client.get(f"/api/setups/{setup_id}").json()["revision"]
    stored = live.client.post(f"/api/jobs/{job['id']}/best-setup", json={"note": "from opt"})
    assert stored.status_code == 201, stored.text
    revision = stored.json()
    assert revision["revision"] == before + 1 and revision["setup_id"] == setup_id
    assert revision["note"] == f"from opt; {best['note']} (optimise job {job['id']})"
    assert revision["setup"]["aero"]["balance_front"] == best["values"][BALANCE]
    assert revision["setup"]["mass"]["cg_to_front_axle_m"] == best["values"][CG]
    assert revision["based_on_revision"] == job["revision"]
    again = live.client.post(f"/api/jobs/{job['id']}/best-setup", json={})
    assert again.status_code == 409 and "already" in again.json()["detail"][0]["msg"]
    assert live.client.get(f"/api/setups/{setup_id}").json()["revision"] == before + 1


def test_best_setup_needs_a_done_optimisation_of_setup_fields(local: Live) -> None:
    ymd, _ = local.run("ymd", SMALL_YMD)
    wrong = local.client.post(f"/api/jobs/{ymd['id']}/best-setup", json={})
    assert wrong.status_code == 409 and "not an optimise job" in wrong.json()["detail"][0]["msg"]
    driver = {
        "parameters": [
            {"path": "params.beta_deg", "min": -10.0, "max": 0.0},
            {"path": "params.steer_deg", "min": 0.0, "max": 4.0},
        ],
        "analysis": {"kind": "solve", "params": {"speed_kph": 100.0, "tangential_accel_mps2": 0}},
        "objective": {"output": "ay_mps2", "sense": "max"},
        "budget": 6,
        "seed": 1,
    }
    inputs, _ = local.run("optimise", driver)
    none = local.client.post(f"/api/jobs/{inputs['id']}/best-setup", json={})
    assert none.status_code == 409 and "analysis parameters only" in none.json()["detail"][0]["msg"]
    queued = local.submit("optimise", _balance_cg(budget=200))
    local.client.post(f"/api/jobs/{queued}/cancel")
    assert wait_for(local.client, queued, timeout=120)["status"] == "cancelled"
    early = local.client.post(f"/api/jobs/{queued}/best-setup", json={})
    assert early.status_code == 409
    assert "only a done optimisation" in early.json()["detail"][0]["msg"]
    assert local.client.post(f"/api/jobs/{2**31 - 1}/best-setup", json={}).status_code == 404


def test_worked_examples_one_and_two_over_rest(local: Live) -> None:
    """Issue 14's examples 1 and 2 in small (as tests/study/test_optimise.py runs them in
    process): the optimiser's best is within 0.5 % of a grid study's best feasible point in
    fewer evaluations, and the best driver input gives the YMD's maximum trimmed a_y within the
    YMD's refinement tolerance."""
    grid = {
        "parameters": [
            {"path": BALANCE, "min": 0.35, "max": 0.55, "count": 7},
            {"path": CG, "min": 1.2, "max": 1.6, "count": 7},
        ],
        "design": "grid",
        "analysis": {"kind": "ymd", "params": {**SMALL_YMD, "speed_kph": 160.0}},
        "outputs": ["max_trim_ay_mps2", US],
        "tornado": False,
    }
    _, study = local.run("study", grid)
    feasible = [
        s for s in study["samples"] if s["status"] == "done" and 0.5 <= s["outputs"][US] <= 1.5
    ]
    target = max(s["outputs"]["max_trim_ay_mps2"] for s in feasible)
    _, optimised = local.run("optimise", _balance_cg(budget=32))
    best = optimised["best"]
    assert best["feasible"] and 0.5 <= best["outputs"][US] <= 1.5
    assert best["outputs"]["max_trim_ay_mps2"] >= 0.995 * target
    assert len(optimised["evaluations"]) <= 32 < len(study["samples"])

    ymd = {}
    for count in (17, 49):
        axis = {"start": -8.0, "stop": 8.0, "count": count}
        params = {**SMALL_YMD, "beta_deg": axis, "steer_deg": axis}
        ymd[count] = local.run("ymd", params)[1]["metrics"]["max_trim_ay_mps2"]
    # The YMD's own refinement tolerance: how far its value moves on a grid three times finer.
    tolerance = abs(ymd[17] - ymd[49])
    driver = {
        "parameters": [
            {"path": "params.beta_deg", "min": -10.0, "max": 0.0},
            {"path": "params.steer_deg", "min": 0.0, "max": 4.0},
        ],
        "analysis": {"kind": "solve", "params": {"speed_kph": 100.0, "tangential_accel_mps2": 0}},
        "objective": {"output": "ay_mps2", "sense": "max"},
        "constraints": [{"output": "yaw_moment_Nm", "min": -5.0, "max": 5.0}],
        "budget": 200,
        "seed": 2,
        "method": "tpe",
    }
    _, inputs = local.run("optimise", driver)
    assert inputs["best"]["feasible"]
    assert abs(inputs["best"]["outputs"]["ay_mps2"] - ymd[49]) <= tolerance


def test_a_study_of_lap_time_on_a_stored_track(local: Live) -> None:
    track = EXAMPLES.parent / "tracks" / "skidpad.csv"
    sha = local.client.post(
        "/api/tracks", files={"file": (track.name, track.read_bytes(), "text/csv")}
    ).json()["sha256"]
    lap = {"track_sha256": sha, "track_name": track.name, "speed_count": 3, "ax_levels": 1}
    spec = {
        "parameters": [{"path": "aero.downforce_area_m2", "values": [2.2, 2.42]}],
        "design": "grid",
        "analysis": {"kind": "lap", "params": lap},
        "outputs": ["lap_time_s"],
        "tornado": False,
    }
    unknown = {**spec, "analysis": {"kind": "lap", "params": {**lap, "track_sha256": "3" * 64}}}
    refused = local.client.post(
        "/api/jobs", json={"setup_id": local.setup_id, "kind": "study", "params": unknown}
    )
    assert refused.status_code == 422
    loc = refused.json()["detail"][0]["loc"]
    assert loc == ["body", "params", "analysis", "params", "track_sha256"]
    _, study = local.run("study", spec)
    assert study["summary"]["done"] == 2, study["samples"]
    _, alone = local.run("lap", lap)
    # The first sample is the GT car as it is: the lap job's time exactly (same code and
    # input); the other one's downforce reached its lap.
    times = [s["outputs"]["lap_time_s"] for s in study["samples"]]
    assert times[0] == alone["lap_time_s"] and times[1] != times[0]
