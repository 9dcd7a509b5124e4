"""Handling summary (SPEC §6): single-track figures in the linear range and the circular test.

The single-track (bicycle) model uses the axle cornering stiffnesses of the tyre model at the
static wheel loads, C_F and C_R, and gives the understeer gradient
K = (m / L) (b / C_F - a / C_R) [rad/(m/s^2)], the characteristic speed sqrt(L / K) (K > 0) or the
critical speed sqrt(-L / K) (K < 0), and the yaw-rate gain r / delta = (V / L) / (1 + K V^2 / L).
The steady-state circular test (ISO 4138, constant radius) uses the full model instead: trimmed
points (N = 0) on a circle of radius R at increasing speed, steer against ay = V^2 / R up to the
limit, and the full model's understeer gradient dδ/d(ay) from its linear range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.solver.model import VehicleModel
from cornerlab.trim import TrimResult, trim_circle
from cornerlab.tyre import TyreModel
from cornerlab.units import kph_to_mps
from cornerlab.vehicle import GRAVITY, Vehicle

SLIP_STEP = 1e-4
"""Central-difference step of the slip angle for cornering stiffness [rad]: the MF Fy is
smooth at alpha = 0, so the truncation error is O(h^2) ~ 1e-8 relative."""
CIRCLE_STEP_G = 0.05
"""Lateral-acceleration step of the circular test [g]."""
CIRCLE_CHUNK = 8
"""Targets trimmed per batch while walking up to the limit (continuation from the last ones)."""
CIRCLE_MAX_G = 4.0
GIVE_UP = 3
"""Consecutive failed targets that end the walk up the steer curve."""
LINEAR_RANGE_G = 0.4
"""Upper end of the linear range for the full model's understeer gradient [g] (ISO 4138 uses
the low-ay part of the steer curve)."""
DEFAULT_RADII_M = (40.0, 100.0)
DEFAULT_GAIN_SPEEDS_KPH = tuple(float(v) for v in np.arange(20.0, 260.0, 20.0))


def static_wheel_loads(vehicle: Vehicle) -> np.ndarray:
    """Static wheel loads FL, FR, RL, RR at rest (no aero) [N]."""
    m = vehicle.mass
    length = vehicle.wheelbase
    front = m.total * GRAVITY * vehicle.cg_to_rear_axle / length
    rear = m.total * GRAVITY * m.cg_to_front_axle / length
    return np.array([front / 2, front / 2, rear / 2, rear / 2])


def _axle_stiffness(model: TyreModel, load: float, camber: float) -> float:
    """Cornering stiffness of a pair of wheels at `load` each with chassis camber [N/rad].

    The solver evaluates both wheels with the left-side model, the right one mirrored: the left
    wheel sits at ISO inclination -camber, the right at +camber, mirrored to -camber, and the
    mirror flips both alpha and Fy, so the pair is twice the left wheel; Fy = -C alpha.
    """
    h = SLIP_STEP
    f = model.forces(
        np.full(2, load),
        np.zeros(2),
        np.array([h, -h]),
        np.full(2, -camber),
        side="left",
        moments=False,
    )
    return float(-2.0 * (f.fy[0] - f.fy[1]) / (2 * h))


@dataclass(frozen=True)
class SingleTrack:
    """Linear single-track figures of a vehicle."""

    weight_front: float
    """Static front weight share b / L [-]."""
    cornering_stiffness_front: float
    """Front axle cornering stiffness at static load [N/rad]."""
    cornering_stiffness_rear: float
    """Rear axle cornering stiffness at static load [N/rad]."""
    understeer_gradient: float
    """K = (m / L)(b / C_F - a / C_R) [rad/(m/s^2)]."""

    def characteristic_speed(self, wheelbase: float) -> float:
        """sqrt(L / K) for an understeering car [m/s] (NaN otherwise)."""
        k = self.understeer_gradient
        return float(np.sqrt(wheelbase / k)) if k > 0 else np.nan

    def critical_speed(self, wheelbase: float) -> float:
        """sqrt(-L / K) for an oversteering car [m/s] (NaN otherwise)."""
        k = self.understeer_gradient
        return float(np.sqrt(-wheelbase / k)) if k < 0 else np.nan


def single_track(vehicle: Vehicle) -> SingleTrack:
    """Static weight distribution, axle cornering stiffnesses and the understeer gradient."""
    loads = static_wheel_loads(vehicle)
    c_f = _axle_stiffness(vehicle.tyres.front, float(loads[0]), vehicle.front.static_camber)
    c_r = _axle_stiffness(vehicle.tyres.rear, float(loads[2]), vehicle.rear.static_camber)
    m = vehicle.mass.total
    length = vehicle.wheelbase
    a, b = vehicle.mass.cg_to_front_axle, vehicle.cg_to_rear_axle
    k = m / length * (b / c_f - a / c_r)
    return SingleTrack(b / length, c_f, c_r, k)


def yaw_rate_gain(wheelbase: float, understeer_gradient: float, speed: ArrayLike) -> np.ndarray:
    """Steady-state yaw-rate gain r / delta = (V / L) / (1 + K V^2 / L) [1/s].

    Parameters
    ----------
    wheelbase : L [m].
    understeer_gradient : K [rad/(m/s^2)].
    speed : V [m/s]; beyond an oversteering car's critical speed the gain is NaN (unstable).
    """
    v = np.asarray(speed, dtype=float)
    denominator = 1.0 + understeer_gradient * v**2 / wheelbase
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denominator > 0, v / wheelbase / denominator, np.nan)


@dataclass(frozen=True)
class CircularTest:
    """Steer against lateral acceleration on a circle of fixed radius (trimmed full model)."""

    radius: float
    """R [m]."""
    lateral_accel: np.ndarray
    """ay = V^2 / R [m/s^2]."""
    speed: np.ndarray
    """V [m/s]."""
    steer: np.ndarray
    """Mean road-wheel angle at trim [rad]."""
    beta: np.ndarray
    """Body slip at trim [rad]."""
    throttle: np.ndarray
    roll: np.ndarray
    """Body roll, ISO [rad]."""
    limit: float
    """Largest ay with a trim reached from low ay [m/s^2]."""
    understeer_gradient: float
    """Slope dδ/d(ay) of the linear range (ay <= LINEAR_RANGE_G) [rad/(m/s^2)]."""


def _extrapolate(ay: list[float], values: list[float], targets: np.ndarray) -> np.ndarray:
    """Linear extrapolation from the last two converged points (constant from one)."""
    if len(ay) >= 2 and ay[-1] != ay[-2]:
        slope = (values[-1] - values[-2]) / (ay[-1] - ay[-2])
        return values[-1] + slope * (targets - ay[-1])
    return np.full(targets.shape, values[-1])


def circular_test(
    vehicle: Vehicle | VehicleModel,
    radius: float,
    *,
    step: float = CIRCLE_STEP_G * GRAVITY,
    cancelled: Cancelled | None = None,
) -> CircularTest:
    """Walk up the steer curve of a constant-radius test to the limit, then refine the limit.

    Targets ay = step, 2 step, ... are trimmed CIRCLE_CHUNK at a time, each batch started from
    the extrapolated steer and slip of the last converged ones; GIVE_UP failures in a row end
    the walk, and two batched passes narrow the limit between the last success and them.
    """
    if not np.isfinite(radius) or radius <= 0:
        raise ValueError("radius must be finite and > 0 m")
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    results: list[tuple[float, float, float, float, float]] = []

    def run(targets: np.ndarray) -> TrimResult:
        past_ay = [r[0] for r in results]
        if not results:
            return trim_circle(model, radius, np.sqrt(targets * radius))
        beta0 = _extrapolate(past_ay, [r[2] for r in results], targets)
        steer0 = _extrapolate(past_ay, [r[1] for r in results], targets)
        return trim_circle(model, radius, np.sqrt(targets * radius), beta0=beta0, steer0=steer0)

    def keep(res: TrimResult, targets: np.ndarray, chosen: np.ndarray) -> None:
        p = res.points
        for i in np.flatnonzero(chosen):
            results.append(
                (
                    float(targets[i]),
                    float(res.steer[i]),
                    float(res.beta[i]),
                    float(p.throttle[i]),
                    float(p.roll[i]),
                )
            )

    start = step
    failed_at = np.nan
    while start <= CIRCLE_MAX_G * GRAVITY:
        check_cancelled(cancelled)
        targets = start + step * np.arange(CIRCLE_CHUNK)
        res = run(targets)
        ok = res.converged
        keep(res, targets, ok)
        # The walk ends at a run of GIVE_UP failures: an isolated failure is a point the
        # solver missed (trims above it converge), not the limit.
        tail = int(np.argmax(ok[::-1])) if np.any(ok) else ok.size
        if tail >= GIVE_UP or not np.any(ok):
            failed_at = float(targets[ok.size - tail])
            break
        start = float(targets[-1] + step)
    # Narrow the limit between the last success and the failure run after it.
    lo = max((r[0] for r in results), default=0.0)
    hi = failed_at
    for _ in range(2):
        if not np.isfinite(hi):
            break
        check_cancelled(cancelled)
        targets = lo + (hi - lo) * np.arange(1, CIRCLE_CHUNK + 1) / (CIRCLE_CHUNK + 1)
        res = run(targets)
        ok = res.converged
        first_fail = int(np.argmax(~ok)) if np.any(~ok) else ok.size
        keep(res, targets, np.arange(ok.size) < first_fail)
        if first_fail > 0:
            lo = float(targets[first_fail - 1])
        if first_fail < ok.size:
            hi = float(targets[first_fail])
    arr = np.array(results, dtype=float).reshape(-1, 5)
    order = np.argsort(arr[:, 0])
    arr = arr[order]
    ay, steer = arr[:, 0], arr[:, 1]
    linear = ay <= LINEAR_RANGE_G * GRAVITY
    gradient = np.nan
    if np.count_nonzero(linear) >= 2:
        gradient = float(np.polyfit(ay[linear], steer[linear], 1)[0])
    return CircularTest(
        radius=float(radius),
        lateral_accel=ay,
        speed=np.sqrt(ay * radius),
        steer=steer,
        beta=arr[:, 2],
        throttle=arr[:, 3],
        roll=arr[:, 4],
        limit=float(ay[-1]) if ay.size else np.nan,
        understeer_gradient=gradient,
    )


@dataclass(frozen=True)
class HandlingSummary:
    """The handling summary of a vehicle: linear figures and the circular tests."""

    single_track: SingleTrack
    static_loads: np.ndarray
    """Static wheel loads FL, FR, RL, RR [N]."""
    gain_speeds: np.ndarray
    """Speeds of the yaw-rate gain curve [m/s]."""
    gain: np.ndarray
    """Yaw-rate gain r / delta at each speed [1/s] (NaN beyond a critical speed)."""
    circles: list[CircularTest]


def handling_summary(
    vehicle: Vehicle,
    *,
    radii: ArrayLike = DEFAULT_RADII_M,
    gain_speeds: ArrayLike | None = None,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> HandlingSummary:
    """Single-track figures, the yaw-rate gain curve and a circular test per radius.

    Parameters
    ----------
    vehicle : The vehicle.
    radii : Circle radii of the steady-state circular test [m].
    gain_speeds : Speeds of the yaw-rate gain curve [m/s]; default 20..240 km/h.
    progress, cancelled : Progress over the circles; cancel check.
    """
    radius = np.atleast_1d(np.asarray(radii, dtype=float))
    speeds = (
        kph_to_mps(DEFAULT_GAIN_SPEEDS_KPH)
        if gain_speeds is None
        else np.atleast_1d(np.asarray(gain_speeds, dtype=float))
    )
    st = single_track(vehicle)
    model = VehicleModel(vehicle)
    circles = []
    for n, r in enumerate(radius):
        check_cancelled(cancelled)
        circles.append(circular_test(model, float(r), cancelled=cancelled))
        if progress is not None:
            progress((n + 1) / radius.size)
    return HandlingSummary(
        single_track=st,
        static_loads=static_wheel_loads(vehicle),
        gain_speeds=np.asarray(speeds, dtype=float),
        gain=yaw_rate_gain(vehicle.wheelbase, st.understeer_gradient, speeds),
        circles=circles,
    )
