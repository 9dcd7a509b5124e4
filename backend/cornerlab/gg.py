"""g-g and g-g-V envelopes: the (a_t, ay) a car holds in yaw-moment equilibrium, per speed.

For each speed the envelope is built as SPEC §6 asks: the pure drive and pure braking limits at
ay = 0 (the largest |a_t| with a trim at zero lateral acceleration), then a family of yaw moment
diagrams at target tangential accelerations between them, each giving its maximum trimmed ay on
both sides. The maximum trimmed ay of a level is found exactly as `cornerlab.ymd` defines it (the
largest ay on the N = 0 line of a beta x steer grid), on a grid that is refined around the limit:
a coarse grid locates the limit, a fine window around it gives the value. Every envelope records
the grid of each level, so the same YMD reproduces the same number.

Each envelope point reports what limited it: the tyres (with the axle nearer saturation), the
powertrain or the brakes (where relaxing them would raise the limit), or the steering lock (at
walking pace a trim needs the steer of its tight circle). Every grid stays within the lock, and
all speeds' and levels' grids of one shape are solved in one batch. An envelope where no trim
holds the speed (above the top speed, beyond the tyre data's range) is answered with a `status`
and a `reason`; `top_speed` gives the speed where the drive limit at ay = 0 falls to zero.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cornerlab import records
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.solver import STATUS_NAMES, THROTTLE_LIMIT, OperatingPoints, solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.trim import TrimResult, trim, trim_tangential
from cornerlab.vehicle import GRAVITY, Vehicle
from cornerlab.ymd import TrimPoint, trim_points, trim_segments, trim_weights

MAX_LONGITUDINAL_G = 3.5
"""Largest |a_t| searched for the pure longitudinal limits [g]."""
COARSE_BETA_DEG = np.linspace(-18.0, 18.0, 13)
"""Coarse body-slip axis [deg]: wide enough for the trim points of drifting limits (widened at
low speed to the kinematic body slip of the coarse grid's largest steer, see
`coarse_beta_axis`)."""
COARSE_BETA_MARGIN_DEG = 6.0
"""Body slip beyond the kinematic body slip of the largest coarse steer [deg]."""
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
FULL_COMMAND = 0.99
"""... or when the trim already needs |u| >= FULL_COMMAND (the grid points beyond it fail with
the throttle limit; a window around the trim may hold no higher trim even with more power)."""
SATURATION_STEP = 0.02
"""Relative slip increase used for the axle saturation measure."""
STEER_LOCK_DEG = 40.0
"""Largest mean road-wheel angle of any g-g grid [deg]: the steering lock (a steer table's own
range where it is narrower). At walking pace the trims need more steer than that for the tyres'
grip (R = V^2 / ay), and the lock is what limits the lateral acceleration (`steering`)."""
BETA_LIMIT_DEG = 60.0
"""Largest |beta| of any g-g grid [deg]."""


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
    failure: list[str | None] = field(default_factory=list)
    """Where no limit was found: why the straight-line points failed (solver status name)."""
    tyre_warning: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """True where the limit's state uses tyre data beyond their valid range."""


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
    # Straight-line points: no restart has anything to find (solve_points `restarts`). Full
    # drive, full braking and coasting (u = 0, where the searches start: above its top speed a
    # car cannot hold a_t = 0, and its feasible a_t lie between full braking and a negative
    # "drive" limit) in one call.
    commands = np.array([1.0, -1.0, 0.0])[:, None]
    straight = solve_points(
        model, np.broadcast_to(v, (3, n)), 0.0, 0.0, throttle=commands, restarts=False
    )
    full = records.take(straight, slice(0, 2))
    coast = records.take(straight, 2)
    by_command = full.converged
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
                model,
                sv[:, None],
                0.0,
                0.0,
                tangential_accel=base[:, None] + ss[:, None] * cand,
                restarts=False,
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
    res = trim(model, speeds, 0.0, tangential_accel=limit_at, search=False)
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
        failure = [
            None if f else STATUS_NAMES.get(int(st), "no_trim")
            for f, st in zip(
                found[side],
                np.where(by_command[side], res.point_status[side], fail_status[side]),
                strict=True,
            )
        ]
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
                failure=failure,
                tyre_warning=np.asarray(pts.tyre_warning[side], dtype=bool) & found[side],
            )
        )
    return out[0], out[1]


TOP_SPEED_RANGE = (1.0, 150.0)
"""Speeds searched for the top speed [m/s]."""
TOP_SPEED_PASSES = 4
"""Bracketing passes of SEARCH_CANDIDATES speeds each: 150 m/s / 16^4, 2 mm/s, then a linear
interpolation of a_t between the bracket's ends."""


def _power_balance_speed(vehicle: Vehicle) -> float:
    """First estimate of the top speed [m/s]: P = (D + f_r (m g + L)) V with drag and downforce
    from the aero coefficients (the real balance adds tyre slip and the tyres' own My)."""
    a = vehicle.aero
    q = 0.5 * a.air_density
    f_r = vehicle.tyres.rolling_resistance_coefficient
    weight = vehicle.mass.total * GRAVITY
    roots = np.roots(
        [
            q * (a.drag_area + f_r * a.downforce_area),
            0.0,
            f_r * weight,
            -vehicle.powertrain.max_power,
        ]
    )
    real = roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0)].real
    return float(real[0]) if real.size else np.nan


