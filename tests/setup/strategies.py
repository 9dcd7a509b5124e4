"""Hypothesis strategies of valid setups: every field anywhere within its bounds, tables included.

The bounds are read from the schema models (`Bound` annotations), never repeated here, so a
bound changed in `cornerlab.setup.schema` changes what is generated. Cross-field rules (the CG
between the axles, roll centres below the sprung CG, a differential per driven axle, tables
zero at the static position, ...) are met by construction; `assume` drops the rare draw that a
rounding pushes over one. `valid_setups()` draws `(setup body, tyre texts by sha256)`.
"""

from __future__ import annotations

import hashlib
import itertools
from pathlib import Path
from typing import Any, get_args

from hypothesis import assume
from hypothesis import strategies as st
from pydantic import BaseModel

from cornerlab.setup.fields import Bound
from cornerlab.setup.schema import (
    POSITIVE_SCALING,
    AeroSetup,
    AxleSetup,
    BrakesSetup,
    DifferentialSetup,
    Geometry,
    LinearTyreSetup,
    MagicFormulaTyreSetup,
    Mass,
    PowertrainSetup,
    SimpleMagicFormulaTyreSetup,
    SteeringSetup,
    Suspension,
    TyresSetup,
)
from cornerlab.setup.table_schema import (
    MIN_BREAKPOINT_STEP,
    AeroMapTable,
    ArbMomentTable,
    CamberTable,
    FrontCamberTable,
    FrontToeTable,
    RollCentreTable,
    SpringForceTable,
    SteerTable,
    ToeTable,
)
from cornerlab.tyre.mf.coefficients import _NO_STEADY_STATE_EFFECT, _SCALING_NAMES

REPO = Path(__file__).resolve().parents[2]
TIR_FILES = sorted((REPO / "examples" / "tyres").glob("*/*.tir"))


def _tyre_library() -> dict[str, str]:
    texts = {}
    for path in TIR_FILES:
        data = path.read_bytes()
        texts[hashlib.sha256(data).hexdigest()] = data.decode("utf-8")
    return texts


TYRE_TEXTS = _tyre_library()
"""sha256 -> text of every example .tir file (the library the generated mf tyres use)."""

SCALING_NAMES = sorted(_SCALING_NAMES - _NO_STEADY_STATE_EFFECT)
"""The overrides the tyre package takes (the others are refused when the setup is converted:
they scale terms a steady-state model does not have)."""
USE_MODES = (111, 121, 211, 221)
"""The codes the tyre package takes; others are refused when the setup is converted."""
MAX_TABLE_POINTS = 4
"""Breakpoints each side of the static position in generated tables (the schema allows 200:
a few are enough to reach every branch of the interpolation and clamping)."""


# --- bounds from the schema -------------------------------------------------------------------


def _find_bound(annotation: Any) -> Bound | None:
    for meta in getattr(annotation, "__metadata__", ()):
        if isinstance(meta, Bound):
            return meta
    for arg in get_args(annotation):
        found = _find_bound(arg)
        if found is not None:
            return found
    return None


def bound_of(model: type[BaseModel], name: str) -> Bound:
    """The `Bound` of field `name` (of its elements, for a list or a table)."""
    field = model.model_fields[name]
    for meta in field.metadata:
        if isinstance(meta, Bound):
            return meta
    found = _find_bound(field.annotation)
    if found is None:
        raise LookupError(f"{model.__name__}.{name} has no Bound")
    return found


def limits(bound: Bound) -> tuple[float, bool, float, bool]:
    """(low, low is open, high, high is open) of a bound, the tighter of gt/ge and lt/le."""
    lows = [(v, True) for v in (bound.gt,) if v is not None] + [
        (v, False) for v in (bound.ge,) if v is not None
    ]
    highs = [(v, True) for v in (bound.lt,) if v is not None] + [
        (v, False) for v in (bound.le,) if v is not None
    ]
    if not lows or not highs:
        raise LookupError(f"{bound} is not bounded on both sides")
    low, low_open = max(lows, key=lambda item: (item[0], item[1]))
    high, high_open = min(highs, key=lambda item: (item[0], not item[1]))
    return low, low_open, high, high_open


