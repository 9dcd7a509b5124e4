"""Input handling shared by the tyre models."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre.base import TyreForces


def check_side(side: str) -> None:
    """Reject a side other than "left" / "right"."""
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right' (got {side!r})")


def broadcast_inputs(
    fz: ArrayLike, kappa: ArrayLike, alpha: ArrayLike, gamma: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The four inputs as float arrays of their common broadcast shape."""
    arrays = np.broadcast_arrays(
        np.asarray(fz, dtype=float),
        np.asarray(kappa, dtype=float),
        np.asarray(alpha, dtype=float),
        np.asarray(gamma, dtype=float),
    )
    return arrays[0], arrays[1], arrays[2], arrays[3]


def unloaded_to_zero(
    loaded: np.ndarray, fx: np.ndarray, fy: np.ndarray, mz: np.ndarray, my: np.ndarray,
    mx: np.ndarray,
) -> TyreForces:  # fmt: skip
    """TyreForces with every quantity exactly zero where the wheel carries no load."""
    return TyreForces(
        fx=np.where(loaded, fx, 0.0),
        fy=np.where(loaded, fy, 0.0),
        mz=np.where(loaded, mz, 0.0),
        my=np.where(loaded, my, 0.0),
        mx=np.where(loaded, mx, 0.0),
    )
