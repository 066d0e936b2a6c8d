"""The assembled switch as one ODE system: state layout, right-hand side, Jacobian,
static equilibrium and outputs, over the compiled equations of its parts.

:class:`SwitchSystem` is built from a design (its topology: rails, bearers,
drives, links) and a controller.  Its right-hand side and Jacobian are those of
:mod:`switchtwin.equations`, the same compiled code the fast path runs; the
reference path (SciPy) integrates them through this class.  A controller is
either the compiled cascade (:class:`~switchtwin.control.cascade.CascadedPI`,
three states per drive inside the units) or any object with the
:class:`Controller` protocol (an open-loop voltage profile, a feedback law, the
sampled cascade), whose voltages reach the compiled drives as inputs and whose
states follow the units'.

The discrete mode (which drives are powered, whose brakes are on, jams, frozen
sensors, parameter drifts) changes only at events (:mod:`switchtwin.faults`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import root

from switchtwin import equations as eq
from switchtwin.assembly import Assembly
from switchtwin.control.cascade import CascadedPI
from switchtwin.design import Design
from switchtwin.errors import SwitchtwinError
from switchtwin.parts import support as support_part
from switchtwin.parts.drive import CAM_ANGLE, CAM_SPEED, CURRENT, MOTOR_ANGLE, MOTOR_SPEED
from switchtwin.sensors import Sensors


class Controller(Protocol):
    """Sets the motor voltages.  May carry states of its own (integrators)."""

    n_states: int

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        """Controller states that hold the drives still with ``holding_voltage`` [V]."""
        ...

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray: ...

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray: ...


@dataclass(frozen=True)
class VoltageProfile:
    """Open loop: each motor's voltage [V] is a given function of time, ``f(t) -> (n_drives,)``."""

    function: Callable[[float], NDArray]
    n_states: int = 0

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        return np.zeros(0)

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        return np.asarray(self.function(t), dtype=float)

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray:
        return np.zeros(0)


@dataclass(frozen=True)
class FeedbackLaw:
    """A stateless feedback ``f(t, sensors) -> voltages (n_drives,)`` [V]."""

    function: Callable[[float, Sensors], NDArray]
    n_states: int = 0

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        return np.zeros(0)

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        return np.asarray(self.function(t, sensors), dtype=float)

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray:
        return np.zeros(0)


@dataclass(frozen=True)
class Drift:
    """A drive parameter drifting linearly from its nominal value to ``factor`` times it
    between ``start`` and ``start + duration`` [s] (then held)."""

    drive: int
    parameter: str          # "resistance", "torque_constant" or "back_emf_constant"
    start: float
    factor: float
    duration: float

    def multiplier(self, t: float) -> float:
        progress = 1.0 if self.duration <= 0.0 else np.clip((t - self.start) / self.duration,
                                                           0.0, 1.0)
        return 1.0 + (self.factor - 1.0) * float(progress)


#: Codes of the drifting parameters in the compiled equations.
DRIFT_CODES = {"resistance": 0.0, "torque_constant": 1.0, "back_emf_constant": 2.0}


@dataclass(frozen=True)
class DriveMode:
    """The discrete state of the drives (arrays per drive).

    powered: the motor has power (else: open circuit, current 0);
    brake_engaged: its holding brake acts (only when unpowered);
    jammed: its cam is locked at its angle;
    frozen_angle: the reading its cam-angle sensor is stuck at [rad] (NaN: working);
    drifts: parameter drifts under way;
    terminal: the circuit of an unpowered drive (:data:`switchtwin.parts.drive.TERMINALS`;
    None: all open);
    stuck: its braked motor is held at rest (None: none);
    blocked: its freewheel diode blocks (None: none);
    clutch: its clutch's state (:data:`switchtwin.parts.clutch.STUCK`, ``SLIPPING``; None:
    all stuck), clutch_direction: the way it slips (+1, -1), clutch_anchor: its slip so
    far [rad] (None: 0);
    lock: its lock's state (:data:`switchtwin.parts.lock.FREE`, ...; None: all free);
    lost: its power lost to a fault, which no command gives back (None: none).

    And of the connectors (arrays per connector; only a support's mean anything):
    friction: its friction state (:data:`switchtwin.parts.support.STUCK`, ``SLIPPING``,
    ``FREE``); direction: the direction it slips in (+1, -1); anchor: where a stuck one
    is held [m] (lateral, y).  A mode made with none has every support stuck at y = 0
    (:meth:`SwitchSystem.initial_mode` gives the rest state's).
    """

    powered: NDArray
    brake_engaged: NDArray
    jammed: NDArray
    frozen_angle: NDArray
    drifts: tuple[Drift, ...] = ()
    terminal: NDArray | None = None
    stuck: NDArray | None = None
    blocked: NDArray | None = None
    clutch: NDArray | None = None
    clutch_direction: NDArray | None = None
    clutch_anchor: NDArray | None = None
    lock: NDArray | None = None
    lost: NDArray | None = None
    friction: NDArray | None = None
    direction: NDArray | None = None
    anchor: NDArray | None = None

    def __post_init__(self) -> None:
        n = self.powered.size
        if self.terminal is None:
            object.__setattr__(self, "terminal", np.zeros(n, dtype=int))
        if self.stuck is None:
            object.__setattr__(self, "stuck", np.zeros(n, dtype=bool))
        if self.blocked is None:
            object.__setattr__(self, "blocked", np.zeros(n, dtype=bool))
        for name, default in (("clutch", 0.0), ("clutch_direction", 1.0),
                              ("clutch_anchor", 0.0), ("lock", 0.0)):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(n, default))
        if self.lost is None:
            object.__setattr__(self, "lost", np.zeros(n, dtype=bool))
        connectors = next((a.size for a in (self.friction, self.direction, self.anchor)
                           if a is not None), 0)
        for name, default in (("friction", 0.0), ("direction", 1.0), ("anchor", 0.0)):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(connectors, default))

    def packed(self) -> tuple[NDArray, NDArray]:
        """(mode (n_drives + n_connectors, :data:`switchtwin.equations.N_MODE`), drifts (n,
        5)) as the compiled equations take them: a row per drive, then a row per connector
        (:data:`switchtwin.equations.CON_STATE_` ...)."""
        drives = np.column_stack([
            self.powered.astype(float), self.brake_engaged.astype(float),
            self.jammed.astype(float), self.frozen_angle.astype(float),
            self.terminal.astype(float), self.stuck.astype(float),
            self.blocked.astype(float), self.clutch.astype(float),
            self.clutch_direction.astype(float), self.clutch_anchor.astype(float),
            self.lock.astype(float)])
        connectors = np.zeros((self.friction.size, drives.shape[1]))
        connectors[:, eq.CON_STATE_] = self.friction
        connectors[:, eq.CON_DIRECTION_] = self.direction
        connectors[:, eq.CON_ANCHOR_] = self.anchor
        mode = np.ascontiguousarray(np.concatenate([drives, connectors]))
        drifts = np.array([[d.drive, DRIFT_CODES[d.parameter], d.start, d.factor, d.duration]
                           for d in self.drifts], dtype=float).reshape(-1, 5)
        return mode, drifts


