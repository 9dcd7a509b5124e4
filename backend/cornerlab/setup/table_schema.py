"""Boundary models of the optional characteristic tables (SPEC §3 `tables`, `aero.map`).

Every table is a JSON object of named breakpoint lists and value lists (mm and deg at the
boundary), or `{"csv": "relative/path.csv"}` in a setup file, which `load_setup` reads (format in
`cornerlab.tables.table_from_csv`) and inlines before validation. Kinematic, spring, anti-roll-bar
and roll-centre tables describe the change from the static position: they read 0 there, and the
static values stay in the scalar fields. The aero map holds absolute coefficients.
"""

# No `from __future__ import annotations` here: pydantic would evaluate every field's
# annotation from its string (a compile each) as the models are created, ~5 ms of every
# command-line start for the two schema modules.
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Self, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, model_validator

from cornerlab.setup.docstrings import describe_fields
from cornerlab.setup.fields import (
    Bound,
    Fraction,
    Problem,
    fmt,
    raise_errors,
    validation_error,
)
from cornerlab.tables import Table1D, Table2D, TableData, table_from_csv, table_to_csv

TravelMm = Annotated[float, Bound(ge=-300.0, le=300.0)]
RollDeg = Annotated[float, Bound(ge=-20.0, le=20.0)]
RideHeightMm = Annotated[float, Bound(ge=0.0, le=1000.0)]
SteerDeg = Annotated[float, Bound(ge=-80.0, le=80.0)]
CamberChangeDeg = Annotated[float, Bound(ge=-15.0, le=15.0)]
ToeChangeDeg = Annotated[float, Bound(ge=-10.0, le=10.0)]
HeightChangeMm = Annotated[float, Bound(ge=-500.0, le=500.0)]
ForceN = Annotated[float, Bound(ge=-1.0e6, le=1.0e6)]
MomentNm = Annotated[float, Bound(ge=-1.0e6, le=1.0e6)]
AeroAreaM2 = Annotated[float, Bound(ge=-20.0, le=20.0)]
DragAreaM2 = Annotated[float, Bound(ge=0.0, le=20.0)]

MAX_BREAKPOINTS = 200
"""Most breakpoints of one table axis (a 2-D table has at most this squared values)."""


_Element = TypeVar("_Element")
Breakpoints = Annotated[list[_Element], Field(max_length=MAX_BREAKPOINTS)]
"""A list of at most `MAX_BREAKPOINTS` elements: `Breakpoints[TravelMm]`."""

ZERO_TOLERANCE = 1e-6
"""How close to 0 a change table must read at the static position [table units]."""
MIN_BREAKPOINT_STEP = 1e-3
"""Least distance between two breakpoints of an axis [table units: 1 um, 0.001 deg]: closer
ones are no measurement, and vanish in the conversion to SI."""

MIN_STEER_STEP = 1e-6
"""Least rise of a steer table between neighbouring rack breakpoints [deg]: the solver inverts
the mean road-wheel angle against rack travel, and a smaller rise (a subnormal number, or a
millionth of a degree over a whole rack stroke) rounds away in the conversion to radians or in
the inversion's samples."""

Trend = Literal["increasing", "nondecreasing"]


@dataclass(frozen=True)
class ValueRule:
    """What a value array of a table must satisfy beyond its element bounds."""

    name: str
    zero_at_static: bool = True
    trend: Trend | None = None
    """`increasing` (strictly) or `nondecreasing` along axis `along`."""
    along: int = 0
    """The axis the trend is along (0: the first)."""
    min_step: float = 0.0
    """Least rise between neighbours of an `increasing` trend [table units] (0: any rise)."""


