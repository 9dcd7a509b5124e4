"""The two shape functions of the Magic Formula and their partial derivatives.

    sine shape    y = D sin(C atan(B x - E (B x - atan(B x))))   (pure-slip forces)
    cosine shape  G = cos(C atan(B x - E (B x - atan(B x))))     (combined-slip weightings)

With u = B x and w = u - E (u - atan u): dw/du = (1 - E) + E / (1 + u²), dw/dE = atan u - u,
and d atan(w)/dw = 1 / (1 + w²). The partials with respect to x and B follow from du = B dx +
x dB. Every function broadcasts over its arguments; the values are computed with exactly the
operations of the plain formula, so asking for the partials never changes a value.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def constant(value: float) -> np.ndarray:
    """`value` as a 0-d float array.

    Numpy converts a Python float operand on every operation, which costs as much again as the
    operation itself on a short array; a 0-d array is used as it is. The constants that meet
    arrays in the equations are therefore 0-d arrays (same values, same results bit for bit).
    """
    return np.array(float(value))


ZERO = constant(0.0)
ONE = constant(1.0)
TWO = constant(2.0)
EPS = constant(1e-6)
"""Pacejka's small number (4.E6a) protecting the B-factor and Kya denominators [-]."""


def sign(x: np.ndarray) -> np.ndarray:
    """MFeval's sign: +1 for x >= 0 (zero included), else -1.

    copysign is exact; adding +0 first turns -0 into +0 and changes no other value, so -0
    counts as zero, as in MFeval's x >= 0 test.
    """
    return np.copysign(ONE, x + ZERO)


def signed_eps(x: np.ndarray) -> np.ndarray:
    """EPS sign(x) with MFeval's sign(0) = +1, so that a denominator y + EPS sign(x) with
    y = 0 never vanishes."""
    return np.copysign(EPS, x + ZERO)


def cos_atan(z: np.ndarray) -> np.ndarray:
    """cos(atan(z)) = 1 / sqrt(1 + z²) [-], the identity for every real z (atan z lies in
    (-pi/2, pi/2), where cos > 0): a product, a sum, a square root and a quotient cost about a
    fifth of the arctangent and cosine; the two forms differ by rounding only (a few 1e-16
    relative)."""
    return ONE / np.sqrt(ONE + z * z)


def cos_atan_and_base(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`cos_atan(z)` [-] and the 1 + z² [-] it is computed from (the same operations, so the
    same value): d cos(atan z)/dz = -z cos³(atan z) = -z cos(atan z) / (1 + z²)."""
    base = ONE + z * z
    return ONE / np.sqrt(base), base


def sine_shape(
    b: np.ndarray, c: np.ndarray, d: np.ndarray, e: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """D sin(C atan(B x - E (B x - atan(B x)))), in the force's unit (that of D)."""
    bx = b * x
    return d * np.sin(c * np.arctan(bx - e * (bx - np.arctan(bx))))


class SineShape(NamedTuple):
    """Value and partials of the sine shape (units: those of D over those of the variable)."""

    value: np.ndarray
    """D sin(phi)."""
    d_x: np.ndarray
    """dy/dx."""
    d_b: np.ndarray
    """dy/dB."""
    d_d: np.ndarray
    """dy/dD = sin(phi)."""
    d_e: np.ndarray
    """dy/dE."""


def sine_shape_partials(
    b: np.ndarray, c: np.ndarray, d: np.ndarray, e: np.ndarray, x: np.ndarray
) -> SineShape:
    """`sine_shape` and its partials with respect to x, B, D and E."""
    u = b * x
    atan_u = np.arctan(u)
    w = u - e * (u - atan_u)
    phi = c * np.arctan(w)
    sin_phi = np.sin(phi)
    dy_dw = d * c * np.cos(phi) / (ONE + w * w)
    dy_du = dy_dw * ((ONE - e) + e / (ONE + u * u))
    return SineShape(d * sin_phi, dy_du * b, dy_du * x, sin_phi, dy_dw * (atan_u - u))


def cosine_shape(b: np.ndarray, c: np.ndarray, e: np.ndarray, x: np.ndarray) -> np.ndarray:
    """cos(C atan(B x - E (B x - atan(B x)))) [-]: the combined-slip weighting shape."""
    bx = b * x
    return np.cos(c * np.arctan(bx - e * (bx - np.arctan(bx))))


class CosineShape(NamedTuple):
    """Value and partials of the cosine shape [-] per unit of the variable."""

    value: np.ndarray
    """cos(phi)."""
    d_u: np.ndarray
    """dG/du with u = B x (so dG/dx = d_u B and dG/dB = d_u x)."""
    d_e: np.ndarray
    """dG/dE."""


def cosine_shape_partials(
    b: np.ndarray, c: np.ndarray, e: np.ndarray, x: np.ndarray
) -> CosineShape:
    """`cosine_shape` and its partials with respect to u = B x and E."""
    u = b * x
    atan_u = np.arctan(u)
    w = u - e * (u - atan_u)
    phi = c * np.arctan(w)
    dg_dw = -c * np.sin(phi) / (ONE + w * w)
    dg_du = dg_dw * ((ONE - e) + e / (ONE + u * u))
    return CosineShape(np.cos(phi), dg_du, dg_dw * (atan_u - u))
