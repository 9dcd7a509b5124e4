"""Input handling shared by the tyre models."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre.base import TyreDerivatives, TyreForces, TyrePartials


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


def partials_to_zero(loaded: np.ndarray, partials: TyrePartials) -> TyrePartials:
    """`partials` with every entry exactly zero where the wheel carries no load."""
    return TyrePartials(
        fz=np.where(loaded, partials.fz, 0.0),
        kappa=np.where(loaded, partials.kappa, 0.0),
        alpha=np.where(loaded, partials.alpha, 0.0),
        gamma=np.where(loaded, partials.gamma, 0.0),
    )


def zero_partials(shape: tuple[int, ...]) -> TyrePartials:
    """Partials of a quantity that does not vary (four separate zero arrays)."""
    return TyrePartials(np.zeros(shape), np.zeros(shape), np.zeros(shape), np.zeros(shape))


def unloaded_derivatives_to_zero(loaded: np.ndarray, d: TyreDerivatives) -> TyreDerivatives:
    """`d` with every partial exactly zero where the wheel carries no load."""
    return TyreDerivatives(
        fx=partials_to_zero(loaded, d.fx),
        fy=partials_to_zero(loaded, d.fy),
        my=partials_to_zero(loaded, d.my),
        mz=partials_to_zero(loaded, d.mz),
    )
