"""The switch's equations, assembled from its parts by connectivity (compiled).

Nothing here is a physical law of its own: every force, torque and rate comes
from a part's function (:mod:`switchtwin.parts`, :mod:`switchtwin.control`),
and this module only gathers each part's inputs from the state, by the index
arrays of a :class:`Packed` switch that :mod:`switchtwin.assembly` builds from
the design, and scatters its outputs.  Both integration paths run these
functions: the reference path (SciPy) through :class:`switchtwin.system.System`,
the fast path (:mod:`switchtwin.fast`) inside its compiled W-method.

The pieces of a switch:

- **rails** (bodies): each rail's modal coordinates q and rates q',
  ``q'' = Phi_p^T F_p + Phi^T F_gravity - Omega^2 q - D q'``;
- **ports**: a rail node and its two directions (y, z): port dof ``j`` has the
  displacement ``U_j = Phi_j . q`` of its rail;
- **connectors**: stateless parts that make forces on one or two ports from the
  ports' motion and, for a cam pin, from one drive's cam angle and speed; they
  put a load torque on that drive (:data:`CONNECTOR_KINDS`);
- **drive units**: a drive (motor, gearhead, cam) and, with the compiled
  cascade, its three PI states, eight local states in all (:data:`UNIT_STATES`).

Local Jacobians: ``con_jac[c]`` (5, 10) of each connector's outputs (forces on
its ports' y, z, then the torque on its drive) by its inputs (each port's y,
z, y', z', then the drive's cam angle and speed), and ``unit_jac[d]`` (8, 9) of
each unit's rates by its 8 states and its load torque.  ``half``: a switch in a
mirror-symmetric state is computed on its representative half and mirrored.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from switchtwin.control.cascade import DOL_, cascade, contactor_voltage
from switchtwin.control.command import move_direction, sigmoid_command
from switchtwin.parts import (
    back_drive,
    cam,
    deck,
    drive_rod,
    hopper,
    hopper_walls,
    paper_contact,
    pin_in_slot,
    stock_rail,
    stretcher_bar,
)
from switchtwin.parts import clutch, lock, protection, support, thermal
from switchtwin.parts import drive as drive_part
from switchtwin.parts.drive import (
    BC_,
    BM_,
    CGH_,
    CLUTCH_T_,
    LOCK_HI_,
    LOCK_LO_,
    CTH_,
    RTH_,
    STALL_I_,
    TAMB_,
    TTRIP_,
    JC_,
    KB_,
    KGH_,
    KT_,
    L_,
    LHI_,
    LLO_,
    N_,
    SC_,
    SEPS_,
    SHI_,
    SK_,
    SLO_,
    TB_,
    TC_,
    TRIP_I_,
    VD_,
    VMAX_,
    WEPS_,
    J_,
    R_,
    RCABLE_,
)

#: Connector kinds and the parameters each row of ``con_par`` holds.
(PIN_IN_SLOT, PAPER_PIN, DECK, HOPPER, HOPPER_WALLS, SUPPORT, STRETCHER_BAR, STOCK_RAIL,
 DRIVE_ROD, BACK_DRIVE) = range(10)
CONNECTOR_KINDS = {"pin-in-slot": PIN_IN_SLOT, "paper": PAPER_PIN, "deck": DECK,
                   "hopper": HOPPER, "hopper-walls": HOPPER_WALLS, "support": SUPPORT,
                   "stretcher-bar": STRETCHER_BAR, "stock-rail": STOCK_RAIL,
                   "drive-rod": DRIVE_ROD, "back-drive": BACK_DRIVE}
#: A pin connector's row: cam profile (lateral radius, vertical radius, clearance [m]),
#: then its law's parameters.
CAM_AY, CAM_AZ, CAM_CLEARANCE, LAW_ = range(4)
N_CONNECTOR_PARAMETERS = 16


@njit(cache=True, inline="always")
def is_pin(kind):
    """Whether a connector of ``kind`` is a drive's crank pin on a rail node (a cam's pin in
    its hopper under one of the contact laws, or a point machine's drive rod)."""
    return (kind == PIN_IN_SLOT or kind == PAPER_PIN or kind == HOPPER_WALLS
            or kind == DRIVE_ROD)
#: Local states of a drive unit: the drive's five, then its cascade's three integrators.
UNIT_STATES = ("current", "motor_angle", "motor_speed", "cam_angle", "cam_speed",
               "position_integral", "speed_integral", "current_integral")
U_I, U_TM, U_WM, U_TC, U_WC, U_IP, U_IW, U_II = range(8)
#: Mode columns per drive: powered, brake engaged, jammed, frozen cam-angle reading (NaN),
#: terminal circuit when unpowered (:data:`switchtwin.parts.drive.TERMINALS`), motor held
#: stuck by its brake, freewheel diode blocking; its clutch slipping
#: (:data:`switchtwin.parts.clutch.STUCK`, ``SLIPPING``), the direction it slips in and its
#: anchor [rad]; its lock's state (:data:`switchtwin.parts.lock.FREE`, ...).
(POWERED_, BRAKE_, JAMMED_, FROZEN_, TERMINAL_, STUCK_, BLOCKED_, CLUTCH_, CLUTCH_DIRECTION_,
 CLUTCH_ANCHOR_, LOCK_) = range(11)
N_MODE = 11
#: The mode's rows: one per drive, then one per connector (``mode[n_drives + c]``), whose
#: columns are a support's friction state (:data:`switchtwin.parts.support.STUCK`, ...),
#: its slip direction (+1, -1) and its anchor [m] (unused by other connectors).
CON_STATE_, CON_DIRECTION_, CON_ANCHOR_ = range(3)
#: Input columns per drive: voltage (NaN: the controller's), speed reference replacing
#: the position loop's output (NaN: none), added to it [rad/s], cam-angle command (NaN:
#: the command profile's) as a ramp: its value [rad] at a time [s] and its rate [rad/s]
#: (a host's samples, joined linearly; the rate feeds the speed feedforward).
IN_VOLTAGE, IN_SPEED_SET, IN_SPEED_ADD, IN_COMMAND, IN_COMMAND_TIME, IN_COMMAND_RATE = range(6)
N_INPUTS = 6


class Packed(NamedTuple):
    """A switch as flat arrays (built by :func:`switchtwin.assembly.pack`).

    Modes m (all rails' together): ``omega2``, ``mode_damping`` (2 zeta omega),
    ``gravity`` (Phi^T F_gravity), ``mode_q`` and ``mode_v`` (state indices of q and
    q').  Rails r: ``rail_modes[r]`` = (first mode, count, state index of its first q, of its
    first q'; each rail's q and q' are contiguous), ``rail_dofs[r]`` = (first
    port dof, count), ``rail_active[r]`` (computed on the symmetric half).  Port dofs j:
    ``dof_rail``, ``shape[j, k]`` (k over the rail's own modes), ``dof_fold`` (the dof
    it mirrors onto on the half; itself if representative).  Connectors c: ``con_kind``,
    ``con_port`` (two port indices, -1 unused; port p has dofs 2p, 2p + 1),
    ``con_drive`` (-1: none), ``con_par``, ``con_active``.  Drive units d:
    ``unit_state`` (8 state indices, -1 where the unit has no such state), ``unit_heat``
    (the state index of its winding's temperature, -1: no thermal model),
    ``drive_par`` (:data:`switchtwin.parts.drive.PACKED`), ``gain_par``
    (:data:`switchtwin.control.cascade.PACKED_GAINS`), ``unit_active``, ``unit_fold``,
    and the connectors acting on each, ``unit_con[unit_con_ptr[d]:unit_con_ptr[d+1]]``.
    ``pair_a``, ``pair_b``: the port-dof pairs (row, column) that a connector or a drive
    can couple.  ``mirror_src``, ``mirror_dst``: state indices copied on the half.
    ``steps``, ``command_par`` (duration [s], initial angle [rad]): the command profile.
    ``cascade``: 1 where the units' cascades are compiled (8 states), 0 where the
    voltages come from outside (5 states).
    """

    omega2: np.ndarray
    mode_damping: np.ndarray
    gravity: np.ndarray
    mode_q: np.ndarray
    mode_v: np.ndarray
    rail_modes: np.ndarray
    rail_dofs: np.ndarray
    rail_active: np.ndarray
    dof_rail: np.ndarray
    shape: np.ndarray
    dof_fold: np.ndarray
    con_kind: np.ndarray
    con_port: np.ndarray
    con_drive: np.ndarray
    con_par: np.ndarray
    con_active: np.ndarray
    unit_state: np.ndarray
    unit_heat: np.ndarray
    drive_par: np.ndarray
    gain_par: np.ndarray
    unit_active: np.ndarray
    unit_fold: np.ndarray
    unit_con_ptr: np.ndarray
    unit_con: np.ndarray
    pair_a: np.ndarray
    pair_b: np.ndarray
    mirror_src: np.ndarray
    mirror_dst: np.ndarray
    steps: np.ndarray
    command_par: np.ndarray
    cascade: int


