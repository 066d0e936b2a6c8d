"""Compiled kernel of the fast path: the switch's right-hand side and a structured
linearly implicit integrator, in Numba (``cache=True``: compiled once per machine).

The physics is the same as :class:`switchtwin.system.SwitchSystem` (the tests
check the two right-hand sides agree to round-off); only the arithmetic is
laid out for speed.  Everything is packed into flat arrays by
:mod:`switchtwin.fast.pack`:

state   [q_A (nm), q_A' (nm), q_B (nm), q_B' (nm), drives (5 nd), PI (3 nd)]
ports   per rail 2 nb values: lateral at each bearer, then vertical
drives  ``drive[d, :]`` columns :data:`R_` ... (SI); drive d sits at bearer d // 2
        on rail d % 2
mode    ``mode[d, :]``: powered, brake engaged, jammed, frozen cam-angle reading (NaN)

Integrator: a Rosenbrock W-method with an embedded solution one order lower for
step-size control, run from a table (:data:`W_METHODS`) in transformed stages that
need no products with W:

    (I - gamma h W) K_i = f(t + alpha_i h, y + h sum_j A_ij K_j) + sum_j C_ij K_j
                          + gamma_i h f_t
    y+ = y + h sum_i m_i K_i,           error = h sum_i e_i K_i

- ROS2 (Verwer et al. 1999): 2 stages, order 2 for *any* W, L-stable; embedded
  order 1.  With gamma = 1 + 1/sqrt(2): K_2 = (I - gamma h W)^-1 (f(t + h, y + h K_1)
  - 2 K_1 - gamma h f_t), y+ = y + 3/2 h K_1 + 1/2 h K_2.
- ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, stiffly accurate
  and L-stable; embedded order 2.

W is the Jacobian with the structure of the switch: each rail mode is a
2x2 block, each drive with its PI states an 8x8 block, and the bearers
couple them through their 4 nb port forces.  (I - gamma h W) z = b is solved
by eliminating the modes (diagonal) and the drives (8x8 each) onto the port
forces: one (4 nb)x(4 nb) solve.  So the stiff, linear parts (contact and
hopper springs, high rail modes, the gearhead and cam, the current loop)
never limit the step; the error estimate does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Drive parameter columns.
R_, L_, KT_, KB_, J_, BM_, N_, KGH_, JC_, BC_, TC_, TB_, WEPS_, VMAX_, RADIUS_ = range(15)
N_DRIVE_PARAMETERS = 15
# Contact columns: law (0 pin-in-slot, 1 paper), then its parameters.
(LAW_, KV_, CV_, KL_, CL_, DEPTH_, SLOT_, WIDTH_, EDGE_, SMOOTH_, CLEAR_,
 DECK_K_, DECK_C_, DECK_S_, HOP_K_, HOP_C_) = range(16)
N_CONTACT_PARAMETERS = 16
# Controller columns.
KPP_, KIP_, KPW_, KIW_, KPI_, KII_, WLIM_, ILIM_, FF_, VSUP_, CMD_T_, CMD_0_ = range(12)
N_CONTROL_PARAMETERS = 12
# Mode columns.
POWERED_, BRAKE_, JAMMED_, FROZEN_ = range(4)
# Statistics.
STEPS_, REJECTED_, RHS_, JACOBIANS_ = range(4)
#: Where the per-state counts of limited steps start in ``stats``.
LIMITED_ = 4


# -- the W-methods --------------------------------------------------------------------------
#: Columns of a method's table (one row per stage): solution weight, weight of the
#: error estimate, stage time (alpha_i), coefficient of h f_t (gamma_i); then the
#: stage matrix A and the coupling matrix C (see :func:`integrate_segment`).
T_WEIGHT, T_ERROR, T_ALPHA, T_GAMMA, T_A = range(5)


def w_method_table(gamma: float, alpha: np.ndarray, gammas: np.ndarray, weights: np.ndarray,
                   embedded: np.ndarray) -> np.ndarray:
    """The table the integrator runs, from a Rosenbrock W-method in the form of
    Hairer & Wanner (IV.7.4): stage matrix ``alpha`` (a_ij, strictly lower), coupling
    ``gammas`` (gamma_ij, lower, gamma on the diagonal), weights b and embedded b^.

    The integrator uses the transformed stages K = (1/(gamma h)) Gamma k, which need
    no products with W:  A = gamma a Gamma^-1, C = I - gamma Gamma^-1 (strictly lower),
    m = gamma b Gamma^-1."""
    inverse = np.linalg.inv(gammas)
    stages = weights.size
    table = np.zeros((stages, T_A + 2 * stages))
    table[:, T_WEIGHT] = gamma * weights @ inverse
    table[:, T_ERROR] = gamma * (weights - embedded) @ inverse
    table[:, T_ALPHA] = alpha.sum(axis=1)
    table[:, T_GAMMA] = gammas.sum(axis=1)
    table[:, T_A:T_A + stages] = np.tril(gamma * alpha @ inverse, -1)
    table[:, T_A + stages:] = np.tril(-gamma * inverse, -1)
    return table


def _ros2() -> tuple[np.ndarray, float, int]:
    """ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999): 2 stages, order 2 for any W,
    L-stable; embedded order 1."""
    gamma = 1.0 + 1.0 / math.sqrt(2.0)
    alpha = np.array([[0.0, 0.0], [1.0, 0.0]])
    gammas = np.array([[gamma, 0.0], [-2.0 * gamma, gamma]])
    weights = np.array([0.5, 0.5])
    embedded = np.array([1.0, 0.0])
    return w_method_table(gamma, alpha, gammas, weights, embedded), gamma, 2


def _ros34pw2() -> tuple[np.ndarray, float, int]:
    """ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, stiffly
    accurate and L-stable; embedded order 2."""
    gamma = 4.3586652150845900e-01
    alpha = np.zeros((4, 4))
    alpha[1, 0] = 8.7173304301691801e-01
    alpha[2, :2] = 8.4457060015369423e-01, -1.1299064236484185e-01
    alpha[3, 2] = 1.0
    gammas = gamma * np.eye(4)
    gammas[1, 0] = -8.7173304301691801e-01
    gammas[2, :2] = -9.0338057013044082e-01, 5.4180672388095326e-02
    gammas[3, :3] = 2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01
    weights = np.array([2.4212380706095346e-01, -1.2232505839045147e+00,
                        1.5452602553351020e+00, 4.3586652150845900e-01])
    embedded = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5,
                         2.1793326075422950e-01])
    return w_method_table(gamma, alpha, gammas, weights, embedded), gamma, 3


#: name -> (table, gamma, order of the solution); the embedded one is one order lower.
W_METHODS = {"ros2": _ros2(), "ros34pw2": _ros34pw2()}
#: Reassociation lets LLVM vectorise the small dense loops (no NaN tests live there).
LINEAR_ALGEBRA_FASTMATH = {"reassoc", "contract", "arcp"}
# The small helpers that take arrays are inlined (``inline="always"``): each call of a
# compiled function costs an atomic reference-count increment and decrement per array
# argument, and those were about 40 % of a step's time (sampled with gdb: 370 pairs
# per step).  rhs, solve and the Jacobians are not: inlining them too saves another
# 10 % but takes the cold compilation from 16 s to 55 s.


# -- components (scalar, the same equations as switchtwin.actuation) ---------------------
@njit(cache=True, error_model="numpy")
def smooth_ramp(p, eps):
    if p <= 0.0:
        return 0.0
    if p < eps:
        return p * p / (2.0 * eps)
    return p - 0.5 * eps


@njit(cache=True, error_model="numpy")
def smoothstep_down(value, start, end):
    s = (value - start) / (end - start)
    s = min(max(s, 0.0), 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


@njit(cache=True, error_model="numpy")
def unilateral(p, rate, k, c, eps):
    fade = min(max(p / eps, 0.0), 1.0)
    return max(k * smooth_ramp(p, eps) + c * rate * fade, 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def pin_force(offset, penetration, offset_rate, penetration_rate, cp):
    """Force of the pin on the hopper (lateral, vertical) [N]: contact.py's laws."""
    if cp[LAW_] == 0.0:
        half = 0.5 * cp[WIDTH_]
        under = smoothstep_down(abs(offset), half - cp[EDGE_], half)
        vertical = under * unilateral(penetration, penetration_rate, cp[KV_], cp[CV_],
                                      cp[SMOOTH_])
        engaged = smoothstep_down(-penetration, 0.0, cp[DEPTH_]) * smoothstep_down(
            abs(offset), cp[SLOT_] - cp[EDGE_], cp[SLOT_])
        lateral = engaged * (cp[KL_] * offset + cp[CL_] * offset_rate)
        return lateral, vertical
    vertical = cp[KV_] * penetration + cp[CV_] * penetration_rate
    if penetration > 0.0 and vertical > 0.0:
        return cp[KL_] * offset + cp[CL_] * offset_rate, vertical
    return 0.0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def bearer_forces(loc, radius1, radius2, cp, out):
    """Forces at one bearer from its local kinematics.

    loc: [yA, zA, yB, zB, vyA, vzA, vyB, vzB, theta1, omega1, theta2, omega2]
    out: [FyA, FzA, FyB, FzB, T_L1, T_L2]: forces on the rail nodes [N], load torques [N m].
    """
    # Deck under each node, hopper between them.
    out[0] = 0.0
    out[1] = unilateral(-loc[1], -loc[5], cp[DECK_K_], cp[DECK_C_], cp[DECK_S_])
    out[2] = 0.0
    out[3] = unilateral(-loc[3], -loc[7], cp[DECK_K_], cp[DECK_C_], cp[DECK_S_])
    hy = cp[HOP_K_] * (loc[2] - loc[0]) + cp[HOP_C_] * (loc[6] - loc[4])
    hz = cp[HOP_K_] * (loc[3] - loc[1]) + cp[HOP_C_] * (loc[7] - loc[5])
    out[0] += hy
    out[2] -= hy
    out[1] += hz
    out[3] -= hz
    for j in range(2):
        theta = loc[8 + 2 * j]
        omega = loc[9 + 2 * j]
        r = radius1 if j == 0 else radius2
        s, c = math.sin(theta), math.cos(theta)
        pin_y = r * (1.0 - c)
        pin_z = r * s - cp[CLEAR_]
        jy, jz = r * s, r * c
        fy, fz = pin_force(pin_y - loc[2 * j], pin_z - loc[2 * j + 1],
                           jy * omega - loc[4 + 2 * j], jz * omega - loc[5 + 2 * j], cp)
        out[2 * j] += fy
        out[2 * j + 1] += fz
        out[4 + j] = fy * jy + fz * jz


