"""The g-g-V a lap runs on: the car's g-g envelopes interpolated in speed and around their loops.

Each envelope of `cornerlab.gg` is a loop of (a_t, a_y) points: pure braking b, the left side
from braking to drive, pure drive d, the right side back. Per side its boundary is a function
a_y(a_t) on [b, d]; written against the normalised tangential acceleration

    u = a_t / d  (a_t ≥ 0),    u = a_t / |b|  (a_t < 0),    u ∈ [−1, 1],

the loops of all speeds share one axis, sampled at the union of every loop's own corners (so
each loop is reproduced exactly at its speed). Between speeds every u column, d and b are
interpolated by PCHIP (monotone piecewise cubic, no overshoot), the surface a_y(V, u) of the
g-g-V. Per side:

- the cornering limit a_y,max(V) = a_y(V, u = 0), the lateral limit at a_t = 0 (SPEC §8);
- the drive limit at lateral acceleration a_y: the largest a_t = u d reached from u = 0 without
  the boundary dropping below a_y (the connected part of the envelope at that a_y, so a waist of
  the loop is never jumped); the braking limit likewise toward u = −1.

The lap evaluates these limits thousands of times, so they are tabulated once on a regular speed
grid (0 .. top speed, ≤ 0.25 m/s apart) against ρ = |a_y| / a_y,max(V), with ρ = 1 − (1 − x)² on
a uniform x grid (dense near the cornering limit, where the drive and braking limits fall
fastest); a lookup is bilinear in (V, x).

The pure drive limit d(V) at a_y = 0 is where the time goes on the straights, and it has a
kink where the tyres give way to the power limit. Where full throttle has an equilibrium on the
straight line (β = δ = 0) its a_t is the powertrain's limit, exactly as `gg.longitudinal_limits`
defines it, and a batched solve costs little: d(V) is taken from a scan every 2.5 km/h there,
and from the tyre-limited envelopes elsewhere. The same scan gives the top speed (where the
full-throttle a_t crosses zero).

Speeds outside the envelopes' range are handled explicitly (nodes there are flagged
`extrapolated`): below the slowest envelope its loop is held; above the fastest the loop is held
except d(V), which keeps following the scan down to zero at the top speed, so the lap can never
pass it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.gg import Envelope, gg_envelopes
from cornerlab.progress import Cancelled, JobCancelled, Progress, check_cancelled
from cornerlab.solver import solve_points
from cornerlab.solver.model import VehicleModel
from cornerlab.units import MPS_PER_KPH
from cornerlab.vehicle import Vehicle

SLOWEST_SPEED = 5.0 * MPS_PER_KPH
"""Slowest envelope of a lap's g-g-V [m/s]."""
DEFAULT_SPEED_COUNT = 8
"""Envelopes of a lap's g-g-V by default (the speed-set test bounds what fewer cost)."""
FASTEST_SHARE = 0.97
"""The fastest envelope sits at this share of the top speed, where the drive limit is still
clearly positive (an envelope at the top speed itself has no drive side)."""
DEFAULT_AX_LEVELS = 9
"""Tangential levels per envelope."""
THROTTLE_SCAN = np.arange(2.5, 600.1, 2.5) * MPS_PER_KPH
"""Speeds of the full-throttle straight-line scan [m/s]."""
LOCK_SPEED = 30.0 * MPS_PER_KPH
"""Second envelope of the default speed set [m/s]: by then the tyres, not the steering lock,
limit the car's lateral acceleration."""
TABLE_SPEED_STEP = 0.25
"""Largest spacing of the lookup table's speed grid [m/s]."""
TABLE_RHO_COUNT = 129
"""Lookup table columns in x, ρ = |a_y| / a_y,max = 1 − (1 − x)²."""
SIDES = ("left", "right")


class EnvelopeError(ValueError):
    """A g-g-V cannot be built (too few usable envelopes, no top speed)."""


@dataclass(frozen=True)
class ThrottleScan:
    """Full-throttle straight-line equilibria (β = δ = 0, u = +1) against speed."""

    speed: np.ndarray
    """Scan speeds [m/s], up to just past the top speed."""
    tangential_accel: np.ndarray
    """a_t at full throttle [m/s^2]; NaN where there is no equilibrium (the tyres cannot take
    the powertrain's torque: traction-limited)."""
    top_speed: float
    """Where a_t crosses zero [m/s], linear between the scan points around the crossing; the
    scan's last speed for a car that still accelerates there (`capped`)."""
    capped: bool = False


