"""Trim solver: the body slip and steer that hold a target lateral acceleration with N = 0.

A trimmed steady state has two more conditions than an operating point of SPEC §5: the lateral
acceleration ay = V r equals a target and the yaw moment about the CG vanishes. The two unknowns
(beta, steer) are found by a damped Newton iteration vectorised over every target at once; its
Jacobian comes from forward differences, so each step is one batched `solve_points` call on three
copies of the targets (base, beta + h, steer + h). A target without a trim (beyond the grip limit,
or needing more throttle than the powertrain has) is flagged, never raised.

Trims lie on two branches, told apart by the static stability dN/d(beta) at fixed steer: the
stable branch (dN/d(beta) > 0 with ISO signs) that grows from ay = 0, and the statically unstable
one at larger body slip, where the maximum trimmed ay of many cars lies. Newton from the
kinematic guess finds the stable branch; the search (`search=True`) also solves a coarse
beta x steer grid per (speed, a_t, turn direction), as the yaw moment diagram does, and starts
Newton from the grid's trim line on both branches. Where both branches hold a trim the stable one
is answered and the other is reported; a target beyond the maximum trimmed ay is flagged with
that maximum.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from cornerlab import records
from cornerlab.newton import Near, Step
from cornerlab.newton import newton as solve_newton
from cornerlab.solver import CONVERGED, OperatingPoints, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import trim_line

TRIM_CONVERGED = 0
TRIM_MAX_ITERATIONS = 1
"""The iteration did not reach the tolerance (no trim near the target, or a trim-line fold)."""
TRIM_NOT_SOLVED = 2
"""The operating point itself has no equilibrium; `point_status` tells why (e.g. throttle limit)."""
TRIM_BEYOND_LIMIT = 3
"""|ay| exceeds the maximum trimmed ay at this speed and a_t (`max_trim_ay` gives it)."""
TRIM_STATUS_NAMES = {
    TRIM_CONVERGED: "converged",
    TRIM_MAX_ITERATIONS: "max_iterations",
    TRIM_NOT_SOLVED: "point_not_solved",
    TRIM_BEYOND_LIMIT: "beyond_max_trim_ay",
}

BRANCH_STABLE = 1
"""dN/d(beta) > 0 at the trim: a small body-slip disturbance is turned back."""
BRANCH_UNSTABLE = -1
"""dN/d(beta) < 0: the car is held at this body slip only by the driver."""
BRANCH_NONE = 0
"""No trim (or its stability could not be evaluated)."""
BRANCH_NAMES: dict[int, str | None] = {
    BRANCH_STABLE: "stable",
    BRANCH_UNSTABLE: "unstable",
    BRANCH_NONE: None,
}

TOLERANCE = 1e-7
"""Largest scaled residual: |ay - target| / g and |N| / (m g L)."""
MAX_ITERATIONS = 30
STALL_WINDOW = 6
"""Iterations over which a target must cut its residual threefold, or it is given up."""
STEP = 1e-5
"""Finite-difference step in beta and steer [rad]: far above the solver's 1e-10 residual, far
below the curvature scale of the trim line (degrees)."""
MAX_STEP = np.radians(2.0)
"""Largest Newton step in beta or steer [rad]."""
SEARCH_BETA = np.radians(np.linspace(-18.0, 18.0, 13))
"""Body-slip axis of the search grid [rad]: wide enough for drifting trims."""
SEARCH_STEER_COUNT = 15
"""Steer values of the search grid, spaced quadratically (dense near zero)."""
WINDOW_BETA = np.radians(np.linspace(-3.0, 3.0, 13))
WINDOW_STEER_COUNT = 9
"""The window around the grid's largest trimmed ay: +-3 deg of beta, one grid step of steer."""
SAME_TRIM = np.radians(0.01)
"""Two converged trims closer than this in beta and in steer are the same trim [rad]."""


