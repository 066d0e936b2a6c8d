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
form that acts only when the drive has lost power and the design has one.
A drive whose power is cut is an open circuit: its current is set to 0 at the
cut and held there (di/dt = 0), whatever the back EMF.

Every function is vectorised over drives: parameters and states are arrays
with one entry per drive.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from switchtwin.parts.drive import DriveParameters, free_steady_state

__all__ = ["DriveParameters", "free_steady_state"]

#: Names of the drive states, in order.
DRIVE_STATES = ("current", "motor_angle", "motor_speed", "cam_angle", "cam_speed")
CURRENT, MOTOR_ANGLE, MOTOR_SPEED, CAM_ANGLE, CAM_SPEED = range(5)


@dataclass(frozen=True)
class DriveArrays:
    """Drive parameters stacked over drives: each attribute an array (n_drives,)."""

    resistance: NDArray
    inductance: NDArray
    torque_constant: NDArray
    back_emf_constant: NDArray
    rotor_inertia: NDArray
    rotor_damping: NDArray
    gear_ratio: NDArray
    gearhead_stiffness: NDArray
    cam_inertia: NDArray
    cam_damping: NDArray
    gearhead_coulomb_torque: NDArray
    brake_torque: NDArray
    friction_speed: NDArray
    supply_voltage: NDArray

    @classmethod
    def stack(cls, drives: list[DriveParameters]) -> DriveArrays:
        """Stack per-drive parameters into arrays."""
        return cls(**{item.name: np.array([getattr(d, item.name) for d in drives], dtype=float)
                      for item in fields(cls)})


def gearhead_torque(states: NDArray, p: DriveArrays) -> NDArray:
    """T_go = K_GH (theta_M / n_GH - theta_C) [N m]; ``states`` is (n_drives, 5)."""
    return p.gearhead_stiffness * (states[..., MOTOR_ANGLE] / p.gear_ratio - states[..., CAM_ANGLE])


def friction_torque(motor_speed: NDArray, powered: NDArray, brake_engaged: NDArray,
                    p: DriveArrays) -> NDArray:
    """Coulomb gearhead friction plus holding brake, regularised [N m] at the motor."""
    smooth_sign = np.tanh(motor_speed / p.friction_speed)
    brake = np.where(brake_engaged & ~powered, p.brake_torque, 0.0)
    return (p.gearhead_coulomb_torque + brake) * smooth_sign


def drive_derivatives(states: NDArray, voltage: NDArray, load_torque: NDArray,
                      powered: NDArray, brake_engaged: NDArray, p: DriveArrays) -> NDArray:
    """d(states)/dt for all drives, shape (..., n_drives, 5).

    ``voltage`` [V] is applied as given (limit it before calling);
    ``load_torque`` T_L [N m]; ``powered`` and ``brake_engaged`` are boolean arrays.
    """
    # An open circuit carries no current: the state of an unpowered drive's current
    # is frozen at the 0 it was set to at the cut, and read as exactly 0.
    current = np.where(powered, states[..., CURRENT], 0.0)
    motor_speed = states[..., MOTOR_SPEED]
    cam_speed = states[..., CAM_SPEED]
    t_go = gearhead_torque(states, p)
    derivative = np.empty_like(states)
    di = (voltage - p.resistance * current - p.back_emf_constant * motor_speed) / p.inductance
    derivative[..., CURRENT] = np.where(powered, di, 0.0)
    derivative[..., MOTOR_ANGLE] = motor_speed
    derivative[..., MOTOR_SPEED] = (p.torque_constant * current - p.rotor_damping * motor_speed
                                  - t_go / p.gear_ratio
                                  - friction_torque(motor_speed, powered, brake_engaged, p)
                                  ) / p.rotor_inertia
    derivative[..., CAM_ANGLE] = cam_speed
    derivative[..., CAM_SPEED] = (t_go - p.cam_damping * cam_speed - load_torque) / p.cam_inertia
    return derivative


def linear_drive_matrices(p: DriveParameters) -> tuple[NDArray, NDArray, NDArray]:
    """Linear model x' = A x + B V + E T_L of one powered, friction-free drive.

    Returns (A (5x5), B (5,), E (5,)) in the state order of :data:`DRIVE_STATES`.
    """
    n = p.gear_ratio
    k = p.gearhead_stiffness
    A = np.zeros((5, 5))
    A[CURRENT, CURRENT] = -p.resistance / p.inductance
    A[CURRENT, MOTOR_SPEED] = -p.back_emf_constant / p.inductance
    A[MOTOR_ANGLE, MOTOR_SPEED] = 1.0
    A[MOTOR_SPEED, CURRENT] = p.torque_constant / p.rotor_inertia
    A[MOTOR_SPEED, MOTOR_SPEED] = -p.rotor_damping / p.rotor_inertia
    A[MOTOR_SPEED, MOTOR_ANGLE] = -k / (n * n * p.rotor_inertia)
    A[MOTOR_SPEED, CAM_ANGLE] = k / (n * p.rotor_inertia)
    A[CAM_ANGLE, CAM_SPEED] = 1.0
    A[CAM_SPEED, MOTOR_ANGLE] = k / (n * p.cam_inertia)
    A[CAM_SPEED, CAM_ANGLE] = -k / p.cam_inertia
    A[CAM_SPEED, CAM_SPEED] = -p.cam_damping / p.cam_inertia
    B = np.zeros(5)
    B[CURRENT] = 1.0 / p.inductance
    E = np.zeros(5)
    E[CAM_SPEED] = -1.0 / p.cam_inertia
    return A, B, E
