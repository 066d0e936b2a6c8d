"""The drive of one cam: DC motor, compliant gearhead and cam (MODEL.md section 4).

State of one drive, in this order (SI):

    i        armature current               [A]
    theta_M  motor angle                    [rad]
    omega_M  motor speed                    [rad/s]
    theta_C  cam angle                      [rad]
    omega_C  cam speed                      [rad/s]

Equations (the paper's ``K_b omega_M_dot`` read as ``K_b omega_M``):

    L_a di/dt = V - R i - K_b omega_M
    (J_M + J_GH) d omega_M/dt + (B_M + B_GH) omega_M
                         = K_T i - T_go / n_GH - T_friction - T_brake
    T_go = K_GH (theta_M / n_GH - theta_C)
    J_C d omega_C/dt + B_C omega_C = T_go - T_L

``T_friction`` is the gearhead's Coulomb friction, regularised as
``T_c tanh(omega_M / omega_eps)``; ``T_brake`` a holding brake of the same
form that acts only when the drive has lost power and its brake is engaged.
A drive whose power is cut is an open circuit: its current is set to 0 at the
cut and held there (di/dt = 0), whatever the back EMF.  A jammed cam is
locked where it is.

:func:`rates` is the one definition of these equations, with their partial
derivatives; both integration paths run it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from numba import njit

from switchtwin.errors import require_nonnegative, require_positive

#: Names of the drive states, in order.
DRIVE_STATES = ("current", "motor_angle", "motor_speed", "cam_angle", "cam_speed")
CURRENT, MOTOR_ANGLE, MOTOR_SPEED, CAM_ANGLE, CAM_SPEED = range(5)


@dataclass(frozen=True)
class DriveParameters:
    """Motor, gearhead and cam of one drive (SI units).

    Attributes
    ----------
    resistance: armature resistance R [ohm]
    inductance: armature inductance L_a [H]
    torque_constant: K_T [N m/A]
    back_emf_constant: K_b [V s/rad]
    motor_inertia: J_M [kg m^2]
    gearhead_inertia: J_GH, at the motor shaft [kg m^2]
    motor_damping: B_M [N m s/rad]
    gearhead_damping: B_GH, at the motor shaft [N m s/rad]
    gear_ratio: n_GH [-] (motor speed / output speed)
    gearhead_stiffness: K_GH, torsional, at the output [N m/rad]
    cam_inertia: J_C, cam and lumped linkages [kg m^2]
    cam_damping: B_C [N m s/rad]
    gearhead_coulomb_torque: Coulomb friction at the motor shaft [N m]
    brake_torque: holding-brake torque at the motor shaft when unpowered [N m]
    friction_speed: speed scale omega_eps of the regularised friction [rad/s]
    supply_voltage: the supply limit |V| <= V_max [V]
    """

    resistance: float
    inductance: float
    torque_constant: float
    back_emf_constant: float
    motor_inertia: float
    gearhead_inertia: float
    motor_damping: float
    gearhead_damping: float
    gear_ratio: float
    gearhead_stiffness: float
    cam_inertia: float
    cam_damping: float
    gearhead_coulomb_torque: float
    brake_torque: float
    friction_speed: float
    supply_voltage: float

    def __post_init__(self) -> None:
        positive = ("resistance", "inductance", "torque_constant", "back_emf_constant",
                    "motor_inertia", "gear_ratio", "gearhead_stiffness", "cam_inertia",
                    "friction_speed", "supply_voltage")
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name in positive:
                require_positive(f"drive.{item.name}", value)
            else:
                require_nonnegative(f"drive.{item.name}", value)

    @property
    def rotor_inertia(self) -> float:
        """J_M + J_GH [kg m^2]."""
        return self.motor_inertia + self.gearhead_inertia

    @property
    def rotor_damping(self) -> float:
        """B_M + B_GH [N m s/rad]."""
        return self.motor_damping + self.gearhead_damping

    def packed(self) -> tuple[float, ...]:
        """The parameters in the order of :data:`PACKED` (what :func:`rates` takes)."""
        return tuple(getattr(self, name) for name in PACKED)


#: Drive parameters as the compiled equations take them (per drive, one row).
PACKED = ("resistance", "inductance", "torque_constant", "back_emf_constant",
          "rotor_inertia", "rotor_damping", "gear_ratio", "gearhead_stiffness",
          "cam_inertia", "cam_damping", "gearhead_coulomb_torque", "brake_torque",
          "friction_speed", "supply_voltage")
(R_, L_, KT_, KB_, J_, BM_, N_, KGH_, JC_, BC_, TC_, TB_, WEPS_, VMAX_) = range(len(PACKED))


@njit(cache=True, error_model="numpy")
def gearhead_torque(gearhead_stiffness, gear_ratio, motor_angle, cam_angle):
    """T_go = K_GH (theta_M / n_GH - theta_C) [N m]."""
    return gearhead_stiffness * (motor_angle / gear_ratio - cam_angle)


@njit(cache=True, error_model="numpy")
def friction_torque(coulomb, brake_torque, friction_speed, motor_speed, powered, brake):
    """Coulomb gearhead friction plus holding brake (only unpowered and engaged) [N m] at the
    motor shaft, and its derivative by the motor speed."""
    level = coulomb + (brake_torque if brake and not powered else 0.0)
    th = math.tanh(motor_speed / friction_speed)
    return level * th, level * (1.0 - th * th) / friction_speed


@njit(cache=True, error_model="numpy")
def rates(resistance, inductance, torque_constant, back_emf, rotor_inertia, rotor_damping,
          gear_ratio, gearhead_stiffness, cam_inertia, cam_damping, coulomb, brake_torque,
          friction_speed, current, motor_angle, motor_speed, cam_angle, cam_speed, voltage,
          load_torque, powered, brake, jammed):
    """d/dt of (i, theta_M, omega_M, theta_C, omega_C) under the applied ``voltage`` [V]
    and load torque T_L [N m], and the nonzero partial derivatives, in this order:

    di/dt, dtheta_M/dt, domega_M/dt, dtheta_C/dt, domega_C/dt,
    d(di/dt)/d(i, omega_M, V),
    d(domega_M/dt)/d(i, theta_M, omega_M, theta_C),
    d(domega_C/dt)/d(theta_M, theta_C, omega_C, T_L).
    (dtheta_M/dt = omega_M and dtheta_C/dt = omega_C, unless jammed.)
    """
    i = current if powered else 0.0
    n, k = gear_ratio, gearhead_stiffness
    t_go = gearhead_torque(k, n, motor_angle, cam_angle)
    friction, friction_slope = friction_torque(coulomb, brake_torque, friction_speed,
                                               motor_speed, powered, brake)
    if powered:
        di = (voltage - resistance * i - back_emf * motor_speed) / inductance
        di_i, di_w, di_v = -resistance / inductance, -back_emf / inductance, 1.0 / inductance
        dw_i = torque_constant / rotor_inertia
    else:
        di, di_i, di_w, di_v, dw_i = 0.0, 0.0, 0.0, 0.0, 0.0
    dw = (torque_constant * i - rotor_damping * motor_speed - t_go / n - friction) / rotor_inertia
    dw_tm = -k / (n * n * rotor_inertia)
    dw_w = -(rotor_damping + friction_slope) / rotor_inertia
    dw_tc = k / (n * rotor_inertia)
    if jammed:
        return (di, motor_speed, dw, 0.0, 0.0, di_i, di_w, di_v, dw_i, dw_tm, dw_w, dw_tc,
                0.0, 0.0, 0.0, 0.0)
    dc = (t_go - cam_damping * cam_speed - load_torque) / cam_inertia
    return (di, motor_speed, dw, cam_speed, dc, di_i, di_w, di_v, dw_i, dw_tm, dw_w, dw_tc,
            k / (n * cam_inertia), -k / cam_inertia, -cam_damping / cam_inertia,
            -1.0 / cam_inertia)


def free_steady_state(p: DriveParameters, voltage: float) -> tuple[float, float]:
    """Steady motor speed [rad/s] and current [A] of an unloaded drive at ``voltage``, in
    closed form (a check on :func:`rates`).

    With no load, the gearhead carries only the cam's viscous torque:
    T_go = B_C omega_C = B_C omega_M / n.  Balancing the motor,
        K_T i = (B_M + B_GH) omega_M + B_C omega_M / n^2,
        V = R i + K_b omega_M,
    so omega_M = V K_T / (R B_eq + K_T K_b), B_eq = B_M + B_GH + B_C / n^2.
    """
    damping = p.rotor_damping + p.cam_damping / p.gear_ratio**2
    speed = voltage * p.torque_constant / (p.resistance * damping
                                           + p.torque_constant * p.back_emf_constant)
    current = damping * speed / p.torque_constant
    return speed, current
