"""Lap time on a known path, quasi-steady state (SPEC §8), on the car's own g-g-V.

The method of the course notes ("Lap Time Simulation with known path") with the full car's
envelope in place of a point mass. On the track's mesh (nodes s_0 .. s_N, spacing h):

1. **Cornering limit** per node: the speed V with V² |κ| = a_y,max(V), the lateral limit at
   a_t = 0 of the side of κ — a fixed point in V, since downforce raises a_y,max with speed. It is
   the first crossing from low speed of a_y,max(V) / V² below |κ| (exact on the g-g-V's lookup
   grid, a quadratic in the grid cell); a node where no speed up to the top speed reaches |κ| is
   capped at the top speed.
2. **Forward** from the slowest point with the drive limit a_t,max(V, a_y), **backward** from the
   end with the braking limit, each clipped by the cornering limit: the speed is the least of all
   curves, which is the course notes' apex-to-apex construction (accelerate out of each apex,
   brake into the next, the brake point where the two meet) done in two sweeps. The integrator
   is Heun's (trapezoidal predictor-corrector) in u = V², d u / d s = 2 a_t(V, V² κ): second order,
   and it leaves an apex even where the drive limit at the apex itself is zero.
3. A **closed** lap starts at its slowest cornering limit (no curve can pass below it) and sweeps
   round until its start and end speeds agree; an **open** one starts from a given speed and ends
   free.
4. Time t = Σ h / V̄ with V̄ the segment's mean speed (exact for the constant a_t that a linear
   u(s) means).

Each node's `limit` says which curve it lies on: `lateral` (the cornering limit; a_t = 0, the
loop's tip), `drive` (the tyres limit the acceleration), `powertrain` (power or torque),
`brakes` (the braking curve, tyres or brake torque) or `top_speed`. Its a_t is that curve's
limit at the node, so every (V, a_t, a_y) of the lap lies on or inside the g-g-V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from cornerlab import SOLVER_VERSION
from cornerlab.lap_envelope import DEFAULT_AX_LEVELS, DEFAULT_SPEED_COUNT, GGV, build_ggv
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.track import MAX_MESH_M, MIN_MESH_M, Track, sector_starts, track_json
from cornerlab.units import DEG_PER_RAD, KPH_PER_MPS, MPS_PER_KPH
from cornerlab.vehicle import Vehicle

LIMITS = ("lateral", "drive", "powertrain", "brakes", "top_speed")
"""Values of the `limit` channel."""
MAX_CLOSED_SWEEPS = 10
"""Sweep pairs a closed lap may take to agree on its start and end speed (one suffices unless
the slowest point is reached faster from the previous lap)."""
AGREEMENT = 1e-9
"""Relative difference of start and end speed at which a closed lap has converged [-]."""
MIN_STATE_SPEED = 1.0
"""Slowest node whose trimmed state is solved [m/s]."""
STATE_SCALES = (0.995, 0.98, 0.95)
"""Every node lies on the g-g-V's boundary, where a trim is at the edge of existing: full
throttle or brake exactly, a fold of the trim line at the cornering limit (Newton's method
stalls there), or a little outside the car's true envelope between two envelope speeds. Its trim
is solved at (a_t, a_y) times each of these in turn (a 0.5 % step inside first: on the GT car's
lap 99 % of the nodes trim there, while at the exact limit 58 % fail, each at the cost of a full
stalled iteration); the scale that held is reported."""


class LapParams(BaseModel):
    """The parameters of a lap (command line and job), checked in one place."""

    model_config = ConfigDict(extra="forbid")

    mesh_m: float = Field(2.0, ge=MIN_MESH_M, le=MAX_MESH_M, description="largest mesh spacing [m]")
    closed: bool = Field(True, description="a circuit (else an open path)")
    start_speed_kph: float = Field(0.0, ge=0.0, le=500.0, description="open track start [km/h]")
    states: bool = Field(False, description="the trimmed car state at every node")
    speeds_kph: list[float] | None = Field(
        None, min_length=2, max_length=20, description="envelope speeds [km/h]"
    )
    speed_count: int = Field(
        DEFAULT_SPEED_COUNT, ge=2, le=20, description="envelopes of the default speed set"
    )
    ax_levels: int = Field(
        DEFAULT_AX_LEVELS, ge=3, le=41, description="tangential levels per envelope"
    )

    @field_validator("speeds_kph")
    @classmethod
    def _speeds(cls, value: list[float] | None) -> list[float] | None:
        if value is not None and not all(1.0 <= v <= 500.0 for v in value):
            raise ValueError("each speed must be within [1, 500] km/h")
        return value


@dataclass(frozen=True)
class LapSolution:
    """A quasi-steady-state lap: channels at the track's N + 1 nodes."""

    distance: np.ndarray
    """s [m]."""
    speed: np.ndarray
    """V [m/s]."""
    time: np.ndarray
    """Time from the start [s]."""
    tangential_accel: np.ndarray
    """a_t, the limit of the curve the node lies on [m/s^2]."""
    lateral_accel: np.ndarray
    """a_y = V² κ [m/s^2]."""
    curvature: np.ndarray
    """κ [1/m]."""
    limit: list[str]
    """LIMITS value per node."""
    cornering_speed: np.ndarray
    """The cornering limit per node [m/s] (top speed where κ never limits)."""
    extrapolated: np.ndarray
    """Nodes whose speed lies outside the envelopes' speed range."""
    closed: bool
    sweeps: int
    """Forward-backward sweep pairs done."""
    start_speed: float
    """Speed at s = 0 [m/s]."""

    @property
    def lap_time(self) -> float:
        return float(self.time[-1])