class TableModel(BaseModel):
    """Common validation of the table models: axes, shapes, static position, trends."""

    model_config = ConfigDict(strict=True, extra="forbid", defer_build=True)

    axis_names: ClassVar[tuple[str, ...]]
    cover_zero: ClassVar[bool] = True
    value_rules: ClassVar[tuple[ValueRule, ...]]

    @model_validator(mode="before")
    @classmethod
    def _read_csv(cls, data: Any, info: ValidationInfo) -> Any:
        if not (isinstance(data, dict) and "csv" in data):
            return data
        path = data["csv"]

        def problem(message: str) -> ValidationError:
            return validation_error(cls.__name__, [(("csv",), "csv", message, path)])

        if set(data) != {"csv"}:
            others = ", ".join(sorted(str(k) for k in data if k != "csv"))
            raise problem(f"must be the only key of a CSV table reference (also got {others})")
        if not isinstance(path, str) or not path:
            raise problem("must be a file path relative to the setup file")
        base_dir = (info.context or {}).get("base_dir")
        if base_dir is None:
            raise problem("is read relative to a setup file; inline the table where there is none")
        try:
            text = (Path(base_dir) / path).read_text(encoding="utf-8-sig")
            table = table_from_csv(text, source=path)
        except OSError as exc:
            raise problem(f"cannot read {path}: {exc.strerror}") from exc
        except ValueError as exc:
            raise problem(str(exc)) from exc
        return cls.csv_to_dict(table, path)

    @classmethod
    def csv_to_dict(cls, table: TableData, source: str) -> dict[str, Any]:
        """The JSON form of CSV table data, after checking its column names."""
        expected_values = {rule.name for rule in cls.value_rules}
        if tuple(table.axes) != cls.axis_names or not set(table.values) <= expected_values:
            got = ", ".join([*table.axes, *table.values])
            want = ", ".join([*cls.axis_names, *(r.name for r in cls.value_rules)])
            raise validation_error(
                cls.__name__,
                [(("csv",), "csv", f"{source} has columns {got}; expected {want}", source)],
            )
        return {
            **{k: v.tolist() for k, v in table.axes.items()},
            **{k: v.tolist() for k, v in table.values.items()},
        }

    @model_validator(mode="after")
    def _check_structure(self) -> Self:
        errors: list[Problem] = []
        axes = []
        for name in self.axis_names:
            axis = np.asarray(getattr(self, name), dtype=float)
            axes.append(axis)
            if axis.size < 2:
                errors.append(
                    ((name,), "table", f"must have at least 2 breakpoints (got {axis.size})", None)
                )
                continue
            steps = np.flatnonzero(np.diff(axis) <= 0)
            close = np.flatnonzero(np.diff(axis) < MIN_BREAKPOINT_STEP)
            if steps.size:
                i = int(steps[0]) + 1
                errors.append(
                    (
                        (name, i),
                        "table",
                        f"must be strictly increasing (got {fmt(axis[i])} after "
                        f"{fmt(axis[i - 1])})",
                        float(axis[i]),
                    )
                )
            elif close.size:
                i = int(close[0]) + 1
                errors.append(
                    (
                        (name, i),
                        "table",
                        f"must be at least {fmt(MIN_BREAKPOINT_STEP)} after the breakpoint "
                        f"before (got {fmt(axis[i])} after {fmt(axis[i - 1])})",
                        float(axis[i]),
                    )
                )
            elif self.cover_zero and not axis[0] <= 0.0 <= axis[-1]:
                errors.append(
                    (
                        (name,),
                        "table",
                        f"must cover 0, the static position (got {fmt(axis[0])} to "
                        f"{fmt(axis[-1])})",
                        None,
                    )
                )
        shape = tuple(a.size for a in axes)
        for rule in self.value_rules:
            raw = getattr(self, rule.name)
            if raw is None:
                continue
            errors.extend(self._shape_errors(rule.name, raw, shape))
        if errors:
            raise_errors(type(self).__name__, errors)
        for rule in self.value_rules:
            raw = getattr(self, rule.name)
            if raw is not None:
                errors.extend(self._value_errors(rule, np.asarray(raw, dtype=float), axes))
        raise_errors(type(self).__name__, errors)
        return self

    def _shape_errors(self, name: str, raw: list[Any], shape: tuple[int, ...]) -> list[Problem]:
        first = self.axis_names[0]
        if len(raw) != shape[0]:
            what = "values" if len(shape) == 1 else "rows"
            return [
                (
                    (name,),
                    "table",
                    f"must have {shape[0]} {what}, one per {first} breakpoint (got {len(raw)})",
                    None,
                )
            ]
        if len(shape) == 1:
            return []
        second = self.axis_names[1]
        return [
            (
                (name, i),
                "table",
                f"must have {shape[1]} values, one per {second} breakpoint (got {len(row)})",
                None,
            )
            for i, row in enumerate(raw)
            if len(row) != shape[1]
        ]

    def _value_errors(
        self, rule: ValueRule, values: np.ndarray, axes: list[np.ndarray]
    ) -> list[Problem]:
        errors: list[Problem] = []
        if rule.zero_at_static:
            if values.ndim == 1:
                at_static = float(np.interp(0.0, axes[0], values))
                where = f"0 {self.axis_names[0]}"
            else:
                at_static = float(Table2D(axes[0], axes[1], values)(0.0, 0.0)[0])
                where = f"0 {self.axis_names[0]} and 0 {self.axis_names[1]}"
            if abs(at_static) > ZERO_TOLERANCE:
                errors.append(
                    (
                        (rule.name,),
                        "table",
                        f"must be 0 at the static position ({where}; got {fmt(at_static)})",
                        at_static,
                    )
                )
        if rule.trend is not None:
            steps = np.diff(values, axis=rule.along)
            bad = steps <= 0 if rule.trend == "increasing" else steps < 0
            if np.any(bad):
                previous = tuple(int(k) for k in np.argwhere(bad)[0])
                cell = tuple(k + 1 if n == rule.along else k for n, k in enumerate(previous))
                verb = "increase" if rule.trend == "increasing" else "not decrease"
                errors.append(
                    (
                        (rule.name, *cell),
                        "table",
                        f"must {verb} with {self.axis_names[rule.along]} (got "
                        f"{fmt(values[cell])} after {fmt(values[previous])})",
                        float(values[cell]),
                    )
                )
            elif rule.trend == "increasing" and np.any(small := steps < rule.min_step):
                previous = tuple(int(k) for k in np.argwhere(small)[0])
                cell = tuple(k + 1 if n == rule.along else k for n, k in enumerate(previous))
                errors.append(
                    (
                        (rule.name, *cell),
                        "table",
                        f"must be at least {fmt(rule.min_step)} more than the value before it "
                        f"along {self.axis_names[rule.along]} (got {fmt(values[cell])} after "
                        f"{fmt(values[previous])})",
                        float(values[cell]),
                    )
                )
        return errors

    def table_data(self) -> TableData:
        """The breakpoints and values (in the boundary units of the field names)."""
        values = {
            rule.name: getattr(self, rule.name)
            for rule in self.value_rules
            if getattr(self, rule.name) is not None
        }
        return TableData(axes={n: getattr(self, n) for n in self.axis_names}, values=values)

    def to_csv(self) -> str:
        """CSV text of the table (`cornerlab.tables.table_to_csv`)."""
        return table_to_csv(self.table_data())

    @classmethod
    def from_csv(cls, text: str, *, source: str = "table") -> Self:
        """A validated table from CSV text (the inverse of `to_csv`)."""
        return cls.model_validate(cls.csv_to_dict(table_from_csv(text, source=source), source))

    def table_1d(
        self, value: str, name: str, *, x_scale: float, y_scale: float, y_offset: float = 0.0
    ) -> Table1D:
        """Table1D of one value column in solver units: x·x_scale -> y·y_scale + y_offset."""
        x = np.asarray(getattr(self, self.axis_names[0]), dtype=float) * x_scale
        y = np.asarray(getattr(self, value), dtype=float) * y_scale + y_offset
        return Table1D(x, y, name=name)

    def table_2d(
        self,
        value: str,
        name: str,
        *,
        x_scale: float,
        y_scale: float,
        z_scale: float,
        z_offset: float = 0.0,
    ) -> Table2D:
        """Table2D of one value matrix in solver units."""
        x = np.asarray(getattr(self, self.axis_names[0]), dtype=float) * x_scale
        y = np.asarray(getattr(self, self.axis_names[1]), dtype=float) * y_scale
        z = np.asarray(getattr(self, value), dtype=float) * z_scale + z_offset
        return Table2D(x, y, z, name=name)


