"""Vehicles for the analysis tests: a linear-tyre car for closed forms, the reference setups."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cornerlab.tyre import LinearTyre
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

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "setups"
TELEMETRY = ROOT / "examples" / "telemetry" / "synthetic-gt-lap.csv"
REFERENCE_SETUPS = ("rwd-gt-car", "fwd-touring-car", "formula-student")
DEG = np.pi / 180


def linear_car(**changes: Any) -> Vehicle:
    """A GT-sized car with load-independent linear tyres and none of what the single-track model
    leaves out: no aero, camber, camber gain, toe or Ackermann; an open differential."""
    tyre = LinearTyre(cornering_stiffness=80_000.0, longitudinal_stiffness=150_000.0)
    v = Vehicle(
        name="linear car",
        mass=MassProperties(1300.0, 1.378, 0.42, 2000.0, 90.0, 95.0, 0.36, 0.36),
        geometry=Geometry(2.6),
        front=AxleSuspension(1.65, 160_000 * 0.8**2, 900 / DEG, 0.04, 0.0, 0.0, 0.0),
        rear=AxleSuspension(1.62, 180_000 * 0.75**2, 500 / DEG, 0.09, 0.0, 0.0, 0.0),
        chassis_torsional_stiffness=None,
        tyres=Tyres(tyre, tyre, 315_000.0, 0.3943, 0.0),
        steering=Steering(12.0, 0.0),
        aero=Aero(0.0, 0.0, 0.42, 1.2, 0.4),
        powertrain=Powertrain("RWD", 370_000.0, 6000.0, 0.0),
        differential_front=None,
        differential_rear=Differential("open"),
        brakes=Brakes(9000.0, 0.6),
    )
    return dataclasses.replace(v, **changes) if changes else v


@pytest.fixture(scope="session")
def vehicles() -> dict[str, Vehicle]:
    from cornerlab.setup import vehicle_from_file

    return {name: vehicle_from_file(EXAMPLES / f"{name}.json") for name in REFERENCE_SETUPS}
