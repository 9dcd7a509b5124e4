"""Grid solves by continuation (`core.grid_first_stage`): the same equilibria, fewer rows."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from cornerlab import ymd
from cornerlab.solver import OperatingPoints, core, solve_points
from cornerlab.solver.model import PointInputs, VehicleModel
from cornerlab.vehicle import Vehicle

from .conftest import DEG

GRID = np.linspace(-8.0, 8.0, 41) * DEG
"""41 x 41 beta x steer points (1,681 >= GRID_POINTS): inside and beyond the grip limit and the
rear LSD's locking limit on the GT car at 100 km/h."""
SAME = 1e-7
"""Largest difference of a field between the two solves, relative to its range over the grid:
both converge each point to a scaled residual below 1e-10 (TOLERANCE), which on these setups
leaves the unknowns ~1e-9 of their range apart; another root would differ by > 1e-3."""


def counted_solve(model: VehicleModel, beta: np.ndarray, steer: np.ndarray) -> tuple[Any, int]:
    """`solve_points` at 100 km/h and a_t = 0, and the rows the model evaluated (one row = one
    point's equations, tyres or their linearisation)."""
    rows = [0]
    evaluate = model.evaluate

    def counted(x: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        rows[0] += x.shape[0]
        return evaluate(x, *args, **kwargs)

    model.evaluate = counted  # type: ignore[method-assign]
    try:
        pts = solve_points(model, 100 / 3.6, beta, steer, tangential_accel=0.0)
    finally:
        del model.evaluate
    return pts, rows[0]


def assert_same_points(a: OperatingPoints, b: OperatingPoints) -> None:
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.diff_state, b.diff_state)
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if field.name in ("iterations", "residual") or x.dtype.kind != "f":
            continue
        span = max(float(np.nanmax(x) - np.nanmin(x)), 1e-12) if np.any(np.isfinite(x)) else 1.0
        np.testing.assert_allclose(x / span, y / span, rtol=0.0, atol=SAME, err_msg=field.name)


@pytest.mark.parametrize("setup", ["rwd-gt-car.json", "fwd-touring-car.json"])
def test_continuation_gives_the_generic_starts_equilibria_in_fewer_rows(
    reference_vehicles: dict[str, Vehicle], setup: str
) -> None:
    model = VehicleModel(reference_vehicles[setup])
    grid, grid_rows = counted_solve(model, GRID[:, None], GRID[None, :])
    # The same points as flat arrays: no product grid, so every point starts generically.
    beta, steer = (a.reshape(-1) for a in np.meshgrid(GRID, GRID, indexing="ij"))
    flat, flat_rows = counted_solve(model, beta, steer)
    assert_same_points(grid, dataclasses.replace(flat, **_reshaped(flat, grid)))
    # Most points start two or three Newton iterations from their root instead of five to
    # eight: at least a third fewer rows (18.0 -> 9.5 per point on the GT car).
    assert grid_rows < 0.67 * flat_rows


def _reshaped(flat: OperatingPoints, like: OperatingPoints) -> dict[str, np.ndarray]:
    return {
        f.name: getattr(flat, f.name).reshape(getattr(like, f.name).shape)
        for f in dataclasses.fields(flat)
    }


def test_a_failed_continuation_start_falls_back_to_the_generic_start(
    reference_vehicles: dict[str, Vehicle],
) -> None:
    """A start that cannot be evaluated (NaN) fails; in the same Newton call the point starts
    again from its generic start and ends as a run from there alone."""
    model = VehicleModel(reference_vehicles["rwd-gt-car.json"])
    g = np.array([-4.0, 1.0, 6.0]) * DEG
    m = g.size
    nan = np.full(m, np.nan)
    inputs = PointInputs(np.full(m, 100 / 3.6), g, g[::-1], nan, nan, np.zeros(m), True)
    x0 = model.initial_guess(inputs)
    state = np.zeros((m, 2), dtype=int) + core.model_states(model)
    generic = core.newton(model, inputs, x0, state, lsd_stages=True)
    bad = x0.copy()
    bad[1] = np.nan
    fallback = np.full_like(x0, np.nan)
    fallback[1] = x0[1]
    retried = core.newton(model, inputs, bad, state, lsd_stages=True, fallback=fallback)
    assert generic.converged.all() or generic.second_stage is not None
    np.testing.assert_array_equal(retried.status, generic.status)
    np.testing.assert_array_equal(retried.diff_state, generic.diff_state)
    np.testing.assert_array_equal(retried.iterations, generic.iterations)
    # The same steps per point; which points share a numpy call moves the last bits only.
    scale = np.maximum(np.abs(generic.x).max(axis=0), 1.0)
    np.testing.assert_allclose(retried.x / scale, generic.x / scale, rtol=0.0, atol=1e-12)


