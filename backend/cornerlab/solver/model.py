"""The steady-state equations of one operating point, evaluated for many points at once.

Unknowns per point (SPEC §5): x = [r, q, kappa_FL, kappa_FR, kappa_RL, kappa_RR, n] with r the
yaw rate [rad/s], q the tangential acceleration a_t [m/s^2] when the throttle u is given, or u
[-] when a_t is the target, and n the yaw moment of the tyres' lateral forces about the CG
[N m], which sets each axle's roll-centre force (geometric transfer). Residuals, all scaled to
be dimensionless:

0. lateral: (sum of tyre forces perpendicular to the velocity - m V r) / (m g)
1. tangential: (sum of tyre forces along the velocity - drag - m a_t) / (m g)
2-5. per axle, two wheel equations: undriven wheels carry no torque; a differential delivers
   tau_Sigma to its two wheels and either splits it equally (open), keeps equal spin (locked)
   or slips at its locking limit (LSD second stage).
6. lateral-force moment: (n - sum x_i Fy_i) / (m g L).

The wheel torque needed to hold a wheel's spin is tau_i = Fx_i R_l,i - My_i (My < 0 resists
forward rolling); the differential supplies t_i = tau_i - tau_brake,i. Each axle's roll-centre
force is its own lateral force less its unsprung inertia, F_y,axle - m_u ay: with the lateral
balance, m_s,F ay + n / L at the front and m_s,R ay - n / L at the rear, so the loads depend on
the accelerations and n, never on kappa directly.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from cornerlab import driveline
from cornerlab.steering import ackermann_angles, toe_angles
from cornerlab.suspension import (
    ChassisStart,
    KinematicLinearisation,
    LoadState,
    chassis_iterates,
    chassis_loads,
    roll_centre_forces,
)
from cornerlab.tables import Table1D, Table2D, TableSet1D, bilinear_stack, locate_many
from cornerlab.tyre import MagicFormulaTyre, TyreModel
from cornerlab.vehicle import GRAVITY, Vehicle

N_UNKNOWNS = 7

LATERAL, TANGENTIAL = 0, 1
KAPPA = slice(2, 6)
"""Columns of the four slip ratios in x."""
MOMENT = 6
"""Column of the lateral-force yaw moment n in x (and row of its residual)."""


@dataclass(frozen=True)
class PointInputs:
    """Inputs of M operating points, every array of shape (M,)."""

    speed: np.ndarray
    """CG speed V [m/s]."""
    beta: np.ndarray
    """Body slip angle beta [rad]."""
    steer: np.ndarray
    """Mean front road-wheel angle delta [rad] (at zero wheel travel when a steer table is used)."""
    rack: np.ndarray
    """Rack travel, positive steering left [m]; what the steer table is read at."""
    throttle: np.ndarray
    """Command u [-] (used when `target_accel` is False)."""
    tangential_accel: np.ndarray
    """Target a_t [m/s^2] (used when `target_accel` is True)."""
    target_accel: bool
    """True: a_t is given and u is solved; False: u is given and a_t is solved."""


@dataclass
class TyreLinearisation:
    """The tyre forces of one evaluation in wheel axes and their partials, so that a nearby
    evaluation (a Jacobian column) can take them to first order instead of calling the tyres.
    Speed is held: it is a parameter of the tyre model, not a variable."""

    inputs: np.ndarray
    """(M, 4, 4): Fz [N], kappa [-], alpha [rad], gamma [rad] per wheel (last axis)."""
    forces: np.ndarray
    """(M, 4, 3): Fx, Fy, My in wheel axes per wheel (My from the tyre model, zero without)."""
    partials: np.ndarray
    """(M, 4, 4, 3): d(Fx, Fy, My) / d(Fz, kappa, alpha, gamma) per wheel."""

    def at(
        self, fz: np.ndarray, kappa: np.ndarray, alpha: np.ndarray, gamma: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fx, Fy, My (k M, 4) at other inputs (k M, 4), to first order: k blocks of M rows,
        block j's row i about this linearisation's row i (the Jacobian's stacked columns), with
        no copy of the partials per block."""
        m = self.forces.shape[0]
        blocks = fz.shape[0] // m if m else 1
        f = np.empty((blocks, m, 4, 3))
        f[...] = self.forces
        term = np.empty_like(f)
        for k, value in enumerate((fz, kappa, alpha, gamma)):
            delta = value.reshape(blocks, m, 4) - self.inputs[..., k]
            np.multiply(self.partials[:, :, k], delta[..., None], out=term)
            f += term
        f = f.reshape(blocks * m, 4, 3)
        return f[..., 0], f[..., 1], f[..., 2]

    def at_slip(self, kappa: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fx, Fy, My (M, 4) at other slip ratios only, to first order: `at` without the terms
        whose input did not move (each adds p * 0, nothing but the sign of a zero force)."""
        f = self.forces + self.partials[:, :, 1] * (kappa - self.inputs[..., 1])[..., None]
        return f[..., 0], f[..., 1], f[..., 2]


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
    drive_spin: np.ndarray
    """Drive spin Omega_d of the driven wheels (driveline.drive_spin) [rad/s]."""
    lateral_moment: np.ndarray
    """The unknown n, yaw moment of the lateral forces that sets the roll-centre forces [N m]."""
    drag: np.ndarray
    drive_front: np.ndarray
    drive_rear: np.ndarray
    table_clamped: np.ndarray
    """True where any table (kinematics, springs, anti-roll bar, roll centre, aero map) was read
    outside its range (clamped)."""
    kinematics_clamped: np.ndarray
    cos_beta: np.ndarray
    """cos and sin of the body slip angle (M,), and of the wheel angles (M, 4), and each
    wheel's speed along its own heading (M, 4) [m/s]: what `slip_response` and
    `tyre_response` would otherwise form again from the same inputs."""
    sin_beta: np.ndarray
    cos_theta: np.ndarray
    sin_theta: np.ndarray
    wheel_vx: np.ndarray
    tyre: TyreLinearisation | None = None
    """The tyres' forces and partials, when the evaluation was asked for them (`partials`)."""

    @property
    def same_accelerations(self) -> tuple[Any, ...]:
        """What an evaluation at the same accelerations reuses (`evaluate(cached=...)`)."""
        return (
            self.ax,
            self.ay,
            self.drag,
            self.loads,
            self.theta,
            self.gamma,
            self.kinematics_clamped,
        )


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
        self.moment_scale = self.weight * vehicle.wheelbase
        self.diffs = (vehicle.differential_front, vehicle.differential_rear)
        share = driveline.front_drive_share(vehicle)
        self.driven = (share > 0.0, share < 1.0)
        self.spin_weights = driveline.drive_spin_weights(vehicle)
        """Weights c_i of the drive spin (`driveline.drive_spin`), formed once."""
        tyres = vehicle.tyres
        self.tyre_rolling_resistance = np.array(
            [tyres.front.has_rolling_resistance] * 2 + [tyres.rear.has_rolling_resistance] * 2
        )
        """Per wheel: True where the tyre model gives My (else the coefficient's)."""
        self.all_rolling_resistance = bool(np.all(self.tyre_rolling_resistance))
        # ISO-W inclination is positive with the wheel top toward -y; chassis camber is
        # negative with the top inboard, so gamma = -camber on the left and +camber on the right.
        self.side_sign = np.array([-1.0, 1.0, -1.0, 1.0])
        # Both axles in one tyre call when they run the same tyre: a call's cost is mostly its
        # ~180 array operations, whatever the number of wheels.
        self.shared_tyre = _same_tyre(vehicle.tyres.front, vehicle.tyres.rear)
        calls: tuple[tuple[TyreModel, slice], ...] = (
            ((tyres.front, slice(0, 4)),)
            if self.shared_tyre
            else ((tyres.front, slice(0, 2)), (tyres.rear, slice(2, 4)))
        )
        self.tyre_groups: tuple[tuple[TyreModel, slice, np.ndarray], ...] = tuple(
            (model, cols, _MIRROR[cols]) for model, cols in calls
        )
        """(model, wheel columns, mirror sign per wheel) of each tyre call (`_tyres`)."""
        self.chassis_iterates = chassis_iterates(vehicle)
        """True when the chassis solve is an iteration that a warm start helps (tables or an
        aero map); the closed form ignores one, so none is prepared."""
        ft = vehicle.front.tables
        self.front_kinematics = ft.kinematics if ft is not None else None
        self.rear_tables = vehicle.rear.tables
        kin = self.front_kinematics
        self.front_lookups = _front_lookups(kin) if kin is not None else []
        """The front kinematic tables' lookups, planned once (`kinematics`)."""
        self.front_destinations = [lookup.destinations() for lookup in self.front_lookups]
        rear: list[tuple[int, Table1D]] = []
        rt = self.rear_tables
        for first, table in (
            (4, None if rt is None else rt.toe),
            (8, None if rt is None else rt.camber),
        ):
            if table is not None:
                rear += [(first, table), (first + 1, table)]
        self.rear_columns = np.array([col for col, _ in rear], int)
        """Columns of `_WheelSettings.values` the rear tables fill (RL, RR; even = left)."""
        self.rear_set = TableSet1D([t for _, t in rear]) if rear else None
        """The rear toe and camber tables, one lookup for both wheels."""
        self.static_toe = np.repeat([vehicle.front.static_toe, vehicle.rear.static_toe], 2)
        self.static_camber = np.repeat([vehicle.front.static_camber, vehicle.rear.static_camber], 2)
        # Camber gain per body roll: a table's camber is relative to the body (gain 1).
        gain = np.repeat([vehicle.front.camber_per_roll, vehicle.rear.camber_per_roll], 2)
        for lookup in self.front_lookups:
            if "camber" in lookup.quantities:
                for side, _ in lookup.placements:
                    gain[side] = 1.0
        if self.rear_tables is not None and self.rear_tables.camber is not None:
            gain[2:] = 1.0
        self.kinematic_gain = gain
        """Camber gain per body roll per wheel [-]."""
        self.kinematic_tables = bool(self.front_lookups) or (
            self.rear_tables is not None
            and (self.rear_tables.toe is not None or self.rear_tables.camber is not None)
        )
        """True when a kinematic table (front or rear) is given."""
        self.steer_table = kin.steer_left if kin is not None else None
        if self.steer_table is not None:
            # Mean road-wheel angle against rack travel at zero wheel travel, for converting a
            # steer input to the rack position the table is read at.
            rack = np.linspace(self.steer_table.y[0], self.steer_table.y[-1], 2001)
            self.rack_axis: np.ndarray = rack
            """Rack travel samples of the steer table [m]."""
            left, right = self._table_steer(np.zeros_like(rack), np.zeros_like(rack), rack)
            self.mean_steer_axis: np.ndarray = 0.5 * (left + right)
            """Mean road-wheel angle at those rack travels, zero wheel travel [rad]."""
            if not np.all(np.diff(self.mean_steer_axis) > 0):
                raise ValueError(
                    "suspension.front.tables.steer: the mean road-wheel angle must increase with "
                    "rack travel"
                )

    # -- steering ------------------------------------------------------------------------
    def _table_steer(
        self, travel_left: np.ndarray, travel_right: np.ndarray, rack: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Left and right road-wheel angles from the steer tables [rad]."""
        kin = self.front_kinematics
        assert kin is not None and kin.steer_left is not None
        left, _ = kin.steer_left(travel_left, rack)
        if kin.steer_right is not None:
            right, _ = kin.steer_right(travel_right, rack)
        else:
            right = -kin.steer_left(travel_right, -rack)[0]
        return left, right

    def rack_from_steer(self, steer: np.ndarray) -> np.ndarray:
        """Rack travel [m] giving the mean road-wheel angle `steer` [rad] at zero travel."""
        if self.steer_table is not None:
            return np.interp(steer, self.mean_steer_axis, self.rack_axis, left=np.nan, right=np.nan)
        return steer * self._rack_per_road_wheel()

    def steer_from_rack(self, rack: np.ndarray) -> np.ndarray:
        """Mean road-wheel angle [rad] at a rack travel [m] (zero wheel travel)."""
        if self.steer_table is not None:
            return np.interp(rack, self.rack_axis, self.mean_steer_axis, left=np.nan, right=np.nan)
        return rack / self._rack_per_road_wheel()

    def _rack_per_road_wheel(self) -> float:
        s = self.vehicle.steering
        if s.rack_travel_per_handwheel is None:
            raise ValueError(
                "rack travel needs steering.rack_travel_mm_per_rev or a front steer table"
            )
        return s.rack_travel_per_handwheel * s.ratio

    # -- pieces that depend only on the inputs ------------------------------------------
    def kinematics(
        self, inputs: PointInputs, loads: LoadState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wheel angles theta_i (steer, Ackermann, toe), ISO inclinations gamma_i [rad] and a
        clamped mask, shape (M, 4), (M, 4), (M,).

        Tables replace the linear coefficients where given: the front steer, camber and toe at
        (wheel travel, rack travel), the rear camber and toe at wheel travel. Table cambers are
        relative to the body, which adds its roll; the linear camber gain is per body roll.
        """
        if not self.kinematic_tables:
            return self._linear_kinematics(inputs, loads)
        parts = self._wheel_settings(inputs, loads.wheel_travel, slopes=False)
        theta, gamma = self._wheel_angles(parts.values, loads.roll)
        return theta, gamma, parts.clamped

    def _linear_kinematics(
        self, inputs: PointInputs, loads: LoadState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`kinematics` without kinematic tables: Ackermann steer, static toe and camber, the
        camber gain per body roll (per-wheel constants broadcast, contiguous arrays)."""
        v = self.vehicle
        left, right = ackermann_angles(
            inputs.steer, v.wheelbase, v.front.track, v.steering.ackermann_percent
        )
        toe_l, toe_r = toe_angles(self.static_toe[0::2])
        # Column by column (np.stack's Python calls); 0.0 + toe as the zero column plus toe.
        theta = np.empty((left.shape[0], 4))
        np.add(left, toe_l[0], out=theta[:, 0])
        np.add(right, toe_r[0], out=theta[:, 1])
        theta[:, 2] = 0.0 + toe_l[1]
        theta[:, 3] = 0.0 + toe_r[1]
        gamma = self.side_sign * self.static_camber + self.kinematic_gain * loads.roll[:, None]
        return theta, gamma, np.zeros(left.shape, dtype=bool)

    def _wheel_settings(
        self, inputs: PointInputs, travel: np.ndarray, *, slopes: bool
    ) -> _WheelSettings:
        """Front road-wheel steer angles, toe-in and chassis camber per wheel at the wheel
        travels (M, 4) [m], and with `slopes` their derivatives with respect to each wheel's
        own travel (zero where a table is read outside its range, which clamps)."""
        v = self.vehicle
        rack = inputs.rack
        n = rack.size
        clamped = np.zeros(n, dtype=bool)
        # Columns: steer left, right; toe FL, FR, RL, RR; camber FL, FR, RL, RR.
        values = np.empty((n, 10))
        values[:, 2:6] = self.static_toe
        values[:, 6:] = self.static_camber
        d_values = np.zeros((n, 10)) if slopes else None
        if self.front_kinematics is not None:
            values[:, :2] = np.nan
            for lookup, (columns, signs) in zip(
                self.front_lookups, self.front_destinations, strict=True
            ):
                # Every placement (side, mirrored) of one set of tables in one lookup.
                places = lookup.placements
                xs = [travel[:, side] for side, _ in places]
                ys = [-rack if mirrored else rack for _, mirrored in places]
                x = xs[0] if len(places) == 1 else np.concatenate(xs)
                y = ys[0] if len(places) == 1 else np.concatenate(ys)
                k = len(lookup.quantities)
                if lookup.stacked:
                    # Rows (k, places n) from the cells' polynomial form: each placement's
                    # quantity is a contiguous run of a row, written to its column.
                    value, d_value, _, out = bilinear_stack(lookup.tables)(x, y)
                    clamped |= np.any(out.reshape(len(places), n), axis=0)
                    for p in range(len(places)):
                        run = slice(p * n, (p + 1) * n)
                        for q in range(k):
                            column, sign = columns[p * k + q], signs[p * k + q]
                            values[:, column] = value[q, run] * sign
                            if d_values is not None:
                                d_values[:, column] = d_value[q, run] * sign
                    continue
                located, out = locate_many(list(lookup.tables), x, y)
                looked = np.stack([c.value() for c in located], axis=-1)
                clamped |= np.any(out.reshape(len(places), n), axis=0)
                # (placement n, quantity) rows to (n, placement quantity) columns.
                values[:, columns] = _by_point(looked, len(places), n, k) * signs
                if d_values is not None:
                    gx = np.stack([c.gradient()[0] for c in located], axis=-1)
                    d_values[:, columns] = _by_point(gx, len(places), n, k) * signs
        if self.steer_table is None:
            values[:, 0], values[:, 1] = ackermann_angles(
                inputs.steer, v.wheelbase, v.front.track, v.steering.ackermann_percent
            )
        rt = self.rear_tables
        if d_values is not None and self.rear_set is not None:
            # With slopes, the rear toe and camber tables at both rear wheels in one lookup.
            # Rows per table (`TableSet1D.value_and_slope_rows`), written column by column.
            cols = self.rear_columns
            value, slope, out = self.rear_set.value_and_slope_rows(travel.T[2 + cols % 2])
            slope = np.where(out, 0.0, slope)
            for row, col in enumerate(cols):
                values[:, col] = value[row]
                d_values[:, col] = slope[row]
            clamped |= np.any(out, axis=0)
        elif rt is not None:
            for col, table in ((4, rt.toe), (8, rt.camber)):
                if table is not None:
                    values[:, col : col + 2], out = table(travel[:, 2:])
                    clamped |= np.any(out, axis=1)
        return _WheelSettings(values, d_values, clamped)

    def _wheel_angles(self, values: np.ndarray, roll: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wheel angles theta and ISO inclinations gamma (M, 4) [rad] from the steer, toe and
        camber columns of `_WheelSettings.values` and the body roll [rad]."""
        left, right = values[:, 0], values[:, 1]
        toe = values[:, 2:6]
        # Each wheel's own toe-in (columns FL, FR, RL, RR): with bump-steer tables the two
        # wheels of an axle sit at different travels in roll, and their difference is the
        # axle's roll steer.
        toe_l, _ = toe_angles(toe[:, 0::2].T)
        _, toe_r = toe_angles(toe[:, 1::2].T)
        zero = np.zeros_like(left)
        theta = np.stack(
            [left + toe_l[0], right + toe_r[0], zero + toe_l[1], zero + toe_r[1]], axis=-1
        )
        gamma = self.side_sign * values[:, 6:] + self.kinematic_gain * roll[:, None]
        return theta, gamma

    def _kinematics_and_linearisation(
        self, inputs: PointInputs, loads: LoadState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, LoadState]:
        """`kinematics`, and the loads with the kinematic tables' linearisation added to their
        chassis linearisation (what the Jacobian's columns take the wheel angles from)."""
        lin = loads.linearisation
        parts = self._wheel_settings(inputs, loads.wheel_travel, slopes=True)
        theta, gamma = self._wheel_angles(parts.values, loads.roll)
        assert lin is not None and parts.slopes is not None
        kinematics = KinematicLinearisation.pack(
            parts.values, parts.slopes, loads.wheel_travel, parts.clamped
        )
        lin = dataclasses.replace(lin, kinematics=kinematics)
        return theta, gamma, parts.clamped, dataclasses.replace(loads, linearisation=lin)

    def _first_order_kinematics(
        self, kinematics: KinematicLinearisation, loads: LoadState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`kinematics` to first order about a linearisation at nearby wheel travels (the
        tables' slopes there, and their clamping)."""
        theta, gamma = self._wheel_angles(kinematics.at(loads.wheel_travel), loads.roll)
        return theta, gamma, kinematics.clamped

    def initial_guess(self, inputs: PointInputs) -> np.ndarray:
        """Kinematic (neutral-steer) yaw rate, free rolling, and a_t = 0 or a light throttle."""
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
        # n = 0: the roll-centre forces start as each axle's share of the sprung inertia force.
        return x0

    # -- the equations ------------------------------------------------------------------
    def loads(
        self,
        inputs: PointInputs,
        yaw_rate: np.ndarray,
        a_t: np.ndarray,
        lateral_moment: np.ndarray,
        warm: LoadState | ChassisStart | None = None,
        *,
        first_order: bool = False,
        beta_terms: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, LoadState]:
        """CG accelerations in vehicle axes, drag and the chassis equilibrium (wheel loads);
        with `first_order` the chassis to first order about `warm`'s solve where it has one
        (`suspension.chassis_loads`). `beta_terms`: cos and sin of inputs.beta, if formed."""
        speed, beta = inputs.speed, inputs.beta
        cb, sb = (np.cos(beta), np.sin(beta)) if beta_terms is None else beta_terms
        ay_perp = speed * yaw_rate
        ax = a_t * cb - ay_perp * sb
        ay = a_t * sb + ay_perp * cb
        forces = roll_centre_forces(self.vehicle, ay, lateral_moment)
        loads = chassis_loads(
            self.vehicle,
            ax,
            ay,
            speed,
            cb,
            warm=warm,
            roll_centre_force=forces,
            first_order=first_order,
        )
        return ax, ay, loads.drag, loads

    def evaluate(
        self,
        x: np.ndarray,
        inputs: PointInputs,
        diff_state: np.ndarray,
        *,
        moments: bool = False,
        cached: tuple[Any, ...] | None = None,
        warm: LoadState | ChassisStart | None = None,
        partials: bool = False,
        linear: TyreLinearisation | None = None,
    ) -> Evaluation:
        """Evaluate the equations at unknowns x (M, 7) with differential states (M, 2).

        `partials` keeps the tyres' partial derivatives in `Evaluation.tyre`; with `linear`
        (those of a nearby evaluation) the tyre forces are taken to first order from it and no
        tyre is evaluated (no moments then), and so is the chassis about `warm` where that
        carries its solve's linearisation: what the Jacobian's columns need. x may stack
        several blocks of the rows of `linear` (`TyreLinearisation.at`).
        """
        v = self.vehicle
        r = x[:, 0]
        q = x[:, 1]
        kappa = x[:, KAPPA]
        n = x[:, MOMENT]
        if inputs.target_accel:
            a_t, u = inputs.tangential_accel, q
        else:
            a_t, u = q, inputs.throttle
        cos_beta, sin_beta = np.cos(inputs.beta), np.sin(inputs.beta)
        if cached is not None:
            # Same accelerations, so the same loads and the same kinematics.
            ax, ay, drag, loads, theta, gamma, kin_clamped = cached
        else:
            ax, ay, drag, loads = self.loads(
                inputs,
                r,
                a_t,
                n,
                warm,
                first_order=linear is not None,
                beta_terms=(cos_beta, sin_beta),
            )
            lin = loads.linearisation
            near = None if linear is None or warm is None else warm.linearisation
            if near is not None and near.kinematics is not None:
                # A Jacobian column: the wheel angles to first order too.
                theta, gamma, kin_clamped = self._first_order_kinematics(near.kinematics, loads)
            elif partials and lin is not None and self.kinematic_tables:
                theta, gamma, kin_clamped, loads = self._kinematics_and_linearisation(inputs, loads)
            else:
                theta, gamma, kin_clamped = self.kinematics(inputs, loads)
        fz = loads.fz

        cb, sb = cos_beta[:, None], sin_beta[:, None]
        ct, st = np.cos(theta), np.sin(theta)
        vx, vy = self._wheel_velocity(inputs, r, cb, sb)
        vsx = vx * ct + vy * st
        vsy = -vx * st + vy * ct
        alpha = np.arctan(vsy / np.abs(vsx))

        tyre = None
        if linear is not None:
            fxw, fyw, myw = linear.at(fz, kappa, alpha, gamma)
            mzw = np.zeros_like(fxw)
        else:
            fxw, fyw, myw, mzw, tyre = self._tyres(
                fz, kappa, alpha, gamma, vsx, moments, partials=partials
            )

        torque_needed, omega = self._wheel_terms(fz, kappa, vsx, fxw, myw)
        # The power limit acts at the wheels' real spin, so the drive torque depends on kappa.
        spin = omega @ self.spin_weights
        torques = driveline.axle_torques(v, u, spin)
        wheel_torque = self._wheel_torque(fz, kappa, torque_needed, torques.brake)
        fx, fy, f_perp, f_tan = _vehicle_forces(fxw, fyw, ct, st, cb, sb)

        res = self.residuals(
            f_perp,
            f_tan,
            fy,
            wheel_torque,
            omega,
            r,
            a_t,
            n,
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
            drive_spin=spin,
            lateral_moment=n,
            drag=drag,
            drive_front=torques.drive_front,
            drive_rear=torques.drive_rear,
            table_clamped=kin_clamped | loads.table_clamped,
            kinematics_clamped=kin_clamped,
            cos_beta=cos_beta,
            sin_beta=sin_beta,
            cos_theta=ct,
            sin_theta=st,
            wheel_vx=vsx,
            tyre=tyre,
        )

    def _wheel_velocity(
        self, inputs: PointInputs, r: np.ndarray, cb: np.ndarray, sb: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The wheels' velocity in vehicle axes, vx and vy (M, 4) [m/s], from the yaw rate
        [rad/s] and cos and sin of beta (M, 1)."""
        speed = inputs.speed[:, None]
        r_col = r[:, None]
        return speed * cb - r_col * self.y, speed * sb + r_col * self.x

    def _wheel_terms(
        self,
        fz: np.ndarray,
        kappa: np.ndarray,
        vsx: np.ndarray,
        fxw: np.ndarray,
        myw: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Torque to hold each wheel's spin, Fx R_l - My [N m], and the wheel spin [rad/s]."""
        v = self.vehicle
        kt = v.tyres.vertical_stiffness
        r_loaded = np.maximum(self.radius - fz / kt, 0.5 * self.radius)
        has = self.tyre_rolling_resistance
        if not self.all_rolling_resistance:
            rr = -v.tyres.rolling_resistance_coefficient * fz * r_loaded * np.sign(vsx)
            myw = np.where(has, myw, rr)
        torque_needed = fxw * r_loaded - myw
        r_effective = self.radius - (self.radius - r_loaded) / 3.0
        return torque_needed, (1.0 + kappa) * vsx / r_effective

    def _wheel_torque(
        self, fz: np.ndarray, kappa: np.ndarray, torque_needed: np.ndarray, brake: np.ndarray
    ) -> np.ndarray:
        """Torque the differential must supply per wheel [N m]."""
        # A lifted wheel has no ground force; tie its spin to its torque so the wheel equations
        # stay regular (the point is flagged as wheel-lift).
        return np.where(fz <= 0.0, self.torque_scale * kappa, torque_needed - brake)

    def slip_response(self, ev: Evaluation, kappa: np.ndarray) -> tuple[np.ndarray, ...]:
        """f_perp, f_tan, fy, wheel torque and spin (M, 4) of evaluation `ev` (which holds its
        tyre linearisation) with the slip ratios replaced by `kappa`, the tyres to first order.

        The slip ratios move neither the loads nor the kinematics nor the slip angles, so only
        the wheels' own terms are formed, as `evaluate(cached=..., linear=...)` forms them; the
        brake torques depend on the command only, and the velocity terms are ev's own. What
        the Jacobian's slip-ratio columns need.
        """
        assert ev.tyre is not None
        fz = ev.loads.fz
        # ev's own velocity terms: kappa moves none of them.
        cb, sb = ev.cos_beta[:, None], ev.sin_beta[:, None]
        ct, st, vsx = ev.cos_theta, ev.sin_theta, ev.wheel_vx
        fxw, fyw, myw = ev.tyre.at_slip(kappa)
        torque_needed, omega = self._wheel_terms(fz, kappa, vsx, fxw, myw)
        brake = driveline.brake_torques(self.vehicle, ev.throttle)
        wheel_torque = self._wheel_torque(fz, kappa, torque_needed, brake)
        _, fy, f_perp, f_tan = _vehicle_forces(fxw, fyw, ct, st, cb, sb)
        return f_perp, f_tan, fy, wheel_torque, omega

    def tyre_response(
        self, ev: Evaluation, kappa: np.ndarray, *, moments: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Wheel torques and aligning moments Mz (k M, 4) [N m] of evaluation `ev` (M rows) with
        the slip ratios replaced by `kappa` (k M, 4: k blocks of ev's rows), the tyres
        evaluated; Mz zero without `moments`.

        As `evaluate(cached=...)` forms them: the slip ratios move neither the loads nor the
        kinematics nor the slip angles, so only the tyres and the wheels' own terms are formed;
        the wheel speeds are ev's own.
        """
        m = ev.residual.shape[0]
        blocks = kappa.shape[0] // m if m else 1

        def tile(a: np.ndarray) -> np.ndarray:
            return a if blocks == 1 else np.tile(a, (blocks, 1))

        fz = tile(ev.loads.fz)
        vsx = tile(ev.wheel_vx)
        fxw, _, myw, mzw, _ = self._tyres(fz, kappa, tile(ev.alpha), tile(ev.gamma), vsx, moments)
        torque_needed, _ = self._wheel_terms(fz, kappa, vsx, fxw, myw)
        brake = tile(driveline.brake_torques(self.vehicle, ev.throttle))
        return self._wheel_torque(fz, kappa, torque_needed, brake), mzw

    def _tyres(
        self,
        fz: np.ndarray,
        kappa: np.ndarray,
        alpha: np.ndarray,
        gamma: np.ndarray,
        speed: np.ndarray,
        moments: bool,
        *,
        partials: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, TyreLinearisation | None]:
        """Tyre forces in wheel axes, (M, 4) each: Fx, Fy, My, Mz, and with `partials` their
        linearisation.

        The right wheels are the mirror images of the left (SPEC §2): each model is evaluated as
        a left tyre, Fy(a, k, g) -> -Fy(-a, k, -g), Mz likewise; so d/dalpha and d/dgamma of Fy
        keep their sign and its d/dFz and d/dkappa change it (Fx and My the other way round).
        Both axles are one call when they run the same tyre.
        """
        m = fz.shape[0]
        forces = np.empty((m, 4, 3))
        mz = np.empty((m, 4))
        slopes = np.empty((m, 4, 4, 3)) if partials else None
        for model, cols, sign in self.tyre_groups:
            args = (fz[:, cols], kappa[:, cols], alpha[:, cols] * sign, gamma[:, cols] * sign)
            wheel_speed = np.abs(speed[:, cols])
            if slopes is None:
                f = model.forces(*args, speed=wheel_speed, side="left", moments=moments)
            else:
                f, d = model.forces_and_derivatives(
                    *args, speed=wheel_speed, side="left", moments=moments
                )
                for k, (p, odd) in enumerate(((d.fx, False), (d.fy, True), (d.my, False))):
                    # odd (Fy): the value is mirrored; even (Fx, My): the inputs alpha, gamma.
                    slopes[:, cols, 0, k] = p.fz * sign if odd else p.fz
                    slopes[:, cols, 1, k] = p.kappa * sign if odd else p.kappa
                    slopes[:, cols, 2, k] = p.alpha if odd else p.alpha * sign
                    slopes[:, cols, 3, k] = p.gamma if odd else p.gamma * sign
            forces[:, cols, 0] = f.fx
            forces[:, cols, 1] = f.fy * sign
            forces[:, cols, 2] = f.my
            mz[:, cols] = f.mz * sign
        linear = None
        if slopes is not None:
            inputs = np.empty((m, 4, 4))
            for k, value in enumerate((fz, kappa, alpha, gamma)):
                inputs[..., k] = value
            linear = TyreLinearisation(inputs, forces, slopes)
        return forces[..., 0], forces[..., 1], forces[..., 2], mz, linear

    def residual_at_command(
        self, ev: Evaluation, inputs: PointInputs, diff_state: np.ndarray, throttle: np.ndarray
    ) -> np.ndarray:
        """The residuals of evaluation `ev` with the command u replaced by `throttle`.

        u moves only the drive and brake torques (not the loads, slips or tyre forces), so no
        tyre is evaluated: the Jacobian column of u (target a_t) costs no tyre call.
        """
        v = self.vehicle
        old_brake = driveline.brake_torques(v, ev.throttle)
        new = driveline.axle_torques(v, throttle, ev.drive_spin)
        lifted = ev.loads.fz <= 0.0
        wheel_torque = np.where(lifted, ev.wheel_torque, ev.wheel_torque + old_brake - new.brake)
        return self.residuals(
            ev.f_perp,
            ev.f_tan,
            ev.fy,
            wheel_torque,
            ev.omega,
            ev.yaw_rate,
            ev.tangential_accel,
            ev.lateral_moment,
            ev.drag,
            inputs.speed,
            new.drive_front,
            new.drive_rear,
            diff_state,
        )

    def drive_coupling(self, ev: Evaluation, diff_state: np.ndarray) -> np.ndarray:
        """d(residuals)/d(Omega_d) through the differential input torques, shape (M, 6).

        The power limit makes tau_Sigma depend on the drive spin Omega_d = sum c_i Omega_i, which
        couples the wheels' slip ratios; zero where the torque limit (or no drive) applies.
        """
        slopes = driveline.axle_torques_slope(self.vehicle, ev.throttle, ev.drive_spin)
        out = np.zeros((ev.residual.shape[0], N_UNKNOWNS))
        ts = self.torque_scale
        for axle, (drive, slope) in enumerate(
            zip((ev.drive_front, ev.drive_rear), slopes, strict=True)
        ):
            diff = self.diffs[axle]
            if not self.driven[axle] or diff is None:
                continue
            row = 2 + 2 * axle
            out[:, row] = -slope / ts
            state = diff_state[:, axle]
            slipping = (state == driveline.SLIP_POSITIVE) | (state == driveline.SLIP_NEGATIVE)
            sign = np.where(state == driveline.SLIP_POSITIVE, 1.0, -1.0)
            d_limit = driveline.locking_limit_slope(diff, drive)
            out[:, row + 1] = np.where(slipping, -sign * d_limit * slope / ts, 0.0)
        return out

    def slip_columns(
        self,
        d_perp: np.ndarray,
        d_tan: np.ndarray,
        d_fy: np.ndarray,
        d_torque: np.ndarray,
        d_omega: np.ndarray,
        speed: np.ndarray,
        diff_state: np.ndarray,
    ) -> np.ndarray:
        """The residuals' partials with respect to the four slip ratios, (M, 7, 4), from each
        wheel's own partials (M, 4) of f_perp, f_tan, fy, wheel torque and spin (a wheel's
        forces depend on its own slip only).

        Entry by entry what `residuals(..., linear_only=True)` forms from one wheel's partials
        with the others zero (each sum then holds one term), for finite partials.
        """
        m = d_perp.shape[0]
        out = np.zeros((m, N_UNKNOWNS, 4))
        out[:, LATERAL] = d_perp / self.weight
        out[:, TANGENTIAL] = d_tan / self.weight
        out[:, MOMENT] = -(d_fy * self.x) / self.moment_scale
        ts = self.torque_scale
        for axle in range(2):
            i, j = 2 * axle, 2 * axle + 1
            row = 2 + 2 * axle
            diff = self.diffs[axle]
            if not self.driven[axle] or diff is None:
                out[:, row, i] = d_torque[:, i] / ts
                out[:, row + 1, j] = d_torque[:, j] / ts
                continue
            out[:, row, i] = d_torque[:, i] / ts
            out[:, row, j] = d_torque[:, j] / ts
            locked = diff_state[:, axle] == driveline.LOCKED
            spin_scale = np.maximum(speed, 0.1)
            out[:, row + 1, i] = np.where(
                locked, d_omega[:, i] * self.radius / spin_scale, d_torque[:, i] / ts
            )
            out[:, row + 1, j] = np.where(
                locked, -d_omega[:, j] * self.radius / spin_scale, -d_torque[:, j] / ts
            )
        return out

    def residuals(
        self,
        f_perp: np.ndarray,
        f_tan: np.ndarray,
        fy: np.ndarray,
        wheel_torque: np.ndarray,
        omega: np.ndarray,
        yaw_rate: np.ndarray,
        a_t: np.ndarray,
        lateral_moment: np.ndarray,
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
        res[:, MOMENT] = -(fy @ self.x)
        if not linear_only:
            res[:, MOMENT] += lateral_moment
        res[:, MOMENT] /= self.moment_scale
        ts = self.torque_scale
        spin_scale = None
        for axle, drive in enumerate((drive_front, drive_rear)):
            i, j = 2 * axle, 2 * axle + 1
            row = 2 + 2 * axle
            diff = self.diffs[axle]
            if not self.driven[axle] or diff is None:
                res[:, row] = wheel_torque[:, i] / ts
                res[:, row + 1] = wheel_torque[:, j] / ts
                continue
            if spin_scale is None:
                spin_scale = np.maximum(speed, 0.1)
            total = wheel_torque[:, i] + wheel_torque[:, j]
            res[:, row] = (total if linear_only else total - drive) / ts
            state = diff_state[:, axle]
            dt = wheel_torque[:, i] - wheel_torque[:, j]
            # Where every point shares one state, only that state's equation is formed (the
            # first stage has every LSD locked).
            locked = state == driveline.LOCKED
            spin = (omega[:, i] - omega[:, j]) * self.radius / spin_scale
            if locked.all():
                res[:, row + 1] = spin
                continue
            if linear_only:
                slip_term = dt / ts
            else:
                limit = driveline.locking_limit(diff, drive)
                limit = np.where(np.isfinite(limit), limit, 0.0)
                sign = np.where(state == driveline.SLIP_POSITIVE, 1.0, -1.0)
                slip_term = (dt - sign * limit) / ts
            res[:, row + 1] = np.where(
                locked, spin, np.where(state == driveline.OPEN, dt / ts, slip_term)
            )
        return res


def _vehicle_forces(
    fxw: np.ndarray,
    fyw: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    cb: np.ndarray,
    sb: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """Tyre forces in vehicle axes (fx, fy) and across and along the velocity (f_perp, f_tan)
    from wheel-axis forces, with cos/sin of the wheel angles and of beta [N]."""
    fx = fxw * ct - fyw * st
    fy = fxw * st + fyw * ct
    return fx, fy, -fx * sb + fy * cb, fx * cb + fy * sb


_MIRROR = np.array([1.0, -1.0, 1.0, -1.0])
"""Per wheel: +1 evaluated as is (left), -1 as the mirror image (right)."""


def _same_tyre(front: TyreModel, rear: TyreModel) -> bool:
    """True when the two models give the same forces for the same inputs: one object, or
    Magic Formula tyres of the same coefficients (file and scaling), use mode and pressure."""
    if front is rear:
        return True
    if isinstance(front, MagicFormulaTyre) and isinstance(rear, MagicFormulaTyre):
        return (
            front.coefficients == rear.coefficients
            and front.use_mode == rear.use_mode
            and front.inflation_pressure == rear.inflation_pressure
            and front.side == rear.side
            and front.has_rolling_resistance == rear.has_rolling_resistance
        )
    return False


@dataclass(frozen=True)
class _WheelSettings:
    """Front steer angles, toe-in and chassis camber per wheel (`_wheel_settings`)."""

    values: np.ndarray
    """(M, 10): steer left, right; toe-in FL, FR, RL, RR; camber FL, FR, RL, RR [rad]."""
    slopes: np.ndarray | None
    """(M, 10): their derivatives with respect to their own wheel's travel [rad/m]."""
    clamped: np.ndarray
    """(M,) True where a table was read outside its range."""


@dataclass(frozen=True)
class _FrontLookup:
    """Front kinematic tables read together: the quantities they give, and where (which wheel,
    and whether as the left table mirrored for the right wheel)."""

    quantities: tuple[str, ...]
    tables: tuple[Table2D, ...]
    stacked: bool
    """True when the tables share their breakpoints (`tables.bilinear_stack`)."""
    placements: list[tuple[int, bool]]
    """(side 0 left / 1 right, mirrored) per read."""

    def destinations(self) -> tuple[np.ndarray, np.ndarray]:
        """Per (placement, quantity), placement-major: the column of `_WheelSettings.values`
        it fills, and its sign (a mirrored right wheel's steer angle is negated; camber and
        toe-in keep theirs)."""
        first = {"steer": 0, "toe": 2, "camber": 6}
        columns, signs = [], []
        for side, mirrored in self.placements:
            for quantity in self.quantities:
                columns.append(first[quantity] + side)
                signs.append(-1.0 if mirrored and quantity == "steer" else 1.0)
        return np.array(columns), np.array(signs)


def _front_lookups(kin: Any) -> list[_FrontLookup]:
    """The lookups of the front kinematic tables: per wheel its own tables where given, else
    the left ones mirrored (read at -rack); the same tables at both wheels (a left table
    mirrored for the right) become one lookup of both wheels' points."""
    plan: dict[tuple[tuple[str, ...], tuple[int, ...]], _FrontLookup] = {}
    for side, name in enumerate(("left", "right")):
        entries: list[tuple[str, Table2D, bool]] = []
        for quantity in ("steer", "camber", "toe"):
            own = getattr(kin, f"{quantity}_{name}")
            if own is not None:
                entries.append((quantity, own, False))
            elif side == 1 and getattr(kin, f"{quantity}_left") is not None:
                entries.append((quantity, getattr(kin, f"{quantity}_left"), True))
        for mirrored in (False, True):
            group = [(q, t) for q, t, m_ in entries if m_ is mirrored]
            if not group:
                continue
            quantities = tuple(q for q, _ in group)
            tables = tuple(t for _, t in group)
            key = (quantities, tuple(id(t) for t in tables))
            if key not in plan:
                first = tables[0]
                stacked = all(
                    np.array_equal(t.x, first.x) and np.array_equal(t.y, first.y)
                    for t in tables[1:]
                )
                plan[key] = _FrontLookup(quantities, tables, stacked, [])
            plan[key].placements.append((side, mirrored))
    return list(plan.values())


def _by_point(looked: np.ndarray, places: int, n: int, k: int) -> np.ndarray:
    """A lookup's (places n, k) results, placement by placement, as (n, places k)."""
    if places == 1:
        return looked
    return looked.reshape(places, n, k).transpose(1, 0, 2).reshape(n, places * k)