# -- analytic derivatives of the contact laws (W only; checked against differences) ----
@njit(cache=True, error_model="numpy")
def _ramp_slope(p, eps):
    if p <= 0.0:
        return 0.0
    if p < eps:
        return p / eps
    return 1.0


@njit(cache=True, error_model="numpy")
def _smoothstep_down_slope(value, start, end):
    s = (value - start) / (end - start)
    if s <= 0.0 or s >= 1.0:
        return 0.0
    return -6.0 * s * (1.0 - s) / (end - start)


@njit(cache=True, error_model="numpy")
def _unilateral_jac(p, rate, k, c, eps):
    """(force, d force / d p, d force / d rate) of :func:`unilateral`."""
    fade = min(max(p / eps, 0.0), 1.0)
    value = k * smooth_ramp(p, eps) + c * rate * fade
    if value <= 0.0:
        return 0.0, 0.0, 0.0
    fade_slope = 1.0 / eps if 0.0 < p < eps else 0.0
    return value, k * _ramp_slope(p, eps) + c * rate * fade_slope, c * fade


@njit(cache=True, error_model="numpy", inline="always")
def pin_force_jac(offset, penetration, offset_rate, penetration_rate, cp, jac):
    """:func:`pin_force` and its derivatives: jac[0, :] (lateral) and jac[1, :]
    (vertical) by (offset, penetration, offset rate, penetration rate)."""
    for i in range(2):
        for j in range(4):
            jac[i, j] = 0.0
    if cp[LAW_] == 0.0:
        half = 0.5 * cp[WIDTH_]
        sign = 1.0 if offset >= 0.0 else -1.0
        under = smoothstep_down(abs(offset), half - cp[EDGE_], half)
        under_slope = sign * _smoothstep_down_slope(abs(offset), half - cp[EDGE_], half)
        push, push_p, push_rate = _unilateral_jac(penetration, penetration_rate, cp[KV_],
                                                  cp[CV_], cp[SMOOTH_])
        vertical = under * push
        jac[1, 0] = under_slope * push
        jac[1, 1] = under * push_p
        jac[1, 3] = under * push_rate
        depth = smoothstep_down(-penetration, 0.0, cp[DEPTH_])
        depth_slope = -_smoothstep_down_slope(-penetration, 0.0, cp[DEPTH_])
        slot = smoothstep_down(abs(offset), cp[SLOT_] - cp[EDGE_], cp[SLOT_])
        slot_slope = sign * _smoothstep_down_slope(abs(offset), cp[SLOT_] - cp[EDGE_],
                                                   cp[SLOT_])
        spring = cp[KL_] * offset + cp[CL_] * offset_rate
        engaged = depth * slot
        jac[0, 0] = depth * slot_slope * spring + engaged * cp[KL_]
        jac[0, 1] = depth_slope * slot * spring
        jac[0, 2] = engaged * cp[CL_]
        return engaged * spring, vertical
    vertical = cp[KV_] * penetration + cp[CV_] * penetration_rate
    if penetration > 0.0 and vertical > 0.0:
        jac[0, 0], jac[0, 2] = cp[KL_], cp[CL_]
        jac[1, 1], jac[1, 3] = cp[KV_], cp[CV_]
        return cp[KL_] * offset + cp[CL_] * offset_rate, vertical
    return 0.0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def bearer_jacobian(loc, radius1, radius2, cp, out, jac, pin_jac):
    """:func:`bearer_forces` and its Jacobian jac (6, 12) by the 12 local inputs."""
    for i in range(6):
        for j in range(12):
            jac[i, j] = 0.0
    # Decks: force on node z from unilateral(-z, -z').
    for rail in range(2):
        force, slope, rate_slope = _unilateral_jac(-loc[2 * rail + 1], -loc[5 + 2 * rail],
                                                   cp[DECK_K_], cp[DECK_C_], cp[DECK_S_])
        out[2 * rail] = 0.0
        out[2 * rail + 1] = force
        jac[2 * rail + 1, 2 * rail + 1] = -slope
        jac[2 * rail + 1, 5 + 2 * rail] = -rate_slope
    # Hopper: linear spring-damper between the two nodes.
    hy = cp[HOP_K_] * (loc[2] - loc[0]) + cp[HOP_C_] * (loc[6] - loc[4])
    hz = cp[HOP_K_] * (loc[3] - loc[1]) + cp[HOP_C_] * (loc[7] - loc[5])
    out[0] += hy
    out[2] -= hy
    out[1] += hz
    out[3] -= hz
    for axis in range(2):
        for rail in range(2):
            sign = 1.0 if rail == 0 else -1.0
            row = 2 * rail + axis
            jac[row, axis] -= sign * cp[HOP_K_]
            jac[row, 2 + axis] += sign * cp[HOP_K_]
            jac[row, 4 + axis] -= sign * cp[HOP_C_]
            jac[row, 6 + axis] += sign * cp[HOP_C_]
    # Pins: f(offset, penetration, rates) with offset = p_y(theta) - y, etc.
    for j in range(2):
        theta = loc[8 + 2 * j]
        omega = loc[9 + 2 * j]
        r = radius1 if j == 0 else radius2
        sn, cs = math.sin(theta), math.cos(theta)
        jy, jz = r * sn, r * cs
        fy, fz = pin_force_jac(r * (1.0 - cs) - loc[2 * j], r * sn - cp[CLEAR_] - loc[2 * j + 1],
                               jy * omega - loc[4 + 2 * j], jz * omega - loc[5 + 2 * j], cp,
                               pin_jac)
        out[2 * j] += fy
        out[2 * j + 1] += fz
        out[4 + j] = fy * jy + fz * jz
        # d(offset, penetration, offset rate, penetration rate) / d theta and / d omega.
        d_theta = (jy, jz, jz * omega, -jy * omega)
        d_omega = (0.0, 0.0, jy, jz)
        for axis in range(2):
            row = 2 * j + axis
            g = pin_jac[axis]
            jac[row, 2 * j] -= g[0]
            jac[row, 2 * j + 1] -= g[1]
            jac[row, 4 + 2 * j] -= g[2]
            jac[row, 5 + 2 * j] -= g[3]
            jac[row, 8 + 2 * j] += (g[0] * d_theta[0] + g[1] * d_theta[1] + g[2] * d_theta[2]
                                    + g[3] * d_theta[3])
            jac[row, 9 + 2 * j] += g[2] * d_omega[2] + g[3] * d_omega[3]
        # T_L = fy jy + fz jz, with jy, jz functions of theta.
        row = 4 + j
        columns = (2 * j, 2 * j + 1, 4 + 2 * j, 5 + 2 * j)
        for k in range(4):
            g = pin_jac[0, k] * jy + pin_jac[1, k] * jz
            jac[row, columns[k]] = -g
            jac[row, 8 + 2 * j] += g * d_theta[k]
            jac[row, 9 + 2 * j] += g * d_omega[k]
        jac[row, 8 + 2 * j] += fy * jz - fz * jy