@dataclass(frozen=True)
class TrimResult:
    """Trimmed states, arrays of the broadcast target shape S."""

    beta: np.ndarray
    """Body slip at trim [rad] (NaN where not converged)."""
    steer: np.ndarray
    """Mean front road-wheel angle at trim [rad] (NaN where not converged)."""
    converged: np.ndarray
    status: np.ndarray
    """TRIM_* code per target."""
    point_status: np.ndarray
    """Solver status (cornerlab.solver STATUS_NAMES) of the last evaluated operating point."""
    iterations: np.ndarray
    residual: np.ndarray
    """Largest scaled residual at the last iterate [-]."""
    points: OperatingPoints
    """The solved operating points at trim (NaN where not converged)."""
    branch: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """BRANCH_* code of the trim: stable (1), unstable (-1), none (0)."""
    stability: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """dN/d(beta) at fixed steer at the trim [N m/rad] (NaN where not converged)."""
    control: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """dN/d(steer) at fixed beta at the trim [N m/rad]."""
    other_branch: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """True where a trim on the other branch was found at the same target as well."""
    other_beta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Body slip of that other trim [rad] (NaN where none)."""
    other_steer: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Steer of that other trim [rad] (NaN where none)."""
    max_trim_ay: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Where the search found no trim: the maximum trimmed ay at the target's speed and a_t on
    its side (signed like the target) [m/s^2]; NaN elsewhere or where no trim line exists."""


Held = Literal["lateral_accel", "tangential_accel"]
"""The acceleration a trim holds at its target besides N = 0: ay (`trim`) or, at a fixed
command, a_t (`trim_tangential`)."""


def _residuals(
    points: OperatingPoints, target: np.ndarray, scale_n: float, held: Held = "lateral_accel"
) -> np.ndarray:
    return np.stack(
        [(getattr(points, held) - target) / GRAVITY, points.yaw_moment / scale_n], axis=-1
    )


Solver = Callable[[np.ndarray, np.ndarray, np.ndarray], OperatingPoints]
"""solve(beta, steer, index): operating points of the targets `index` at (beta, steer)."""


@dataclass
class _TrimEvaluation:
    """The trim equations at (beta, steer) of k targets, with their forward differences."""

    residual: np.ndarray
    """(k, 2) scaled residuals |ay - target| / g, N / (m g L) [-]."""
    d_beta: np.ndarray
    """(k, 2) their derivative in beta [1/rad]."""
    d_steer: np.ndarray
    """(k, 2) their derivative in steer [1/rad]."""
    stability: np.ndarray
    """dN/d(beta) [N m/rad]."""
    control: np.ndarray
    """dN/d(steer) [N m/rad]."""
    points: OperatingPoints
    """The targets' operating points at (beta, steer): at the last accepted iterate they are
    the trims' states, so a converged trim needs no solve of its own."""


class _TrimSystem:
    """The trim of k targets as a `NewtonSystem` (cornerlab.newton): one evaluation solves each
    target's operating point and two perturbed copies in one batch, which also gives the
    Jacobian; the step is the 2 x 2 Newton step capped at MAX_STEP."""

    def __init__(
        self, solve: Solver, target: np.ndarray, scale_n: float, held: Held = "lateral_accel"
    ) -> None:
        self.solve = solve
        self.target = target
        self.scale_n = scale_n
        self.held: Held = held
        self.point_status = np.full(target.size, CONVERGED)
        """Status of each target's last evaluated operating point."""

    def evaluate(
        self, z: np.ndarray, index: np.ndarray, near: Near[_TrimEvaluation] | None
    ) -> _TrimEvaluation:
        # A trial at or beyond +-90 deg (the steps add up) has no operating point: it is not
        # solved (a residual of NaN rejects it, and the step is halved), never an exception.
        outside = ~np.all(np.isfinite(z) & (np.abs(z) + STEP < 0.5 * np.pi), axis=-1)
        z = np.where(outside[:, None], 0.0, z)
        # Base and two perturbed copies of the targets in one call: shape (3, k).
        beta = np.stack([z[:, 0], z[:, 0] + STEP, z[:, 0]])
        steer = np.stack([z[:, 1], z[:, 1], z[:, 1] + STEP])
        pts = self.solve(beta, steer, index)
        base, by_beta, by_steer = (records.take(pts, k) for k in range(3))
        self.point_status[index] = base.status
        target = self.target[index]
        res = np.where(outside[:, None], np.nan, _residuals(base, target, self.scale_n, self.held))
        n0 = base.yaw_moment
        return _TrimEvaluation(
            residual=res,
            d_beta=(_residuals(by_beta, target, self.scale_n, self.held) - res) / STEP,
            d_steer=(_residuals(by_steer, target, self.scale_n, self.held) - res) / STEP,
            stability=(by_beta.yaw_moment - n0) / STEP,
            control=(by_steer.yaw_moment - n0) / STEP,
            points=base,
        )

    def norm(self, evaluation: _TrimEvaluation) -> np.ndarray:
        norm = np.max(np.abs(evaluation.residual), axis=-1)
        return np.where(np.isfinite(norm), norm, np.inf)

    def step(self, z: np.ndarray, evaluation: _TrimEvaluation, index: np.ndarray) -> Step:
        r0 = evaluation.residual
        jac = np.stack([evaluation.d_beta, evaluation.d_steer], axis=-1)
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            dz = np.stack(
                [
                    -(jac[:, 1, 1] * r0[:, 0] - jac[:, 0, 1] * r0[:, 1]) / det,
                    -(-jac[:, 1, 0] * r0[:, 0] + jac[:, 0, 0] * r0[:, 1]) / det,
                ],
                axis=-1,
            )
        ok = np.all(np.isfinite(dz), axis=-1)
        dz = np.where(ok[:, None], dz, 0.0)
        ratio = np.max(np.abs(dz), axis=-1) / MAX_STEP
        dz = dz / np.maximum(ratio, 1.0)[:, None]
        # A singular Jacobian has no step: the target is given up.
        return Step(np.where(ok[:, None], dz, np.nan))


