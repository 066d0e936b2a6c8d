"""The assembled switch: two modal FE rails, hoppers, decks, cams and drives.

One state vector with a named layout (:class:`StateLayout`), one right-hand
side.  Parts and their laws come from the design; the controller that sets
the motor voltages is plugged in (an open-loop voltage profile, a feedback
function, or a controller with its own states).

Forces on rail ``s`` (A or B) at bearer ``b`` (all in y and z, on the node):

- the pin of cam ``B{b}M{s}``: the design's contact law, never tensile;
- the deck: unilateral, z >= 0;
- the hopper: a stiff spring-damper to the other rail's node at ``b``.

Each cam's load torque is ``T_L = f_pin . dp/dtheta``.  The discrete mode
(which drives are powered, whose brakes are on) changes only at events.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import root

from switchtwin.actuation import cam
from switchtwin.actuation.drive import (
    CAM_ANGLE,
    CAM_SPEED,
    CURRENT,
    DRIVE_STATES,
    MOTOR_ANGLE,
    MOTOR_SPEED,
    DriveArrays,
    drive_derivatives,
    friction_torque,
    gearhead_torque,
)
from switchtwin.design import Design
from switchtwin.errors import SwitchtwinError
from switchtwin.rail.modal import ModalRail
from switchtwin.sensors import Sensors

RAILS = ("A", "B")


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
    parameter: str          # "resistance" or "torque_constant"
    start: float
    factor: float
    duration: float

    def multiplier(self, t: float) -> float:
        progress = 1.0 if self.duration <= 0.0 else np.clip((t - self.start) / self.duration,
                                                           0.0, 1.0)
        return 1.0 + (self.factor - 1.0) * float(progress)


@dataclass(frozen=True)
class DriveMode:
    """The discrete state of the drives (arrays per drive).

    powered: the motor has power (else: open circuit, current 0);
    brake_engaged: its holding brake acts (only when unpowered);
    jammed: its cam is locked at its angle;
    frozen_angle: the reading its cam-angle sensor is stuck at [rad] (NaN: working);
    drifts: parameter drifts under way.
    """

    powered: NDArray
    brake_engaged: NDArray
    jammed: NDArray
    frozen_angle: NDArray
    drifts: tuple[Drift, ...] = ()


@dataclass(frozen=True)
class StateLayout:
    """Where each part's states sit in the state vector."""

    n_modes: int
    n_bearers: int
    n_controller: int

    @property
    def n_drives(self) -> int:
        return 2 * self.n_bearers

    def modal(self, rail: int) -> slice:
        """Modal coordinates q of rail 0 (A) or 1 (B)."""
        start = 2 * rail * self.n_modes
        return slice(start, start + self.n_modes)

    def modal_rate(self, rail: int) -> slice:
        """Modal velocities q' of rail 0 (A) or 1 (B)."""
        start = (2 * rail + 1) * self.n_modes
        return slice(start, start + self.n_modes)

    @property
    def drives(self) -> slice:
        start = 4 * self.n_modes
        return slice(start, start + 5 * self.n_drives)

    @property
    def controller(self) -> slice:
        start = self.drives.stop
        return slice(start, start + self.n_controller)

    @property
    def size(self) -> int:
        return self.controller.stop

    def names(self, drive_names: tuple[str, ...]) -> list[str]:
        """A name for every state, in order."""
        names = []
        for rail in RAILS:
            names += [f"rail{rail}.q{k}" for k in range(self.n_modes)]
            names += [f"rail{rail}.q{k}_rate" for k in range(self.n_modes)]
        for drive in drive_names:
            names += [f"{drive}.{state}" for state in DRIVE_STATES]
        names += [f"controller.{k}" for k in range(self.n_controller)]
        return names