@njit(cache=True, error_model="numpy", inline="always")
def command(t, steps, duration, initial):
    """Sigmoid-shaped cam-angle command [rad] and its rate [rad/s] (command.py)."""
    angle, level, rate = initial, initial, 0.0
    for m in range(steps.shape[0]):
        s = (t - steps[m, 0]) / duration
        delta = steps[m, 1] - level
        if s >= 1.0:
            angle += delta
        elif s > 0.0:
            angle += delta * s * s * s * (s * (6.0 * s - 15.0) + 10.0)
            rate += delta * 30.0 * s * s * (1.0 - s) ** 2 / duration
        level = steps[m, 1]
    return angle, rate


@njit(cache=True, error_model="numpy", inline="always")
def drift_multiplier(t, drifts, d, parameter):
    """Product of the drift multipliers on drive ``d``'s parameter (0: R, 1: K_T)."""
    factor = 1.0
    for m in range(drifts.shape[0]):
        if int(drifts[m, 0]) == d and int(drifts[m, 1]) == parameter:
            duration = drifts[m, 4]
            progress = 1.0 if duration <= 0.0 else min(max((t - drifts[m, 2]) / duration,
                                                           0.0), 1.0)
            factor *= 1.0 + (drifts[m, 3] - 1.0) * progress
    return factor


@njit(cache=True, error_model="numpy")
def _pi(error, integral, kp, ki, limit, feedforward):
    raw = feedforward + kp * error + ki * integral
    output = min(max(raw, -limit), limit)
    return output, error + (output - raw) / kp


@njit(cache=True, error_model="numpy", inline="always")
def drive_local(t, d, s, load_torque, drive, mode, ctl, reference, drifts, out):
    """d/dt of drive ``d``'s 8 local states s = [i, theta_M, omega_M, theta_C, omega_C,
    int e_theta, int e_omega, int e_i] under load torque T_L [N m]; returns the applied
    voltage [V].  The cascade of cascade.py, the drive of drive.py."""
    powered = mode[d, POWERED_] > 0.5
    p = drive[d]
    frozen = mode[d, FROZEN_]
    current_reading = s[0] if powered else 0.0
    angle_reading = s[3] if frozen != frozen else frozen
    speed_ref, rate_p = _pi(reference[0] - angle_reading, s[5], ctl[KPP_], ctl[KIP_],
                            ctl[WLIM_], ctl[FF_] * reference[1])
    current_ref, rate_w = _pi(speed_ref - s[2], s[6], ctl[KPW_], ctl[KIW_], ctl[ILIM_], 0.0)
    demand, rate_i = _pi(current_ref - current_reading, s[7], ctl[KPI_], ctl[KII_],
                         ctl[VSUP_], 0.0)
    resistance = p[R_]
    torque_constant = p[KT_]
    if drifts.shape[0]:
        resistance *= drift_multiplier(t, drifts, d, 0)
        torque_constant *= drift_multiplier(t, drifts, d, 1)
    if powered:
        voltage = min(max(demand, -p[VMAX_]), p[VMAX_])
        current = s[0]
        out[0] = (voltage - resistance * current - p[KB_] * s[2]) / p[L_]
        out[5], out[6], out[7] = rate_p, rate_w, rate_i
    else:
        voltage = 0.0
        current = 0.0
        out[0] = 0.0
        out[5], out[6], out[7] = 0.0, 0.0, 0.0
    t_go = p[KGH_] * (s[1] / p[N_] - s[3])
    friction = p[TC_]
    if mode[d, BRAKE_] > 0.5 and not powered:
        friction += p[TB_]
    friction *= math.tanh(s[2] / p[WEPS_])
    out[1] = s[2]
    out[2] = (torque_constant * current - p[BM_] * s[2] - t_go / p[N_] - friction) / p[J_]
    if mode[d, JAMMED_] > 0.5:
        out[3] = 0.0
        out[4] = 0.0
    else:
        out[3] = s[4]
        out[4] = (t_go - p[BC_] * s[4] - load_torque) / p[JC_]
    return voltage


@njit(cache=True, error_model="numpy")
def _saturated(raw, limit):
    return raw > limit or raw < -limit