@dataclass(frozen=True)
class StateLayout:
    """Where each part's states sit in the state vector.

    ``rail_q[r]``, ``rail_v[r]``: slices of rail r's modal coordinates and rates;
    ``unit_state`` (n_drives, 8): each drive unit's state indices (current, motor
    angle, motor speed, cam angle, cam speed, then the cascade's three integrators; -1
    where the unit has none); ``controller``: the slice of a controller's own states
    (one outside the compiled equations)."""

    rail_q: tuple[slice, ...]
    rail_v: tuple[slice, ...]
    unit_state: NDArray
    controller: slice
    size: int
    state_names: tuple[str, ...]

    @property
    def n_drives(self) -> int:
        return int(self.unit_state.shape[0])

    @property
    def n_controller(self) -> int:
        return self.controller.stop - self.controller.start

    def modal(self, rail: int) -> slice:
        return self.rail_q[rail]

    def modal_rate(self, rail: int) -> slice:
        return self.rail_v[rail]

    def drive_state(self, drive: int, state: int) -> int:
        """The index of drive state ``state`` (:data:`switchtwin.parts.drive.DRIVE_STATES`)."""
        return int(self.unit_state[drive, state])

    def names(self, drive_names: tuple[str, ...] | None = None) -> list[str]:
        return list(self.state_names)


@dataclass(frozen=True)
class Interaction:
    """Kinematics and forces at the bearers; arrays may carry a leading time axis.

    Shapes: per drive (..., n_drives); per rail and bearer (..., n_rails, n_bearers)
    (NaN where a bearer is not on a rail); per bearer (..., n_bearers) (NaN without a
    hopper).  Forces in N, torques in N m, lengths in m.
    """

    node_lateral: NDArray
    node_vertical: NDArray
    node_lateral_rate: NDArray
    node_vertical_rate: NDArray
    pin_lateral: NDArray
    pin_vertical: NDArray
    pin_force_lateral: NDArray
    pin_force_vertical: NDArray
    deck_force: NDArray
    hopper_force_lateral: NDArray
    hopper_force_vertical: NDArray
    load_torque: NDArray
    node_force_lateral: NDArray
    node_force_vertical: NDArray


def _cascade_of(controller: object) -> CascadedPI | None:
    return controller if isinstance(controller, CascadedPI) else None