def top_speed(vehicle: Vehicle | VehicleModel) -> float:
    """The car's top speed [m/s]: where the drive limit at ay = 0 falls to zero, the power (or
    torque) at full throttle against drag and rolling resistance.

    Found on the straight-line point at full throttle (a_t > 0 below, < 0 above), bracketed in
    batched passes around the power-balance estimate (the whole TOP_SPEED_RANGE where that does
    not bracket it); NaN where full throttle still accelerates the car at the top of the range
    (no drag). Speeds where full throttle has no equilibrium (the driven wheels spin up:
    traction-limited) count as below it.
    """
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    estimate = _power_balance_speed(model.vehicle)
    ranges = [TOP_SPEED_RANGE]
    if np.isfinite(estimate):
        ranges.insert(
            0, (max(0.6 * estimate, TOP_SPEED_RANGE[0]), min(1.4 * estimate, TOP_SPEED_RANGE[1]))
        )
    for lo, hi in ranges:
        a_lo = a_hi = np.nan
        bracketed = True
        for _ in range(TOP_SPEED_PASSES):
            candidates = np.linspace(lo, hi, SEARCH_CANDIDATES + 1)
            pts = solve_points(model, candidates, 0.0, 0.0, throttle=1.0, restarts=False)
            slowing = pts.converged & (pts.tangential_accel <= 0.0)
            if not np.any(slowing) or slowing[0]:
                bracketed = False
                break
            k = int(np.argmax(slowing))
            lo, hi = float(candidates[k - 1]), float(candidates[k])
            a_lo = float(pts.tangential_accel[k - 1]) if pts.converged[k - 1] else np.nan
            a_hi = float(pts.tangential_accel[k])
        if not bracketed:
            continue
        if np.isfinite(a_lo) and a_lo > 0.0:
            return float(lo + (hi - lo) * a_lo / (a_lo - a_hi))
        return float(hi)
    return np.nan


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


def kinematic_beta(vehicle: Vehicle, steer: np.ndarray) -> np.ndarray:
    """Kinematic body slip of a steer angle, atan(b tan(delta) / L) [rad]: the CG velocity of a
    car rolling without slip on the circle its steer sets."""
    return np.arctan(vehicle.cg_to_rear_axle * np.tan(steer) / vehicle.wheelbase)


def _best_trims(
    beta: np.ndarray, steer: np.ndarray, points: OperatingPoints
) -> tuple[TrimPoint | None, TrimPoint | None]:
    """The trim points of the YMD's maximum trimmed ay, left (largest ay > 0) and right (most
    negative ay), on the beta x steer axes [rad] solved as `points` (nb, ns).

    The same crossings, arithmetic and choice as `ymd.ymd_metrics` (the first of equal values
    in the trim line's order), with only the two chosen trims built as TrimPoints."""
    n, ay = points.yaw_moment, points.lateral_accel
    segments = trim_segments(n)
    i, j, w = trim_weights(n, segments)
    t_ay = (1 - w) * ay[i, j] + w * ay[i + 1, j]
    left, right = t_ay > 0, t_ay < 0
    chosen = [
        int(np.argmax(np.where(left, t_ay, -np.inf))) if np.any(left) else None,
        int(np.argmin(np.where(right, t_ay, np.inf))) if np.any(right) else None,
    ]
    picked = [k for k in chosen if k is not None]
    built = iter(trim_points(beta, steer, ay, n, segments[picked]))
    best_left, best_right = (None if k is None else next(built) for k in chosen)
    return best_left, best_right


def _best_trim(grid: LevelLimit, points: OperatingPoints, side: str) -> TrimPoint | None:
    """The trim point of the YMD's maximum trimmed ay on one side (as `ymd_metrics` finds it),
    on the axes of `grid` solved as `points`."""
    left, right = _best_trims(grid.beta_axis, grid.steer_axis, points)
    return left if side == "left" else right


def steer_lock(model: VehicleModel) -> float:
    """Largest mean road-wheel angle the g-g grids reach [rad]: STEER_LOCK_DEG, or the front
    steer table's range where that is narrower (the table is not extrapolated)."""
    lock = float(np.radians(STEER_LOCK_DEG))
    if model.steer_table is not None:
        lo, hi = float(model.mean_steer_axis[0]), float(model.mean_steer_axis[-1])
        lock = min(lock, -lo, hi) * (1.0 - 1e-9)
    return lock


def _window(centre: float, half: float, count: int, limit: float) -> np.ndarray:
    """`count` values over centre +- half, kept within +-limit."""
    lo, hi = max(centre - half, -limit), min(centre + half, limit)
    return np.linspace(lo, hi, count) if hi > lo else np.full(count, np.clip(centre, -limit, limit))


