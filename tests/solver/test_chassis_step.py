"""The structured chassis Newton step equals a dense solve of the same system."""

from __future__ import annotations

import numpy as np

from cornerlab.suspension import AxleJacobian, ChassisJacobian, chassis_newton_step

NONZERO = [
    "00",
    "01",
    "02",
    "03",
    "04",
    "11",
    "12",
    "15",
    "16",
    "21",
    "22",
    "33",
    "34",
    "35",
    "36",
    "43",
    "44",
    "55",
    "56",
    "65",
    "66",
]


def test_structured_step_matches_a_dense_solve() -> None:
    rng = np.random.default_rng(7)
    n = 200
    entries = {k: rng.uniform(0.5, 2.0, n) * rng.choice([-1.0, 1.0], n) for k in NONZERO}
    # Diagonal-ish magnitudes like the physical system (stiffness rows dominate).
    for k in ("00", "12", "21", "34", "43", "55", "66"):
        entries[k] = entries[k] * 5.0
    b = rng.normal(size=(n, 7))
    dense = np.zeros((n, 7, 7))
    for key, value in entries.items():
        dense[:, int(key[0]), int(key[1])] = value
    dense[:, 2, 0] = dense[:, 4, 0] = -1.0
    dense[:, 5, 2] = dense[:, 6, 4] = 1.0
    expected = np.linalg.solve(dense, b[..., None])[..., 0]

    def axle(heave: str, roll: str, ride: str, col_roll: str, col_bump: str) -> AxleJacobian:
        return AxleJacobian(
            heave_roll=entries[heave + col_roll],
            heave_bump=entries[heave + col_bump],
            heave_ride_front=entries[heave + "5"],
            heave_ride_rear=entries[heave + "6"],
            roll_roll=entries[roll + col_roll],
            roll_bump=entries[roll + col_bump],
            ride_front=entries[ride + "5"],
            ride_rear=entries[ride + "6"],
            moment_roll=entries["0" + col_roll],
            moment_bump=entries["0" + col_bump],
        )

    jacobian = ChassisJacobian(
        moment_phi=entries["00"],
        front=axle("1", "2", "5", "1", "2"),
        rear=axle("3", "4", "6", "3", "4"),
    )
    # Same linear system, different elimination order: agreement to rounding of a
    # well-conditioned 7 x 7 system.
    np.testing.assert_allclose(chassis_newton_step(jacobian, b), expected, rtol=1e-9, atol=1e-12)
