"""Weight-transfer breakdown (SPEC §6): the linear closed form beside the solver's equilibrium.

The closed form (rigid tyres), per axle i with track t_i:

- unsprung:  dF_u,i = m_u,i ay h_u,i / t_i
- geometric: dF_g,i = m_s,i ay h_rc,i / t_i, with the sprung mass split by its own CG position,
  m_s,F = m_s b_s / L and m_s,R = m_s a_s / L
- elastic:   dF_e,i = K_i phi / t_i, with Gillespie's roll angle
  phi = m_s ay d / (K_F + K_R - m_s g d), d the sprung CG height above the roll axis under it,
  and K_i = k_w,i t_i^2 / 2 + K_arb,i; a compliant chassis (torsion spring K_c between the axles)
  puts K_c L / a_s in series with the front and K_c L / b_s with the rear.

Longitudinally the inertia force at the CG and the drag at the centre of pressure move
dF_x = (m ax h + D h_p) / L from the front to the rear axle; the downforce adds to the axles by the
aero balance. Transfers are reported as the load moved to the outer wheels (SPEC §7), so they
are positive in either turn direction; roll keeps the ISO sign (positive leaning right, i.e.
outward in a left turn).

The solver side is a trimmed operating point (N = 0) at the same speed, lateral acceleration
ay = V r and tangential acceleration, with its own wheel loads and roll (tyre vertical compliance,
nonlinear spring, bar and roll-centre tables and the aero map included) and the breakdown of the
solver's chassis equilibrium (`suspension.chassis_loads`) at its vehicle-axis accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cornerlab.aero import aero_loads
from cornerlab.solver import STATUS_NAMES
from cornerlab.suspension import chassis_loads
from cornerlab.trim import TRIM_NOT_SOLVED, TRIM_STATUS_NAMES, trim
from cornerlab.vehicle import GRAVITY, Vehicle


@dataclass(frozen=True)
class AxleTransfer:
    """Lateral load transfer of one axle, to the outer wheels [N]."""

    unsprung: float
    geometric: float
    elastic: float

    @property
    def total(self) -> float:
        return self.unsprung + self.geometric + self.elastic


@dataclass(frozen=True)
class Breakdown:
    """A weight-transfer breakdown at one operating condition."""

    front: AxleTransfer
    rear: AxleTransfer
    roll: float
    """Body roll, ISO (positive leaning right) [rad]."""
    roll_gradient: float
    """Roll per lateral acceleration [rad/(m/s^2)]."""
    lltd_front: float
    """Front share of the total lateral load transfer [-]."""
    wheel_loads: np.ndarray
    """FL, FR, RL, RR [N]."""
    longitudinal_transfer: float
    """Load moved from the front to the rear axle [N]."""
    downforce_front: float
    downforce_rear: float
    drag: float
    """Aero drag [N]."""
    lateral_accel: float
    """ay in vehicle axes [m/s^2]."""
    longitudinal_accel: float
    """ax in vehicle axes [m/s^2]."""


@dataclass(frozen=True)
class LinearTerms:
    """The per-unit-ay coefficients of the closed form (independent of ay)."""

    sprung_mass: float
    """m_s [kg]."""
    sprung_cg_to_front_axle: float
    """a_s [m]."""
    sprung_cg_height: float
    """h_s [m]."""
    roll_arm: float
    """d, sprung CG height above the roll axis [m]."""
    roll_stiffness_front: float
    """Effective front roll stiffness (chassis in series) [N m/rad]."""
    roll_stiffness_rear: float
    """Effective rear roll stiffness (chassis in series) [N m/rad]."""
    roll_gradient: float
    """phi / ay [rad/(m/s^2)]."""


def linear_terms(vehicle: Vehicle) -> LinearTerms:
    """Sprung mass, roll axis and roll stiffness of the closed form (SPEC §6)."""
    mp = vehicle.mass
    length = vehicle.wheelbase
    m_s = mp.total - mp.unsprung_front - mp.unsprung_rear
    # Moments about the front axle: m a = m_s a_s + m_u,R L (the unsprung masses sit on the axles).
    a_s = (mp.total * mp.cg_to_front_axle - mp.unsprung_rear * length) / m_s
    h_s = (
        mp.total * mp.cg_height
        - mp.unsprung_front * mp.unsprung_cg_height_front
        - mp.unsprung_rear * mp.unsprung_cg_height_rear
    ) / m_s
    h_rc_f, h_rc_r = vehicle.front.roll_centre_height, vehicle.rear.roll_centre_height
    roll_axis = h_rc_f + (h_rc_r - h_rc_f) * a_s / length
    d = h_s - roll_axis
    k_f = vehicle.front.wheel_rate * vehicle.front.track**2 / 2.0 + vehicle.front.arb_roll_stiffness
    k_r = vehicle.rear.wheel_rate * vehicle.rear.track**2 / 2.0 + vehicle.rear.arb_roll_stiffness
    k_c = vehicle.chassis_torsional_stiffness
    if k_c is not None:
        k_f = 1.0 / (1.0 / k_f + a_s / (k_c * length))
        k_r = 1.0 / (1.0 / k_r + (length - a_s) / (k_c * length))
    gradient = m_s * d / (k_f + k_r - m_s * GRAVITY * d)
    return LinearTerms(m_s, a_s, h_s, d, k_f, k_r, gradient)


def _outer(value: float, ay: float) -> float:
    """Transfer to the right wheels -> transfer to the outer wheels."""
    return float(np.sign(ay) * value) if ay != 0 else 0.0


def linear_breakdown(
    vehicle: Vehicle, speed: float, lateral_accel: float, longitudinal_accel: float = 0.0
) -> Breakdown:
    """The closed-form weight transfer of SPEC §6 (rigid tyres, linear springs and bars).

    Parameters
    ----------
    vehicle : The vehicle.
    speed : Speed V for the aero loads [m/s].
    lateral_accel : ay in vehicle axes, positive in a left turn [m/s^2].
    longitudinal_accel : ax in vehicle axes, positive accelerating [m/s^2].
    """
    mp = vehicle.mass
    length = vehicle.wheelbase
    a = mp.cg_to_front_axle
    b = length - a
    ay, ax = float(lateral_accel), float(longitudinal_accel)
    t_f, t_r = vehicle.front.track, vehicle.rear.track
    terms = linear_terms(vehicle)
    m_s, a_s = terms.sprung_mass, terms.sprung_cg_to_front_axle
    m_s_front = m_s * (length - a_s) / length
    m_s_rear = m_s * a_s / length

    roll = terms.roll_gradient * ay
    # Transfers to the right wheels (outer in a left turn).
    unsprung_f = mp.unsprung_front * ay * mp.unsprung_cg_height_front / t_f
    unsprung_r = mp.unsprung_rear * ay * mp.unsprung_cg_height_rear / t_r
    geometric_f = m_s_front * ay * vehicle.front.roll_centre_height / t_f
    geometric_r = m_s_rear * ay * vehicle.rear.roll_centre_height / t_r
    elastic_f = terms.roll_stiffness_front * roll / t_f
    elastic_r = terms.roll_stiffness_rear * roll / t_r

    aero = aero_loads(vehicle.aero, speed)
    df_f, df_r, drag = (float(aero.downforce_front), float(aero.downforce_rear), float(aero.drag))
    h_p = vehicle.aero.centre_of_pressure_height
    long_transfer = (mp.total * ax * mp.cg_height + drag * h_p) / length
    axle_f = mp.total * GRAVITY * b / length + df_f - long_transfer
    axle_r = mp.total * GRAVITY * a / length + df_r + long_transfer
    total_f = unsprung_f + geometric_f + elastic_f
    total_r = unsprung_r + geometric_r + elastic_r
    loads = np.array(
        [axle_f / 2 - total_f, axle_f / 2 + total_f, axle_r / 2 - total_r, axle_r / 2 + total_r]
    )

    # The distribution does not depend on ay in the linear form: take it from the coefficients.
    per_ay_f = (
        mp.unsprung_front * mp.unsprung_cg_height_front
        + m_s_front * vehicle.front.roll_centre_height
        + terms.roll_stiffness_front * terms.roll_gradient
    ) / t_f
    per_ay_r = (
        mp.unsprung_rear * mp.unsprung_cg_height_rear
        + m_s_rear * vehicle.rear.roll_centre_height
        + terms.roll_stiffness_rear * terms.roll_gradient
    ) / t_r
    return Breakdown(
        front=AxleTransfer(_outer(unsprung_f, ay), _outer(geometric_f, ay), _outer(elastic_f, ay)),
        rear=AxleTransfer(_outer(unsprung_r, ay), _outer(geometric_r, ay), _outer(elastic_r, ay)),
        roll=roll,
        roll_gradient=terms.roll_gradient,
        lltd_front=per_ay_f / (per_ay_f + per_ay_r),
        wheel_loads=loads,
        longitudinal_transfer=long_transfer,
        downforce_front=df_f,
        downforce_rear=df_r,
        drag=drag,
        lateral_accel=ay,
        longitudinal_accel=ax,
    )


@dataclass(frozen=True)
class SolverBreakdown:
    """The solver's trimmed equilibrium and its breakdown."""

    breakdown: Breakdown | None
    """None where no trim exists at the requested accelerations."""
    converged: bool
    status: str
    beta: float
    """Body slip at trim [rad]."""
    steer: float
    """Steer at trim [rad]."""
    throttle: float
    yaw_moment: float
    """Residual yaw moment [N m] (zero to the trim tolerance)."""


