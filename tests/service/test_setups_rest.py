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