@njit(cache=True, error_model="numpy", inline="always")
def drive_jacobian(t, d, s, load_torque, drive, mode, ctl, reference, drifts, jac, grad):
    """d drive_local / d (s, T_L) analytically: jac (8, 9); grad is (4, 8) scratch.

    The saturations are differentiated on the side they are on (a W-method needs
    only an approximate Jacobian; the tests check this one against differences)."""
    for i in range(8):
        for j in range(9):
            jac[i, j] = 0.0
    powered = mode[d, POWERED_] > 0.5
    p = drive[d]
    frozen = mode[d, FROZEN_]
    kpp, kip, kpw, kiw, kpi, kii = ctl[KPP_], ctl[KIP_], ctl[KPW_], ctl[KIW_], ctl[KPI_], ctl[KII_]
    current_reading = s[0] if powered else 0.0
    angle_reading = s[3] if frozen != frozen else frozen
    g_raw_p, g_ref_w, g_raw_w, g_ref_i = grad[0], grad[1], grad[2], grad[3]
    for j in range(8):
        g_raw_p[j] = 0.0
        g_raw_w[j] = 0.0
    # Position loop.
    raw_p = ctl[FF_] * reference[1] + kpp * (reference[0] - angle_reading) + kip * s[5]
    if frozen != frozen:
        g_raw_p[3] = -kpp
    g_raw_p[5] = kip
    speed_ref = min(max(raw_p, -ctl[WLIM_]), ctl[WLIM_])
    sat_p = _saturated(raw_p, ctl[WLIM_])
    for j in range(8):
        g_ref_w[j] = 0.0 if sat_p else g_raw_p[j]
    # Speed loop.
    raw_w = kpw * (speed_ref - s[2]) + kiw * s[6]
    for j in range(8):
        g_raw_w[j] = kpw * g_ref_w[j]
    g_raw_w[2] -= kpw
    g_raw_w[6] += kiw
    current_ref = min(max(raw_w, -ctl[ILIM_]), ctl[ILIM_])
    sat_w = _saturated(raw_w, ctl[ILIM_])
    for j in range(8):
        g_ref_i[j] = 0.0 if sat_w else g_raw_w[j]
    # Current loop: raw_i = kpi (i_ref - i) + kii int e_i; V = clip(clip(raw_i)).
    raw_i = kpi * (current_ref - current_reading) + kii * s[7]
    demand = min(max(raw_i, -ctl[VSUP_]), ctl[VSUP_])
    sat_i = _saturated(raw_i, ctl[VSUP_])
    sat_v = _saturated(demand, p[VMAX_])
    resistance = p[R_]
    torque_constant = p[KT_]
    if drifts.shape[0]:
        resistance *= drift_multiplier(t, drifts, d, 0)
        torque_constant *= drift_multiplier(t, drifts, d, 1)
    if powered:
        for j in range(8):
            g_raw_i = kpi * g_ref_i[j] + (kii if j == 7 else 0.0) - (kpi if j == 0 else 0.0)
            g_demand = 0.0 if sat_i else g_raw_i
            g_voltage = 0.0 if sat_v else g_demand
            jac[0, j] = g_voltage / p[L_]
            jac[5, j] = (-(1.0 if (j == 3 and frozen != frozen) else 0.0)
                         + (g_ref_w[j] - g_raw_p[j]) / kpp)
            jac[6, j] = g_ref_w[j] - (1.0 if j == 2 else 0.0) + (g_ref_i[j] - g_raw_w[j]) / kpw
            jac[7, j] = g_ref_i[j] - (1.0 if j == 0 else 0.0) + (g_demand - g_raw_i) / kpi
        jac[0, 0] -= resistance / p[L_]
        jac[0, 2] -= p[KB_] / p[L_]
        jac[2, 0] = torque_constant / p[J_]
    n, k = p[N_], p[KGH_]
    jac[1, 2] = 1.0
    friction = p[TC_]
    if mode[d, BRAKE_] > 0.5 and not powered:
        friction += p[TB_]
    th = math.tanh(s[2] / p[WEPS_])
    jac[2, 1] = -k / (n * n * p[J_])
    jac[2, 2] = -(p[BM_] + friction * (1.0 - th * th) / p[WEPS_]) / p[J_]
    jac[2, 3] = k / (n * p[J_])
    if mode[d, JAMMED_] < 0.5:
        jac[3, 4] = 1.0
        jac[4, 1] = k / (n * p[JC_])
        jac[4, 3] = -k / p[JC_]
        jac[4, 4] = -p[BC_] / p[JC_]
        jac[4, 8] = -1.0 / p[JC_]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def _ports(x, shapes, nm, rail, rates, out):
    """Port displacements (or rates) of ``rail``: shapes @ q."""
    offset = (2 * rail + (1 if rates else 0)) * nm
    for p in range(shapes.shape[0]):
        total = 0.0
        for k in range(nm):
            total += shapes[p, k] * x[offset + k]
        out[p] = total


@njit(cache=True, error_model="numpy", inline="always")
def _all_ports(x, shapes, nm, ua, ub, va, vb):
    """Both rails' port displacements (ua, ub) and rates (va, vb)."""
    _ports(x, shapes, nm, 0, False, ua)
    _ports(x, shapes, nm, 1, False, ub)
    _ports(x, shapes, nm, 0, True, va)
    _ports(x, shapes, nm, 1, True, vb)


@njit(cache=True, error_model="numpy", inline="always")
def _bearer_inputs(b, nb, ua, ub, va, vb, x, drive_offset, loc):
    loc[0], loc[1] = ua[b], ua[nb + b]
    loc[2], loc[3] = ub[b], ub[nb + b]
    loc[4], loc[5] = va[b], va[nb + b]
    loc[6], loc[7] = vb[b], vb[nb + b]
    for j in range(2):
        base = drive_offset + 5 * (2 * b + j)
        loc[8 + 2 * j] = x[base + 3]
        loc[9 + 2 * j] = x[base + 4]


@njit(cache=True, error_model="numpy", inline="always")
def _drive_inputs(x, d, nd, drive_offset, s):
    base = drive_offset + 5 * d
    for j in range(5):
        s[j] = x[base + j]
    control = drive_offset + 5 * nd
    s[5] = x[control + d]
    s[6] = x[control + nd + d]
    s[7] = x[control + 2 * nd + d]


@njit(cache=True, error_model="numpy", inline="always")
def mirror(z, nm, nd):
    """Copy rail A's modal values onto rail B's and each M1 drive's onto its M2 (the
    symmetric half of a state or a rate)."""
    for k in range(2 * nm):
        z[2 * nm + k] = z[k]
    drive_offset = 4 * nm
    control = drive_offset + 5 * nd
    for d in range(0, nd, 2):
        for j in range(5):
            z[drive_offset + 5 * (d + 1) + j] = z[drive_offset + 5 * d + j]
        for loop in range(3):
            z[control + loop * nd + d + 1] = z[control + loop * nd + d]


