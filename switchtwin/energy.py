"""The energy ledger of a run: where the energy the supply gives goes [J].

Every line is a power integrated over the run's samples, or the change of a
stored energy between two samples (a state function, exact), per part:

- each **drive** (``B1M1``, ...): the electrical energy from the supply
  (integral of V i while powered); the energy its motor constants make,
  (K_T - K_b) integral of i omega_M (zero for a consistent motor, K_T = K_b: the
  paper's printed pair makes it); the losses R i^2 (copper, with the current that
  flows: an unpowered drive's shorted terminals or freewheel diode carry one),
  (B_M + B_GH) omega_M^2 (rotor viscous), the gearhead's Coulomb friction and the
  holding brake (each its torque times omega_M; a stuck brake holds a motor at
  rest and does no work), B_C omega_C^2 (cam damping), V_f |i| (a freewheel
  diode), and what the cam's end stops absorb (-T_stop omega_C); the energy lost
  at events (an open-circuit cut or a trip drops L i^2 / 2, a jam J_C omega_C^2 /
  2, a brake that sticks the rotor's kinetic energy);
  the changes of the magnetic energy L i^2 / 2, the rotor's and the cam's
  kinetic energy and the gearhead's strain energy T_go^2 / (2 K_GH); the work
  its cam does on its contact, T_L omega_C; and what its cam contact absorbs
  (that work minus the work the contact's port forces do on the rails);
- the **links** by kind (the decks, the hopper links, any connector without a
  drive): what they absorb (their port forces' work with the sign reversed: stored in
  their penalty springs and dissipated);
- each **rail**: the work the ports' forces do on it (F . v summed over its
  ports), its modal damping (2 zeta omega v^2 per mode) and the changes of its
  kinetic (v^2 / 2), strain (omega^2 q^2 / 2) and gravitational (-g . q) energy
  (mass-normalised modal coordinates: :class:`switchtwin.equations.Packed`).

The **residual** is the supplied and made energy minus every loss and every
change of stored energy; the cam work and the port work are transfers between
parts and do not enter it.  The model's equations balance exactly, so the
residual measures the integration: on the reference path it is below 0.01 % of
the supplied energy; the fast path's is its error control's energy error (see
:data:`CLOSURE`).

The powers and stored energies of each sample come from one compiled pass
(:func:`sample_powers`) that calls the parts' own functions (the connectors
through :func:`switchtwin.equations.connector_forces`, the drive's friction and
gearhead torques from :mod:`switchtwin.parts.drive`); nothing here restates a
law.  A new line of a drive (a stop's torque on the cam, a terminal circuit's
loss, a brake) is its name in :data:`DRIVE_POWERS`, its :class:`Term` in
:data:`TERMS` and the line of :func:`sample_powers` that writes its column.

Quadrature: the trapezoidal rule over the result's samples (an event's two
samples at one time add nothing).  Measured on the three bundled scenarios:
sampling at 2, 1, 0.5 and 0.2 ms changes the residual by less than 0.01 % of the
supplied energy, on both paths, so the run's own output grid is enough and no
denser grid or quadrature state is needed: what is left is the integrator's.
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
from switchtwin.parts import drive as drive_part
from switchtwin.parts import end_stop
from switchtwin.parts.drive import (BC_, BM_, DIODE_FORWARD, DIODE_REVERSE, JC_, J_, KB_, KGH_,
                                    KT_, L_, N_, R_, SC_, SEPS_, SHI_, SK_, SLO_, TB_, TC_, VD_,
                                    WEPS_)

#: Largest residual of a closing ledger, as a fraction of the energy drawn from the supply.
CLOSURE = 0.005

#: Kinds of line: energy given to the switch, lost (dissipated, or absorbed by a part that
#: keeps no state of its own), the change of a stored energy, or moved between parts.
SOURCE, LOSS, STORED, TRANSFER = "source", "loss", "stored", "transfer"

# Columns of the per-sample arrays that sample_powers writes, each named by its ledger
# line (:data:`TERMS`): a new line of a drive is its name here, its Term and the line in
# sample_powers that writes its column.
#: Per drive, powers [W].
DRIVE_POWERS = ("supply", "motor_constant_mismatch", "copper", "rotor_viscous",
                "gearhead_coulomb", "brake", "cam_damping", "cam_work", "diode", "end_stop")
(P_SUPPLY, P_MISMATCH, P_COPPER, P_ROTOR_VISCOUS, P_COULOMB, P_BRAKE, P_CAM_DAMPING,
 P_CAM_WORK, P_DIODE, P_END_STOP) = range(len(DRIVE_POWERS))
N_DRIVE_POWERS = len(DRIVE_POWERS)
#: Per drive, stored energies [J].
DRIVE_ENERGIES = ("magnetic", "rotor_kinetic", "cam_kinetic", "gearhead_strain")
E_MAGNETIC, E_ROTOR_KINETIC, E_CAM_KINETIC, E_GEARHEAD_STRAIN = range(len(DRIVE_ENERGIES))
N_DRIVE_ENERGIES = len(DRIVE_ENERGIES)
#: Per connector, powers [W]: its drive's work on it, its forces' work on the ports.
C_FROM_DRIVE, C_ON_PORTS = range(2)
#: Per rail: powers [W] (work of the port forces on it, modal damping) ...
R_PORT_WORK, R_DAMPING = range(2)
#: ... and stored energies [J].
RAIL_ENERGIES = ("rail_kinetic", "rail_strain", "rail_gravity")
E_RAIL_KINETIC, E_RAIL_STRAIN, E_RAIL_GRAVITY = range(len(RAIL_ENERGIES))


@njit(cache=True, error_model="numpy")
def sample_powers(times, states, segment, modes, drifts, voltage, sw, work, drive_power,
                  drive_energy, con_power, rail_power, rail_energy):
    """Each sample's powers and stored energies (SI) from times (n,) [s], states (n, N),
    each sample's segment (n,), ``modes`` (segments, D, N_MODE), drift rows (segment, drive,
    parameter, start, factor, duration) and the applied voltages (n, D) [V].  Writes
    ``drive_power`` (n, D, :data:`N_DRIVE_POWERS`) [W], ``drive_energy`` (n, D,
    :data:`N_DRIVE_ENERGIES`) [J], ``con_power`` (n, C, 2) [W], ``rail_power`` (n, R, 2)
    [W] and ``rail_energy`` (n, R, 3) [J] (columns: this module's constants)."""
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
        eq.connector_forces(x, sw, work, False, False)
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
        for d in range(unit_state.shape[0]):
            par, s = drive_par[d], unit_state[d]
            powered, brake = mode[d, eq.POWERED_] > 0.5, mode[d, eq.BRAKE_] > 0.5
            terminal = int(mode[d, eq.TERMINAL_])
            omega_m, omega_c = x[s[eq.U_WM]], x[s[eq.U_WC]]
            resistance, torque_constant, back_emf = par[R_], par[KT_], par[KB_]
            if chosen.shape[0]:
                resistance *= eq.drift_multiplier(t, chosen, d, 0)
                torque_constant *= eq.drift_multiplier(t, chosen, d, 1)
                back_emf *= eq.drift_multiplier(t, chosen, d, 2)
            # The current that flows: the state's while powered, what the terminal circuit
            # of an unpowered drive lets through (none for an open circuit).
            i = drive_part.circuit(resistance, par[L_], back_emf, par[VD_], x[s[eq.U_I]],
                                   omega_m, voltage[row, d], powered, terminal)[0]
            diode = (not powered and (terminal == DIODE_FORWARD or terminal == DIODE_REVERSE))
            stop = 0.0
            if mode[d, eq.JAMMED_] < 0.5:
                stop = end_stop.torque(par[SLO_], par[SHI_], par[SK_], par[SC_], par[SEPS_],
                                       x[s[eq.U_TC]], omega_c)[0]
            friction = drive_part.friction_torque(par[TC_], par[TB_], par[WEPS_], omega_m,
                                                  powered, brake)[0]
            coulomb = drive_part.friction_torque(par[TC_], 0.0, par[WEPS_], omega_m, powered,
                                                 False)[0]
            t_go = drive_part.gearhead_torque(par[KGH_], par[N_], x[s[eq.U_TM]], x[s[eq.U_TC]])
            out = drive_power[row, d]
            out[P_SUPPLY] = voltage[row, d] * i
            out[P_MISMATCH] = (torque_constant - back_emf) * i * omega_m
            out[P_COPPER] = resistance * i * i
            out[P_ROTOR_VISCOUS] = par[BM_] * omega_m * omega_m
            out[P_COULOMB] = coulomb * omega_m
            out[P_BRAKE] = (friction - coulomb) * omega_m
            out[P_CAM_DAMPING] = par[BC_] * omega_c * omega_c
            out[P_CAM_WORK] = torque[d] * omega_c
            out[P_DIODE] = par[VD_] * abs(i) if diode else 0.0
            out[P_END_STOP] = -stop * omega_c
            stored = drive_energy[row, d]
            stored[E_MAGNETIC] = 0.5 * par[L_] * i * i
            stored[E_ROTOR_KINETIC] = 0.5 * par[J_] * omega_m * omega_m
            stored[E_CAM_KINETIC] = 0.5 * par[JC_] * omega_c * omega_c
            stored[E_GEARHEAD_STRAIN] = 0.5 * t_go * t_go / par[KGH_]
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
    Term("rotor_viscous", LOSS, "drive", "motor and gearhead viscous loss, (B_M + B_GH) w_M^2"),
    Term("gearhead_coulomb", LOSS, "drive", "gearhead Coulomb friction, T_c tanh(w_M / w_eps) w_M"),
    Term("brake", LOSS, "drive", "holding brake of an unpowered drive, its torque times w_M"),
    Term("cam_damping", LOSS, "drive", "cam viscous loss, B_C w_C^2"),
    Term("diode", LOSS, "drive", "freewheel diode of an unpowered drive, V_f |i|"),
    Term("end_stop", LOSS, "drive",
         "absorbed by the cam's end stops (stored in and dissipated): -T_stop w_C"),
    Term("events", LOSS, "drive", "dropped at events: an open-circuit cut's or a trip's "
         "L i^2 / 2, a jam's J_C w_C^2 / 2, a sticking brake's rotor J w_M^2 / 2"),
    Term("contact", LOSS, "drive",
         "absorbed by the drive's cam contact: cam work minus its work on the rail"),
    Term("link", LOSS, "link", "absorbed by the links of one kind (decks, hoppers, ...): "
         "minus their forces' work on the rails"),
    Term("rail_damping", LOSS, "rail", "rail modal damping, sum of 2 zeta w v^2"),
    Term("magnetic", STORED, "drive", "magnetic energy L i^2 / 2"),
    Term("rotor_kinetic", STORED, "drive", "rotor kinetic energy (J_M + J_GH) w_M^2 / 2"),
    Term("cam_kinetic", STORED, "drive", "cam kinetic energy J_C w_C^2 / 2"),
    Term("gearhead_strain", STORED, "drive", "gearhead strain energy T_go^2 / (2 K_GH)"),
    Term("rail_kinetic", STORED, "rail", "rail kinetic energy, sum of v^2 / 2"),
    Term("rail_strain", STORED, "rail", "rail strain energy, sum of w^2 q^2 / 2"),
    Term("rail_gravity", STORED, "rail", "rail gravitational energy, -g . q"),
    Term("cam_work", TRANSFER, "drive", "work of the cam on its contact, T_L w_C", 1.0),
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
            elif term.kind in (LOSS, STORED):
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
        packed = np.array([m.packed()[0] for m in modes]).reshape(len(modes), n_units,
                                                                  eq.N_MODE)
        drifts = np.array([[k, *row] for k, m in enumerate(modes) for row in m.packed()[1]],
                          dtype=float).reshape(-1, 6)
        n_con, n_rails = sw.con_kind.size, sw.rail_modes.shape[0]
        self.time = times
        self.drive_power = np.zeros((n, n_units, N_DRIVE_POWERS))
        self.drive_energy = np.zeros((n, n_units, N_DRIVE_ENERGIES))
        self.con_power = np.zeros((n, n_con, 2))
        self.rail_power = np.zeros((n, n_rails, 2))
        self.rail_energy = np.zeros((n, n_rails, 3))
        sample_powers(times, states, segment, packed, drifts,
                      np.ascontiguousarray(voltage, dtype=float), sw, eq.work_for(sw),
                      self.drive_power, self.drive_energy, self.con_power, self.rail_power,
                      self.rail_energy)
        self.drives = list(system.drive_names)
        self.rails = list(system.rail_names)
        self.con_drive = np.asarray(sw.con_drive)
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
        con_power = integral(self.con_power[rows])              # (C, 2)
        rail_power = integral(self.rail_power[rows])            # (R, 2)
        rail_energy = self.rail_energy[rows]
        jumps = np.flatnonzero(np.diff(time) == 0.0)
        events = (drive_energy[jumps] - drive_energy[jumps + 1]).sum(axis=(0, 2))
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
        absorbed = con_power[:, C_FROM_DRIVE] - con_power[:, C_ON_PORTS]
        contact = np.zeros(n_drives)
        pins = self.con_drive >= 0
        np.add.at(contact, self.con_drive[pins], absorbed[pins])
        put("contact", drives, contact)
        for k, index in enumerate(self.links.values()):
            put("link", n_drives + n_rails + k, absorbed[index].sum())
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
