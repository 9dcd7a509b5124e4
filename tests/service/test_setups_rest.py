"""Setup endpoints beyond the basic round trip: plausibility warnings of `POST /api/setups/
validate` and the setup sheet of a revision."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from tests.service.conftest import ServiceProcess


@pytest.fixture(scope="module")
def client(served: ServiceProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=served.url, timeout=30) as http:
        yield http


def _setup(client: httpx.Client, name: str) -> dict[str, Any]:
    row = next(s for s in client.get("/api/setups").json()["data"] if s["name"] == name)
    detail: dict[str, Any] = client.get(f"/api/setups/{row['id']}").json()
    return detail


def test_validate_answers_plausibility_warnings(client: httpx.Client) -> None:
    body = copy.deepcopy(_setup(client, "RWD GT car")["latest"]["setup"])
    plain = client.post("/api/setups/validate", json={"setup": body})
    assert plain.status_code == 200 and plain.json()["valid"] is True
    assert plain.json()["warnings"] == []

    # Issue 15: a 130 t car, a 1.6 million N/mm spring and a 14,505 N·m/deg bar all validated
    # silently. They still validate (soft checks never block) but each is named.
    body["mass"]["total_kg"] = 130_000.0
    body["suspension"]["front"]["spring_rate_N_per_m"] = 1.6e9
    body["suspension"]["rear"]["arb_roll_stiffness_Nm_per_deg"] = 14_505.0
    answer = client.post("/api/setups/validate", json={"setup": body})
    assert answer.status_code == 200, answer.text
    checked = answer.json()
    assert checked["valid"] is True
    by_loc: dict[tuple[str, ...], str] = {}
    for warning in checked["warnings"]:
        loc = tuple(warning["loc"])
        by_loc[loc] = f"{by_loc.get(loc, '')}{warning['msg']}; "
    assert "total mass 130000 kg" in by_loc[("body", "setup", "mass", "total_kg")]
    spring = by_loc[("body", "setup", "suspension", "front", "spring_rate_N_per_m")]
    assert "1600000 N/mm" in spring and "(5 to 1000 N/mm)" in spring
    bar = by_loc[("body", "setup", "suspension", "rear", "arb_roll_stiffness_Nm_per_deg")]
    assert "14505 N·m/deg" in bar
    # A warning is not an error: the same body is stored.
    created = client.post("/api/setups", json={"setup": {**body, "name": "Typo car"}})
    assert created.status_code == 201, created.text


def test_setup_sheet_of_a_revision(client: httpx.Client) -> None:
    detail = _setup(client, "FWD touring car")
    sheet = client.get(f"/api/setups/{detail['id']}/revisions/1/sheet")
    assert sheet.status_code == 200, sheet.text
    body = sheet.json()
    assert body["setup"] == detail["latest"]["setup"] and body["warnings"] == []
    derived = body["derived"]
    front = detail["latest"]["setup"]["suspension"]["front"]
    # Wheel rate = spring rate · motion ratio² (SPEC §3), to rounding.
    assert derived["front"]["wheel_rate_N_per_m"] == pytest.approx(
        front["spring_rate_N_per_m"] * front["motion_ratio"] ** 2, rel=1e-12
    )
    assert 0.0 < derived["lltd_front"] < 1.0
    assert derived["front_weight_share"] == pytest.approx(0.6, rel=1e-12)
    assert client.get(f"/api/setups/{detail['id']}/revisions/99/sheet").status_code == 404


def test_setup_record_copy_source_filters_and_paging(client: httpx.Client) -> None:
    gt = _setup(client, "RWD GT car")
    body = {**gt["latest"]["setup"], "name": "Spa FP2 GT"}
    created = client.post(
        "/api/setups",
        json={
            "setup": body,
            "car": "GT #7",
            "event": "Spa 2026",
            "session": "FP2",
            "tags": ["#wet", "baseline", "wet", " "],
            "source": {"setup_id": gt["id"], "revision": 1},
        },
    )
    assert created.status_code == 201, created.text
    record = created.json()
    assert (record["car"], record["event"], record["session"]) == ("GT #7", "Spa 2026", "FP2")
    # Tags are kept without `#`, once each, blanks dropped.
    assert record["tags"] == ["wet", "baseline"]
    assert (record["source_setup_id"], record["source_revision"]) == (gt["id"], 1)
    # The record is not physics: the setup JSON is the body as sent.
    assert record["latest"]["setup"] == body
    missing = client.post(
        "/api/setups", json={"setup": body, "source": {"setup_id": gt["id"], "revision": 99}}
    )
    assert missing.status_code == 404

    patched = client.patch(f"/api/setups/{record['id']}", json={"session": "Q", "tags": ["dry"]})
    assert patched.status_code == 200, patched.text
    assert patched.json()["session"] == "Q" and patched.json()["car"] == "GT #7"
    assert patched.json()["revision"] == 1  # filing it made no revision

    def names(**params: Any) -> list[str]:
        listing = client.get("/api/setups", params=params)
        assert listing.status_code == 200, listing.text
        return [row["name"] for row in listing.json()["data"]]

    assert names(car="GT #7") == ["Spa FP2 GT"]
    assert names(session="Q", event="Spa 2026") == ["Spa FP2 GT"]
    assert names(tag="dry") == ["Spa FP2 GT"] and names(tag="wet") == []
    # Text search: name, car, event, session, tags and notes, any case.
    assert "Spa FP2 GT" in names(q="gt #7") and "Formula Student car" in names(q="FORMULA")

    everything = client.get("/api/setups", params={"limit": 1000}).json()
    first_page = client.get("/api/setups", params={"limit": 2}).json()
    second_page = client.get("/api/setups", params={"limit": 2, "offset": 2}).json()
    assert first_page["total"] == everything["total"] == len(everything["data"])
    assert [r["id"] for r in first_page["data"] + second_page["data"]] == [
        r["id"] for r in everything["data"][:4]
    ]
    # The listing carries what the library page shows: no request per setup is needed.
    row = next(r for r in everything["data"] if r["id"] == record["id"])
    assert row["notes"] == body.get("notes", "") and row["latest_author"] == "anonymous"


def test_edit_from_an_older_revision_and_revert(client: httpx.Client) -> None:
    fwd = _setup(client, "FWD touring car")
    body = copy.deepcopy(fwd["latest"]["setup"])
    created = client.post("/api/setups", json={"setup": {**body, "name": "Revert car"}}).json()
    setup_id = created["id"]
    first = created["latest"]["setup"]
    second = copy.deepcopy(first)
    second["suspension"]["front"]["arb_roll_stiffness_Nm_per_deg"] = 900.0
    r2 = client.post(f"/api/setups/{setup_id}/revisions", json={"setup": second, "note": "bar"})
    assert r2.json()["based_on_revision"] == 1 and r2.json()["parent_revision"] == 1
    # Edited from r1 while r2 is the latest: r3's parent is r2, its base r1.
    third = copy.deepcopy(first)
    third["mass"]["total_kg"] = 1190.0
    r3 = client.post(
        f"/api/setups/{setup_id}/revisions",
        json={"setup": third, "note": "from r1", "based_on_revision": 1},
    ).json()
    assert (r3["revision"], r3["parent_revision"], r3["based_on_revision"]) == (3, 2, 1)
    bad = client.post(
        f"/api/setups/{setup_id}/revisions", json={"setup": third, "based_on_revision": 7}
    )
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "based_on_revision"]

    reverted = client.post(f"/api/setups/{setup_id}/revisions/2/revert", json={})
    assert reverted.status_code == 201, reverted.text
    r4 = reverted.json()
    assert (r4["revision"], r4["parent_revision"], r4["based_on_revision"]) == (4, 3, 2)
    assert r4["note"] == "revert to r2" and r4["setup"] == second
    assert r4["sha256"] == r2.json()["sha256"]
    history = client.get(f"/api/setups/{setup_id}/revisions").json()["data"]
    assert [h["revision"] for h in history] == [1, 2, 3, 4]
    assert client.post(f"/api/setups/{setup_id}/revisions/9/revert", json={}).status_code == 404