class SpringForceTable(TableModel):
    """Wheel travel (positive in bump) -> vertical force at the wheel of one corner from the
    spring and its bump stop, relative to static (0 at 0 travel, positive in bump, increasing).
    The travel range is the corner's droop limit to its bump limit.
    In a setup file it may be given as `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm",)
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("force_N", trend="increasing"),)

    wheel_travel_mm: Breakpoints[TravelMm]
    force_N: Breakpoints[ForceN]


class ArbMomentTable(TableModel):
    """Axle roll angle (ISO 8855, positive right side down as in a left turn) -> the restoring
    moment of the anti-roll bar about the roll axis, same sign as the roll (0 at 0 roll,
    non-decreasing). In a setup file it may be given as `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("roll_deg",)
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("moment_Nm", trend="nondecreasing"),)

    roll_deg: Breakpoints[RollDeg]
    moment_Nm: Breakpoints[MomentNm]


class RollCentreTable(TableModel):
    """Axle heave (positive in bump, i.e. body down) -> change of the roll-centre height from
    `roll_centre_height_m` (0 at 0 heave). In a setup file it may be `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("heave_mm",)
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("roll_centre_height_change_mm"),)

    heave_mm: Breakpoints[TravelMm]
    roll_centre_height_change_mm: Breakpoints[HeightChangeMm]


