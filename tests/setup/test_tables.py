"""Table formats: CSV round trips, interpolation and clamping of Table1D / Table2D."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cornerlab.setup import format_errors, load_setup
from cornerlab.setup.table_schema import (
    AeroMapTable,
    SpringForceTable,
    SteerTable,
    TableModel,
)
from cornerlab.tables import Table1D, Table2D, TableData, table_from_csv, table_to_csv
from tests.setup.conftest import SETUPS, example_path

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=64)


def increasing(min_size: int = 2, max_size: int = 8) -> st.SearchStrategy[np.ndarray]:
    """Strictly increasing breakpoints with gaps of at least 1e-3 (well-conditioned cells)."""
    gaps = st.lists(st.floats(1e-3, 100.0), min_size=min_size - 1, max_size=max_size - 1)
    return st.tuples(st.floats(-100.0, 100.0), gaps).map(
        lambda t: t[0] + np.concatenate([[0.0], np.cumsum(t[1])])
    )


def all_tables() -> list[tuple[str, TableModel]]:
    setup, _ = load_setup(example_path("gt-car-tabled"))
    out: list[tuple[str, TableModel]] = []
    for axle in ("front", "rear"):
        tables = getattr(setup.suspension, axle).tables
        for name in type(tables).model_fields:
            table = getattr(tables, name)
            if table is not None:
                out.append((f"{axle}.{name}", table))
    assert setup.aero.map is not None
    out.append(("aero.map", setup.aero.map))
    return out


@pytest.mark.parametrize(("path", "table"), all_tables(), ids=[p for p, _ in all_tables()])
def test_example_tables_round_trip_through_csv(path: str, table: TableModel) -> None:
    text = table.to_csv()
    again = type(table).from_csv(text, source=path)
    assert again == table  # bit-exact: every float compares equal
    assert again.to_csv() == text


def test_shipped_csv_files_are_in_the_written_form() -> None:
    # The example's CSV files are exactly what table_to_csv writes for their content.
    for name in ("gt-front-spring.csv", "gt-aero-map.csv"):
        text = (SETUPS / "tables" / name).read_text(encoding="utf-8")
        assert table_to_csv(table_from_csv(text, source=name)) == text


def test_csv_1d_format() -> None:
    table = SpringForceTable(wheel_travel_mm=[-10.0, 0.0, 10.0], force_N=[-1000.0, 0.0, 1100.5])
    assert table.to_csv() == "wheel_travel_mm,force_N\n-10.0,-1000.0\n0.0,0.0\n10.0,1100.5\n"


def test_csv_2d_format_puts_the_second_axis_in_the_first_row() -> None:
    table = SteerTable(
        wheel_travel_mm=[-10.0, 10.0],
        rack_travel_mm=[-20.0, 0.0, 20.0],
        steer_deg=[[-11.0, 0.0, 13.0], [-11.5, 0.0, 13.5]],
    )
    assert table.to_csv() == (
        "steer_deg[wheel_travel_mm][rack_travel_mm],-20.0,0.0,20.0\n"
        "-10.0,-11.0,0.0,13.0\n"
        "10.0,-11.5,0.0,13.5\n"
    )


def test_csv_reader_accepts_spreadsheet_quirks() -> None:
    # A trailing comma, blank lines and spaces around cells carry no data.
    text = "wheel_travel_mm, force_N,\n-10, -1000,\n\n0,0,\n10,1000,\n\n"
    data = table_from_csv(text)
    assert list(data.axes) == ["wheel_travel_mm"]
    np.testing.assert_array_equal(data.values["force_N"], [-1000.0, 0.0, 1000.0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the first row must be a header"),
        ("x,y\n1,2,3\n", "row 2 has 3 cells, the header 2"),
        ("x,y\n", "no data rows after the header"),
        ("x,x\n1,2\n", "column names must be unique"),
        ("z[x][y],1,2\n0,1,oops\n", "row 2, column 3: 'oops' is not a number"),
        ("z[x][y],1,2\n0,1\n", "row 2 has 2 cells, expected 3"),
        ("a[x][y],1,2\n0,1,2\n\nb[x][y],1,3\n0,1,2\n", "block b has other breakpoints"),
        ("a[x][y],1,2\n0,1,2\n\nb[x][q],1,2\n0,1,2\n", "block b has axes x, q"),
        ("a[x][y],1,2\n0,1,2\n\nnot a header,1,2\n0,1,2\n", "a matrix block must start with"),
    ],
)
def test_csv_reader_errors_name_row_and_column(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=r"^t\.csv: ") as info:
        table_from_csv(text, source="t.csv")
    assert message in str(info.value)


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_csv_round_trip_is_bit_exact(data: st.DataObject) -> None:
    first = data.draw(increasing(1, 6))
    second = data.draw(increasing(1, 6))
    shape = (first.size, second.size)
    values = {
        name: data.draw(hnp.arrays(np.float64, shape, elements=finite)) for name in ("a", "b")
    }
    two_d = TableData({"x_mm": first, "y_deg": second}, values)
    again = table_from_csv(table_to_csv(two_d))
    assert list(again.axes) == ["x_mm", "y_deg"] and list(again.values) == ["a", "b"]
    for key in ("x_mm", "y_deg"):
        assert np.array_equal(again.axes[key], two_d.axes[key])
    for key in values:
        assert np.array_equal(again.values[key], values[key])
    one_d = TableData({"x_mm": first}, {"a": values["a"][:, 0]})
    again_1d = table_from_csv(table_to_csv(one_d))
    assert np.array_equal(again_1d.values["a"], one_d.values["a"])


def test_bilinear_interpolation_reproduces_a_plane() -> None:
    x = np.array([-50.0, -20.0, 0.0, 5.0, 40.0])
    y = np.array([-40.0, -10.0, 0.0, 30.0])
    plane = lambda u, v: 1.5 - 0.02 * u + 0.7 * v  # noqa: E731
    table = Table2D(x, y, plane(x[:, None], y[None, :]), name="plane")
    rng = np.random.default_rng(1)
    u, v = rng.uniform(-50, 40, 200), rng.uniform(-40, 30, 200)
    value, clamped = table(u, v)
    # Bilinear interpolation is exact for a plane; 1e-12 absolute is float rounding at |z| ~ 30.
    np.testing.assert_allclose(value, plane(u, v), rtol=0, atol=1e-12)
    assert not clamped.any()
    # Inside one cell it is also exact for the bilinear term u*v.
    product = Table2D(x, y, x[:, None] * y[None, :])
    np.testing.assert_allclose(product(u, v)[0], u * v, rtol=0, atol=1e-11)


def test_linear_interpolation_and_slope_of_table1d() -> None:
    table = Table1D([0.0, 1.0, 3.0], [0.0, 2.0, 3.0], name="t")
    value, clamped = table([0.5, 2.0])
    np.testing.assert_allclose(value, [1.0, 2.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(table.slope([0.5, 2.0]), [2.0, 0.5], rtol=0, atol=1e-15)
    assert not clamped.any()


def test_clamping_flags_points_outside_the_table() -> None:
    t1 = Table1D([-10.0, 0.0, 10.0], [-100.0, 0.0, 120.0], name="spring")
    value, clamped = t1([-20.0, -10.0, 5.0, 10.0, 15.0])
    np.testing.assert_array_equal(clamped, [True, False, False, False, True])
    # Clamped points hold the end values, never extrapolate.
    assert value[0] == -100.0 and value[-1] == 120.0
    t2 = Table2D([0.0, 1.0], [0.0, 2.0], [[0.0, 2.0], [1.0, 3.0]], name="map")
    value2, clamped2 = t2([-0.5, 0.5, 0.5, 2.0], [1.0, 1.0, 2.5, 3.0])
    np.testing.assert_array_equal(clamped2, [True, False, True, True])
    np.testing.assert_allclose(value2, [1.0, 1.5, 2.5, 3.0], rtol=0, atol=1e-15)


def test_table_errors_name_the_table() -> None:
    with pytest.raises(ValueError, match=r"^suspension.front.tables.steer.values\[0\]\[1\] "):
        Table2D(
            [0.0, 1.0],
            [0.0, 1.0],
            [[0.0, np.nan], [0.0, 0.0]],
            name="suspension.front.tables.steer",
        )
    with pytest.raises(ValueError, match="strictly increasing"):
        Table1D([0.0, 0.0], [1.0, 2.0], name="t")


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_table1d_properties(data: st.DataObject) -> None:
    x = data.draw(increasing())
    y = data.draw(hnp.arrays(np.float64, x.shape, elements=finite))
    table = Table1D(x, y)
    at_breakpoints, clamped = table(x)
    # At the breakpoints the table returns its values (np.interp is exact there).
    np.testing.assert_array_equal(at_breakpoints, y)
    assert not clamped.any()
    q = data.draw(hnp.arrays(np.float64, 5, elements=st.floats(-300.0, 1000.0)))
    value, clamped = table(q)
    assert np.all(value >= y.min() - 1e-9 * (1 + abs(y.min())))
    assert np.all(value <= y.max() + 1e-9 * (1 + abs(y.max())))
    np.testing.assert_array_equal(clamped, (q < x[0]) | (q > x[-1]))


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_table2d_properties(data: st.DataObject) -> None:
    x = data.draw(increasing())
    y = data.draw(increasing())
    z = data.draw(hnp.arrays(np.float64, (x.size, y.size), elements=finite))
    table = Table2D(x, y, z)
    grid_x, grid_y = np.meshgrid(x, y, indexing="ij")
    value, clamped = table(grid_x, grid_y)
    # At grid nodes the corner weights are 0/1, so the node value comes back (to rounding of
    # the weights, 1e-9 relative to the table's magnitude).
    scale = 1.0 + np.abs(z).max()
    np.testing.assert_allclose(value, z, rtol=0, atol=1e-9 * scale)
    assert not clamped.any()
    u = data.draw(st.floats(float(x[0]), float(x[-1])))
    v = data.draw(st.floats(float(y[0]), float(y[-1])))
    inside, _ = table(u, v)
    # A bilinear value is a convex combination of its cell's corners.
    assert z.min() - 1e-9 * scale <= float(inside) <= z.max() + 1e-9 * scale


def test_aero_map_csv_needs_the_expected_blocks() -> None:
    text = (
        "downforce_area_m2[ride_height_front_mm][ride_height_rear_mm],60.0,90.0\n"
        "40.0,2.0,2.2\n70.0,1.9,2.1\n"
    )
    with pytest.raises(pydantic.ValidationError) as info:
        AeroMapTable.from_csv(text, source="aero.csv")
    # The downforce block alone is valid; the missing balance block is named.
    assert format_errors(info.value) == ["balance_front is required"]