@dataclass
class _Newton:
    """Per-target outcome of one Newton run (k targets)."""

    z: np.ndarray
    """(k, 2) best (beta, steer) [rad]."""
    converged: np.ndarray
    residual: np.ndarray
    point_status: np.ndarray
    iterations: np.ndarray
    stability: np.ndarray
    control: np.ndarray
    points: OperatingPoints | None
    """Operating points at `z` (None where nothing was evaluated)."""


def _newton(
    solve: Solver,
    target: np.ndarray,
    z0: np.ndarray,
    scale_n: float,
    tolerance: float,
    max_iterations: int,
    held: Held = "lateral_accel",
) -> _Newton:
    """Damped Newton iteration in (beta, steer) for the targets ay = `target` (k,), N = 0 (or
    a_t = `target` with `held`): a trial that does not reduce the residual is retried at half
    the step (given up below 1/64), and a target whose residual did not shrink threefold in
    STALL_WINDOW iterations stops."""
    system = _TrimSystem(solve, target, scale_n, held)
    result = solve_newton(
        system,
        z0,
        tolerance=tolerance,
        max_iterations=max_iterations,
        damping="retry",
        stall_window=STALL_WINDOW,
        stall_reduction=3.0,
        min_fraction=1.0 / 64,
    )
    accepted = np.isfinite(result.residual)
    final = result.evaluation
    stability = np.full(target.size, np.nan)
    control = np.full(target.size, np.nan)
    if final is not None:
        stability = np.where(accepted, final.stability, np.nan)
        control = np.where(accepted, final.control, np.nan)
    return _Newton(
        result.x,
        result.converged,
        result.residual,
        system.point_status,
        result.iterations,
        stability,
        control,
        None if final is None else final.points,
    )


def _branch(stability: np.ndarray) -> np.ndarray:
    """BRANCH_* codes from dN/d(beta) (ISO signs: a restoring moment grows with beta)."""
    return np.where(
        np.isfinite(stability),
        np.where(stability > 0, BRANCH_STABLE, BRANCH_UNSTABLE),
        BRANCH_NONE,
    )


def search_steer_axis(vehicle: Vehicle, speed: float) -> np.ndarray:
    """Steer axis of the search grid [rad]: the kinematic steer of 2.5 g plus 10 deg of slip
    either side (6 to 40 deg), spaced quadratically."""
    half = np.degrees(np.arctan(vehicle.wheelbase * 2.5 * GRAVITY / speed**2)) + 10.0
    half = float(np.clip(half, 6.0, 40.0))
    x = np.linspace(-1.0, 1.0, SEARCH_STEER_COUNT)
    return np.radians(half * np.sign(x) * x**2)