# -- the sweeps -----------------------------------------------------------------------------------
class _Lookup:
    """Scalar bilinear lookups of one g-g-V's tables (the sweeps' inner loop, plain Python)."""

    def __init__(self, ggv: GGV) -> None:
        self.scale = ggv.grip_scale
        grid = ggv.table_speed
        self.n = grid.size
        self.inv_dv = 1.0 / float(grid[1] - grid[0])
        self.vmax = float(grid[-1])
        self.p = ggv.table_x.size
        self.lateral = [ggv.table_lateral[s].tolist() for s in (0, 1)]
        self.drive = [ggv.table_drive[s].ravel().tolist() for s in (0, 1)]
        self.braking = [ggv.table_braking[s].ravel().tolist() for s in (0, 1)]

    def limit(self, table: list[float], speed: float, kappa_abs: float, side: int) -> float:
        """A drive or braking limit at (V, |κ|) on a side [m/s^2]."""
        pos = speed * self.inv_dv
        if pos >= self.n - 1:
            pos = self.n - 1.000000001
        i = int(pos)
        w = pos - i
        lat = self.lateral[side]
        ay_max = (lat[i] + w * (lat[i + 1] - lat[i])) * self.scale
        ay = speed * speed * kappa_abs
        rho = ay / ay_max if ay_max > 0.0 else 1.0
        if rho > 1.0:
            rho = 1.0
        xp = (1.0 - math.sqrt(1.0 - rho)) * (self.p - 1)
        j = int(xp)
        if j >= self.p - 1:
            j = self.p - 2
        z = xp - j
        b = i * self.p + j
        c = b + self.p
        lo = table[b] + z * (table[b + 1] - table[b])
        hi = table[c] + z * (table[c + 1] - table[c])
        return (lo + w * (hi - lo)) * self.scale


