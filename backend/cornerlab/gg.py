"""g-g and g-g-V envelopes: the (a_t, ay) a car holds in yaw-moment equilibrium, per speed.

For each speed the envelope is built as SPEC §6 asks: the pure drive and pure braking limits at
ay = 0 (the largest |a_t| with a trim at zero lateral acceleration), then a family of yaw moment
diagrams at target tangential accelerations between them, each giving its maximum trimmed ay on
both sides. The maximum trimmed ay of a level is found exactly as `cornerlab.ymd` defines it (the
largest ay on the N = 0 line of a beta x steer grid), on a grid that is refined around the limit:
a coarse grid locates the limit, a fine window around it gives the value. Every envelope records
the grid of each level, so the same YMD reproduces the same number.

Each envelope point reports what limited it: the tyres (with the axle nearer saturation), the
powertrain or the brakes (where relaxing them would raise the limit).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.solver import THROTTLE_LIMIT, OperatingPoints, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.trim import trim
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import TrimPoint, ymd_metrics

MAX_LONGITUDINAL_G = 3.5
"""Largest |a_t| searched for the pure longitudinal limits [g]."""
COARSE_BETA_DEG = np.linspace(-18.0, 18.0, 13)
"""Coarse body-slip axis [deg]: wide enough for the trim points of drifting limits."""
COARSE_STEER_COUNT = 15
"""Coarse steer values, spaced quadratically: dense near zero, where the trims of the levels
next to the longitudinal limits (small ay) lie."""
FINE_COUNT = 9
"""Steer values of a fine window (one coarse step either side of the coarse limit)."""
FINE_BETA_SHARE = 1.0 / 6.0
FINE_BETA_COUNT = 13
"""A fine window spans 1/6 of the coarse beta half-width either side of the coarse trim point:
+-3 deg in 0.5 deg steps on the full coarse grid."""
ZOOM = 3.0
ZOOM_PASSES = 2
"""Grids ZOOM times smaller, up to ZOOM_PASSES times, where a coarse grid holds no trim."""
MIN_SHRINK = 0.1
"""Smallest scale of the coarse grid next to a longitudinal limit."""
MAX_RECENTRE = 1
"""Times a fine window is moved when its limit lies on its edge."""
MIRROR_TOLERANCE = 0.01
"""Left and right limits of a level further apart than this share get a mirrored second start."""
CANDIDATE_COMMAND = 0.8
"""|u| at an envelope point from which the powertrain or the brakes may be what limits it; the
point is interpolated between grid points, so u there sits below 1 even when the points beyond
it fail with THROTTLE_LIMIT."""
RELAX = 10.0
RELAX_GAIN = 0.005
"""A limit is the command's when RELAX times the power and torque (or brake torque) raise the
maximum trimmed ay on the same grid by more than RELAX_GAIN."""
SATURATION_STEP = 0.02
"""Relative slip increase used for the axle saturation measure."""


# -- axle saturation ------------------------------------------------------------------------------
def axle_saturation(vehicle: Vehicle, points: OperatingPoints) -> tuple[np.ndarray, np.ndarray]:
    """How close each axle's tyres are to their force peak, 0 (linear) .. 1 (at the peak).

    Per wheel, 1 - d ln|F(s) - F(0)| / d ln s along the wheel's own slip direction (alpha and
    kappa scaled together, load and inclination held): a tyre in its linear range grows its force
    in proportion to its slip (0), a tyre at its peak no longer grows it (1), past the peak the
    measure exceeds 1. Each axle averages its two wheels weighted by their slip force.

    Returns
    -------
    (front, rear) arrays of the points' shape [-].
    """
    fz = points.fz
    alpha = np.nan_to_num(points.alpha)
    kappa = np.nan_to_num(points.kappa)
    gamma = np.nan_to_num(points.gamma)
    speed = np.broadcast_to(points.speed[..., None], fz.shape)
    load = np.nan_to_num(fz)
    mirror = np.array([1.0, -1.0])
    out = []
    for axle, model in enumerate((vehicle.tyres.front, vehicle.tyres.rear)):
        cols = slice(2 * axle, 2 * axle + 2)

        def force(scale: float, cols: slice = cols, model: Any = model) -> np.ndarray:
            f = model.forces(
                load[..., cols],
                scale * kappa[..., cols],
                scale * alpha[..., cols] * mirror,
                gamma[..., cols] * mirror,
                speed=speed[..., cols],
                side="left",
                moments=False,
            )
            return np.stack([f.fx, f.fy], axis=-1)

        f_zero = force(0.0)
        slip_force = np.linalg.norm(force(1.0) - f_zero, axis=-1)
        more = np.linalg.norm(force(1.0 + SATURATION_STEP) - f_zero, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            growth = np.log(more / slip_force) / np.log1p(SATURATION_STEP)
            sat = np.where(slip_force > 0, 1.0 - growth, 0.0)
            weight = np.sum(slip_force, axis=-1)
            value = np.where(weight > 0, np.sum(sat * slip_force, axis=-1) / weight, 0.0)
        out.append(np.where(np.isfinite(fz[..., 0]), value, np.nan))
    return out[0], out[1]


def limiting_axle(front: ArrayLike, rear: ArrayLike) -> list[str | None]:
    """ "front" or "rear": the axle nearer saturation (None where undefined)."""
    f = np.atleast_1d(np.asarray(front, dtype=float))
    r = np.atleast_1d(np.asarray(rear, dtype=float))
    return [
        None if not (np.isfinite(a) and np.isfinite(b)) else ("front" if a >= b else "rear")
        for a, b in zip(f, r, strict=True)
    ]


# -- pure longitudinal limits ---------------------------------------------------------------------
@dataclass(frozen=True)
class LongitudinalLimit:
    """The largest |a_t| held with a trim at ay = 0, per speed."""

    tangential_accel: np.ndarray
    """Limit a_t [m/s^2] (drive: the largest, braking: the most negative; NaN if none)."""
    limit: list[str | None]
    """"tyres", "powertrain" or "brakes"."""
    axle: list[str | None]
    """Axle nearer saturation at the limit."""
    saturation_front: np.ndarray
    saturation_rear: np.ndarray
    throttle: np.ndarray
    """Command u at the limit [-]."""
    beta: np.ndarray
    """Body slip at the limit [rad]."""
    steer: np.ndarray
    """Steer at the limit [rad]."""


SEARCH_CANDIDATES = 16
SEARCH_PASSES = 3
"""A tyre-limited longitudinal limit is bracketed by SEARCH_PASSES passes of SEARCH_CANDIDATES
a_t values each over [0, MAX_LONGITUDINAL_G], one batched solve per pass (3.5 g / 16^3, 1e-3 g);
a solve costs about the same for 3 points as for 50, most of it spent on the failing ones."""


def longitudinal_limits(
    vehicle: Vehicle | VehicleModel, speed: ArrayLike
) -> tuple[LongitudinalLimit, LongitudinalLimit]:
    """Pure drive and pure braking limits at ay = 0 (trimmed, N = 0), per speed [m/s].

    Full command first: where u = +1 (or -1) has an equilibrium, its a_t is the powertrain's
    (brakes') limit. Elsewhere the limit is the tyres': the largest a_t with an equilibrium,
    bracketed to about 1e-3 g from the coasting a_t (u = 0) outward. Above its top speed a car's
    drive limit is negative (the least deceleration it can hold). The search runs on the
    straight-line point (beta = 0,
    steer = 0), the trim at ay = 0 of a left-right symmetric car; the limit is then trimmed at
    ay = 0 so an asymmetric car is held with N = 0 too.

    Returns
    -------
    (drive, braking) limits.
    """
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    v = np.atleast_1d(np.asarray(speed, dtype=float))
    n = v.size
    sign = np.array([1.0, -1.0])[:, None]
    speeds = np.broadcast_to(v, (2, n))
    full = solve_points(model, speeds, 0.0, 0.0, throttle=sign)
    by_command = full.converged
    # Searches start from coasting (u = 0): above its top speed a car cannot hold a_t = 0, and
    # its feasible a_t lie between full braking and a negative "drive" limit.
    coast = solve_points(model, v, 0.0, 0.0, throttle=0.0)
    start = np.broadcast_to(np.where(coast.converged, coast.tangential_accel, 0.0), (2, n))
    lo = np.zeros((2, n))
    hi = np.full((2, n), MAX_LONGITUDINAL_G * GRAVITY) + np.abs(start)
    fail_status = np.full((2, n), THROTTLE_LIMIT)
    search = ~by_command
    if np.any(search):
        frac = np.linspace(0.0, 1.0, SEARCH_CANDIDATES + 1)[1:]
        sl, sh = lo[search], hi[search]
        sv, ss = speeds[search], np.broadcast_to(sign, (2, n))[search]
        base = start[search]
        status = np.full(sl.size, -1)
        for _ in range(SEARCH_PASSES):
            cand = sl[:, None] + (sh - sl)[:, None] * frac[None, :]
            pts = solve_points(
                model, sv[:, None], 0.0, 0.0, tangential_accel=base[:, None] + ss[:, None] * cand
            )
            ok = pts.converged
            first_fail = np.where(np.any(~ok, axis=1), np.argmax(~ok, axis=1), frac.size)
            rows = np.arange(sl.size)
            failed = first_fail < frac.size
            k_fail = np.minimum(first_fail, frac.size - 1)
            status = np.where(failed, pts.status[rows, k_fail], status)
            new_lo = np.where(first_fail > 0, cand[rows, np.maximum(first_fail - 1, 0)], sl)
            sh = np.where(failed, cand[rows, k_fail], sh)
            sl = new_lo
        lo[search] = sl
        fail_status[search] = status
    limit_at = np.where(by_command, full.tangential_accel, start + sign * lo)
    res = trim(model, speeds, 0.0, tangential_accel=limit_at)
    found = res.converged & (by_command | (lo > 0) | coast.converged[None, :])
    pts = res.points
    sat_f, sat_r = axle_saturation(model.vehicle, pts)
    out = []
    for side, command in enumerate(("powertrain", "brakes")):
        limit: list[str | None] = [
            None if not f else (command if s == THROTTLE_LIMIT else "tyres")
            for f, s in zip(found[side], fail_status[side], strict=True)
        ]
        axle = limiting_axle(sat_f[side], sat_r[side])
        axle = [a if lim == "tyres" else None for a, lim in zip(axle, limit, strict=True)]
        out.append(
            LongitudinalLimit(
                tangential_accel=np.where(found[side], limit_at[side], np.nan),
                limit=limit,
                axle=axle,
                saturation_front=sat_f[side],
                saturation_rear=sat_r[side],
                throttle=pts.throttle[side],
                beta=res.beta[side],
                steer=res.steer[side],
            )
        )
    return out[0], out[1]


def _spacing(count: int) -> np.ndarray:
    """Fractions 0 < f < 1 of a half range: half linear, half sine (denser toward 1)."""
    x = np.arange(1, count + 1) / (count + 1)
    return 0.5 * x + 0.5 * np.sin(0.5 * np.pi * x)


def tangential_levels(braking: float, drive: float, count: int) -> np.ndarray:
    """`count` target a_t levels strictly between the braking and drive limits [m/s^2].

    Zero is a level whenever it lies inside (the pure-lateral point); the others are spread on
    either side in proportion to the range, denser toward the limits (sine spacing) where the
    envelope turns fastest, but not so close to them that the tyres have no lateral force left.
    """
    if not (np.isfinite(braking) and np.isfinite(drive)) or drive <= braking or count < 1:
        return np.array([])
    centre = 0.0 if braking < 0.0 < drive else 0.5 * (braking + drive)
    rest = count - 1
    share = (centre - braking) / (drive - braking)
    n_brake = min(rest, max(1 if rest >= 2 else 0, round(rest * share)))
    if rest >= 2:
        n_brake = min(n_brake, rest - 1)
    n_drive = rest - n_brake
    brake = centre + (braking - centre) * _spacing(n_brake)[::-1]
    drive_side = centre + (drive - centre) * _spacing(n_drive)
    return np.concatenate([brake, [centre], drive_side])


# -- lateral limits per level ---------------------------------------------------------------------
@dataclass
class LevelLimit:
    """Maximum trimmed ay of one tangential level on one side, and the grid that gave it."""

    speed: float
    tangential_accel: float
    side: str
    """"left" (ay > 0) or "right" (ay < 0)."""
    beta_axis: np.ndarray
    """Grid body-slip axis [rad]."""
    steer_axis: np.ndarray
    """Grid steer axis [rad]."""
    slot: tuple[int, int] = (-1, -1)
    """(speed index, level index) of the level."""
    trim: TrimPoint | None = None
    points: OperatingPoints | None = None
    """The grid's solved points (beta, steer)."""

    @property
    def lateral_accel(self) -> float:
        return np.nan if self.trim is None else self.trim.lateral_accel

    def other(self, side: str, beta_axis: np.ndarray, steer_axis: np.ndarray) -> LevelLimit:
        """Another grid for the same level."""
        return LevelLimit(self.speed, self.tangential_accel, side, beta_axis, steer_axis, self.slot)


def _slice(points: OperatingPoints, index: tuple) -> OperatingPoints:
    return OperatingPoints(**{k: getattr(points, k)[index] for k in points.__dataclass_fields__})


def _best_trim(
    beta: np.ndarray,
    steer: np.ndarray,
    points: OperatingPoints,
    vehicle: Vehicle,
    speed: float,
    side: str,
) -> TrimPoint | None:
    """The trim point of the YMD's maximum trimmed ay on one side (as `ymd_metrics` finds it)."""
    metrics = ymd_metrics(beta, steer, points, vehicle, speed)
    value = metrics.max_trim_ay if side == "left" else metrics.max_trim_ay_right
    if not np.isfinite(value):
        return None
    return next(t for t in metrics.trim_line if t.lateral_accel == value)


def _window(centre: float, half: float, count: int) -> np.ndarray:
    return np.linspace(centre - half, centre + half, count)


def _fine_window(limit: LevelLimit) -> LevelLimit:
    """A fine grid around a level's trim point: one grid step of steer and FINE_BETA_SHARE of
    the beta axis' half-width either side."""
    assert limit.trim is not None
    steer = limit.steer_axis
    j = int(np.argmin(np.abs(steer - limit.trim.steer)))
    step = float(np.max(np.diff(steer)[max(j - 1, 0) : j + 1]))
    half_beta = FINE_BETA_SHARE * 0.5 * float(limit.beta_axis[-1] - limit.beta_axis[0])
    return limit.other(
        limit.side,
        _window(limit.trim.beta, half_beta, FINE_BETA_COUNT),
        _window(limit.trim.steer, step, FINE_COUNT),
    )


def _solve_windows(model: VehicleModel, windows: list[LevelLimit]) -> None:
    """Solve every window's beta x steer grid in one batched call."""
    if not windows:
        return
    beta = np.stack([w.beta_axis for w in windows])[:, :, None]
    steer = np.stack([w.steer_axis for w in windows])[:, None, :]
    speed = np.array([w.speed for w in windows])[:, None, None]
    accel = np.array([w.tangential_accel for w in windows])[:, None, None]
    pts = solve_points(model, speed, beta, steer, tangential_accel=accel)
    for k, w in enumerate(windows):
        w.points = _slice(pts, (k,))


def points_per_level() -> int:
    """Operating points one tangential level typically solves: the coarse grid and both fine
    windows (zooms, recentring and mirrored starts are the exception; they add up to 2.5x)."""
    return int(COARSE_BETA_DEG.size * COARSE_STEER_COUNT + 2 * FINE_BETA_COUNT * FINE_COUNT)


def coarse_steer_axis(vehicle: Vehicle, speed: float) -> np.ndarray:
    """Coarse steer axis [rad]: the kinematic steer of 2.5 g plus 10 deg of slip either side."""
    half = np.degrees(np.arctan(vehicle.wheelbase * 2.5 * GRAVITY / speed**2)) + 10.0
    half = float(np.clip(half, 6.0, 40.0))
    x = np.linspace(-1.0, 1.0, COARSE_STEER_COUNT)
    return np.radians(half * np.sign(x) * x**2)


def lateral_limits(
    model: VehicleModel,
    speeds: np.ndarray,
    levels: list[np.ndarray],
    braking_limit: np.ndarray,
    drive_limit: np.ndarray,
    *,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> list[list[tuple[LevelLimit, LevelLimit]]]:
    """Maximum trimmed ay, left and right, of every level at every speed.

    Parameters
    ----------
    model : The prepared vehicle.
    speeds : Speeds (n,) [m/s].
    levels : Tangential levels per speed [m/s^2].
    braking_limit, drive_limit : Pure longitudinal limits per speed [m/s^2].
    """
    vehicle = model.vehicle
    out: list[list[tuple[LevelLimit, LevelLimit]]] = []
    for k, v in enumerate(speeds):
        check_cancelled(cancelled)
        row: list[tuple[LevelLimit, LevelLimit]] = []
        lv = levels[k]
        if not lv.size:
            out.append(row)
            continue
        # Near a longitudinal limit the tyres have little lateral force left, and the trims
        # shrink toward beta = steer = 0: scale the coarse grid by the friction-ellipse share.
        a_lim = np.where(lv < 0, braking_limit[k], drive_limit[k])
        shrink = np.sqrt(np.clip(1.0 - (lv / a_lim) ** 2, MIN_SHRINK**2, 1.0))
        steer_c = coarse_steer_axis(vehicle, float(v))[None, :] * shrink[:, None]
        beta_c = np.radians(COARSE_BETA_DEG)[None, :] * shrink[:, None]
        pts = solve_points(
            model,
            float(v),
            beta_c[:, :, None],
            steer_c[:, None, :],
            tangential_accel=lv[:, None, None],
        )
        for n, at in enumerate(lv):
            grid = _slice(pts, (n,))
            sides = [
                LevelLimit(float(v), float(at), side, beta_c[n], steer_c[n], (k, n), points=grid)
                for side in ("left", "right")
            ]
            for lim in sides:
                lim.trim = _best_trim(
                    lim.beta_axis, lim.steer_axis, grid, vehicle, float(v), lim.side
                )
            row.append((sides[0], sides[1]))
        out.append(row)
        if progress is not None:
            progress(0.1 + 0.3 * (k + 1) / len(speeds))

    # Zoom: where the coarse grid holds no trim on a side, the feasible region is a thin band
    # around beta = steer = 0 (one axle nearly saturated longitudinally); look again on grids
    # ZOOM times smaller.
    for _ in range(ZOOM_PASSES):
        check_cancelled(cancelled)
        missing = [
            pair for row in out for pair in row if pair[0].trim is None or pair[1].trim is None
        ]
        if not missing:
            break
        zoomed = [
            p[0].other("left", p[0].beta_axis / ZOOM, p[0].steer_axis / ZOOM) for p in missing
        ]
        _solve_windows(model, zoomed)
        for pair, z in zip(missing, zoomed, strict=True):
            assert z.points is not None
            for lim in pair:
                if lim.trim is None:
                    trim_point = _best_trim(
                        z.beta_axis, z.steer_axis, z.points, vehicle, z.speed, lim.side
                    )
                    if trim_point is not None:
                        lim.beta_axis, lim.steer_axis, lim.points = (
                            z.beta_axis,
                            z.steer_axis,
                            z.points,
                        )
                        lim.trim = trim_point
    windows = [
        _fine_window(lim) for row in out for pair in row for lim in pair if lim.trim is not None
    ]
    if progress is not None:
        progress(0.5)

    _improve(model, out, windows, MAX_RECENTRE, cancelled)
    if progress is not None:
        progress(0.8)
    # A window the solver's scattered non-converged points kept low gets a second start: the
    # mirror image of the other side's window (the same place for a symmetric car).
    mirrored = []
    for row in out:
        for left, right in row:
            a, b = abs(left.lateral_accel), abs(right.lateral_accel)
            if np.isfinite(a) and not (np.isfinite(b) and b >= a * (1 - MIRROR_TOLERANCE)):
                strong, weak = left, right
            elif np.isfinite(b) and not (np.isfinite(a) and a >= b * (1 - MIRROR_TOLERANCE)):
                strong, weak = right, left
            else:
                continue
            mirrored.append(
                strong.other(weak.side, -strong.beta_axis[::-1], -strong.steer_axis[::-1])
            )
    _improve(model, out, mirrored, 0, cancelled)
    return out


def _improve(
    model: VehicleModel,
    out: list[list[tuple[LevelLimit, LevelLimit]]],
    windows: list[LevelLimit],
    recentre: int,
    cancelled: Cancelled | None,
) -> None:
    """Solve candidate windows; a window replaces its level's side when it finds a trim at least
    as high, and moves (up to `recentre` times) when its limit sits on its steer edge."""
    pending = windows
    for attempt in range(recentre + 1):
        if not pending:
            break
        check_cancelled(cancelled)
        _solve_windows(model, pending)
        moved: list[LevelLimit] = []
        for w in pending:
            assert w.points is not None
            w.trim = _best_trim(w.beta_axis, w.steer_axis, w.points, model.vehicle, w.speed, w.side)
            k, n = w.slot
            pair = out[k][n]
            current = pair[0] if w.side == "left" else pair[1]
            if w.trim is None or abs(w.trim.lateral_accel) < abs(current.lateral_accel):
                continue
            out[k][n] = (w, pair[1]) if w.side == "left" else (pair[0], w)
            j = int(np.argmin(np.abs(w.steer_axis - w.trim.steer)))
            if attempt < recentre and j in (0, w.steer_axis.size - 1):
                half = 0.5 * (w.steer_axis[-1] - w.steer_axis[0])
                half_beta = 0.5 * (w.beta_axis[-1] - w.beta_axis[0])
                moved.append(
                    w.other(
                        w.side,
                        _window(w.trim.beta, half_beta, FINE_BETA_COUNT),
                        _window(w.trim.steer, half, FINE_COUNT),
                    )
                )
        pending = moved


def state_at_trim(limit: LevelLimit) -> OperatingPoints | None:
    """The grid state at a level's trim point, interpolated in beta as the trim line is."""
    t, pts = limit.trim, limit.points
    if t is None or pts is None:
        return None
    j = int(np.argmin(np.abs(limit.steer_axis - t.steer)))
    b = limit.beta_axis
    i = int(np.clip(np.searchsorted(b, t.beta) - 1, 0, b.size - 2))
    w = float(np.clip((t.beta - b[i]) / (b[i + 1] - b[i]), 0.0, 1.0))
    values: dict[str, Any] = {}
    for k in pts.__dataclass_fields__:
        a = getattr(pts, k)
        values[k] = (1 - w) * a[i, j] + w * a[i + 1, j] if a.dtype.kind == "f" else a[i, j]
    return OperatingPoints(**values)


# -- envelopes ------------------------------------------------------------------------------------
@dataclass
class Envelope:
    """One speed's g-g envelope as a closed loop: pure braking, the left side from braking to
    drive, pure drive, the right side back to braking."""

    speed: float
    """CG speed V [m/s]."""
    tangential_accel: np.ndarray
    """a_t of each envelope point [m/s^2]."""
    lateral_accel: np.ndarray
    """ay = V r of each envelope point [m/s^2]."""
    side: list[str]
    """"braking", "left", "drive" or "right"."""
    limit: list[str | None]
    """"tyres", "powertrain" or "brakes" (None where the level has no trim)."""
    axle: list[str | None]
    """Axle nearer saturation where the tyres limit."""
    saturation_front: np.ndarray
    saturation_rear: np.ndarray
    throttle: np.ndarray
    beta: np.ndarray
    """Body slip at the envelope point [rad]."""
    steer: np.ndarray
    """Steer at the envelope point [rad]."""
    stability: np.ndarray
    """dN/d(beta) at the envelope point [N m/rad]."""
    drive_limit: float
    """Pure drive limit at ay = 0 [m/s^2] (NaN if none)."""
    braking_limit: float
    """Pure braking limit at ay = 0 [m/s^2] (negative; NaN if none)."""
    levels: np.ndarray
    """The tangential levels [m/s^2]."""
    level_limits: list[tuple[LevelLimit, LevelLimit]] = field(default_factory=list)

    def level_index(self, tangential_accel: float) -> int | None:
        hits = np.flatnonzero(self.levels == tangential_accel)
        return int(hits[0]) if hits.size else None


def _relaxed(vehicle: Vehicle, command: str) -> Vehicle:
    """The vehicle with RELAX times the powertrain's power and torque, or the brakes' torque."""
    if command == "powertrain":
        p = vehicle.powertrain
        return dataclasses.replace(
            vehicle,
            powertrain=dataclasses.replace(
                p, max_power=RELAX * p.max_power, max_wheel_torque=RELAX * p.max_wheel_torque
            ),
        )
    b = vehicle.brakes
    return dataclasses.replace(
        vehicle, brakes=dataclasses.replace(b, max_torque=RELAX * b.max_torque)
    )


def command_limited(
    vehicle: Vehicle, limits: list[LevelLimit], throttle: list[float]
) -> list[bool]:
    """Whether the powertrain (u > 0) or the brakes (u < 0) limit each level's trimmed ay.

    A limit is the command's when relaxing it raises the maximum trimmed ay on the same grid
    by more than RELAX_GAIN; only points with |u| >= CANDIDATE_COMMAND are tried (the others
    have command to spare).
    """
    out = [False] * len(limits)
    for command, sign in (("powertrain", 1.0), ("brakes", -1.0)):
        picked = [
            m
            for m, (lim, u) in enumerate(zip(limits, throttle, strict=True))
            if lim.trim is not None and sign * u >= CANDIDATE_COMMAND
        ]
        if not picked:
            continue
        relaxed = VehicleModel(_relaxed(vehicle, command))
        grids = [
            limits[m].other(limits[m].side, limits[m].beta_axis, limits[m].steer_axis)
            for m in picked
        ]
        _solve_windows(relaxed, grids)
        for m, grid in zip(picked, grids, strict=True):
            assert grid.points is not None
            t = _best_trim(
                grid.beta_axis, grid.steer_axis, grid.points, relaxed.vehicle, grid.speed, grid.side
            )
            if t is not None and abs(t.lateral_accel) > (1 + RELAX_GAIN) * abs(
                limits[m].lateral_accel
            ):
                out[m] = True
    return out


def gg_envelopes(
    vehicle: Vehicle,
    speed: ArrayLike,
    *,
    ax_levels: int = 9,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> list[Envelope]:
    """g-g envelopes at each speed [m/s] with `ax_levels` tangential levels (zero included)."""
    speeds = np.atleast_1d(np.asarray(speed, dtype=float))
    if speeds.ndim != 1 or np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ValueError("speed must be finite and > 0 m/s")
    if ax_levels < 1:
        raise ValueError("ax_levels must be >= 1")
    model = VehicleModel(vehicle)
    check_cancelled(cancelled)
    drive, braking = longitudinal_limits(model, speeds)
    if progress is not None:
        progress(0.1)
    levels = [
        tangential_levels(float(b), float(d), ax_levels)
        for b, d in zip(braking.tangential_accel, drive.tangential_accel, strict=True)
    ]
    lateral = lateral_limits(
        model,
        speeds,
        levels,
        braking.tangential_accel,
        drive.tangential_accel,
        progress=progress,
        cancelled=cancelled,
    )

    envelopes = []
    for k, v in enumerate(speeds):
        pts_at: list[OperatingPoints | None] = []
        rows: list[tuple[str, float, float, LevelLimit | None]] = []
        rows.append(("braking", float(braking.tangential_accel[k]), 0.0, None))
        for pair in lateral[k]:
            rows.append(("left", pair[0].tangential_accel, pair[0].lateral_accel, pair[0]))
        rows.append(("drive", float(drive.tangential_accel[k]), 0.0, None))
        for pair in reversed(lateral[k]):
            rows.append(("right", pair[1].tangential_accel, pair[1].lateral_accel, pair[1]))
        n = len(rows)
        sat_f = np.full(n, np.nan)
        sat_r = np.full(n, np.nan)
        throttle = np.full(n, np.nan)
        beta = np.full(n, np.nan)
        steer = np.full(n, np.nan)
        stability = np.full(n, np.nan)
        limit: list[str | None] = []
        for m, (side, _, _, lev) in enumerate(rows):
            if lev is None:
                lim = drive if side == "drive" else braking
                sat_f[m], sat_r[m] = lim.saturation_front[k], lim.saturation_rear[k]
                throttle[m], beta[m], steer[m] = lim.throttle[k], lim.beta[k], lim.steer[k]
                limit.append(lim.limit[k])
                pts_at.append(None)
                continue
            state = state_at_trim(lev)
            pts_at.append(state)
            if state is None or lev.trim is None:
                limit.append(None)
                continue
            throttle[m] = float(state.throttle)
            beta[m], steer[m], stability[m] = lev.trim.beta, lev.trim.steer, lev.trim.stability
            limit.append("tyres")
        lateral_rows = [(m, r[3]) for m, r in enumerate(rows) if r[3] is not None]
        by_command = command_limited(
            vehicle, [lev for _, lev in lateral_rows], [float(throttle[m]) for m, _ in lateral_rows]
        )
        for (m, _), hit in zip(lateral_rows, by_command, strict=True):
            if hit:
                limit[m] = "powertrain" if throttle[m] > 0 else "brakes"
        states = [p for p in pts_at if p is not None]
        if states:
            stacked = OperatingPoints(
                **{
                    f: np.stack([np.asarray(getattr(p, f)) for p in states])
                    for f in OperatingPoints.__dataclass_fields__
                }
            )
            f_sat, r_sat = axle_saturation(vehicle, stacked)
            where = [m for m, p in enumerate(pts_at) if p is not None]
            sat_f[where], sat_r[where] = f_sat, r_sat
        axle = limiting_axle(sat_f, sat_r)
        axle = [a if lim == "tyres" else None for a, lim in zip(axle, limit, strict=True)]
        envelopes.append(
            Envelope(
                speed=float(v),
                tangential_accel=np.array([r[1] for r in rows]),
                lateral_accel=np.array([r[2] for r in rows]),
                side=[r[0] for r in rows],
                limit=limit,
                axle=axle,
                saturation_front=sat_f,
                saturation_rear=sat_r,
                throttle=throttle,
                beta=beta,
                steer=steer,
                stability=stability,
                drive_limit=float(drive.tangential_accel[k]),
                braking_limit=float(braking.tangential_accel[k]),
                levels=levels[k],
                level_limits=lateral[k],
            )
        )
    if progress is not None:
        progress(1.0)
    return envelopes
