"""Vehicles for the solver tests: a hand-built GT-like car and the example setups."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cornerlab.tyre import LinearTyre, TyreModel
from cornerlab.vehicle import (
    Aero,
    AxleSuspension,
    Brakes,
    Differential,
    Geometry,
    MassProperties,
    Powertrain,
    Steering,
    Tyres,
    Vehicle,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "setups"
REFERENCE_SETUPS = ("rwd-gt-car.json", "fwd-touring-car.json", "formula-student.json")
DEG = np.pi / 180


def linear_car(
    tyre: TyreModel | None = None,
    *,
    front_tyre: TyreModel | None = None,
    rear_tyre: TyreModel | None = None,
    diff: str = "open",
    **changes: Any,
) -> Vehicle:
    """A GT-sized car with no aero, no camber, toe or Ackermann (the single-track's assumptions)."""
    t = tyre or LinearTyre(cornering_stiffness=80_000.0, longitudinal_stiffness=150_000.0)
    v = Vehicle(
        name="test car",
        mass=MassProperties(1300.0, 1.378, 0.42, 2000.0, 90.0, 95.0, 0.36, 0.36),
        geometry=Geometry(2.6),
        front=AxleSuspension(1.65, 160_000 * 0.8**2, 900 / DEG, 0.04, 0.0, 0.0, 0.0),
        rear=AxleSuspension(1.62, 180_000 * 0.75**2, 500 / DEG, 0.09, 0.0, 0.0, 0.0),
        chassis_torsional_stiffness=None,
        tyres=Tyres(front_tyre or t, rear_tyre or t, 315_000.0, 0.3943, 0.0),
        steering=Steering(12.0, 0.0),
        aero=Aero(0.0, 0.0, 0.42, 1.2, 0.4),
        powertrain=Powertrain("RWD", 370_000.0, 6000.0, 0.0),
        differential_front=None,
        differential_rear=Differential(diff, 100.0, 0.45),  # type: ignore[arg-type]
        brakes=Brakes(9000.0, 0.6),
    )
    return dataclasses.replace(v, **changes) if changes else v


@pytest.fixture(scope="session")
def reference_vehicles() -> dict[str, Vehicle]:
    from cornerlab.setup import load_setup, to_vehicle

    out = {}
    for name in REFERENCE_SETUPS:
        setup, base = load_setup(EXAMPLES / name)
        out[name] = to_vehicle(setup, base_dir=base)
    return out