@dataclass
class _Group:
    """Targets sharing a speed, a longitudinal condition and a turn direction."""

    speed: float
    longitudinal: float
    side: float
    """+1 for ay > 0 (left turn), -1 for ay < 0, 0 for ay = 0 (either)."""
    members: np.ndarray
    beta_axis: np.ndarray
    steer_axis: np.ndarray
    crossings: list[tuple[float, float, float, float]] = field(default_factory=list)
    """(beta, steer, ay, stability) of every trim-line crossing on the group's side."""


def _solve_grids(
    model: VehicleModel, groups: list[_Group], use_throttle: bool, window: bool = False
) -> None:
    """Solve every group's beta x steer grid in one batched call and keep its trim line."""
    if not groups:
        return
    beta = np.stack([g.beta_axis for g in groups])[:, :, None]
    steer = np.stack([g.steer_axis for g in groups])[:, None, :]
    speed = np.array([g.speed for g in groups])[:, None, None]
    lon = np.array([g.longitudinal for g in groups])[:, None, None]
    condition = {"throttle": lon} if use_throttle else {"tangential_accel": lon}
    pts = solve_points(model, speed, beta, steer, **condition)  # type: ignore[arg-type]
    for k, g in enumerate(groups):
        found = [
            (t.beta, t.steer, t.lateral_accel, t.stability)
            for t in trim_line(g.beta_axis, g.steer_axis, pts.lateral_accel[k], pts.yaw_moment[k])
            if g.side == 0 or np.sign(t.lateral_accel) == g.side
        ]
        g.crossings = g.crossings + found if window else found


def _nearest(crossings: list[tuple[float, float, float, float]], ay: float) -> list[np.ndarray]:
    """Starting points: the crossing nearest in ay to the target on each branch."""
    starts = []
    for stable in (True, False):
        chosen = [c for c in crossings if (c[3] > 0) == stable and np.isfinite(c[3])]
        if chosen:
            best = min(chosen, key=lambda c: abs(c[2] - ay))
            starts.append(np.array([best[0], best[1]]))
    return starts