def within(
    bound: Bound, low: float | None = None, high: float | None = None
) -> st.SearchStrategy[float]:
    """Floats anywhere in `bound` (edges, tiny and huge values included), optionally narrowed
    to [low, high]."""
    lo, lo_open, hi, hi_open = limits(bound)
    if low is not None and low > lo:
        lo, lo_open = low, False
    if high is not None and high < hi:
        hi, hi_open = high, False
    if lo > hi or (lo == hi and (lo_open or hi_open)):
        return st.nothing()  # the draw is dropped: nothing fits
    return st.floats(
        lo, hi, exclude_min=lo_open, exclude_max=hi_open, allow_nan=False, allow_infinity=False
    )


def number(model: type[BaseModel], name: str) -> st.SearchStrategy[float]:
    return within(bound_of(model, name))


def _fields(draw: st.DrawFn, model: type[BaseModel], names: str) -> dict[str, float]:
    return {name: draw(number(model, name)) for name in names.split()}


def _maybe(draw: st.DrawFn, strategy: st.SearchStrategy[Any]) -> Any:
    return draw(st.none() | strategy)


# --- tables -----------------------------------------------------------------------------------


@st.composite
def zero_axis(draw: st.DrawFn, bound: Bound) -> list[float]:
    """Strictly increasing breakpoints within `bound` with 0 (the static position) among them."""
    lo, _, hi, _ = limits(bound)
    neg = draw(st.lists(st.floats(lo, 0.0), max_size=MAX_TABLE_POINTS))
    pos = draw(st.lists(st.floats(0.0, hi), max_size=MAX_TABLE_POINTS))
    neg, pos = sorted({v for v in neg if v < 0.0}), sorted({v for v in pos if v > 0.0})
    assume(neg or pos)
    return _spaced([*neg, 0.0, *pos])


def _spaced(points: list[float]) -> list[float]:
    """`points` less those closer than the schema's least breakpoint step to the one kept
    before them (0 is always kept)."""
    kept: list[float] = []
    for value in points:
        if not kept or value - kept[-1] >= MIN_BREAKPOINT_STEP:
            kept.append(value)
        elif value == 0.0:
            kept[-1] = 0.0
    assume(
        len(kept) >= 2
        and 0.0 in kept
        and all(b - a >= MIN_BREAKPOINT_STEP for a, b in itertools.pairwise(kept))
    )
    return kept


@st.composite
def axis(draw: st.DrawFn, bound: Bound) -> list[float]:
    """Strictly increasing breakpoints within `bound`, at least 2."""
    lo, _, hi, _ = limits(bound)
    points = sorted(set(draw(st.lists(st.floats(lo, hi), min_size=2, max_size=6))))
    kept = [points[0]]
    for value in points[1:]:
        if value - kept[-1] >= MIN_BREAKPOINT_STEP:
            kept.append(value)
    assume(len(kept) >= 2)
    return kept


def _zero_values(
    draw: st.DrawFn, bound: Bound, axis_values: list[float], trend: str | None
) -> list[float]:
    """Values on an axis through 0, 0 at the static breakpoint, following `trend` along it."""
    lo, _, hi, _ = limits(bound)
    zero = axis_values.index(0.0)
    left, right = zero, len(axis_values) - zero - 1
    if trend is None:
        values = draw(st.lists(within(bound), min_size=len(axis_values), max_size=len(axis_values)))
        values[zero] = 0.0
        return values
    strict = trend == "increasing"
    neg = draw(
        st.lists(
            st.floats(lo, 0.0, exclude_max=strict), min_size=left, max_size=left, unique=strict
        )
    )
    pos = draw(
        st.lists(
            st.floats(0.0, hi, exclude_min=strict), min_size=right, max_size=right, unique=strict
        )
    )
    return [*sorted(neg), 0.0, *sorted(pos)]


def _bound(model: type[BaseModel], name: str) -> Bound:
    return bound_of(model, name)


@st.composite
def table_1d(draw: st.DrawFn, model: type[BaseModel], trend: str | None) -> dict[str, Any]:
    axis_name = model.axis_names[0]  # type: ignore[attr-defined]
    value_name = model.value_rules[0].name  # type: ignore[attr-defined]
    breakpoints = draw(zero_axis(_bound(model, axis_name)))
    values = _zero_values(draw, _bound(model, value_name), breakpoints, trend)
    return {axis_name: breakpoints, value_name: values}


