"""Shared data of the lap tests: the example tracks and setups, and the GT car's g-g-V."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cornerlab.gg import Envelope
from cornerlab.lap_envelope import (
    GGV,
    ThrottleScan,
    compute_envelopes,
    ggv_from_envelopes,
    lap_speeds,
    throttle_scan,
)
from cornerlab.setup import vehicle_from_file
from cornerlab.vehicle import Vehicle

ROOT = Path(__file__).resolve().parents[2]
TRACKS = ROOT / "examples" / "tracks"
SETUPS = ROOT / "examples" / "setups"


@dataclass(frozen=True)
class CarGGV:
    """A car's g-g-V on the default speed set and on a denser one that contains it."""

    vehicle: Vehicle
    scan: ThrottleScan
    default: GGV
    dense: GGV
    envelopes: list[Envelope]
    """The dense set's envelopes."""


@pytest.fixture(scope="session")
def gt() -> CarGGV:
    """The GT example's g-g-V: the default speed set plus the midpoints between its speeds,
    computed in one batch; the default g-g-V uses its own speeds' envelopes of that batch."""
    vehicle = vehicle_from_file(SETUPS / "rwd-gt-car.json")
    scan = throttle_scan(vehicle)
    default = lap_speeds(scan.top_speed)
    dense = np.sort(np.concatenate([default, 0.5 * (default[1:] + default[:-1])]))
    envelopes, notes = compute_envelopes(vehicle, dense)
    mine = [e for e in envelopes if np.any(e.speed == default)]
    return CarGGV(
        vehicle=vehicle,
        scan=scan,
        default=ggv_from_envelopes(mine, scan, warnings=notes),
        dense=ggv_from_envelopes(envelopes, scan, warnings=notes),
        envelopes=envelopes,
    )
