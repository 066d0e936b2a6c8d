"""The energy ledger of a run: where the energy the supply gives goes [J].

Every line is a power integrated over the run's samples, or the change of a
stored energy between two samples (a state function, exact), per part:

- each **drive** (``B1M1``, ...): the electrical energy from the supply
  (integral of V i while powered); the energy its motor constants make,
  (K_T - K_b) integral of i omega_M (zero for a consistent motor, K_T = K_b: the
  paper's printed pair makes it); the losses R i^2 (copper, with the current that
  flows: an unpowered drive's shorted terminals or freewheel diode carry one),
  (B_M + B_GH) omega_M^2 (rotor viscous), C_GH (omega_M / n - omega_C)^2 (the
  gearhead's structural damping), the gearhead's Coulomb friction and the
  holding brake (each its torque times omega_M; a stuck brake holds a motor at
  rest and does no work), B_C omega_C^2 (cam damping), V_f |i| (a freewheel
  diode); the energy lost at events (an open-circuit cut or a trip drops L i^2 / 2,
  a jam J_C omega_C^2 / 2, a brake that sticks the rotor's kinetic energy);
  the changes of the magnetic energy L i^2 / 2, the rotor's and the cam's
  kinetic energy and the gearhead's strain energy K_GH (theta_M / n - theta_C)^2 / 2;
- each drive's **end stops** and **cam contacts**, and the **links** by kind (the
  decks, the hopper links): the change of the part's elastic potential, from the
  law's own potential function (:func:`switchtwin.parts.end_stop.potential`,
  :func:`switchtwin.parts.hopper_walls.potential`,
  :func:`switchtwin.parts.deck.potential`, :func:`switchtwin.parts.hopper.potential`),
  and its dissipation, the law's damping force times the relative velocity from its
  own dissipation function (never negative), integrated.  Neither is the work the
  part's forces do, so the closure checks that each force is its potential's gradient
  plus a damping that only removes energy: a force that did not derive from its
  potential would leave its error in the residual.  A contact law without a
  potential (``pin-in-slot``, ``paper``) has no such split: its net work (cam work
  minus its work on the rail) is booked as **non-conservative work**, a line of its
  own (:data:`NONCONSERVATIVE`), not as dissipation;
- each **rail**: its modal damping (2 zeta omega v^2 per mode) and the changes of
  its kinetic (v^2 / 2), strain (omega^2 q^2 / 2) and gravitational (-g . q) energy
  (mass-normalised modal coordinates: :class:`switchtwin.equations.Packed`).

Transfers between parts, shown and not in the balance: the work a drive's cam does on
its contacts, T_L omega_C, also split into the pin's lateral and vertical motion
(f_y dp_y/dtheta omega_C and f_z dp_z/dtheta omega_C), and the work of the port
forces on each rail, F . v.

The **residual** is the supplied and made energy minus every loss, non-conservative
work and change of stored energy.  The model's equations balance exactly, so the
residual measures the integration and the quadrature of the dissipation lines.
Measured on single-bearer with the reference path (Radau, rtol 1e-5): 1.3e-4 of the
drawn energy on 2-ms samples, 3e-6 on 0.5-ms samples (the dissipation of the stiff
contacts' impacts is what the coarser grid misses); on the fast path at the ledger's
tolerances and 2-ms samples: -0.029, +0.020 and +0.007 % on normal, single-bearer and
bearer1-fails (within :data:`CLOSURE`).

The powers and stored energies of each sample come from one compiled pass
(:func:`sample_powers`) that calls the parts' own functions (the connectors
through :func:`switchtwin.equations.connector_forces` and
:func:`connector_storage`, the drive's friction and gearhead torques from
:mod:`switchtwin.parts.drive`); nothing here restates a law.  A new line of a drive
(a stop's torque on the cam, a terminal circuit's loss, a brake) is its name in
:data:`DRIVE_POWERS`, its :class:`Term` in :data:`TERMS` and the line of
:func:`sample_powers` that writes its column; a new connector kind with a potential
adds its potential and dissipation to :func:`connector_storage` and its kind to
:data:`CONSERVATIVE_KINDS`.

Quadrature: the trapezoidal rule over the result's samples (an event's two
samples at one time add nothing).  Measured on the three bundled scenarios, fast
path: sampling at 0.5 ms instead of 2 ms changes the residual by at most 0.015 % of
the drawn energy (single-bearer: +0.020 % to +0.004 %), so the run's own 2-ms output
grid is used.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from numba import njit
from numpy.typing import NDArray

from switchtwin import equations as eq
from switchtwin.errors import InputError
from switchtwin.parts import (back_drive, cam, clutch, deck, drive_rod, end_stop, hopper,
                              hopper_walls, lock, stock_rail, stretcher_bar, support)
from switchtwin.parts import drive as drive_part
from switchtwin.parts.drive import (BC_, BM_, CGH_, CLUTCH_T_, DIODE_FORWARD, DIODE_REVERSE,
                                    JC_, J_, KGH_, L_, LOCK_HI_, LOCK_LO_, N_, SC_, SEPS_,
                                    SHI_, SK_, SLO_, TB_, TC_, VD_, WEPS_)

#: Largest residual of a closing ledger, as a fraction of the energy drawn from the supply.
CLOSURE = 0.005

#: Kinds of line: energy given to the switch, dissipated (a damping force times its rate,
#: a resistance's loss, ...), the change of a stored energy, the net work a law without a
#: potential absorbs (not shown to be dissipated: it enters the balance as taken), or moved
#: between parts.
SOURCE, LOSS, STORED, NONCONSERVATIVE, TRANSFER = ("source", "loss", "stored",
                                                   "non-conservative", "transfer")

# Columns of the per-sample arrays that sample_powers writes, each named by its ledger
# line (:data:`TERMS`): a new line of a drive is its name here, its Term and the line in
# sample_powers that writes its column.
#: Per drive, powers [W].
DRIVE_POWERS = ("supply", "motor_constant_mismatch", "copper", "rotor_viscous",
                "gearhead_coulomb", "brake", "cam_damping", "cam_work", "diode",
                "end_stop_dissipation", "gearhead_damping", "cable", "clutch")
(P_SUPPLY, P_MISMATCH, P_COPPER, P_ROTOR_VISCOUS, P_COULOMB, P_BRAKE, P_CAM_DAMPING,
 P_CAM_WORK, P_DIODE, P_END_STOP, P_GEARHEAD_DAMPING,
 P_CABLE, P_CLUTCH) = range(len(DRIVE_POWERS))
N_DRIVE_POWERS = len(DRIVE_POWERS)
#: Per drive, stored energies [J].
DRIVE_ENERGIES = ("magnetic", "rotor_kinetic", "cam_kinetic", "gearhead_strain",
                  "end_stop_potential")
(E_MAGNETIC, E_ROTOR_KINETIC, E_CAM_KINETIC, E_GEARHEAD_STRAIN,
 E_END_STOP_POTENTIAL) = range(len(DRIVE_ENERGIES))
N_DRIVE_ENERGIES = len(DRIVE_ENERGIES)
#: Per connector, powers [W]: its drive's work on it, its forces' work on the ports, what
#: its law's damping dissipates (0 for a law without a potential), and its drive's work
#: split by the pin's motion: lateral (f_y dp_y/dtheta omega_C) and vertical (f_z ...).
C_FROM_DRIVE, C_ON_PORTS, C_DISSIPATION, C_CAM_LATERAL, C_CAM_VERTICAL = range(5)
N_CON_POWERS = 5
#: Connector kinds whose law has an elastic potential (the others' net work is booked as
#: non-conservative).
CONSERVATIVE_KINDS = (eq.HOPPER_WALLS, eq.DECK, eq.HOPPER, eq.SUPPORT, eq.STRETCHER_BAR,
                      eq.STOCK_RAIL, eq.DRIVE_ROD, eq.BACK_DRIVE)
#: Per rail: powers [W] (work of the port forces on it, modal damping) ...
R_PORT_WORK, R_DAMPING = range(2)
#: ... and stored energies [J].
RAIL_ENERGIES = ("rail_kinetic", "rail_strain", "rail_gravity")
E_RAIL_KINETIC, E_RAIL_STRAIN, E_RAIL_GRAVITY = range(len(RAIL_ENERGIES))


@njit(cache=True, error_model="numpy")
def connector_storage(c, x, sw, work, mode):
    """Connector ``c``'s elastic potential [J], the power its law's damping (or friction)
    dissipates [W] (each from the part's own function, not from its force:
    :mod:`switchtwin.parts`), and its drive's work rate split into the pin's lateral and
    vertical motion [W]: (V, P_d, P_lateral, P_vertical), in ``mode`` (a support's
    friction state).  A law without a potential (``pin-in-slot``, ``paper``) gives (0, 0,
    ...).  Port motion and ``work.con_out`` must be up to date."""
    kind, par = sw.con_kind[c], sw.con_par[c]
    p0 = sw.con_port[c, 0]
    y, z = work.port_u[2 * p0], work.port_u[2 * p0 + 1]
    vy, vz = work.port_v[2 * p0], work.port_v[2 * p0 + 1]
    if kind == eq.DECK:
        return (deck.potential(par[0], par[2], z),
                deck.dissipation(par[0], par[1], par[2], z, vz), 0.0, 0.0)
    if kind == eq.SUPPORT:
        row = sw.unit_state.shape[0] + c
        state, anchor = mode[row, eq.CON_STATE_], mode[row, eq.CON_ANCHOR_]
        return (support.potential(par[support.K_], par[support.EPS_], par[support.MU_],
                                  par[support.KT_], state, anchor, y, z),
                support.dissipation(par[support.K_], par[support.C_], par[support.EPS_],
                                    par[support.MU_], par[support.KT_], par[support.CT_], state,
                                    mode[row, eq.CON_DIRECTION_], z, vy, vz), 0.0, 0.0)
    if kind == eq.STOCK_RAIL:
        k, damping, eps = par[stock_rail.K_], par[stock_rail.C_], par[stock_rail.EPS_]
        side, face = par[stock_rail.SIDE_], par[stock_rail.FACE_]
        return (stock_rail.potential(k, eps, side, face, y),
                stock_rail.dissipation(k, damping, eps, side, face, y, vy), 0.0, 0.0)
    if kind == eq.STRETCHER_BAR:
        p1 = sw.con_port[c, 1]
        stretch = work.port_u[2 * p1] - y
        rate = work.port_v[2 * p1] - vy
        energy, dissipated = stretcher_bar.storage(
            par[stretcher_bar.K_], par[stretcher_bar.C_], par[stretcher_bar.PLAY_],
            par[stretcher_bar.EPS_], stretch, rate)
        return energy, dissipated, 0.0, 0.0
    if kind == eq.BACK_DRIVE:
        p1 = sw.con_port[c, 1]
        ratio = par[back_drive.RATIO_]
        stretch = back_drive.stretch(ratio, par[back_drive.ADJUST_], y, work.port_u[2 * p1])
        rate = work.port_v[2 * p1] - ratio * vy
        energy, dissipated = stretcher_bar.storage(
            par[back_drive.K_], par[back_drive.C_], par[back_drive.PLAY_],
            par[back_drive.EPS_], stretch, rate)
        return energy, dissipated, 0.0, 0.0
    if kind == eq.HOPPER:
        p1 = sw.con_port[c, 1]
        potential, dissipated = 0.0, 0.0
        for axis in range(2):
            stretch = work.port_u[2 * p1 + axis] - work.port_u[2 * p0 + axis]
            rate = work.port_v[2 * p1 + axis] - work.port_v[2 * p0 + axis]
            potential += hopper.potential(par[0], stretch)
            dissipated += hopper.dissipation(par[1], rate)
        return potential, dissipated, 0.0, 0.0
    d = sw.con_drive[c]
    theta, omega = x[sw.unit_state[d, eq.U_TC]], x[sw.unit_state[d, eq.U_WC]]
    py, pz, jy, jz, _, _ = cam.crank(theta, par[eq.CAM_AY], par[eq.CAM_AZ],
                                     par[eq.CAM_CLEARANCE])
    lateral = work.con_out[c, 0] * jy * omega
    vertical = work.con_out[c, 1] * jz * omega
    k = eq.LAW_
    if kind == eq.DRIVE_ROD:               # the stretcher bar's law on the rod's stretch
        stretch, rate = py - y, jy * omega - vy
        energy, dissipated = stretcher_bar.storage(
            par[k + drive_rod.K_], par[k + drive_rod.C_], par[k + drive_rod.PLAY_],
            par[k + drive_rod.EPS_], stretch, rate)
        return energy, dissipated, lateral, vertical
    if kind != eq.HOPPER_WALLS:
        return 0.0, 0.0, lateral, vertical
    offset, penetration = py - y, pz - z
    offset_rate, penetration_rate = jy * omega - vy, jz * omega - vz
    potential = hopper_walls.potential(par[k], par[k + 2], par[k + 4], par[k + 5], par[k + 6],
                                       par[k + 7], par[k + 8], par[k + 9], offset, penetration)
    dissipated = hopper_walls.dissipation(par[k], par[k + 1], par[k + 2], par[k + 3],
                                          par[k + 4], par[k + 5], par[k + 6], par[k + 7],
                                          par[k + 8], par[k + 9], offset, penetration,
                                          offset_rate, penetration_rate)
    return potential, dissipated, lateral, vertical


@njit(cache=True, error_model="numpy")
def sample_powers(times, states, segment, modes, drifts, voltage, sw, work, drive_power,
                  drive_energy, con_power, con_energy, rail_power, rail_energy):
    """Each sample's powers and stored energies (SI) from times (n,) [s], states (n, N),
    each sample's segment (n,), ``modes`` (segments, D, N_MODE), drift rows (segment, drive,
    parameter, start, factor, duration) and the applied voltages (n, D) [V].  Writes
    ``drive_power`` (n, D, :data:`N_DRIVE_POWERS`) [W], ``drive_energy`` (n, D,
    :data:`N_DRIVE_ENERGIES`) [J], ``con_power`` (n, C, :data:`N_CON_POWERS`) [W],
    ``con_energy`` (n, C) [J] (each connector's elastic potential), ``rail_power`` (n, R,
    2) [W] and ``rail_energy`` (n, R, 3) [J] (columns: this module's constants)."""
    unit_state, drive_par, con_drive, con_port = sw.unit_state, sw.drive_par, sw.con_drive, sw.con_port
    con_out, port_v, port_f, torque = work.con_out, work.port_v, work.port_f, work.torque
    current = -1
    chosen = drifts[:0, 1:]
    for row in range(times.size):
        x, t, k = states[row], times[row], segment[row]
        mode = modes[k]
        if k != current:
            chosen = drifts[drifts[:, 0] == k][:, 1:]
            current = k
        eq.port_motion(x, sw, work, False)
        eq.connector_forces(x, sw, work, False, False, mode)
        for c in range(con_drive.size):
            d = con_drive[c]
            con_power[row, c, C_FROM_DRIVE] = (con_out[c, 4] * x[unit_state[d, eq.U_WC]]
                                               if d >= 0 else 0.0)
            on_ports = 0.0
            for slot in range(2):
                p = con_port[c, slot]
                if p >= 0:
                    on_ports += (con_out[c, 2 * slot] * port_v[2 * p]
                                 + con_out[c, 2 * slot + 1] * port_v[2 * p + 1])
            con_power[row, c, C_ON_PORTS] = on_ports
            storage = connector_storage(c, x, sw, work, mode)
            con_energy[row, c] = storage[0]
            con_power[row, c, C_DISSIPATION] = storage[1]
            con_power[row, c, C_CAM_LATERAL] = storage[2]
            con_power[row, c, C_CAM_VERTICAL] = storage[3]
        for d in range(unit_state.shape[0]):
            par, s = drive_par[d], unit_state[d]
            powered, brake = mode[d, eq.POWERED_] > 0.5, mode[d, eq.BRAKE_] > 0.5
            terminal = int(mode[d, eq.TERMINAL_])
            omega_m, omega_c = x[s[eq.U_WM]], x[s[eq.U_WC]]
            resistance, torque_constant, back_emf, winding = eq.circuit_constants(
                t, par, chosen, d)
            # The current that flows: the state's while powered, what the terminal circuit
            # of an unpowered drive lets through (none for an open circuit).
            i = drive_part.circuit(resistance, par[L_], back_emf, par[VD_], x[s[eq.U_I]],
                                   omega_m, voltage[row, d], powered, terminal,
                                   mode[d, eq.BLOCKED_] > 0.5)[0]
            diode = (not powered and (terminal == DIODE_FORWARD or terminal == DIODE_REVERSE))
            # A jammed cam is held at its angle (its speed 0): its stops dissipate nothing
            # and their potential stays as it was.
            # (the stops where a blocked lock has put one, :func:`switchtwin.parts.lock.stops`)
            stop_low, stop_high = lock.stops(par[SLO_], par[SHI_], par[LOCK_LO_],
                                             par[LOCK_HI_], mode[d, eq.LOCK_])
            stop_loss = 0.0
            if mode[d, eq.JAMMED_] < 0.5:
                stop_loss = end_stop.dissipation(stop_low, stop_high, par[SK_], par[SC_],
                                                 par[SEPS_], x[s[eq.U_TC]], omega_c)
            stop_energy = end_stop.potential(stop_low, stop_high, par[SK_], par[SEPS_],
                                             x[s[eq.U_TC]])
            slipping = mode[d, eq.CLUTCH_] > 0.5
            friction = drive_part.friction_torque(par[TC_], par[TB_], par[WEPS_], omega_m,
                                                  powered, brake)[0]
            coulomb = drive_part.friction_torque(par[TC_], 0.0, par[WEPS_], omega_m, powered,
                                                 False)[0]
            out = drive_power[row, d]
            out[P_SUPPLY] = voltage[row, d] * i
            out[P_MISMATCH] = (torque_constant - back_emf) * i * omega_m
            out[P_COPPER] = winding * i * i
            out[P_CABLE] = (resistance - winding) * i * i
            out[P_ROTOR_VISCOUS] = par[BM_] * omega_m * omega_m
            out[P_COULOMB] = coulomb * omega_m
            out[P_BRAKE] = (friction - coulomb) * omega_m
            out[P_CAM_DAMPING] = par[BC_] * omega_c * omega_c
            out[P_CAM_WORK] = torque[d] * omega_c
            out[P_DIODE] = par[VD_] * abs(i) if diode else 0.0
            out[P_END_STOP] = stop_loss
            out[P_GEARHEAD_DAMPING], out[P_CLUTCH] = clutch.dissipation(
                par[CGH_], par[N_], omega_m, omega_c, slipping, mode[d, eq.CLUTCH_DIRECTION_],
                par[CLUTCH_T_])
            stored = drive_energy[row, d]
            stored[E_MAGNETIC] = 0.5 * par[L_] * i * i
            stored[E_ROTOR_KINETIC] = 0.5 * par[J_] * omega_m * omega_m
            stored[E_CAM_KINETIC] = 0.5 * par[JC_] * omega_c * omega_c
            stored[E_GEARHEAD_STRAIN] = clutch.strain(par[KGH_], par[N_], x[s[eq.U_TM]],
                                                      x[s[eq.U_TC]], slipping,
                                                      mode[d, eq.CLUTCH_ANCHOR_],
                                                      par[CLUTCH_T_])
            stored[E_END_STOP_POTENTIAL] = stop_energy
        for r in range(sw.rail_modes.shape[0]):
            first, count, q0, v0 = (sw.rail_modes[r, 0], sw.rail_modes[r, 1],
                                    sw.rail_modes[r, 2], sw.rail_modes[r, 3])
            port_work = 0.0
            for j in range(sw.rail_dofs[r, 0], sw.rail_dofs[r, 0] + sw.rail_dofs[r, 1]):
                port_work += port_f[j] * port_v[j]
            damping, kinetic, strain, gravity = 0.0, 0.0, 0.0, 0.0
            for m in range(count):
                q, v = x[q0 + m], x[v0 + m]
                damping += sw.mode_damping[first + m] * v * v
                kinetic += 0.5 * v * v
                strain += 0.5 * sw.omega2[first + m] * q * q
                gravity -= sw.gravity[first + m] * q
            rail_power[row, r, R_PORT_WORK] = port_work
            rail_power[row, r, R_DAMPING] = damping
            rail_energy[row, r, E_RAIL_KINETIC] = kinetic
            rail_energy[row, r, E_RAIL_STRAIN] = strain
            rail_energy[row, r, E_RAIL_GRAVITY] = gravity


@dataclass(frozen=True)
class Term:
    """One line of the ledger: its name, kind (:data:`SOURCE`, :data:`LOSS`,
    :data:`STORED`: the change over the window, :data:`TRANSFER`: moved between parts,
    not in the balance), the parts it is kept for ("drive", "rail", "link") and
    what it is.  ``sign`` says which way a transfer goes: +1 out of its part, -1 in."""

    name: str
    kind: str
    owner: str
    description: str
    sign: float = 1.0


#: The ledger's lines, in the order a table shows them.
TERMS = (
    Term("supply", SOURCE, "drive", "electrical energy from the supply, integral of V i"),
    Term("motor_constant_mismatch", SOURCE, "drive",
         "made by K_T != K_b: (K_T - K_b) integral of i omega_M (0 for K_T = K_b)"),
    Term("copper", LOSS, "drive", "armature copper loss, R i^2"),
    Term("cable", LOSS, "drive", "supply cable loss, R_cable i^2 (0 without a cable)"),
    Term("rotor_viscous", LOSS, "drive", "motor and gearhead viscous loss, (B_M + B_GH) w_M^2"),
    Term("gearhead_coulomb", LOSS, "drive", "gearhead Coulomb friction, T_c tanh(w_M / w_eps) w_M"),
    Term("brake", LOSS, "drive", "holding brake of an unpowered drive, its torque times w_M"),
    Term("cam_damping", LOSS, "drive", "cam viscous loss, B_C w_C^2"),
    Term("gearhead_damping", LOSS, "drive",
         "gearhead structural damping, C_GH (w_M / n - w_C)^2"),
    Term("clutch", LOSS, "drive",
         "a friction clutch's slip, T_s s (w_M / n - w_C) (0 without a clutch, or stuck)"),
    Term("diode", LOSS, "drive", "freewheel diode of an unpowered drive, V_f |i|"),
    Term("end_stop_dissipation", LOSS, "drive",
         "dissipated by the cam's end stops: each stop's damping torque times its rate"),
    Term("events", LOSS, "drive", "dropped at events: an open-circuit cut's or a trip's "
         "L i^2 / 2, a jam's J_C w_C^2 / 2, a sticking brake's rotor J w_M^2 / 2"),
    Term("contact_dissipation", LOSS, "drive",
         "dissipated by the drive's cam contacts: the law's damping force times the "
         "relative velocity (hopper-walls)"),
    Term("contact_nonconservative", NONCONSERVATIVE, "drive",
         "net work taken by cam contacts whose law has no potential (pin-in-slot, paper): "
         "cam work minus their work on the rail; not shown to be dissipated"),
    Term("link_dissipation", LOSS, "link", "dissipated by the links of one kind (decks, "
         "hoppers, supports, ...): their damping forces times their rates, and a support's "
         "slider, mu N_k times its plastic rate"),
    Term("link_events", LOSS, "link", "dropped at events by the links of one kind (a "
         "support's stick and breakaway keep its spring's energy: none there)"),
    Term("link_nonconservative", NONCONSERVATIVE, "link",
         "net work taken by links of a kind whose law has no potential: minus their "
         "forces' work on the rails; not shown to be dissipated"),
    Term("rail_damping", LOSS, "rail", "rail modal damping, sum of 2 zeta w v^2"),
    Term("magnetic", STORED, "drive", "magnetic energy L i^2 / 2"),
    Term("rotor_kinetic", STORED, "drive", "rotor kinetic energy (J_M + J_GH) w_M^2 / 2"),
    Term("cam_kinetic", STORED, "drive", "cam kinetic energy J_C w_C^2 / 2"),
    Term("gearhead_strain", STORED, "drive",
         "gearhead strain energy K_GH (theta_M / n - theta_C)^2 / 2"),
    Term("end_stop_potential", STORED, "drive",
         "elastic energy in the cam's end stops, k R(overtravel)"),
    Term("contact_potential", STORED, "drive",
         "elastic energy in the drive's cam contacts, the law's potential (hopper-walls)"),
    Term("link_potential", STORED, "link",
         "elastic energy in the links of one kind: the deck's k R(-z), the hopper's k s^2 / 2, "
         "a support's k R(-z) and its pad's spring (stuck k_t (y - a)^2 / 2, slipping "
         "(mu N_k)^2 / 2 k_t)"),
    Term("rail_kinetic", STORED, "rail", "rail kinetic energy, sum of v^2 / 2"),
    Term("rail_strain", STORED, "rail", "rail strain energy, sum of w^2 q^2 / 2"),
    Term("rail_gravity", STORED, "rail", "rail gravitational energy, -g . q"),
    Term("cam_work", TRANSFER, "drive", "work of the cam on its contact, T_L w_C", 1.0),
    Term("cam_work_lateral", TRANSFER, "drive",
         "the cam work's lateral share, f_y dp_y/dtheta w_C (pin moving sideways)", 1.0),
    Term("cam_work_vertical", TRANSFER, "drive",
         "the cam work's vertical share, f_z dp_z/dtheta w_C (pin lifting the rail)", 1.0),
    Term("port_work", TRANSFER, "rail", "work of the port forces on the rail, F . v", -1.0),
)
#: The ledger's lines by name.
TERM = {term.name: term for term in TERMS}


@dataclass(frozen=True)
class EnergyLedger:
    """Where a run's energy went over [``start``, ``end``] [s] (see the module docstring).

    ``values``: J, dims (term, part): parts are the drives, the rails and the links by
    kind ("decks", "hoppers"); NaN where a line is not kept for a part.  Sources and
    losses are positive as given and as lost, stored lines are the change over the
    window, transfers positive the way :class:`Term` says.  ``drawn``: the energy drawn from the supply [J], the
    integral of V i where it is positive, drive by drive (the supply line is net of what
    a back-driven motor returns).  ``motor_constants``: "consistent" or "paper" (the
    design's)."""

    start: float
    end: float
    values: xr.DataArray
    drawn: float = math.nan
    motor_constants: str = "consistent"
    terms: tuple[Term, ...] = field(default=TERMS, repr=False)

    def total(self, term: str) -> float:
        """A line summed over the parts [J]."""
        if term not in TERM:
            raise InputError("energy term", term, f"one of {list(TERM)}")
        return float(np.nansum(self.values.sel(term=term).to_numpy()))

    def part(self, part: str) -> dict[str, float]:
        """Every line kept for one part (a drive, a rail, "decks", "hoppers") [J]."""
        parts = [str(p) for p in self.values["part"].to_numpy()]
        if part not in parts:
            raise InputError("energy part", part, f"one of {parts}")
        column = self.values.sel(part=part).to_numpy()
        return {t.name: float(v) for t, v in zip(self.terms, column, strict=True)
                if not math.isnan(v)}

    @property
    def supplied(self) -> float:
        """Electrical energy from the supply [J]."""
        return self.total("supply")

    @property
    def made(self) -> float:
        """Energy the motor constants' mismatch makes [J] (0 when K_T = K_b)."""
        return self.total("motor_constant_mismatch")

    @property
    def residual(self) -> float:
        """Sources minus losses minus changes of stored energy [J]."""
        value = 0.0
        for term in self.terms:
            if term.kind == SOURCE:
                value += self.total(term.name)
            elif term.kind in (LOSS, STORED, NONCONSERVATIVE):
                value -= self.total(term.name)
        return value

    @property
    def returned(self) -> float:
        """Energy back-driven motors return to the supply [J] (drawn minus net supply)."""
        return self.drawn - self.supplied

    @property
    def relative_residual(self) -> float:
        """The residual as a fraction of the energy drawn from the supply (NaN if none is
        drawn)."""
        return self.residual / self.drawn if self.drawn > 0.0 else math.nan

    @property
    def energy_consistent(self) -> bool:
        """Whether the motors make no energy (every drive's K_T = K_b)."""
        return self.motor_constants == "consistent"

    def closes(self, tolerance: float = CLOSURE) -> bool:
        """Whether the residual is within ``tolerance`` of the supplied energy."""
        return abs(self.relative_residual) <= tolerance

    def to_dict(self) -> dict[str, Any]:
        """Plain data: window, totals per line, per part, supplied, residual."""
        parts = [str(p) for p in self.values["part"].to_numpy()]
        return {"start_s": self.start, "end_s": self.end, "units": "J",
                "motor_constants": self.motor_constants,
                "energy_consistent": self.energy_consistent,
                "supplied_J": self.supplied, "drawn_J": self.drawn,
                "returned_J": self.returned, "made_by_motor_constants_J": self.made,
                "residual_J": self.residual,
                "relative_residual": self.relative_residual,
                "closes": self.closes(), "closure_tolerance": CLOSURE,
                "totals": {t.name: self.total(t.name) for t in self.terms},
                "parts": {p: self.part(p) for p in parts},
                "descriptions": {t.name: f"{t.kind}: {t.description}" for t in self.terms}}


class EnergySamples:
    """A run's per-sample powers and stored energies, and its ledgers over windows.

    Made from the switch, its trajectory and the applied voltages (n, D) [V]:
    :func:`sample_powers` runs once, when made."""

    def __init__(self, system, trajectory, voltage: NDArray) -> None:
        sw = system.packed
        states = np.ascontiguousarray(trajectory.states, dtype=float)
        times = np.ascontiguousarray(trajectory.time, dtype=float)
        segment = np.ascontiguousarray(trajectory.segment, dtype=np.int64)
        modes = [s.mode for s in trajectory.segments]
        n, n_units = states.shape[0], system.layout.n_drives
        packed = np.array([m.packed()[0] for m in modes]).reshape(
            len(modes), n_units + sw.con_kind.size, eq.N_MODE)
        drifts = np.array([[k, *row] for k, m in enumerate(modes) for row in m.packed()[1]],
                          dtype=float).reshape(-1, 6)
        n_con, n_rails = sw.con_kind.size, sw.rail_modes.shape[0]
        self.time = times
        self.drive_power = np.zeros((n, n_units, N_DRIVE_POWERS))
        self.drive_energy = np.zeros((n, n_units, N_DRIVE_ENERGIES))
        self.con_power = np.zeros((n, n_con, N_CON_POWERS))
        self.con_energy = np.zeros((n, n_con))
        self.rail_power = np.zeros((n, n_rails, 2))
        self.rail_energy = np.zeros((n, n_rails, 3))
        sample_powers(times, states, segment, packed, drifts,
                      np.ascontiguousarray(voltage, dtype=float), sw, eq.work_for(sw),
                      self.drive_power, self.drive_energy, self.con_power, self.con_energy,
                      self.rail_power, self.rail_energy)
        self.drives = list(system.drive_names)
        self.rails = list(system.rail_names)
        self.con_drive = np.asarray(sw.con_drive)
        #: Connectors whose law has a potential (the others' net work is non-conservative).
        self.conservative = np.isin(np.asarray(sw.con_kind), CONSERVATIVE_KINDS)
        #: Links (connectors without a drive) by kind: part name -> connector indices.
        kinds = [con.kind for con in system.assembly.connectors]
        self.links = {f"{kind}s": np.array([c for c, k in enumerate(kinds)
                                            if k == kind and self.con_drive[c] < 0])
                      for kind in dict.fromkeys(kinds)}
        self.links = {name: index for name, index in self.links.items() if index.size}
        self.motor_constants = getattr(system.design, "motor_constants", "consistent")

    def ledger(self, start: float | None = None, end: float | None = None) -> EnergyLedger:
        """The ledger over [``start``, ``end``] [s] (default: the whole run), on the
        samples inside it."""
        t = self.time
        start = float(t[0]) if start is None else float(start)
        end = float(t[-1]) if end is None else float(end)
        if not t[0] <= start < end:
            raise InputError("energy.start", start, f"in [{t[0]:g}, {end:g}) s")
        if not start < end <= t[-1]:
            raise InputError("energy.end", end, f"in ({start:g}, {t[-1]:g}] s")
        rows = np.flatnonzero((t >= start) & (t <= end))
        if rows.size < 2:
            raise InputError("energy window", (start, end), "at least two samples wide")
        rows = slice(rows[0], rows[-1] + 1)
        time = t[rows]

        def integral(power: NDArray) -> NDArray:
            return np.tensordot(np.diff(time), 0.5 * (power[1:] + power[:-1]), axes=(0, 0))

        drive_power = integral(self.drive_power[rows])          # (D, N_DRIVE_POWERS)
        drawn = float(integral(np.maximum(self.drive_power[rows, :, P_SUPPLY], 0.0)).sum())
        drive_energy = self.drive_energy[rows]
        con_power = integral(self.con_power[rows])              # (C, N_CON_POWERS)
        con_energy = self.con_energy[rows]
        potential = con_energy[-1] - con_energy[0]              # (C,)
        rail_power = integral(self.rail_power[rows])            # (R, 2)
        rail_energy = self.rail_energy[rows]
        jumps = np.flatnonzero(np.diff(time) == 0.0)
        events = (drive_energy[jumps] - drive_energy[jumps + 1]).sum(axis=(0, 2))
        link_events = (con_energy[jumps] - con_energy[jumps + 1]).sum(axis=0)    # (C,)
        n_drives, n_rails = len(self.drives), len(self.rails)
        parts = [*self.drives, *self.rails, *self.links]
        values = np.full((len(TERMS), len(parts)), np.nan)
        row = {term.name: k for k, term in enumerate(TERMS)}

        def put(term: str, column: int | slice, value: Any) -> None:
            values[row[term], column] = value

        drives = slice(0, n_drives)
        for column, name in enumerate(DRIVE_POWERS):
            put(name, drives, drive_power[:, column])
        put("events", drives, events)
        for column, name in enumerate(DRIVE_ENERGIES):
            put(name, drives, drive_energy[-1, :, column] - drive_energy[0, :, column])
        # Connectors with a potential: its change and the damping's dissipation, each from
        # the law's own terms (so the closure checks the forces against them); without
        # one, the net work taken (cam work minus work on the rails), in its own line.
        taken = con_power[:, C_FROM_DRIVE] - con_power[:, C_ON_PORTS]
        pins = self.con_drive >= 0

        def per_drive(value: NDArray, chosen: NDArray) -> NDArray:
            out = np.zeros(n_drives)
            np.add.at(out, self.con_drive[chosen], value[chosen])
            return out

        put("contact_potential", drives, per_drive(potential, pins & self.conservative))
        put("contact_dissipation", drives,
            per_drive(con_power[:, C_DISSIPATION], pins & self.conservative))
        put("contact_nonconservative", drives, per_drive(taken, pins & ~self.conservative))
        put("cam_work_lateral", drives, per_drive(con_power[:, C_CAM_LATERAL], pins))
        put("cam_work_vertical", drives, per_drive(con_power[:, C_CAM_VERTICAL], pins))
        for k, index in enumerate(self.links.values()):
            kept = index[self.conservative[index]]
            put("link_potential", n_drives + n_rails + k, potential[kept].sum())
            put("link_events", n_drives + n_rails + k, link_events[index].sum())
            put("link_dissipation", n_drives + n_rails + k, con_power[kept, C_DISSIPATION].sum())
            put("link_nonconservative", n_drives + n_rails + k,
                taken[index[~self.conservative[index]]].sum())
        rails = slice(n_drives, n_drives + n_rails)
        put("port_work", rails, rail_power[:, R_PORT_WORK])
        put("rail_damping", rails, rail_power[:, R_DAMPING])
        for column, name in enumerate(RAIL_ENERGIES):
            put(name, rails, rail_energy[-1, :, column] - rail_energy[0, :, column])
        array = xr.DataArray(values, dims=("term", "part"),
                             coords={"term": [t.name for t in TERMS], "part": parts},
                             attrs={"units": "J", "long_name": "energy ledger"})
        return EnergyLedger(float(time[0]), float(time[-1]), array, drawn, self.motor_constants)


def command_windows(commands: tuple[tuple[float, float], ...], end: float,
                    initial: float = 0.0) -> list[tuple[str, float, float]]:
    """Each move of a scenario, from its command (time [s], angle [rad]) to the next
    command or ``end`` [s]: (label "0 -> 180 deg", start, end).  A throw's ledger is the
    ledger over its window (what a switch owner pays for a throw is its supply line)."""
    windows = []
    previous = initial
    for k, (moment, angle) in enumerate(commands):
        stop = commands[k + 1][0] if k + 1 < len(commands) else end
        if stop > moment:
            windows.append((f"{math.degrees(previous):g} -> {math.degrees(angle):g} deg",
                            float(moment), float(stop)))
        previous = angle
    return windows


def energy_source(system, trajectory, voltage: NDArray) -> Callable[[], EnergySamples]:
    """A callable that makes the run's :class:`EnergySamples` on first use and keeps them
    (a run whose ledger is never asked for never pays for it)."""
    held: dict[str, Any] = {"inputs": (system, trajectory, voltage)}

    def samples() -> EnergySamples:
        if "samples" not in held:
            held["samples"] = EnergySamples(*held.pop("inputs"))
        return held["samples"]

    return samples