@njit(cache=True, error_model="numpy")
def rhs(t, x, out, omega2, damping, gravity, shapes, drive, cp, ctl, steps, mode, drifts,
        work, forces, torques, half):
    """dx/dt of the whole switch into ``out``; ``forces`` (2, 2 nb) and ``torques`` (nd)
    receive the port forces and load torques.

    ``half``: the state is symmetric (rail B = rail A, each M2 = its M1, and so are the
    mode and the drives): only rail A and the M1 drives are computed, then mirrored.
    """
    nm = omega2.size
    nb = shapes.shape[0] // 2
    nd = 2 * nb
    drive_offset = 4 * nm
    ua, ub, va, vb = work[0], work[1], work[2], work[3]
    loc, local_out, s, ds = work[4], work[5], work[6], work[7]
    _ports(x, shapes, nm, 0, False, ua)
    _ports(x, shapes, nm, 0, True, va)
    if half:
        for p in range(2 * nb):
            ub[p] = ua[p]
            vb[p] = va[p]
    else:
        _ports(x, shapes, nm, 1, False, ub)
        _ports(x, shapes, nm, 1, True, vb)
    for b in range(nb):
        _bearer_inputs(b, nb, ua, ub, va, vb, x, drive_offset, loc)
        bearer_forces(loc, drive[2 * b, RADIUS_], drive[2 * b + 1, RADIUS_], cp, local_out)
        forces[0, b], forces[0, nb + b] = local_out[0], local_out[1]
        forces[1, b], forces[1, nb + b] = local_out[2], local_out[3]
        torques[2 * b], torques[2 * b + 1] = local_out[4], local_out[5]
    for r in range(1 if half else 2):
        q0 = 2 * r * nm
        v0 = q0 + nm
        for k in range(nm):
            load = gravity[k]
            for p in range(2 * nb):
                load += shapes[p, k] * forces[r, p]
            out[q0 + k] = x[v0 + k]
            out[v0 + k] = load - omega2[k] * x[q0 + k] - damping[k] * x[v0 + k]
    reference = work[8]
    reference[0], reference[1] = command(t, steps, ctl[CMD_T_], ctl[CMD_0_])
    control = drive_offset + 5 * nd
    for d in range(0, nd, 2 if half else 1):
        _drive_inputs(x, d, nd, drive_offset, s)
        drive_local(t, d, s, torques[d], drive, mode, ctl, reference, drifts, ds)
        base = drive_offset + 5 * d
        for j in range(5):
            out[base + j] = ds[j]
        out[control + d] = ds[5]
        out[control + nd + d] = ds[6]
        out[control + 2 * nd + d] = ds[7]
    if half:
        mirror(out, nm, nd)