def _fine_window(limit: LevelLimit, lock: float) -> LevelLimit:
    """A fine grid around a level's trim point: one grid step of steer and FINE_BETA_SHARE of
    the beta axis' half-width either side (within the steering lock)."""
    assert limit.trim is not None
    steer = limit.steer_axis
    j = int(np.argmin(np.abs(steer - limit.trim.steer)))
    step = float(np.max(np.diff(steer)[max(j - 1, 0) : j + 1]))
    half_beta = FINE_BETA_SHARE * 0.5 * float(limit.beta_axis[-1] - limit.beta_axis[0])
    return limit.other(
        limit.side,
        _window(limit.trim.beta, half_beta, FINE_BETA_COUNT, np.radians(BETA_LIMIT_DEG)),
        _window(limit.trim.steer, step, FINE_COUNT, lock),
    )


def _solve_windows(model: VehicleModel, windows: list[LevelLimit]) -> None:
    """Solve the windows' beta x steer grids in one batched call (all speeds, levels and grid
    shapes together: one call's fixed cost)."""
    if not windows:
        return
    sizes = [(w.beta_axis.size, w.steer_axis.size) for w in windows]
    beta, steer, speed, accel = (
        np.concatenate(parts)
        for parts in zip(
            *(
                (
                    np.repeat(w.beta_axis, n),
                    np.tile(w.steer_axis, m),
                    np.full(m * n, w.speed),
                    np.full(m * n, w.tangential_accel),
                )
                for w, (m, n) in zip(windows, sizes, strict=True)
            ),
            strict=True,
        )
    )
    pts = solve_points(model, speed, beta, steer, tangential_accel=accel)
    start = 0
    for w, (m, n) in zip(windows, sizes, strict=True):
        w.points = records.reshape(records.take(pts, slice(start, start + m * n)), (m, n))
        start += m * n


def points_per_level() -> int:
    """Operating points one tangential level typically solves: the coarse grid and both fine
    windows (zooms, recentring and mirrored starts are the exception; they add up to 2.5x)."""
    return int(COARSE_BETA_DEG.size * COARSE_STEER_COUNT + 2 * FINE_BETA_COUNT * FINE_COUNT)


LOW_SPEED_STEER_COUNT = 21
LOW_SPEED_BETA_COUNT = 25
"""Coarse grid where its steer reaches the lock (walking pace): steer spaced evenly over +-lock
(the trims there need large steer), body slip over the widened range in about 2.5 deg: the
equilibria lie in a band a few degrees wide along the kinematic trims, which a 13-point axis
misses."""


def _reaches_lock(vehicle: Vehicle, speed: float, lock: float) -> bool:
    half = np.degrees(np.arctan(vehicle.wheelbase * 2.5 * GRAVITY / speed**2)) + 10.0
    return bool(half >= np.degrees(lock))


def coarse_steer_axis(
    vehicle: Vehicle, speed: float, lock: float = np.radians(STEER_LOCK_DEG)
) -> np.ndarray:
    """Coarse steer axis [rad]: the kinematic steer of 2.5 g plus 10 deg of slip either side,
    at least 6 deg and at most the steering lock `lock` [rad], spaced quadratically; where that
    reaches the lock, LOW_SPEED_STEER_COUNT values evenly over +-lock."""
    if _reaches_lock(vehicle, speed, lock):
        return np.linspace(-lock, lock, LOW_SPEED_STEER_COUNT)
    half = np.degrees(np.arctan(vehicle.wheelbase * 2.5 * GRAVITY / speed**2)) + 10.0
    half = float(np.clip(half, min(6.0, np.degrees(lock)), np.degrees(lock)))
    x = np.linspace(-1.0, 1.0, COARSE_STEER_COUNT)
    return np.radians(half * np.sign(x) * x**2)


