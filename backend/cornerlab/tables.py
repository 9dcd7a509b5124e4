"""Interpolation tables for the paper's off-line characteristics (kinematics, springs, aero map).

Lookups clamp to the table's range and report which elements were out of range, so the solver can
flag a point instead of extrapolating silently.
"""

from __future__ import annotations

import csv
import functools
import io
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.caching import by_identity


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

    @functools.cached_property
    def _slopes(self) -> np.ndarray:
        """Each segment's slope, formed once (the same quotient a lookup formed per element)."""
        return np.diff(self.y) / np.diff(self.x)

    def __call__(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated values and a boolean mask of elements that were clamped."""
        xa = np.asarray(x, dtype=float)
        out = (xa < self.x[0]) | (xa > self.x[-1])
        return np.interp(xa, self.x, self.y), out

    def value_and_slope(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, segment slope and clamped mask in one pass (one search for all three)."""
        xa = np.asarray(x, dtype=float)
        # minimum(maximum()) is np.clip without its Python-level dispatch (called per chassis
        # iteration and spring).
        xc = np.minimum(np.maximum(xa, self.x[0]), self.x[-1])
        i = np.minimum(np.maximum(np.searchsorted(self.x, xc) - 1, 0), self.x.size - 2)
        x0 = self.x[i]
        slope = self._slopes[i]
        return self.y[i] + slope * (xc - x0), slope, xc != xa

    def slope(self, x: ArrayLike) -> np.ndarray:
        """Derivative dy/dx of the segment containing x (clamped to the end segments)."""
        xa = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.x, xa) - 1, 0, self.x.size - 2)
        return (self.y[i + 1] - self.y[i]) / (self.x[i + 1] - self.x[i])


