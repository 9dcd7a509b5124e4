"""Concurrent writers of one setup: revisions are serialised, a stale edit is a 409.

`concurrent_revisions` is run here on SQLite and by `test_postgres.py` on PostgreSQL.
"""

from __future__ import annotations

import copy
import threading
from typing import Any

import httpx

from tests.service.conftest import REPO, ServiceProcess, example_body

CLIENTS = 10
EDITS_PER_CLIENT = 6
TYRE_FILE = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"


def new_setup(client: httpx.Client) -> tuple[int, dict[str, Any]]:
    """A new setup (the RWD GT reference with its tyre uploaded): (its id, its body)."""
    uploaded = client.post("/api/tyres", files={"file": (TYRE_FILE.name, TYRE_FILE.read_bytes())})
    assert uploaded.status_code in (200, 201), uploaded.text
    body = example_body("rwd-gt-car.json")
    for axle in ("front", "rear"):
        body["tyres"][axle] = {"model": "mf", "tir_sha256": uploaded.json()["sha256"]}
    created = client.post("/api/setups", json={"setup": body, "note": "concurrency"})
    assert created.status_code == 201, created.text
    return int(created.json()["id"]), body


def concurrent_revisions(base_url: str) -> None:
    """10 clients each add 6 different revisions to one setup at the same time: every request
    is acknowledged (201), every revision is stored once, numbered 2..61 without a gap, each on
    top of the one before."""
    with httpx.Client(base_url=base_url, timeout=60) as client:
        setup_id, body = new_setup(client)
    statuses: list[int] = []
    failures: list[str] = []
    start = threading.Barrier(CLIENTS)

    def writer(k: int) -> None:
        with httpx.Client(base_url=base_url, timeout=120) as own:
            start.wait()
            for n in range(EDITS_PER_CLIENT):
                edit = copy.deepcopy(body)
                # Distinct per client and edit, so no revision equals the one before.
                edit["mass"]["total_kg"] = body["mass"]["total_kg"] + 1 + k * 100 + n
                try:
                    response = own.post(
                        f"/api/setups/{setup_id}/revisions",
                        json={"setup": edit, "note": f"client {k} edit {n}"},
                    )
                except httpx.HTTPError as exc:  # a dropped connection is a failure too
                    failures.append(f"client {k} edit {n}: {type(exc).__name__}: {exc}")
                    continue
                statuses.append(response.status_code)
                if response.status_code != 201:
                    failures.append(f"client {k} edit {n}: {response.status_code} {response.text}")

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(CLIENTS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert failures == [], failures[:5]
    assert statuses == [201] * CLIENTS * EDITS_PER_CLIENT
    with httpx.Client(base_url=base_url, timeout=60) as client:
        history = client.get(f"/api/setups/{setup_id}/revisions", params={"limit": 1000}).json()[
            "data"
        ]
        latest = client.get(f"/api/setups/{setup_id}").json()
    total = 1 + CLIENTS * EDITS_PER_CLIENT
    assert [r["revision"] for r in history] == list(range(1, total + 1))
    assert [r["parent_revision"] for r in history] == [None, *range(1, total)]
    notes = {r["note"] for r in history[1:]}
    assert len(notes) == CLIENTS * EDITS_PER_CLIENT
    assert latest["revision"] == total


def stale_revision_conflicts(base_url: str) -> None:
    """An edit made on revision n after someone else stored n+1 is a 409 naming the field,
    and stores nothing; made on the latest revision it is stored."""
    with httpx.Client(base_url=base_url, timeout=60) as client:
        setup_id, body = new_setup(client)
        first, second = copy.deepcopy(body), copy.deepcopy(body)
        first["mass"]["total_kg"] += 1.0
        second["mass"]["total_kg"] += 2.0
        kept = client.post(
            f"/api/setups/{setup_id}/revisions", json={"setup": first, "parent_revision": 1}
        )
        assert kept.status_code == 201, kept.text
        stale = client.post(
            f"/api/setups/{setup_id}/revisions", json={"setup": second, "parent_revision": 1}
        )
        assert stale.status_code == 409, stale.text
        [error] = stale.json()["detail"]
        assert error["loc"] == ["body", "parent_revision"] and error["type"] == "conflict"
        assert "revision 2" in error["msg"]
        assert client.get(f"/api/setups/{setup_id}").json()["revision"] == 2
        rebased = client.post(
            f"/api/setups/{setup_id}/revisions", json={"setup": second, "parent_revision": 2}
        )
        assert rebased.status_code == 201 and rebased.json()["revision"] == 3


def test_concurrent_revisions_are_serialised_on_sqlite(served: ServiceProcess) -> None:
    concurrent_revisions(served.url)


def test_a_stale_revision_is_a_conflict_on_sqlite(served: ServiceProcess) -> None:
    stale_revision_conflicts(served.url)
