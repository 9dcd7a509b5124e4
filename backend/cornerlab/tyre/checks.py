"""Checks of a tyre model: over the load range it will be used in, and of its partials.

A property file can be valid as a file and still describe an unphysical tyre at some loads: the
FSAE default file's longitudinal slip stiffness Fz (PKX1 + PKX2 dfz) turns negative above
1.625 FNOMIN, for instance. Such a range is reported so an engineer knows before trusting a
result that relies on it (the solver flags the points: `tyre_warning`).

`finite_difference_derivatives` estimates the partials of any model numerically, to check the
analytic ones (`TyreModel.forces_and_derivatives`) or a Jacobian assembled from them;
`derivative_errors` compares the two.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre.base import Side, TyreDerivatives, TyreModel, TyrePartials

SLIP_STEP = 1e-4
"""Slip ratio and slip-angle step for the stiffness at free rolling [-], [rad]."""


def load_range_warnings(tyre: TyreModel, max_load: float, *, samples: int = 400) -> list[str]:
    """Loads (up to `max_load` [N]) where the tyre's slip stiffnesses have the wrong sign.

    Parameters
    ----------
    tyre : The tyre model.
    max_load : Largest wheel load to check [N], e.g. FZMAX or a few times the static load.
    samples : Number of loads checked between 1 % and 100 % of `max_load`.

    Returns
    -------
    One sentence per problem, empty when the tyre is sound over the range.
    """
    fz = np.linspace(0.01, 1.0, samples) * max_load
    zero = np.zeros_like(fz)
    h = SLIP_STEP
    fx = tyre.forces(fz, zero + h, zero, zero, moments=False).fx
    fx -= tyre.forces(fz, zero - h, zero, zero, moments=False).fx
    fy = tyre.forces(fz, zero, zero + h, zero, moments=False).fy
    fy -= tyre.forces(fz, zero, zero - h, zero, moments=False).fy
    problems = []
    for name, bad in (
        ("longitudinal slip stiffness dFx/dkappa", fx <= 0.0),
        ("cornering stiffness -dFy/dalpha", fy >= 0.0),
    ):
        if np.any(bad):
            lo, hi = fz[bad].min(), fz[bad].max()
            problems.append(
                f"{name} is <= 0 for loads {lo:.0f} to {hi:.0f} N (checked up to "
                f"{max_load:.0f} N): the tyre data are unphysical there"
            )
    return problems


def finite_difference_derivatives(
    tyre: TyreModel,
    fz: ArrayLike,
    kappa: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    *,
    pressure: ArrayLike | None = None,
    speed: ArrayLike | None = None,
    side: Side = "left",
    moments: bool = True,
    step: float = 1e-5,
) -> TyreDerivatives:
    """Partials of `tyre.forces` by fourth-order central differences (a check of the
    analytic `forces_and_derivatives`, or of a Jacobian built from it).

    (8 (f(x + h) - f(x - h)) - (f(x + 2h) - f(x - 2h))) / (12 h) has an error of order
    h⁴ f⁽⁵⁾ plus the round-off eps |f| / h. `step` is h for kappa [-], alpha and gamma [rad]; for
    Fz it is `step` times the tyre's nominal load (4000 N when it has none). 1e-5 balances the two
    for tyre forces (length scales of slip ~0.01-0.1, of load ~Fz0); at a kink (|gamma| at
    gamma = 0, a clamp) the difference straddles two branches and is only first-order accurate.
    """
    fz_a, kappa_a, alpha_a, gamma_a = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (fz, kappa, alpha, gamma))
    )
    nominal = float(getattr(tyre, "nominal_load", 4000.0))
    steps = {"fz": step * nominal, "kappa": step, "alpha": step, "gamma": step}
    base = {"fz": fz_a, "kappa": kappa_a, "alpha": alpha_a, "gamma": gamma_a}
    names = ("fx", "fy", "my", "mz")
    partials: dict[str, dict[str, np.ndarray]] = {name: {} for name in names}
    for variable, h in steps.items():
        shifted = []
        for offset in (h, -h, 2.0 * h, -2.0 * h):
            moved = dict(base)
            moved[variable] = base[variable] + offset
            shifted.append(
                tyre.forces(
                    moved["fz"],
                    moved["kappa"],
                    moved["alpha"],
                    moved["gamma"],
                    pressure=pressure,
                    speed=speed,
                    side=side,
                    moments=moments,
                )
            )
        plus, minus, plus2, minus2 = shifted
        for name in names:
            near = getattr(plus, name) - getattr(minus, name)
            far = getattr(plus2, name) - getattr(minus2, name)
            partials[name][variable] = (8.0 * near - far) / (12.0 * h)
    return TyreDerivatives(*(TyrePartials(**partials[name]) for name in names))


def derivative_errors(
    tyre: TyreModel,
    fz: ArrayLike,
    kappa: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    **options: Any,
) -> dict[tuple[str, str], float]:
    """Worst relative difference between the analytic partials and finite differences.

    Returns (quantity, variable) -> max over the points of |analytic - numeric| /
    max(|numeric|, 1e-3 S), where S is the larger of the partial's peak over the points and the
    quantity's peak per unit of the variable (per nominal load for Fz). The floor keeps a partial
    that is nowhere larger than a thousandth of that scale (Fx's camber partial of a tyre without
    camber terms, ~1e-7 N/rad) from being judged against the round-off of the difference.
    `options` are those of `forces` (pressure, speed, side, moments).
    """
    forces, analytic = tyre.forces_and_derivatives(fz, kappa, alpha, gamma, **options)
    numeric = finite_difference_derivatives(tyre, fz, kappa, alpha, gamma, **options)
    nominal = float(getattr(tyre, "nominal_load", 4000.0))
    worst = {}
    for quantity in ("fx", "fy", "my", "mz"):
        peak_value = float(np.max(np.abs(getattr(forces, quantity))))
        for variable in ("fz", "kappa", "alpha", "gamma"):
            a = getattr(getattr(analytic, quantity), variable)
            n = getattr(getattr(numeric, quantity), variable)
            per_unit = peak_value / (nominal if variable == "fz" else 1.0)
            scale = max(float(np.max(np.abs(n))), per_unit, 1e-300)
            error = np.abs(a - n) / np.maximum(np.abs(n), 1e-3 * scale)
            worst[(quantity, variable)] = float(np.max(error))
    return worst
