"""Fixtures of the solver tests (vehicles are in tests/vehicles.py)."""

from __future__ import annotations

import pytest

from cornerlab.vehicle import Vehicle
from tests.vehicles import DEG, EXAMPLES, GT_TIR, gt_tyre, linear_car

__all__ = ["DEG", "EXAMPLES", "GT_TIR", "REFERENCE_SETUPS", "gt_tyre", "linear_car"]

REFERENCE_SETUPS = ("rwd-gt-car.json", "fwd-touring-car.json", "formula-student.json")


@pytest.fixture(scope="session")
def reference_vehicles() -> dict[str, Vehicle]:
    from cornerlab.setup import vehicle_from_file

    return {name: vehicle_from_file(EXAMPLES / name) for name in REFERENCE_SETUPS}