def test_starts_interpolate_a_cubic_field_exactly() -> None:
    """Cubic Lagrange interpolation in the grid's indices reproduces a cubic (here separable
    per unknown) at every point, including the short last interval of a 23-point axis."""
    shape = (23, 17)
    knots = [core._knots(n) for n in shape]
    i, j = np.meshgrid(*(np.arange(n, dtype=float) for n in shape), indexing="ij")

    def field(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.stack(
            [(a - 3.0) ** 3 * 1e-3 + k * b**2 - 0.5 * a * b for k in range(core.N_UNKNOWNS)], -1
        )

    ki, kj = np.meshgrid(*(k.astype(float) for k in knots), indexing="ij")
    roots = field(ki, kj).reshape(-1, core.N_UNKNOWNS)
    labels = np.zeros(roots.shape[0], dtype=int)
    starts = core.continuation_starts(shape, roots, labels)
    np.testing.assert_allclose(starts, field(i, j).reshape(-1, core.N_UNKNOWNS), atol=1e-9)


def test_no_start_near_failed_knots_nor_in_a_grid_with_a_knot_unlike_its_region() -> None:
    shape = (33, 33)  # 9 x 9 knots, every 4th point
    roots = np.ones((81, core.N_UNKNOWNS))
    labels = np.zeros(81, dtype=int)
    labels[0] = -1  # the corner knot failed
    starts = core.continuation_starts(shape, roots, labels).reshape(*shape, -1)
    # No stencil reaches within GRID_MARGIN knots of it (knots 0 .. 2 of each axis: the
    # points up to the fourth knot, index 12); beyond, every point has its start.
    reach = 4 * (core.GRID_MARGIN + 1)
    assert np.all(np.isnan(starts[1:reach, 1:reach]))
    assert np.all(np.isfinite(starts[reach + 4 :, :]))
    assert np.all(np.isfinite(starts[:, reach + 4 :]))
    shape = (17, 17)  # 5 x 5 knots
    roots = np.ones((25, core.N_UNKNOWNS))
    # Kinds: even = locked within the LSD's limit, odd = gone on to the slipping stage. A
    # knot between neighbours of two kinds is a boundary (as the straight-line point between
    # an LSD slipping one way and the other), a slipping knot among locked ones the edge of a
    # region beyond the limit: starts are given.
    boundary = np.zeros((5, 5), dtype=int)
    boundary[:2], boundary[2, 2], boundary[3:] = 3, 2, 5
    boundary[0, 0] = 1
    starts = core.continuation_starts(shape, roots, boundary.reshape(-1))
    assert np.isfinite(starts).all()
    # A knot locked within the limit inside a region beyond it shows a second locked root:
    # no starts at all.
    speckled = np.full((5, 5), 3)
    speckled[2, 2] = 2
    assert np.isnan(core.continuation_starts(shape, roots, speckled.reshape(-1))).all()


def test_chunked_grid_solves_its_knots_once_and_gives_the_same_points(
    reference_vehicles: dict[str, Vehicle], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The other points in Newton calls of about `chunk` points each (the YMD's memory bound) start
    from the same knots' interpolation: the same equilibria, and the knots' stage once."""
    model = VehicleModel(reference_vehicles["rwd-gt-car.json"])
    whole = solve_points(model, 100 / 3.6, GRID[:, None], GRID[None, :], tangential_accel=0.0)
    sizes: list[int] = []
    newton = core.newton

    def counted(model: VehicleModel, inputs: PointInputs, x0: np.ndarray, *a: Any, **k: Any) -> Any:
        sizes.append(x0.shape[0])
        return newton(model, inputs, x0, *a, **k)

    monkeypatch.setattr(core, "newton", counted)
    shares: list[float] = []
    chunked = solve_points(
        model,
        100 / 3.6,
        GRID[:, None],
        GRID[None, :],
        tangential_accel=0.0,
        chunk=500,
        progress=shares.append,
    )
    assert_same_points(whole, chunked)
    knots = core._knots(GRID.size).size ** 2
    fine = GRID.size**2 - knots
    # The first stage: the knots once, then round(fine / 500) calls of equal size.
    calls = round(fine / 500)
    assert sizes[: 1 + calls] == [knots] + [a.size for a in np.array_split(np.arange(fine), calls)]
    assert shares == sorted(shares) and len(shares) == calls and shares[-1] < 1.0


def test_ymd_blocks_give_the_same_points_and_a_rising_progress(
    reference_vehicles: dict[str, Vehicle], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A YMD's grid in one block (its knots once) or in two (each block's own knots): the
    same equilibria, and the progress reported in order across the blocks and their calls."""
    vehicle = reference_vehicles["rwd-gt-car.json"]
    beta = np.linspace(-8.0, 8.0, 61) * DEG

    def run() -> tuple[OperatingPoints, list[float]]:
        shares: list[float] = []
        pts, _ = ymd.yaw_moment_diagram(
            vehicle, 100 / 3.6, beta, GRID, tangential_accel=0.0, progress=shares.append
        )
        return pts, shares

    monkeypatch.setattr(ymd, "CHUNK_POINTS", 1000)
    whole, whole_shares = run()
    # 31 and 30 rows of 41 points: two blocks, each solved by continuation (>= GRID_POINTS).
    monkeypatch.setattr(ymd, "BLOCK_POINTS", 1300)
    blocks, block_shares = run()
    assert_same_points(whole, blocks)
    for shares in (whole_shares, block_shares):
        assert shares == sorted(shares) and shares[-1] == pytest.approx(0.99)
    # One block: the knots' share, then the other points' two calls; two blocks: each's own.
    assert len(whole_shares) == 3 and len(block_shares) == 4
