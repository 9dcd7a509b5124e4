"""Interpolation tables for the paper's off-line characteristics (kinematics, springs, aero map).

Lookups clamp to the table's range and report which elements were out of range, so the solver can
flag a point instead of extrapolating silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def _check_axis(axis: np.ndarray, name: str) -> None:
    if axis.ndim != 1 or axis.size < 2:
        raise ValueError(f"{name} must have at least 2 breakpoints")
    if not np.all(np.isfinite(axis)):
        raise ValueError(f"{name} must be finite")
    if not np.all(np.diff(axis) > 0):
        bad = int(np.argmax(np.diff(axis) <= 0)) + 1
        raise ValueError(f"{name} must be strictly increasing (breakpoint {bad})")


@dataclass(frozen=True)
class Table1D:
    """Piecewise-linear y(x) over strictly increasing breakpoints x."""

    x: np.ndarray
    y: np.ndarray
    name: str = "table"

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", np.asarray(self.x, dtype=float))
        object.__setattr__(self, "y", np.asarray(self.y, dtype=float))
        _check_axis(self.x, f"{self.name}.x")
        if self.y.shape != self.x.shape:
            raise ValueError(f"{self.name}.y must have {self.x.size} values like {self.name}.x")
        if not np.all(np.isfinite(self.y)):
            raise ValueError(f"{self.name}.y must be finite")

    def __call__(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated values and a boolean mask of elements that were clamped."""
        xa = np.asarray(x, dtype=float)
        out = (xa < self.x[0]) | (xa > self.x[-1])
        return np.interp(xa, self.x, self.y), out

    def slope(self, x: ArrayLike) -> np.ndarray:
        """Derivative dy/dx of the segment containing x (clamped to the end segments)."""
        xa = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.x, xa) - 1, 0, self.x.size - 2)
        return (self.y[i + 1] - self.y[i]) / (self.x[i + 1] - self.x[i])


@dataclass(frozen=True)
class Table2D:
    """Bilinear z(x, y) on a rectilinear grid; z has shape (len(x), len(y))."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    name: str = "table"

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", np.asarray(self.x, dtype=float))
        object.__setattr__(self, "y", np.asarray(self.y, dtype=float))
        object.__setattr__(self, "z", np.asarray(self.z, dtype=float))
        _check_axis(self.x, f"{self.name}.x")
        _check_axis(self.y, f"{self.name}.y")
        if self.z.shape != (self.x.size, self.y.size):
            raise ValueError(
                f"{self.name}.values must be {self.x.size} rows of {self.y.size} values"
            )
        if not np.all(np.isfinite(self.z)):
            r, c = np.argwhere(~np.isfinite(self.z))[0]
            raise ValueError(f"{self.name}.values[{r}][{c}] must be finite")

    def __call__(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated values and a boolean mask of elements that were clamped."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = (xa < self.x[0]) | (xa > self.x[-1]) | (ya < self.y[0]) | (ya > self.y[-1])
        xc = np.clip(xa, self.x[0], self.x[-1])
        yc = np.clip(ya, self.y[0], self.y[-1])
        i = np.clip(np.searchsorted(self.x, xc) - 1, 0, self.x.size - 2)
        j = np.clip(np.searchsorted(self.y, yc) - 1, 0, self.y.size - 2)
        tx = (xc - self.x[i]) / (self.x[i + 1] - self.x[i])
        ty = (yc - self.y[j]) / (self.y[j + 1] - self.y[j])
        z = self.z
        value = (
            (1 - tx) * (1 - ty) * z[i, j]
            + tx * (1 - ty) * z[i + 1, j]
            + (1 - tx) * ty * z[i, j + 1]
            + tx * ty * z[i + 1, j + 1]
        )
        return value, out
