"""Vectorised Newton solve of the steady-state equations, and the per-point reference path.

The fast path runs a damped Newton iteration on every unconverged point at once. Its Jacobian
(7 x 7 per point) costs no tyre call beyond the base evaluation, which returns the tyres'
analytic partials with their forces: the yaw-rate, q and lateral-force-moment columns step
their unknown through the loads (chassis equilibrium) and the kinematics, the slip-ratio columns
through the wheel equations, and take the tyre forces to first order from those partials (the
chain rule, the non-tyre parts differenced). A wheel's forces depend on its own slip ratio only
(the loads depend on the accelerations and n, not on kappa), so one step yields all four kappa
columns; with a target a_t the unknown q is u, which moves only torques.

The reference path solves the same residuals one point at a time with MINPACK's hybrid method
(scipy.optimize.root) and must agree with the fast path.

Limited-slip differentials follow the paper's two stages: solve with the axle locked; where the
locked torque difference exceeds the locking limit, solve again with the clutch slipping at the
limit, in the direction of the locked torque difference. The fast path runs the second stage
inside the first stage's Newton call (`OperatingPointSystem.restart`): a point switches state as
it converges and iterates on with the others.

A large product grid (a YMD) is solved by continuation (`grid_first_stage`): every fourth
point of each axis from the generic guess, the others from an interpolation of those roots
(two or three Newton iterations instead of five to eight), away from the grip limit and with
the generic start as fallback in the same call, so that every point finds the root its generic
start finds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal

import numpy as np

from cornerlab import driveline, records
from cornerlab.newton import Near, Step
from cornerlab.newton import Status as NewtonStatus
from cornerlab.newton import newton as solve_newton
from cornerlab.solver.model import (
    KAPPA,
    MOMENT,
    N_UNKNOWNS,
    Evaluation,
    PointInputs,
    VehicleModel,
)
from cornerlab.suspension import START_FIELDS, ChassisStart, LoadState, chassis_start
from cornerlab.vehicle import GRAVITY

Method = Literal["fast", "reference"]


class PointStatus(IntEnum):
    """Status code per point (0 = converged; anything else: NaN state, not a valid point). The
    Newton driver's outcomes (cornerlab.newton.Status) keep their values."""

    CONVERGED = NewtonStatus.CONVERGED
    MAX_ITERATIONS = NewtonStatus.MAX_ITERATIONS
    NOT_FINITE = NewtonStatus.NOT_FINITE
    THROTTLE_LIMIT = 3
    """The target tangential acceleration needs |u| > 1."""
    WHEEL_SPIN = 4
    """A wheel cannot hold its torque: it sits beyond the peak of its longitudinal force, or no
    slip ratio balances it (spinning up under drive, locking under braking)."""
    TIPPED = 5
    """Both inner wheels would lift: no roll equilibrium on the tyres."""
    STALLED = NewtonStatus.STALLED
    """The residual stopped decreasing: no equilibrium near this point (beyond the grip
    limit)."""
    STEER_RANGE = 7
    """The steer (or rack) input lies beyond the front steer table's range (never
    extrapolated)."""


CONVERGED = PointStatus.CONVERGED
MAX_ITERATIONS = PointStatus.MAX_ITERATIONS
NOT_FINITE = PointStatus.NOT_FINITE
THROTTLE_LIMIT = PointStatus.THROTTLE_LIMIT
WHEEL_SPIN = PointStatus.WHEEL_SPIN
TIPPED = PointStatus.TIPPED
STALLED = PointStatus.STALLED
STEER_RANGE = PointStatus.STEER_RANGE
STATUS_NAMES: dict[int, str] = {status: status.name.lower() for status in PointStatus}

TOLERANCE = 1e-10
"""Convergence: largest scaled residual (forces / m g, torques / (m g R_0 / 4))."""
MAX_ITER = 60
STALL_WINDOW = 8
"""Iterations over which a point must reduce its residual tenfold, or it is given up as stalled."""
BATCH_ROWS = 512
"""Line search: up to this many trial rows left are evaluated in one call (about where a
call's fixed cost equals its cost per row)."""
GRID_STRIDE = 4
"""Grid solves by continuation: every 4th point of each grid axis (and the last) is solved
from the generic guess first, the others from an interpolation of those solutions."""
GRID_MARGIN = 2
"""Knots between a continued point's stencil and any knot that did not converge: near the
grip limit the equations have several roots (the Formula Student car's locked LSD), and which
one a point's generic start finds follows no smooth pattern there; one knot of margin left
some points of its grids on other roots than their generic starts find, two none."""
GRID_POINTS = 600
"""Smallest grid solved by continuation: its second Newton call's fixed cost (about 15 ms) is
paid back by the rows it saves (GT car, CPU time in one run: 21 x 21 points 15 % slower than
from generic starts, 27 x 27 10 % faster)."""


@dataclass
class RawSolution:
    """Per-point results of a solve on flat inputs (M,)."""

    x: np.ndarray
    diff_state: np.ndarray
    converged: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    tyre_warning: np.ndarray | None = None
    """True where a loaded tyre has non-positive longitudinal slip stiffness at free rolling
    (its data are outside their valid range there); the point is still an equilibrium."""
    evaluation: Evaluation | None = None
    """The equations evaluated at `x` for every point (without moments), when the method
    produced one; saves re-solving the chassis afterwards."""
    second_stage: np.ndarray | None = None
    """True where a converged locked point went on to the LSD second stage within the same run
    (`newton(lsd_stages=True)`): its result is that stage's."""
    first_root: np.ndarray | None = None
    """The root in the first-stage differential states (M, 7): `x`, or the locked solution a
    point's LSD second stage started from (`newton`); where the first stage converged or went
    on to the second stage, the starts a grid's neighbours are interpolated from."""