@dataclass(frozen=True)
class Interaction:
    """Kinematics and forces at the bearers; arrays may carry leading time axes.

    Shapes: per drive (..., n_drives); per rail and bearer (..., 2, n_bearers).
    Forces in N, torques in N m, lengths in m.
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


class SwitchSystem:
    """The mechanical switch with a plugged-in controller.

    Drive ``d`` belongs to bearer ``d // 2`` and acts on rail ``d % 2``
    (M1 on rail A, M2 on rail B).
    """

    def __init__(self, design: Design, controller: Controller,
                 rail_basis: str | None = None) -> None:
        self.design = design
        self.controller = controller
        fe_rail = design.rail.build()
        self.fe_rail = fe_rail
        damping = fe_rail.rayleigh_damping(design.rail.damping.ratio_first_lateral,
                                           design.rail.damping.ratio_first_vertical)
        self.bearer_nodes = [fe_rail.node_at(b.position) for b in design.bearers]
        basis = rail_basis or design.model.rail_basis
        if basis == "full":
            self.rail = ModalRail.full(fe_rail, self.bearer_nodes, damping)
        else:
            self.rail = ModalRail.reduced(fe_rail, self.bearer_nodes, damping,
                                          design.model.low_modes)
        self.rail_basis = basis
        n_bearers = len(design.bearers)
        self.layout = StateLayout(self.rail.n_modes, n_bearers, controller.n_states)
        self.drive_names = design.drive_names
        self.drives = DriveArrays.stack([design.drive] * self.layout.n_drives)
        self.cam_radius = np.repeat([b.cam_radius for b in design.bearers], 2)
        self.cam_clearance = design.cam_clearance
        self.drive_bearer = np.repeat(np.arange(n_bearers), 2)
        self.drive_rail = np.tile([0, 1], n_bearers)
        self._stiffness = self.rail.omega**2
        self._damping = 2.0 * self.rail.damping_ratio * self.rail.omega

    # -- layout helpers -------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self.layout.size

    def drive_states(self, x: NDArray) -> NDArray:
        """Drive states reshaped to (..., n_drives, 5)."""
        return x[..., self.layout.drives].reshape(*x.shape[:-1], self.layout.n_drives, 5)

    def sensors(self, x: NDArray, mode: DriveMode | None = None) -> Sensors:
        """Sensor readings.  An unpowered drive's current reads exactly 0 (open circuit);
        a frozen cam-angle sensor reads the value it froze at."""
        states = self.drive_states(x)
        current, cam_angle = states[..., CURRENT], states[..., CAM_ANGLE]
        if mode is not None:
            current = np.where(mode.powered, current, 0.0)
            cam_angle = np.where(np.isnan(mode.frozen_angle), cam_angle, mode.frozen_angle)
        return Sensors(current, states[..., MOTOR_ANGLE], states[..., MOTOR_SPEED], cam_angle,
                       states[..., CAM_SPEED], None if mode is None else mode.powered)

    def drive_parameters(self, t: float, mode: DriveMode) -> DriveArrays:
        """Drive parameters at time ``t``, with any drifts applied."""
        if not mode.drifts:
            return self.drives
        changed = {"resistance": self.drives.resistance.copy(),
                   "torque_constant": self.drives.torque_constant.copy()}
        for drift in mode.drifts:
            changed[drift.parameter][drift.drive] *= drift.multiplier(t)
        return replace(self.drives, **changed)

    def initial_mode(self) -> DriveMode:
        n = self.layout.n_drives
        return DriveMode(np.ones(n, dtype=bool), np.zeros(n, dtype=bool),
                         np.zeros(n, dtype=bool), np.full(n, np.nan))

    # -- physics --------------------------------------------------------------------
    def interaction(self, x: NDArray) -> Interaction:
        """All bearer kinematics and forces for state(s) ``x``."""
        lay, rail = self.layout, self.rail
        q = np.stack([x[..., lay.modal(r)] for r in (0, 1)], axis=-2)        # (..., 2, n)
        q_rate = np.stack([x[..., lay.modal_rate(r)] for r in (0, 1)], axis=-2)
        lateral = q @ rail.lateral_shapes.T                                   # (..., 2, nb)
        vertical = q @ rail.vertical_shapes.T
        lateral_rate = q_rate @ rail.lateral_shapes.T
        vertical_rate = q_rate @ rail.vertical_shapes.T

        states = self.drive_states(x)
        theta, omega = states[..., CAM_ANGLE], states[..., CAM_SPEED]
        pin_y, pin_z = cam.pin_position(theta, self.cam_radius, self.cam_clearance)
        jac_y, jac_z = cam.pin_jacobian(theta, self.cam_radius)
        node_y = lateral[..., self.drive_rail, self.drive_bearer]             # (..., nd)
        node_z = vertical[..., self.drive_rail, self.drive_bearer]
        node_vy = lateral_rate[..., self.drive_rail, self.drive_bearer]
        node_vz = vertical_rate[..., self.drive_rail, self.drive_bearer]
        pin_fy, pin_fz = self.design.contact.force(pin_y - node_y, pin_z - node_z,
                                                   jac_y * omega - node_vy,
                                                   jac_z * omega - node_vz)
        load_torque = cam.load_torque(pin_fy, pin_fz, theta, self.cam_radius)

        deck = self.design.deck.force(vertical, vertical_rate)                # (..., 2, nb)
        hopper_y = self.design.hopper.force_on_a(lateral[..., 1, :] - lateral[..., 0, :],
                                                 lateral_rate[..., 1, :] - lateral_rate[..., 0, :])
        hopper_z = self.design.hopper.force_on_a(vertical[..., 1, :] - vertical[..., 0, :],
                                                 vertical_rate[..., 1, :]
                                                 - vertical_rate[..., 0, :])
        sign = np.array([1.0, -1.0])[:, None]
        force_y = sign * hopper_y[..., None, :]
        force_z = deck + sign * hopper_z[..., None, :]
        pins_y = pin_fy.reshape(*pin_fy.shape[:-1], lay.n_bearers, 2)
        pins_z = pin_fz.reshape(*pin_fz.shape[:-1], lay.n_bearers, 2)
        force_y = force_y + np.swapaxes(pins_y, -1, -2)
        force_z = force_z + np.swapaxes(pins_z, -1, -2)
        return Interaction(lateral, vertical, lateral_rate, vertical_rate, pin_y, pin_z,
                           pin_fy, pin_fz, deck, hopper_y, hopper_z, load_torque,
                           force_y, force_z)

    def applied_voltage(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """The controller's voltage, limited to the supply; 0 on unpowered drives [V]."""
        sensors = self.sensors(x, mode)
        demand = self.controller.voltage(t, x[..., self.layout.controller], sensors)
        limit = self.drives.supply_voltage
        return np.where(mode.powered, np.clip(demand, -limit, limit), 0.0)

    def applied_voltages(self, times: NDArray, x: NDArray, mode: DriveMode) -> NDArray:
        """:meth:`applied_voltage` at each of ``times`` (n,) for states ``x`` (n, N) [V]:
        one vectorised call where the controller allows it."""
        if getattr(self.controller, "time_vectorised", False):
            return self.applied_voltage(np.asarray(times, dtype=float)[:, None], x, mode)
        return np.array([self.applied_voltage(float(t), row, mode) for t, row in zip(
            times, x, strict=True)]).reshape(len(times), self.layout.n_drives)

    def rhs(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """dx/dt of the whole switch; ``x`` may carry leading batch axes."""
        lay, rail = self.layout, self.rail
        contact = self.interaction(x)
        derivative = np.empty_like(x)
        for r in (0, 1):
            q, q_rate = x[..., lay.modal(r)], x[..., lay.modal_rate(r)]
            modal_force = (contact.node_force_lateral[..., r, :] @ rail.lateral_shapes
                           + contact.node_force_vertical[..., r, :] @ rail.vertical_shapes
                           + rail.gravity_load)
            derivative[..., lay.modal(r)] = q_rate
            derivative[..., lay.modal_rate(r)] = (modal_force - self._stiffness * q
                                                  - self._damping * q_rate)
        voltage = self.applied_voltage(t, x, mode)
        states = self.drive_states(x)
        drive_rates = drive_derivatives(states, voltage, contact.load_torque, mode.powered,
                                        mode.brake_engaged, self.drive_parameters(t, mode))
        if mode.jammed.any():                      # a jammed cam is locked where it is
            drive_rates[..., mode.jammed, CAM_ANGLE] = 0.0
            drive_rates[..., mode.jammed, CAM_SPEED] = 0.0
        derivative[..., lay.drives] = drive_rates.reshape(*x.shape[:-1], -1)
        if lay.n_controller:
            derivative[..., lay.controller] = self.controller.derivative(
                t, x[..., lay.controller], self.sensors(x, mode), voltage)
        return derivative

    def jacobian(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """d(rhs)/dx by forward differences, all columns in one batched evaluation."""
        step = 1.5e-8 * np.maximum(np.abs(x), self.absolute_tolerance(1e3))
        batch = np.repeat(x[None, :], x.size + 1, axis=0)
        batch[np.arange(1, x.size + 1), np.arange(x.size)] += step
        values = self.rhs(t, batch, mode)
        return ((values[1:] - values[0]) / step[:, None]).T

    def absolute_tolerance(self, scale: float = 1.0) -> NDArray:
        """Per-state absolute tolerances, times ``scale``: 10 nm and 1 um/s at the
        bearer nodes (through the modal shapes), 1 uA, 1 urad at the cam (n urad at
        the motor), 1e-4 rad/s, 1e-6 on controller states."""
        lay = self.layout
        atol = np.empty(lay.size)
        shape_size = np.maximum(np.abs(np.vstack([self.rail.lateral_shapes,
                                                  self.rail.vertical_shapes])).max(axis=0),
                                1e-12)
        for r in (0, 1):
            atol[lay.modal(r)] = 1e-8 / shape_size
            atol[lay.modal_rate(r)] = 1e-6 / shape_size
        drive_tolerance = np.array([1e-6, 1e-6 * self.drives.gear_ratio[0], 1e-4, 1e-6, 1e-4])
        atol[lay.drives] = np.tile(drive_tolerance, lay.n_drives)
        atol[lay.controller] = 1e-6
        return atol * scale

    # -- equilibrium ----------------------------------------------------------------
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
        mode = mode or self.initial_mode()
        targets = np.broadcast_to(np.asarray(cam_angles, dtype=float), (lay.n_drives,))
        n_steps = max(1, int(np.ceil(np.abs(targets).max() / step)))
        ports = None
        for fraction in np.linspace(0.0, 1.0, n_steps + 1)[1 if n_steps > 1 else 0:]:
            x, ports = self._static_solve(fraction * targets, ports)
        states = self.drive_states(x).copy()
        load = self.interaction(x).load_torque
        states[:, MOTOR_ANGLE] = self.drives.gear_ratio * (
            states[:, CAM_ANGLE] + load / self.drives.gearhead_stiffness)
        states[:, CURRENT] = np.where(mode.powered, load / (self.drives.gear_ratio
                                                           * self.drives.torque_constant), 0.0)
        x[lay.drives] = states.ravel()
        holding_voltage = np.where(mode.powered, self.drives.resistance * states[:, CURRENT], 0.0)
        x[lay.controller] = self.controller.initial_state(self.sensors(x, mode), holding_voltage)
        if rest:
            self.__dict__["_rest_state"] = x.copy()
        return x

    def _static_solve(self, cam_angles: NDArray, start_ports: NDArray | None
                      ) -> tuple[NDArray, NDArray]:
        """Rails in static equilibrium with the pins at ``cam_angles``; returns (x, ports)."""
        lay, rail = self.layout, self.rail
        x = np.zeros(lay.size)
        states = np.zeros((lay.n_drives, 5))
        states[:, CAM_ANGLE] = cam_angles
        x[lay.drives] = states.ravel()
        n_b = lay.n_bearers
        inverse = 1.0 / self._stiffness
        flex_y, flex_z = rail.port_flexibility()
        gravity_q = inverse * rail.gravity_load
        gravity_y = rail.lateral_shapes @ gravity_q
        gravity_z = rail.vertical_shapes @ gravity_q

        def modal(ports: NDArray) -> NDArray:
            """Static modal coordinates (2, n) whose port displacements are ``ports``.

            The port forces that hold the ports there, F = flex^-1 (u - u_gravity),
            give q = Omega^-2 (Phi_p^T F + Phi^T F_gravity).
            """
            lateral = ports[:2 * n_b].reshape(2, n_b)
            vertical = ports[2 * n_b:].reshape(2, n_b)
            forces_y = np.linalg.solve(flex_y, (lateral - gravity_y).T).T
            forces_z = np.linalg.solve(flex_z, (vertical - gravity_z).T).T
            return inverse * (forces_y @ rail.lateral_shapes + forces_z @ rail.vertical_shapes
                              + rail.gravity_load)

        def with_ports(ports: NDArray) -> NDArray:
            trial = x.copy()
            q = modal(ports)
            for r in (0, 1):
                trial[lay.modal(r)] = q[r]
            return trial

        def residual(ports: NDArray) -> NDArray:
            """u - u_gravity - flex F_contact(u) [mm]: zero at equilibrium."""
            contact = self.interaction(with_ports(ports))
            lateral = ports[:2 * n_b].reshape(2, n_b)
            vertical = ports[2 * n_b:].reshape(2, n_b)
            return 1e3 * np.concatenate([
                (lateral - gravity_y - contact.node_force_lateral @ flex_y.T).ravel(),
                (vertical - gravity_z - contact.node_force_vertical @ flex_z.T).ravel()])

        pins = self.interaction(x)
        pin_y = pins.pin_lateral.reshape(n_b, 2).T
        pin_z = pins.pin_vertical.reshape(n_b, 2).T
        starts = [] if start_ports is None else [start_ports]
        starts += [np.concatenate([np.tile(gravity_y, 2), np.tile(gravity_z, 2)]),
                  np.concatenate([pin_y.ravel(), pin_z.ravel()]),
                  np.concatenate([pin_y.ravel(), np.maximum(pin_z, 0.0).ravel()])]
        best = None
        for start in starts:
            for method in ("hybr", "lm"):
                solution = root(residual, start, method=method, options={"xtol": 1e-14})
                error = np.abs(residual(solution.x)).max()
                if best is None or error < best[0]:
                    best = (error, solution.x)
                if error < 1e-7:
                    break
            if best[0] < 1e-7:
                break
        if best[0] >= 1e-7:
            raise SwitchtwinError(f"no static equilibrium found with the cams at "
                                  f"{np.rad2deg(cam_angles)} deg (residual {best[0]:.2e} mm)")
        return with_ports(best[1]), best[1]

    def with_controller(self, controller: Controller) -> SwitchSystem:
        """The same switch with another controller (parts are shared, not rebuilt)."""
        clone = object.__new__(SwitchSystem)
        clone.__dict__.update(self.__dict__)
        clone.__dict__.pop("_fast_path", None)        # packed for the old controller
        clone.__dict__.pop("_rest_state", None)       # holds the old controller's states
        clone.controller = controller
        clone.layout = replace(self.layout, n_controller=controller.n_states)
        return clone

    # -- energy ---------------------------------------------------------------------
    def gearhead_torque(self, x: NDArray) -> NDArray:
        """T_go [N m] per drive for state(s) x."""
        return gearhead_torque(self.drive_states(x), self.drives)

    def friction_torque(self, x: NDArray, mode: DriveMode) -> NDArray:
        """Coulomb gearhead friction plus brake [N m] at each motor shaft."""
        states = self.drive_states(x)
        return friction_torque(states[..., MOTOR_SPEED], mode.powered, mode.brake_engaged,
                               self.drives)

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
