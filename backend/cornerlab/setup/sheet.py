"""The setup sheet: the derived values of a setup revision, as the dashboard prints them.

Static and linear values only (no operating point): the plausibility module's arithmetic
(wheel rates, ride frequencies, roll stiffness split, weight split) and the closed-form lateral
load-transfer distribution and roll gradient of SPEC §6 (`weight_transfer.linear_breakdown`),
with a compliant chassis in series where the setup has one.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from cornerlab.setup.plausibility import derived_values, plausibility_warnings
from cornerlab.setup.schema import Setup
from cornerlab.units import RAD_PER_DEG, rad_to_deg
from cornerlab.vehicle import GRAVITY, Vehicle

if TYPE_CHECKING:
    from cornerlab.weight_transfer import Breakdown, LinearTerms


def setup_sheet(setup: Setup, vehicle: Vehicle) -> dict[str, Any]:
    """Derived values of a setup (SI names with unit suffixes, shares as fractions).

    `lltd_front` is the front share of the lateral load transfer in the linear closed form;
    `roll_gradient_deg_per_g` its body roll per g; `effective_roll_stiffness_*` the axle roll
    stiffnesses with a compliant chassis in series.
    """
    from cornerlab.weight_transfer import linear_breakdown, linear_terms

    values: dict[str, Any] = asdict(derived_values(setup))
    terms: LinearTerms | None
    linear: Breakdown | None
    try:
        terms = linear_terms(vehicle)
        linear = linear_breakdown(vehicle, 0.0, GRAVITY)
    except (ArithmeticError, ValueError):
        # A roll stiffness that exactly cancels m_s g d: the closed form has no roll angle.
        terms = linear = None
    values.update(
        {
            "lltd_front": linear.lltd_front if linear else None,
            "roll_gradient_deg_per_g": (
                float(rad_to_deg(terms.roll_gradient)) * GRAVITY if terms else None
            ),
            "effective_roll_stiffness_front_Nm_per_deg": (
                terms.roll_stiffness_front * RAD_PER_DEG if terms else None
            ),
            "effective_roll_stiffness_rear_Nm_per_deg": (
                terms.roll_stiffness_rear * RAD_PER_DEG if terms else None
            ),
            "roll_axis_to_sprung_cg_m": terms.roll_arm if terms else None,
        }
    )
    return {
        "derived": _finite(values),
        "warnings": [w.as_json() for w in plausibility_warnings(setup)],
    }


def _finite(value: Any) -> Any:
    """NaN and infinities as None, so the sheet is valid JSON."""
    if isinstance(value, dict):
        return {key: _finite(inner) for key, inner in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
