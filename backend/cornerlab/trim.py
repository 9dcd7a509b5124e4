"""Trim solver: the body slip and steer that hold a target lateral acceleration with N = 0.

A trimmed steady state has two more conditions than an operating point of SPEC §5: the lateral
acceleration ay = V r equals a target and the yaw moment about the CG vanishes. The two unknowns
(beta, steer) are found by a damped Newton iteration vectorised over every target at once; its
Jacobian comes from forward differences, so each step is one batched `solve_points` call on three
copies of the targets (base, beta + h, steer + h). A target without a trim (beyond the grip limit,
or needing more throttle than the powertrain has) is flagged, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.solver import CONVERGED, OperatingPoints, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.vehicle import GRAVITY, Vehicle

TRIM_CONVERGED = 0
TRIM_MAX_ITERATIONS = 1
"""The iteration did not reach the tolerance (no trim near the target, or a trim-line fold)."""
TRIM_NOT_SOLVED = 2
"""The operating point itself has no equilibrium; `point_status` tells why (e.g. throttle limit)."""
TRIM_STATUS_NAMES = {
    TRIM_CONVERGED: "converged",
    TRIM_MAX_ITERATIONS: "max_iterations",
    TRIM_NOT_SOLVED: "point_not_solved",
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


def _take(points: OperatingPoints, index: tuple | np.ndarray | int) -> OperatingPoints:
    """The operating points at `index` of their leading axes (wheel axes are kept)."""
    return OperatingPoints(
        **{f.name: getattr(points, f.name)[index] for f in fields(OperatingPoints)}
    )


def _residuals(points: OperatingPoints, target: np.ndarray, scale_n: float) -> np.ndarray:
    return np.stack(
        [(points.lateral_accel - target) / GRAVITY, points.yaw_moment / scale_n], axis=-1
    )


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

    def solve(zz: np.ndarray, idx: np.ndarray) -> OperatingPoints:
        """Base and two perturbed copies of the active targets in one call: shape (3, k)."""
        beta = np.stack([zz[:, 0], zz[:, 0] + STEP, zz[:, 0]])
        steer = np.stack([zz[:, 1], zz[:, 1], zz[:, 1] + STEP])
        return solve_at(beta, steer, idx)

    converged = np.zeros(m, dtype=bool)
    status = np.full(m, TRIM_MAX_ITERATIONS)
    point_status = np.full(m, CONVERGED)
    iterations = np.zeros(m, dtype=int)
    residual = np.full(m, np.inf)
    best_z = z.copy()
    best_norm = np.full(m, np.inf)
    step = np.zeros((m, 2))
    lam = np.ones(m)
    active = np.arange(m)
    history = np.full((m, STALL_WINDOW), np.inf)
    for it in range(max_iterations + 1):
        if active.size == 0:
            break
        trial = best_z[active] + lam[active, None] * step[active]
        pts = solve(trial, active)
        base = _take(pts, 0)
        res = _residuals(base, ay[active], scale_n)
        norm = np.max(np.abs(res), axis=-1)
        norm = np.where(np.isfinite(norm), norm, np.inf)
        iterations[active] = it
        point_status[active] = base.status
        better = norm < best_norm[active]
        # A trial that failed or did not reduce the residual is retried with half the step.
        accept = active[better]
        best_z[accept] = trial[better]
        best_norm[accept] = norm[better]
        residual[accept] = norm[better]
        done = better & (norm < tolerance)
        converged[active[done]] = True
        status[active[done]] = TRIM_CONVERGED
        worse = active[~better]
        lam[worse] *= 0.5
        # Give up where halving no longer helps (the base point itself has no equilibrium).
        hopeless = ~better & (lam[active] < 1.0 / 64)
        # ... or where the residual stalls (a fold of the trim line, the grip limit).
        slot = it % STALL_WINDOW
        hopeless |= (it >= STALL_WINDOW) & (best_norm[active] > history[active, slot] / 3.0)
        history[active, slot] = best_norm[active]
        if it == max_iterations:
            break
        # New Newton steps from the accepted points (their derivatives are in this batch).
        renew = better & ~done
        if np.any(renew):
            idx = np.flatnonzero(renew)
            r0 = res[idx]
            d_beta = (_residuals(_take(pts, 1), ay[active], scale_n)[idx] - r0) / STEP
            d_steer = (_residuals(_take(pts, 2), ay[active], scale_n)[idx] - r0) / STEP
            jac = np.stack([d_beta, d_steer], axis=-1)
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
            target = active[idx]
            step[target] = dz
            lam[target] = 1.0
            hopeless[idx] |= ~ok
        keep = ~done & ~hopeless
        active = active[keep]

    status[~converged & (point_status != CONVERGED)] = TRIM_NOT_SOLVED
    residual[~np.isfinite(residual)] = np.nan
    # The solved points at trim, solved again only where a trim was found.
    found = np.flatnonzero(converged)
    final = _scatter(solve_at(best_z[found, 0], best_z[found, 1], found), found, m)
    final.status[~converged] = point_status[~converged]
    beta = np.where(converged, best_z[:, 0], np.nan)
    steer = np.where(converged, best_z[:, 1], np.nan)
    return TrimResult(
        beta=beta.reshape(shape),
        steer=steer.reshape(shape),
        converged=converged.reshape(shape),
        status=status.reshape(shape),
        point_status=point_status.reshape(shape),
        iterations=iterations.reshape(shape),
        residual=residual.reshape(shape),
        points=_reshape(final, shape),
    )


def _scatter(points: OperatingPoints, index: np.ndarray, size: int) -> OperatingPoints:
    """Flat points solved at `index` placed into `size` points; the others NaN, not converged."""
    out = {}
    for f in fields(OperatingPoints):
        value = getattr(points, f.name)
        if value.dtype.kind == "f":
            full = np.full((size, *value.shape[1:]), np.nan)
        else:
            full = np.zeros((size, *value.shape[1:]), dtype=value.dtype)
        full[index] = value
        out[f.name] = full
    return OperatingPoints(**out)


def _reshape(points: OperatingPoints, shape: tuple[int, ...]) -> OperatingPoints:
    out = {}
    for f in fields(OperatingPoints):
        value = getattr(points, f.name)
        out[f.name] = value.reshape(shape + value.shape[1:])
    return OperatingPoints(**out)


def trim_circle(
    vehicle: Vehicle | VehicleModel,
    radius: ArrayLike,
    speed: ArrayLike,
    *,
    tangential_accel: ArrayLike | None = None,
    throttle: ArrayLike | None = None,
    beta0: ArrayLike | None = None,
    steer0: ArrayLike | None = None,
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
    )