@st.composite
def table_2d(
    draw: st.DrawFn, model: type[BaseModel], increasing_along_second: bool = False
) -> dict[str, Any]:
    first, second = model.axis_names  # type: ignore[attr-defined]
    value_name = model.value_rules[0].name  # type: ignore[attr-defined]
    rows = draw(zero_axis(_bound(model, first)))
    columns = draw(zero_axis(_bound(model, second)))
    bound = _bound(model, value_name)
    lo, _, hi, _ = limits(bound)
    matrix = []
    rule = model.value_rules[0]  # type: ignore[attr-defined]
    for _i in range(len(rows)):
        if increasing_along_second:
            row = sorted(
                set(draw(st.lists(st.floats(lo, hi), min_size=len(columns), max_size=len(columns))))
            )
            assume(len(row) == len(columns))
            # Values closer than the rule's least rise are pushed apart (twice it, so the static
            # row's shift below cannot round a rise under it); the few pushed past the bound
            # are dropped.
            for k in range(1, len(row)):
                row[k] = max(row[k], row[k - 1] + 2.0 * rule.min_step)
            assume(row[-1] <= hi)
        else:
            row = draw(st.lists(within(bound), min_size=len(columns), max_size=len(columns)))
        matrix.append(row)
    zero_row, zero_column = rows.index(0.0), columns.index(0.0)
    if increasing_along_second:
        # Shift the static row so it reads 0 at the static rack position, keeping its order.
        offset = matrix[zero_row][zero_column]
        shifted = [v - offset for v in matrix[zero_row]]
        assume(all(lo <= v <= hi for v in shifted))
        assume(all(b - a >= rule.min_step for a, b in itertools.pairwise(shifted)))
        matrix[zero_row] = shifted
    matrix[zero_row][zero_column] = 0.0
    return {first: rows, second: columns, value_name: matrix}


@st.composite
def axle_tables(draw: st.DrawFn, front: bool) -> dict[str, Any] | None:
    if not draw(st.booleans()):
        return None
    tables: dict[str, Any] = {}
    optional = {
        "spring_force": table_1d(SpringForceTable, "increasing"),
        "arb_moment": table_1d(ArbMomentTable, "nondecreasing"),
        "roll_centre_height": table_1d(RollCentreTable, None),
    }
    if front:
        optional |= {
            "steer": table_2d(SteerTable, increasing_along_second=True),
            "camber": table_2d(FrontCamberTable),
            "toe": table_2d(FrontToeTable),
        }
    else:
        optional |= {"camber": table_1d(CamberTable, None), "toe": table_1d(ToeTable, None)}
    for name, strategy in optional.items():
        if draw(st.booleans()):
            tables[name] = draw(strategy)
    if front:
        rights = {
            "steer": table_2d(SteerTable, increasing_along_second=True),
            "camber": table_2d(FrontCamberTable),
            "toe": table_2d(FrontToeTable),
        }
        for name, strategy in rights.items():
            if name in tables and draw(st.booleans()):
                tables[f"{name}_right"] = draw(strategy)
    return tables


@st.composite
def aero_map(draw: st.DrawFn) -> dict[str, Any]:
    front = draw(axis(_bound(AeroMapTable, "ride_height_front_mm")))
    rear = draw(axis(_bound(AeroMapTable, "ride_height_rear_mm")))
    shape = (len(front), len(rear))

    def matrix(name: str) -> list[list[float]]:
        strategy = within(_bound(AeroMapTable, name))
        return [draw(st.lists(strategy, min_size=shape[1], max_size=shape[1])) for _ in front]

    table = {
        "ride_height_front_mm": front,
        "ride_height_rear_mm": rear,
        "downforce_area_m2": matrix("downforce_area_m2"),
        "balance_front": matrix("balance_front"),
    }
    if draw(st.booleans()):
        table["drag_area_m2"] = matrix("drag_area_m2")
    return table


# --- sections ---------------------------------------------------------------------------------