def coarse_beta_axis(vehicle: Vehicle, steer_axis: np.ndarray, low_speed: bool) -> np.ndarray:
    """Coarse body-slip axis [rad]: COARSE_BETA_DEG, widened where the steer axis reaches far:
    at low speed a trim sits near the kinematic body slip atan(b tan(delta) / L), 20 deg and more
    at the steering lock, plus COARSE_BETA_MARGIN_DEG; LOW_SPEED_BETA_COUNT values there."""
    kinematic = np.degrees(kinematic_beta(vehicle, np.max(np.abs(steer_axis))))
    half = min(max(float(COARSE_BETA_DEG[-1]), kinematic + COARSE_BETA_MARGIN_DEG), BETA_LIMIT_DEG)
    count = LOW_SPEED_BETA_COUNT if low_speed else COARSE_BETA_DEG.size
    return np.radians(np.linspace(-half, half, count))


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
    lock = steer_lock(model)
    check_cancelled(cancelled)
    # Every speed's and level's coarse grid in one batched solve.
    out: list[list[tuple[LevelLimit, LevelLimit]]] = []
    coarse: list[LevelLimit] = []
    for k, v in enumerate(speeds):
        lv = levels[k]
        # Near a longitudinal limit the tyres have little lateral force left, and the trims
        # shrink toward beta = steer = 0: scale the coarse grid by the friction-ellipse share.
        a_lim = np.where(lv < 0, braking_limit[k], drive_limit[k])
        shrink = np.sqrt(np.clip(1.0 - (lv / a_lim) ** 2, MIN_SHRINK**2, 1.0))
        steer_axis = coarse_steer_axis(vehicle, float(v), lock)
        beta_axis = coarse_beta_axis(vehicle, steer_axis, _reaches_lock(vehicle, float(v), lock))
        for n, at in enumerate(lv):
            coarse.append(
                LevelLimit(
                    float(v),
                    float(at),
                    "left",
                    beta_axis * shrink[n],
                    steer_axis * shrink[n],
                    (k, n),
                )
            )
    _solve_windows(model, coarse)
    out.extend([] for _ in speeds)
    for grid in coarse:
        assert grid.points is not None
        k, _ = grid.slot
        sides = [grid.other(side, grid.beta_axis, grid.steer_axis) for side in ("left", "right")]
        trims = _best_trims(grid.beta_axis, grid.steer_axis, grid.points)
        for lim, best in zip(sides, trims, strict=True):
            lim.points = grid.points
            lim.trim = best
        out[k].append((sides[0], sides[1]))
    if progress is not None:
        progress(0.4)

    # Zoom: where the coarse grid holds no trim on a side, the feasible region is a thin band
    # around beta = steer = 0 (one axle nearly saturated longitudinally); look again on grids
    # ZOOM times smaller.
    # A level zooms from its left side's grid; where that side found no trim in the last zoom,
    # its grid is unchanged and zooming again would solve the same grid to the same result.
    zoomed_from: dict[tuple[int, int], np.ndarray] = {}
    for _ in range(ZOOM_PASSES):
        check_cancelled(cancelled)
        missing = [
            pair
            for row in out
            for pair in row
            if (pair[0].trim is None or pair[1].trim is None)
            and zoomed_from.get(pair[0].slot) is not pair[0].beta_axis
        ]
        if not missing:
            break
        for pair in missing:
            zoomed_from[pair[0].slot] = pair[0].beta_axis
        zoomed = [
            p[0].other("left", p[0].beta_axis / ZOOM, p[0].steer_axis / ZOOM) for p in missing
        ]
        _solve_windows(model, zoomed)
        for pair, z in zip(missing, zoomed, strict=True):
            assert z.points is not None
            for lim in pair:
                if lim.trim is None:
                    trim_point = _best_trim(z, z.points, lim.side)
                    if trim_point is not None:
                        lim.beta_axis, lim.steer_axis, lim.points = (
                            z.beta_axis,
                            z.steer_axis,
                            z.points,
                        )
                        lim.trim = trim_point
    # At walking pace the equilibria lie in a band a few degrees wide along the kinematic trims:
    # windows along it, one per pair of neighbouring coarse steer columns.
    _improve(model, out, _band_windows(model, coarse, lock), 0, cancelled)
    windows = [
        _fine_window(lim, lock)
        for row in out
        for pair in row
        for lim in pair
        if lim.trim is not None
    ]
    if progress is not None:
        progress(0.5)

    windows += _lock_windows(model, out, lock)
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


BAND_BETA_HALF_DEG = 6.0
BAND_BETA_COUNT = 13
"""A band window: the kinematic body slip of its two steer columns' mean +- 6 deg in 1 deg."""


def _band_windows(model: VehicleModel, coarse: list[LevelLimit], lock: float) -> list[LevelLimit]:
    """Windows along the kinematic trims for the coarse grids that reach the steering lock:
    per side, one 13 x 2 window per pair of neighbouring steer columns of that side."""
    vehicle = model.vehicle
    windows = []
    half = np.radians(BAND_BETA_HALF_DEG)
    limit = np.radians(BETA_LIMIT_DEG)
    for grid in coarse:
        if not _reaches_lock(vehicle, grid.speed, lock):
            continue
        steer = grid.steer_axis
        for side, keep in (("left", steer >= 0.0), ("right", steer <= 0.0)):
            columns = steer[keep]
            for a, b in itertools.pairwise(columns):
                centre = float(kinematic_beta(vehicle, np.array(0.5 * (a + b))))
                beta = _window(centre, half, BAND_BETA_COUNT, limit)
                windows.append(grid.other(side, beta, np.array([a, b])))
    return windows


LOCK_BETA_HALF_DEG = 10.0
LOCK_BETA_COUNT = 41
"""Body slip of a window on the steering lock: the kinematic body slip there +- 10 deg in
0.5 deg steps (at walking pace the converged band around the kinematic trims is narrow, and a
coarse grid's crossings on the lock are easily lost)."""
LOCK_STEER_SHARE = 0.02
"""The window's steer columns: the lock and 2 % inside it."""