@njit(cache=True, error_model="numpy")
def sample_outputs(states, shapes, drive, cp, ports, pins, nodes, bearers_out):
    """Kinematics and forces of every sample (what :meth:`SwitchSystem.interaction`
    gives, for labelling results), from states (n, N).

    ports (n, 4, 2, nb): lateral, vertical, lateral rate, vertical rate per rail, bearer;
    pins (n, 5, nd): pin y, pin z, pin force y, pin force z, load torque;
    nodes (n, 3, 2, nb): deck force, node force y, node force z;
    bearers_out (n, 2, nb): hopper force on rail A, y and z.
    """
    n_samples = states.shape[0]
    nd = drive.shape[0]
    nb = nd // 2
    nm = (states.shape[1] - 8 * nd) // 4
    drive_offset = 4 * nm
    for row in range(n_samples):
        x = states[row]
        for rail in range(2):
            for rate in range(2):
                offset = (2 * rail + rate) * nm
                for p in range(2 * nb):
                    total = 0.0
                    for k in range(nm):
                        total += shapes[p, k] * x[offset + k]
                    ports[row, 2 * rate + p // nb, rail, p % nb] = total
        for b in range(nb):
            for rail in range(2):
                z, vz = ports[row, 1, rail, b], ports[row, 3, rail, b]
                deck = unilateral(-z, -vz, cp[DECK_K_], cp[DECK_C_], cp[DECK_S_])
                nodes[row, 0, rail, b] = deck
                nodes[row, 1, rail, b] = 0.0
                nodes[row, 2, rail, b] = deck
            hy = (cp[HOP_K_] * (ports[row, 0, 1, b] - ports[row, 0, 0, b])
                  + cp[HOP_C_] * (ports[row, 2, 1, b] - ports[row, 2, 0, b]))
            hz = (cp[HOP_K_] * (ports[row, 1, 1, b] - ports[row, 1, 0, b])
                  + cp[HOP_C_] * (ports[row, 3, 1, b] - ports[row, 3, 0, b]))
            bearers_out[row, 0, b], bearers_out[row, 1, b] = hy, hz
            nodes[row, 1, 0, b] += hy
            nodes[row, 1, 1, b] -= hy
            nodes[row, 2, 0, b] += hz
            nodes[row, 2, 1, b] -= hz
        for d in range(nd):
            rail, b = d % 2, d // 2
            theta = x[drive_offset + 5 * d + 3]
            omega = x[drive_offset + 5 * d + 4]
            r = drive[d, RADIUS_]
            sn, cs = math.sin(theta), math.cos(theta)
            pin_y, pin_z = r * (1.0 - cs), r * sn - cp[CLEAR_]
            jy, jz = r * sn, r * cs
            fy, fz = pin_force(pin_y - ports[row, 0, rail, b], pin_z - ports[row, 1, rail, b],
                               jy * omega - ports[row, 2, rail, b],
                               jz * omega - ports[row, 3, rail, b], cp)
            pins[row, 0, d], pins[row, 1, d] = pin_y, pin_z
            pins[row, 2, d], pins[row, 3, d] = fy, fz
            pins[row, 4, d] = fy * jy + fz * jz
            nodes[row, 1, rail, b] += fy
            nodes[row, 2, rail, b] += fz


# -- structured W and the solve of (I - mu W) z = b ----------------------------------------
@njit(cache=True, error_model="numpy")
def jacobian(t, x, shapes, drive, cp, ctl, steps, mode, drifts, work, bearer_jac, drive_jac,
             grad, pin_jac, half):
    """Local Jacobians, analytically (``half``: the M1 drives' only, see :func:`rhs`).

    bearer_jac (nb, 6, 12): d bearer_forces / d loc;
    drive_jac (nd, 8, 9): d drive_local / d (s, T_L), with T_L's dependence on the
    drive's own cam angle and speed folded into columns 3 and 4.
    """
    nd = drive.shape[0]
    nm = (x.size - 8 * nd) // 4
    nb = shapes.shape[0] // 2
    drive_offset = 4 * nm
    ua, ub, va, vb = work[0], work[1], work[2], work[3]
    loc, base_out, s, reference = work[4], work[5], work[6], work[8]
    _all_ports(x, shapes, nm, ua, ub, va, vb)
    reference[0], reference[1] = command(t, steps, ctl[CMD_T_], ctl[CMD_0_])
    for b in range(nb):
        _bearer_inputs(b, nb, ua, ub, va, vb, x, drive_offset, loc)
        bearer_jacobian(loc, drive[2 * b, RADIUS_], drive[2 * b + 1, RADIUS_], cp, base_out,
                        bearer_jac[b], pin_jac)
        for j in range(1 if half else 2):
            d = 2 * b + j
            _drive_inputs(x, d, nd, drive_offset, s)
            drive_jacobian(t, d, s, base_out[4 + j], drive, mode, ctl, reference, drifts,
                           drive_jac[d], grad)
            for row in range(8):
                drive_jac[d, row, 3] += drive_jac[d, row, 8] * bearer_jac[b, 4 + j, 8 + 2 * j]
                drive_jac[d, row, 4] += drive_jac[d, row, 8] * bearer_jac[b, 4 + j, 9 + 2 * j]


@njit(cache=True, error_model="numpy")
def jacobian_differences(t, x, shapes, drive, cp, ctl, steps, mode, drifts, work, bearer_jac,
                         drive_jac):
    """The same local Jacobians by forward differences (a check on :func:`jacobian`)."""
    nm = (x.size - 5 * drive.shape[0] - 3 * drive.shape[0]) // 4
    nb = shapes.shape[0] // 2
    nd = 2 * nb
    drive_offset = 4 * nm
    ua, ub, va, vb = work[0], work[1], work[2], work[3]
    loc, base_out, trial_out = work[4], work[5], work[9]
    s, ds, ds_trial, reference = work[6], work[7], work[10], work[8]
    _all_ports(x, shapes, nm, ua, ub, va, vb)
    reference[0], reference[1] = command(t, steps, ctl[CMD_T_], ctl[CMD_0_])
    for b in range(nb):
        _bearer_inputs(b, nb, ua, ub, va, vb, x, drive_offset, loc)
        r1, r2 = drive[2 * b, RADIUS_], drive[2 * b + 1, RADIUS_]
        bearer_forces(loc, r1, r2, cp, base_out)
        for col in range(12):
            if col < 4:
                delta = 1e-9
            elif col < 8:
                delta = 1e-7
            elif col % 2 == 0:
                delta = 1e-8
            else:
                delta = 1e-6
            keep = loc[col]
            loc[col] = keep + delta
            bearer_forces(loc, r1, r2, cp, trial_out)
            loc[col] = keep
            for row in range(6):
                bearer_jac[b, row, col] = (trial_out[row] - base_out[row]) / delta
        for j in range(2):
            d = 2 * b + j
            _drive_inputs(x, d, nd, drive_offset, s)
            load = base_out[4 + j]
            drive_local(t, d, s, load, drive, mode, ctl, reference, drifts, ds)
            for col in range(9):
                delta = 1e-7 * (1.0 + abs(s[col])) if col < 8 else 1e-6 * (1.0 + abs(load))
                if col < 8:
                    keep = s[col]
                    s[col] = keep + delta
                    drive_local(t, d, s, load, drive, mode, ctl, reference, drifts, ds_trial)
                    s[col] = keep
                else:
                    drive_local(t, d, s, load + delta, drive, mode, ctl, reference, drifts,
                                ds_trial)
                for row in range(8):
                    drive_jac[d, row, col] = (ds_trial[row] - ds[row]) / delta
            for row in range(8):
                drive_jac[d, row, 3] += drive_jac[d, row, 8] * bearer_jac[b, 4 + j, 8 + 2 * j]
                drive_jac[d, row, 4] += drive_jac[d, row, 8] * bearer_jac[b, 4 + j, 9 + 2 * j]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def lu_factor_block(a, pivots, d, n):
    """In-place LU with partial pivoting of the leading n x n part of the block ``a[d]``
    (blocks of a 3-D array: no array views in the hot loop)."""
    for k in range(n):
        best, row = abs(a[d, k, k]), k
        for i in range(k + 1, n):
            if abs(a[d, i, k]) > best:
                best, row = abs(a[d, i, k]), i
        pivots[d, k] = row
        if row != k:
            for j in range(n):
                a[d, k, j], a[d, row, j] = a[d, row, j], a[d, k, j]
        inverse = 1.0 / a[d, k, k]
        for i in range(k + 1, n):
            a[d, i, k] *= inverse
            factor = a[d, i, k]
            for j in range(k + 1, n):
                a[d, i, j] -= factor * a[d, k, j]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def lu_solve_block(a, pivots, d, b, offset, n):
    """Solve in place on ``b[offset: offset + n]`` with the factors of
    :func:`lu_factor_block`."""
    for k in range(n):
        row = pivots[d, k]
        if row != k:
            b[offset + k], b[offset + row] = b[offset + row], b[offset + k]
    for i in range(n):
        total = b[offset + i]
        for j in range(i):
            total -= a[d, i, j] * b[offset + j]
        b[offset + i] = total
    for i in range(n - 1, -1, -1):
        total = b[offset + i]
        for j in range(i + 1, n):
            total -= a[d, i, j] * b[offset + j]
        b[offset + i] = total / a[d, i, i]


@njit(cache=True, error_model="numpy")
def _global_port(b, nb, local):
    """Index of bearer-local port value (yA, zA, yB, zB) in the 4 nb port vector."""
    rail = local // 2
    return rail * 2 * nb + (local % 2) * nb + b


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH)
def factor(mu, omega2, damping, shapes, bearer_jac, drive_jac, fac, flex, drive_lu,
           drive_piv, drive_w, port_m, port_n, port_a, port_piv, half):
    """Factor (I - mu W): modal gains ``fac``, one-step port flexibility ``flex``,
    drive blocks, and the port-force system ``port_a`` (one block, (1, 4 nb, 4 nb)).

    ``half``: W restricted to symmetric vectors (rail B = rail A, M2 = M1), where the
    hopper carries nothing: the M1 drive blocks and rail A's 2 nb port forces only.
    """
    nm = omega2.size
    nb = shapes.shape[0] // 2
    nd = 2 * nb
    for k in range(nm):
        fac[k] = 1.0 / (1.0 + mu * damping[k] + mu * mu * omega2[k])
    for p in range(2 * nb):
        for q in range(p, 2 * nb):                 # symmetric
            total = 0.0
            for k in range(nm):
                total += shapes[p, k] * fac[k] * shapes[q, k]
            flex[p, q] = mu * mu * total
            flex[q, p] = flex[p, q]
    for d in range(0, nd, 2 if half else 1):
        for i in range(8):
            for j in range(8):
                drive_lu[d, i, j] = (1.0 if i == j else 0.0) - mu * drive_jac[d, i, j]
        lu_factor_block(drive_lu, drive_piv, d, 8)
        for i in range(8):
            drive_w[d, i] = mu * drive_jac[d, i, 8]
        lu_solve_block(drive_lu, drive_piv, d, drive_w[d], 0, 8)
    # Port-force relation at each bearer: F = M U + N U' + c.
    for b in range(nb):
        for i in range(4):
            for j in range(4):
                m = bearer_jac[b, i, j]
                n = bearer_jac[b, i, 4 + j]
                for jj in range(2):
                    d = 2 * b + (0 if half else jj)
                    coupling = (bearer_jac[b, i, 8 + 2 * jj] * drive_w[d, 3]
                                + bearer_jac[b, i, 9 + 2 * jj] * drive_w[d, 4])
                    m += coupling * bearer_jac[b, 4 + jj, j]
                    n += coupling * bearer_jac[b, 4 + jj, 4 + j]
                port_m[b, i, j] = m
                port_n[b, i, j] = n
    # A = I - M G - N G / mu, G block diagonal by rail (half: rail A's rows, with
    # rail B's columns folded onto rail A's).
    n_ports = (2 if half else 4) * nb
    for i in range(n_ports):
        for j in range(n_ports):
            port_a[0, i, j] = 1.0 if i == j else 0.0
    for b in range(nb):
        for i in range(2 if half else 4):
            gi = _global_port(b, nb, i)
            for lj in range(4):
                rail = 0 if half else lj // 2
                p = (lj % 2) * nb + b
                m = port_m[b, i, lj] + port_n[b, i, lj] / mu
                if m != 0.0:
                    for q in range(2 * nb):
                        port_a[0, gi, rail * 2 * nb + q] -= m * flex[p, q]
    lu_factor_block(port_a, port_piv, 0, n_ports)


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH)
def solve(mu, rhs_vec, z, omega2, shapes, fac, flex, drive_lu, drive_piv, drive_w, port_m,
          port_n, port_a, port_piv, bearer_jac, work, half):
    """z = (I - mu W)^-1 rhs_vec with the factors of :func:`factor` (``half``: for a
    symmetric rhs_vec, whose solution is symmetric)."""
    nm = omega2.size
    nb = shapes.shape[0] // 2
    nd = 2 * nb
    drive_offset = 4 * nm
    control = drive_offset + 5 * nd
    rails = 1 if half else 2
    n_ports = 2 * rails * nb
    u0, ud0, port_f, y0 = work[0], work[1], work[2], work[3]
    # Modes: zv0 = fac (bv - mu w^2 bq), zq0 = bq + mu zv0 (kept in z for now).
    for r in range(rails):
        q0 = 2 * r * nm
        v0 = q0 + nm
        for k in range(nm):
            zv = fac[k] * (rhs_vec[v0 + k] - mu * omega2[k] * rhs_vec[q0 + k])
            z[v0 + k] = zv
            z[q0 + k] = rhs_vec[q0 + k] + mu * zv
        for p in range(2 * nb):
            tu, tv = 0.0, 0.0
            for k in range(nm):
                tu += shapes[p, k] * z[q0 + k]
                tv += shapes[p, k] * z[v0 + k]
            u0[r * 2 * nb + p] = tu
            ud0[r * 2 * nb + p] = tv
    # Drives: y0 = S^-1 b (stored per drive in y0[8 d: 8 d + 8]).
    step = 2 if half else 1
    for d in range(0, nd, step):
        base = drive_offset + 5 * d
        for j in range(5):
            y0[8 * d + j] = rhs_vec[base + j]
        y0[8 * d + 5] = rhs_vec[control + d]
        y0[8 * d + 6] = rhs_vec[control + nd + d]
        y0[8 * d + 7] = rhs_vec[control + 2 * nd + d]
        lu_solve_block(drive_lu, drive_piv, d, y0, 8 * d, 8)
    # Port forces: A F = M U0 + N U0' + c.
    for i in range(n_ports):
        port_f[i] = 0.0
    for b in range(nb):
        for i in range(2 * rails):
            gi = _global_port(b, nb, i)
            total = 0.0
            for j in range(4):
                gj = (j % 2) * nb + b if half else _global_port(b, nb, j)
                total += port_m[b, i, j] * u0[gj] + port_n[b, i, j] * ud0[gj]
            for jj in range(2):
                d = 2 * b + (0 if half else jj)
                total += (bearer_jac[b, i, 8 + 2 * jj] * y0[8 * d + 3]
                          + bearer_jac[b, i, 9 + 2 * jj] * y0[8 * d + 4])
            port_f[gi] = total
    lu_solve_block(port_a, port_piv, 0, port_f, 0, n_ports)
    # Ports: U = U0 + G F, U' = U0' + G F / mu.
    for r in range(rails):
        for p in range(2 * nb):
            total = 0.0
            for q in range(2 * nb):
                total += flex[p, q] * port_f[r * 2 * nb + q]
            u0[r * 2 * nb + p] += total
            ud0[r * 2 * nb + p] += total / mu
    # Drives: y = y0 + w s, s = t_u . U_loc + t_v . U'_loc.
    for d in range(0, nd, step):
        b, jj = d // 2, d % 2
        s = 0.0
        for j in range(4):
            gj = (j % 2) * nb + b if half else _global_port(b, nb, j)
            s += bearer_jac[b, 4 + jj, j] * u0[gj] + bearer_jac[b, 4 + jj, 4 + j] * ud0[gj]
        base = drive_offset + 5 * d
        for j in range(5):
            z[base + j] = y0[8 * d + j] + drive_w[d, j] * s
        z[control + d] = y0[8 * d + 5] + drive_w[d, 5] * s
        z[control + nd + d] = y0[8 * d + 6] + drive_w[d, 6] * s
        z[control + 2 * nd + d] = y0[8 * d + 7] + drive_w[d, 7] * s
    # Modes: zv = zv0 + fac mu Phi^T F, zq = bq + mu zv.
    for r in range(rails):
        q0 = 2 * r * nm
        v0 = q0 + nm
        for k in range(nm):
            load = 0.0
            for p in range(2 * nb):
                load += shapes[p, k] * port_f[r * 2 * nb + p]
            z[v0 + k] += fac[k] * mu * load
            z[q0 + k] = rhs_vec[q0 + k] + mu * z[v0 + k]
    if half:
        mirror(z, nm, nd)