@st.composite
def tyre(draw: st.DrawFn) -> dict[str, Any]:
    model = draw(st.sampled_from(("linear", "simple_mf", "mf")))
    if model == "linear":
        spec = {"model": "linear"} | _fields(
            draw, LinearTyreSetup, "cornering_stiffness_N_per_rad longitudinal_stiffness_N"
        )
        camber = _maybe(draw, number(LinearTyreSetup, "camber_stiffness_N_per_rad"))
        return spec | ({} if camber is None else {"camber_stiffness_N_per_rad": camber})
    if model == "simple_mf":
        spec = {"model": "simple_mf"} | _fields(
            draw,
            SimpleMagicFormulaTyreSetup,
            "nominal_load_N mu_x mu_y load_sensitivity cornering_stiffness_N_per_rad "
            "longitudinal_stiffness_N shape_factor_x shape_factor_y curvature_factor_x "
            "curvature_factor_y",
        )
        camber = _maybe(draw, number(SimpleMagicFormulaTyreSetup, "camber_stiffness_N_per_rad"))
        return spec | ({} if camber is None else {"camber_stiffness_N_per_rad": camber})
    spec = {"model": "mf", "tir_sha256": draw(st.sampled_from(sorted(TYRE_TEXTS)))}
    if draw(st.booleans()):
        names = draw(st.lists(st.sampled_from(SCALING_NAMES), max_size=6, unique=True))
        factor = bound_of(MagicFormulaTyreSetup, "scaling")
        spec["scaling"] = {
            name: draw(
                within(factor).filter(lambda v: v > 0.0)
                if name in POSITIVE_SCALING
                else within(factor)
            )
            for name in names
        }
    use_mode = draw(st.none() | st.sampled_from(USE_MODES))
    if use_mode is not None:
        spec["use_mode"] = use_mode
    pressure = _maybe(draw, number(MagicFormulaTyreSetup, "inflation_pressure_Pa"))
    if pressure is not None:
        spec["inflation_pressure_Pa"] = pressure
    return spec


@st.composite
def axle(draw: st.DrawFn, front: bool, sprung_cg_height: float) -> dict[str, Any]:
    spec: dict[str, Any] = _fields(
        draw,
        AxleSetup,
        "spring_rate_N_per_m motion_ratio arb_roll_stiffness_Nm_per_deg static_camber_deg "
        "static_toe_deg camber_per_roll_deg_per_deg",
    )
    roll_centre = bound_of(AxleSetup, "roll_centre_height_m")
    _, _, high, _ = limits(roll_centre)
    spec["roll_centre_height_m"] = draw(
        within(roll_centre, high=min(high, sprung_cg_height)).filter(lambda h: h < sprung_cg_height)
    )
    tables = draw(axle_tables(front))
    if tables is not None:
        spec["tables"] = tables
    return spec


@st.composite
def differential(draw: st.DrawFn) -> dict[str, Any]:
    spec: dict[str, Any] = {"type": draw(st.sampled_from(("open", "locked", "lsd")))}
    for name in ("preload_Nm", "ramp_coefficient"):
        value = _maybe(draw, number(DifferentialSetup, name))
        if value is not None:
            spec[name] = value
    coast = _maybe(draw, number(DifferentialSetup, "coast_ramp_coefficient"))
    if coast is not None:
        spec["coast_ramp_coefficient"] = coast
    return spec


