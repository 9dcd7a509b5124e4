"""Yaw moment diagram (Milliken Moment Method): a beta x steer grid at one speed, and its metrics.

Metrics describe the left-turn half (ay > 0); the right-turn values carry a `_right` suffix and
keep their sign (negative ay). With ISO signs a negative yaw moment at the limit of a left turn
means the car pushes (limit understeer).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from cornerlab import records
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.solver import OperatingPoints, solve_points
from cornerlab.solver.core import Method
from cornerlab.solver.model import VehicleModel
from cornerlab.vehicle import Vehicle

CHUNK_POINTS = 2000
"""Grid points solved per vectorised call (the fast path: about as many per Newton call of the
points other than the grid's knots): large enough to amortise numpy's per-call overhead, small
enough to bound the memory, report progress and honour cancellation on big grids."""
BLOCK_POINTS = 8000
"""The fast path: grid points solved in one `solve_points` call (its knots by continuation
once, the others in Newton calls of CHUNK_POINTS): an 81 x 81 grid at once, while the
stages after the first (restarts, final evaluation) on the whole block keep its memory
bounded (about 32 MiB traced for 6,561 GT car points)."""
LINEAR_RANGE_SHARE = 0.5
"""Trim points below this share of the maximum trimmed ay count as the linear range."""


@dataclass(frozen=True)
class TrimPoint:
    steer: float
    """Mean road-wheel angle [rad]."""
    beta: float
    """Body slip at N = 0 [rad]."""
    lateral_accel: float
    """ay at the trim point [m/s^2]."""
    stability: float
    """dN/d(beta) there [N m/rad]."""
    control: float
    """dN/d(delta) there [N m/rad]."""


@dataclass
class YmdMetrics:
    trim_line: list[TrimPoint] = field(default_factory=list)
    max_trim_ay: float = np.nan
    max_trim_ay_right: float = np.nan
    max_stable_trim_ay: float = np.nan
    """Largest trimmed ay whose trim is statically stable (dN/d(beta) > 0) [m/s^2]."""
    max_stable_trim_ay_right: float = np.nan
    max_ay: float = np.nan
    max_ay_right: float = np.nan
    limit_yaw_moment: float = np.nan
    limit_yaw_moment_right: float = np.nan
    understeer_gradient: float = np.nan
    """K = d(delta)/d(ay) - L/V^2 along the trim line at low ay [rad/(m/s^2)]."""
    stability_zero_ay: float = np.nan
    control_zero_ay: float = np.nan
    stability_limit: float = np.nan
    control_limit: float = np.nan
    stability_limit_right: float = np.nan
    control_limit_right: float = np.nan


def _gradient(values: np.ndarray, coords: np.ndarray, axis: int) -> np.ndarray:
    """Finite-difference derivative along an axis; NaN where a neighbour is missing."""
    if values.shape[axis] < 2:
        return np.full(values.shape, np.nan)
    return np.gradient(values, coords, axis=axis)


def trim_line(
    beta: np.ndarray, steer: np.ndarray, ay: np.ndarray, yaw_moment: np.ndarray
) -> list[TrimPoint]:
    """Points of N = 0 on every iso-steer line, by linear interpolation in beta.

    Parameters
    ----------
    beta : Body slip grid axis (nb,) [rad].
    steer : Steer grid axis (ns,) [rad].
    ay, yaw_moment : Grids (nb, ns) [m/s^2], [N m]; NaN where not converged.
    """
    return trim_points(beta, steer, ay, yaw_moment, trim_segments(yaw_moment))


def trim_segments(yaw_moment: np.ndarray) -> np.ndarray:
    """The segments [i, i + 1] of the iso-steer lines j of a (nb, ns) yaw-moment grid [N m]
    where N crosses zero, as flat indices j (nb - 1) + i: steer-major, the trim line's order.
    A segment counts when both ends are finite and N is zero at its start or changes sign; a
    zero at its end belongs to the next segment."""
    n0, n1 = yaw_moment[:-1].T, yaw_moment[1:].T
    with np.errstate(invalid="ignore"):
        crossing = (
            np.isfinite(n0)
            & np.isfinite(n1)
            & ((n0 == 0.0) | ((n0 < 0.0) != (n1 < 0.0)))
            & ~((n1 == 0.0) & (n0 != 0.0))
        )
    return np.flatnonzero(crossing)


def trim_weights(yaw_moment: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rows i, columns j and interpolation weights w of the N = 0 crossings on `segments`
    (`trim_segments`): the trim sits at (1 - w) a[i, j] + w a[i + 1, j] of any grid a."""
    j, i = np.divmod(segments, max(yaw_moment.shape[0] - 1, 1))
    n0, n1 = yaw_moment[i, j], yaw_moment[i + 1, j]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(n0 == n1, 0.0, n0 / (n0 - n1))
    return i, j, w


def trim_points(
    beta: np.ndarray,
    steer: np.ndarray,
    ay: np.ndarray,
    yaw_moment: np.ndarray,
    segments: np.ndarray,
) -> list[TrimPoint]:
    """The trim points of the crossing `segments` (`trim_segments`) of the grids (nb, ns) of ay
    [m/s^2] and N [N m] on the beta x steer axes [rad], in the order given."""
    if segments.size == 0:
        return []
    dn_db = _gradient(yaw_moment, beta, axis=0)
    dn_dd = _gradient(yaw_moment, steer, axis=1)
    rows, cols, weights = trim_weights(yaw_moment, segments)

    def lerp(a: np.ndarray, i: int, w: float) -> float:
        return float((1 - w) * a[i] + w * a[i + 1])

    points: list[TrimPoint] = []
    for i, j, w in zip(rows.tolist(), cols.tolist(), weights.tolist(), strict=True):
        stab = lerp(dn_db[:, j], i, w)
        if not np.isfinite(stab):
            stab = float((yaw_moment[i + 1, j] - yaw_moment[i, j]) / (beta[i + 1] - beta[i]))
        points.append(
            TrimPoint(
                steer=float(steer[j]),
                beta=lerp(beta, i, w),
                lateral_accel=lerp(ay[:, j], i, w),
                stability=stab,
                control=lerp(dn_dd[:, j], i, w),
            )
        )
    return points


def ymd_metrics(
    beta: np.ndarray,
    steer: np.ndarray,
    points: OperatingPoints,
    vehicle: Vehicle,
    speed: float,
) -> YmdMetrics:
    """Trim line, grip limits, limit balance, stability/control derivatives, understeer gradient."""
    ay = points.lateral_accel
    n = points.yaw_moment
    out = YmdMetrics(trim_line=trim_line(beta, steer, ay, n))
    valid = np.isfinite(ay) & np.isfinite(n)
    if np.any(valid & (ay > 0)):
        k = np.nanargmax(np.where(valid, ay, -np.inf))
        out.max_ay = float(ay.flat[k])
        out.limit_yaw_moment = float(n.flat[k])
    if np.any(valid & (ay < 0)):
        k = np.nanargmin(np.where(valid, ay, np.inf))
        out.max_ay_right = float(ay.flat[k])
        out.limit_yaw_moment_right = float(n.flat[k])
    trims = out.trim_line
    if not trims:
        return out
    t_ay = np.array([t.lateral_accel for t in trims])
    left = t_ay > 0
    if np.any(left):
        best = trims[int(np.argmax(np.where(left, t_ay, -np.inf)))]
        out.max_trim_ay = best.lateral_accel
        out.stability_limit = best.stability
        out.control_limit = best.control
    if np.any(t_ay < 0):
        best = trims[int(np.argmin(np.where(t_ay < 0, t_ay, np.inf)))]
        out.max_trim_ay_right = best.lateral_accel
        out.stability_limit_right = best.stability
        out.control_limit_right = best.control
    # With ISO signs a restoring yaw moment grows with beta: dN/d(beta) > 0 is stable.
    stable = np.array([t.stability > 0 for t in trims])
    if np.any(stable & left):
        out.max_stable_trim_ay = float(np.max(t_ay[stable & left]))
    if np.any(stable & (t_ay < 0)):
        out.max_stable_trim_ay_right = float(np.min(t_ay[stable & (t_ay < 0)]))
    zero = trims[int(np.argmin(np.abs(t_ay)))]
    out.stability_zero_ay = zero.stability
    out.control_zero_ay = zero.control

    # Understeer gradient: slope of steer against ay through the low-ay trim points.
    limit = np.nanmax(np.abs(t_ay))
    order = np.argsort(np.abs(t_ay))
    chosen = [i for i in order if abs(t_ay[i]) <= LINEAR_RANGE_SHARE * limit]
    if len(chosen) < 2:
        chosen = list(order[: min(3, order.size)])
    a = t_ay[chosen]
    d = np.array([trims[i].steer for i in chosen])
    if len(chosen) >= 2 and np.ptp(a) > 0:
        slope = np.polyfit(a, d, 1)[0]
        out.understeer_gradient = float(slope - vehicle.wheelbase / speed**2)
    return out


def yaw_moment_diagram(
    vehicle: Vehicle,
    speed: float,
    beta: ArrayLike,
    steer: ArrayLike,
    *,
    throttle: float | None = None,
    tangential_accel: float | None = None,
    method: Method = "fast",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
    rack: ArrayLike | None = None,
) -> tuple[OperatingPoints, YmdMetrics]:
    """Solve the beta x steer grid [rad] at one speed [m/s] and compute its metrics.

    With `rack` [m] the grid's second axis is rack travel (the paper's figure); `steer` is then
    ignored and the metrics use the mean road-wheel angle at each rack position.
    """
    model = VehicleModel(vehicle)
    b = np.asarray(beta, dtype=float).reshape(-1)
    if rack is not None:
        r = np.asarray(rack, dtype=float).reshape(-1)
        d = model.steer_from_rack(r)
        if not np.all(np.isfinite(d)):
            lo, hi = model.rack_axis[0] * 1000.0, model.rack_axis[-1] * 1000.0
            raise ValueError(
                f"rack must lie within the front steer table's range [{lo:g}, {hi:g}] mm"
            )
    else:
        d = np.asarray(steer, dtype=float).reshape(-1)
    # The fast path solves blocks of BLOCK_POINTS: the knots once per block, by continuation
    # over it, and the other points in Newton calls of CHUNK_POINTS (the memory of a call's
    # arrays), not the knots' stage again for each CHUNK_POINTS; the reference path by
    # CHUNK_POINTS.
    fast = method == "fast"
    rows = max(1, (BLOCK_POINTS if fast else CHUNK_POINTS) // max(d.size, 1))
    parts: list[OperatingPoints] = []
    for start in range(0, b.size, rows):
        check_cancelled(cancelled)
        block = min(rows, b.size - start)

        def report(share: float, start: int = start, block: int = block) -> None:
            # The share of this block's first stage, as a share of the grid.
            check_cancelled(cancelled)
            if progress is not None:
                progress((start + share * block) / b.size * 0.99)

        parts.append(
            solve_points(
                model,
                speed,
                b[start : start + rows, None],
                None if rack is not None else d[None, :],
                rack=r[None, :] if rack is not None else None,
                throttle=throttle,
                tangential_accel=tangential_accel,
                method=method,
                chunk=CHUNK_POINTS if fast else 0,
                progress=report if fast else None,
            )
        )
        if progress is not None:
            progress(min(start + rows, b.size) / b.size * 0.99)
    pts = records.concat(parts) if len(parts) > 1 else parts[0]
    metrics = ymd_metrics(b, d, pts, vehicle, speed)
    _refine(model, metrics, b, d, pts, speed, throttle, tangential_accel, method)
    return pts, metrics


PERTURBATION = 0.05 * np.pi / 180
"""Body slip and steer step for the derivatives at zero ay [rad]: small enough for the linear
range, large enough for finite differences of a 1e-10 equilibrium."""


def _linear_range_points(model: VehicleModel, metrics: YmdMetrics) -> np.ndarray | None:
    """(beta, steer) of the trim point nearest zero ay and four small perturbations around it,
    shape (5, 2), or None without a trim line (or beyond a steer table's range)."""
    trims = metrics.trim_line
    if not trims:
        return None
    zero = min(trims, key=lambda t: abs(t.lateral_accel))
    h = PERTURBATION
    beta = zero.beta + np.array([0.0, h, -h, 0.0, 0.0])
    steer = zero.steer + np.array([0.0, 0.0, 0.0, h, -h])
    if model.steer_table is not None:
        lo, hi = model.mean_steer_axis[0], model.mean_steer_axis[-1]
        if not (lo < steer.min() and steer.max() < hi):
            return None
    return np.stack([beta, steer], axis=-1)


def _linear_range(metrics: YmdMetrics, pts: OperatingPoints, speed: float, length: float) -> None:
    """Stability, control and understeer gradient at zero ay from the five equilibria of
    `_linear_range_points`, independent of the grid's spacing. Along the trim line
    N_b db + N_d dd = 0, so d(delta)/d(ay) = 1 / (ay_d - ay_b N_d / N_b) and
    K = d(delta)/d(ay) - L/V^2."""
    if not np.all(pts.converged):
        return
    h = PERTURBATION
    n, ay = pts.yaw_moment, pts.lateral_accel
    n_b, n_d = (n[1] - n[2]) / (2 * h), (n[3] - n[4]) / (2 * h)
    ay_b, ay_d = (ay[1] - ay[2]) / (2 * h), (ay[3] - ay[4]) / (2 * h)
    metrics.stability_zero_ay = float(n_b)
    metrics.control_zero_ay = float(n_d)
    gain = ay_d - ay_b * n_d / n_b
    if gain != 0.0:
        metrics.understeer_gradient = float(1.0 / gain - length / speed**2)


REFINE_OFFSETS = np.linspace(-1.0, 1.0, 7)
"""Patch of 7 x 7 points around the best point, in units of the current half-width."""
REFINE_SCALES = (1.0, 1.0 / 3.0)
"""Half-widths of the two zoom steps in grid cells: resolution h/3, then h/9."""


def _refine(
    model: VehicleModel,
    metrics: YmdMetrics,
    beta: np.ndarray,
    steer: np.ndarray,
    pts: OperatingPoints,
    speed: float,
    throttle: float | None,
    tangential_accel: float | None,
    method: Method,
) -> None:
    """Metrics that need equilibria between the grid points, in two batched solves.

    The largest |ay| anywhere and the yaw moment there are searched in a patch around the best
    grid point, zoomed twice and kept inside the grid's range; without it both jump with the
    grid spacing (a sweep over a setup parameter would not be smooth). Both turn directions
    share the solves, and the first also carries the five linear-range points."""
    linear = _linear_range_points(model, metrics)
    ay = np.where(pts.converged, pts.lateral_accel, np.nan)
    best: list[list[float] | None] = []
    if beta.size >= 2 and steer.size >= 2 and np.any(np.isfinite(ay)):
        for sign in (1.0, -1.0):
            signed = sign * ay
            if not np.any(signed > 0):
                best.append(None)
                continue
            i, j = np.unravel_index(np.nanargmax(signed), ay.shape)
            best.append(
                [float(beta[i]), float(steer[j]), float(signed[i, j]), float(pts.yaw_moment[i, j])]
            )
    h_b = float(np.min(np.diff(beta))) if beta.size >= 2 else 0.0
    h_d = float(np.min(np.diff(steer))) if steer.size >= 2 else 0.0
    size = REFINE_OFFSETS.size**2
    for step, scale in enumerate(REFINE_SCALES):
        blocks = [linear] if step == 0 and linear is not None else []
        for found in best:
            if found is not None:
                bb = np.clip(found[0] + REFINE_OFFSETS * h_b * scale, beta[0], beta[-1])
                dd = np.clip(found[1] + REFINE_OFFSETS * h_d * scale, steer[0], steer[-1])
                blocks.append(np.stack(np.meshgrid(bb, dd, indexing="ij"), axis=-1).reshape(-1, 2))
        if not blocks:
            return
        points = np.concatenate(blocks)
        local = solve_points(
            model,
            speed,
            points[:, 0],
            points[:, 1],
            throttle=throttle,
            tangential_accel=tangential_accel,
            method=method,
        )
        start = 0
        if step == 0 and linear is not None:
            _linear_range(metrics, records.take(local, slice(0, 5)), speed, model.vehicle.wheelbase)
            start = 5
        for found, sign in zip(best, (1.0, -1.0), strict=False):
            if found is None:
                continue
            part = slice(start, start + size)
            start += size
            lat = np.where(local.converged[part], sign * local.lateral_accel[part], -np.inf)
            k = int(np.argmax(lat))
            if lat[k] > found[2]:
                found[:] = [
                    points[part][k, 0],
                    points[part][k, 1],
                    lat[k],
                    local.yaw_moment[part][k],
                ]
    if best and best[0] is not None:
        metrics.max_ay, metrics.limit_yaw_moment = best[0][2], best[0][3]
    if len(best) > 1 and best[1] is not None:
        metrics.max_ay_right, metrics.limit_yaw_moment_right = -best[1][2], best[1][3]
