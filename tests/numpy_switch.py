"""A second implementation of the switch's equations, in NumPy, kept as a check.

The package defines each law once (compiled, in ``switchtwin.parts`` and
``switchtwin.control``).  This module writes the same laws again from MODEL.md,
directly and without the compiled code or its derivatives, and evaluates the
whole right-hand side from a system's state: the tests compare the two to
round-off.  It takes the topology (which ports and drives each part touches)
from the assembly, so any topology can be checked.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from switchtwin.parts.drive import CAM_ANGLE, CAM_SPEED, CURRENT, MOTOR_ANGLE, MOTOR_SPEED
from switchtwin.system import DriveMode, SwitchSystem


# -- the laws (MODEL.md sections 3-5), written afresh ----------------------------------------
def ramp(p, eps):
    return np.where(p <= 0.0, 0.0, np.where(p < eps, p * p / (2.0 * eps), p - 0.5 * eps))


def step_down(value, start, end):
    s = np.clip((value - start) / (end - start), 0.0, 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


def unilateral(p, rate, k, c, eps):
    return max(k * ramp(p, eps) + c * rate * min(max(p / eps, 0.0), 1.0), 0.0)


def pin_in_slot(par, offset, penetration, offset_rate, penetration_rate):
    kv, cv, kl, cl, depth, slot, width, edge, eps = par[:9]
    under = step_down(abs(offset), 0.5 * width - edge, 0.5 * width)
    vertical = under * unilateral(penetration, penetration_rate, kv, cv, eps)
    engaged = step_down(-penetration, 0.0, depth) * step_down(abs(offset), slot - edge, slot)
    return engaged * (kl * offset + cl * offset_rate), vertical


def soft_min(a, b, blend):
    """min(a, b) rounded over ``blend`` (C2): the cubic smooth minimum, and its weight on a."""
    m = max(blend - abs(a - b), 0.0)
    weight = 0.5 * (m / blend) ** 2
    return min(a, b) - m**3 / (6 * blend**2), (1 - weight if a < b else weight)


def solid(faces, blend):
    """Depth of a point in a solid bounded by faces [(distance, unit gradient)], as a
    rounded minimum of the distances, and its gradient."""
    (a, na), (b, nb), (c, nc) = faces
    first, w = soft_min(a, b, blend)
    depth, u = soft_min(first, c, blend)
    return depth, u * (w * np.asarray(na) + (1 - w) * np.asarray(nb)) + (1 - u) * np.asarray(nc)


def hopper_walls(par, offset, penetration, offset_rate, penetration_rate):
    """MODEL.md section 3 / section 7 "Contact": the floor (|y| < w/2, z > 0) and the slot's
    two walls (clearance < |y| < slot, z > -depth, inner faces eps/2 inside the clearance),
    each a penalty on its penetration depth, damped along it, never pulling."""
    kv, cv, kl, cl, depth, slot, width, clearance, edge, eps = par[:10]
    inner = clearance - eps / 2
    v = np.array([offset_rate, penetration_rate])
    total = np.zeros(2)
    for k, c, faces in (
            (kv, cv, [(width / 2 - offset, (-1, 0)), (width / 2 + offset, (1, 0)),
                      (penetration, (0, 1))]),
            (kl, cl, [(offset - inner, (1, 0)), (slot - offset, (-1, 0)),
                      (penetration + depth, (0, 1))]),
            (kl, cl, [(-inner - offset, (-1, 0)), (slot + offset, (1, 0)),
                      (penetration + depth, (0, 1))])):
        d, g = solid(faces, edge)
        if d <= 0.0:
            continue
        elastic = k * float(ramp(d, eps))
        damping = c * (g @ v) * (1 - step_down(d, 0.0, eps))
        if damping < 0.0:
            damping = damping * elastic / (elastic - damping)
        total += (elastic + damping) * g
    return total[0], total[1]


def paper(par, offset, penetration, offset_rate, penetration_rate):
    kv, cv, kl, cl = par[:4]
    vertical = kv * penetration + cv * penetration_rate
    if penetration > 0.0 and vertical > 0.0:
        return kl * offset + cl * offset_rate, vertical
    return 0.0, 0.0




def stretcher(k, c, play, eps, s, rate):
    """A stretcher bar's force on its first node at stretch s: k (|s| - p/2) beyond the play
    p/2 each way, with a C1 onset of length eps centred on |s| = p/2 (a quadratic
    k d^2 / (2 eps) in the depth d = |s| - p/2 + eps/2), plus c s' times the engaged share
    min(d/eps, 1).  The drive rod and the back drive use it too."""
    f = 0.0
    for sign in (1.0, -1.0):
        d = sign * s - 0.5 * play + 0.5 * eps
        if d > 0.0:
            spring = d * d / (2 * eps) if d < eps else d - 0.5 * eps
            f += sign * k * spring + c * rate * min(d / eps, 1.0)
    return f


def drive_rod(par, offset, penetration, offset_rate, penetration_rate):
    """A point machine's rod on its node: the stretcher bar's law on the crank pin's
    lateral offset from the node; nothing vertically."""
    k, c, play, eps = par[:4]
    return stretcher(k, c, play, eps, offset, offset_rate), 0.0


LAWS = {"hopper-walls": hopper_walls, "pin-in-slot": pin_in_slot, "paper": paper,
        "drive-rod": drive_rod}


def command(t, steps, duration, initial):
    angle, level, rate = initial, initial, 0.0
    for moment, target in steps:
        s = (t - moment) / duration
        if s >= 1.0:
            angle += target - level
        elif s > 0.0:
            angle += (target - level) * (6 * s**5 - 15 * s**4 + 10 * s**3)
            rate += (target - level) * (30 * s**4 - 60 * s**3 + 30 * s**2) / duration
        level = target
    return angle, rate


def pi(error, integral, kp, ki, limit, feedforward=0.0):
    raw = feedforward + kp * error + ki * integral
    output = min(max(raw, -limit), limit)
    return output, error + (output - raw) / kp


def numpy_rhs(system: SwitchSystem, t: float, x: np.ndarray, mode: DriveMode) -> np.ndarray:
    """dx/dt of ``system`` (with its compiled cascade) from the laws above."""
    assembly, sw = system.assembly, system.packed
    out = np.zeros_like(x)
    # Port motion.
    u = np.zeros(assembly.n_dofs)
    v = np.zeros(assembly.n_dofs)
    for r, body in enumerate(assembly.bodies):
        q, qd = x[assembly.rail_q[r]], x[assembly.rail_v[r]]
        for p, port in enumerate(assembly.ports):
            if port.rail == r:
                k = body.port_nodes.index(port.node)
                u[2 * p] = body.modal.lateral_shapes[k] @ q
                u[2 * p + 1] = body.modal.vertical_shapes[k] @ q
                v[2 * p] = body.modal.lateral_shapes[k] @ qd
                v[2 * p + 1] = body.modal.vertical_shapes[k] @ qd
    # Connectors.
    force = np.zeros(assembly.n_dofs)
    torque = np.zeros(len(assembly.units))
    for con in assembly.connectors:
        p0 = con.ports[0]
        if con.kind in LAWS:
            unit = assembly.units[con.drive]
            states = assembly.unit_state[con.drive]
            theta, omega = x[states[3]], x[states[4]]
            ay, az, c = unit.cam_lateral_radius, unit.cam_vertical_radius, unit.cam_clearance
            pin = np.array([ay * (1 - np.cos(theta)), az * np.sin(theta) - c])
            dpin = np.array([ay * np.sin(theta), az * np.cos(theta)])
            law = LAWS[con.kind]
            fy, fz = law(con.parameters[3:], pin[0] - u[2 * p0], pin[1] - u[2 * p0 + 1],
                         dpin[0] * omega - v[2 * p0], dpin[1] * omega - v[2 * p0 + 1])
            force[2 * p0] += fy
            force[2 * p0 + 1] += fz
            torque[con.drive] += fy * dpin[0] + fz * dpin[1]
        elif con.kind == "deck":
            k, c, eps = con.parameters[:3]
            force[2 * p0 + 1] += unilateral(-u[2 * p0 + 1], -v[2 * p0 + 1], k, c, eps)
        elif con.kind == "support":
            # A sleeper support: the deck's normal force N, and laterally, stuck, a spring
            # to its anchor and, in contact (faded in over eps), a damper; slipping,
            # exactly -mu N_k in its direction (N_k the elastic part); free, nothing.
            k, c, eps, mu, k_t, c_t = con.parameters[:6]
            normal = unilateral(-u[2 * p0 + 1], -v[2 * p0 + 1], k, c, eps)
            index = assembly.connectors.index(con)
            state = mode.friction[index]
            if state == 0.0:
                fade = min(max(-u[2 * p0 + 1] / eps, 0.0), 1.0)
                lateral = (-k_t * (u[2 * p0] - mode.anchor[index])
                           - c_t * fade * v[2 * p0])
            elif state == 1.0:
                load = unilateral(-u[2 * p0 + 1], 0.0, k, 0.0, eps)   # elastic part
                lateral = -mu * mode.direction[index] * load
            else:
                lateral = 0.0
            force[2 * p0] += lateral
            force[2 * p0 + 1] += normal
        elif con.kind == "stock-rail":
            # Laterally against a fixed face y_s on side s: penetration p = s (y - y_s),
            # pushed back along -s by the deck's unilateral law.
            k, c, eps, side, face = con.parameters[:5]
            force[2 * p0] += -side * unilateral(side * (u[2 * p0] - face), side * v[2 * p0],
                                                k, c, eps)
        elif con.kind == "stretcher-bar":
            # Along y only (:func:`stretcher`).
            p1 = con.ports[1]
            k, c, play, eps = con.parameters[:4]
            f = stretcher(k, c, play, eps, u[2 * p1] - u[2 * p0], v[2 * p1] - v[2 * p0])
            force[2 * p0] += f
            force[2 * p1] -= f
        elif con.kind == "back-drive":
            # From node a to node b along y: the stretcher law on s = y_b - (rho y_a + e);
            # -f on b and, by virtual work, rho f on a.
            p1 = con.ports[1]
            k, c, play, eps, ratio, adjustment = con.parameters[:6]
            f = stretcher(k, c, play, eps, u[2 * p1] - ratio * u[2 * p0] - adjustment,
                          v[2 * p1] - ratio * v[2 * p0])
            force[2 * p0] += ratio * f
            force[2 * p1] -= f
        else:                                        # hopper
            p1 = con.ports[1]
            k, c = con.parameters[:2]
            for axis in (0, 1):
                f = (k * (u[2 * p1 + axis] - u[2 * p0 + axis])
                     + c * (v[2 * p1 + axis] - v[2 * p0 + axis]))
                force[2 * p0 + axis] += f
                force[2 * p1 + axis] -= f
    # Rails: q'' = Phi^T F + g - Omega^2 q - D q'.
    for r, body in enumerate(assembly.bodies):
        modal = body.modal
        load = modal.gravity_load.copy()
        for p, port in enumerate(assembly.ports):
            if port.rail == r:
                k = body.port_nodes.index(port.node)
                load += modal.lateral_shapes[k] * force[2 * p]
                load += modal.vertical_shapes[k] * force[2 * p + 1]
        q, qd = x[assembly.rail_q[r]], x[assembly.rail_v[r]]
        out[assembly.rail_q[r]] = qd
        out[assembly.rail_v[r]] = (load - modal.omega**2 * q
                                   - 2 * modal.damping_ratio * modal.omega * qd)
    # Drives and their cascades (MODEL.md sections 4 and 5).
    cascade = system.controller
    g = cascade.gains
    angle_cmd, rate_cmd = command(t, cascade.command.steps, cascade.command.duration,
                                  cascade.command.initial)
    for d, unit in enumerate(assembly.units):
        p = unit.parameters
        s = assembly.unit_state[d]
        i, theta_m, omega_m, theta_c, omega_c, int_p, int_w, int_i = x[s]
        powered = bool(mode.powered[d])
        resistance, torque_constant = p.resistance, p.torque_constant
        back_emf = p.back_emf_constant
        for drift in mode.drifts:
            if drift.drive == d:
                if drift.parameter == "resistance":
                    resistance *= drift.multiplier(t)
                elif drift.parameter == "torque_constant":
                    torque_constant *= drift.multiplier(t)
                else:
                    back_emf *= drift.multiplier(t)
        winding = resistance                    # heats the winding
        resistance += p.cable_resistance        # the supply cable, in series (no drift)
        reading = theta_c if np.isnan(mode.frozen_angle[d]) else mode.frozen_angle[d]
        current = i if powered else 0.0
        if g.direct_on_line:     # a contactor: the supply in the last step's direction
            level, direction = cascade.command.initial, 0.0
            for moment, target in cascade.command.steps:
                if t >= moment:
                    direction, level = float(np.sign(target - level)), target
            demand, rate_p, rate_w, rate_i = direction * cascade.supply_voltage, 0.0, 0.0, 0.0
        else:
            reference, rate_p = pi(angle_cmd - reading, int_p, g.position_kp, g.position_ki,
                                   g.speed_limit,
                                   g.gear_ratio * rate_cmd if g.feedforward else 0.0)
            current_ref, rate_w = pi(reference - omega_m, int_w, g.speed_kp, g.speed_ki,
                                     g.current_limit)
            demand, rate_i = pi(current_ref - current, int_i, g.current_kp, g.current_ki,
                                cascade.supply_voltage)
        voltage = np.clip(demand, -p.supply_voltage, p.supply_voltage) if powered else 0.0
        # The gearhead: its spring and its structural damping, C_GH = 2 zeta sqrt(K J_eq),
        # J_eq the cam against the rotor through it.
        rotor = p.gear_ratio**2 * (p.motor_inertia + p.gearhead_inertia)
        mode_inertia = p.cam_inertia * rotor / (p.cam_inertia + rotor)
        damping_gh = 2 * p.gearhead_damping_ratio * np.sqrt(p.gearhead_stiffness * mode_inertia)
        # A friction clutch in series: stuck, the spring's twist less its slip so far
        # (the anchor); slipping, exactly its set torque the way it slips.
        if mode.clutch[d] == 1.0:
            t_go = mode.clutch_direction[d] * p.clutch_torque
        else:
            t_go = (p.gearhead_stiffness * (theta_m / p.gear_ratio - theta_c
                                            - mode.clutch_anchor[d])
                    + damping_gh * (omega_m / p.gear_ratio - omega_c))
        level = p.gearhead_coulomb_torque + (p.brake_torque if mode.brake_engaged[d]
                                             and not powered else 0.0)
        friction = level * np.tanh(omega_m / p.friction_speed)
        rates = np.zeros(8)
        terminal = int(mode.terminal[d])
        if powered:
            rates[0] = (voltage - resistance * i - back_emf * omega_m) / p.inductance
            rates[5:] = rate_p, rate_w, rate_i
        elif terminal == 1:                              # shorted terminals
            current = i
            rates[0] = (-resistance * i - p.back_emf_constant * omega_m) / p.inductance
        elif terminal in (2, 3) and not mode.blocked[d]:  # a conducting freewheel diode
            sign = 1.0 if terminal == 2 else -1.0
            drive = -sign * p.diode_voltage - p.back_emf_constant * omega_m
            current = i
            rates[0] = (drive - resistance * i) / p.inductance
        if not mode.stuck[d]:
            rates[1] = omega_m
            rates[2] = (torque_constant * current - p.rotor_damping * omega_m
                        - t_go / p.gear_ratio - friction) / p.rotor_inertia
        # A lock blocked at an end of the travel moves that end's stop to its lock angle.
        low = p.lock_low if mode.lock[d] == 3.0 else p.stop_low
        high = p.lock_high if mode.lock[d] == 2.0 else p.stop_high
        if not mode.jammed[d]:
            rates[3] = omega_c
            stop = (stop_penalty(low - theta_c, -omega_c, p)
                    - stop_penalty(theta_c - high, omega_c, p))
            rates[4] = (t_go - p.cam_damping * omega_c - torque[d] + stop) / p.cam_inertia
        out[s] = rates
        heat = assembly.unit_heat[d]
        if heat >= 0:                     # C dT/dt = R i^2 - (T - T_ambient) / R_th
            out[heat] = (winding * current**2 - (x[heat] - p.ambient_temperature)
                         / p.thermal_resistance) / p.thermal_capacity
    return out


def stop_penalty(overtravel: float, rate: float, p) -> float:
    """An end stop's unilateral penalty [N m] on ``overtravel`` [rad] (MODEL.md: a stiff
    stop beyond the travel), with the contact laws' C1 onset over ``stop_smoothing``."""
    eps = p.stop_smoothing
    if overtravel <= 0.0:
        return 0.0
    spring = overtravel**2 / (2 * eps) if overtravel < eps else overtravel - eps / 2
    value = p.stop_stiffness * spring + p.stop_damping * rate * min(overtravel / eps, 1.0)
    return max(value, 0.0)