def cornering_speed(ggv: GGV, curvature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cornering limit V with V² |κ| = a_y,max(V) per node [m/s], and whether it is the top-speed
    cap (no speed up to the top speed reaches |κ|)."""
    k = np.abs(np.asarray(curvature, dtype=float))
    side = (np.asarray(curvature) < 0).astype(int)
    grid = ggv.table_speed
    dv = float(grid[1] - grid[0])
    out = np.full(k.shape, ggv.top_speed)
    capped = np.ones(k.shape, dtype=bool)
    for s in (0, 1):
        a = ggv.grip_scale * ggv.table_lateral[s]
        with np.errstate(divide="ignore"):
            reach = np.where(grid > 0, a / grid**2, np.inf)
        running = np.minimum.accumulate(reach)  # first crossing = crossing of the running min
        mine = np.flatnonzero((side == s) & (k > 0))
        j = np.searchsorted(-running, -k[mine], side="right")
        inside = j < grid.size
        mine, j = mine[inside], j[inside]
        v0, a0, a1 = grid[j - 1], a[j - 1], a[j]
        kk = k[mine]
        # a0 + (a1 - a0) t = |κ| (v0 + dv t)²: the root in [0, 1], in the stable form.
        qa, qb, qc = kk * dv**2, 2 * kk * v0 * dv - (a1 - a0), kk * v0**2 - a0
        disc = np.sqrt(np.maximum(qb**2 - 4 * qa * qc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(qb + disc > 0, -2 * qc / (qb + disc), 1.0)
        out[mine] = v0 + dv * np.clip(t, 0.0, 1.0)
        capped[mine] = False
    return out, capped


def _forward(
    look: _Lookup,
    u: list[float],
    ulim: list[float],
    kappa: list[float],
    side: list[int],
    h: float,
) -> None:
    """Forward sweep in place: u[i+1] = min(limit, Heun step with the drive limit)."""
    table = look.drive
    f = look.limit
    for i in range(len(u) - 1):
        ui = u[i]
        a1 = f(table[side[i]], math.sqrt(ui), kappa[i], side[i])
        cap = ulim[i + 1]
        pred = ui + 2.0 * h * a1
        pred = cap if pred > cap else (0.0 if pred < 0.0 else pred)
        a2 = f(table[side[i + 1]], math.sqrt(pred), kappa[i + 1], side[i + 1])
        nxt = ui + h * (a1 + a2)
        u[i + 1] = cap if nxt > cap else (0.0 if nxt < 0.0 else nxt)


def _backward(
    look: _Lookup,
    u: list[float],
    ulim: list[float],
    kappa: list[float],
    side: list[int],
    h: float,
) -> None:
    """Backward sweep in place: u[i] = min(u[i], Heun step back with the braking limit)."""
    table = look.braking
    f = look.limit
    for i in range(len(u) - 2, -1, -1):
        un = u[i + 1]
        b1 = f(table[side[i + 1]], math.sqrt(un), kappa[i + 1], side[i + 1])
        cap = u[i] if u[i] < ulim[i] else ulim[i]
        pred = un - 2.0 * h * b1
        pred = cap if pred > cap else pred
        b2 = f(table[side[i]], math.sqrt(pred), kappa[i], side[i])
        prev = un - h * (b1 + b2)
        u[i] = cap if prev > cap else prev


def quasi_steady_lap(track: Track, ggv: GGV, *, start_speed: float = 0.0) -> LapSolution:
    """The quasi-steady-state lap of a g-g-V on a track.

    Parameters
    ----------
    track : The path (closed or open).
    ggv : The car's g-g-V (`lap_envelope.build_ggv`), possibly scaled.
    start_speed : Speed at s = 0 of an open track [m/s] (ignored when closed).
    """
    kappa = track.curvature
    n = kappa.size
    h = track.mesh
    vlim, capped = cornering_speed(ggv, kappa)
    look = _Lookup(ggv)
    if track.closed:
        unique = n - 1
        first = int(np.argmin(vlim[:unique]))
        order = (first + np.arange(n)) % unique
    else:
        order = np.arange(n)
    k_abs = np.abs(kappa[order]).tolist()
    side = (kappa[order] < 0).astype(int).tolist()
    ulim = (vlim[order] ** 2).tolist()
    start = ulim[0] if track.closed else min(float(start_speed) ** 2, ulim[0])
    sweeps = 0
    while True:
        sweeps += 1
        forward = [start] + [0.0] * (n - 1)
        _forward(look, forward, ulim, k_abs, side, h)
        final = list(forward)
        _backward(look, final, ulim, k_abs, side, h)
        if not track.closed:
            break
        agree = abs(final[0] - final[-1]) <= AGREEMENT * max(final[0], final[-1], 1e-12)
        if agree or sweeps >= MAX_CLOSED_SWEEPS:
            break
        start = min(final[0], final[-1])
    u_rot = np.array(final)
    uf_rot = np.array(forward)
    u = np.empty(n)
    uf = np.empty(n)
    if track.closed:
        u[order[:-1]], uf[order[:-1]] = u_rot[:-1], uf_rot[:-1]
        u[-1], uf[-1] = u[0], uf[0]
    else:
        u, uf = u_rot, uf_rot
    speed = np.sqrt(np.maximum(u, 0.0))
    ay = speed**2 * kappa
    ulim_all = vlim**2
    tol = 1e-9 * np.maximum(ulim_all, 1.0)
    on_limit = u >= ulim_all - tol
    braking = ~on_limit & (u < uf - tol)
    drive = ~on_limit & ~braking
    pt = ggv.powertrain_limited(speed, ay)
    limit = np.where(
        on_limit,
        np.where(capped, "top_speed", "lateral"),
        np.where(braking, "brakes", np.where(pt, "powertrain", "drive")),
    )
    at = np.where(
        braking,
        ggv.braking_limit(speed, ay),
        np.where(drive, ggv.drive_limit(speed, ay), 0.0),
    )
    mean = 0.5 * (speed[1:] + speed[:-1])
    with np.errstate(divide="ignore"):
        dt = np.where(mean > 0, np.diff(track.distance) / mean, np.inf)
    time = np.concatenate([[0.0], np.cumsum(dt)])
    return LapSolution(
        distance=track.distance,
        speed=speed,
        time=time,
        tangential_accel=at,
        lateral_accel=ay,
        curvature=kappa,
        limit=[str(x) for x in limit],
        cornering_speed=vlim,
        extrapolated=ggv.extrapolated(speed),
        closed=track.closed,
        sweeps=sweeps,
        start_speed=float(speed[0]),
    )


# -- sectors and states ---------------------------------------------------------------------------
def sector_times(track: Track, lap: LapSolution) -> list[dict[str, Any]]:
    """`{"index", "start_m", "time_s"}` per sector."""
    starts = sector_starts(track)
    index = [int(np.searchsorted(track.distance, s0)) for _, s0 in starts]
    ends = [*index[1:], track.distance.size - 1]
    return [
        {"index": k, "start_m": s0, "time_s": float(lap.time[b] - lap.time[a])}
        for (k, s0), a, b in zip(starts, index, ends, strict=True)
    ]


def lap_states(
    vehicle: Vehicle,
    lap: LapSolution,
    ggv: GGV | None = None,
    *,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """The trimmed car state at every node's (V, a_y, a_t), vectorised over the lap.

    Each node is trimmed (`cornerlab.trim.trim`) from the g-g-V's boundary trims as first guess
    (when `ggv` is given), at the scales of STATE_SCALES in turn; `target_scale` says which one
    held. A node slower than MIN_STATE_SPEED, or without a trim at any scale, is flagged
    (`converged` false, its state NaN, `status` saying why), never raised.
    """
    from cornerlab.solver.model import VehicleModel
    from cornerlab.trim import TRIM_STATUS_NAMES, trim

    model = VehicleModel(vehicle)
    n = lap.speed.size
    beta = np.full(n, np.nan)
    steer = np.full(n, np.nan)
    roll = np.full(n, np.nan)
    throttle = np.full(n, np.nan)
    fz = np.full((n, 4), np.nan)
    converged = np.zeros(n, dtype=bool)
    scale_used = np.full(n, np.nan)
    status = ["too_slow"] * n
    guess: tuple[np.ndarray, np.ndarray] | None = None
    if ggv is not None:
        guess = ggv.trim_guess(lap.speed, lap.tangential_accel, lap.lateral_accel)
    todo = np.flatnonzero(lap.speed >= MIN_STATE_SPEED)
    for scale in STATE_SCALES:
        if not todo.size:
            break
        check_cancelled(cancelled)
        res = trim(
            model,
            lap.speed[todo],
            scale * lap.lateral_accel[todo],
            tangential_accel=scale * lap.tangential_accel[todo],
            beta0=None if guess is None else guess[0][todo],
            steer0=None if guess is None else guess[1][todo],
        )
        ok = res.converged
        for i, code in zip(todo, res.status, strict=True):
            status[i] = TRIM_STATUS_NAMES.get(int(code), str(code))
        hit = todo[ok]
        beta[hit], steer[hit] = res.beta[ok], res.steer[ok]
        roll[hit], throttle[hit] = res.points.roll[ok], res.points.throttle[ok]
        fz[hit] = res.points.fz[ok]
        converged[hit] = True
        scale_used[hit] = scale
        todo = todo[~ok]
    return {
        "beta_deg": beta * DEG_PER_RAD,
        "steer_deg": steer * DEG_PER_RAD,
        "roll_deg": roll * DEG_PER_RAD,
        "throttle": throttle,
        "fz_N": fz,
        "converged": converged,
        "status": status,
        "target_scale": scale_used,
        "converged_share": float(np.mean(converged)),
    }


# -- the result -----------------------------------------------------------------------------------
def lap_channels(track: Track, lap: LapSolution) -> dict[str, Any]:
    """The `channels` block of a lap result."""
    return {
        "distance_m": lap.distance,
        "time_s": lap.time,
        "speed_mps": lap.speed,
        "speed_kph": lap.speed * KPH_PER_MPS,
        "ax_mps2": lap.tangential_accel,
        "ay_mps2": lap.lateral_accel,
        "curvature_1pm": lap.curvature,
        "limit": lap.limit,
        "cornering_speed_mps": lap.cornering_speed,
        "extrapolated": lap.extrapolated,
        "sector": track.sector,
        "x_m": track.x,
        "y_m": track.y,
    }


def lap_metrics(lap: LapSolution, sectors: list[dict[str, Any]]) -> dict[str, Any]:
    """Flat scalars of a lap, for comparisons and studies."""
    seg = np.diff(lap.time)
    node_share = {}
    for name in LIMITS:
        mask = np.array([x == name for x in lap.limit[:-1]])
        node_share[f"time_share_{name}"] = float(np.sum(seg[mask]) / lap.lap_time)
    out: dict[str, Any] = {
        "lap_time_s": lap.lap_time,
        "max_speed_kph": float(np.max(lap.speed) * KPH_PER_MPS),
        "min_speed_kph": float(np.min(lap.speed) * KPH_PER_MPS),
        "mean_speed_kph": float(lap.distance[-1] / lap.lap_time * KPH_PER_MPS),
        **node_share,
    }
    for s in sectors:
        out[f"sector_{s['index']}_time_s"] = s["time_s"]
    return out


def lap_result(
    vehicle: Vehicle,
    track: Track,
    *,
    ggv: GGV | None = None,
    start_speed_kph: float = 0.0,
    states: bool = False,
    speeds_kph: list[float] | None = None,
    speed_count: int = DEFAULT_SPEED_COUNT,
    ax_levels: int = DEFAULT_AX_LEVELS,
    measured: Any = None,
    setup_name: str = "",
    setup_sha256: str = "",
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> dict[str, Any]:
    """The lap result JSON of SPEC §8 (numpy inside; see cli.common.to_jsonable).

    Parameters
    ----------
    vehicle : The car.
    track : The path.
    ggv : A g-g-V already built for this car (default: built here).
    start_speed_kph : Speed at the start of an open track [km/h].
    states : Add the trimmed car state at every node.
    speeds_kph : Envelope speeds [km/h] (default the lap speed set).
    speed_count : Envelopes of the default speed set.
    ax_levels : Tangential levels per envelope.
    measured : A `track.MeasuredLap` to compare with (default: the track's own, if logged).
    """
    from cornerlab.lap_compare import compare_measured

    def part(lo: float, hi: float) -> Progress | None:
        return None if progress is None else (lambda f: progress(lo + (hi - lo) * f))

    if ggv is None:
        ggv = build_ggv(
            vehicle,
            speeds=None if speeds_kph is None else np.asarray(speeds_kph) * MPS_PER_KPH,
            speed_count=speed_count,
            ax_levels=ax_levels,
            progress=part(0.0, 0.8 if states else 0.95),
            cancelled=cancelled,
        )
    check_cancelled(cancelled)
    start = float(start_speed_kph) * MPS_PER_KPH
    warnings = list(track.warnings) + list(ggv.warnings)
    if not track.closed and start > ggv.top_speed:
        raise ValueError(
            f"start_speed_kph must be <= the top speed {ggv.top_speed * KPH_PER_MPS:.1f} km/h "
            f"(got {start_speed_kph:g})"
        )
    lap = quasi_steady_lap(track, ggv, start_speed=start)
    if not track.closed and lap.start_speed < start * (1 - 1e-9):
        warnings.append(
            f"the start speed {start_speed_kph:g} km/h is above what the path allows at s = 0; "
            f"the lap starts at {lap.start_speed * KPH_PER_MPS:.1f} km/h"
        )
    if track.closed and lap.sweeps >= MAX_CLOSED_SWEEPS:
        warnings.append("the closed lap's start and end speeds did not agree")
    if np.any(lap.extrapolated):
        warnings.append(
            f"{int(np.count_nonzero(lap.extrapolated))} nodes lie outside the envelopes' speed "
            f"range ({ggv.speeds[0] * KPH_PER_MPS:.1f} .. {ggv.speeds[-1] * KPH_PER_MPS:.1f} "
            "km/h); their loop is held (see docs/analysis.md)"
        )
    sectors = sector_times(track, lap)
    result: dict[str, Any] = {
        "kind": "lap",
        "solver_version": SOLVER_VERSION,
        "setup": {
            "name": setup_name or vehicle.name,
            "sha256": setup_sha256,
            "tyre_sha256": list(vehicle.tyre_hashes),
        },
        "track": track_json(track),
        "params": {
            "mesh_m": track.mesh,
            "closed": track.closed,
            "start_speed_kph": None if track.closed else float(start_speed_kph),
            "states": bool(states),
            "speeds_kph": (ggv.speeds * KPH_PER_MPS).tolist(),
            "ax_levels": int(ax_levels),
        },
        "lap_time_s": lap.lap_time,
        "sectors": sectors,
        "channels": lap_channels(track, lap),
        "envelope": {
            "speeds_kph": ggv.speeds * KPH_PER_MPS,
            "top_speed_kph": ggv.top_speed * KPH_PER_MPS,
            "lateral_limit_mps2": ggv.lateral[:, :, int(np.flatnonzero(ggv.fractions == 0)[0])],
            "drive_limit_mps2": ggv.drive,
            "braking_limit_mps2": ggv.braking,
            "grip_scale": ggv.grip_scale,
        },
        "metrics": lap_metrics(lap, sectors),
        "sweeps": lap.sweeps,
        "warnings": warnings,
    }
    if states:
        check_cancelled(cancelled)
        if progress is not None:
            progress(0.85)
        result["states"] = lap_states(vehicle, lap, ggv, cancelled=cancelled)
    log = measured if measured is not None else track.measured
    if log is not None:
        check_cancelled(cancelled)
        result["measured"] = compare_measured(log, track, ggv, lap)
        result["metrics"]["grip_factor"] = result["measured"]["grip_factor"]
    if progress is not None:
        progress(1.0)
    return result
