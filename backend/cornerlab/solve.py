"""One operating point as a result (`cornerlab solve`): the YMD keys without grid dimensions."""

from __future__ import annotations

from typing import Any

import numpy as np

from cornerlab import SOLVER_VERSION
from cornerlab.solver.core import Method
from cornerlab.vehicle import Vehicle
from cornerlab.ymd import DEG, points_json, solve_points


def solve_result(
    vehicle: Vehicle,
    speed: float,
    beta_deg: float,
    steer_deg: float,
    *,
    throttle: float | None = None,
    tangential_accel: float | None = None,
    method: Method = "fast",
    setup_name: str = "",
    setup_sha256: str = "",
) -> dict[str, Any]:
    """Solve one point [m/s, deg, deg] and return the result JSON of SPEC §7."""
    pts = solve_points(
        vehicle,
        speed,
        beta_deg / DEG,
        steer_deg / DEG,
        throttle=throttle,
        tangential_accel=tangential_accel,
        method=method,
    )
    points, wheels = points_json(vehicle, pts)
    return {
        "kind": "solve",
        "solver_version": SOLVER_VERSION,
        "setup": {
            "name": setup_name or vehicle.name,
            "sha256": setup_sha256,
            "tyre_sha256": list(vehicle.tyre_hashes),
        },
        "point": {
            "speed_mps": speed,
            "beta_deg": beta_deg,
            "steer_deg": steer_deg,
            "throttle": throttle,
            "tangential_accel_mps2": tangential_accel,
            "method": method,
        },
        "points": {k: np.asarray(v).item() if np.ndim(v) == 0 else v for k, v in points.items()},
        "wheels": wheels,
    }
