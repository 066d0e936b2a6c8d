"""A friction clutch between a point machine's gearhead and its output shaft, slipping
above its set torque (stick and slip: a mode of the drive, set by state events).

A point machine protects itself and the switch with a friction clutch: when the switch
resists more than the machine's rated force (an obstruction, a lock that cannot engage,
the end stop), the clutch slips and the motor runs on at the slip load until it is cut.
Here the clutch sits in series with the gearhead's compliance (:mod:`switchtwin.parts.drive`:
K_GH and its damper C_GH, at the output), as the elasto-plastic friction of the sleeper
support does with its pad (:mod:`switchtwin.parts.support`), in the drive's own angle
units:

- **stuck**: the gearhead carries ``T_go = K_GH (theta_M / n - theta_C - a) + C_GH
  (omega_M / n - omega_C)``, ``a`` [rad] the clutch's slip so far (its anchor, a mode
  value), while the spring's torque is within the set torque, ``K_GH |theta_M / n -
  theta_C - a| <= T_s`` (:func:`breakaway_guard`); then it slips the way the spring's
  torque points;
- **slipping** in direction ``s`` (+1: the motor side ahead): exactly ``T_go = s T_s``,
  while the motor side moves ahead of the output along ``s``; when the relative speed
  ``s (omega_M / n - omega_C)`` turns negative (:func:`reversal_guard`, to
  :data:`STICK_SPEED`) it sticks again, its anchor placed so that the spring holds the
  set torque, ``K_GH (theta_M / n - theta_C - a) = s T_s`` (:func:`stick_anchor`).

So the slip torque is the set torque at every instant (no regularised law, no creep),
and the energies stay continuous through the events: the spring's strain energy is
``K_GH (theta_M / n - theta_C - a)^2 / 2`` stuck and ``T_s^2 / (2 K_GH)`` slipping (the
spring held at the set torque), the slip dissipates ``T_s s (omega_M / n - omega_C)``.
A drive without a clutch has T_s = inf and never slips (a = 0).

Units: angles in rad (at the output), speeds in rad/s, torques in N m.
"""

from __future__ import annotations

import math

from numba import njit

#: Clutch states (the drive's mode): stuck (its anchor a), slipping (either direction).
STUCK, SLIPPING = 0.0, 1.0
#: A slip stops when the relative speed turns back faster than this [rad/s] (at the
#: output; :func:`reversal_guard`): the offset lets a slip start from a relative speed
#: that points either way.
STICK_SPEED = 1e-4


@njit(cache=True, error_model="numpy")
def output_torque(stiffness, damping, gear_ratio, motor_angle, cam_angle, motor_speed,
                  cam_speed, slipping, direction, anchor, slip_torque):
    """The torque T_go [N m] the gearhead passes to the output, and its stiffness and
    damping as the drive's Jacobian sees them (K_GH, C_GH stuck; 0, 0 slipping): stuck,
    the gearhead's spring (twist less the clutch's slip ``anchor`` [rad]) and damper;
    slipping in ``direction``, exactly ``direction * slip_torque``."""
    if slipping:
        return direction * slip_torque, 0.0, 0.0
    return (stiffness * (motor_angle / gear_ratio - cam_angle - anchor)
            + damping * (motor_speed / gear_ratio - cam_speed)), stiffness, damping


@njit(cache=True, error_model="numpy")
def spring_torque(stiffness, gear_ratio, motor_angle, cam_angle, anchor):
    """The gearhead spring's torque K_GH (theta_M / n - theta_C - a) [N m] (what the clutch
    holds: the damper in parallel carries the rest)."""
    return stiffness * (motor_angle / gear_ratio - cam_angle - anchor)


@njit(cache=True, error_model="numpy")
def breakaway_guard(slip_torque, spring):
    """>= 0 while a stuck clutch holds [N m]: its set torque less the spring's torque
    (inf without a clutch)."""
    if math.isinf(slip_torque):
        return 1.0
    return slip_torque - abs(spring)


@njit(cache=True, error_model="numpy")
def reversal_guard(direction, gear_ratio, motor_speed, cam_speed):
    """> 0 while a clutch slips on in ``direction`` [rad/s]: the motor side's speed ahead
    of the output, ``s (omega_M / n - omega_C)``, plus :data:`STICK_SPEED`."""
    return direction * (motor_speed / gear_ratio - cam_speed) + STICK_SPEED


def stick_anchor(stiffness, gear_ratio, motor_angle, cam_angle, direction, slip_torque):
    """The anchor [rad] of a clutch that sticks slipping in ``direction``: where the
    spring holds the set torque (a hair inside it, so that its breakaway guard starts at
    >= 0 to round-off)."""
    held = direction * slip_torque * (1.0 - 1e-9)
    return motor_angle / gear_ratio - cam_angle - held / stiffness


@njit(cache=True, error_model="numpy")
def strain(stiffness, gear_ratio, motor_angle, cam_angle, slipping, anchor, slip_torque):
    """The gearhead spring's strain energy [J]: K_GH (twist - a)^2 / 2 stuck,
    T_s^2 / (2 K_GH) slipping."""
    if slipping:
        return 0.5 * slip_torque * slip_torque / stiffness
    twist = motor_angle / gear_ratio - cam_angle - anchor
    return 0.5 * stiffness * twist * twist


@njit(cache=True, error_model="numpy")
def dissipation(damping, gear_ratio, motor_speed, cam_speed, slipping, direction,
                slip_torque):
    """(power the gearhead's damper dissipates, power the clutch's slip dissipates) [W]:
    stuck, C_GH (omega_M / n - omega_C)^2 and 0; slipping, 0 and
    T_s s (omega_M / n - omega_C) (>= -T_s STICK_SPEED: negative only within the stick
    speed of a reversal)."""
    rate = motor_speed / gear_ratio - cam_speed
    if slipping:
        return 0.0, slip_torque * direction * rate
    return damping * rate * rate, 0.0
