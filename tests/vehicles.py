"""Vehicles shared by the physics tests: a hand-built GT-sized car and the example setups."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab.tyre import LinearTyre, MagicFormulaTyre, TyreModel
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

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "setups"
GT_TIR = ROOT / "examples" / "tyres" / "mfeval" / "MagicFormula61_Parameters.tir"
DEG = np.pi / 180


def linear_car(
    tyre: TyreModel | None = None,
    *,
    front_tyre: TyreModel | None = None,
    rear_tyre: TyreModel | None = None,
    diff: str = "open",
    **changes: Any,
) -> Vehicle:
    """A GT-sized car with load-independent linear tyres (unless given) and none of what the
    single-track model leaves out: no aero, camber, camber gain, toe or Ackermann."""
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


def gt_tyre() -> MagicFormulaTyre:
    """The GT example's MF 6.1 tyre."""
    return MagicFormulaTyre.from_file(GT_TIR)