def trim(
    vehicle: Vehicle | VehicleModel,
    speed: ArrayLike,
    lateral_accel: ArrayLike,
    *,
    tangential_accel: ArrayLike | None = None,
    throttle: ArrayLike | None = None,
    beta0: ArrayLike | None = None,
    steer0: ArrayLike | None = None,
    tolerance: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
    search: bool = True,
) -> TrimResult:
    """Find (beta, steer) with ay = V r equal to the target and yaw moment N = 0.

    Parameters
    ----------
    vehicle : The vehicle (or a prepared VehicleModel).
    speed : CG speed V [m/s].
    lateral_accel : Target ay = V r [m/s^2] (positive in a left turn).
    tangential_accel : Target a_t [m/s^2]; the default is 0 (constant speed).
    throttle : Fixed command u in [-1, 1] [-], instead of `tangential_accel`.
    beta0, steer0 : Initial guesses [rad]; default the kinematic b ay / V^2 and L ay / V^2.
    tolerance : Largest scaled residual, |ay - target| / g and |N| / (m g L) [-].
    max_iterations : Newton iterations before a target is given up.
    search : Also search both branches on a coarse grid per (V, a_t, side), so that trims on
        the unstable branch are found, the other branch is reported and a target beyond the
        maximum trimmed ay is flagged with it. False: Newton from the guesses only (cheaper, for
        continuations along a known branch).

    Returns
    -------
    TrimResult with the broadcast shape of the inputs.
    """
    if tangential_accel is not None and throttle is not None:
        raise ValueError("give at most one of tangential_accel and throttle")
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    veh = model.vehicle
    length = veh.wheelbase
    longitudinal = np.asarray(
        0.0
        if tangential_accel is None and throttle is None
        else (tangential_accel if throttle is None else throttle),
        dtype=float,
    )
    use_throttle = throttle is not None
    v, ay, lon = np.broadcast_arrays(
        np.asarray(speed, dtype=float), np.asarray(lateral_accel, dtype=float), longitudinal
    )
    shape = v.shape
    v, ay, lon = (np.ascontiguousarray(a).reshape(-1) for a in (v, ay, lon))
    m = v.size
    z = np.empty((m, 2))
    # Kinematic (low-speed) guesses: the CG velocity is tangent to the path, so beta = b / R,
    # and the steer is the Ackermann angle L / R, with R = V^2 / ay.
    curvature = ay / np.maximum(v, 0.1) ** 2
    z[:, 0] = (
        np.arctan(veh.cg_to_rear_axle * curvature)
        if beta0 is None
        else np.broadcast_to(np.asarray(beta0, float), shape).reshape(-1)
    )
    z[:, 1] = (
        np.arctan(length * curvature)
        if steer0 is None
        else np.broadcast_to(np.asarray(steer0, float), shape).reshape(-1)
    )
    scale_n = model.weight * length

    def solve_at(beta: np.ndarray, steer: np.ndarray, idx: np.ndarray | slice) -> OperatingPoints:
        if use_throttle:
            return solve_points(model, v[idx], beta, steer, throttle=lon[idx])
        return solve_points(model, v[idx], beta, steer, tangential_accel=lon[idx])

    def run(idx: np.ndarray, z0: np.ndarray) -> _Newton:
        def solve(beta: np.ndarray, steer: np.ndarray, sub: np.ndarray) -> OperatingPoints:
            return solve_at(beta, steer, idx[sub])

        return _newton(solve, ay[idx], z0, scale_n, tolerance, max_iterations)

    # Converged trims per target: (beta, steer, stability, control, iterations, residual).
    found: list[list[tuple[float, float, float, float, int, float]]] = [[] for _ in range(m)]
    # ... and their operating points (the Newton's last evaluation at each trim).
    states: list[list[OperatingPoints]] = [[] for _ in range(m)]
    max_trim = np.full(m, np.nan)
    groups = _groups(model, v, ay, lon) if search and m else []
    _solve_grids(model, groups, use_throttle)
    # Newton from the guesses and, with the search, from the grids' trim lines (both branches),
    # all in one batch: a solve costs about the same for 3 points as for 30.
    starts = [(k, z[k]) for k in range(m)] + [
        (int(k), s) for g in groups for k in g.members for s in _nearest(g.crossings, ay[k])
    ]
    idx = np.array([k for k, _ in starts], dtype=int)
    result = run(idx, np.stack([s for _, s in starts]) if starts else np.zeros((0, 2)))
    first = _subset(result, np.arange(m))
    _collect(result, idx, found, states)
    if groups:
        _refine(model, groups, ay, use_throttle, found, states, max_trim, run)

    converged = np.array([bool(f) for f in found], dtype=bool)
    best_z = np.full((m, 2), np.nan)
    other_z = np.full((m, 2), np.nan)
    stability = np.full(m, np.nan)
    control = np.full(m, np.nan)
    iterations = first.iterations.copy()
    residual = first.residual.copy()
    chosen_states = []
    for k in np.flatnonzero(converged):
        trims = found[k]
        # The stable branch where it holds a trim (the first found: Newton from the guess
        # comes first), else the unstable one; the other branch is reported.
        stable = [i for i, t in enumerate(trims) if t[2] > 0]
        unstable = [i for i, t in enumerate(trims) if not t[2] > 0]
        chosen, rest = (stable, unstable) if stable else (unstable, [])
        best = trims[chosen[0]]
        best_z[k] = best[:2]
        stability[k], control[k] = best[2], best[3]
        iterations[k], residual[k] = best[4], best[5]
        chosen_states.append(states[k][chosen[0]])
        if rest:
            other_z[k] = trims[rest[0]][:2]
    status = np.where(converged, TRIM_CONVERGED, TRIM_MAX_ITERATIONS)
    status[~converged & (first.point_status != CONVERGED)] = TRIM_NOT_SOLVED
    with np.errstate(invalid="ignore"):
        beyond = ~converged & np.isfinite(max_trim) & (np.abs(ay) > np.abs(max_trim))
    status[beyond] = TRIM_BEYOND_LIMIT
    residual[~np.isfinite(residual)] = np.nan
    # The solved points at trim: the Newton's own evaluation there (the same inputs, so the
    # same state as a solve of its own).
    solved = np.flatnonzero(converged)
    at_trim = (
        records.stack(chosen_states)
        if chosen_states
        else solve_at(best_z[solved, 0], best_z[solved, 1], solved)
    )
    final = records.place(at_trim, solved, m)
    final.status[~converged] = first.point_status[~converged]
    branch = np.where(converged, _branch(stability), BRANCH_NONE)
    return TrimResult(
        beta=best_z[:, 0].reshape(shape),
        steer=best_z[:, 1].reshape(shape),
        converged=converged.reshape(shape),
        status=status.reshape(shape),
        point_status=first.point_status.reshape(shape),
        iterations=iterations.reshape(shape),
        residual=residual.reshape(shape),
        points=records.reshape(final, shape),
        branch=branch.reshape(shape),
        stability=stability.reshape(shape),
        control=control.reshape(shape),
        other_branch=np.isfinite(other_z[:, 0]).reshape(shape),
        other_beta=other_z[:, 0].reshape(shape),
        other_steer=other_z[:, 1].reshape(shape),
        max_trim_ay=np.where(converged, np.nan, max_trim).reshape(shape),
    )