def throttle_scan(vehicle: Vehicle | VehicleModel) -> ThrottleScan:
    """The full-throttle scan every 2.5 km/h and the top speed it crosses.

    A car that still accelerates at 600 km/h (no drag) gets 600 km/h as its top speed, flagged
    `capped`. Raises EnvelopeError if the car holds no full-throttle equilibrium with a_t > 0.
    """
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    pts = solve_points(model, THROTTLE_SCAN, 0.0, 0.0, throttle=1.0)
    a = np.where(pts.converged, pts.tangential_accel, np.nan)
    ok = np.isfinite(a)
    below = np.flatnonzero(ok & (a <= 0) & np.concatenate([[False], ok[:-1] & (a[:-1] > 0)]))
    if not below.size:
        if ok[-1] and a[-1] > 0:
            return ThrottleScan(
                speed=THROTTLE_SCAN,
                tangential_accel=a,
                top_speed=float(THROTTLE_SCAN[-1]),
                capped=True,
            )
        raise EnvelopeError("the car holds no full-throttle equilibrium: no top speed found")
    k = int(below[0])
    v0, v1, a0, a1 = THROTTLE_SCAN[k - 1], THROTTLE_SCAN[k], a[k - 1], a[k]
    top = float(v0 + (v1 - v0) * a0 / (a0 - a1))
    return ThrottleScan(speed=THROTTLE_SCAN[: k + 1], tangential_accel=a[: k + 1], top_speed=top)


def top_speed(vehicle: Vehicle | VehicleModel) -> float:
    """Straight-line top speed [m/s]: where the full-throttle a_t at β = δ = 0 crosses zero."""
    return throttle_scan(vehicle).top_speed


def lap_speeds(top: float, count: int = DEFAULT_SPEED_COUNT) -> np.ndarray:
    """The default speed set [m/s]: 5 km/h, 30 km/h, then `count` − 2 speeds up to
    FASTEST_SHARE of the top speed at V = 30 km/h + (V_last − 30 km/h) sin(π i / 2(count − 2)),
    closer together toward the top speed, where holding a_t = 0 in a corner takes most of the
    power that is left and the lateral limit falls fastest."""
    if count < 3:
        raise ValueError("count must be >= 3")
    last = FASTEST_SHARE * top
    if last <= 2 * LOCK_SPEED:
        return np.linspace(SLOWEST_SPEED, last, count)
    i = np.arange(1, count - 1)
    rest = LOCK_SPEED + (last - LOCK_SPEED) * np.sin(0.5 * np.pi * i / (count - 2))
    return np.concatenate([[SLOWEST_SPEED, LOCK_SPEED], rest])


