"""Checks of a tyre model over the load range it will be used in.

A property file can be valid as a file and still describe an unphysical tyre at some loads: the
FSAE default file's longitudinal slip stiffness Fz (PKX1 + PKX2 dfz) turns negative above
1.625 FNOMIN, for instance. Such a range is reported so an engineer knows before trusting a
result that relies on it (the solver flags the points: `tyre_warning`).
"""

from __future__ import annotations

import numpy as np

from cornerlab.tyre.base import TyreModel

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
