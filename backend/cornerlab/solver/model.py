"""The steady-state equations of one operating point, evaluated for many points at once.

Unknowns per point (SPEC §5): x = [r, q, kappa_FL, kappa_FR, kappa_RL, kappa_RR] with r the
yaw rate [rad/s] and q the tangential acceleration a_t [m/s^2] when the throttle u is given,
or u [-] when a_t is the target. Residuals, all scaled to be dimensionless:

0. lateral: (sum of tyre forces perpendicular to the velocity - m V r) / (m g)
1. tangential: (sum of tyre forces along the velocity - drag - m a_t) / (m g)
2-5. per axle, two wheel equations: undriven wheels carry no torque; a differential delivers
   tau_Sigma to its two wheels and either splits it equally (open), keeps equal spin (locked)
   or slips at its locking limit (LSD second stage).

The wheel torque needed to hold a wheel's spin is tau_i = Fx_i R_l,i - My_i (My < 0 resists
forward rolling); the differential supplies t_i = tau_i - tau_brake,i.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cornerlab import driveline
from cornerlab.aero import aero_loads
from cornerlab.steering import ackermann_angles, toe_angles
from cornerlab.suspension import LoadState, wheel_loads
from cornerlab.tyre import TyreModel
from cornerlab.vehicle import GRAVITY, Vehicle

N_UNKNOWNS = 6
LATERAL, TANGENTIAL = 0, 1


@dataclass(frozen=True)
class PointInputs:
    """Inputs of M operating points, every array of shape (M,)."""

    speed: np.ndarray
    """CG speed V [m/s]."""
    beta: np.ndarray
    """Body slip angle beta [rad]."""
    steer: np.ndarray
    """Mean front road-wheel angle delta [rad]."""
    throttle: np.ndarray
    """Command u [-] (used when `target_accel` is False)."""
    tangential_accel: np.ndarray
    """Target a_t [m/s^2] (used when `target_accel` is True)."""
    target_accel: bool
    """True: a_t is given and u is solved; False: u is given and a_t is solved."""

    def take(self, index: np.ndarray) -> PointInputs:
        return PointInputs(
            speed=self.speed[index],
            beta=self.beta[index],
            steer=self.steer[index],
            throttle=self.throttle[index],
            tangential_accel=self.tangential_accel[index],
            target_accel=self.target_accel,
        )


@dataclass
class Evaluation:
    """Everything one evaluation of the equations computes; arrays (M,) or (M, 4)."""

    residual: np.ndarray
    yaw_rate: np.ndarray
    tangential_accel: np.ndarray
    throttle: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    loads: LoadState
    theta: np.ndarray
    alpha: np.ndarray
    kappa: np.ndarray
    gamma: np.ndarray
    fx: np.ndarray
    """Tyre forces in vehicle axes [N]."""
    fy: np.ndarray
    mz: np.ndarray
    f_perp: np.ndarray
    f_tan: np.ndarray
    wheel_torque: np.ndarray
    """Torque the differential (or nothing) must supply per wheel, t_i [N m]."""
    omega: np.ndarray
    """Wheel spin [rad/s]."""
    drag: np.ndarray
    drive_front: np.ndarray
    drive_rear: np.ndarray


class VehicleModel:
    """Precomputed constants of a vehicle and the vectorised equations."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.mass = vehicle.mass.total
        self.weight = self.mass * GRAVITY
        self.x = vehicle.wheel_x
        self.y = vehicle.wheel_y
        self.radius = vehicle.tyres.unloaded_radius
        self.torque_scale = self.weight * self.radius / 4.0
        self.diffs = (vehicle.differential_front, vehicle.differential_rear)
        share = driveline.front_drive_share(vehicle)
        self.driven = (share > 0.0, share < 1.0)
        self.static_camber = np.array(
            [
                vehicle.front.static_camber,
                vehicle.front.static_camber,
                vehicle.rear.static_camber,
                vehicle.rear.static_camber,
            ]
        )
        self.camber_gain = np.array(
            [
                vehicle.front.camber_per_roll,
                vehicle.front.camber_per_roll,
                vehicle.rear.camber_per_roll,
                vehicle.rear.camber_per_roll,
            ]
        )
        # ISO-W inclination is positive with the wheel top toward -y; chassis camber is
        # negative with the top inboard, so gamma = -camber on the left and +camber on the right.
        self.side_sign = np.array([-1.0, 1.0, -1.0, 1.0])

    # -- pieces that depend only on the inputs ------------------------------------------
    def steer_angles(self, steer: np.ndarray) -> np.ndarray:
        """Total wheel angles theta_i (steer, Ackermann, toe) [rad], shape (M, 4)."""
        v = self.vehicle
        left, right = ackermann_angles(
            steer, v.wheelbase, v.front.track, v.steering.ackermann_percent
        )
        toe_fl, toe_fr = toe_angles(v.front.static_toe)
        toe_rl, toe_rr = toe_angles(v.rear.static_toe)
        zero = np.zeros_like(left)
        return np.stack([left + toe_fl, right + toe_fr, zero + toe_rl, zero + toe_rr], axis=-1)

    def initial_guess(self, inputs: PointInputs) -> np.ndarray:
        """Kinematic (neutral-steer) yaw rate, zero slip ratios, zero a_t or a drag-balancing u."""
        m = inputs.speed.size
        x0 = np.zeros((m, N_UNKNOWNS))
        v = np.maximum(inputs.speed, 0.1)
        r = v * np.tan(inputs.steer) / self.vehicle.wheelbase
        # Keep the first guess inside a plausible grip range (|ay| <= 1.5 g).
        x0[:, 0] = np.clip(r, -1.5 * GRAVITY / v, 1.5 * GRAVITY / v)
        if inputs.target_accel:
            x0[:, 1] = 0.05
        else:
            x0[:, 1] = 0.0
        return x0

    # -- the equations ------------------------------------------------------------------
    def loads(self, inputs: PointInputs, yaw_rate: np.ndarray, a_t: np.ndarray) -> tuple:
        v = self.vehicle
        speed, beta = inputs.speed, inputs.beta
        cb, sb = np.cos(beta), np.sin(beta)
        ay_perp = speed * yaw_rate
        ax = a_t * cb - ay_perp * sb
        ay = a_t * sb + ay_perp * cb
        aero = aero_loads(v.aero, speed)
        loads = wheel_loads(v, ax, ay, aero.downforce_front, aero.downforce_rear, aero.drag * cb)
        return ax, ay, aero.drag, loads

    def evaluate(
        self,
        x: np.ndarray,
        inputs: PointInputs,
        diff_state: np.ndarray,
        *,
        moments: bool = False,
        cached: tuple | None = None,
    ) -> Evaluation:
        """Evaluate the equations at unknowns x (M, 6) with differential states (M, 2)."""
        v = self.vehicle
        r = x[:, 0]
        q = x[:, 1]
        kappa = x[:, 2:]
        if inputs.target_accel:
            a_t, u = inputs.tangential_accel, q
        else:
            a_t, u = q, inputs.throttle
        ax, ay, drag, loads = cached if cached is not None else self.loads(inputs, r, a_t)
        fz = loads.fz

        theta = self.steer_angles(inputs.steer)
        gamma = self.side_sign * self.static_camber + self.camber_gain * loads.roll[:, None]

        speed = inputs.speed[:, None]
        beta = inputs.beta[:, None]
        vx = speed * np.cos(beta) - r[:, None] * self.y
        vy = speed * np.sin(beta) + r[:, None] * self.x
        ct, st = np.cos(theta), np.sin(theta)
        vsx = vx * ct + vy * st
        vsy = -vx * st + vy * ct
        alpha = np.arctan(vsy / np.abs(vsx))

        fxw, fyw, myw, mzw = self._tyres(fz, kappa, alpha, gamma, vsx, moments)

        kt = v.tyres.vertical_stiffness
        r_loaded = np.maximum(self.radius - fz / kt, 0.5 * self.radius)
        if not (v.tyres.front.has_rolling_resistance and v.tyres.rear.has_rolling_resistance):
            rr = -v.tyres.rolling_resistance_coefficient * fz * r_loaded * np.sign(vsx)
            has = np.array(
                [v.tyres.front.has_rolling_resistance] * 2
                + [v.tyres.rear.has_rolling_resistance] * 2
            )
            myw = np.where(has, myw, rr)
        torque_needed = fxw * r_loaded - myw

        torques = driveline.axle_torques(v, u, inputs.speed)
        wheel_torque = torque_needed - torques.brake
        # A lifted wheel has no ground force; tie its spin to its torque so the wheel equations
        # stay regular (the point is flagged as wheel-lift).
        lifted = fz <= 0.0
        wheel_torque = np.where(lifted, self.torque_scale * kappa, wheel_torque)
        r_effective = self.radius - (self.radius - r_loaded) / 3.0
        omega = (1.0 + kappa) * vsx / r_effective

        fx = fxw * ct - fyw * st
        fy = fxw * st + fyw * ct
        cb, sb = np.cos(beta), np.sin(beta)
        f_perp = -fx * sb + fy * cb
        f_tan = fx * cb + fy * sb

        res = self.residuals(
            f_perp,
            f_tan,
            wheel_torque,
            omega,
            r,
            a_t,
            drag,
            inputs.speed,
            torques.drive_front,
            torques.drive_rear,
            diff_state,
        )
        return Evaluation(
            residual=res,
            yaw_rate=r,
            tangential_accel=a_t,
            throttle=u,
            ax=ax,
            ay=ay,
            loads=loads,
            theta=theta,
            alpha=alpha,
            kappa=kappa,
            gamma=gamma,
            fx=fx,
            fy=fy,
            mz=mzw,
            f_perp=f_perp,
            f_tan=f_tan,
            wheel_torque=wheel_torque,
            omega=omega,
            drag=drag,
            drive_front=torques.drive_front,
            drive_rear=torques.drive_rear,
        )

    def _tyres(
        self,
        fz: np.ndarray,
        kappa: np.ndarray,
        alpha: np.ndarray,
        gamma: np.ndarray,
        speed: np.ndarray,
        moments: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tyre forces in wheel axes, (M, 4) each: Fx, Fy, My, Mz.

        Each axle's model is evaluated once for both wheels: the right wheel is the mirror
        image of the left (SPEC §2), Fy(a, k, g) -> -Fy(-a, k, -g), Mz likewise.
        """
        out = [np.empty_like(fz) for _ in range(4)]
        mirror = np.array([1.0, -1.0])
        models: tuple[TyreModel, TyreModel] = (self.vehicle.tyres.front, self.vehicle.tyres.rear)
        for axle, model in enumerate(models):
            cols = slice(2 * axle, 2 * axle + 2)
            f = model.forces(
                fz[:, cols],
                kappa[:, cols],
                alpha[:, cols] * mirror,
                gamma[:, cols] * mirror,
                speed=np.abs(speed[:, cols]),
                side="left",
                moments=moments,
            )
            out[0][:, cols] = f.fx
            out[1][:, cols] = f.fy * mirror
            out[2][:, cols] = f.my
            out[3][:, cols] = f.mz * mirror
        return out[0], out[1], out[2], out[3]

    def residuals(
        self,
        f_perp: np.ndarray,
        f_tan: np.ndarray,
        wheel_torque: np.ndarray,
        omega: np.ndarray,
        yaw_rate: np.ndarray,
        a_t: np.ndarray,
        drag: np.ndarray,
        speed: np.ndarray,
        drive_front: np.ndarray,
        drive_rear: np.ndarray,
        diff_state: np.ndarray,
        *,
        linear_only: bool = False,
    ) -> np.ndarray:
        """Scaled residuals (M, 6). `linear_only` drops the terms that do not depend on the
        per-wheel quantities (used to assemble the Jacobian's slip-ratio columns)."""
        m = f_perp.shape[0]
        res = np.empty((m, N_UNKNOWNS))
        res[:, LATERAL] = f_perp.sum(axis=1)
        res[:, TANGENTIAL] = f_tan.sum(axis=1)
        if not linear_only:
            res[:, LATERAL] -= self.mass * speed * yaw_rate
            res[:, TANGENTIAL] -= self.mass * a_t + drag
        res[:, :2] /= self.weight
        ts = self.torque_scale
        for axle, drive in enumerate((drive_front, drive_rear)):
            i, j = 2 * axle, 2 * axle + 1
            row = 2 + 2 * axle
            diff = self.diffs[axle]
            if not self.driven[axle] or diff is None:
                res[:, row] = wheel_torque[:, i] / ts
                res[:, row + 1] = wheel_torque[:, j] / ts
                continue
            total = wheel_torque[:, i] + wheel_torque[:, j]
            res[:, row] = (total if linear_only else total - drive) / ts
            state = diff_state[:, axle]
            dt = wheel_torque[:, i] - wheel_torque[:, j]
            spin = (omega[:, i] - omega[:, j]) * self.radius / np.maximum(speed, 0.1)
            if linear_only:
                slip_term = dt / ts
            else:
                limit = driveline.locking_limit(diff, drive)
                limit = np.where(np.isfinite(limit), limit, 0.0)
                sign = np.where(state == driveline.SLIP_POSITIVE, 1.0, -1.0)
                slip_term = (dt - sign * limit) / ts
            res[:, row + 1] = np.where(
                state == driveline.LOCKED,
                spin,
                np.where(state == driveline.OPEN, dt / ts, slip_term),
            )
        return res
