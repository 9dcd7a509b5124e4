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

from cornerlab.lap_envelope import DEFAULT_AX_LEVELS, DEFAULT_SPEED_COUNT, GGV, build_ggv
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.track import MeasuredLap, Track, sector_starts, track_json
from cornerlab.units import DEG_PER_RAD, KPH_PER_MPS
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
    from cornerlab.trim import BRANCH_STABLE, TRIM_STATUS_NAMES, trim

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
    # With the g-g-V's trims as guesses, Newton from them alone first: a node's trim lies on
    # the branch of the envelope trim it was interpolated from, and the trim solver's search
    # of both branches (a beta x steer grid per node) costs ~10x more. Only the nodes that
    # fail, or land on the unstable branch (where the search prefers a stable trim if one
    # exists, as everywhere else), get the search.
    searches = (False, True) if guess is not None else (True,)
    passes = [(scale, search) for scale in STATE_SCALES for search in searches]
    for scale, search in passes:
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
            search=search,
        )
        ok = res.converged if search else res.converged & (res.branch == BRANCH_STABLE)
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


@dataclass(frozen=True)
class LapRun:
    """A lap and what came with it: the g-g-V, sectors, states, the measured comparison."""

    track: Track
    ggv: GGV
    lap: LapSolution
    sectors: list[dict[str, Any]]
    warnings: list[str]
    states: dict[str, Any] | None = None
    measured: dict[str, Any] | None = None


def run_lap(
    vehicle: Vehicle,
    track: Track,
    *,
    ggv: GGV | None = None,
    start_speed: float = 0.0,
    states: bool = False,
    speeds: np.ndarray | None = None,
    speed_count: int = DEFAULT_SPEED_COUNT,
    ax_levels: int = DEFAULT_AX_LEVELS,
    measured: MeasuredLap | None = None,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> LapRun:
    """The car's lap on a track, from its setup to the states along it.

    Parameters
    ----------
    vehicle : The car.
    track : The path.
    ggv : A g-g-V already built for this car (default: built here, `build_ggv`).
    start_speed : Speed at the start of an open track [m/s].
    states : Trim the car at every node (`lap_states`).
    speeds : Envelope speeds [m/s] (default the lap speed set, `lap_speeds`).
    speed_count : Envelopes of the default speed set.
    ax_levels : Tangential levels per envelope.
    measured : A measured lap to compare with (default: the track's own, if logged).

    Raises
    ------
    ValueError naming `start_speed_kph` when an open track's start speed is above the top
    speed; EnvelopeError when no envelope can be built.
    """
    from cornerlab.lap_compare import compare_measured

    def part(lo: float, hi: float) -> Progress | None:
        return None if progress is None else (lambda f: progress(lo + (hi - lo) * f))

    if ggv is None:
        ggv = build_ggv(
            vehicle,
            speeds=speeds,
            speed_count=speed_count,
            ax_levels=ax_levels,
            progress=part(0.0, 0.8 if states else 0.95),
            cancelled=cancelled,
        )
    check_cancelled(cancelled)
    warnings = list(track.warnings) + list(ggv.warnings)
    if not track.closed and start_speed > ggv.top_speed:
        raise ValueError(
            f"start_speed_kph must be <= the top speed {ggv.top_speed * KPH_PER_MPS:.1f} km/h "
            f"(got {start_speed * KPH_PER_MPS:g})"
        )
    lap = quasi_steady_lap(track, ggv, start_speed=start_speed)
    if not track.closed and lap.start_speed < start_speed * (1 - 1e-9):
        warnings.append(
            f"the start speed {start_speed * KPH_PER_MPS:.1f} km/h is above what the path "
            f"allows at s = 0; the lap starts at {lap.start_speed * KPH_PER_MPS:.1f} km/h"
        )
    if track.closed and lap.sweeps >= MAX_CLOSED_SWEEPS:
        warnings.append("the closed lap's start and end speeds did not agree")
    if np.any(lap.extrapolated):
        warnings.append(
            f"{int(np.count_nonzero(lap.extrapolated))} nodes lie outside the envelopes' speed "
            f"range ({ggv.speeds[0] * KPH_PER_MPS:.1f} .. {ggv.speeds[-1] * KPH_PER_MPS:.1f} "
            "km/h); their loop is held (see docs/analysis.md)"
        )
    state_block = None
    if states:
        if progress is not None:
            progress(0.85)
        state_block = lap_states(vehicle, lap, ggv, cancelled=cancelled)
    log = measured if measured is not None else track.measured
    comparison = None
    if log is not None:
        check_cancelled(cancelled)
        scale = ggv.grip_scale
        start = lap.start_speed
        comparison = compare_measured(
            log,
            lap,
            lambda grip: quasi_steady_lap(track, ggv.scaled(grip * scale), start_speed=start),
        )
    if progress is not None:
        progress(1.0)
    return LapRun(
        track=track,
        ggv=ggv,
        lap=lap,
        sectors=sector_times(track, lap),
        warnings=warnings,
        states=state_block,
        measured=comparison,
    )


def lap_json(run: LapRun) -> dict[str, Any]:
    """The lap's keys of the result JSON of SPEC §8, extended (numpy arrays inside); the `lap`
    kind (`cornerlab.kinds.lap`) writes the provenance and `params` around them."""
    ggv, lap = run.ggv, run.lap
    zero = int(np.flatnonzero(ggv.fractions == 0)[0])
    metrics = lap_metrics(lap, run.sectors)
    body: dict[str, Any] = {
        "track": track_json(run.track),
        "lap_time_s": lap.lap_time,
        "sectors": run.sectors,
        "channels": lap_channels(run.track, lap),
        "envelope": {
            "speeds_kph": ggv.speeds * KPH_PER_MPS,
            "top_speed_kph": ggv.top_speed * KPH_PER_MPS,
            "lateral_limit_mps2": ggv.grip_scale * ggv.lateral[0, :, zero],
            "lateral_limit_right_mps2": ggv.grip_scale * ggv.lateral[1, :, zero],
            "drive_limit_mps2": ggv.grip_scale * ggv.drive,
            "braking_limit_mps2": ggv.grip_scale * ggv.braking,
            "grip_scale": ggv.grip_scale,
        },
        "metrics": metrics,
        "sweeps": lap.sweeps,
        "warnings": run.warnings,
    }
    if run.states is not None:
        body["states"] = run.states
    if run.measured is not None:
        body["measured"] = run.measured
        metrics["grip_factor"] = run.measured["grip_factor"]
    return body