class CamberTable(TableModel):
    """Rear wheel travel (positive in bump) -> change of chassis-convention camber from
    `static_camber_deg` (negative = top inboard; 0 at 0 travel). Or `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm",)
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("camber_change_deg"),)

    wheel_travel_mm: Breakpoints[TravelMm]
    camber_change_deg: Breakpoints[CamberChangeDeg]


class ToeTable(TableModel):
    """Rear wheel travel (positive in bump) -> change of toe from `static_toe_deg` (positive
    toe-in; 0 at 0 travel). Or `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm",)
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("toe_change_deg"),)

    wheel_travel_mm: Breakpoints[TravelMm]
    toe_change_deg: Breakpoints[ToeChangeDeg]


class SteerTable(TableModel):
    """Front wheel travel (positive in bump) x rack travel (positive steers the car left) ->
    road-wheel steer angle of one front wheel, positive to the left (0 at 0 travel and 0 rack,
    increasing with rack travel; static toe is separate). Or `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm", "rack_travel_mm")
    # More rack steers more: the solver inverts the table to find the rack for a steer angle.
    value_rules: ClassVar[tuple[ValueRule, ...]] = (
        ValueRule("steer_deg", trend="increasing", along=1, min_step=MIN_STEER_STEP),
    )

    wheel_travel_mm: Breakpoints[TravelMm]
    rack_travel_mm: Breakpoints[TravelMm]
    steer_deg: Breakpoints[Breakpoints[SteerDeg]]


class FrontCamberTable(TableModel):
    """Front wheel travel x rack travel -> change of chassis-convention camber of one wheel from
    `static_camber_deg` (0 at 0 travel and 0 rack). Or `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm", "rack_travel_mm")
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("camber_change_deg"),)

    wheel_travel_mm: Breakpoints[TravelMm]
    rack_travel_mm: Breakpoints[TravelMm]
    camber_change_deg: Breakpoints[Breakpoints[CamberChangeDeg]]


class FrontToeTable(TableModel):
    """Front wheel travel x rack travel -> change of toe of one wheel from `static_toe_deg`
    (positive toe-in, bump steer; 0 at 0 travel and 0 rack). Or `{"csv": "path"}`."""

    axis_names: ClassVar[tuple[str, ...]] = ("wheel_travel_mm", "rack_travel_mm")
    value_rules: ClassVar[tuple[ValueRule, ...]] = (ValueRule("toe_change_deg"),)

    wheel_travel_mm: Breakpoints[TravelMm]
    rack_travel_mm: Breakpoints[TravelMm]
    toe_change_deg: Breakpoints[Breakpoints[ToeChangeDeg]]


class AeroMapTable(TableModel):
    """Absolute aero coefficients against front and rear ride height; they replace the scalar
    `aero` values at the solved ride heights. Requires `geometry.static_ride_height_front_m` and
    `_rear_m` inside the axes. Or `{"csv": "path"}` with one matrix block per coefficient."""

    axis_names: ClassVar[tuple[str, ...]] = ("ride_height_front_mm", "ride_height_rear_mm")
    cover_zero: ClassVar[bool] = False
    value_rules: ClassVar[tuple[ValueRule, ...]] = (
        ValueRule("downforce_area_m2", zero_at_static=False),
        ValueRule("balance_front", zero_at_static=False),
        ValueRule("drag_area_m2", zero_at_static=False),
    )

    ride_height_front_mm: Breakpoints[RideHeightMm]
    ride_height_rear_mm: Breakpoints[RideHeightMm]
    downforce_area_m2: Breakpoints[Breakpoints[AeroAreaM2]]
    """C_L A, positive = downforce [m^2]."""
    balance_front: Breakpoints[Breakpoints[Fraction]]
    """Front share of the downforce [-]."""
    drag_area_m2: Breakpoints[Breakpoints[DragAreaM2]] | None = None
    """C_D A [m^2]; the scalar `aero.drag_area_m2` when absent."""


class AxleTablesBase(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", defer_build=True)

    spring_force: SpringForceTable | None = None
    arb_moment: ArbMomentTable | None = None
    roll_centre_height: RollCentreTable | None = None


class FrontAxleTables(AxleTablesBase):
    """Front tables; the `_right` kinematic tables default to the mirror image of the left ones
    (right(travel, rack) = left(travel, -rack), steer also negated)."""

    steer: SteerTable | None = None
    camber: FrontCamberTable | None = None
    toe: FrontToeTable | None = None
    steer_right: SteerTable | None = None
    camber_right: FrontCamberTable | None = None
    toe_right: FrontToeTable | None = None

    @model_validator(mode="after")
    def _right_needs_left(self) -> Self:
        raise_errors(
            "FrontAxleTables",
            [
                (
                    (f"{name}_right",),
                    "table",
                    f"needs the left-wheel table `{name}` too (the right one only overrides "
                    "its mirror image)",
                    None,
                )
                for name in ("steer", "camber", "toe")
                if getattr(self, f"{name}_right") is not None and getattr(self, name) is None
            ],
        )
        return self


class RearAxleTables(AxleTablesBase):
    camber: CamberTable | None = None
    toe: ToeTable | None = None


# The attribute docstrings as field descriptions, before any model builds its schema.
describe_fields(__name__)