class TableSet1D:
    """Several Table1D read at once, column k of the input by table k: one search over all
    their breakpoints (each table's shifted by its own offset, so their ranges do not
    overlap), then `Table1D.value_and_slope`'s arithmetic in the tables' own coordinates."""

    def __init__(self, tables: Sequence[Table1D]) -> None:
        self.tables = tuple(tables)
        lows = np.array([t.x[0] for t in self.tables])
        highs = np.array([t.x[-1] for t in self.tables])
        # Offsets a whole number of spans apart (at least 1 between tables): the search keys
        # stay within a few units, so shifting costs a few bits of the key, never an order.
        span = float(np.max(highs - lows)) + 1.0
        offsets = np.arange(len(self.tables)) * span - lows
        self.low, self.high = lows, highs
        self.offsets = offsets
        self.keys = np.concatenate([t.x + o for t, o in zip(self.tables, offsets, strict=True)])
        self.x = np.concatenate([t.x for t in self.tables])
        self.y = np.concatenate([t.y for t in self.tables])
        starts = np.cumsum([0] + [t.x.size for t in self.tables])[:-1]
        sizes = np.array([t.x.size for t in self.tables])
        self.first_segment = starts
        """Index in `x` of each table's first breakpoint."""
        self.last_segment = starts + sizes - 2
        """Index in `x` of each table's last segment's start."""
        # Each segment's slope; a segment bridging two tables is never selected.
        self.slopes = np.diff(self.y) / np.where(np.diff(self.x) != 0.0, np.diff(self.x), 1.0)
        # Per segment start i, the breakpoints x[i + 1] and x[i] the lookup compares with; the
        # lower one -inf at each table's first segment, where no point goes below it.
        self._upper = self.x[1:]
        self._lower = self.x.copy()
        self._lower[starts] = -np.inf
        # A uniform grid of cells over each table, fine enough that any three neighbouring
        # cells hold at most one breakpoint: a point's cell, found by arithmetic, names its
        # segment to within one, which `_read`'s two comparisons settle (a search takes
        # log2(breakpoints) steps per point, several times the cost). Per cell, the segment of
        # its lower edge; none where a table's breakpoints are too uneven for a small grid.
        spans = highs - lows
        cells = np.ceil(4.0 * spans / np.array([np.min(np.diff(t.x)) for t in self.tables]))
        self.cell_segment: np.ndarray | None = None
        if np.sum(cells + 2) <= _MAX_CELLS:
            lut = []
            for t, count, start in zip(self.tables, cells, starts, strict=True):
                edges = t.x[0] + np.arange(int(count) + 2) * ((t.x[-1] - t.x[0]) / count)
                segment = np.clip(np.searchsorted(t.x, edges) - 1, 0, t.x.size - 2)
                lut.append(segment + start)
            self.cell_segment = np.concatenate(lut)
            self.cell_scale = cells / spans
            self.cell_first = np.cumsum(np.concatenate([[0.0], cells[:-1] + 2])).astype(np.intp)
        else:
            self.cell_scale = np.zeros(len(self.tables))
            self.cell_first = np.zeros(len(self.tables), dtype=np.intp)
        # The same per table as columns, for inputs (k, M) with table k in row k.
        self._by_row = tuple(
            a[:, None]
            for a in (
                self.low,
                self.high,
                self.offsets,
                starts,
                self.last_segment,
                self.cell_scale,
                self.cell_first,
            )
        )

    def value_and_slope(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values, segment slopes and clamped masks (M, k) at x (M, k), column k read from
        table k."""
        return self._read(
            x,
            self.low,
            self.high,
            self.offsets,
            self.first_segment,
            self.last_segment,
            self.cell_scale,
            self.cell_first,
        )

    def value_and_slope_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`value_and_slope` for x (k, M), row k read from table k: the same numbers, and
        several times faster for few tables (an (M, k) array's short rows are looped one by
        one, a (k, M) array's long rows at vector speed)."""
        return self._read(x, *self._by_row)

    def _read(
        self,
        x: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
        offsets: np.ndarray,
        first: np.ndarray,
        last: np.ndarray,
        cell_scale: np.ndarray,
        cell_first: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xc = np.minimum(np.maximum(x, low), high)
        if self.cell_segment is not None:
            # xc >= low: the conversion to integers floors. A NaN (a diverged state) is read in
            # the first cell (fmax), its value NaN as before.
            cell = ((np.fmax(xc, low) - low) * cell_scale).astype(np.intp) + cell_first
            i = np.take(self.cell_segment, cell)
        else:
            i = np.searchsorted(self.keys, xc + offsets) - 1
            i = np.minimum(np.maximum(i, first), last)
        # The cell (or the shifted search key, which rounds to a few ulps of the offset) names
        # the segment to within one. Table1D's own rule, x[i] < xc <= x[i + 1] inside the
        # ends, settles it (breakpoints are far more than one ulp apart): never past a table's
        # ends (xc <= its last breakpoint, and its first compares as -inf).
        i += xc > self._upper[i]
        i -= xc <= self._lower[i]
        slope = self.slopes[i]
        return self.y[i] + slope * (xc - self.x[i]), slope, xc != x


_MAX_CELLS = 4096
"""The most cells of a TableSet1D's grid (`TableSet1D.cell_segment`): a few pages."""


@by_identity
def table_set(tables: Sequence[Table1D]) -> TableSet1D:
    """The TableSet1D of these tables, formed once."""
    return TableSet1D(tables)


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


# --- CSV form -------------------------------------------------------------------------------
#
# 1-D: a header row naming the axis and the value columns (`wheel_travel_mm,force_N`), then one
# row per breakpoint. 2-D: one matrix block per value; the block's first cell is
# `value[first_axis][second_axis]` (`steer_deg[wheel_travel_mm][rack_travel_mm]`), the rest of
# the first row holds the second axis, the first column the first axis. Blocks of one file share
# the axes and are separated by an empty row. Numbers are written with repr(), so a table read
# back is bit-identical.

_BLOCK_HEADER = re.compile(r"^\s*([A-Za-z_]\w*)\[([A-Za-z_]\w*)\]\[([A-Za-z_]\w*)\]\s*$")


@dataclass(frozen=True)
class TableData:
    """Named breakpoints and values of a 1-D or 2-D table, as stored in CSV or JSON.

    `axes` maps each axis name to its breakpoints (one or two axes); `values` maps each value name
    to an array of shape (len(first axis),) or (len(first axis), len(second axis)).
    """

    axes: dict[str, np.ndarray]
    values: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        axes = {k: np.asarray(v, dtype=float) for k, v in self.axes.items()}
        values = {k: np.asarray(v, dtype=float) for k, v in self.values.items()}
        if len(axes) not in (1, 2) or any(a.ndim != 1 for a in axes.values()):
            raise ValueError("a table has one or two 1-D axes")
        if not values:
            raise ValueError("a table needs at least one value array")
        shape = tuple(a.size for a in axes.values())
        for key, val in values.items():
            if val.shape != shape:
                raise ValueError(f"{key} must have shape {shape} like the axes (got {val.shape})")
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "values", values)


def _number(cell: str, source: str, row: int, column: int) -> float:
    try:
        return float(cell)
    except ValueError:
        raise ValueError(
            f"{source}: row {row}, column {column}: {cell.strip()!r} is not a number"
        ) from None


def table_to_csv(data: TableData) -> str:
    """CSV text of a table (format in the module comment); floats are written with repr()."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = list(data.axes)
    if len(names) == 1:
        writer.writerow([names[0], *data.values])
        columns = [data.axes[names[0]], *data.values.values()]
        for row in zip(*columns, strict=True):
            writer.writerow([repr(float(v)) for v in row])
        return buffer.getvalue()
    first, second = data.axes[names[0]], data.axes[names[1]]
    for k, (key, matrix) in enumerate(data.values.items()):
        if k:
            writer.writerow([])
        writer.writerow([f"{key}[{names[0]}][{names[1]}]", *(repr(float(v)) for v in second)])
        for x, row in zip(first, matrix, strict=True):
            writer.writerow([repr(float(x)), *(repr(float(v)) for v in row)])
    return buffer.getvalue()


def table_from_csv(text: str, *, source: str = "table") -> TableData:
    """Read CSV text written by `table_to_csv` (or by hand in the same format).

    Raises ValueError naming `source`, the row and the column (1-based) of a bad cell.
    """
    rows = list(csv.reader(io.StringIO(text)))
    numbered = [(i + 1, [c.strip() for c in r]) for i, r in enumerate(rows)]
    # A trailing empty cell (a spreadsheet's trailing comma) carries no data.
    numbered = [(i, r[:-1] if len(r) > 1 and r[-1] == "" else r) for i, r in numbered]
    if not numbered or not any(c for c in numbered[0][1]):
        raise ValueError(f"{source}: the first row must be a header")
    if _BLOCK_HEADER.match(numbered[0][1][0]):
        return _read_2d(numbered, source)
    return _read_1d(numbered, source)


def _read_1d(rows: list[tuple[int, list[str]]], source: str) -> TableData:
    header = rows[0][1]
    if len(header) < 2 or not all(header):
        raise ValueError(f"{source}: row 1: the header must name the axis and the value columns")
    if len(set(header)) != len(header):
        raise ValueError(f"{source}: row 1: column names must be unique")
    data: list[list[float]] = []
    for number, cells in rows[1:]:
        if not any(cells):
            continue
        if len(cells) != len(header):
            raise ValueError(
                f"{source}: row {number} has {len(cells)} cells, the header {len(header)}"
            )
        data.append([_number(c, source, number, j + 1) for j, c in enumerate(cells)])
    if not data:
        raise ValueError(f"{source}: no data rows after the header")
    columns = np.array(data, dtype=float).T
    return TableData(
        axes={header[0]: columns[0]}, values=dict(zip(header[1:], columns[1:], strict=True))
    )


def _read_2d(rows: list[tuple[int, list[str]]], source: str) -> TableData:
    blocks: list[list[tuple[int, list[str]]]] = [[]]
    for number, cells in rows:
        if any(cells):
            blocks[-1].append((number, cells))
        elif blocks[-1]:
            blocks.append([])
    blocks = [b for b in blocks if b]
    axis_names: tuple[str, str] | None = None
    first_axis: np.ndarray | None = None
    second_axis: np.ndarray | None = None
    values: dict[str, np.ndarray] = {}
    for block in blocks:
        number, header = block[0]
        match = _BLOCK_HEADER.match(header[0])
        if match is None:
            raise ValueError(
                f"{source}: row {number}, column 1: a matrix block must start with "
                f"'value[first_axis][second_axis]' (got {header[0]!r})"
            )
        key, name_1, name_2 = match.groups()
        if axis_names is not None and (name_1, name_2) != axis_names:
            raise ValueError(
                f"{source}: row {number}: block {key} has axes {name_1}, {name_2}; "
                f"the first block has {axis_names[0]}, {axis_names[1]}"
            )
        if key in values:
            raise ValueError(f"{source}: row {number}: value {key} appears twice")
        second = np.array(
            [_number(c, source, number, j + 2) for j, c in enumerate(header[1:])], dtype=float
        )
        first_list: list[float] = []
        matrix: list[list[float]] = []
        for row_number, cells in block[1:]:
            if len(cells) != second.size + 1:
                raise ValueError(
                    f"{source}: row {row_number} has {len(cells)} cells, "
                    f"expected {second.size + 1} (breakpoint + one per column)"
                )
            first_list.append(_number(cells[0], source, row_number, 1))
            matrix.append([_number(c, source, row_number, j + 2) for j, c in enumerate(cells[1:])])
        first = np.array(first_list, dtype=float)
        if first.size == 0 or second.size == 0:
            raise ValueError(f"{source}: row {number}: block {key} has no data")
        if (
            first_axis is not None
            and second_axis is not None
            and not (np.array_equal(first, first_axis) and np.array_equal(second, second_axis))
        ):
            raise ValueError(
                f"{source}: row {number}: block {key} has other breakpoints than the first block"
            )
        axis_names, first_axis, second_axis = (name_1, name_2), first, second
        values[key] = np.array(matrix, dtype=float)
    assert axis_names is not None and first_axis is not None and second_axis is not None
    return TableData(axes={axis_names[0]: first_axis, axis_names[1]: second_axis}, values=values)


@dataclass(frozen=True)
class Corners:
    """Where points fall in a Table2D's grid: the cell's corner values and the fractions."""

    z00: np.ndarray
    z10: np.ndarray
    z01: np.ndarray
    z11: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    dx: np.ndarray
    """Cell widths along x and y [axis units]."""
    dy: np.ndarray
    inside_x: np.ndarray
    inside_y: np.ndarray

    def value(self) -> np.ndarray:
        """The bilinear interpolant."""
        tx, ty = self.tx, self.ty
        return (
            self.z00
            + tx * (self.z10 - self.z00)
            + ty * (self.z01 - self.z00)
            + tx * ty * (self.z11 - self.z10 - self.z01 + self.z00)
        )

    def gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """Partial derivatives of the interpolant; zero across a clamped edge."""
        tx, ty = self.tx, self.ty
        dzdx = ((1 - ty) * (self.z10 - self.z00) + ty * (self.z11 - self.z01)) / self.dx
        dzdy = ((1 - tx) * (self.z01 - self.z00) + tx * (self.z11 - self.z10)) / self.dy
        return np.where(self.inside_x, dzdx, 0.0), np.where(self.inside_y, dzdy, 0.0)


def locate_many(
    tables: list[Table2D], x: ArrayLike, y: ArrayLike
) -> tuple[list[Corners], np.ndarray]:
    """Several Table2D lookups at the same (x, y), sharing the cell search between tables on
    identical axes. Returns each table's `Corners` and the clamped mask."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    searched: list[tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]] = []
    located = []
    clamped = np.zeros(xa.shape, dtype=bool)
    for table in tables:
        cell = next(
            (
                c
                for ax_x, ax_y, c in searched
                if np.array_equal(ax_x, table.x) and np.array_equal(ax_y, table.y)
            ),
            None,
        )
        if cell is None:
            # minimum(maximum()) is np.clip without its Python-level dispatch.
            xc = np.minimum(np.maximum(xa, table.x[0]), table.x[-1])
            yc = np.minimum(np.maximum(ya, table.y[0]), table.y[-1])
            inside_x, inside_y = xc == xa, yc == ya
            clamped |= ~(inside_x & inside_y)
            i = np.minimum(np.maximum(np.searchsorted(table.x, xc) - 1, 0), table.x.size - 2)
            j = np.minimum(np.maximum(np.searchsorted(table.y, yc) - 1, 0), table.y.size - 2)
            x0, y0 = table.x[i], table.y[j]
            dx = table.x[i + 1] - x0
            dy = table.y[j + 1] - y0
            cell = (
                i * table.y.size + j,
                (xc - x0) / dx,
                (yc - y0) / dy,
                dx,
                dy,
                inside_x,
                inside_y,
            )
            searched.append((table.x, table.y, cell))
        flat, tx, ty, dx, dy, inside_x, inside_y = cell
        # The corners by flat index into the (row-major) grid: one gather each.
        z = table.z.reshape(-1)
        ny = table.y.size
        located.append(
            Corners(
                z[flat],
                z[flat + ny],
                z[flat + 1],
                z[flat + ny + 1],
                tx,
                ty,
                dx,
                dy,
                inside_x,
                inside_y,
            )
        )
    return located, clamped


def lookup_many(
    tables: list[Table2D], x: ArrayLike, y: ArrayLike
) -> tuple[list[np.ndarray], np.ndarray]:
    """Values of several Table2D at the same (x, y) (shared cell search) and the clamped mask."""
    located, clamped = locate_many(tables, x, y)
    return [c.value() for c in located], clamped


class BilinearStack:
    """Several Table2D on the same breakpoints read at once in the cells' polynomial form
    z = a + b X + c Y + d X Y (X, Y from the cell's lower corner): one cell search and one
    gather of the k tables' coefficients per point, then a few products for the values and
    both partial derivatives (the corner form `Corners` takes about twice as many array
    operations). Equal to `Corners.value()` and `gradient()` to rounding."""

    def __init__(self, tables: Sequence[Table2D]) -> None:
        first = tables[0]
        for table in tables[1:]:
            if not (np.array_equal(table.x, first.x) and np.array_equal(table.y, first.y)):
                raise ValueError("BilinearStack: the tables must share their breakpoints")
        self.tables = tuple(tables)
        self.x, self.y = first.x, first.y
        z = np.stack([t.z for t in self.tables], axis=-1)  # (nx, ny, k)
        dx = np.diff(self.x)[:, None, None]
        dy = np.diff(self.y)[None, :, None]
        z00, z10, z01, z11 = z[:-1, :-1], z[1:, :-1], z[:-1, 1:], z[1:, 1:]
        coefficients = np.stack(
            [z00, (z10 - z00) / dx, (z01 - z00) / dy, (z11 - z10 - z01 + z00) / (dx * dy)],
            axis=2,
        )  # (nx - 1, ny - 1, 4, k)
        self.k = len(self.tables)
        # Rows a (k), b, c, d; a column per cell (row-major): a gather of whole columns gives
        # (4k, M) rows, on which the products below run at full vector speed (an (M, k) array
        # with k small is looped row by row).
        self.coefficients = np.ascontiguousarray(coefficients.reshape(-1, 4 * self.k).T)

    def __call__(
        self, x: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Values, d/dx and d/dy (k, M) at (x, y) of shape (M,), table j in row j, and the
        clamped mask (M,); a partial is zero across a clamped edge, as in `Corners.gradient`."""
        ax, ay = self.x, self.y
        # minimum(maximum()) is np.clip without its Python-level dispatch.
        xc = np.minimum(np.maximum(x, ax[0]), ax[-1])
        yc = np.minimum(np.maximum(y, ay[0]), ay[-1])
        inside_x, inside_y = xc == x, yc == y
        i = np.minimum(np.maximum(np.searchsorted(ax, xc) - 1, 0), ax.size - 2)
        j = np.minimum(np.maximum(np.searchsorted(ay, yc) - 1, 0), ay.size - 2)
        cx = xc - ax[i]
        cy = yc - ay[j]
        rows = np.take(self.coefficients, i * (ay.size - 1) + j, axis=1)
        k = self.k
        a, b, c, d = rows[:k], rows[k : 2 * k], rows[2 * k : 3 * k], rows[3 * k :]
        gx = b + d * cy
        gy = c + d * cx
        value = a + gx * cx + c * cy
        gx = np.where(inside_x, gx, 0.0)
        gy = np.where(inside_y, gy, 0.0)
        return value, gx, gy, ~(inside_x & inside_y)


@by_identity
def bilinear_stack(tables: Sequence[Table2D]) -> BilinearStack:
    """The BilinearStack of these tables, formed once."""
    return BilinearStack(tables)