class SwitchSystem:
    """The switch with a plugged-in controller (see the module docstring)."""

    def __init__(self, design: Design, controller: Controller,
                 rail_basis: str | None = None, assembly: Assembly | None = None) -> None:
        self.design = design
        self.controller = controller
        cascade = _cascade_of(controller)
        if assembly is None:
            command = None if cascade is None else (
                np.array(cascade.command.steps, dtype=float).reshape(-1, 2),
                cascade.command.duration, cascade.command.initial)
            assembly = Assembly(design, None if cascade is None else cascade.gains, command,
                                rail_basis, 0 if cascade is not None else controller.n_states)
        self.assembly = assembly
        self.packed = assembly.packed
        self.work = eq.work_for(self.packed)
        self.rail_basis = assembly.rail_basis
        self.drive_names = assembly.drive_names
        self.rail_names = tuple(body.name for body in assembly.bodies)
        self.bearer_names = tuple(b.name for b in design.bearers)
        self.support_names = tuple(site.name for site in design.supports)
        self.stretcher_bar_names = tuple(bar.name for bar in design.stretcher_bars)
        self.stock_rail_names = tuple(site.name for site in design.stock_rail_contacts)
        self.back_drive_names = tuple(site.name for site in design.back_drives)
        #: Detection of each point machine's end positions (a design with [detection] and
        #: locks): (label "<drive> low" / "<drive> high", the index of the stock-rail
        #: contact whose gap it reads, in the design's order of contacts).
        contacts = [site.name for site in design.stock_rail_contacts]
        self.detectors = tuple(
            (f"{spec.name} {end}", contacts.index(name))
            for spec in design.drives if design.detection is not None
            for end, name in zip(("low", "high"), design.bearer(spec.bearer).lock_contacts,
                                 strict=False))
        self.layout = StateLayout(tuple(assembly.rail_q), tuple(assembly.rail_v),
                                  assembly.unit_state, assembly.controller,
                                  assembly.n_states, tuple(assembly.state_names()))
        self.compiled_controller = cascade is not None
        n = self.layout.n_drives
        self._inputs = np.full((n, eq.N_INPUTS), np.nan)
        self._inputs[:, [eq.IN_SPEED_ADD, eq.IN_COMMAND_TIME, eq.IN_COMMAND_RATE]] = 0.0
        self._node_index = self._labels()
        self._bearer_projection_made: tuple[NDArray, NDArray, NDArray] | None = None

    # -- labels ---------------------------------------------------------------------------
    def _labels(self) -> dict:
        """Index maps from the assembly's ports and connectors to the result's labels."""
        assembly = self.assembly
        rails, bearers = self.rail_names, self.bearer_names
        port = np.full((len(rails), len(bearers)), -1, dtype=np.int64)
        for p, item in enumerate(assembly.ports):
            if item.bearer in bearers:
                port[item.rail, bearers.index(item.bearer)] = p
        supports = [site.name for site in self.design.supports]
        support = np.full((len(rails), len(supports)), -1, dtype=np.int64)
        for c, con in enumerate(assembly.connectors):
            if con.kind == "support":
                item = assembly.ports[con.ports[0]]
                support[item.rail, supports.index(item.bearer)] = c
        pin = np.full(len(self.drive_names), -1, dtype=np.int64)
        deck = np.full((len(rails), len(bearers)), -1, dtype=np.int64)
        hopper = np.full(len(bearers), -1, dtype=np.int64)
        for c, con in enumerate(assembly.connectors):
            if con.drive >= 0:
                pin[con.drive] = c
            elif con.kind == "deck":
                item = assembly.ports[con.ports[0]]
                deck[item.rail, bearers.index(item.bearer)] = c
            elif con.kind == "hopper" and hopper[bearers.index(
                    assembly.ports[con.ports[0]].bearer)] < 0:
                hopper[bearers.index(assembly.ports[con.ports[0]].bearer)] = c
        return {"port": port, "pin": pin, "deck": deck, "hopper": hopper, "support": support}

    @property
    def n_states(self) -> int:
        return self.layout.size

    @property
    def fe_rail(self):
        """The first rail's FE model."""
        return self.assembly.bodies[0].fe_rail

    @property
    def rail(self):
        """The first rail's modal basis."""
        return self.assembly.bodies[0].modal

    @property
    def bearer_nodes(self) -> list[int]:
        """FE node of each bearer on the first rail."""
        body = self.assembly.bodies[0]
        return [body.port_nodes[body.port_sites.index(b)] for b in self.bearer_names
                if b in body.port_sites]

    def drive_states(self, x: NDArray) -> NDArray:
        """Drive states reshaped to (..., n_drives, 5)."""
        return x[..., self.layout.unit_state[:, :5]]

    def initial_mode(self, state: NDArray | None = None) -> DriveMode:
        """Every drive powered and working; every support with friction stuck where the
        rail lies in ``state`` (default: the rest state, :meth:`equilibrium`), one without
        (mu = 0) free; other connectors' rows unused."""
        n = self.layout.n_drives
        friction, anchor = self._support_rest(state)
        return DriveMode(np.ones(n, dtype=bool), np.zeros(n, dtype=bool),
                         np.zeros(n, dtype=bool), np.full(n, np.nan), friction=friction,
                         direction=np.ones(friction.size), anchor=anchor)

    def supports_held(self, mode: DriveMode, state: NDArray) -> DriveMode:
        """``mode`` with every support stuck where the rail lies in ``state`` (one without
        friction free): the mode of a static operating point."""
        friction, anchor = self._support_rest(state)
        return replace(mode, friction=friction, direction=np.ones(friction.size),
                       anchor=anchor)

    def static_mode(self) -> DriveMode:
        """:meth:`initial_mode` with every support's lateral direction free: the mode of
        a rest solve (a support carries no lateral force at rest, so its anchor is where
        the rest solve puts the rail)."""
        n = self.layout.n_drives
        n_con = self.packed.con_kind.size
        return DriveMode(np.ones(n, dtype=bool), np.zeros(n, dtype=bool),
                         np.zeros(n, dtype=bool), np.full(n, np.nan),
                         friction=np.full(n_con, support_part.FREE),
                         direction=np.ones(n_con), anchor=np.zeros(n_con))

    def _support_rest(self, state: NDArray | None) -> tuple[NDArray, NDArray]:
        """(friction state, anchor [m]) per connector: a support with friction stuck at
        its node's lateral displacement in ``state`` (default: the rest state), one
        without free."""
        sw = self.packed
        n_con = sw.con_kind.size
        friction, anchor = np.full(n_con, support_part.FREE), np.zeros(n_con)
        supports = np.flatnonzero(sw.con_kind == eq.SUPPORT)
        if supports.size == 0:
            return friction, anchor
        if state is None:
            state = self.equilibrium()
        for c in supports:
            j = 2 * sw.con_port[c, 0]
            r = sw.dof_rail[j]
            count, q0 = sw.rail_modes[r, 1], sw.rail_modes[r, 2]
            anchor[c] = float(sw.shape[j, :count] @ state[q0:q0 + count])
            if sw.con_par[c, support_part.MU_] > 0.0:
                friction[c] = support_part.STUCK
        return friction, anchor

    @property
    def mode_fold(self) -> NDArray:
        """Each mode row's mirror image (drives, then connectors; itself without a mirror
        symmetry): a mode is symmetric when ``packed == packed[mode_fold]``."""
        n_con = self.packed.con_kind.size
        mirror = self.assembly.mirror
        connectors = (np.arange(n_con) if mirror is None
                      else np.array([mirror["connector"][c] for c in range(n_con)]))
        return np.concatenate([self.packed.unit_fold, self.layout.n_drives + connectors])

    def sensors(self, x: NDArray, mode: DriveMode | None = None) -> Sensors:
        """Sensor readings.  An unpowered drive's current reads exactly 0 (open circuit);
        a frozen cam-angle sensor reads the value it froze at."""
        return self.drive_sensors(self.drive_states(x), mode)

    def drive_sensors(self, states: NDArray, mode: DriveMode | None = None) -> Sensors:
        """:meth:`sensors` from the drive states (..., n_drives, 5) alone."""
        current, cam_angle = states[..., CURRENT], states[..., CAM_ANGLE]
        if mode is not None:
            current = np.where(mode.powered, current, 0.0)
            cam_angle = np.where(np.isnan(mode.frozen_angle), cam_angle, mode.frozen_angle)
        return Sensors(current, states[..., MOTOR_ANGLE], states[..., MOTOR_SPEED], cam_angle,
                       states[..., CAM_SPEED], None if mode is None else mode.powered)

    # -- the equations ---------------------------------------------------------------------
    def inputs(self, t: float, x: NDArray | None = None, mode: DriveMode | None = None
               ) -> NDArray:
        """The compiled units' inputs at ``t`` (:data:`switchtwin.equations.IN_VOLTAGE`
        ...): a controller outside gives the voltages, an opened cascade its injection."""
        inputs = self._inputs.copy()
        controller = self.controller
        if self.compiled_controller:
            if controller.opened is not None:
                injected = (controller.injection(t) if callable(controller.injection)
                            else controller.injection)
                column = eq.IN_SPEED_ADD if controller.additive else eq.IN_SPEED_SET
                inputs[controller.opened, column] = injected
        else:
            sensors = self.sensors(x, mode)
            inputs[:, eq.IN_VOLTAGE] = controller.voltage(t, x[self.layout.controller],
                                                          sensors)
        return inputs

    def rhs(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """dx/dt of the whole switch (the compiled equations); ``x`` may be (n, N)."""
        if x.ndim > 1:
            return np.array([self.rhs(t, row, mode) for row in x])
        x = np.ascontiguousarray(x, dtype=float)
        packed, drifts = self.packed_mode(mode)
        out = np.zeros_like(x)
        inputs = self.inputs(t, x, mode)
        eq.rhs(float(t), x, out, self.packed, packed, drifts, inputs, self.work, False)
        if not self.compiled_controller and self.layout.n_controller:
            applied = np.where(mode.powered, np.clip(inputs[:, eq.IN_VOLTAGE],
                                                     -self.design.drive.supply_voltage,
                                                     self.design.drive.supply_voltage), 0.0)
            out[self.layout.controller] = self.controller.derivative(
                t, x[self.layout.controller], self.sensors(x, mode), applied)
        return out

    def jacobian(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """d(rhs)/dx: assembled from the parts' analytic local Jacobians where the
        controller is compiled; else by forward differences."""
        x = np.ascontiguousarray(x, dtype=float)
        if self.compiled_controller:
            packed, drifts = self.packed_mode(mode)
            jac = np.zeros((x.size, x.size))
            eq.full_jacobian(float(t), x, jac, self.packed, packed, drifts,
                             self.inputs(t, x, mode), self.work)
            return jac
        step = 1.5e-8 * np.maximum(np.abs(x), self.absolute_tolerance(1e3))
        base = self.rhs(t, x, mode)
        columns = []
        for k in range(x.size):
            trial = x.copy()
            trial[k] += step[k]
            columns.append((self.rhs(t, trial, mode) - base) / step[k])
        return np.array(columns).T

    def position_outputs(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """Each drive's position-loop output omega_ref [rad/s] (before any cut or
        injection), by the compiled cascade: what a loop-transfer measurement reads."""
        out = np.empty(self.layout.n_drives)
        eq.position_outputs(float(t), np.ascontiguousarray(x, dtype=float), self.packed,
                            self.packed_mode(mode)[0], self._inputs, out)
        return out

    def packed_mode(self, mode: DriveMode) -> tuple[NDArray, NDArray]:
        """``mode.packed()``, checked to have this switch's rows (a drive's each, then a
        connector's each): the compiled equations index the connectors' rows without
        bounds checks, so a mode made without them (its ``friction`` left out on a switch
        with supports) is refused here."""
        packed, drifts = mode.packed()
        rows = self.layout.n_drives + self.packed.con_kind.size
        if packed.shape[0] != rows:
            raise ValueError(f"a mode of {packed.shape[0]} rows for a switch of "
                             f"{self.layout.n_drives} drives and {self.packed.con_kind.size} "
                             "connectors: make it with SwitchSystem.initial_mode() or "
                             "static_mode() (their connector rows included)")
        return packed, drifts

    def absolute_tolerance(self, scale: float = 1.0) -> NDArray:
        """Per-state absolute tolerances, times ``scale``: 10 nm and 1 um/s at the
        bearer nodes (through the modal shapes), 1 uA, 1 urad at the cam (n urad at
        the motor), 1e-4 rad/s, 1e-6 on controller states, 0.1 mK on a winding's
        temperature."""
        lay, sw = self.layout, self.packed
        atol = np.full(lay.size, 1e-6)
        for r, (q, v) in enumerate(zip(lay.rail_q, lay.rail_v, strict=True)):
            first, count = sw.rail_modes[r, :2]
            dofs = slice(sw.rail_dofs[r, 0], sw.rail_dofs[r, 0] + sw.rail_dofs[r, 1])
            size = np.maximum(np.abs(sw.shape[dofs, :count]).max(axis=0), 1e-12)
            atol[q] = 1e-8 / size
            atol[v] = 1e-6 / size
        for d in range(lay.n_drives):
            ratio = self.assembly.units[d].parameters.gear_ratio
            atol[lay.unit_state[d, :5]] = (1e-6, 1e-6 * ratio, 1e-4, 1e-6, 1e-4)
        heat = self.packed.unit_heat
        atol[heat[heat >= 0]] = 1e-4                 # a winding's temperature [K]
        return atol * scale

    # -- outputs ---------------------------------------------------------------------------
    def interaction(self, x: NDArray) -> Interaction:
        """All bearer kinematics and forces for state(s) ``x``."""
        states = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
        n = states.shape[0]
        mode = self.initial_mode()
        outputs = self.outputs(np.zeros(n), states, np.zeros(n, dtype=np.int64), [mode])
        if np.ndim(x) == 1:
            return Interaction(*(value[0] for value in vars(outputs["interaction"]).values()))
        return outputs["interaction"]

    def outputs(self, times: NDArray, states: NDArray, segment: NDArray,
                modes: list[DriveMode], inputs: list[NDArray] | None = None) -> dict:
        """Everything a run's samples show, compiled: {"interaction": Interaction,
        "voltage", "friction_torque", "gearhead_torque", "load_torque": (n, n_drives),
        "supports": the sleeper supports' signals (n, rails, supports) by name, and per
        link dimension ("stretcher_bar", "stock_rail_contact", "back_drive") its signals
        (n, links) by name}.
        ``segment`` gives each sample's index into ``modes`` (and ``inputs``)."""
        sw = self.packed
        n, n_units = states.shape[0], self.layout.n_drives
        packed = np.array([m.packed()[0] for m in modes]).reshape(
            len(modes), n_units + self.packed.con_kind.size, eq.N_MODE)
        drifts = np.array([[k, *row] for k, m in enumerate(modes) for row in m.packed()[1]],
                          dtype=float).reshape(-1, 6)
        if inputs is None:
            inputs = [self._inputs] * len(modes)
        inputs = np.array(inputs, dtype=float).reshape(len(modes), n_units, eq.N_INPUTS)
        n_dofs, n_con = sw.dof_rail.size, sw.con_kind.size
        port_u, port_v = np.empty((n, n_dofs)), np.empty((n, n_dofs))
        con_out = np.empty((n, n_con, 5))
        torque, voltage = np.empty((n, n_units)), np.empty((n, n_units))
        friction, gearhead = np.empty((n, n_units)), np.empty((n, n_units))
        pins = np.empty((n, n_con, 2))
        eq.sample_outputs(np.ascontiguousarray(times, dtype=float),
                          np.ascontiguousarray(states, dtype=float),
                          np.ascontiguousarray(segment, dtype=np.int64), packed, drifts,
                          inputs, sw, self.work, port_u, port_v, con_out, torque, voltage,
                          friction, gearhead, pins)
        index = self._node_index

        def per_node(values: NDArray, selector: NDArray) -> NDArray:
            out = np.full((n, *selector.shape), np.nan)
            valid = selector >= 0
            out[:, valid] = values[:, selector[valid]]
            return out

        port = index["port"]
        lateral, vertical = per_node(port_u, 2 * port), per_node(port_u, 2 * port + 1)
        lateral_rate = per_node(port_v, 2 * port)
        vertical_rate = per_node(port_v, 2 * port + 1)
        pin = index["pin"]
        pin_force_y = np.where(pin >= 0, con_out[:, pin, 0], 0.0)
        pin_force_z = np.where(pin >= 0, con_out[:, pin, 1], 0.0)
        pin_y = np.where(pin >= 0, pins[:, pin, 0], np.nan)
        pin_z = np.where(pin >= 0, pins[:, pin, 1], np.nan)
        deck = np.where(index["deck"] >= 0, con_out[:, index["deck"], 1], 0.0)
        deck = np.where(port >= 0, deck, np.nan)
        hopper = index["hopper"]
        hopper_y = np.where(hopper >= 0, con_out[:, hopper, 0], np.nan)
        hopper_z = np.where(hopper >= 0, con_out[:, hopper, 1], np.nan)
        node_fy = np.zeros((n, len(self.rail_names), len(self.bearer_names)))
        node_fz = np.zeros_like(node_fy)
        forces = np.zeros((n, n_dofs))
        for c, con in enumerate(self.assembly.connectors):
            for slot, p in enumerate(con.ports):
                forces[:, 2 * p] += con_out[:, c, 2 * slot]
                forces[:, 2 * p + 1] += con_out[:, c, 2 * slot + 1]
        node_fy, node_fz = per_node(forces, 2 * port), per_node(forces, 2 * port + 1)
        interaction = Interaction(lateral, vertical, lateral_rate, vertical_rate, pin_y, pin_z,
                                  pin_force_y, pin_force_z, deck, hopper_y, hopper_z, torque,
                                  node_fy, node_fz)
        # Sleeper supports (n, rails, supports; NaN where a support is not under a rail):
        # their forces on the rail, the rail's displacement there and the friction state.
        held = index["support"]
        valid = held >= 0
        supports = {name: np.full((n, *held.shape), np.nan) for name in (
            "support_force_lateral", "support_force_vertical", "support_lateral",
            "support_vertical", "support_friction")}
        if valid.any():
            chosen = held[valid]
            ports = sw.con_port[chosen, 0]
            supports["support_force_lateral"][:, valid] = con_out[:, chosen, 0]
            supports["support_force_vertical"][:, valid] = con_out[:, chosen, 1]
            supports["support_lateral"][:, valid] = port_u[:, 2 * ports]
            supports["support_vertical"][:, valid] = port_u[:, 2 * ports + 1]
            states_by_segment = np.array([m.friction[chosen] for m in modes]).reshape(
                len(modes), chosen.size)
            supports["support_friction"][:, valid] = states_by_segment[
                np.asarray(segment, dtype=np.int64)]
        # Stretcher bars (n, bars): the tension (the bar's force on its first rail's node,
        # toward the second) and the stretch (the second node's y minus the first's).
        bars = [c for c, con in enumerate(self.assembly.connectors)
                if con.kind == "stretcher-bar"]
        stretcher_bars = {
            "stretcher_bar_force": con_out[:, bars, 0],
            "stretcher_bar_stretch": (port_u[:, [2 * sw.con_port[c, 1] for c in bars]]
                                      - port_u[:, [2 * sw.con_port[c, 0] for c in bars]])}
        # Stock-rail contacts (n, contacts; the assembly's in the design's order): the gap to
        # the stock rail itself (> 0 open; an obstruction stops it above 0) and the force.
        contacts = [c for c, con in enumerate(self.assembly.connectors)
                    if con.kind == "stock-rail"]
        side = np.array([site.law.side for site in self.design.stock_rail_contacts])
        face = np.array([site.law.face for site in self.design.stock_rail_contacts])
        stock_rails = {
            "stock_rail_gap": side * (face - port_u[:, [2 * sw.con_port[c, 0] for c in contacts]]),
            "stock_rail_force": con_out[:, contacts, 0]}
        # Back drives (n, back drives): the force on the driven node and the stretch.
        links = [c for c, con in enumerate(self.assembly.connectors)
                 if con.kind == "back-drive"]
        ratio = np.array([site.law.ratio for site in self.design.back_drives])
        adjustment = np.array([site.law.adjustment for site in self.design.back_drives])
        back_drives = {
            "back_drive_force": con_out[:, links, 2],
            "back_drive_stretch": (port_u[:, [2 * sw.con_port[c, 1] for c in links]]
                                   - ratio * port_u[:, [2 * sw.con_port[c, 0] for c in links]]
                                   - adjustment)}
        return {"interaction": interaction, "voltage": voltage, "friction_torque": friction,
                "gearhead_torque": gearhead, "load_torque": torque, "supports": supports,
                "stretcher_bar": stretcher_bars, "stock_rail_contact": stock_rails,
                "back_drive": back_drives}

    def node_motion(self, states: NDArray) -> tuple[NDArray, NDArray]:
        """Lateral and vertical displacement [m] of each rail at each bearer (n, rails,
        bearers; NaN where a bearer does not act on a rail) for states (n, N): the modal
        superposition u = Phi q that the compiled ``port_motion`` evaluates, as one matrix
        product over every rail's modal coordinates (no forces needed, so results can
        show the rails' motion without the compiled output pass).  ``states`` may also be
        a :class:`~switchtwin.solve.Trajectory`, whose samples are then projected without
        being made whole.  Both arrays are views of one (n, 2 rails bearers) array."""
        columns, matrix, missing = self._bearer_projection()
        if hasattr(states, "project"):
            both = states.project(columns, matrix)
        else:
            both = np.atleast_2d(states)[:, columns] @ matrix
        both[:, missing] = np.nan
        n, (rails, bearers) = both.shape[0], self._node_index["port"].shape
        half = rails * bearers
        return (both[:, :half].reshape(n, rails, bearers),
                both[:, half:].reshape(n, rails, bearers))

    def _bearer_projection(self) -> tuple[NDArray, NDArray, NDArray]:
        """The rails' modal coordinates (their state indices, Q), the rows of their modal
        shapes at the bearers' ports ((Q, 2 rails bearers): lateral dofs by rail then
        bearer, then vertical; zero where a bearer does not act on a rail) and those
        columns (made once)."""
        if self._bearer_projection_made is None:
            sw, port = self.packed, self._node_index["port"]
            rails, bearers = port.shape
            columns, blocks = [], []
            for r in range(sw.rail_modes.shape[0]):
                count, q0 = int(sw.rail_modes[r, 1]), int(sw.rail_modes[r, 2])
                block = np.zeros((count, 2 * rails * bearers))
                for b in np.flatnonzero(port[r] >= 0):
                    block[:, r * bearers + b] = sw.shape[2 * port[r, b], :count]
                    block[:, (rails + r) * bearers + b] = sw.shape[2 * port[r, b] + 1, :count]
                columns.append(np.arange(q0, q0 + count))
                blocks.append(block)
            missing = np.flatnonzero(np.tile((port < 0).ravel(), 2))
            self._bearer_projection_made = (np.concatenate(columns), np.vstack(blocks), missing)
        return self._bearer_projection_made

    def applied_voltages(self, times: NDArray, x: NDArray, mode: DriveMode) -> NDArray:
        """The applied voltage at each of ``times`` (n,) for states ``x`` (n, N) [V]."""
        n = len(times)
        if self.compiled_controller and self.controller.opened is None:
            return self.outputs(times, x, np.zeros(n, dtype=np.int64), [mode])["voltage"]
        return np.array([self.outputs(np.array([t]), row[None, :], np.zeros(1, dtype=np.int64),
                                      [mode], [self.inputs(float(t), row, mode)])["voltage"][0]
                         for t, row in zip(times, x, strict=True)]).reshape(
                             n, self.layout.n_drives)

    def gearhead_torque(self, x: NDArray) -> NDArray:
        """T_go [N m] per drive for states x (n, N)."""
        states = np.atleast_2d(x)
        n = states.shape[0]
        return self.outputs(np.zeros(n), states, np.zeros(n, dtype=np.int64),
                            [self.initial_mode()])["gearhead_torque"]

    # -- equilibrium --------------------------------------------------------------------------
    def equilibrium(self, cam_angles: NDArray | float = 0.0,
                    mode: DriveMode | None = None,
                    step: float = np.deg2rad(2.0)) -> NDArray:
        """Static equilibrium with the cams held at ``cam_angles`` [rad].

        Rails at rest under self-weight on their decks, pins at their angles,
        gearheads twisted to carry the load torque, currents holding it.
        With unilateral contacts the static problem has several solutions
        (a rail left behind by pins that were teleported away is one), so the
        cams are turned from 0 to their angles in steps of at most ``step``,
        each solve starting from the last: the equilibrium reached by a slow
        turn.
        """
        rest = mode is None and np.all(np.asarray(cam_angles) == 0.0)
        if rest and "_rest_state" in self.__dict__:        # the start of every run
            return self.__dict__["_rest_state"].copy()
        lay = self.layout
        mode = mode or self.static_mode()
        targets = np.broadcast_to(np.asarray(cam_angles, dtype=float), (lay.n_drives,))
        n_steps = max(1, int(np.ceil(np.abs(targets).max() / step)))
        ports = None
        # From the rest at 0 (when the targets are not 0 themselves) to the targets.
        fractions = np.linspace(0.0, 1.0, n_steps + 1)
        if n_steps > 1 or not np.any(targets):
            fractions = fractions[1:]
        for fraction in fractions:
            x, ports = self._static_solve(fraction * targets, ports)
        packed_mode = mode.packed()[0]
        symmetric = (self.assembly.mirror is not None
                     and np.array_equal(targets, targets[self.packed.unit_fold])
                     and np.array_equal(packed_mode, packed_mode[self.mode_fold],
                                        equal_nan=True))
        if symmetric:
            # The equilibrium of a mirror-symmetric switch is symmetric; the root finder's
            # last digits (up to its 1-nm tolerance) are not, and would keep the run off its
            # symmetric half.
            x[self.packed.mirror_dst] = x[self.packed.mirror_src]
        eq.forces(x, self.packed, self.work, self.static_mode().packed()[0])
        load = self.work.torque.copy()
        for d, unit in enumerate(self.assembly.units):
            p = unit.parameters
            s = lay.unit_state[d]
            x[s[MOTOR_ANGLE]] = p.gear_ratio * (x[s[CAM_ANGLE]] + load[d] / p.gearhead_stiffness)
            x[s[CURRENT]] = (load[d] / (p.gear_ratio * p.torque_constant) if mode.powered[d]
                             else 0.0)
        for d, unit in enumerate(self.assembly.units):      # windings at the ambient
            if self.packed.unit_heat[d] >= 0:
                x[self.packed.unit_heat[d]] = unit.parameters.ambient_temperature
        currents = x[lay.unit_state[:, CURRENT]]
        resistance = np.array([u.parameters.circuit_resistance for u in self.assembly.units])
        holding_voltage = np.where(mode.powered, resistance * currents, 0.0)
        initial = self.controller.initial_state(self.sensors(x, mode), holding_voltage)
        if self.compiled_controller:
            # The cascade's states are (position, speed, current) integrators per loop.
            n = lay.n_drives
            x[lay.unit_state[:, 5:].T.ravel()] = np.asarray(initial).reshape(3, n).ravel()
        else:
            x[lay.controller] = initial
        if rest:
            self.__dict__["_rest_state"] = x.copy()
        return x

    def _static_solve(self, cam_angles: NDArray, start_ports: NDArray | None
                      ) -> tuple[NDArray, NDArray]:
        """Rails in static equilibrium with the pins at ``cam_angles``; returns (x, ports)."""
        lay, sw = self.layout, self.packed
        x = np.zeros(lay.size)
        x[lay.unit_state[:, CAM_ANGLE]] = cam_angles
        blocks = []
        for r in range(len(self.rail_names)):
            first, count = sw.rail_modes[r, :2]
            dofs = np.arange(sw.rail_dofs[r, 0], sw.rail_dofs[r, 0] + sw.rail_dofs[r, 1])
            phi = sw.shape[dofs, :count]
            inverse = 1.0 / sw.omega2[first:first + count]
            flexibility = (phi * inverse) @ phi.T
            gravity_u = phi @ (inverse * sw.gravity[first:first + count])
            blocks.append((r, dofs, phi, inverse, np.linalg.inv(flexibility), flexibility,
                           gravity_u, first, count))
        gravity_u = np.zeros(sw.dof_rail.size)
        for r, dofs, _, _, _, _, g_u, _, _ in blocks:
            gravity_u[dofs] = g_u

        def with_ports(ports: NDArray) -> NDArray:
            """The state whose rails hold the port displacements ``ports`` statically:
            F = flex^-1 (u - u_gravity), q = Omega^-2 (Phi_p^T F + Phi^T F_gravity)."""
            trial = x.copy()
            for r, dofs, phi, inverse, flex_inverse, _, g_u, first, count in blocks:
                force = flex_inverse @ (ports[dofs] - g_u)
                trial[lay.rail_q[r]] = inverse * (phi.T @ force + sw.gravity[first:first + count])
            return trial

        static = self.static_mode().packed()[0]

        def residual(ports: NDArray) -> NDArray:
            """u - u_gravity - flex F_contact(u) [mm]: zero at equilibrium."""
            eq.forces(with_ports(ports), sw, self.work, static)
            out = np.empty_like(ports)
            for _, dofs, _, _, _, flexibility, g_u, _, _ in blocks:
                out[dofs] = ports[dofs] - g_u - flexibility @ self.work.port_f[dofs]
            return 1e3 * out

        stiffness = np.empty((sw.dof_rail.size, sw.dof_rail.size))

        def residual_jacobian(ports: NDArray) -> NDArray:
            """d residual / d ports: 1e3 (I - flex dF/du), with dF/du from the connectors'
            own analytic Jacobians (:func:`switchtwin.equations.port_stiffness`)."""
            eq.port_stiffness(with_ports(ports), sw, self.work, static, stiffness)
            out = np.eye(ports.size)
            for _, dofs, _, _, _, flexibility, _, _, _ in blocks:
                out[dofs] -= flexibility @ stiffness[dofs]
            return 1e3 * out

        pins = np.zeros(sw.dof_rail.size)
        for c, con in enumerate(self.assembly.connectors):
            if con.drive >= 0:
                unit = self.assembly.units[con.drive]
                py, pz = _crank(cam_angles[con.drive], unit.cam_lateral_radius,
                                unit.cam_vertical_radius, unit.cam_clearance)[:2]
                pins[2 * con.ports[0]], pins[2 * con.ports[0] + 1] = py, pz
        lifted = pins.copy()
        lifted[1::2] = np.maximum(lifted[1::2], 0.0)
        # Nearest first: the last step's equilibrium, then the rails on their decks under
        # the pins, the pins themselves, and the rails' free sag (from which a root finder
        # can reach another solution of a bounded contact: pins through a hopper's side).
        starts = [] if start_ports is None else [start_ports]
        starts += [lifted, pins, gravity_u]
        # Accepted: 1 nm (a hundredth of the fast path's absolute tolerance on the nodes;
        # with eight bearers on stiff decks the root finder stalls near 0.7 nm), or the
        # round-off of the largest port displacement (the residual is a difference of
        # tens of mm).
        tolerance = 1e-6 + 1e-8 * 1e3 * max(np.abs(start).max() for start in starts)
        best = None
        # Newton on the analytic Jacobian from the nearest start first (a few iterations
        # where the root finders below need tens of residuals); they take over where it
        # does not converge.
        solved = _newton(residual, residual_jacobian, starts[0], tolerance)
        if solved is not None:
            return with_ports(solved), solved
        for k, start in enumerate(starts):
            # MINPACK's difference step is relative (1.5e-8 |u|), absolute only where u is
            # exactly 0: a port that is zero to round-off (a mirror-symmetric lateral port
            # at rest, ~1e-16 m) would get a 1e-24 m step and a zero Jacobian column.
            start = np.where(np.abs(start) < 1e-12, 0.0, start)
            for method in ("hybr", "lm"):
                solution = root(residual, start, method=method, jac=residual_jacobian,
                                options={"xtol": 1e-14})
                error = np.abs(residual(solution.x)).max()
                if best is None or error < best[0]:
                    best = (error, solution.x)
                if error < tolerance:
                    break
            if best[0] < tolerance:
                break
            # The nearest start's solution is kept if it converges to within ten times the
            # tolerance, rather than another solution from farther.
            if k == 0 and best[0] < 10.0 * tolerance:
                tolerance *= 10.0
                break
        if best[0] >= tolerance:
            raise SwitchtwinError(f"no static equilibrium found with the cams at "
                                  f"{np.rad2deg(cam_angles)} deg (residual {best[0]:.2e} mm)")
        return with_ports(best[1]), best[1]

    def with_controller(self, controller: Controller) -> SwitchSystem:
        """The same switch with another controller (its bodies are shared, not rebuilt)."""
        cascade = _cascade_of(controller)
        same_kind = (cascade is not None) == self.compiled_controller and (
            cascade is not None or controller.n_states == self.layout.n_controller)
        clone = object.__new__(SwitchSystem)
        clone.__dict__.update(self.__dict__)
        clone.__dict__.pop("_fast_path", None)
        clone.__dict__.pop("_rest_state", None)
        clone._bearer_projection_made = None          # remade from the clone's own layout
        clone.controller = controller
        if not same_kind or cascade is not None:
            command = None if cascade is None else (
                np.array(cascade.command.steps, dtype=float).reshape(-1, 2),
                cascade.command.duration, cascade.command.initial)
            assembly = _reassemble(self.assembly, cascade, command,
                                   0 if cascade is not None else controller.n_states)
            clone.__init__(self.design, controller, assembly=assembly)
        return clone

    def controller_events(self, duration: float) -> list:
        """Sample events of a sampled controller (none for a continuous one)."""
        from switchtwin.solve import ScheduledEvent

        period = getattr(self.controller, "period", None)
        if period is None:
            return []
        lay = self.layout

        def sample(t: float) -> Callable:
            def apply(mode: DriveMode, x: NDArray) -> tuple[DriveMode, NDArray]:
                x = x.copy()
                x[lay.controller] = self.controller.sample(t, x[lay.controller],
                                                           self.sensors(x, mode))
                return mode, x
            return apply

        times = np.arange(period, duration, period)
        return [ScheduledEvent(float(t), sample(float(t)), "controller sample") for t in times]


def _reassemble(assembly: Assembly, cascade: CascadedPI | None, command, n_external: int
                ) -> Assembly:
    """``assembly`` with another controller: the bodies are kept (no new eigensolution)."""
    clone = object.__new__(Assembly)
    clone.__dict__.update(assembly.__dict__)
    clone.cascade_gains = None if cascade is None else cascade.gains
    clone.command = command
    clone.n_external = n_external
    clone.unit_size = 8 if cascade is not None else 5
    clone._layout()
    clone.mirror = clone._find_mirror()
    clone.packed = clone._pack()
    return clone


def _crank(theta, lateral, vertical, clearance):
    from switchtwin.parts.cam import crank

    return crank(float(theta), float(lateral), float(vertical), float(clearance))


def _newton(residual: Callable[[NDArray], NDArray], jacobian: Callable[[NDArray], NDArray],
            start: NDArray, tolerance: float, iterations: int = 40,
            longest: float = 5e-3) -> NDArray | None:
    """Newton's method with step halving on the max-norm of ``residual``: the root
    (max |residual| < ``tolerance``), or None if it does not get there.  No port moves
    more than ``longest`` [m] in one iteration: a unilateral contact has other roots
    (a rail fallen off its pins), and the root wanted is the one nearest the start
    (the last step of a slow turn), not wherever a long step lands: a root farther than
    ten such steps from the start is refused (the root finders then try).  Where no
    step lowers the residual any more (round-off: the residual is a difference of tens
    of mm), a point within ten times the tolerance is accepted, as for the root
    finders' nearest start."""
    x = np.array(start, dtype=float)
    r = residual(x)
    norm = np.abs(r).max()
    for _ in range(iterations):
        if norm < tolerance:
            return x
        try:
            step = np.linalg.solve(jacobian(x), -r)
        except np.linalg.LinAlgError:
            return None
        step *= min(1.0, longest / max(np.abs(step).max(), 1e-300))
        for _ in range(12):
            trial = x + step
            r_trial = residual(trial)
            norm_trial = np.abs(r_trial).max()
            if norm_trial < norm:
                break
            step *= 0.5
        else:                                   # stalled at round-off, or not converging
            return _near(x, start, longest) if norm < 10.0 * tolerance else None
        x, r, norm = trial, r_trial, norm_trial
    return _near(x, start, longest) if norm < tolerance else None


def _near(x: NDArray, start: NDArray, longest: float) -> NDArray | None:
    """``x`` if no port is more than ten Newton steps of ``longest`` [m] from ``start``."""
    return x if np.abs(x - start).max() <= 10.0 * longest else None
