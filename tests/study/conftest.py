"""Shared inputs of the study and optimisation tests: the GT car and small YMD grids."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "setups"
STUDIES = ROOT / "examples" / "studies"
GT = EXAMPLES / "rwd-gt-car.json"
FRONT_ARB = "suspension.front.arb_roll_stiffness_Nm_per_deg"
REAR_ARB = "suspension.rear.arb_roll_stiffness_Nm_per_deg"
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "tangential_accel_mps2": 0.0,
}
"""A 9 x 9 diagram (2 deg spacing): cheap, and it has a trim line and a limit."""


def gt() -> dict[str, Any]:
    body: dict[str, Any] = json.loads(GT.read_text())
    return body


def ymd_analysis(**params: Any) -> dict[str, Any]:
    return {"kind": "ymd", "params": {**SMALL_YMD, **params}}