def solver_breakdown(
    vehicle: Vehicle, speed: float, lateral_accel: float, tangential_accel: float = 0.0
) -> SolverBreakdown:
    """The trimmed solver equilibrium at V, ay = V r and a_t, with its weight transfer.

    Wheel loads and roll are the solved point's own (tyre vertical compliance included); the
    unsprung, geometric and elastic split, the aero loads and the drag come from the solver's
    chassis equilibrium evaluated at the point's vehicle-axis accelerations.
    """
    res = trim(vehicle, speed, lateral_accel, tangential_accel=tangential_accel)
    status = TRIM_STATUS_NAMES[int(res.status)]
    if not bool(res.converged):
        if int(res.status) == TRIM_NOT_SOLVED:
            # Name why the operating point itself has no equilibrium (e.g. throttle_limit).
            status = f"{status} ({STATUS_NAMES.get(int(res.point_status), '?')})"
        return SolverBreakdown(None, False, status, np.nan, np.nan, np.nan, np.nan)
    p = res.points
    ax_v, ay_v = float(p.ax_vehicle), float(p.ay_vehicle)
    beta = float(res.beta)
    # The solver's own chassis equilibrium at the solved accelerations (tables and aero map
    # included), for the unsprung / geometric / elastic split and the aero loads.
    state = chassis_loads(
        vehicle,
        np.array([ax_v]),
        np.array([ay_v]),
        np.array([float(speed)]),
        np.array([np.cos(beta)]),
    )
    ay = ay_v

    def axle(unsprung: Any, geometric: Any, elastic: Any) -> AxleTransfer:
        return AxleTransfer(
            _outer(float(unsprung), ay), _outer(float(geometric), ay), _outer(float(elastic), ay)
        )

    front = axle(state.unsprung_front[0], state.geometric_front[0], state.elastic_front[0])
    rear = axle(state.unsprung_rear[0], state.geometric_rear[0], state.elastic_rear[0])
    total = front.total + rear.total
    roll = float(p.roll)
    return SolverBreakdown(
        breakdown=Breakdown(
            front=front,
            rear=rear,
            roll=roll,
            roll_gradient=roll / ay if ay != 0 else np.nan,
            lltd_front=front.total / total if total != 0 else np.nan,
            wheel_loads=np.asarray(p.fz, dtype=float),
            longitudinal_transfer=float(state.longitudinal_transfer[0]),
            downforce_front=float(state.downforce_front[0]),
            downforce_rear=float(state.downforce_rear[0]),
            drag=float(state.drag[0]),
            lateral_accel=ay_v,
            longitudinal_accel=ax_v,
        ),
        converged=True,
        status=status,
        beta=beta,
        steer=float(res.steer),
        throttle=float(p.throttle),
        yaw_moment=float(p.yaw_moment),
    )