def _lock_windows(
    model: VehicleModel, out: list[list[tuple[LevelLimit, LevelLimit]]], lock: float
) -> list[LevelLimit]:
    """Windows on the steering lock for every level whose coarse grid reaches it (low speed):
    there the lateral limit is the trim on the lock."""
    vehicle = model.vehicle
    windows = []
    for row in out:
        for pair in row:
            for lim in pair:
                if np.max(np.abs(lim.steer_axis)) < lock * (1.0 - 1e-9):
                    continue
                sign = 1.0 if lim.side == "left" else -1.0
                delta = sign * lock
                kinematic = float(kinematic_beta(vehicle, np.array([delta]))[0])
                half = np.radians(LOCK_BETA_HALF_DEG)
                beta = _window(kinematic, half, LOCK_BETA_COUNT, np.radians(BETA_LIMIT_DEG))
                steer = np.sort(np.array([delta * (1.0 - LOCK_STEER_SHARE), delta]))
                windows.append(lim.other(lim.side, beta, steer))
    return windows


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
    lock = steer_lock(model)
    beta_limit = float(np.radians(BETA_LIMIT_DEG))
    for attempt in range(recentre + 1):
        if not pending:
            break
        check_cancelled(cancelled)
        _solve_windows(model, pending)
        moved: list[LevelLimit] = []
        for w in pending:
            assert w.points is not None
            w.trim = _best_trim(w, w.points, w.side)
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
                        _window(w.trim.beta, half_beta, FINE_BETA_COUNT, beta_limit),
                        _window(w.trim.steer, half, FINE_COUNT, lock),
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
    """"tyres", "powertrain", "brakes" or "steering" (the trim needs the steering lock: at low
    speed); None where the level has no trim."""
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
    tyre_warning: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """True per envelope point whose state uses tyre data beyond their valid range (a loaded
    tyre's longitudinal slip stiffness <= 0 at free rolling)."""
    status: str = "ok"
    """"ok"; "tyre_range" (envelope points use the tyre data beyond their valid range: several
    roots, figures not reliable); "beyond_top_speed" (no trim holds this speed: the drive limit
    at ay = 0 is a deceleration, and the envelope spans decelerations only); "no_lateral_trim"
    (trims only on the straight line); "no_trim" (no trim at all, `reason` says why)."""
    reason: str | None = None
    """Why a flagged envelope is what it is (a sentence; None where `status` is "ok")."""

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

    A limit is the command's when the trim needs |u| >= FULL_COMMAND, or when relaxing the
    command raises the maximum trimmed ay on the same grid by more than RELAX_GAIN; only points
    with |u| >= CANDIDATE_COMMAND are tried (the others have command to spare).
    """
    out = [
        lim.trim is not None and abs(u) >= FULL_COMMAND
        for lim, u in zip(limits, throttle, strict=True)
    ]
    for command, sign in (("powertrain", 1.0), ("brakes", -1.0)):
        picked = [
            m
            for m, (lim, u) in enumerate(zip(limits, throttle, strict=True))
            if lim.trim is not None and sign * u >= CANDIDATE_COMMAND and not out[m]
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
            t = _best_trim(grid, grid.points, grid.side)
            if t is not None and abs(t.lateral_accel) > (1 + RELAX_GAIN) * abs(
                limits[m].lateral_accel
            ):
                out[m] = True
    return out


def command_unseen(limit: LevelLimit, throttle: float) -> bool:
    """Whether a level's grid cannot show if the powertrain limits its trimmed ay: the trim
    needs u >= CANDIDATE_COMMAND, and it sits on the grid's first or last steer column (the
    trim line leaves the grid there) or no point of the grid fails with the throttle limit.
    Near the top speed the windows are small and the trims need most of the power: the trim
    line leaves the window before the throttle runs out, ten times the power solves the same
    trim line, and the grid's maximum is its edge, not the car's."""
    if limit.trim is None or limit.points is None or throttle < CANDIDATE_COMMAND:
        return False
    j = int(np.argmin(np.abs(limit.steer_axis - limit.trim.steer)))
    edge = j in (0, limit.steer_axis.size - 1)
    return edge or not np.any(limit.points.status == THROTTLE_LIMIT)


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

    lock = steer_lock(model)
    built = [_envelope_rows(k, drive, braking, lateral[k], lock) for k in range(speeds.size)]
    # What limits each level's trimmed ay, all speeds at once; where the powertrain does, the
    # limit is where full throttle just holds the level (a root in ay, not a grid crossing).
    lateral_rows = [(row, m) for row in built for m, r in enumerate(row.rows) if r[3] is not None]
    by_command = command_limited(
        vehicle,
        [row.rows[m][3] for row, m in lateral_rows],  # type: ignore[misc]
        [float(row.throttle[m]) for row, m in lateral_rows],
    )
    powered, unseen = [], []
    for (row, m), hit in zip(lateral_rows, by_command, strict=True):
        if hit:
            row.limit[m] = "powertrain" if row.throttle[m] > 0 else "brakes"
            if row.throttle[m] > 0:
                powered.append((row, m))
        elif command_unseen(row.rows[m][3], float(row.throttle[m])):  # type: ignore[arg-type]
            unseen.append((row, m))
    # A grid blind to the throttle limit: the point is the powertrain's where full throttle
    # holds the level at more ay, on the side of the trim line where ay grows with u.
    held = _full_throttle_limits(model, powered + unseen, checked=len(powered))
    for (row, m), hit in zip(unseen, held[len(powered) :], strict=True):
        if hit:
            row.limit[m] = "powertrain"
    envelopes = []
    for k, row in enumerate(built):
        envelopes.append(
            _finish_envelope(vehicle, speeds[k], k, row, drive, braking, levels[k], lateral[k])
        )
    if progress is not None:
        progress(1.0)
    return envelopes


@dataclass
class _Rows:
    """An envelope under construction: its points and their states."""

    rows: list[tuple[str, float, float, LevelLimit | None]]
    """(side, a_t, ay, the level's limit or None for the pure longitudinal points)."""
    states: list[OperatingPoints | None]
    limit: list[str | None]
    throttle: np.ndarray
    beta: np.ndarray
    steer: np.ndarray
    stability: np.ndarray
    saturation_front: np.ndarray
    saturation_rear: np.ndarray
    tyre_warning: np.ndarray


def _envelope_rows(
    k: int,
    drive: LongitudinalLimit,
    braking: LongitudinalLimit,
    pairs: list[tuple[LevelLimit, LevelLimit]],
    lock: float,
) -> _Rows:
    """The points of speed k's envelope: pure braking, the left side, pure drive, the right."""
    rows: list[tuple[str, float, float, LevelLimit | None]] = []
    rows.append(("braking", float(braking.tangential_accel[k]), 0.0, None))
    for pair in pairs:
        rows.append(("left", pair[0].tangential_accel, pair[0].lateral_accel, pair[0]))
    rows.append(("drive", float(drive.tangential_accel[k]), 0.0, None))
    for pair in reversed(pairs):
        rows.append(("right", pair[1].tangential_accel, pair[1].lateral_accel, pair[1]))
    n = len(rows)
    out = _Rows(
        rows=rows,
        states=[],
        limit=[],
        throttle=np.full(n, np.nan),
        beta=np.full(n, np.nan),
        steer=np.full(n, np.nan),
        stability=np.full(n, np.nan),
        saturation_front=np.full(n, np.nan),
        saturation_rear=np.full(n, np.nan),
        tyre_warning=np.zeros(n, dtype=bool),
    )
    for m, (side, _, _, lev) in enumerate(rows):
        if lev is None:
            lim = drive if side == "drive" else braking
            out.saturation_front[m] = lim.saturation_front[k]
            out.saturation_rear[m] = lim.saturation_rear[k]
            out.throttle[m], out.beta[m], out.steer[m] = lim.throttle[k], lim.beta[k], lim.steer[k]
            out.limit.append(lim.limit[k])
            out.tyre_warning[m] = bool(lim.tyre_warning[k]) if lim.tyre_warning.size else False
            out.states.append(None)
            continue
        state = state_at_trim(lev)
        out.states.append(state)
        if state is None or lev.trim is None:
            out.limit.append(None)
            continue
        out.tyre_warning[m] = bool(state.tyre_warning)
        out.throttle[m] = float(state.throttle)
        out.beta[m], out.steer[m] = lev.trim.beta, lev.trim.steer
        out.stability[m] = lev.trim.stability
        # A trim on (or within LOCK_STEER_SHARE of) the steering lock would hold more ay with
        # more steer.
        on_lock = abs(lev.trim.steer) >= lock * (1.0 - LOCK_STEER_SHARE) * (1.0 - 1e-9)
        out.limit.append("steering" if on_lock else "tyres")
    return out


FULL_THROTTLE_STEPS = 10
FULL_THROTTLE_TOLERANCE = 1e-9
FULL_THROTTLE_TRIM_TOLERANCE = 1e-10
"""Secant steps in ay and their a_t tolerance [m/s^2] for a powertrain-limited level's limit,
and the tolerance of the full-throttle trims they evaluate (tighter than trim.TOLERANCE: the
left and right limits of a symmetric car then agree to ~1e-11 m/s^2, as the grid's do)."""
FULL_THROTTLE_RANGE = 0.1
"""Share of the grid's ay within which a full-throttle limit is searched."""
FULL_THROTTLE_NEWTON_TOLERANCE = 1e-12
"""Tolerance of the Newton in (beta, steer) on N = 0 and a_t = level at u = 1 (|a_t - level| <=
1e-11 m/s^2): its ay is the solved point's, off the root by the a_t residual over da_t/day (~0.1),
so the left and right limits of a symmetric car agree to ~1e-12 m/s^2, as the secant's do; the
Newton reaches it in one more iteration at most (the residuals fall to 1e-13..1e-16)."""


FULL_THROTTLE_SLOPE_STEP = 1e-3
"""Command step [-] below u = 1 at which an unseen point's full-throttle root is checked: the
root is the level's limit only where the trim at u = 1 - step holds less ay (ay grows with u
there; past a fold of the trim line, where the tyres limit, it falls)."""


def _full_throttle_limits(
    model: VehicleModel, points: list[tuple[_Rows, int]], checked: int | None = None
) -> list[bool]:
    """Powertrain-limited lateral limits where full throttle just holds the level: the ay at
    which the trim at u = 1 has a_t equal to the level. Along the trim line the throttle a
    level needs grows with ay (induced drag), so the grid's crossing sits where the points
    beyond fail with the throttle limit, and its value depends on the grid; the root does not.

    The root is one Newton iteration in (beta, steer) at u = 1 on N = 0 and a_t = level from
    the grid's trim (`trim.trim_tangential`, to FULL_THROTTLE_NEWTON_TOLERANCE), all points in
    one batch, kept within FULL_THROTTLE_RANGE of the grid's ay or above it. Where that
    Newton fails, secant steps in ay on trims at u = 1 look for the root; where it finds the
    root beyond the range there is none within it (a_t at u = 1 falls as ay grows), and the
    point keeps the grid's value, as do points whose trims fail.

    The points from index `checked` on are not known to be the powertrain's (`command_unseen`):
    each takes its root only where that lies above the grid's ay and the trim at
    u = 1 - FULL_THROTTLE_SLOPE_STEP holds less ay (no secant steps for them).

    Returns
    -------
    Per point, whether it took a full-throttle root.
    """
    if not points:
        return []
    n = len(points)
    checked = n if checked is None else checked
    unseen = np.arange(checked, n)
    speed = np.array([row.rows[m][3].speed for row, m in points])  # type: ignore[union-attr]
    level = np.array([row.rows[m][1] for row, m in points])
    ay0 = np.array([row.rows[m][2] for row, m in points])
    beta = np.array([row.beta[m] for row, m in points])
    steer = np.array([row.steer[m] for row, m in points])
    # The unseen points' slope checks at u = 1 - step ride in the same batch.
    every = np.concatenate([np.arange(n), unseen])
    command = np.concatenate([np.ones(n), np.full(unseen.size, 1.0 - FULL_THROTTLE_SLOPE_STEP)])
    held = trim_tangential(
        model,
        speed[every],
        level[every],
        throttle=command,
        beta0=beta[every],
        steer0=steer[every],
        tolerance=FULL_THROTTLE_NEWTON_TOLERANCE,
    )
    ay = held.points.lateral_accel[:n]
    converged = held.converged[:n]
    with np.errstate(invalid="ignore"):
        # A converged root above the grid's ay is a full-throttle trim with more ay, whatever
        # its distance: near the top speed the converged band is thin and the grid's crossing
        # can sit 30 % short of the root (the tabled GT at 281 km/h: 10.37 against 13.77 m/s^2).
        near = np.abs(ay - ay0) <= FULL_THROTTLE_RANGE * np.abs(ay0)
        above = (np.sign(ay) == np.sign(ay0)) & (np.abs(ay) > np.abs(ay0))
        direct = converged & (near | above)
        less = held.points.lateral_accel[n:]
        direct[unseen] = (
            converged[unseen]
            & above[unseen]
            & held.converged[n:]
            & (np.sign(less) == np.sign(ay[unseen]))
            & (np.abs(less) < np.abs(ay[unseen]))
        )
    found: list[tuple[TrimResult, int, float] | None] = [
        (held, j, float(ay[j])) if direct[j] else None for j in range(n)
    ]
    rest = np.flatnonzero(~converged[:checked])
    if rest.size:
        for j, hit in zip(
            rest.tolist(),
            _secant_full_throttle(
                model, speed[rest], level[rest], ay0[rest], beta[rest], steer[rest]
            ),
            strict=True,
        ):
            found[j] = hit
    for hit, (row, m) in zip(found, points, strict=True):
        if hit is None:
            continue
        res, j, value = hit
        side, at, _, lev = row.rows[m]
        row.rows[m] = (side, at, value, lev)
        row.states[m] = records.take(res.points, j)
        row.throttle[m] = 1.0
        row.beta[m], row.steer[m] = float(res.beta[j]), float(res.steer[j])
        row.stability[m] = float(res.stability[j])
        row.tyre_warning[m] = bool(res.points.tyre_warning[j])
    return [hit is not None for hit in found]


def _secant_full_throttle(
    model: VehicleModel,
    speed: np.ndarray,
    level: np.ndarray,
    ay0: np.ndarray,
    beta: np.ndarray,
    steer: np.ndarray,
) -> list[tuple[TrimResult, int, float] | None]:
    """The full-throttle roots by secant steps in ay from the grid's value `ay0` (one batch of
    trims at u = 1 per step, within FULL_THROTTLE_RANGE of it): per point (the trims, the
    point's index in them, the root's ay), or None where no step met FULL_THROTTLE_TOLERANCE."""

    def excess(ay: np.ndarray, b0: np.ndarray, d0: np.ndarray) -> tuple[TrimResult, np.ndarray]:
        res = trim(
            model,
            speed,
            ay,
            throttle=1.0,
            beta0=b0,
            steer0=d0,
            tolerance=FULL_THROTTLE_TRIM_TOLERANCE,
            search=False,
        )
        return res, np.where(res.converged, res.points.tangential_accel - level, np.nan)

    ya, (ra, ga) = ay0, excess(ay0, beta, steer)
    yb = ay0 * 0.99
    rb, gb = excess(yb, beta, steer)
    best = [ra if abs(float(ga[j])) <= abs(float(gb[j])) else rb for j in range(speed.size)]
    best_ay = np.where(np.abs(ga) <= np.abs(gb), ya, yb)
    best_g = np.fmin(np.abs(ga), np.abs(gb))
    span = FULL_THROTTLE_RANGE * np.abs(ay0)
    for _ in range(FULL_THROTTLE_STEPS):
        active = np.isfinite(ga) & np.isfinite(gb) & (ga != gb) & (best_g > FULL_THROTTLE_TOLERANCE)
        if not np.any(active):
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            yc = yb - gb * (yb - ya) / (gb - ga)
        yc = np.where(active, np.clip(yc, ay0 - span, ay0 + span), yb)
        b0 = np.where(np.isfinite(rb.beta), rb.beta, beta)
        d0 = np.where(np.isfinite(rb.steer), rb.steer, steer)
        rc, gc = excess(yc, b0, d0)
        better = active & np.isfinite(gc) & (np.abs(gc) < best_g)
        for j in np.flatnonzero(better).tolist():
            best[j] = rc
        best_ay = np.where(better, yc, best_ay)
        best_g = np.where(better, np.abs(gc), best_g)
        ya, ga, yb, gb, rb = yb, gb, np.where(active, yc, yb), np.where(active, gc, gb), rc
    return [
        (best[j], j, float(best_ay[j])) if best_g[j] <= FULL_THROTTLE_TOLERANCE else None
        for j in range(speed.size)
    ]


def _finish_envelope(
    vehicle: Vehicle,
    speed: float,
    k: int,
    row: _Rows,
    drive: LongitudinalLimit,
    braking: LongitudinalLimit,
    levels: np.ndarray,
    pairs: list[tuple[LevelLimit, LevelLimit]],
) -> Envelope:
    """Saturations, limiting axles and the status of an envelope whose points are known."""
    states = [p for p in row.states if p is not None]
    if states:
        f_sat, r_sat = axle_saturation(vehicle, records.stack(states))
        where = [m for m, p in enumerate(row.states) if p is not None]
        row.saturation_front[where], row.saturation_rear[where] = f_sat, r_sat
    axle = limiting_axle(row.saturation_front, row.saturation_rear)
    axle = [a if lim == "tyres" else None for a, lim in zip(axle, row.limit, strict=True)]
    status, reason = _envelope_status(
        float(drive.tangential_accel[k]),
        float(braking.tangential_accel[k]),
        [r[2] for r in row.rows if r[3] is not None],
        drive.failure[k] if drive.failure else None,
        braking.failure[k] if braking.failure else None,
        row.tyre_warning,
    )
    return Envelope(
        speed=float(speed),
        tangential_accel=np.array([r[1] for r in row.rows]),
        lateral_accel=np.array([r[2] for r in row.rows]),
        side=[r[0] for r in row.rows],
        limit=row.limit,
        axle=axle,
        saturation_front=row.saturation_front,
        saturation_rear=row.saturation_rear,
        throttle=row.throttle,
        beta=row.beta,
        steer=row.steer,
        stability=row.stability,
        drive_limit=float(drive.tangential_accel[k]),
        braking_limit=float(braking.tangential_accel[k]),
        levels=levels,
        level_limits=pairs,
        tyre_warning=row.tyre_warning,
        status=status,
        reason=reason,
    )


def _envelope_status(
    drive: float,
    braking: float,
    lateral: list[float],
    drive_failure: str | None,
    braking_failure: str | None,
    tyre_warning: np.ndarray,
) -> tuple[str, str | None]:
    """Envelope status and reason from its pure limits, its levels' lateral limits and the
    tyre-range flags of its points."""
    if np.any(tyre_warning):
        return "tyre_range", (
            f"{int(np.count_nonzero(tyre_warning))} of {tyre_warning.size} envelope points use "
            "the tyre data beyond their valid range (a loaded tyre's longitudinal slip "
            "stiffness is <= 0 at free rolling, e.g. loads far above FNOMIN): the wheel "
            "equations have several roots there, and the figures depend on the one found"
        )
    if not (np.isfinite(drive) and np.isfinite(braking)):
        why = drive_failure if not np.isfinite(drive) else braking_failure
        side = "drive" if not np.isfinite(drive) else "braking"
        return "no_trim", (
            f"no trim on the straight line ({side} side: {why or 'no equilibrium'}); beyond the "
            "car's speed range or its tyre data's load range"
        )
    if drive < 0.0:
        return "beyond_top_speed", (
            "above the top speed: at full throttle drag and rolling resistance exceed the "
            "power, so the envelope holds decelerations only"
        )
    if not any(np.isfinite(ay) for ay in lateral):
        return "no_lateral_trim", "no level holds a trim off the straight line"
    return "ok", None