@njit(cache=True, error_model="numpy")
def time_derivative(t, y, f0, f_t, shapes, drive, ctl, steps, mode, drifts, work, torques):
    """df/dt at fixed state by a forward difference: only the drives' controllers (the
    command) and drifts depend on t, at the load torques of the last :func:`rhs` call.

    A Rosenbrock method needs it: without it the stiff current and speed loops, forced by
    the moving command, lose an order (Prothero-Robinson order reduction)."""
    nd = drive.shape[0]
    nm = (y.size - 8 * nd) // 4
    drive_offset = 4 * nm
    control = drive_offset + 5 * nd
    delta = 1e-7 * max(1.0, abs(t))
    s, ds, reference = work[6], work[7], work[8]
    reference[0], reference[1] = command(t + delta, steps, ctl[CMD_T_], ctl[CMD_0_])
    for i in range(drive_offset):
        f_t[i] = 0.0
    for d in range(nd):
        _drive_inputs(y, d, nd, drive_offset, s)
        drive_local(t + delta, d, s, torques[d], drive, mode, ctl, reference, drifts, ds)
        base = drive_offset + 5 * d
        for j in range(5):
            f_t[base + j] = (ds[j] - f0[base + j]) / delta
        f_t[control + d] = (ds[5] - f0[control + d]) / delta
        f_t[control + nd + d] = (ds[6] - f0[control + nd + d]) / delta
        f_t[control + 2 * nd + d] = (ds[7] - f0[control + 2 * nd + d]) / delta