def _found(result: _Newton, k: int) -> tuple[float, float, float, float, int, float]:
    return (
        float(result.z[k, 0]),
        float(result.z[k, 1]),
        float(result.stability[k]),
        float(result.control[k]),
        int(result.iterations[k]),
        float(result.residual[k]),
    )


def _add(
    trims: list[tuple[float, float, float, float, int, float]],
    new: tuple[float, float, float, float, int, float],
) -> bool:
    """Add a converged trim unless it is one already found; True if added."""
    for t in trims:
        if abs(t[0] - new[0]) < SAME_TRIM and abs(t[1] - new[1]) < SAME_TRIM:
            return False
    trims.append(new)
    return True


def _collect(
    result: _Newton,
    idx: np.ndarray,
    found: list[list[tuple[float, float, float, float, int, float]]],
    states: list[list[OperatingPoints]],
) -> None:
    """Add the converged starts of a Newton run (start j belongs to target idx[j]) to their
    targets' trims, with their operating points."""
    for j, k in enumerate(idx):
        if result.converged[j] and _add(found[k], _found(result, j)):
            assert result.points is not None
            states[k].append(records.take(result.points, j))


def _subset(result: _Newton, index: np.ndarray) -> _Newton:
    return records.take(result, index)


def _groups(model: VehicleModel, v: np.ndarray, ay: np.ndarray, lon: np.ndarray) -> list[_Group]:
    """One search grid per (V, longitudinal condition, turn direction) of the targets."""
    keys = np.stack([v, lon, np.sign(ay)], axis=-1)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    return [
        _Group(
            float(u[0]),
            float(u[1]),
            float(u[2]),
            np.flatnonzero(inverse == g),
            SEARCH_BETA,
            search_steer_axis(model.vehicle, max(float(u[0]), 0.1)),
        )
        for g, u in enumerate(unique)
    ]


def _refine(
    model: VehicleModel,
    groups: list[_Group],
    ay: np.ndarray,
    use_throttle: bool,
    found: list[list[tuple[float, float, float, float, int, float]]],
    states: list[list[OperatingPoints]],
    max_trim: np.ndarray,
    run: Callable[[np.ndarray, np.ndarray], _Newton],
) -> None:
    """For targets still without a trim: the maximum trimmed ay of their group (the grid
    refined around its largest trim, the value a yaw moment diagram reports) and, below it, one
    more Newton start from the window's trim line."""
    missing = [g for g in groups if g.crossings and any(not found[k] for k in g.members)]
    if not missing:
        return
    for g in missing:
        best = max(g.crossings, key=lambda c: abs(c[2]))
        j = int(np.argmin(np.abs(g.steer_axis - best[1])))
        spacing = np.diff(g.steer_axis)
        half = float(np.max(spacing[max(j - 1, 0) : j + 1]))
        g.beta_axis = best[0] + WINDOW_BETA
        g.steer_axis = np.linspace(best[1] - half, best[1] + half, WINDOW_STEER_COUNT)
    _solve_grids(model, missing, use_throttle, window=True)
    starts = []
    for g in missing:
        largest = max(abs(c[2]) for c in g.crossings)
        for k in g.members:
            if found[k]:
                continue
            max_trim[k] = np.copysign(largest, ay[k]) if ay[k] != 0 else largest
            if abs(ay[k]) <= largest:
                nearest = min(g.crossings, key=lambda c: abs(c[2] - ay[k]))
                starts.append((int(k), np.array([nearest[0], nearest[1]])))
    if not starts:
        return
    idx = np.array([k for k, _ in starts])
    _collect(run(idx, np.stack([s for _, s in starts])), idx, found, states)