@st.composite
def valid_setups(draw: st.DrawFn) -> tuple[dict[str, Any], dict[str, str]]:
    """A setup body that passes `parse_setup`, and the tyre texts its mf tyres name."""
    wheelbase = draw(number(Geometry, "wheelbase_m"))
    mass = _fields(
        draw,
        Mass,
        "total_kg cg_height_m yaw_inertia_kgm2 unsprung_cg_height_front_m "
        "unsprung_cg_height_rear_m",
    )
    total = mass["total_kg"]
    unsprung = bound_of(Mass, "unsprung_front_kg")
    for end in ("front", "rear"):
        # Both together stay below the total, as the schema requires.
        mass[f"unsprung_{end}_kg"] = draw(within(unsprung, high=0.49 * total))
    share = draw(st.floats(0.0, 1.0, exclude_min=True, exclude_max=True))
    mass["cg_to_front_axle_m"] = share * wheelbase
    assume(0.0 < mass["cg_to_front_axle_m"] < wheelbase)
    sprung = total - mass["unsprung_front_kg"] - mass["unsprung_rear_kg"]
    x_sprung = (total * mass["cg_to_front_axle_m"] - mass["unsprung_rear_kg"] * wheelbase) / sprung
    h_sprung = (
        total * mass["cg_height_m"]
        - mass["unsprung_front_kg"] * mass["unsprung_cg_height_front_m"]
        - mass["unsprung_rear_kg"] * mass["unsprung_cg_height_rear_m"]
    ) / sprung
    assume(0.0 < x_sprung < wheelbase and h_sprung > 0.0)

    geometry: dict[str, Any] = {"wheelbase_m": wheelbase} | _fields(
        draw, Geometry, "track_front_m track_rear_m"
    )
    aero: dict[str, Any] = _fields(
        draw,
        AeroSetup,
        "downforce_area_m2 drag_area_m2 balance_front air_density_kg_per_m3 "
        "centre_of_pressure_height_m",
    )
    ride = bound_of(Geometry, "static_ride_height_front_m")
    if draw(st.booleans()):
        table = draw(aero_map())
        aero["map"] = table
        for end in ("front", "rear"):
            axis_mm = table[f"ride_height_{end}_mm"]
            # Inside the map's axes, as the schema requires.
            height = draw(within(ride, low=axis_mm[0] / 1000.0, high=axis_mm[-1] / 1000.0))
            assume(axis_mm[0] <= height * 1000.0 <= axis_mm[-1])
            geometry[f"static_ride_height_{end}_m"] = height
    else:
        for end in ("front", "rear"):
            height = _maybe(draw, within(ride))
            if height is not None:
                geometry[f"static_ride_height_{end}_m"] = height

    suspension: dict[str, Any] = {
        "front": draw(axle(True, h_sprung)),
        "rear": draw(axle(False, h_sprung)),
        "chassis_torsional_stiffness_Nm_per_deg": _maybe(
            draw, number(Suspension, "chassis_torsional_stiffness_Nm_per_deg")
        ),
    }
    tyres: dict[str, Any] = {"front": draw(tyre()), "rear": draw(tyre())} | _fields(
        draw,
        TyresSetup,
        "vertical_stiffness_N_per_m unloaded_radius_m rolling_resistance_coefficient",
    )
    steering: dict[str, Any] = _fields(draw, SteeringSetup, "ratio ackermann_percent")
    rack = _maybe(draw, number(SteeringSetup, "rack_travel_mm_per_rev"))
    if rack is not None:
        steering["rack_travel_mm_per_rev"] = rack

    layout = draw(st.sampled_from(("FWD", "RWD", "AWD")))
    powertrain: dict[str, Any] = {"layout": layout} | _fields(
        draw, PowertrainSetup, "max_power_W max_wheel_torque_Nm"
    )
    if layout == "AWD":
        powertrain["awd_front_share"] = draw(number(PowertrainSetup, "awd_front_share"))
    elif draw(st.booleans()):
        powertrain["awd_front_share"] = 1.0 if layout == "FWD" else 0.0
    braking = _maybe(draw, number(PowertrainSetup, "engine_braking_torque_Nm"))
    if braking is not None:
        powertrain["engine_braking_torque_Nm"] = braking
    driven = {"FWD": ("front",), "RWD": ("rear",), "AWD": ("front", "rear")}[layout]

    body = {
        "schema_version": 1,
        "name": draw(st.text(min_size=1, max_size=20)),
        "notes": draw(st.text(max_size=20)),
        "mass": mass,
        "geometry": geometry,
        "suspension": suspension,
        "tyres": tyres,
        "steering": steering,
        "aero": aero,
        "powertrain": powertrain,
        "differential": {end: draw(differential()) for end in driven},
        "brakes": _fields(draw, BrakesSetup, "max_torque_Nm front_share"),
    }
    used = {spec["tir_sha256"] for spec in (tyres["front"], tyres["rear"]) if spec["model"] == "mf"}
    return body, {sha: TYRE_TEXTS[sha] for sha in used}
