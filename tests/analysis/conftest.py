"""Vehicles for the analysis tests: a linear-tyre car for closed forms, the reference setups."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cornerlab.vehicle import Vehicle
from tests.vehicles import linear_car

__all__ = ["DEG", "EXAMPLES", "REFERENCE_SETUPS", "TELEMETRY", "linear_car"]

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "setups"
TELEMETRY = ROOT / "examples" / "telemetry" / "synthetic-gt-lap.csv"
REFERENCE_SETUPS = ("rwd-gt-car", "fwd-touring-car", "formula-student")
DEG = np.pi / 180


@pytest.fixture(scope="session")
def vehicles() -> dict[str, Vehicle]:
    from cornerlab.setup import vehicle_from_file

    return {name: vehicle_from_file(EXAMPLES / f"{name}.json") for name in REFERENCE_SETUPS}