def trim_tangential(
    vehicle: Vehicle | VehicleModel,
    speed: ArrayLike,
    tangential_accel: ArrayLike,
    *,
    throttle: ArrayLike,
    beta0: ArrayLike,
    steer0: ArrayLike,
    tolerance: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
) -> TrimResult:
    """Find (beta, steer) with N = 0 and a_t equal to the target at a fixed command u: the
    lateral acceleration is what results (the trim where that command just holds a_t).

    Newton from the guesses only (as `trim` with search=False), its residuals |a_t - target| /
    g and |N| / (m g L) below `tolerance`.

    Parameters
    ----------
    vehicle : The vehicle (or a prepared VehicleModel).
    speed : CG speed V [m/s].
    tangential_accel : Target a_t [m/s^2].
    throttle : Fixed command u in [-1, 1] [-].
    beta0, steer0 : Initial guesses [rad].
    tolerance : Largest scaled residual [-].
    max_iterations : Newton iterations before a target is given up.

    Returns
    -------
    TrimResult with the broadcast shape of the inputs (`points.lateral_accel` holds the ay;
    no other branch is searched, `max_trim_ay` is NaN).
    """
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    arrays = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (speed, tangential_accel, throttle, beta0, steer0))
    )
    shape = arrays[0].shape
    v, at, u, b0, d0 = (np.ascontiguousarray(a).reshape(-1) for a in arrays)
    m = v.size

    def solve(beta: np.ndarray, steer: np.ndarray, idx: np.ndarray) -> OperatingPoints:
        return solve_points(model, v[idx], beta, steer, throttle=u[idx])

    result = _newton(
        solve,
        at,
        np.stack([b0, d0], axis=-1),
        model.weight * model.vehicle.wheelbase,
        tolerance,
        max_iterations,
        held="tangential_accel",
    )
    converged = result.converged
    solved = np.flatnonzero(converged)
    # The Newton's last evaluation holds the trims' states; without one nothing converged.
    if result.points is not None:
        at_trim = records.take(result.points, solved)
    else:
        at_trim = solve(result.z[solved, 0], result.z[solved, 1], solved)
    final = records.place(at_trim, solved, m)
    final.status[~converged] = result.point_status[~converged]
    status = np.where(converged, TRIM_CONVERGED, TRIM_MAX_ITERATIONS)
    status[~converged & (result.point_status != CONVERGED)] = TRIM_NOT_SOLVED
    stability = np.where(converged, result.stability, np.nan)
    residual = result.residual.copy()
    residual[~np.isfinite(residual)] = np.nan

    def out(a: np.ndarray) -> np.ndarray:
        return a.reshape(shape)

    return TrimResult(
        beta=out(np.where(converged, result.z[:, 0], np.nan)),
        steer=out(np.where(converged, result.z[:, 1], np.nan)),
        converged=out(converged),
        status=out(status),
        point_status=out(result.point_status),
        iterations=out(result.iterations),
        residual=out(residual),
        points=records.reshape(final, shape),
        branch=out(np.where(converged, _branch(stability), BRANCH_NONE)),
        stability=out(stability),
        control=out(np.where(converged, result.control, np.nan)),
        other_branch=out(np.zeros(m, dtype=bool)),
        other_beta=out(np.full(m, np.nan)),
        other_steer=out(np.full(m, np.nan)),
        max_trim_ay=out(np.full(m, np.nan)),
    )


def trim_circle(
    vehicle: Vehicle | VehicleModel,
    radius: ArrayLike,
    speed: ArrayLike,
    *,
    tangential_accel: ArrayLike | None = None,
    throttle: ArrayLike | None = None,
    beta0: ArrayLike | None = None,
    steer0: ArrayLike | None = None,
    search: bool = True,
) -> TrimResult:
    """Trim on a circle of fixed radius R [m] at speed V [m/s]: r = V / R, ay = V^2 / R."""
    r = np.asarray(radius, dtype=float)
    v = np.asarray(speed, dtype=float)
    if np.any(~np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("radius must be finite and > 0 m")
    return trim(
        vehicle,
        v,
        v**2 / r,
        tangential_accel=tangential_accel,
        throttle=throttle,
        beta0=beta0,
        steer0=steer0,
        search=search,
    )