class Work(NamedTuple):
    """Scratch arrays for one switch (:func:`work_for`)."""

    port_u: np.ndarray          # (P,) port displacements [m]
    port_v: np.ndarray          # (P,) port velocities [m/s]
    port_f: np.ndarray          # (P,) port forces [N]
    torque: np.ndarray          # (D,) load torques [N m]
    con_out: np.ndarray         # (C, 5) connector outputs
    con_jac: np.ndarray         # (C, 5, 10) connector Jacobians
    unit_jac: np.ndarray        # (D, 8, 9) unit Jacobians
    cascade_jac: np.ndarray     # (5, 6)
    local: np.ndarray           # (2, 9) unit states and rates
    voltage: np.ndarray         # (D,) applied voltages [V]


def work_for(sw: Packed) -> Work:
    """Scratch arrays sized for ``sw``."""
    n_dofs, n_units, n_con = sw.dof_rail.size, sw.unit_state.shape[0], sw.con_kind.size
    return Work(np.zeros(n_dofs), np.zeros(n_dofs), np.zeros(n_dofs), np.zeros(n_units),
                np.zeros((n_con, 5)), np.zeros((n_con, 5, 10)), np.zeros((n_units, 8, 9)),
                np.zeros((5, 6)), np.zeros((2, 9)), np.zeros(n_units))