# -- the drive's linear model, derived by hand (a check on the compiled drive) --------------
def linear_drive_matrices(p) -> tuple[NDArray, NDArray, NDArray]:
    """Linear model x' = A x + B V + E T_L of one powered, friction-free drive (SI).

    Returns (A (5x5), B (5,), E (5,)) in the state order of :data:`DRIVE_STATES`.
    """
    n = p.gear_ratio
    k = p.gearhead_stiffness
    c = p.gearhead_structural_damping
    A = np.zeros((5, 5))
    A[CURRENT, CURRENT] = -p.circuit_resistance / p.inductance
    A[CURRENT, MOTOR_SPEED] = -p.back_emf_constant / p.inductance
    A[MOTOR_ANGLE, MOTOR_SPEED] = 1.0
    A[MOTOR_SPEED, CURRENT] = p.torque_constant / p.rotor_inertia
    A[MOTOR_SPEED, MOTOR_SPEED] = -(p.rotor_damping + c / (n * n)) / p.rotor_inertia
    A[MOTOR_SPEED, MOTOR_ANGLE] = -k / (n * n * p.rotor_inertia)
    A[MOTOR_SPEED, CAM_ANGLE] = k / (n * p.rotor_inertia)
    A[MOTOR_SPEED, CAM_SPEED] = c / (n * p.rotor_inertia)
    A[CAM_ANGLE, CAM_SPEED] = 1.0
    A[CAM_SPEED, MOTOR_ANGLE] = k / (n * p.cam_inertia)
    A[CAM_SPEED, CAM_ANGLE] = -k / p.cam_inertia
    A[CAM_SPEED, MOTOR_SPEED] = c / (n * p.cam_inertia)
    A[CAM_SPEED, CAM_SPEED] = -(p.cam_damping + c) / p.cam_inertia
    B = np.zeros(5)
    B[CURRENT] = 1.0 / p.inductance
    E = np.zeros(5)
    E[CAM_SPEED] = -1.0 / p.cam_inertia
    return A, B, E




def assert_jacobian_matches_differences(system, t, x, mode, columns) -> None:
    """The switch's analytic Jacobian at ``x`` against central differences of its
    right-hand side, column by column (each to 1e-4 of the column's largest entry)."""
    jac = system.jacobian(t, x, mode)
    for column in columns:
        step = 1e-7 * max(1.0, abs(x[column]))
        up, down = x.copy(), x.copy()
        up[column] += step
        down[column] -= step
        difference = (system.rhs(t, up, mode) - system.rhs(t, down, mode)) / (2 * step)
        scale = np.abs(difference).max() + 1e-9
        assert np.abs(jac[:, column] - difference).max() <= 1e-4 * scale, column