# -- the integrator -------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def integrate_segment(t0, t1, y, h, out_times, out_states, n_out, rtol, atol, max_step,
                      jacobian_every, max_steps, omega2, damping, gravity, shapes, drive, cp,
                      ctl, steps, mode, drifts, stats, half, stops, tableau, gamma,
                      exponent, filtered):
    """Integrate from ``t0`` to ``t1`` in place on ``y``, starting with step ``h``.

    ``half`` integrates a symmetric state on its symmetric half (see :func:`rhs`).
    ``stops`` (sorted) are times a step must end at: where the command starts or
    ends a move, so that no step (nor its dense output) straddles the onset.
    Writes the state at every ``out_times[i]`` in (t0, t1) (Hermite-cubic dense
    output) into ``out_states[i]``, starting at index ``n_out``; returns (next index,
    last accepted step), or (-1, h) if the step fell below 1e-12 s, (-2, t) if more
    than ``max_steps`` steps were tried (t: where it stopped).  W (the local
    Jacobians and df/dt) is refreshed every ``jacobian_every`` accepted steps and
    after a rejected step; (I - gamma h W) is refactored only when W or h changes,
    and h is kept when it would grow by less than 20 %.  ``stats`` accumulates
    steps, rejections, rhs and Jacobian evaluations, and (if it has LIMITED_ + 2 N
    entries) how many accepted steps each state limited, then how many rejections.
    ``tableau`` is a method's table (:func:`w_method_table`) with its ``gamma``;
    ``exponent`` is 1 / (embedded order + 1), the step-size controller's; ``filtered``
    filters the error estimate through (I - gamma h W)^-1.
    """
    n = y.size
    nm = omega2.size
    nb = shapes.shape[0] // 2
    nd = 2 * nb
    n_ports = 4 * nb
    width = max(12, 8 * nd, n_ports, 2 * nb)
    work = np.zeros((12, width))
    forces = np.zeros((2, 2 * nb))
    torques = np.zeros(nd)
    bearer_jac = np.zeros((nb, 6, 12))
    drive_jac = np.zeros((nd, 8, 9))
    fac = np.zeros(nm)
    flex = np.zeros((2 * nb, 2 * nb))
    drive_lu = np.zeros((nd, 8, 8))
    drive_piv = np.zeros((nd, 8), dtype=np.int64)
    drive_w = np.zeros((nd, 8))
    port_m = np.zeros((nb, 4, 4))
    port_n = np.zeros((nb, 4, 4))
    port_a = np.zeros((1, n_ports, n_ports))
    port_piv = np.zeros((1, n_ports), dtype=np.int64)
    solve_work = np.zeros((4, max(n_ports, 8 * nd)))
    f0 = np.empty(n)
    f1 = np.empty(n)
    n_stages = tableau.shape[0]
    ks = np.zeros((n_stages, n))
    estimate = np.zeros(n)
    stage = np.zeros(n)
    y_new = np.zeros(n)
    f_t = np.empty(n)
    grad = np.zeros((4, 8))
    pin_jac = np.zeros((2, 4))
    t = t0
    rhs(t, y, f0, omega2, damping, gravity, shapes, drive, cp, ctl, steps, mode, drifts, work,
        forces, torques, half)
    stats[RHS_] += 1
    jacobian(t, y, shapes, drive, cp, ctl, steps, mode, drifts, work, bearer_jac, drive_jac,
             grad, pin_jac, half)
    time_derivative(t, y, f0, f_t, shapes, drive, ctl, steps, mode, drifts, work, torques)
    stats[JACOBIANS_] += 1
    factored_mu = -1.0
    age = 0
    index = n_out
    tried = 0
    stop = 0
    while t1 - t > 1e-12 * max(1.0, abs(t1)):
        tried += 1
        if tried > max_steps:
            return -2, t
        h = min(h, max_step)
        while stop < stops.size and stops[stop] <= t + 1e-12 * max(1.0, abs(t)):
            stop += 1
        target = t1
        if stop < stops.size and stops[stop] < t1:
            target = stops[stop]
        last = t + h >= target - 1e-12 * max(1.0, abs(target))
        if last:
            h = target - t
        mu = gamma * h
        if mu != factored_mu:
            factor(mu, omega2, damping, shapes, bearer_jac, drive_jac, fac, flex, drive_lu,
                   drive_piv, drive_w, port_m, port_n, port_a, port_piv, half)
            factored_mu = mu
        # The stages, in transformed variables (no products with W):
        #   (I - gamma h W) K_i = f(t + alpha_i h, y + h sum_j A_ij K_j)
        #                         + sum_j C_ij K_j + gamma_i h f_t
        for i in range(n_stages):
            if i == 0:
                g = tableau[0, T_GAMMA] * h
                for m in range(n):
                    stage[m] = f0[m] + g * f_t[m]
            else:
                for m in range(n):
                    y_new[m] = y[m]
                for j in range(i):
                    a = h * tableau[i, T_A + j]
                    if a != 0.0:
                        for m in range(n):
                            y_new[m] += a * ks[j, m]
                rhs(t + tableau[i, T_ALPHA] * h, y_new, f1, omega2, damping, gravity, shapes,
                    drive, cp, ctl, steps, mode, drifts, work, forces, torques, half)
                stats[RHS_] += 1
                g = tableau[i, T_GAMMA] * h
                for m in range(n):
                    stage[m] = f1[m] + g * f_t[m]
                for j in range(i):
                    c = tableau[i, T_A + n_stages + j]
                    if c != 0.0:
                        for m in range(n):
                            stage[m] += c * ks[j, m]
            solve(mu, stage, ks[i], omega2, shapes, fac, flex, drive_lu, drive_piv, drive_w,
                  port_m, port_n, port_a, port_piv, bearer_jac, solve_work, half)
        # The solution and its difference from the embedded one (filtered, if asked,
        # through (I - gamma h W)^-1 so that stiff, decaying components do not count).
        for m in range(n):
            y_new[m] = y[m]
            stage[m] = 0.0
        for j in range(n_stages):
            b = h * tableau[j, T_WEIGHT]
            e = h * tableau[j, T_ERROR]
            for m in range(n):
                y_new[m] += b * ks[j, m]
                stage[m] += e * ks[j, m]
        if filtered:
            solve(mu, stage, estimate, omega2, shapes, fac, flex, drive_lu, drive_piv,
                  drive_w, port_m, port_n, port_a, port_piv, bearer_jac, solve_work, half)
        else:
            for m in range(n):
                estimate[m] = stage[m]
        error = 0.0
        worst = 0
        for i in range(n):
            scale = atol[i] + rtol[i] * max(abs(y[i]), abs(y_new[i]))
            e = abs(estimate[i]) / scale
            if e > error:
                error = e
                worst = i
        if not error <= 1.0:                      # also catches NaN
            stats[REJECTED_] += 1
            if stats.size > LIMITED_ + n + worst:
                stats[LIMITED_ + n + worst] += 1
            h *= max(0.2, 0.8 * error ** -exponent) if error == error else 0.2
            if h < 1e-12:
                return -1, h
            if age > 0:
                rhs(t, y, f0, omega2, damping, gravity, shapes, drive, cp, ctl, steps, mode,
                    drifts, work, forces, torques, half)       # load torques at (t, y) again
                stats[RHS_] += 1
                jacobian(t, y, shapes, drive, cp, ctl, steps, mode, drifts, work, bearer_jac,
                         drive_jac, grad, pin_jac, half)
                time_derivative(t, y, f0, f_t, shapes, drive, ctl, steps, mode, drifts, work,
                                torques)
                stats[JACOBIANS_] += 1
                age = 0
                factored_mu = -1.0
            continue
        stats[STEPS_] += 1
        if stats.size > LIMITED_ + worst:
            stats[LIMITED_ + worst] += 1
        t_new = target if last else t + h
        rhs(t_new, y_new, f1, omega2, damping, gravity, shapes, drive, cp, ctl, steps, mode,
            drifts, work, forces, torques, half)
        stats[RHS_] += 1
        # Dense output on (t, t_new].
        while index < out_times.size and out_times[index] <= t_new and out_times[index] < t1:
            if out_times[index] > t:
                # Cubic Hermite on (y, f) at both ends, written so that a state that
                # did not change (a jammed cam) is reproduced exactly.
                s = (out_times[index] - t) / (t_new - t)
                h10 = s * (1.0 - s) ** 2
                h01 = s * s * (3.0 - 2.0 * s)
                h11 = s * s * (s - 1.0)
                span = t_new - t
                for i in range(n):
                    out_states[index, i] = (y[i] + h01 * (y_new[i] - y[i])
                                            + span * (h10 * f0[i] + h11 * f1[i]))
            index += 1
        for i in range(n):
            y[i] = y_new[i]
            f0[i] = f1[i]
        t = t_new
        age += 1
        if age >= jacobian_every:
            jacobian(t, y, shapes, drive, cp, ctl, steps, mode, drifts, work, bearer_jac,
                     drive_jac, grad, pin_jac, half)
            time_derivative(t, y, f0, f_t, shapes, drive, ctl, steps, mode, drifts, work,
                            torques)
            stats[JACOBIANS_] += 1
            age = 0
            factored_mu = -1.0
        growth = min(4.0, max(0.2, 0.8 * max(error, 1e-10) ** -exponent))
        if growth < 1.0 or growth > 1.2 or factored_mu < 0.0:
            h *= growth
    return index, h