# -- borrowed arrays: no reference counting in the hot loops -----------------------------------
# Every compiled call that takes an array, or takes one out of a tuple, increments and
# decrements its reference count atomically: sampled with perf, those two instructions
# were 37 % of a step.  Inside one call of a loop over steps or samples the arrays are
# owned by its caller, so the loop runs on borrowed views of them (the same data, no owner
# to count), made once per call.
@intrinsic
def borrowed(typingctx, array):
    """A view of ``array`` that owns nothing (no reference count): valid while its owner
    lives, which the caller of :func:`integrate_segment` guarantees."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, arguments):
        source = context.make_array(signature.args[0])(context, builder, value=arguments[0])
        view = context.make_array(signature.return_type)(context, builder)
        view.data, view.shape, view.strides = source.data, source.shape, source.strides
        view.itemsize, view.nitems = source.itemsize, source.nitems
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


@njit(cache=True)
def borrow_packed(sw):
    return Packed(borrowed(sw.omega2), borrowed(sw.mode_damping), borrowed(sw.gravity),
                     borrowed(sw.mode_q), borrowed(sw.mode_v), borrowed(sw.rail_modes),
                     borrowed(sw.rail_dofs), borrowed(sw.rail_active), borrowed(sw.dof_rail),
                     borrowed(sw.shape), borrowed(sw.dof_fold), borrowed(sw.con_kind),
                     borrowed(sw.con_port), borrowed(sw.con_drive), borrowed(sw.con_par),
                     borrowed(sw.con_active), borrowed(sw.unit_state),
                     borrowed(sw.unit_heat), borrowed(sw.drive_par),
                     borrowed(sw.gain_par), borrowed(sw.unit_active), borrowed(sw.unit_fold),
                     borrowed(sw.unit_con_ptr), borrowed(sw.unit_con), borrowed(sw.pair_a),
                     borrowed(sw.pair_b), borrowed(sw.mirror_src), borrowed(sw.mirror_dst),
                     borrowed(sw.steps), borrowed(sw.command_par), sw.cascade)


@njit(cache=True)
def borrow_work(work):
    return Work(borrowed(work.port_u), borrowed(work.port_v), borrowed(work.port_f),
                   borrowed(work.torque), borrowed(work.con_out), borrowed(work.con_jac),
                   borrowed(work.unit_jac), borrowed(work.cascade_jac), borrowed(work.local),
                   borrowed(work.voltage))


# -- rails and ports ----------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def port_motion(x, sw, work, half):
    """Port displacements and velocities from the modal states into ``work`` (``half``: the
    representative rails' only)."""
    port_motion_into(x, sw, half, work.port_u, work.port_v)


@njit(cache=True, error_model="numpy", inline="always")
def port_motion_into(x, sw, half, port_u, port_v):
    """Port displacements and velocities from the modal states into ``port_u``, ``port_v``
    (``half``: the representative rails' only, folded onto their mirrors)."""
    dof_fold, rail_active = sw.dof_fold, sw.rail_active
    rail_dofs, rail_modes, shape = sw.rail_dofs, sw.rail_modes, sw.shape
    for r in range(rail_modes.shape[0]):
        if half and not rail_active[r]:
            continue
        count, q0, v0 = rail_modes[r, 1], rail_modes[r, 2], rail_modes[r, 3]
        for j in range(rail_dofs[r, 0], rail_dofs[r, 0] + rail_dofs[r, 1]):
            u, v = 0.0, 0.0
            for k in range(count):
                u += shape[j, k] * x[q0 + k]
                v += shape[j, k] * x[v0 + k]
            port_u[j] = u
            port_v[j] = v
    if half:
        for j in range(dof_fold.size):
            if dof_fold[j] != j:
                port_u[j] = port_u[dof_fold[j]]
                port_v[j] = port_v[dof_fold[j]]


# -- connectors -----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def _pin(kind, con_par, c, y, z, vy, vz, theta, omega):
    """A cam pin on a rail node: the cam's kinematics (:func:`switchtwin.parts.cam.crank`)
    composed with the contact law of connector ``c``.  Returns (f_y, f_z, T_L) and the
    3 x 6 Jacobian by (y, z, y', z', theta, omega), row by row."""
    py, pz, jy, jz, hy, hz = cam.crank(theta, con_par[c, CAM_AY], con_par[c, CAM_AZ],
                                       con_par[c, CAM_CLEARANCE])
    offset, penetration = py - y, pz - z
    offset_rate, penetration_rate = jy * omega - vy, jz * omega - vz
    k = LAW_
    if kind == HOPPER_WALLS:
        law = hopper_walls.force(con_par[c, k], con_par[c, k + 1], con_par[c, k + 2],
                                 con_par[c, k + 3], con_par[c, k + 4], con_par[c, k + 5],
                                 con_par[c, k + 6], con_par[c, k + 7], con_par[c, k + 8],
                                 con_par[c, k + 9], offset, penetration, offset_rate,
                                 penetration_rate)
    elif kind == DRIVE_ROD:
        law = drive_rod.force(con_par[c, k + drive_rod.K_], con_par[c, k + drive_rod.C_],
                              con_par[c, k + drive_rod.PLAY_], con_par[c, k + drive_rod.EPS_],
                              offset, offset_rate)
    elif kind == PIN_IN_SLOT:
        law = pin_in_slot.force(con_par[c, k], con_par[c, k + 1], con_par[c, k + 2],
                                con_par[c, k + 3], con_par[c, k + 4], con_par[c, k + 5],
                                con_par[c, k + 6], con_par[c, k + 7], con_par[c, k + 8],
                                offset, penetration, offset_rate, penetration_rate)
    else:
        law = paper_contact.force(con_par[c, k], con_par[c, k + 1], con_par[c, k + 2],
                                  con_par[c, k + 3], offset, penetration, offset_rate,
                                  penetration_rate)
    fy, fz = law[0], law[1]
    # d(offset, penetration, offset rate, penetration rate) / d theta, / d omega.
    t0, t1, t2, t3 = jy, jz, hy * omega, hz * omega
    gy0, gy1, gy2, gy3 = law[2], law[3], law[4], law[5]
    gz0, gz1, gz2, gz3 = law[6], law[7], law[8], law[9]
    fy_theta = gy0 * t0 + gy1 * t1 + gy2 * t2 + gy3 * t3
    fz_theta = gz0 * t0 + gz1 * t1 + gz2 * t2 + gz3 * t3
    fy_omega = gy2 * jy + gy3 * jz
    fz_omega = gz2 * jy + gz3 * jz
    torque = fy * jy + fz * jz
    return (fy, fz, torque,
            -gy0, -gy1, -gy2, -gy3, fy_theta, fy_omega,
            -gz0, -gz1, -gz2, -gz3, fz_theta, fz_omega,
            -gy0 * jy - gz0 * jz, -gy1 * jy - gz1 * jz,
            -gy2 * jy - gz2 * jz, -gy3 * jy - gz3 * jz,
            fy_theta * jy + fz_theta * jz + fy * hy + fz * hz,
            fy_omega * jy + fz_omega * jz)


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_connector(c, x, con_kind, con_port, con_drive, con_par, unit_state, port_u,
                       port_v, jac, want_jac, mode):
    """Connector ``c``'s outputs: (force on its first port's y, z, on its second port's y,
    z, torque on its drive); with ``want_jac``, its Jacobian into ``jac[c]`` (5, 10).
    ``mode``: the switch's mode rows (a support's friction state is row n_drives + c).
    (The packed switch's arrays are passed one by one: this runs in the hot loop.)"""
    kind = con_kind[c]
    if want_jac:
        for i in range(5):
            for j in range(10):
                jac[c, i, j] = 0.0
    p0 = con_port[c, 0]
    y, z = port_u[2 * p0], port_u[2 * p0 + 1]
    vy, vz = port_v[2 * p0], port_v[2 * p0 + 1]
    if is_pin(kind):
        d = con_drive[c]
        theta, omega = x[unit_state[d, U_TC]], x[unit_state[d, U_WC]]
        v = _pin(kind, con_par, c, y, z, vy, vz, theta, omega)
        if want_jac:
            for j in range(4):
                jac[c, 0, j] = v[3 + j]
                jac[c, 1, j] = v[9 + j]
                jac[c, 4, j] = v[15 + j]
            jac[c, 0, 8], jac[c, 0, 9] = v[7], v[8]
            jac[c, 1, 8], jac[c, 1, 9] = v[13], v[14]
            jac[c, 4, 8], jac[c, 4, 9] = v[19], v[20]
        return v[0], v[1], 0.0, 0.0, v[2]
    if kind == DECK:
        f, f_z, f_vz = deck.force(con_par[c, 0], con_par[c, 1], con_par[c, 2], z, vz)
        if want_jac:
            jac[c, 1, 1], jac[c, 1, 3] = f_z, f_vz
        return 0.0, f, 0.0, 0.0, 0.0
    if kind == STOCK_RAIL:              # laterally, against a fixed face
        f, f_y, f_vy = stock_rail.force(
            con_par[c, stock_rail.K_], con_par[c, stock_rail.C_], con_par[c, stock_rail.EPS_],
            con_par[c, stock_rail.SIDE_], con_par[c, stock_rail.FACE_], y, vy)
        if want_jac:
            jac[c, 0, 0], jac[c, 0, 2] = f_y, f_vy
        return f, 0.0, 0.0, 0.0, 0.0
    if kind == SUPPORT:
        row = unit_state.shape[0] + c
        law = support.force(con_par[c, support.K_], con_par[c, support.C_],
                            con_par[c, support.EPS_], con_par[c, support.MU_],
                            con_par[c, support.KT_], con_par[c, support.CT_],
                            mode[row, CON_STATE_], mode[row, CON_DIRECTION_],
                            mode[row, CON_ANCHOR_], y, z, vy, vz)
        if want_jac:
            for j in range(4):
                jac[c, 0, j] = law[2 + j]
                jac[c, 1, j] = law[6 + j]
        return law[0], law[1], 0.0, 0.0, 0.0
    p1 = con_port[c, 1]
    if kind == STRETCHER_BAR:           # between two ports, along y only
        f, k, damping = stretcher_bar.force(
            con_par[c, stretcher_bar.K_], con_par[c, stretcher_bar.C_],
            con_par[c, stretcher_bar.PLAY_], con_par[c, stretcher_bar.EPS_],
            port_u[2 * p1] - y, port_v[2 * p1] - vy)
        if want_jac:
            jac[c, 0, 0], jac[c, 0, 4], jac[c, 0, 2], jac[c, 0, 6] = -k, k, -damping, damping
            jac[c, 2, 0], jac[c, 2, 4], jac[c, 2, 2], jac[c, 2, 6] = k, -k, damping, -damping
        return f, 0.0, -f, 0.0, 0.0
    if kind == BACK_DRIVE:              # from the drive point's node to its own, along y
        f_a, f_b, k, damping = back_drive.force(
            con_par[c, back_drive.K_], con_par[c, back_drive.C_], con_par[c, back_drive.PLAY_],
            con_par[c, back_drive.EPS_], con_par[c, back_drive.RATIO_],
            con_par[c, back_drive.ADJUST_], y, port_u[2 * p1], vy, port_v[2 * p1])
        if want_jac:
            ratio = con_par[c, back_drive.RATIO_]
            jac[c, 0, 0], jac[c, 0, 4] = -ratio * ratio * k, ratio * k
            jac[c, 0, 2], jac[c, 0, 6] = -ratio * ratio * damping, ratio * damping
            jac[c, 2, 0], jac[c, 2, 4] = ratio * k, -k
            jac[c, 2, 2], jac[c, 2, 6] = ratio * damping, -damping
        return f_a, 0.0, f_b, 0.0, 0.0
    # HOPPER between two ports.
    fy, ky, cy = hopper.force(con_par[c, 0], con_par[c, 1], port_u[2 * p1] - port_u[2 * p0],
                              port_v[2 * p1] - port_v[2 * p0])
    fz, kz, cz = hopper.force(con_par[c, 0], con_par[c, 1],
                              port_u[2 * p1 + 1] - port_u[2 * p0 + 1],
                              port_v[2 * p1 + 1] - port_v[2 * p0 + 1])
    if want_jac:
        for axis, k, damping in ((0, ky, cy), (1, kz, cz)):
            jac[c, axis, axis], jac[c, axis, 4 + axis] = -k, k
            jac[c, axis, 2 + axis], jac[c, axis, 6 + axis] = -damping, damping
            jac[c, 2 + axis, axis], jac[c, 2 + axis, 4 + axis] = k, -k
            jac[c, 2 + axis, 2 + axis], jac[c, 2 + axis, 6 + axis] = damping, -damping
    return fy, fz, -fy, -fz, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def connector_forces(x, sw, work, want_jac, half, mode):
    """Every (active) connector evaluated in ``mode``; its outputs into ``work.con_out``,
    port forces and load torques summed into ``work.port_f`` and ``work.torque`` (port
    motion must be up to date)."""
    con_active, con_drive, con_kind, con_port = sw.con_active, sw.con_drive, sw.con_kind, sw.con_port
    con_par, unit_state = sw.con_par, sw.unit_state
    con_out, port_f, torque = work.con_out, work.port_f, work.torque
    port_u, port_v, con_jac = work.port_u, work.port_v, work.con_jac
    for j in range(port_f.size):
        port_f[j] = 0.0
    for d in range(torque.size):
        torque[d] = 0.0
    for c in range(con_kind.size):
        if half and not con_active[c]:
            continue
        out = evaluate_connector(c, x, con_kind, con_port, con_drive, con_par, unit_state,
                                 port_u, port_v, con_jac, want_jac, mode)
        for i in range(5):
            con_out[c, i] = out[i]
        for slot in range(2):
            p = con_port[c, slot]
            if p >= 0:
                port_f[2 * p] += out[2 * slot]
                port_f[2 * p + 1] += out[2 * slot + 1]
        if con_drive[c] >= 0:
            torque[con_drive[c]] += out[4]


@njit(cache=True, error_model="numpy")
def forces(x, sw, work, mode):
    """Port motion, port forces and load torques of state ``x`` in ``mode`` into
    ``work``."""
    port_motion(x, sw, work, False)
    connector_forces(x, sw, work, False, False, mode)


@njit(cache=True, error_model="numpy")
def port_stiffness(x, sw, work, mode, out):
    """Port forces and their derivatives by the port displacements at state ``x`` in
    ``mode``: ``out`` (P, P) = d port_f / d port_u [N/m] (velocities and cam states held),
    from each connector's own analytic Jacobian (``work.con_jac``); ``work.port_f`` holds
    the forces."""
    con_port, con_jac = sw.con_port, work.con_jac
    port_motion(x, sw, work, False)
    connector_forces(x, sw, work, True, False, mode)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = 0.0
    for c in range(con_port.shape[0]):
        for slot_out in range(2):
            p = con_port[c, slot_out]
            if p < 0:
                continue
            for axis_out in range(2):
                for slot_in in range(2):
                    q = con_port[c, slot_in]
                    if q < 0:
                        continue
                    for axis_in in range(2):
                        out[2 * p + axis_out, 2 * q + axis_in] += \
                            con_jac[c, 2 * slot_out + axis_out, 4 * slot_in + axis_in]


# -- drive units --------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def circuit_constants(t, p, drifts, d):
    """Drive ``d``'s (circuit resistance [ohm], K_T [N m/A], K_b [V s/rad], winding
    resistance [ohm]) at time ``t`` [s] from its parameter row ``p``, each drifted
    (``drifts``: the segment's drift rows): the circuit is the winding's resistance plus
    its supply cable's (which does not drift), the winding's alone heats it."""
    winding, torque_constant, back_emf = p[R_], p[KT_], p[KB_]
    if drifts.shape[0]:
        winding *= drift_multiplier(t, drifts, d, 0)
        torque_constant *= drift_multiplier(t, drifts, d, 1)
        back_emf *= drift_multiplier(t, drifts, d, 2)
    return winding + p[RCABLE_], torque_constant, back_emf, winding


@njit(cache=True, error_model="numpy", inline="always")
def drift_multiplier(t, drifts, d, parameter):
    """Product of the drift multipliers on drive ``d``'s parameter (0: R, 1: K_T, 2: K_b)."""
    factor = 1.0
    for m in range(drifts.shape[0]):
        if int(drifts[m, 0]) == d and int(drifts[m, 1]) == parameter:
            duration = drifts[m, 4]
            progress = 1.0 if duration <= 0.0 else min(max((t - drifts[m, 2]) / duration,
                                                           0.0), 1.0)
            factor *= 1.0 + (drifts[m, 3] - 1.0) * progress
    return factor


@njit(cache=True, error_model="numpy", inline="always")
def unit_rates(t, d, s, load_torque, sw_cascade, drive_par, gain_par, mode, drifts, inputs,
               command, rates, jac, jd, cascade_jac):
    """Rates of drive unit ``d`` from its local states ``s`` (8, then its winding's
    temperature) under load torque T_L [N m] into ``rates`` (8, then the winding's dT/dt
    where the drive has a thermal model); with ``jd >= 0``, their Jacobian by (s, T_L)
    into ``jac[jd, jd]`` (8, 9; the winding's temperature is outside it, a watch that
    does not act back).  Returns the applied voltage [V].  ``command`` is (angle [rad],
    rate [rad/s], move direction) of :func:`unit_command`.  (The packed switch's arrays are passed one by one: this runs in the
    hot loop.)"""
    powered = mode[d, POWERED_] > 0.5
    brake = mode[d, BRAKE_] > 0.5
    jammed = mode[d, JAMMED_] > 0.5
    frozen = mode[d, FROZEN_]
    want_jac = jd >= 0
    resistance, torque_constant, back_emf, winding = circuit_constants(t, drive_par[d], drifts,
                                                                       d)
    # The controller: the compiled cascade, or a voltage from outside.
    gv = cascade_jac
    demand = inputs[d, IN_VOLTAGE]
    external = demand == demand
    angle_reading = s[U_TC] if frozen != frozen else frozen
    current_reading = s[U_I] if powered else 0.0
    rate_p, rate_w, rate_i = 0.0, 0.0, 0.0
    if sw_cascade and not external and gain_par[d, DOL_] > 0.5:
        # A direct-on-line contactor: the supply in the commanded move's direction (a
        # host's contactor: its voltage from outside, :class:`switchtwin.stepper.Stepper`).
        demand = contactor_voltage(gain_par, d, command[2])
        if want_jac:
            for i in range(5):
                for j in range(6):
                    gv[i, j] = 0.0
    elif sw_cascade and not external:
        reference, reference_rate = command[0], command[1]
        if inputs[d, IN_COMMAND] == inputs[d, IN_COMMAND]:
            reference_rate = inputs[d, IN_COMMAND_RATE]
            reference = inputs[d, IN_COMMAND] + reference_rate * (t - inputs[d, IN_COMMAND_TIME])
        demand, rate_p, rate_w, rate_i, _ = cascade(
            gain_par, d, reference, reference_rate, angle_reading, s[U_WM],
            current_reading, s[U_IP], s[U_IW], s[U_II], inputs[d, IN_SPEED_ADD],
            inputs[d, IN_SPEED_SET], gv)
    elif want_jac:
        for i in range(5):
            for j in range(6):
                gv[i, j] = 0.0
    voltage = 0.0
    if powered:
        voltage = min(max(demand, -drive_par[d, VMAX_]), drive_par[d, VMAX_])
    p = drive_par[d]
    stop_low, stop_high = lock.stops(p[SLO_], p[SHI_], p[LOCK_LO_], p[LOCK_HI_],
                                     mode[d, LOCK_])
    v = drive_part.rates(resistance, p[L_], torque_constant, back_emf, p[J_], p[BM_], p[N_],
                         p[KGH_], p[JC_], p[BC_], p[TC_], p[TB_], p[WEPS_], stop_low, stop_high,
                         p[SK_], p[SC_], p[SEPS_], p[VD_], p[CGH_], s[U_I], s[U_TM], s[U_WM],
                         s[U_TC], s[U_WC], voltage, load_torque, powered, brake, jammed,
                         int(mode[d, TERMINAL_]), mode[d, STUCK_] > 0.5,
                         mode[d, BLOCKED_] > 0.5, mode[d, CLUTCH_] > 0.5,
                         mode[d, CLUTCH_DIRECTION_], mode[d, CLUTCH_ANCHOR_], p[CLUTCH_T_])
    for i in range(5):
        rates[i] = v[i]
    live = powered and sw_cascade and not external and gain_par[d, DOL_] < 0.5
    rates[U_IP] = rate_p if live else 0.0
    rates[U_IW] = rate_w if live else 0.0
    rates[U_II] = rate_i if live else 0.0
    if p[CTH_] > 0.0:                       # the winding, heated by the current that flows
        rates[8] = thermal.heating(winding * v[20] * v[20], s[8], p[RTH_], p[CTH_],
                                   p[TAMB_])[0]
    if not want_jac:
        return voltage
    for i in range(8):
        for j in range(9):
            jac[jd, i, j] = 0.0
    # Drive rows: d/ds of the drive's own equations ...
    jac[jd, U_I, U_I], jac[jd, U_I, U_WM] = v[5], v[6]
    jac[jd, U_TM, U_WM] = v[16]
    jac[jd, U_WM, U_I], jac[jd, U_WM, U_TM], jac[jd, U_WM, U_WM], jac[jd, U_WM, U_TC] = v[8], v[9], v[10], v[11]
    jac[jd, U_WM, U_WC] = v[18]
    jac[jd, U_TC, U_WC] = v[17]
    jac[jd, U_WC, U_TM], jac[jd, U_WC, U_TC], jac[jd, U_WC, U_WC], jac[jd, U_WC, 8] = v[12], v[13], v[14], v[15]
    jac[jd, U_WC, U_WM] = v[19]
    # ... and through the voltage, by the controller's inputs (readings, integrators).
    if live and abs(demand) <= drive_par[d, VMAX_]:
        columns = (U_TC if frozen != frozen else -1, U_WM, U_I, U_IP, U_IW, U_II)
        for k in range(6):
            if columns[k] >= 0:
                jac[jd, U_I, columns[k]] += v[7] * gv[0, k]
                for row in range(3):
                    jac[jd, U_IP + row, columns[k]] = gv[1 + row, k]
    elif live:
        columns = (U_TC if frozen != frozen else -1, U_WM, U_I, U_IP, U_IW, U_II)
        for k in range(6):
            if columns[k] >= 0:
                for row in range(3):
                    jac[jd, U_IP + row, columns[k]] = gv[1 + row, k]
    return voltage


@njit(cache=True, error_model="numpy", inline="always")
def holding_guard(t, x, s, p, mode, drifts, d):
    """Drive ``d``'s brake at time ``t`` [s]: its capacity minus the holding torque it must
    give [N m], with the drifted R, K_T and K_b the rates use (``drifts``: the segment's
    drift rows, as :func:`unit_rates` takes them)."""
    resistance, torque_constant, back_emf, _ = circuit_constants(t, p, drifts, d)
    flowing = drive_part.circuit(resistance, p[L_], back_emf, p[VD_], x[s[U_I]], x[s[U_WM]],
                                 0.0, mode[d, POWERED_] > 0.5, int(mode[d, TERMINAL_]),
                                 mode[d, BLOCKED_] > 0.5)[0]
    holding = drive_part.holding_torque(torque_constant, flowing, p[KGH_], p[CGH_], p[N_],
                                        x[s[U_TM]], x[s[U_TC]], x[s[U_WC]],
                                        mode[d, CLUTCH_] > 0.5, mode[d, CLUTCH_DIRECTION_],
                                        mode[d, CLUTCH_ANCHOR_], p[CLUTCH_T_])
    return protection.slip_guard(drive_part.brake_capacity(p[TC_], p[TB_]), holding)


@njit(cache=True, error_model="numpy", inline="always")
def port_value(x, sw, j):
    """The displacement [m] and velocity [m/s] of port dof ``j`` at state ``x``."""
    r = sw.dof_rail[j]
    count, q0, v0 = sw.rail_modes[r, 1], sw.rail_modes[r, 2], sw.rail_modes[r, 3]
    u, v = 0.0, 0.0
    for k in range(count):
        u += sw.shape[j, k] * x[q0 + k]
        v += sw.shape[j, k] * x[v0 + k]
    return u, v


@njit(cache=True, error_model="numpy")
def guards(t, x, sw, mode, drifts, out):
    """Every event guard at time ``t`` [s] and state ``x`` into ``out`` (D + C,
    N_GUARDS): the drives' (:mod:`switchtwin.parts.protection`), then the connectors'
    (a support's friction: breakaway while stuck in the SLIP column, the reversal of its
    slip in the STICK column, :mod:`switchtwin.parts.support`).  A guard that does not
    apply in its part's mode is +1 (the over-current guard: -1).  ``drifts``: the
    segment's drift rows.  (An inactive timer's guard, over-current and stall time-out,
    is -1.)"""
    drive_par, unit_state = sw.drive_par, sw.unit_state
    n_units = unit_state.shape[0]
    for c in range(sw.con_kind.size):
        row = n_units + c
        for k in range(protection.N_GUARDS):
            out[row, k] = 1.0
        if sw.con_kind[c] != SUPPORT:
            continue
        par, p0 = sw.con_par[c], sw.con_port[c, 0]
        y, vy = port_value(x, sw, 2 * p0)
        z, vz = port_value(x, sw, 2 * p0 + 1)
        normal, normal_z = support.friction_load(par[support.K_], par[support.EPS_], z)
        state = mode[row, CON_STATE_]
        if state == support.STUCK:
            spring = -par[support.KT_] * (y - mode[row, CON_ANCHOR_])
            out[row, protection.SLIP] = support.breakaway_guard(par[support.MU_], normal,
                                                                spring)
        elif state == support.SLIPPING:
            # (N' from the contact's stiffness alone: the guard reads states, not rates)
            out[row, protection.STICK] = support.reversal_guard(
                mode[row, CON_DIRECTION_], vy, normal, normal_z * vz, par[support.MU_],
                par[support.KT_])
    for d in range(unit_state.shape[0]):
        p, s = drive_par[d], unit_state[d]
        for k in range(protection.N_GUARDS):
            out[d, k] = 1.0
        out[d, protection.CURRENT] = -1.0
        terminal = int(mode[d, TERMINAL_])
        out[d, protection.STALL] = -1.0
        if mode[d, POWERED_] > 0.5:
            out[d, protection.LIMIT] = protection.limit_guard(p[LLO_], p[LHI_], x[s[U_TC]])
            out[d, protection.CURRENT] = protection.current_guard(p[TRIP_I_], x[s[U_I]])
            out[d, protection.STALL] = protection.stall_guard(p[STALL_I_], x[s[U_I]])
            if sw.unit_heat[d] >= 0:
                out[d, protection.HEAT] = protection.heat_guard(p[TTRIP_], x[sw.unit_heat[d]])
        elif terminal == drive_part.DIODE_FORWARD or terminal == drive_part.DIODE_REVERSE:
            resistance, _, back_emf, _ = circuit_constants(t, p, drifts, d)
            bias = drive_part.diode_bias(p[VD_], back_emf, x[s[U_WM]], terminal)
            out[d, protection.DIODE] = protection.diode_guard(
                mode[d, BLOCKED_] < 0.5, x[s[U_I]], bias,
                1.0 if terminal == drive_part.DIODE_FORWARD else -1.0, resistance)
        # (a jammed cam is held where it is; its clutch still slips above its setting)
        if mode[d, CLUTCH_] < 0.5:
            out[d, protection.CLUTCH_SLIP] = clutch.breakaway_guard(
                p[CLUTCH_T_], clutch.spring_torque(p[KGH_], p[N_], x[s[U_TM]], x[s[U_TC]],
                                                   mode[d, CLUTCH_ANCHOR_]))
        else:
            out[d, protection.CLUTCH_STICK] = clutch.reversal_guard(
                mode[d, CLUTCH_DIRECTION_], p[N_], x[s[U_WM]], x[s[U_WC]])
        if mode[d, LOCK_] == lock.FREE:
            out[d, protection.LOCK] = lock.lock_guard(p[LOCK_LO_], p[LOCK_HI_], x[s[U_TC]])
        if mode[d, POWERED_] < 0.5 and mode[d, BRAKE_] > 0.5:
            holding = holding_guard(t, x, s, p, mode, drifts, d)
            if mode[d, STUCK_] > 0.5:
                out[d, protection.SLIP] = holding
            else:
                out[d, protection.STICK] = protection.stick_guard(
                    p[WEPS_], x[s[U_WM]], holding, drive_part.brake_capacity(p[TC_], p[TB_]))


#: Transitions watched per connector (up to three contacting solids) and per drive (its
#: two end stops): see :func:`transitions`.
CON_TRANSITIONS, UNIT_TRANSITIONS = 3, 2


def n_transitions(sw: Packed) -> int:
    """How many transition values :func:`transitions` writes for ``sw``."""
    return CON_TRANSITIONS * sw.con_kind.size + UNIT_TRANSITIONS * sw.unit_state.shape[0]


@njit(cache=True, error_model="numpy")
def transitions(x, sw, mode, port_u, port_v, out):
    """The penetration of every smooth contact of state ``x`` into ``out``
    (:func:`n_transitions`), each from its part's own geometry: > 0 in contact, its sign
    change a contact's onset or release.  Per connector: a hopper-walls pin's floor, right
    wall and left wall depths (:func:`switchtwin.parts.hopper_walls.depths`) [m], another
    pin law's vertical penetration [m], a deck's penetration -z [m], a stock-rail contact's
    penetration [m], a stretcher bar's depth past its play [m]; per drive: its cam's
    overtravel beyond each end stop [rad] (a jammed cam: none).  Where there is no contact
    to watch the value is +1.  ``port_u``, ``port_v`` (P,) are scratch.

    The parts' forces set in over a C1 onset (``smoothing``) from 0, so a step that
    straddles one is smooth on neither side: the fast path ends a step at each sign change
    (:func:`switchtwin.fast.wmethod.integrate_segment`), so that an impact is resolved from
    its first instant, not by an error estimate taken across it."""
    con_kind, con_port, con_par, con_drive = sw.con_kind, sw.con_port, sw.con_par, sw.con_drive
    unit_state, drive_par = sw.unit_state, sw.drive_par
    port_motion_into(x, sw, False, port_u, port_v)
    for i in range(out.size):
        out[i] = 1.0
    for c in range(con_kind.size):
        kind = con_kind[c]
        row = CON_TRANSITIONS * c
        p0 = con_port[c, 0]
        y, z = port_u[2 * p0], port_u[2 * p0 + 1]
        if kind == DECK or kind == SUPPORT:
            out[row] = -z
        elif kind == STOCK_RAIL:                        # the blade's penetration
            out[row] = -stock_rail.gap(con_par[c, stock_rail.SIDE_],
                                       con_par[c, stock_rail.FACE_], y)
        elif kind == STRETCHER_BAR:                     # past its play, either way
            tension, compression = stretcher_bar.depths(
                con_par[c, stretcher_bar.PLAY_], con_par[c, stretcher_bar.EPS_],
                port_u[2 * con_port[c, 1]] - y)
            out[row] = max(tension, compression)
        elif kind == BACK_DRIVE:                        # past its play, either way
            tension, compression = stretcher_bar.depths(
                con_par[c, back_drive.PLAY_], con_par[c, back_drive.EPS_],
                back_drive.stretch(con_par[c, back_drive.RATIO_], con_par[c, back_drive.ADJUST_],
                                   y, port_u[2 * con_port[c, 1]]))
            out[row] = max(tension, compression)
        elif is_pin(kind):
            d = con_drive[c]
            py, pz = cam.crank(x[unit_state[d, U_TC]], con_par[c, CAM_AY], con_par[c, CAM_AZ],
                               con_par[c, CAM_CLEARANCE])[:2]
            if kind == DRIVE_ROD:                       # the rod past its play
                tension, compression = stretcher_bar.depths(
                    con_par[c, LAW_ + drive_rod.PLAY_], con_par[c, LAW_ + drive_rod.EPS_],
                    py - y)
                out[row] = max(tension, compression)
            elif kind == HOPPER_WALLS:
                k = LAW_
                floor, right, left = hopper_walls.depths(
                    con_par[c, k + 4], con_par[c, k + 5], con_par[c, k + 6],
                    con_par[c, k + 7], con_par[c, k + 8], con_par[c, k + 9], py - y, pz - z)
                out[row], out[row + 1], out[row + 2] = floor[0], right[0], left[0]
            else:
                out[row] = pz - z
    base = CON_TRANSITIONS * con_kind.size
    for d in range(unit_state.shape[0]):
        if mode[d, JAMMED_] > 0.5:
            continue
        theta = x[unit_state[d, U_TC]]
        p = drive_par[d]
        stop_low, stop_high = lock.stops(p[SLO_], p[SHI_], p[LOCK_LO_], p[LOCK_HI_],
                                         mode[d, LOCK_])
        out[base + UNIT_TRANSITIONS * d] = theta - stop_high
        out[base + UNIT_TRANSITIONS * d + 1] = stop_low - theta


@njit(cache=True, error_model="numpy", inline="always")
def hermite_value(h10, h01, h11, span, y0, y1, f0, f1):
    """One state of the cubic Hermite interpolant from its values ``y0``, ``y1`` and rates
    ``f0``, ``f1`` at a step's ends, with the basis weights of :func:`hermite_weights`
    (a state that did not change is reproduced exactly)."""
    return y0 + h01 * (y1 - y0) + span * (h10 * f0 + h11 * f1)


@njit(cache=True, error_model="numpy", inline="always")
def hermite_weights(s):
    """The cubic Hermite basis weights (h10, h01, h11) at the fraction ``s`` of a step."""
    return s * (1.0 - s) ** 2, s * s * (3.0 - 2.0 * s), s * s * (s - 1.0)


@njit(cache=True, error_model="numpy", inline="always")
def hermite(s, span, y0, y1, f0, f1, out):
    """The cubic Hermite interpolant on (y, f) at both ends of a step of ``span`` [s], at
    the fraction ``s`` of it, into ``out``."""
    h10, h01, h11 = hermite_weights(s)
    for i in range(out.size):
        out[i] = hermite_value(h10, h01, h11, span, y0[i], y1[i], f0[i], f1[i])


@njit(cache=True, error_model="numpy")
def first_event(sw, mode, drifts, t, before, after, span, y0, y1, f0, f1, scratch, found):
    """The first guard crossing in a step of ``span`` [s] from time ``t`` [s] (``drifts``:
    the segment's drift rows) and ``y0`` to ``y1`` (rates
    ``f0``, ``f1``), whose guards (D + C, N_GUARDS: :func:`guards`) at the ends are
    ``before`` and ``after``: (s, row, guard) of the earliest crossing (row: a drive, or
    D + a connector), located on the step's Hermite interpolant to 1e-10 of the step by
    bisection, or (2, -1, -1) if none.  ``scratch`` (D + C, N_GUARDS) and ``found`` (N,)
    are work arrays; ``found`` ends holding the state at the crossing."""
    best_s, best_d, best_k = 2.0, -1, -1
    for d in range(before.shape[0]):
        for k in range(protection.N_GUARDS):
            if not protection.crossed(k, before[d, k], after[d, k]):
                continue
            lo, hi = 0.0, 1.0
            while hi - lo > 1e-10:
                mid = 0.5 * (lo + hi)
                hermite(mid, span, y0, y1, f0, f1, found)
                guards(t + mid * span, found, sw, mode, drifts, scratch)
                if protection.crossed(k, before[d, k], scratch[d, k]):
                    hi = mid
                else:
                    lo = mid
            if hi < best_s:
                best_s, best_d, best_k = hi, d, k
    if best_d >= 0:
        hermite(best_s, span, y0, y1, f0, f1, found)
    return best_s, best_d, best_k


@njit(cache=True, error_model="numpy", inline="always")
def unit_command(t, steps, command_par):
    """The command profile at ``t``: (angle [rad], rate [rad/s], the direction of the last
    commanded move: +1, -1 or 0, which a direct-on-line contactor switches to)."""
    angle, rate = sigmoid_command(t, steps, command_par[0], command_par[1])
    return angle, rate, move_direction(t, steps, command_par[1])


# -- the whole switch -------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def mirror(z, mirror_src, mirror_dst):
    """Copy each representative state onto its mirror (the symmetric half of a state or a
    rate)."""
    for i in range(mirror_src.size):
        z[mirror_dst[i]] = z[mirror_src[i]]


@njit(cache=True, error_model="numpy", inline="always")
def _evaluate(t, x, out, sw, mode, drifts, inputs, work, half, want_rates, want_jac):
    """One pass over the parts at (t, x): with ``want_rates`` dx/dt into ``out`` (see
    :func:`rhs`), with ``want_jac`` the local Jacobians into ``work`` (see
    :func:`local_jacobians`).  Both from the same part calls, so that a step that needs
    both at one point evaluates each part once."""
    sw_cascade, gravity, mode_damping = sw.cascade, sw.gravity, sw.mode_damping
    omega2, rail_active, rail_dofs = sw.omega2, sw.rail_active, sw.rail_dofs
    rail_modes, shape, unit_active, unit_state = sw.rail_modes, sw.shape, sw.unit_active, sw.unit_state
    unit_con, unit_con_ptr = sw.unit_con, sw.unit_con_ptr
    local, port_f, torque, unit_jac = work.local, work.port_f, work.torque, work.unit_jac
    con_jac, voltage = work.con_jac, work.voltage
    drive_par, gain_par, cascade_jac = sw.drive_par, sw.gain_par, work.cascade_jac
    port_motion(x, sw, work, half)
    connector_forces(x, sw, work, want_jac, half, mode)
    if want_rates:
        for r in range(rail_modes.shape[0]):
            if half and not rail_active[r]:
                continue
            first, count, q0, v0 = rail_modes[r, 0], rail_modes[r, 1], rail_modes[r, 2], rail_modes[r, 3]
            dof0, n_dofs = rail_dofs[r, 0], rail_dofs[r, 1]
            for k in range(count):
                m = first + k
                out[q0 + k] = x[v0 + k]
                out[v0 + k] = gravity[m] - omega2[m] * x[q0 + k] - mode_damping[m] * x[v0 + k]
            # The port forces' modal loads, port by port (along the rows of ``shape``).
            for j in range(dof0, dof0 + n_dofs):
                force = port_f[j]
                if force != 0.0:
                    for k in range(count):
                        out[v0 + k] += shape[j, k] * force
    command = unit_command(t, sw.steps, sw.command_par)
    s, rates = local[0], local[1]
    size = 8 if sw_cascade else 5
    unit_heat = sw.unit_heat
    for d in range(unit_state.shape[0]):
        if half and not unit_active[d]:
            continue
        for k in range(size):
            s[k] = x[unit_state[d, k]]
        for k in range(size, 8):
            s[k] = 0.0
        heat = unit_heat[d]
        s[8] = x[heat] if heat >= 0 else 0.0
        applied = unit_rates(t, d, s, torque[d], sw_cascade, drive_par, gain_par, mode,
                             drifts, inputs, command, rates, unit_jac, d if want_jac else -1,
                             cascade_jac)
        if want_rates:
            voltage[d] = applied
            for k in range(size):
                out[unit_state[d, k]] = rates[k]
            if heat >= 0:
                out[heat] = rates[8]
        if want_jac:
            theta_slope, omega_slope = 0.0, 0.0
            for i in range(unit_con_ptr[d], unit_con_ptr[d + 1]):
                c = unit_con[i]
                theta_slope += con_jac[c, 4, 8]
                omega_slope += con_jac[c, 4, 9]
            for row in range(8):
                unit_jac[d, row, U_TC] += unit_jac[d, row, 8] * theta_slope
                unit_jac[d, row, U_WC] += unit_jac[d, row, 8] * omega_slope
    if want_rates and half:
        mirror(out, sw.mirror_src, sw.mirror_dst)


@njit(cache=True, error_model="numpy")
def rhs(t, x, out, sw, mode, drifts, inputs, work, half):
    """dx/dt of the switch into ``out``; ``work`` receives the port motion and forces, the
    load torques and the applied voltages.  Controller states that are not compiled (a
    controller outside, ``sw.cascade == 0``) are left as they are in ``out``."""
    _evaluate(t, x, out, sw, mode, drifts, inputs, work, half, True, False)


@njit(cache=True, error_model="numpy")
def local_jacobians(t, x, sw, mode, drifts, inputs, work, half):
    """Every part's local Jacobian (``work.con_jac``, ``work.unit_jac``), analytically from
    the parts' own definitions.  A unit's load torque through its own cam (the connectors
    acting on it, by its cam angle and speed) is folded into its cam columns, so
    ``unit_jac[d, :, 8]`` is left to couple the unit to the ports only."""
    _evaluate(t, x, x, sw, mode, drifts, inputs, work, half, False, True)


@njit(cache=True, error_model="numpy")
def rhs_and_jacobians(t, x, out, sw, mode, drifts, inputs, work, half):
    """:func:`rhs` and :func:`local_jacobians` at one point, in one pass over the parts
    (the same values as the two calls)."""
    _evaluate(t, x, out, sw, mode, drifts, inputs, work, half, True, True)


@njit(cache=True, error_model="numpy")
def time_derivative(t, x, f0, f_t, sw, mode, drifts, inputs, work, half):
    """df/dt at fixed state by a forward difference: only the units depend on t (the
    command and drifts), at the load torques of the last :func:`rhs` call.

    A Rosenbrock method needs it: without it the stiff current and speed loops, forced by
    the moving command, lose an order (Prothero-Robinson order reduction).

    Where nothing depends on t over the difference (no drift, the command profile at
    rest, no unit following a ramp of a host's), df/dt is exactly 0 and no unit is
    evaluated again.  Returns whether df/dt is nonzero anywhere."""
    sw_cascade, unit_active, unit_state = sw.cascade, sw.unit_active, sw.unit_state
    local, torque, unit_jac = work.local, work.torque, work.unit_jac
    drive_par, gain_par, cascade_jac = sw.drive_par, sw.gain_par, work.cascade_jac
    for i in range(f_t.size):
        f_t[i] = 0.0
    delta = 1e-7 * max(1.0, abs(t))
    command = unit_command(t + delta, sw.steps, sw.command_par)
    if drifts.shape[0] == 0:
        now = unit_command(t, sw.steps, sw.command_par)
        moving = now[0] != command[0] or now[1] != command[1]
        for d in range(unit_state.shape[0]):
            if (inputs[d, IN_COMMAND] == inputs[d, IN_COMMAND]
                    and inputs[d, IN_COMMAND_RATE] != 0.0):
                moving = True
        if not moving:
            return False
    s, rates = local[0], local[1]
    size = 8 if sw_cascade else 5
    for d in range(unit_state.shape[0]):
        if half and not unit_active[d]:
            continue
        for k in range(size):
            s[k] = x[unit_state[d, k]]
        for k in range(size, 8):
            s[k] = 0.0
        heat = sw.unit_heat[d]
        s[8] = x[heat] if heat >= 0 else 0.0
        unit_rates(t + delta, d, s, torque[d], sw_cascade, drive_par, gain_par, mode, drifts,
                   inputs, command, rates, unit_jac, -1, cascade_jac)
        for k in range(size):
            index = unit_state[d, k]
            f_t[index] = (rates[k] - f0[index]) / delta
        if heat >= 0:
            f_t[heat] = (rates[8] - f0[heat]) / delta
    if half:
        mirror(f_t, sw.mirror_src, sw.mirror_dst)
    return True


@njit(cache=True, error_model="numpy")
def full_jacobian(t, x, jac, sw, mode, drifts, inputs, work):
    """The dense Jacobian d(rhs)/dx (N, N), assembled from the local Jacobians (the
    reference path's, and the linearisation's).  Rows of controller states that are not
    compiled are left zero."""
    sw_cascade, con_drive, con_kind, con_port = sw.cascade, sw.con_drive, sw.con_kind, sw.con_port
    dof_rail, mode_damping, mode_q, mode_v = sw.dof_rail, sw.mode_damping, sw.mode_q, sw.mode_v
    omega2, rail_dofs, rail_modes, shape = sw.omega2, sw.rail_dofs, sw.rail_modes, sw.shape
    unit_state = sw.unit_state
    con_jac, unit_jac = work.con_jac, work.unit_jac
    local_jacobians(t, x, sw, mode, drifts, inputs, work, False)
    n = x.size
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.0
    n_dofs = dof_rail.size
    # dF/dx (port dofs by states) and dT/dx (units by states) from the connectors.
    force_x = np.zeros((n_dofs, n))
    torque_x = np.zeros((unit_state.shape[0], n))
    for c in range(con_kind.size):
        g = con_jac[c]
        d = con_drive[c]
        rows = np.full(5, -1)
        for slot in range(2):
            p = con_port[c, slot]
            if p >= 0:
                rows[2 * slot], rows[2 * slot + 1] = 2 * p, 2 * p + 1
        for slot in range(2):
            p = con_port[c, slot]
            if p < 0:
                continue
            for axis in range(2):
                j = 2 * p + axis
                r = dof_rail[j]
                first, count = rail_modes[r, 0], rail_modes[r, 1]
                for k in range(count):
                    phi = shape[j, k]
                    q, v = mode_q[first + k], mode_v[first + k]
                    for out in range(4):
                        if rows[out] >= 0:
                            force_x[rows[out], q] += g[out, 4 * slot + axis] * phi
                            force_x[rows[out], v] += g[out, 4 * slot + 2 + axis] * phi
                    if d >= 0:
                        torque_x[d, q] += g[4, 4 * slot + axis] * phi
                        torque_x[d, v] += g[4, 4 * slot + 2 + axis] * phi
        if d >= 0:
            for out in range(4):
                if rows[out] >= 0:
                    force_x[rows[out], unit_state[d, U_TC]] += g[out, 8]
                    force_x[rows[out], unit_state[d, U_WC]] += g[out, 9]
    # Rails.
    for r in range(rail_modes.shape[0]):
        first, count = rail_modes[r, 0], rail_modes[r, 1]
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        for k in range(count):
            m = first + k
            jac[mode_q[m], mode_v[m]] = 1.0
            row = mode_v[m]
            for j in range(dof0, dof0 + n_rail):
                phi = shape[j, k]
                if phi != 0.0:
                    for col in range(n):
                        jac[row, col] += phi * force_x[j, col]
            jac[row, mode_q[m]] -= omega2[m]
            jac[row, mode_v[m]] -= mode_damping[m]
    # Units (their own-cam torque terms are folded in local_jacobians; the rest of
    # T_L, through the ports, comes from torque_x).
    size = 8 if sw_cascade else 5
    for d in range(unit_state.shape[0]):
        g = unit_jac[d]
        for a in range(size):
            row = unit_state[d, a]
            for b in range(size):
                jac[row, unit_state[d, b]] += g[a, b]
            if g[a, 8] != 0.0:
                for col in range(n):
                    jac[row, col] += g[a, 8] * torque_x[d, col]
    # The windings' temperatures: by themselves and by the current that heats them.
    for d in range(unit_state.shape[0]):
        heat = sw.unit_heat[d]
        if heat < 0:
            continue
        p, s = sw.drive_par[d], unit_state[d]
        resistance, _, back_emf, winding = circuit_constants(t, p, drifts, d)
        flowing = drive_part.circuit(resistance, p[L_], back_emf, p[VD_], x[s[U_I]],
                                     x[s[U_WM]], 0.0, mode[d, POWERED_] > 0.5,
                                     int(mode[d, TERMINAL_]), mode[d, BLOCKED_] > 0.5)
        heating = thermal.heating(winding * flowing[0] * flowing[0], x[heat], p[RTH_],
                                  p[CTH_], p[TAMB_])
        jac[heat, heat] += heating[1]
        jac[heat, s[U_I]] += heating[2] * 2.0 * winding * flowing[0] * flowing[5]


@njit(cache=True, error_model="numpy")
def sample_outputs(times, states, segment, modes, drifts, inputs, sw, work, port_u, port_v,
                   con_out, torque, voltage, friction, gearhead, pins):
    """What a run's samples show (for labelling results), from times (n,), states (n, N)
    and each sample's segment (n,); ``modes`` (segments, D, 4), ``drifts`` rows (segment,
    drive, parameter, start, factor, duration), ``inputs`` (segments, D, 4).  Writes port
    displacements and velocities (n, P), connector outputs (n, C, 5), load torques,
    applied voltages, friction torques and gearhead torques (n, D), and the pin position
    (y, z) of each pin connector's cam (n, C, 2; 0 for other connectors)."""
    sw, work = borrow_packed(sw), borrow_work(work)
    states, modes, drifts, inputs = (borrowed(states), borrowed(modes), borrowed(drifts),
                                     borrowed(inputs))
    port_u, port_v, con_out = borrowed(port_u), borrowed(port_v), borrowed(con_out)
    torque, voltage, friction = borrowed(torque), borrowed(voltage), borrowed(friction)
    gearhead, pins, times, segment = (borrowed(gearhead), borrowed(pins), borrowed(times),
                                      borrowed(segment))
    sw_cascade, con_kind, drive_par, unit_state = sw.cascade, sw.con_kind, sw.drive_par, sw.unit_state
    work_con_out, local, work_port_u, work_port_v = work.con_out, work.local, work.port_u, work.port_v
    work_torque, unit_jac = work.torque, work.unit_jac
    size = 8 if sw_cascade else 5
    s, rates = local[0], local[1]
    current = -1
    chosen = drifts[:0, 1:]
    for row in range(times.size):
        x = states[row]
        k = segment[row]
        mode = modes[k]
        if k != current:
            chosen = drifts[drifts[:, 0] == k][:, 1:]
            current = k
        port_motion(x, sw, work, False)
        connector_forces(x, sw, work, False, False, mode)
        for j in range(port_u.shape[1]):
            port_u[row, j] = work_port_u[j]
            port_v[row, j] = work_port_v[j]
        for c in range(con_kind.size):
            for i in range(5):
                con_out[row, c, i] = work_con_out[c, i]
            d = sw.con_drive[c]
            if is_pin(con_kind[c]):
                pin = cam.crank(x[unit_state[d, U_TC]], sw.con_par[c, CAM_AY],
                                sw.con_par[c, CAM_AZ], sw.con_par[c, CAM_CLEARANCE])
                pins[row, c, 0], pins[row, c, 1] = pin[0], pin[1]
            else:
                pins[row, c, 0], pins[row, c, 1] = 0.0, 0.0
        command = unit_command(times[row], sw.steps, sw.command_par)
        for d in range(unit_state.shape[0]):
            for i in range(size):
                s[i] = x[unit_state[d, i]]
            for i in range(size, 8):
                s[i] = 0.0
            torque[row, d] = work_torque[d]
            voltage[row, d] = unit_rates(times[row], d, s, work_torque[d], sw.cascade,
                                         drive_par, sw.gain_par, mode, chosen, inputs[k],
                                         command, rates, work.unit_jac, -1, work.cascade_jac)
            p = drive_par[d]
            powered = mode[d, POWERED_] > 0.5
            if mode[d, STUCK_] > 0.5:       # the brake holds: it gives what holding takes
                t = times[row]              # with the drifted constants the rates use
                resistance, torque_constant, back_emf, _ = circuit_constants(t, p, chosen, d)
                flowing = drive_part.circuit(resistance, p[L_], back_emf, p[VD_], s[U_I],
                                             s[U_WM], 0.0, powered, int(mode[d, TERMINAL_]),
                                             mode[d, BLOCKED_] > 0.5)[0]
                friction[row, d] = drive_part.holding_torque(
                    torque_constant, flowing, p[KGH_], p[CGH_],
                    p[N_], s[U_TM], s[U_TC], s[U_WC], mode[d, CLUTCH_] > 0.5,
                    mode[d, CLUTCH_DIRECTION_], mode[d, CLUTCH_ANCHOR_], p[CLUTCH_T_])
            else:
                friction[row, d] = drive_part.friction_torque(
                    p[TC_], p[TB_], p[WEPS_], s[U_WM], powered, mode[d, BRAKE_] > 0.5)[0]
            gearhead[row, d] = clutch.output_torque(
                p[KGH_], p[CGH_], p[N_], s[U_TM], s[U_TC], s[U_WM], s[U_WC],
                mode[d, CLUTCH_] > 0.5, mode[d, CLUTCH_DIRECTION_], mode[d, CLUTCH_ANCHOR_],
                p[CLUTCH_T_])[0]


@njit(cache=True, error_model="numpy")
def position_outputs(t, x, sw, mode, inputs, out):
    """Each drive's position-loop output omega_ref [rad/s] (before any cut or injection):
    the signal a loop-transfer measurement reads."""
    gain_par, unit_state = sw.gain_par, sw.unit_state
    command = unit_command(t, sw.steps, sw.command_par)
    jac = np.zeros((5, 6))
    for d in range(unit_state.shape[0]):
        frozen = mode[d, FROZEN_]
        s = unit_state[d]
        angle = x[s[U_TC]] if frozen != frozen else frozen
        powered = mode[d, POWERED_] > 0.5
        reference, rate = command[0], command[1]
        if inputs[d, IN_COMMAND] == inputs[d, IN_COMMAND]:
            rate = inputs[d, IN_COMMAND_RATE]
            reference = inputs[d, IN_COMMAND] + rate * (t - inputs[d, IN_COMMAND_TIME])
        out[d] = cascade(gain_par, d, reference, rate, angle, x[s[U_WM]],
                         x[s[U_I]] if powered else 0.0, x[s[U_IP]], x[s[U_IW]], x[s[U_II]],
                         0.0, math.nan, jac)[4]