def compute_envelopes(
    vehicle: Vehicle,
    speeds: ArrayLike,
    *,
    ax_levels: int = DEFAULT_AX_LEVELS,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> tuple[list[Envelope], list[str]]:
    """g-g envelopes at `speeds` [m/s], all in one batch; a batch that raises is split in
    halves, so a speed whose envelope fails is left out (with a warning) rather than failing
    the lap.

    Returns
    -------
    (envelopes sorted by speed, warnings).
    """
    v = np.sort(np.atleast_1d(np.asarray(speeds, dtype=float)))
    warnings: list[str] = []
    done = [0]

    def report(fraction: float, size: int) -> None:
        if progress is not None:
            progress(min(1.0, (done[0] + fraction * size) / v.size))

    def run(part: np.ndarray) -> list[Envelope]:
        check_cancelled(cancelled)
        try:
            out = gg_envelopes(
                vehicle,
                part,
                ax_levels=ax_levels,
                progress=lambda f: report(f, part.size),
                cancelled=cancelled,
            )
        except JobCancelled:
            raise
        except Exception as exc:  # the envelope's own failure: left out, reported
            if part.size == 1:
                warnings.append(
                    f"the g-g envelope at {part[0] / MPS_PER_KPH:.1f} km/h failed and is left "
                    f"out ({type(exc).__name__}: {exc})"
                )
                done[0] += 1
                return []
            half = part.size // 2
            return run(part[:half]) + run(part[half:])
        done[0] += part.size
        return out

    return run(v), warnings


@dataclass(frozen=True)
class GGV:
    """A g-g-V interpolated in speed and around the loops, with its lookup tables.

    Side index 0 is the left (κ > 0, a_y > 0), 1 the right; right-side a_y are magnitudes.
    """

    speeds: np.ndarray
    """Envelope speeds (k,) [m/s]."""
    top_speed: float
    """Straight-line top speed [m/s]."""
    fractions: np.ndarray
    """Normalised tangential acceleration u (m,) [-], −1 .. 1, 0 included."""
    lateral: np.ndarray
    """|a_y| of the boundary (2, k, m) [m/s^2]."""
    drive: np.ndarray
    """Pure drive limit d at a_y = 0 (k,) [m/s^2]."""
    braking: np.ndarray
    """Pure braking limit b at a_y = 0 (k,) [m/s^2], negative."""
    powertrain: np.ndarray
    """Whether the powertrain limits the boundary (2, k, m) (drive side; the envelope's own
    label at the nearest loop point)."""
    beta: np.ndarray
    """Body slip of the envelopes' trims along the boundary (2, k, m) [rad]."""
    steer: np.ndarray
    """Steer of the envelopes' trims along the boundary (2, k, m) [rad]."""
    table_speed: np.ndarray
    """Lookup speed grid (n,) [m/s], uniform from 0 to the top speed."""
    table_x: np.ndarray
    """Lookup x grid (p,) [-], uniform 0 .. 1; ρ = 1 − (1 − x)²."""
    table_lateral: np.ndarray
    """a_y,max at the table speeds (2, n) [m/s^2]."""
    table_drive: np.ndarray
    """Drive limit (2, n, p) [m/s^2]."""
    table_braking: np.ndarray
    """Braking limit (2, n, p) [m/s^2], negative."""
    table_powertrain: np.ndarray
    """Powertrain-limited drive boundary (2, n, p)."""
    table_pure_drive: np.ndarray
    """Pure drive limit d at the table speeds (n,) [m/s^2] (the throttle scan where it holds)."""
    table_pure_braking: np.ndarray
    """Pure braking limit b at the table speeds (n,) [m/s^2]."""
    grip_scale: float = 1.0
    """Scale applied to every acceleration of the envelopes [-]."""
    warnings: tuple[str, ...] = ()

    # -- interpolation in speed --------------------------------------------------------------
    def loop_at(self, speed: float, side: int) -> tuple[np.ndarray, np.ndarray]:
        """The interpolated boundary of one side at a speed: (a_t (m,), |a_y| (m,)) [m/s^2]."""
        from scipy.interpolate import PchipInterpolator

        v = float(np.clip(speed, self.speeds[0], self.speeds[-1]))
        if self.speeds.size == 1:
            lat = self.lateral[side, 0]
        else:
            lat = PchipInterpolator(self.speeds, self.lateral[side], axis=0)(v)
        d = float(np.interp(speed, self.table_speed, self.table_pure_drive))
        b = float(np.interp(speed, self.table_speed, self.table_pure_braking))
        u = self.fractions
        at = np.where(u >= 0, u * d, u * abs(b))
        return self.grip_scale * at, self.grip_scale * np.asarray(lat)

    # -- lookups (vectorised; the lap's loop has its own scalar copies) ----------------------
    def _locate(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        grid = self.table_speed
        pos = np.clip(np.asarray(speed, dtype=float), 0.0, grid[-1]) / (grid[1] - grid[0])
        i = np.clip(np.floor(pos).astype(int), 0, grid.size - 2)
        return i, pos - i

    def lateral_limit(self, speed: ArrayLike, side: ArrayLike) -> np.ndarray:
        """Cornering limit a_y,max(V) of a side (0 left, 1 right) [m/s^2] (a magnitude)."""
        i, w = self._locate(np.asarray(speed))
        s = np.asarray(side, dtype=int)
        t = self.table_lateral
        return np.asarray(self.grip_scale * ((1 - w) * t[s, i] + w * t[s, i + 1]))

    def _bilinear(
        self, table: np.ndarray, speed: ArrayLike, lateral_accel: ArrayLike
    ) -> np.ndarray:
        v = np.asarray(speed, dtype=float)
        ay = np.asarray(lateral_accel, dtype=float)
        side = (ay < 0).astype(int)
        limit = self.lateral_limit(v, side)
        with np.errstate(divide="ignore", invalid="ignore"):
            rho = np.where(limit > 0, np.abs(ay) / limit, 1.0)
        x = 1.0 - np.sqrt(1.0 - np.clip(rho, 0.0, 1.0))
        i, w = self._locate(v)
        xp = x * (self.table_x.size - 1)
        j = np.clip(np.floor(xp).astype(int), 0, self.table_x.size - 2)
        z = xp - j
        value = (
            (1 - w) * (1 - z) * table[side, i, j]
            + (1 - w) * z * table[side, i, j + 1]
            + w * (1 - z) * table[side, i + 1, j]
            + w * z * table[side, i + 1, j + 1]
        )
        return np.asarray(value)

    def drive_limit(self, speed: ArrayLike, lateral_accel: ArrayLike) -> np.ndarray:
        """Largest a_t at (V, a_y) [m/s^2]; the side follows the sign of a_y."""
        return self.grip_scale * self._bilinear(self.table_drive, speed, lateral_accel)

    def braking_limit(self, speed: ArrayLike, lateral_accel: ArrayLike) -> np.ndarray:
        """Most negative a_t at (V, a_y) [m/s^2]."""
        return self.grip_scale * self._bilinear(self.table_braking, speed, lateral_accel)

    def powertrain_limited(self, speed: ArrayLike, lateral_accel: ArrayLike) -> np.ndarray:
        """Whether the powertrain (not the tyres) sets the drive limit at (V, a_y)."""
        return self._bilinear(self.table_powertrain.astype(float), speed, lateral_accel) >= 0.5

    def trim_guess(
        self, speed: ArrayLike, tangential_accel: ArrayLike, lateral_accel: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """(β, δ) of the boundary trims nearest a point [rad]: bilinear in (V, u) between the
        envelopes' own trims, a first guess for trimming a point on or near the boundary."""
        v = np.atleast_1d(np.asarray(speed, dtype=float))
        at = np.atleast_1d(np.asarray(tangential_accel, dtype=float))
        side = (np.atleast_1d(np.asarray(lateral_accel, dtype=float)) < 0).astype(int)
        d = np.interp(v, self.table_speed, self.table_pure_drive)
        b = np.interp(v, self.table_speed, self.table_pure_braking)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(at >= 0, at / np.where(d > 0, d, np.inf), at / np.abs(b))
        u = np.clip(np.nan_to_num(u), -1.0, 1.0) / self.grip_scale
        pos = np.interp(v, self.speeds, np.arange(self.speeds.size))
        k = np.clip(np.floor(pos).astype(int), 0, max(self.speeds.size - 2, 0))
        w = pos - k
        k1 = np.minimum(k + 1, self.speeds.size - 1)
        j = np.clip(np.searchsorted(self.fractions, u) - 1, 0, self.fractions.size - 2)
        z = (u - self.fractions[j]) / (self.fractions[j + 1] - self.fractions[j])
        out = []
        for table in (self.beta, self.steer):
            lo = (1 - z) * table[side, k, j] + z * table[side, k, j + 1]
            hi = (1 - z) * table[side, k1, j] + z * table[side, k1, j + 1]
            out.append(np.nan_to_num((1 - w) * lo + w * hi))
        return out[0], out[1]

    def extrapolated(self, speed: ArrayLike) -> np.ndarray:
        """Speeds outside the envelopes' range (their loop is held, see the module notes)."""
        v = np.asarray(speed, dtype=float)
        return (v < self.speeds[0]) | (v > self.speeds[-1])

    # -- variants ----------------------------------------------------------------------------
    def scaled(self, grip_scale: float) -> GGV:
        """The same g-g-V with every acceleration times `grip_scale` (top speed unchanged)."""
        if not (np.isfinite(grip_scale) and grip_scale > 0):
            raise ValueError("grip_scale must be finite and > 0")
        return replace(self, grip_scale=float(grip_scale))

    def mirrored(self) -> GGV:
        """Left and right sides swapped (the g-g-V of the mirror-image car)."""
        return replace(
            self,
            lateral=self.lateral[::-1],
            powertrain=self.powertrain[::-1],
            beta=-self.beta[::-1],
            steer=-self.steer[::-1],
            table_lateral=self.table_lateral[::-1],
            table_drive=self.table_drive[::-1],
            table_braking=self.table_braking[::-1],
            table_powertrain=self.table_powertrain[::-1],
        )


@dataclass(frozen=True)
class _Side:
    """One side of a loop from u = −1 (pure braking) to +1 (pure drive)."""

    u: np.ndarray
    lateral: np.ndarray
    """|a_y| [m/s^2]."""
    beta: np.ndarray
    """Body slip of the trim at each point [rad]."""
    steer: np.ndarray
    """Steer of the trim at each point [rad]."""
    labels: list[str | None]


def _side_loop(env: Envelope, side: str) -> _Side:
    """One side of an envelope's loop, ordered by u (levels without a trim left out)."""
    b, d = env.braking_limit, env.drive_limit
    ends = [env.side.index("braking"), env.side.index("drive")]
    pick = [i for i, s in enumerate(env.side) if s == side]
    if side == "right":  # the right side runs from drive back to braking
        pick = pick[::-1]
    pick = [i for i in pick if np.isfinite(env.lateral_accel[i])]
    order = [ends[0], *pick, ends[1]]
    at = env.tangential_accel[pick]
    u = np.concatenate([[-1.0], np.where(at >= 0, at / d, at / abs(b)), [1.0]])
    lateral = np.concatenate([[0.0], np.abs(env.lateral_accel[pick]), [0.0]])
    return _Side(
        u=u,
        lateral=lateral,
        beta=env.beta[order],
        steer=env.steer[order],
        labels=[env.limit[i] for i in order],
    )


def _on_fractions(fractions: np.ndarray, u: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values along a loop side at the common u axis (NaN values skipped)."""
    ok = np.isfinite(values)
    if not np.any(ok):
        return np.full(fractions.shape, np.nan)
    return np.interp(fractions, u[ok], values[ok])


def _usable(env: Envelope) -> str | None:
    """Why an envelope cannot enter the g-g-V (None if it can)."""
    kph = env.speed / MPS_PER_KPH
    if not (np.isfinite(env.drive_limit) and env.drive_limit > 0):
        return f"the envelope at {kph:.1f} km/h has no positive drive limit and is left out"
    if not (np.isfinite(env.braking_limit) and env.braking_limit < 0):
        return f"the envelope at {kph:.1f} km/h has no braking limit and is left out"
    k = env.level_index(0.0)
    if k is None or not all(np.isfinite(lim.lateral_accel) for lim in env.level_limits[k]):
        return f"the envelope at {kph:.1f} km/h has no lateral limit at a_t = 0 and is left out"
    return None


def ggv_from_envelopes(
    envelopes: Sequence[Envelope], scan: ThrottleScan, *, warnings: Sequence[str] = ()
) -> GGV:
    """The g-g-V of a set of envelopes (any speeds below the scan's top speed)."""
    top = scan.top_speed
    notes = list(warnings)
    if scan.capped:
        notes.append(
            f"the car still accelerates at {top / MPS_PER_KPH:.0f} km/h: the lap's speeds are "
            "capped there"
        )
    usable = []
    for env in sorted(envelopes, key=lambda e: e.speed):
        why = _usable(env)
        if why is not None:
            notes.append(why)
        elif env.speed >= top:
            notes.append(
                f"the envelope at {env.speed / MPS_PER_KPH:.1f} km/h is above the top speed "
                f"({top / MPS_PER_KPH:.1f} km/h) and is left out"
            )
        else:
            usable.append(env)
    if not usable:
        raise EnvelopeError("no usable g-g envelope (see the warnings): " + "; ".join(notes))
    beyond = [env.speed / MPS_PER_KPH for env in usable if env.status == "tyre_range"]
    if beyond:
        # Kept in the g-g-V (they are the car's envelopes) but said: past the tyre file's range
        # the wheel equations have several roots, so these speeds' limits, and the lap time that
        # uses them, are not reliable (the Formula Student file above ~80 km/h).
        notes.append(
            f"{len(beyond)} envelopes ({beyond[0]:.1f} .. {beyond[-1]:.1f} km/h) use the tyre "
            "data beyond their valid range (status tyre_range): their limits, and the lap time "
            "there, are not reliable"
        )
    loops = [[_side_loop(env, side) for side in SIDES] for env in usable]
    fractions = np.unique(np.concatenate([[0.0], *[loop.u for pair in loops for loop in pair]]))
    k, m = len(usable), fractions.size
    lateral = np.empty((2, k, m))
    beta = np.empty((2, k, m))
    steer = np.empty((2, k, m))
    powertrain = np.zeros((2, k, m), dtype=bool)
    for n, pair in enumerate(loops):
        for s, loop in enumerate(pair):
            lateral[s, n] = np.interp(fractions, loop.u, loop.lateral)
            beta[s, n] = _on_fractions(fractions, loop.u, loop.beta)
            steer[s, n] = _on_fractions(fractions, loop.u, loop.steer)
            nearest = np.abs(fractions[:, None] - loop.u[None, :]).argmin(axis=1)
            powertrain[s, n] = [loop.labels[i] == "powertrain" for i in nearest]
    speeds = np.array([e.speed for e in usable])
    drive = np.array([e.drive_limit for e in usable])
    braking = np.array([e.braking_limit for e in usable])
    tyres = np.array([e.limit[e.side.index("drive")] == "tyres" for e in usable])
    t = _tables(speeds, scan, fractions, lateral, drive, braking, powertrain, tyres)
    return GGV(
        speeds=speeds,
        top_speed=float(top),
        fractions=fractions,
        lateral=lateral,
        drive=drive,
        braking=braking,
        powertrain=powertrain,
        beta=beta,
        steer=steer,
        warnings=tuple(notes),
        table_speed=t["table_speed"],
        table_x=t["table_x"],
        table_lateral=t["table_lateral"],
        table_drive=t["table_drive"],
        table_braking=t["table_braking"],
        table_powertrain=t["table_powertrain"],
        table_pure_drive=t["table_pure_drive"],
        table_pure_braking=t["table_pure_braking"],
    )


def _pchip(x: np.ndarray, y: np.ndarray, at: np.ndarray, axis: int = 0) -> np.ndarray:
    """PCHIP of y(x) at `at` (held outside x; a single point is held everywhere)."""
    from scipy.interpolate import PchipInterpolator

    held = np.clip(at, x[0], x[-1])
    if x.size == 1:
        return np.asarray(np.repeat(np.take(y, [0], axis=axis), at.size, axis=axis))
    return np.asarray(PchipInterpolator(x, y, axis=axis)(held))


def pure_drive_limit(
    speed: np.ndarray,
    scan: ThrottleScan,
    envelope_speeds: np.ndarray,
    envelope_drive: np.ndarray,
    tyres: np.ndarray,
) -> np.ndarray:
    """d(V) [m/s^2]: the full-throttle a_t where the scan holds an equilibrium at both scan
    points around V (the powertrain's limit), else the PCHIP of the tyre-limited envelopes'
    drive limits (of all envelopes if none is tyre-limited)."""
    a = scan.tangential_accel
    pos = np.interp(speed, scan.speed, np.arange(scan.speed.size))
    i = np.clip(np.floor(pos).astype(int), 0, scan.speed.size - 2)
    both = np.isfinite(a[i]) & np.isfinite(a[i + 1])
    w = pos - i
    power = np.where(both, (1 - w) * np.nan_to_num(a[i]) + w * np.nan_to_num(a[i + 1]), np.nan)
    pick = tyres if np.any(tyres) else np.ones_like(tyres)
    grip = _pchip(envelope_speeds[pick], envelope_drive[pick], speed)
    return np.where(np.isfinite(power), power, grip)


def _tables(
    speeds: np.ndarray,
    scan: ThrottleScan,
    fractions: np.ndarray,
    lateral: np.ndarray,
    drive: np.ndarray,
    braking: np.ndarray,
    powertrain: np.ndarray,
    tyres: np.ndarray,
) -> dict[str, np.ndarray]:
    top = scan.top_speed
    count = max(2, math.ceil(top / TABLE_SPEED_STEP)) + 1
    grid = np.linspace(0.0, top, count)
    lat = _pchip(speeds, lateral, grid, axis=1)
    b = _pchip(speeds, braking, grid)
    d = pure_drive_limit(grid, scan, speeds, drive, tyres)
    d[-1] = 0.0  # the top speed
    nearest = np.clip(np.searchsorted(speeds, grid), 0, speeds.size - 1)
    lower = np.clip(nearest - 1, 0, speeds.size - 1)
    pick = np.where(np.abs(speeds[lower] - grid) < np.abs(speeds[nearest] - grid), lower, nearest)
    pt = powertrain[:, pick, :]

    x = np.linspace(0.0, 1.0, TABLE_RHO_COUNT)
    rho = 1.0 - (1.0 - x) ** 2
    zero = int(np.flatnonzero(fractions == 0.0)[0])
    ay_max = lat[:, :, zero]  # (2, n)
    target = rho[None, None, :] * ay_max[:, :, None]  # (2, n, p)

    def first_crossing(columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Along `columns` (from u = 0 outward): the u where the boundary first drops below
        the target a_y, and the index of the column after the crossing."""
        u = fractions[columns]
        ay = lat[:, :, columns]  # (2, n, c)
        below = ay[:, :, None, :] < target[:, :, :, None]  # (2, n, p, c)
        below[..., -1] = True  # the loop closes at a_y = 0 at u = ±1
        below[..., 0] = False  # u = 0 holds every ρ ≤ 1
        j = np.argmax(below, axis=-1)  # first column below
        a_prev = np.take_along_axis(ay[:, :, None, :], (j - 1)[..., None], axis=-1)[..., 0]
        a_next = np.take_along_axis(ay[:, :, None, :], j[..., None], axis=-1)[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(a_prev > a_next, (a_prev - target) / (a_prev - a_next), 1.0)
        w = np.clip(w, 0.0, 1.0)
        return u[j - 1] + w * (u[j] - u[j - 1]), j

    up, j_up = first_crossing(np.arange(zero, fractions.size))
    down, _ = first_crossing(np.arange(zero, -1, -1))
    table_drive = up * d[None, :, None]
    table_braking = down * np.abs(b)[None, :, None]
    # The label of the drive boundary: the loop point the crossing lies next to.
    cols = np.arange(zero, fractions.size)
    table_pt = np.take_along_axis(pt[:, :, cols][:, :, None, :], j_up[..., None], axis=-1)[..., 0]
    # On the straight line the scan decides: an equilibrium at full throttle is the powertrain's.
    table_pt[:, :, 0] = np.isfinite(np.interp(grid, scan.speed, scan.tangential_accel))[None, :]
    return {
        "table_speed": grid,
        "table_x": x,
        "table_lateral": ay_max,
        "table_drive": table_drive,
        "table_braking": table_braking,
        "table_powertrain": table_pt,
        "table_pure_drive": d,
        "table_pure_braking": b,
    }


def build_ggv(
    vehicle: Vehicle,
    *,
    speeds: ArrayLike | None = None,
    speed_count: int = DEFAULT_SPEED_COUNT,
    ax_levels: int = DEFAULT_AX_LEVELS,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> GGV:
    """The car's g-g-V for a lap: top speed, envelopes at the speed set, interpolant.

    Parameters
    ----------
    vehicle : The car.
    speeds : Envelope speeds [m/s]; default `lap_speeds(top speed, speed_count)`.
    speed_count : Envelopes of the default speed set.
    ax_levels : Tangential levels per envelope.
    """
    model = VehicleModel(vehicle)
    check_cancelled(cancelled)
    scan = throttle_scan(model)
    if speeds is None:
        chosen = lap_speeds(scan.top_speed, speed_count)
    else:
        chosen = np.asarray(speeds, dtype=float)
    if progress is not None:
        progress(0.02)
    envelopes, notes = compute_envelopes(
        vehicle,
        chosen,
        ax_levels=ax_levels,
        progress=None if progress is None else (lambda f: progress(0.02 + 0.98 * f)),
        cancelled=cancelled,
    )
    return ggv_from_envelopes(envelopes, scan, warnings=notes)
