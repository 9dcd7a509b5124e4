"""Steady-state cornering solver (SPEC §5), after Pucheta et al. (IMSD 2016).

`solve_points` broadcasts its inputs (speed, body slip, steer, throttle or tangential
acceleration) and solves every point at once; each point reports `converged`, its `status`, the
iteration count and its largest residual. A point without equilibrium is NaN with a status,
never an exception.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.solver.core import (
    CONVERGED,
    MAX_ITERATIONS,
    NOT_FINITE,
    STALLED,
    STATUS_NAMES,
    STEER_RANGE,
    THROTTLE_LIMIT,
    TIPPED,
    WHEEL_SPIN,
    Method,
    solve_flat,
)
from cornerlab.solver.model import PointInputs, VehicleModel
from cornerlab.vehicle import GRAVITY, Vehicle

__all__ = [
    "CONVERGED",
    "MAX_ITERATIONS",
    "NOT_FINITE",
    "STALLED",
    "STATUS_NAMES",
    "STEER_RANGE",
    "THROTTLE_LIMIT",
    "TIPPED",
    "WHEEL_SPIN",
    "OperatingPoints",
    "solve_points",
]


@dataclass(frozen=True)
class OperatingPoints:
    """Solved operating points; point arrays have the broadcast input shape S, wheel arrays
    S + (4,) in the order FL, FR, RL, RR. Non-converged points are NaN."""

    speed: np.ndarray
    """CG speed V [m/s]."""
    beta: np.ndarray
    """Body slip angle [rad]."""
    steer: np.ndarray
    """Mean front road-wheel angle [rad]."""
    converged: np.ndarray
    status: np.ndarray
    """Status code per point (see STATUS_NAMES)."""
    iterations: np.ndarray
    residual: np.ndarray
    """Largest scaled residual [-]."""
    yaw_rate: np.ndarray
    """Yaw rate r [rad/s]."""
    lateral_accel: np.ndarray
    """ay = V r, perpendicular to the velocity [m/s^2]."""
    tangential_accel: np.ndarray
    """a_t along the velocity [m/s^2]."""
    ax_vehicle: np.ndarray
    """CG acceleration along the vehicle x axis [m/s^2]."""
    ay_vehicle: np.ndarray
    """CG acceleration along the vehicle y axis [m/s^2]."""
    throttle: np.ndarray
    """Throttle/brake command u [-]."""
    yaw_moment: np.ndarray
    """Yaw moment about the CG N [N m]."""
    roll: np.ndarray
    """Body roll, ISO (positive = leaning right) [rad]."""
    heave_front: np.ndarray
    """Front ride-height change [m]."""
    heave_rear: np.ndarray
    """Rear ride-height change [m]."""
    fz: np.ndarray
    """Wheel loads [N]."""
    fx: np.ndarray
    """Tyre longitudinal forces in vehicle axes [N]."""
    fy: np.ndarray
    """Tyre lateral forces in vehicle axes [N]."""
    mz: np.ndarray
    """Aligning moments [N m]."""
    alpha: np.ndarray
    """Slip angles, ISO-W [rad]."""
    kappa: np.ndarray
    """Longitudinal slip ratios [-]."""
    gamma: np.ndarray
    """Inclination angles, ISO-W [rad]."""
    theta: np.ndarray
    """Total wheel angles (steer, Ackermann, toe) [rad]."""
    wheel_torque: np.ndarray
    """Drive (+) torque each wheel receives from its differential [N m]."""
    wheel_angular_speed: np.ndarray
    """Wheel angular speed Omega = (1 + kappa) v_x / R_e [rad/s]."""
    wheel_lift: np.ndarray
    """True per wheel where it carries no load."""
    diff_state: np.ndarray
    """Differential state per axle (front, rear): 0 open, 1 locked, 2/3 slipping."""
    rack: np.ndarray
    """Rack travel [m] (NaN without a steer table or rack input)."""
    wheel_travel: np.ndarray
    """Suspension travel per wheel, positive in bump [m]."""
    table_clamped: np.ndarray
    """True where a table was read outside its range (clamped, not extrapolated)."""
    tyre_warning: np.ndarray
    """True where a loaded tyre's longitudinal slip stiffness is <= 0 at free rolling: the
    tyre data are used outside their valid range."""

    @property
    def lateral_accel_g(self) -> np.ndarray:
        return self.lateral_accel / GRAVITY


def _as_float(value: ArrayLike | None) -> np.ndarray:
    return np.asarray(np.nan if value is None else value, dtype=float)


def _product_grid(shape: tuple[int, ...], given: list[np.ndarray]) -> tuple[int, int] | None:
    """The broadcast shape when it is a 2-D grid over which each input varies along one axis at
    most (as from `beta[:, None]` and `steer[None, :]`): neighbouring points are then neighbours
    in the inputs, which the solve's continuation starts need (`solve_flat`); else None."""
    if len(shape) != 2:
        return None
    # A 1-D input broadcasts along the last axis: it varies along that axis alone.
    if any(v.ndim == 2 and min(v.shape) > 1 for v in given):
        return None
    return (shape[0], shape[1])