def _norm(res: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        n = np.max(np.abs(res), axis=1)
    return np.where(np.isfinite(n), n, np.inf)


Sensitivity = list[tuple[int, np.ndarray, ChassisStart]]
"""(column, step, chassis attitude at the stepped unknown): how the chassis moves with r, q
(a_t) and n; empty for a closed-form chassis, which needs no warm start."""


def _jacobian(
    model: VehicleModel, x: np.ndarray, inputs: PointInputs, state: np.ndarray, ev0: Evaluation
) -> tuple[np.ndarray, Sensitivity]:
    """The 7 x 7 Jacobian per point, (M, 7, 7), and the chassis' sensitivities.

    The tyre forces enter through their analytic partials (`ev0.tyre`): each column steps its
    unknown through the loads, kinematics and wheel equations and takes the tyres to first
    order, which is the chain rule with the rest differenced; no column calls a tyre.
    """
    m = x.shape[0]
    jac = np.empty((m, N_UNKNOWNS, N_UNKNOWNS))
    linear = ev0.tyre
    sensitivity: Sensitivity = []
    # Steps of 1e-7 relative, at least 1e-7 of each unknown's unit (1, and m g L for n).
    steps = {
        col: 1e-7 * np.maximum(unit, np.abs(x[:, col]))
        for col, unit in ((0, 1.0), (1, 1.0), (MOMENT, model.moment_scale))
    }
    # With a target a_t the unknown q is u, which moves only the drive and brake torques.
    if inputs.target_accel:
        h = steps[1]
        stepped = model.residual_at_command(ev0, inputs, state, x[:, 1] + h)
        jac[:, :, 1] = (stepped - ev0.residual) / h[:, None]
    # The columns that move the loads, stacked into one evaluation.
    columns = [0, MOMENT] if inputs.target_accel else [0, 1, MOMENT]
    rows = np.tile(np.arange(m), len(columns))
    xp = x[rows]
    for k, col in enumerate(columns):
        xp[k * m : (k + 1) * m, col] += steps[col]
    # The tyre linearisation is read block by block (TyreLinearisation.at), not copied per
    # column; a closed-form chassis needs no warm start, so none is taken.
    iterates = model.chassis_iterates
    ev = model.evaluate(
        xp,
        records.take(inputs, rows),
        state[rows],
        warm=chassis_start(ev0.loads, rows) if iterates else None,
        linear=linear,
    )
    for k, col in enumerate(columns):
        part = slice(k * m, (k + 1) * m)
        h = steps[col]
        if iterates:
            sensitivity.append((col, h, chassis_start(ev.loads, part)))
        jac[:, :, col] = (ev.residual[part] - ev0.residual) / h[:, None]
    # Linear in the tyre forces, a larger step costs no accuracy and less rounding.
    hk = 1e-8 if linear is None else 1e-6
    if linear is None:
        xp = x.copy()
        xp[:, KAPPA] += hk
        ev = model.evaluate(xp, inputs, state, cached=ev0.same_accelerations)
        moved: tuple[np.ndarray, ...] = (ev.f_perp, ev.f_tan, ev.fy, ev.wheel_torque, ev.omega)
    else:
        # Only the wheels' own terms move with kappa: not a whole evaluation.
        moved = model.slip_response(ev0, x[:, KAPPA] + hk)
    d_perp, d_tan, d_fy, d_torque, d_omega = (
        (new - old) / hk
        for new, old in zip(
            moved, (ev0.f_perp, ev0.f_tan, ev0.fy, ev0.wheel_torque, ev0.omega), strict=True
        )
    )
    partials = (d_perp, d_tan, d_fy, d_torque, d_omega)
    if all(np.isfinite(d).all() for d in partials):
        jac[:, :, KAPPA] = model.slip_columns(*partials, inputs.speed, state)
    else:
        # A partial that is not finite spoils every column through the residuals' sums (as it
        # would the point's step): the four columns in one residuals call, row block (point,
        # wheel) holding that wheel's partials only.
        eye = np.eye(4)
        zero = np.zeros(4 * m)

        def per_wheel(d: np.ndarray) -> np.ndarray:
            return (d[:, None, :] * eye).reshape(4 * m, 4)

        columns_k = model.residuals(
            per_wheel(d_perp),
            per_wheel(d_tan),
            per_wheel(d_fy),
            per_wheel(d_torque),
            per_wheel(d_omega),
            zero,
            zero,
            zero,
            zero,
            np.repeat(inputs.speed, 4),
            zero,
            zero,
            np.repeat(state, 4, axis=0),
            linear_only=True,
        )
        jac[:, :, KAPPA] = columns_k.reshape(m, 4, N_UNKNOWNS).transpose(0, 2, 1)
    # The power limit couples the wheels through the drive spin: d res / d kappa_i gains
    # d res / d Omega_d * c_i * d Omega_i / d kappa_i.
    coupling = model.drive_coupling(ev0, state)
    if np.any(coupling):
        weights = driveline.drive_spin_weights(model.vehicle)
        for wheel in range(4):
            if weights[wheel] != 0.0:
                jac[:, :, 2 + wheel] += coupling * (weights[wheel] * d_omega[:, wheel])[:, None]
    return jac, sensitivity


def _predict_loads(
    base: LoadState, sensitivity: Sensitivity, steps: np.ndarray, index: np.ndarray
) -> ChassisStart:
    """First-order prediction of the chassis attitude after Newton steps `steps` of the points
    `index` (one row each), from the finite-difference sensitivities: a warm start one chassis
    iteration closer than `base`."""
    start = chassis_start(base, index)
    if not sensitivity:
        return start
    values = []
    for name in START_FIELDS:
        value = getattr(start, name).copy()
        for col, h, loads in sensitivity:
            factor = steps[:, col] / h[index]
            delta = getattr(loads, name)[index] - getattr(start, name)
            value += delta * (factor[:, None] if value.ndim > 1 else factor)
        values.append(value)
    return ChassisStart(*values)


def _solve_linear(jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(jac, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full_like(rhs, np.nan)
        for k in range(jac.shape[0]):
            if not (np.all(np.isfinite(jac[k])) and np.all(np.isfinite(rhs[k]))):
                # An overflowed point (extreme but valid setup): no step, so it stops with a
                # status; lstsq would raise LinAlgError for the whole batch.
                continue
            try:
                out[k] = np.linalg.solve(jac[k], rhs[k])
            except np.linalg.LinAlgError:
                out[k] = np.linalg.lstsq(jac[k], rhs[k], rcond=None)[0]
        return out


def _step_limits(model: VehicleModel, inputs: PointInputs) -> np.ndarray:
    """Largest Newton step per unknown: 5 m/s^2 of V r, 3 m/s^2 or 0.3 of q, 0.05 of kappa and
    0.5 m g L of n (several times any yaw moment the tyres make)."""
    m = inputs.speed.size
    lim = np.empty((m, N_UNKNOWNS))
    lim[:, 0] = 5.0 / np.maximum(inputs.speed, 0.1)
    lim[:, 1] = 0.3 if inputs.target_accel else 3.0
    lim[:, KAPPA] = 0.05
    lim[:, MOMENT] = 0.5 * model.moment_scale
    return lim


class OperatingPointSystem:
    """The steady-state equations of flat points as a `NewtonSystem` (cornerlab.newton).

    Jacobian by finite differences (`_jacobian`), steps capped per unknown (`_step_limits`) and
    scaled together; a trial step's chassis solve starts from the first-order prediction along
    the step (`_predict_loads`).
    """

    def __init__(
        self,
        model: VehicleModel,
        inputs: PointInputs,
        state: np.ndarray,
        fallback: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.inputs = inputs
        self.state = state.copy()
        """Differential states (M, 2); the LSD second stage switches them (`restart`)."""
        self.limits = _step_limits(model, inputs)
        self._all = np.arange(state.shape[0])
        self.stage = np.zeros(state.shape[0], dtype=int)
        """Per point: 0 locked, 1 slipping from the locked solution, 2 slipping from free
        rolling wheels (`restart`)."""
        self.locked_x = np.empty((state.shape[0], N_UNKNOWNS))
        """The locked solution of the points in the second stage."""
        self.fallback = fallback
        """Per point, the generic start of a point that started from a continuation guess (NaN
        rows: none, or itself once taken): where the first run fails, the point starts again
        from it (`restart`)."""

    def restart(
        self,
        index: np.ndarray,
        x: np.ndarray,
        converged: np.ndarray,
        evaluation: Evaluation,
        rows: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, Evaluation]:
        """The LSD second stage of the points `index` leaving the Newton iteration (a
        `cornerlab.newton.Restart`), as `solve_flat` runs it after the first stage, and the
        generic start of a point whose continuation start failed (`fallback`).

        A converged locked point whose torque difference exceeds the locking limit starts again
        from its solution with the clutch slipping; its evaluation there is the locked one with
        the residuals of the new state (the state moves no force). A slipping solution that
        failed or has a wheel whose torque falls with its slip starts again from the locked
        solution with free-rolling wheels. A point that failed its first run from a continuation
        start starts again from its generic start, as if it had begun there.
        """
        model = self.model
        stage = self.stage[index]
        # Positions among the leaving points; only the rows the checks read are taken (most
        # leaving points are done).
        switch = retry = np.empty(0, dtype=int)
        first = np.flatnonzero(converged & (stage == 0))
        if first.size:
            at = rows[first]
            drive = _TorqueRows(
                evaluation.wheel_torque[at], evaluation.drive_front[at], evaluation.drive_rear[at]
            )
            new_state, over = _lsd_violations(model, drive, self.state[index[first]])
            if np.any(over):
                switch = first[over]
                self.state[index[switch]] = new_state[over]
        second = np.flatnonzero(stage == 1)
        if second.size:
            at = rows[second]
            tyre = evaluation.tyre
            falling = (
                np.ones(second.size, dtype=bool)
                if tyre is None
                else _falling(model, evaluation.loads.fz[at], tyre.partials[at])
            )
            retry = second[~converged[second] | falling]
        fresh = np.empty(0, dtype=int)
        if self.fallback is not None:
            failed = np.flatnonzero(~converged & (stage == 0))
            fresh = failed[np.isfinite(self.fallback[index[failed], 0])]
        again = np.concatenate([switch, retry, fresh])
        if again.size == 0:
            return again, x[again], evaluation
        if switch.size:
            points = index[switch]
            self.stage[points] = 1
            self.locked_x[points] = x[switch]
            # Only the residuals of the switched rows change: the other arrays are shared.
            at = rows[switch]
            residual = evaluation.residual.copy()
            residual[at] = _state_residuals(
                model, evaluation, at, self.inputs.speed[points], self.state[points]
            )
            evaluation = dataclasses.replace(evaluation, residual=residual)
        x_again = np.concatenate(
            [
                x[switch],
                _free_rolling(self.locked_x[index[retry]]),
                self._take_fallback(index[fresh]),
            ]
        )
        new = np.concatenate([retry, fresh])
        if new.size:
            # The new starts of both kinds in one evaluation (one call's fixed cost).
            points = index[new]
            self.stage[index[retry]] = 2
            start = x_again[switch.size :]
            evaluation = records.scatter(evaluation, rows[new], self.evaluate(start, points, None))
        return again, x_again, evaluation

    def _take_fallback(self, points: np.ndarray) -> np.ndarray:
        """The generic starts of the points `points`, marked taken (a second failure stays)."""
        if self.fallback is None:
            return np.empty((0, N_UNKNOWNS))
        start = self.fallback[points]
        self.fallback[points] = np.nan
        return start

    def evaluate(
        self, x: np.ndarray, index: np.ndarray, near: Near[Evaluation] | None
    ) -> Evaluation:
        sub, st = self._inputs_at(index)
        # Every evaluation keeps its tyre partials: an accepted one is the next Jacobian's base.
        if near is None or not self.model.chassis_iterates:
            return self.model.evaluate(x, sub, st, partials=True)
        warm = _predict_loads(near.base.loads, near.context, near.step, near.rows)
        return self.model.evaluate(x, sub, st, warm=warm, partials=True)

    def _inputs_at(self, index: np.ndarray) -> tuple[PointInputs, np.ndarray]:
        if index.size == self.state.shape[0] and np.array_equal(index, self._all):
            return self.inputs, self.state
        return records.take(self.inputs, index), self.state[index]

    def norm(self, evaluation: Evaluation) -> np.ndarray:
        return _norm(evaluation.residual)

    def step(self, x: np.ndarray, evaluation: Evaluation, index: np.ndarray) -> Step:
        sub, st = self._inputs_at(index)
        jac, sensitivity = _jacobian(self.model, x, sub, st, evaluation)
        with np.errstate(invalid="ignore", over="ignore"):
            dx = _solve_linear(jac, -evaluation.residual)
            ratio = np.max(np.abs(dx) / self.limits[index], axis=1)
        factor = np.where(np.isfinite(ratio), np.minimum(1.0, 1.0 / np.maximum(ratio, 1e-300)), 0.0)
        return Step(np.where(np.isfinite(dx), dx, 0.0) * factor[:, None], sensitivity)


def newton(
    model: VehicleModel,
    inputs: PointInputs,
    x0: np.ndarray,
    state: np.ndarray,
    *,
    tol: float = TOLERANCE,
    max_iter: int = MAX_ITER,
    lsd_stages: bool = False,
    fallback: np.ndarray | None = None,
) -> RawSolution:
    """Damped Newton iteration on all points at once (flat inputs): line search of up to six
    halvings, stalled where the residual did not shrink tenfold in STALL_WINDOW iterations.
    `lsd_stages` runs the LSD second stage in the same iteration
    (`OperatingPointSystem.restart`); `fallback` (M, 7), NaN rows for none, holds the generic
    starts of points whose `x0` is a continuation guess: where that run fails, the point
    starts again from its generic start in the same iteration."""
    fallback = None if fallback is None or np.all(np.isnan(fallback[:, 0])) else fallback.copy()
    system = OperatingPointSystem(model, inputs, state, fallback)
    lsd = lsd_stages and any(_is_lsd(model, axle) for axle in range(2))
    result = solve_newton(
        system,
        x0,
        tolerance=tol,
        max_iterations=max_iter,
        damping="line_search",
        halvings=6,
        stall_window=STALL_WINDOW,
        stall_reduction=10.0,
        batch_rows=BATCH_ROWS,
        restart=system.restart if lsd or fallback is not None else None,
    )
    second = system.stage > 0
    return RawSolution(
        result.x,
        system.state,
        result.converged,
        result.status,
        result.iterations,
        result.residual,
        evaluation=result.evaluation,
        second_stage=second if lsd else None,
        first_root=np.where(second[:, None], system.locked_x, result.x),
    )


def reference(
    model: VehicleModel,
    inputs: PointInputs,
    x0: np.ndarray,
    state: np.ndarray,
    *,
    tol: float = TOLERANCE,
) -> RawSolution:
    """Solve each point on its own with scipy.optimize.root (MINPACK hybrd)."""
    import scipy.optimize  # here, not at the top: only the reference method needs it (0.35 s)

    m = x0.shape[0]
    x = x0.copy()
    converged = np.zeros(m, dtype=bool)
    iterations = np.zeros(m, dtype=int)
    residual = np.full(m, np.nan)
    for k in range(m):
        one = records.take(inputs, np.array([k]))
        st = state[k : k + 1]

        def fun(z: np.ndarray, one: PointInputs = one, st: np.ndarray = st) -> np.ndarray:
            return model.evaluate(z[None, :], one, st).residual[0]

        with np.errstate(all="ignore"):
            sol = scipy.optimize.root(fun, x0[k], method="hybr", options={"xtol": 1e-13})
        res = fun(sol.x)
        norm = float(np.max(np.abs(res))) if np.all(np.isfinite(res)) else np.nan
        x[k] = sol.x
        residual[k] = norm
        iterations[k] = int(sol.nfev)
        converged[k] = bool(np.isfinite(norm) and norm < tol)
    status = np.where(converged, CONVERGED, MAX_ITERATIONS)
    status = np.where(np.isnan(residual), NOT_FINITE, status)
    return RawSolution(x, state.copy(), converged, status, iterations, residual)


def scan_yaw_rate(model: VehicleModel, inputs: PointInputs, x: np.ndarray) -> np.ndarray:
    """A second initial guess: the yaw rate where the lateral balance changes sign.

    Used for points the first solve could not converge from the kinematic guess (typically a
    saturated axle, where Newton's steps in r are too short to cross the plateau). Scans
    V r = -2.5 g .. 2.5 g with free-rolling wheels and keeps the sign change nearest to the
    first guess.
    """
    v = np.maximum(inputs.speed, 0.1)
    candidates = np.linspace(-2.5, 2.5, 26)[None, :] * GRAVITY / v[:, None]
    m, count = candidates.shape
    base = x.copy()
    base[:, KAPPA] = 0.0
    # All candidates in one evaluation (point-major rows): one call's fixed cost, not 26.
    xk = np.repeat(base, count, axis=0)
    xk[:, 0] = candidates.reshape(-1)
    rows = np.repeat(np.arange(m), count)
    state = np.zeros((m * count, 2), dtype=int) + model_states(model)
    lateral = model.evaluate(xk, records.take(inputs, rows), state).residual[:, 0]
    lateral = lateral.reshape(m, count)
    out = base
    r0 = x[:, 0]
    lo, hi = lateral[:, :-1], lateral[:, 1:]
    change = np.isfinite(lo) & np.isfinite(hi) & ((lo > 0) != (hi > 0))
    w = np.where(change, lo / np.where(change, lo - hi, 1.0), 0.0)
    roots = candidates[:, :-1] + w * (candidates[:, 1:] - candidates[:, :-1])
    distance = np.where(change, np.abs(roots - r0[:, None]), np.inf)
    k = np.argmin(distance, axis=1)
    found = np.isfinite(distance[np.arange(k.size), k])
    out[:, 0] = np.where(found, roots[np.arange(k.size), k], r0)
    return out


def model_states(model: VehicleModel) -> np.ndarray:
    """First-stage differential states of the two axles, shape (2,)."""
    return np.array(
        [driveline.initial_state(model.diffs[a] if model.driven[a] else None) for a in range(2)]
    )


def _is_lsd(model: VehicleModel, axle: int) -> bool:
    diff = model.diffs[axle]
    return diff is not None and diff.type == "lsd" and bool(model.driven[axle])


@dataclass
class _TorqueRows:
    """What the LSD check reads of an evaluation (so only these rows are taken)."""

    wheel_torque: np.ndarray
    drive_front: np.ndarray
    drive_rear: np.ndarray


def _state_residuals(
    model: VehicleModel, ev: Evaluation, rows: np.ndarray, speed: np.ndarray, state: np.ndarray
) -> np.ndarray:
    """The residuals of the rows `rows` of evaluation `ev` (at CG speeds `speed` [m/s]) under
    other differential states (k, 2), as `VehicleModel.evaluate` forms them: the state enters
    the wheel equations alone (it moves no force)."""
    return model.residuals(
        ev.f_perp[rows],
        ev.f_tan[rows],
        ev.fy[rows],
        ev.wheel_torque[rows],
        ev.omega[rows],
        ev.yaw_rate[rows],
        ev.tangential_accel[rows],
        ev.lateral_moment[rows],
        ev.drag[rows],
        speed,
        ev.drive_front[rows],
        ev.drive_rear[rows],
        state,
    )


def _lsd_violations(
    model: VehicleModel, ev: Evaluation | _TorqueRows, state: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """New differential states for locked LSD axles whose torque difference exceeds the limit."""
    new_state = state.copy()
    changed = np.zeros(state.shape[0], dtype=bool)
    for axle, drive in enumerate((ev.drive_front, ev.drive_rear)):
        diff = model.diffs[axle]
        if diff is None or not _is_lsd(model, axle):
            continue
        i, j = 2 * axle, 2 * axle + 1
        dt = ev.wheel_torque[:, i] - ev.wheel_torque[:, j]
        limit = driveline.locking_limit(diff, drive)
        over = (state[:, axle] == driveline.LOCKED) & (np.abs(dt) > limit)
        new_state[over, axle] = np.where(
            dt[over] > 0, driveline.SLIP_POSITIVE, driveline.SLIP_NEGATIVE
        )
        changed |= over
    return new_state, changed


_FIELDS = ("x", "diff_state", "converged", "status", "iterations", "residual")


def _merge(sol: RawSolution, idx: np.ndarray, part: RawSolution, *, only_converged: bool) -> None:
    """Copy the points of `part` (solved at indices `idx`) into `sol`: all, or only those that
    converged, a point whose locked solution went on to the LSD second stage counting as
    converged (that stage's result replaces the locked one whatever its outcome)."""
    keep = part.converged if only_converged else np.ones(idx.size, dtype=bool)
    if only_converged and part.second_stage is not None:
        keep = keep | part.second_stage
    for name in _FIELDS:
        getattr(sol, name)[idx[keep]] = getattr(part, name)[keep]
    if sol.evaluation is not None and part.evaluation is not None:
        taken = np.flatnonzero(keep)
        sol.evaluation = records.scatter(
            sol.evaluation, idx[taken], records.take(part.evaluation, taken)
        )
    else:
        sol.evaluation = None


def _falling_torque(model: VehicleModel, ev: Evaluation | None, m: int) -> np.ndarray:
    """True per point (of m) where a loaded wheel's torque falls as its slip grows (to first
    order from the tyre partials: dFx/dkappa R_l - dMy/dkappa <= 0); all True without them."""
    if ev is None or ev.tyre is None:
        return np.ones(m, dtype=bool)
    return _falling(model, ev.loads.fz, ev.tyre.partials)


def _falling(model: VehicleModel, fz: np.ndarray, partials: np.ndarray) -> np.ndarray:
    """`_falling_torque` from the wheel loads (M, 4) [N] and the tyre partials (M, 4, 4, 3)
    (`TyreLinearisation.partials`)."""
    kt = model.vehicle.tyres.vertical_stiffness
    r_loaded = np.maximum(model.radius - fz / kt, 0.5 * model.radius)
    d_kappa = partials[:, :, 1, :]
    slope = d_kappa[..., 0] * r_loaded - d_kappa[..., 2]
    return np.any((fz > 0.0) & ~(slope > 0.0), axis=1)


def _free_rolling(x: np.ndarray) -> np.ndarray:
    start = x.copy()
    start[:, KAPPA] = 0.0
    return start


def _knots(n: int) -> np.ndarray:
    """The coarse points of a grid axis of n points: every GRID_STRIDE-th and the last."""
    knots = np.arange(0, n, GRID_STRIDE)
    return knots if knots[-1] == n - 1 else np.append(knots, n - 1)


def _axis_weights(n: int, knots: np.ndarray, order: int) -> np.ndarray:
    """(n, K) weights of Lagrange interpolation in the index of a grid axis of n points from
    its K knots (indices), on the `order` knots nearest each point (2 linear, 4 cubic; fewer
    where the axis has fewer knots)."""
    k = knots.size
    p = min(order, k)
    pos = np.arange(n, dtype=float)
    if p == 1:
        return np.ones((n, 1))
    interval = np.clip(np.searchsorted(knots, pos, side="right") - 1, 0, k - 2)
    first = np.clip(interval - (p // 2 - 1), 0, k - p)
    weights = np.zeros((n, k))
    for j in range(p):
        lj = first + j
        w = np.ones(n)
        for other in range(p):
            if other != j:
                lo = first + other
                w *= (pos - knots[lo]) / (knots[lj] - knots[lo])
        weights[np.arange(n), lj] = w
    return weights


def continuation_starts(
    shape: tuple[int, int], roots: np.ndarray, labels: np.ndarray
) -> np.ndarray:
    """Starting points of a (n0, n1) grid interpolated from the solutions at its knots (`_knots`
    of each axis): cubic in the grid's indices where the 4 x 4 knots around a point converged,
    else bilinear where its 2 x 2 did, else NaN (no continuation start); in both cases none
    within GRID_MARGIN knots of a knot that did not converge (the grip limit).

    A knot locked within an LSD's limit inside a region beyond it (`_isolated`) shows several
    locked roots (on the Formula Student car, where a point's generic start finds one or the
    other in no smooth pattern): then no point of the grid is started by continuation.

    Parameters
    ----------
    shape : The grid (n0, n1), row-major flat points.
    roots : (K0 K1, 7) solutions at the knots, row-major.
    labels : (K0 K1,) kind of each knot's solution (e.g. its differential states), >= 0 where
        it converged, negative where not.

    Returns
    -------
    (n0 n1, 7) starts.
    """
    knots = [_knots(n) for n in shape]
    size = (knots[0].size, knots[1].size)
    kinds = labels.reshape(size)
    out = np.full((*shape, N_UNKNOWNS), np.nan)
    if np.any(_isolated(kinds)):
        return out.reshape(-1, N_UNKNOWNS)
    values = np.where(kinds[..., None] >= 0, roots.reshape(*size, N_UNKNOWNS), 0.0)
    failed = _near(kinds < 0, GRID_MARGIN).astype(float)
    for order in (2, 4):
        w0, w1 = (_axis_weights(n, k, order) for n, k in zip(shape, knots, strict=True))
        # A point takes a start where every knot of its stencil (nonzero weight) converged.
        usable = (np.abs(w0) @ failed @ np.abs(w1).T) == 0.0
        # The two axes one after the other: two small products, not one (n0 n1 K0 K1) sum.
        along0 = (w0 @ values.reshape(size[0], -1)).reshape(shape[0], size[1], N_UNKNOWNS)
        start = np.matmul(w1[None], along0)
        out[usable] = start[usable]
    return out.reshape(-1, N_UNKNOWNS)


def _near(mask: np.ndarray, reach: int) -> np.ndarray:
    """True within `reach` cells (rows and columns at once) of a True cell of a 2-D mask."""
    out = mask.copy()
    for _ in range(reach):
        padded = np.pad(out, 1)
        n0, n1 = out.shape
        for a in range(3):
            for b in range(3):
                out = out | padded[a : a + n0, b : b + n1]
    return out


def _isolated(kinds: np.ndarray) -> np.ndarray:
    """True per knot that converged locked within the LSD's limit (an even kind, see
    `grid_first_stage`) inside a region that went on to the second stage: at least two of its
    axis neighbours converged, all to one odd kind. The locked equations then have a second
    root there, beyond the limit, that the neighbours' generic starts found. (A slipping knot
    among locked ones is the edge of a region that exceeds the limit; a knot between
    neighbours of two kinds a boundary, as the straight-line point between an LSD slipping one
    way and the other.)"""
    padded = np.pad(kinds, 1, constant_values=-1)
    neighbours = np.stack(
        [padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2], padded[1:-1, 2:]]
    )
    converged = neighbours >= 0
    count = converged.sum(axis=0)
    lowest = np.where(converged, neighbours, np.iinfo(kinds.dtype).max).min(axis=0)
    alike = np.all(~converged | (neighbours == lowest), axis=0)
    locked = (kinds >= 0) & (kinds % 2 == 0)
    return locked & (count >= 2) & alike & (lowest % 2 == 1)


def _join(m: int, parts: list[tuple[np.ndarray, RawSolution]]) -> RawSolution:
    """One solution of m points from solutions of the points `index` each (every point in
    one of them)."""
    first = parts[0][1]
    arrays = {
        name: np.empty((m, *getattr(first, name).shape[1:]), getattr(first, name).dtype)
        for name in (*_FIELDS, "first_root")
    }
    lsd = all(part.second_stage is not None for _, part in parts)
    second = np.empty(m, dtype=bool)
    evaluations = [part.evaluation for _, part in parts]
    final = None
    if first.evaluation is not None and all(e is not None for e in evaluations):
        final = records.blank(first.evaluation, m)
    for index, part in parts:
        for name, array in arrays.items():
            array[index] = getattr(part, name)
        if part.second_stage is not None:
            second[index] = part.second_stage
        if final is not None and part.evaluation is not None:
            final = records.fill(final, index, part.evaluation)
    return RawSolution(**arrays, evaluation=final, second_stage=second if lsd else None)


def grid_first_stage(
    model: VehicleModel,
    inputs: PointInputs,
    x0: np.ndarray,
    state: np.ndarray,
    shape: tuple[int, int],
    chunk: int = 0,
    progress: Callable[[float], None] | None = None,
) -> RawSolution:
    """The fast first stage (`newton` with the LSD stages) of the points of a (n0, n1) grid,
    row-major, by continuation: the knots (`_knots`) from the generic starts x0, then the
    other points from `continuation_starts`, each falling back to its generic start in the
    same Newton call where that run fails. A smooth grid's points then take two or three
    iterations instead of five to eight. The starts are roots in the first-stage states (the
    locked solution where an LSD went on to slip): every point runs its stages as from x0.

    `chunk` > 0: the other points in Newton calls of about that many points each (the memory
    of a call's arrays; at most 1.5 times as many), after the knots of the whole grid in one;
    `progress` is called with the share of the grid's points solved before each call."""
    m = x0.shape[0]
    rows, cols = (_knots(n) for n in shape)
    coarse = (rows[:, None] * shape[1] + cols[None, :]).reshape(-1)
    fine = np.flatnonzero(~np.isin(np.arange(m), coarse))
    knots = newton(model, records.take(inputs, coarse), x0[coarse], state[coarse], lsd_stages=True)
    second = np.zeros(coarse.size, dtype=bool) if knots.second_stage is None else knots.second_stage
    # A knot's kind (`continuation_starts` looks for one unlike its neighbours): its final
    # differential states and whether it went on to the LSD second stage (odd).
    kind = (knots.diff_state[:, 0] * 4 + knots.diff_state[:, 1]) * 2 + second
    labels = np.where(knots.converged | second, kind, -1)
    assert knots.first_root is not None
    start = continuation_starts(shape, knots.first_root, labels)[fine]
    use = np.isfinite(start[:, 0])
    generic = x0[fine]
    begin = np.where(use[:, None], start, generic)
    fallback = np.where(use[:, None], generic, np.nan)
    parts = [(coarse, knots)]
    # Calls of equal size, their number rounded: a call of a few points left over would pay
    # a whole Newton call's fixed cost (some 13 evaluations) for them.
    calls = 1 if chunk <= 0 else max(1, round(fine.size / chunk))
    lo = 0
    for part in np.array_split(np.arange(fine.size), calls):
        if progress is not None:
            progress((coarse.size + lo) / m)
        lo += part.size
        index = fine[part]
        rest = newton(
            model,
            records.take(inputs, index),
            begin[part],
            state[index],
            lsd_stages=True,
            fallback=fallback[part],
        )
        parts.append((index, rest))
    return _join(m, parts)


def solve_flat(
    model: VehicleModel,
    inputs: PointInputs,
    method: Method = "fast",
    *,
    restarts: bool = True,
    grid: tuple[int, int] | None = None,
    chunk: int = 0,
    progress: Callable[[float], None] | None = None,
) -> tuple[RawSolution, Evaluation]:
    """Solve flat inputs; returns the solution and a final evaluation (with moments).

    Stages: (1) every point from the kinematic guess with LSDs locked; (2) unconverged points
    again from a yaw-rate scan; (3) LSD second stage where the locked torque difference exceeds
    the locking limit (the fast path within the Newton calls of (1) and (2), as each point
    converges: the same steps without a call's fixed cost of its own); (4) for LSD points that
    found no locked equilibrium at all, the two
    slipping states. `restarts=False` skips (2) and (4), which have nothing to find on the
    straight line (beta = steer = 0: r = 0 is the kinematic guess, no torque difference).
    `grid` (n0, n1): the points are a row-major grid over which the inputs vary smoothly; from
    GRID_POINTS points the fast first stage runs by continuation (`grid_first_stage`, which
    takes `chunk` and `progress`).
    """
    m = inputs.speed.size
    x0 = model.initial_guess(inputs)
    state = np.zeros((m, 2), dtype=int) + model_states(model)
    run = newton if method == "fast" else reference

    def first_stage(sub: PointInputs, start: np.ndarray, st: np.ndarray) -> RawSolution:
        # The fast path takes its LSD second stage in the same Newton call (stage (3) below
        # then finds no locked point over its limit); a point that went on to it is not
        # restarted in (2).
        if method == "fast":
            return newton(model, sub, start, st, lsd_stages=True)
        return reference(model, sub, start, st)

    if method == "fast" and grid is not None and m >= GRID_POINTS:
        sol = grid_first_stage(model, inputs, x0, state, grid, chunk, progress)
    else:
        sol = first_stage(inputs, x0, state)
    unsolved = ~sol.converged
    if sol.second_stage is not None:
        unsolved &= ~sol.second_stage
    if restarts and np.any(unsolved):
        idx = np.flatnonzero(unsolved)
        sub = records.take(inputs, idx)
        _merge(
            sol,
            idx,
            first_stage(sub, scan_yaw_rate(model, sub, x0[idx]), state[idx]),
            only_converged=True,
        )
    ev = sol.evaluation or model.evaluate(sol.x, inputs, sol.diff_state)
    new_state, changed = _lsd_violations(model, ev, sol.diff_state)
    changed &= sol.converged
    if np.any(changed):
        idx = np.flatnonzero(changed)
        sub = records.take(inputs, idx)
        # The slipping stage starts from the locked solution, a few Newton steps away. But a
        # locked inner wheel may sit past its force peak, where Newton walks further down the
        # falling branch: where the slipping solution failed or has a wheel whose torque falls
        # with its slip, start again from free-rolling wheels.
        part = run(model, sub, sol.x[idx], new_state[idx])
        retry = ~part.converged | _falling_torque(model, part.evaluation, idx.size)
        if np.any(retry):
            again = np.flatnonzero(retry)
            _merge(
                part,
                again,
                run(
                    model,
                    records.take(sub, again),
                    _free_rolling(sol.x[idx[again]]),
                    new_state[idx[again]],
                ),
                only_converged=False,
            )
        _merge(sol, idx, part, only_converged=False)
    for axle in range(2 if restarts else 0):
        diff = model.diffs[axle]
        if diff is None or diff.type != "lsd" or not model.driven[axle]:
            continue
        # Only where this axle's own equations failed: a point beyond the lateral limit gains
        # nothing from a slipping clutch (and would cost two more full solves).
        last = sol.evaluation or model.evaluate(sol.x, inputs, sol.diff_state)
        with np.errstate(invalid="ignore"):
            worst = np.argmax(
                np.where(np.isfinite(last.residual), np.abs(last.residual), -1.0), axis=1
            )
        axle_failed = (worst == 2 + 2 * axle) | (worst == 3 + 2 * axle)
        for slip in (driveline.SLIP_POSITIVE, driveline.SLIP_NEGATIVE):
            idx = np.flatnonzero(
                ~sol.converged & (sol.diff_state[:, axle] == driveline.LOCKED) & axle_failed
            )
            if idx.size == 0:
                break
            st = sol.diff_state[idx].copy()
            st[:, axle] = slip
            sub = records.take(inputs, idx)
            part = run(model, sub, _free_rolling(scan_yaw_rate(model, sub, x0[idx])), st)
            _merge(sol, idx, part, only_converged=True)
    final, free_slope = _final_evaluation(model, inputs, sol)
    _explain_failures(sol, final)
    _final_checks(model, inputs, sol, final, free_slope)
    return sol, final


SLIP_STEP = 1e-6
"""Slip-ratio step of the final checks' torque slopes [-]."""


def _final_evaluation(
    model: VehicleModel, inputs: PointInputs, sol: RawSolution
) -> tuple[Evaluation, np.ndarray]:
    """The evaluation at the solution with the aligning moments, and each wheel torque's slope
    with its slip at free rolling (kappa = 0 and SLIP_STEP at the solution's loads, kinematics
    and slip angles) [N m].

    The Newton's last evaluation sits at the solution already: only the tyres are evaluated
    again (`VehicleModel.tyre_response`), with moments at the solution and without at the two
    free-rolling slips, these in one call for few points (two blocks of rows) and one each for
    many (a call's cost per row grows once its arrays outgrow the processor's caches).
    """
    m = sol.x.shape[0]
    last = sol.evaluation
    if last is None:
        # The reference path: nothing evaluated at the solution yet.
        final = model.evaluate(sol.x, inputs, sol.diff_state, moments=True)
    else:
        # The Newton's forces, loads and residuals (a tyre's partials leave its forces as they
        # are) with the moments; the partials are not needed any more.
        mz = model.tyre_response(last, last.kappa, moments=True)[1]
        final = dataclasses.replace(last, mz=mz, tyre=None)
    free = np.zeros((m, 4))
    if 2 * m <= BATCH_ROWS:
        torque = model.tyre_response(final, np.concatenate([free, free + SLIP_STEP]))[0]
        base, stepped = torque[:m], torque[m:]
    else:
        base = model.tyre_response(final, free)[0]
        stepped = model.tyre_response(final, free + SLIP_STEP)[0]
    return final, (stepped - base) / SLIP_STEP


def _explain_failures(sol: RawSolution, ev: Evaluation) -> None:
    """Say why a point has no equilibrium where its last residual shows it: when a wheel
    equation dominates, a wheel cannot hold its torque (it spins up or locks)."""
    failed = ~sol.converged & np.isin(sol.status, (STALLED, MAX_ITERATIONS))
    if not np.any(failed):
        return
    with np.errstate(invalid="ignore"):
        worst = np.nanargmax(np.where(np.isfinite(ev.residual), np.abs(ev.residual), -1.0), axis=1)
    wheel_rows = (worst >= 2) & (worst < MOMENT)
    sol.status[failed & wheel_rows] = WHEEL_SPIN


def _final_checks(
    model: VehicleModel,
    inputs: PointInputs,
    sol: RawSolution,
    ev: Evaluation,
    free_slope: np.ndarray,
) -> None:
    """Flag converged points that are not physical equilibria (`free_slope`: each wheel
    torque's slope with its slip at free rolling [N m], `_final_evaluation`)."""
    ok = sol.converged
    if inputs.target_accel:
        over = ok & (np.abs(ev.throttle) > 1.0 + 1e-9)
        sol.status[over] = THROTTLE_LIMIT
        ok &= ~over
    tipped = ok & ev.loads.tipped
    sol.status[tipped] = TIPPED
    ok &= ~tipped
    # A loaded wheel whose torque falls as its slip grows sits past the Fx peak: unstable.
    # Past the peak means a falling torque on a tyre whose slip stiffness is positive at free
    # rolling; a tyre file whose stiffness is already negative there (e.g. PKX2 pulling Kx
    # below zero at high load) is outside its valid range: flagged, not wheel spin.
    hk = SLIP_STEP
    # At the solution the last Newton evaluation's tyre partials give the slope (no tyre call,
    # and only the wheels' own terms: VehicleModel.slip_response), from its own torques.
    last = sol.evaluation
    if last is not None and last.tyre is not None:
        stepped = model.slip_response(last, sol.x[:, KAPPA] + hk)[3]
        slope = (stepped - last.wheel_torque) / hk
    else:
        stepped = model.tyre_response(ev, ev.kappa + hk)[0]
        slope = (stepped - ev.wheel_torque) / hk
    loaded = ev.loads.fz > 0.0
    bad_tyre = loaded & (free_slope <= 0.0)
    sol.tyre_warning = ok & np.any(bad_tyre, axis=1)
    unstable = loaded & (slope <= 0.0) & ~bad_tyre
    # A locked axle spins as one: only the pair's combined slope decides its stability.
    for axle in range(2):
        pair = slice(2 * axle, 2 * axle + 2)
        locked = sol.diff_state[:, axle] == driveline.LOCKED
        if model.driven[axle] and np.any(locked):
            combined = (slope[:, pair].sum(axis=1) <= 0.0) & ~np.any(bad_tyre[:, pair], axis=1)
            unstable[:, pair] = np.where(locked[:, None], combined[:, None], unstable[:, pair])
    spin = ok & np.any(unstable, axis=1)
    sol.status[spin] = WHEEL_SPIN
    ok &= ~spin
    sol.converged = ok
