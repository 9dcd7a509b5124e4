"""Vectorised Newton solve of the steady-state equations, and the per-point reference path.

The fast path runs a damped Newton iteration on every unconverged point at once. Its Jacobian
(6 x 6 per point) costs four evaluations of the equations: the base point, a yaw-rate step, a
q step and one step of all four slip ratios together — a wheel's forces depend on its own slip
ratio only (the loads depend on the accelerations, not on kappa), so one perturbation yields all
four kappa columns. The reference path solves the same residuals one point at a time with
MINPACK's hybrid method (scipy.optimize.root) and must agree with the fast path.

Limited-slip differentials follow the paper's two stages: solve with the axle locked; where the
locked torque difference exceeds the locking limit, solve again with the clutch slipping at the
limit, in the direction of the locked torque difference.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cornerlab import driveline
from cornerlab.solver.model import N_UNKNOWNS, Evaluation, PointInputs, VehicleModel
from cornerlab.suspension import LoadState
from cornerlab.vehicle import GRAVITY

Method = Literal["fast", "reference"]

# Status codes per point (0 = converged; anything else: NaN state, not a valid point).
CONVERGED = 0
MAX_ITERATIONS = 1
NOT_FINITE = 2
THROTTLE_LIMIT = 3
"""The target tangential acceleration needs |u| > 1."""
WHEEL_SPIN = 4
"""A wheel cannot hold its torque: it sits beyond the peak of its longitudinal force, or no
slip ratio balances it (spinning up under drive, locking under braking)."""
TIPPED = 5
"""Both inner wheels would lift: no roll equilibrium on the tyres."""
STALLED = 6
"""The residual stopped decreasing: no equilibrium near this point (beyond the grip limit)."""

STATUS_NAMES = {
    CONVERGED: "converged",
    MAX_ITERATIONS: "max_iterations",
    NOT_FINITE: "not_finite",
    THROTTLE_LIMIT: "throttle_limit",
    WHEEL_SPIN: "wheel_spin",
    TIPPED: "tipped",
    STALLED: "stalled",
}

TOLERANCE = 1e-10
"""Convergence: largest scaled residual (forces / m g, torques / (m g R_0 / 4))."""
MAX_ITER = 60
STALL_WINDOW = 8
"""Iterations over which a point must reduce its residual tenfold, or it is given up as stalled."""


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


def _norm(res: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        n = np.max(np.abs(res), axis=1)
    return np.where(np.isfinite(n), n, np.inf)


Sensitivity = list[tuple[int, np.ndarray, LoadState]]
"""(column, step, loads at the stepped unknown): how the chassis moves with r (and a_t)."""

WARM_FIELDS = (
    "roll",
    "suspension_roll_front",
    "suspension_roll_rear",
    "wheel_travel",
    "heave_front",
    "heave_rear",
)
"""The LoadState fields a chassis solve starts from."""


def _jacobian(
    model: VehicleModel, x: np.ndarray, inputs: PointInputs, state: np.ndarray, ev0: Evaluation
) -> tuple[np.ndarray, Sensitivity]:
    m = x.shape[0]
    jac = np.empty((m, N_UNKNOWNS, N_UNKNOWNS))
    cache = ev0.same_accelerations
    sensitivity: Sensitivity = []
    for col, scale in ((0, 1e-7), (1, 1e-7)):
        h = scale * np.maximum(1.0, np.abs(x[:, col]))
        xp = x.copy()
        xp[:, col] += h
        # With a target a_t the unknown q is u, which moves no acceleration: loads are reused.
        if col == 1 and inputs.target_accel:
            ev = model.evaluate(xp, inputs, state, cached=cache)
        else:
            ev = model.evaluate(xp, inputs, state, warm=ev0.loads)
            sensitivity.append((col, h, ev.loads))
        jac[:, :, col] = (ev.residual - ev0.residual) / h[:, None]
    hk = 1e-8
    xp = x.copy()
    xp[:, 2:] += hk
    ev = model.evaluate(xp, inputs, state, cached=cache)
    d_perp = (ev.f_perp - ev0.f_perp) / hk
    d_tan = (ev.f_tan - ev0.f_tan) / hk
    d_torque = (ev.wheel_torque - ev0.wheel_torque) / hk
    d_omega = (ev.omega - ev0.omega) / hk
    zero = np.zeros(m)
    for wheel in range(4):
        e = np.zeros(4)
        e[wheel] = 1.0
        jac[:, :, 2 + wheel] = model.residuals(
            d_perp * e,
            d_tan * e,
            d_torque * e,
            d_omega * e,
            zero,
            zero,
            zero,
            inputs.speed,
            zero,
            zero,
            state,
            linear_only=True,
        )
    return jac, sensitivity


def _predict_loads(
    base: LoadState, sensitivity: Sensitivity, steps: np.ndarray, index: np.ndarray
) -> LoadState:
    """First-order prediction of the chassis state after a Newton step (rows `index`), from the
    finite-difference sensitivities: a warm start one chassis iteration closer than `base`."""
    start = _subset_loads(base, index)
    if not sensitivity:
        return start
    values = {}
    for name in WARM_FIELDS:
        value = getattr(start, name).copy()
        for col, h, loads in sensitivity:
            factor = steps[index, col] / h[index]
            delta = getattr(loads, name)[index] - getattr(start, name)
            value += delta * (factor[:, None] if value.ndim > 1 else factor)
        values[name] = value
    return dataclasses.replace(start, **values)


def _solve_linear(jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(jac, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full_like(rhs, np.nan)
        for k in range(jac.shape[0]):
            try:
                out[k] = np.linalg.solve(jac[k], rhs[k])
            except np.linalg.LinAlgError:
                out[k] = np.linalg.lstsq(jac[k], rhs[k], rcond=None)[0]
        return out


def _step_limits(inputs: PointInputs) -> np.ndarray:
    """Largest Newton step per unknown: 5 m/s^2 of V r, 3 m/s^2 or 0.3 of q, 0.05 of kappa."""
    m = inputs.speed.size
    lim = np.empty((m, N_UNKNOWNS))
    lim[:, 0] = 5.0 / np.maximum(inputs.speed, 0.1)
    lim[:, 1] = 0.3 if inputs.target_accel else 3.0
    lim[:, 2:] = 0.05
    return lim


def newton(
    model: VehicleModel,
    inputs: PointInputs,
    x0: np.ndarray,
    state: np.ndarray,
    *,
    tol: float = TOLERANCE,
    max_iter: int = MAX_ITER,
) -> RawSolution:
    """Damped Newton iteration on all points at once (flat inputs)."""
    m = x0.shape[0]
    x = x0.copy()
    converged = np.zeros(m, dtype=bool)
    iterations = np.zeros(m, dtype=int)
    residual = np.full(m, np.inf)
    limits = _step_limits(inputs)
    active = np.arange(m)
    history = np.full((m, STALL_WINDOW), np.inf)
    stalled = np.zeros(m, dtype=bool)
    ev: Evaluation | None = None
    final: Evaluation | None = None
    for it in range(max_iter + 1):
        if active.size == 0:
            break
        sub = inputs.take(active)
        st = state[active]
        if ev is None:
            ev = model.evaluate(x[active], sub, st)
        norm = _norm(ev.residual)
        residual[active] = norm
        iterations[active] = it
        done = norm < tol
        converged[active[done]] = True
        oldest = history[active, it % STALL_WINDOW]
        stuck = ~done & (it >= STALL_WINDOW) & (norm > 0.1 * oldest)
        stalled[active[stuck]] = True
        history[active, it % STALL_WINDOW] = norm
        keep = ~done & ~stuck
        if it == max_iter or not np.any(keep):
            final = _store(final, m, active, ev)
            break
        if not np.all(keep):
            leaving = np.flatnonzero(~keep)
            final = _store(final, m, active[leaving], _subset_evaluation(ev, leaving))
        active, sub, st, norm = active[keep], sub.take(np.flatnonzero(keep)), st[keep], norm[keep]
        ev_k = _subset_evaluation(ev, keep)
        xa = x[active]
        jac, sensitivity = _jacobian(model, xa, sub, st, ev_k)
        with np.errstate(invalid="ignore", over="ignore"):
            dx = _solve_linear(jac, -ev_k.residual)
            ratio = np.max(np.abs(dx) / limits[active], axis=1)
        factor = np.where(np.isfinite(ratio), np.minimum(1.0, 1.0 / np.maximum(ratio, 1e-300)), 0.0)
        dx = np.where(np.isfinite(dx), dx, 0.0) * factor[:, None]
        # Backtracking: halve the step where the residual did not decrease (at most six times,
        # then the shortest step is taken). Each point keeps the evaluation of the step it takes,
        # which is the next iteration's base evaluation.
        lam = np.ones(active.size)
        trial = np.arange(active.size)
        ev = ev_k
        for attempt in range(7):
            xt = xa[trial] + lam[trial, None] * dx[trial]
            warm = _predict_loads(ev_k.loads, sensitivity, lam[:, None] * dx, trial)
            ev_t = model.evaluate(xt, sub.take(trial), st[trial], warm=warm)
            ev = _scatter_evaluation(ev, trial, ev_t)
            better = _norm(ev_t.residual) < norm[trial]
            trial = trial[~better]
            if trial.size == 0 or attempt == 6:
                break
            lam[trial] *= 0.5
        x[active] = xa + lam[:, None] * dx
    residual[~np.isfinite(residual)] = np.nan
    status = np.where(converged, CONVERGED, np.where(stalled, STALLED, MAX_ITERATIONS))
    status = np.where(np.isnan(residual), NOT_FINITE, status)
    return RawSolution(x, state.copy(), converged, status, iterations, residual, evaluation=final)


def _store(final: Evaluation | None, m: int, index: np.ndarray, ev: Evaluation) -> Evaluation:
    """Put the evaluation of the points `index` (of m) into the full-size `final`."""
    if final is None:
        if index.size == m and np.array_equal(index, np.arange(m)):
            return ev
        final = _blank(ev, m)
    return _scatter(final, index, ev)


def _blank(template: Any, m: int) -> Any:
    """A dataclass like `template` with every array grown to m rows (values undefined)."""
    values = {}
    for f in dataclasses.fields(template):
        v = getattr(template, f.name)
        if dataclasses.is_dataclass(v):
            values[f.name] = _blank(v, m)
        else:
            values[f.name] = np.zeros((m, *v.shape[1:]), dtype=v.dtype)
    return type(template)(**values)


def _scatter(target: Any, index: np.ndarray, part: Any) -> Any:
    """A copy of dataclass `target` with the rows `index` replaced by those of `part`."""
    values = {}
    for f in dataclasses.fields(target):
        old, new = getattr(target, f.name), getattr(part, f.name)
        if dataclasses.is_dataclass(old):
            values[f.name] = _scatter(old, index, new)
        else:
            merged = old.copy()
            merged[index] = new
            values[f.name] = merged
    return type(target)(**values)


def _scatter_evaluation(ev: Evaluation, index: np.ndarray, part: Evaluation) -> Evaluation:
    if index.size == ev.residual.shape[0]:
        return part
    return _scatter(ev, index, part)


def _take(source: Any, index: np.ndarray) -> Any:
    """A copy of dataclass `source` (nested dataclasses included) with only the rows `index`."""
    values = {}
    for f in dataclasses.fields(source):
        v = getattr(source, f.name)
        values[f.name] = _take(v, index) if dataclasses.is_dataclass(v) else v[index]
    return type(source)(**values)


def _subset_loads(loads: LoadState, keep: np.ndarray) -> LoadState:
    return _take(loads, keep)


def _subset_evaluation(ev: Evaluation, keep: np.ndarray) -> Evaluation:
    """The evaluation restricted to the points in `keep`."""
    return _take(ev, keep)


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
        one = inputs.take(np.array([k]))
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
    lateral = np.empty_like(candidates)
    base = x.copy()
    base[:, 2:] = 0.0
    for k in range(candidates.shape[1]):
        xk = base.copy()
        xk[:, 0] = candidates[:, k]
        lateral[:, k] = model.evaluate(
            xk, inputs, np.zeros((x.shape[0], 2), dtype=int) + model_states(model)
        ).residual[:, 0]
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


def _lsd_violations(
    model: VehicleModel, ev: Evaluation, state: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """New differential states for locked LSD axles whose torque difference exceeds the limit."""
    new_state = state.copy()
    changed = np.zeros(state.shape[0], dtype=bool)
    for axle, drive in enumerate((ev.drive_front, ev.drive_rear)):
        diff = model.diffs[axle]
        if diff is None or diff.type != "lsd" or not model.driven[axle]:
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
    """Copy the points of `part` (solved at indices `idx`) into `sol`."""
    keep = part.converged if only_converged else np.ones(idx.size, dtype=bool)
    for name in _FIELDS:
        getattr(sol, name)[idx[keep]] = getattr(part, name)[keep]
    if sol.evaluation is not None and part.evaluation is not None:
        taken = np.flatnonzero(keep)
        sol.evaluation = _scatter(
            sol.evaluation, idx[taken], _subset_evaluation(part.evaluation, taken)
        )
    else:
        sol.evaluation = None


def _free_rolling(x: np.ndarray) -> np.ndarray:
    start = x.copy()
    start[:, 2:] = 0.0
    return start


def solve_flat(
    model: VehicleModel, inputs: PointInputs, method: Method = "fast"
) -> tuple[RawSolution, Evaluation]:
    """Solve flat inputs; returns the solution and a final evaluation (with moments).

    Stages: (1) every point from the kinematic guess with LSDs locked; (2) unconverged points
    again from a yaw-rate scan; (3) LSD second stage where the locked torque difference exceeds
    the locking limit; (4) for LSD points that found no locked equilibrium at all, the two
    slipping states.
    """
    m = inputs.speed.size
    x0 = model.initial_guess(inputs)
    state = np.zeros((m, 2), dtype=int) + model_states(model)
    run = newton if method == "fast" else reference
    sol = run(model, inputs, x0, state)
    if not np.all(sol.converged):
        idx = np.flatnonzero(~sol.converged)
        sub = inputs.take(idx)
        _merge(
            sol,
            idx,
            run(model, sub, scan_yaw_rate(model, sub, x0[idx]), state[idx]),
            only_converged=True,
        )
    ev = sol.evaluation or model.evaluate(sol.x, inputs, sol.diff_state)
    new_state, changed = _lsd_violations(model, ev, sol.diff_state)
    changed &= sol.converged
    if np.any(changed):
        idx = np.flatnonzero(changed)
        # Start the slipping stage from free-rolling wheels: a locked inner wheel may sit past
        # its force peak, where Newton would walk further down the falling branch.
        _merge(
            sol,
            idx,
            run(model, inputs.take(idx), _free_rolling(sol.x[idx]), new_state[idx]),
            only_converged=False,
        )
    for axle in range(2):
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
            sub = inputs.take(idx)
            part = run(model, sub, _free_rolling(scan_yaw_rate(model, sub, x0[idx])), st)
            _merge(sol, idx, part, only_converged=True)
    # The Newton evaluations sit at the solution already: only the moments are still needed.
    reuse = None if sol.evaluation is None else sol.evaluation.same_accelerations
    final = model.evaluate(sol.x, inputs, sol.diff_state, moments=True, cached=reuse)
    _explain_failures(sol, final)
    _final_checks(model, inputs, sol, final)
    return sol, final


def _explain_failures(sol: RawSolution, ev: Evaluation) -> None:
    """Say why a point has no equilibrium where its last residual shows it: when a wheel
    equation dominates, a wheel cannot hold its torque (it spins up or locks)."""
    failed = ~sol.converged & np.isin(sol.status, (STALLED, MAX_ITERATIONS))
    if not np.any(failed):
        return
    with np.errstate(invalid="ignore"):
        worst = np.nanargmax(np.where(np.isfinite(ev.residual), np.abs(ev.residual), -1.0), axis=1)
    sol.status[failed & (worst >= 2)] = WHEEL_SPIN


def _final_checks(
    model: VehicleModel, inputs: PointInputs, sol: RawSolution, ev: Evaluation
) -> None:
    """Flag converged points that are not physical equilibria."""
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
    hk = 1e-6
    cache = ev.same_accelerations

    def torque_slope(x: np.ndarray) -> np.ndarray:
        base = model.evaluate(x, inputs, sol.diff_state, cached=cache).wheel_torque
        xp = x.copy()
        xp[:, 2:] += hk
        return (model.evaluate(xp, inputs, sol.diff_state, cached=cache).wheel_torque - base) / hk

    slope = torque_slope(sol.x)
    loaded = ev.loads.fz > 0.0
    bad_tyre = loaded & (torque_slope(_free_rolling(sol.x)) <= 0.0)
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