def solve_points(
    vehicle: Vehicle | VehicleModel,
    speed: ArrayLike,
    beta: ArrayLike,
    steer: ArrayLike | None = None,
    *,
    rack: ArrayLike | None = None,
    throttle: ArrayLike | None = None,
    tangential_accel: ArrayLike | None = None,
    method: Method = "fast",
    restarts: bool = True,
    chunk: int = 0,
    progress: Callable[[float], None] | None = None,
) -> OperatingPoints:
    """Solve steady-state operating points.

    Parameters
    ----------
    vehicle : The vehicle (or a prepared VehicleModel).
    speed : CG speed V [m/s], > 0.
    beta : Body slip angle [rad].
    steer : Mean front road-wheel angle [rad] (with a steer table: at zero wheel travel).
    rack : Rack travel, positive steering left [m]; replaces `steer`. A steer or rack input
        beyond the front steer table's range is a point with status STEER_RANGE (NaN).
    throttle : Fixed command u in [-1, 1] [-]; a_t is solved.
    tangential_accel : Target a_t [m/s^2]; u is solved. Exactly one of the two.
    method : "fast" (vectorised Newton) or "reference" (one point at a time, scipy).
    restarts : False skips the yaw-rate-scan restart and the LSD slipping-state fallback for
        points the first solve did not converge: for straight-line points (beta = steer = 0)
        they have nothing to find, and a point without equilibrium then costs one Newton run.
    chunk : A grid solved by continuation (`solve_flat`): the points other than its knots in
        Newton calls of about this many points (0: one), for the memory of a call's arrays.
    progress : Called with the share of such a grid's first stage done, before each call.

    Returns
    -------
    OperatingPoints with the broadcast shape of the inputs.
    """
    if (throttle is None) == (tangential_accel is None):
        raise ValueError("give exactly one of throttle and tangential_accel")
    if (steer is None) == (rack is None):
        raise ValueError("give exactly one of steer and rack")
    if method not in ("fast", "reference"):
        raise ValueError(f"method must be 'fast' or 'reference' (got {method!r})")
    model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
    given = [_as_float(v) for v in (speed, beta, steer, rack, throttle, tangential_accel)]
    arrays = np.broadcast_arrays(*given)
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    sp, be, de, ra, u, at = flat
    if np.any(~np.isfinite(sp)) or np.any(sp <= 0):
        raise ValueError("speed must be finite and > 0 m/s")
    if not np.all(np.isfinite(be)) or np.any(np.abs(be) >= np.pi / 2):
        raise ValueError("beta must be finite and within +-90 deg")
    if rack is None:
        if not np.all(np.isfinite(de)) or np.any(np.abs(de) >= np.pi / 2):
            raise ValueError("steer must be finite and within +-90 deg")
        ra = (
            model.rack_from_steer(de) if model.steer_table is not None else np.full_like(de, np.nan)
        )
        outside = np.zeros(sp.size, dtype=bool)
        if model.steer_table is not None:
            # Beyond the steer table's range: flagged (the table is never extrapolated); the
            # point is solved at the table's edge only to keep the arrays whole.
            outside = ~np.isfinite(ra)
            edge = np.clip(de, model.mean_steer_axis[0], model.mean_steer_axis[-1])
            de = np.where(outside, edge, de)
            ra = model.rack_from_steer(de)
    else:
        if not np.all(np.isfinite(ra)):
            raise ValueError("rack must be finite")
        de = model.steer_from_rack(ra)
        outside = ~np.isfinite(de)
        if np.any(outside):
            assert model.steer_table is not None
            ra = np.where(outside, np.clip(ra, model.rack_axis[0], model.rack_axis[-1]), ra)
            de = model.steer_from_rack(ra)
    target_accel = tangential_accel is not None
    if target_accel:
        if np.any(~np.isfinite(at)):
            raise ValueError("tangential_accel must be finite")
    elif np.any(~np.isfinite(u)) or np.any(np.abs(u) > 1):
        raise ValueError("throttle must be within [-1, 1]")
    inputs = PointInputs(sp, be, de, ra, u, at, target_accel)
    sol, ev = solve_flat(
        model,
        inputs,
        method,
        restarts=restarts,
        grid=_product_grid(shape, given),
        chunk=chunk,
        progress=progress,
    )
    sol.status[outside] = STEER_RANGE
    sol.converged[outside] = False

    ok = sol.converged
    bad = ~ok

    def point(a: np.ndarray) -> np.ndarray:
        a = np.where(bad, np.nan, a.astype(float))
        return a.reshape(shape)

    def wheel(a: np.ndarray) -> np.ndarray:
        a = np.where(bad[:, None], np.nan, a.astype(float))
        return a.reshape((*shape, 4))

    mv = model
    yaw = (mv.x * ev.fy - mv.y * ev.fx).sum(axis=1) + ev.mz.sum(axis=1)
    return OperatingPoints(
        speed=sp.reshape(shape),
        beta=be.reshape(shape),
        steer=de.reshape(shape),
        converged=ok.reshape(shape),
        status=sol.status.reshape(shape),
        iterations=sol.iterations.reshape(shape),
        residual=sol.residual.reshape(shape),
        yaw_rate=point(ev.yaw_rate),
        lateral_accel=point(sp * ev.yaw_rate),
        tangential_accel=point(ev.tangential_accel),
        ax_vehicle=point(ev.ax),
        ay_vehicle=point(ev.ay),
        throttle=point(ev.throttle),
        yaw_moment=point(yaw),
        roll=point(ev.loads.roll),
        heave_front=point(ev.loads.heave_front),
        heave_rear=point(ev.loads.heave_rear),
        fz=wheel(ev.loads.fz),
        fx=wheel(ev.fx),
        fy=wheel(ev.fy),
        mz=wheel(ev.mz),
        alpha=wheel(ev.alpha),
        kappa=wheel(ev.kappa),
        gamma=wheel(ev.gamma),
        theta=wheel(ev.theta),
        wheel_torque=wheel(ev.wheel_torque),
        wheel_angular_speed=wheel(ev.omega),
        wheel_lift=(ev.loads.wheel_lift & ok[:, None]).reshape((*shape, 4)),
        diff_state=sol.diff_state.reshape((*shape, 2)),
        rack=ra.reshape(shape),
        wheel_travel=wheel(ev.loads.wheel_travel),
        table_clamped=(ev.table_clamped & ok).reshape(shape),
        tyre_warning=(
            sol.tyre_warning if sol.tyre_warning is not None else np.zeros(sp.size, dtype=bool)
        ).reshape(shape),
    )
