"""Step a switch forward from its present state, with inputs held over each step.

For co-simulation (an FMU, a controller outside the twin): a :class:`Stepper`
holds the switch's state, time and discrete mode, and :meth:`Stepper.step`
advances the fast path's W-method from where it is by the host's step, with
the inputs the host set held over the step; nothing restarts from equilibrium.

Inputs per drive (``inputs="commands"``): the cam-angle command [rad] (the
twin's own cascade runs inside), each new value joined to the last by a ramp
over the step, whose slope is the command rate the speed feedforward takes,
and a power-enable flag; or
(``inputs="voltages"``) the motor voltage [V] (the cascade is bypassed: the
host's controller closes the loop), and the same enable flag.  A drive whose
power is disabled is an open circuit (its current drops to 0), as a power-loss
fault makes it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from switchtwin import equations as eq
from switchtwin.control.cascade import CascadedPI
from switchtwin.control.command import SigmoidCommand
from switchtwin.design import Design
from switchtwin.errors import InputError, SwitchtwinError, require_positive
from switchtwin.events import StateEvents, cut
from switchtwin.fast import FastPath, FastSettings, guard_arrays, wmethod
from switchtwin.parts.drive import CAM_ANGLE, CAM_SPEED, CURRENT
from switchtwin.system import DriveMode, SwitchSystem
from switchtwin.threads import limited

#: What a host may drive the switch with.
INPUT_KINDS = ("commands", "voltages")
#: The least change of a host's command that is a new request [rad] (its own input's
#: interpolation moves a held value by round-off).
REQUEST_CHANGE = 1e-6


@dataclass(frozen=True)
class StepperState:
    """A saved state of a :class:`Stepper` (time [s], state vector, mode, inputs, last
    step [s], pending trips: (drive, guard) -> deadline [s]; the limit switches' and the
    supervision's cuts that a command may undo; the host's last request and a
    contactor's direction)."""

    time: float
    state: NDArray
    mode: DriveMode
    inputs: NDArray
    step: float
    deadlines: dict[tuple[int, int], float] = field(default_factory=dict)
    cuts: tuple = ()
    request: NDArray | None = None
    direction: NDArray | None = None


class Stepper:
    """A switch advanced step by step by a host (see the module docstring).

    ``controller``: the design's controller whose gains the cascade uses (``inputs =
    "commands"``).  ``settings``: the fast path's error control (ROS2 is used whatever
    the drives' state, as a host may cut power at any step).  Building it runs with the
    BLAS / OpenMP pools limited (:mod:`switchtwin.threads`); a host that steps it holds
    the limit around its own loop (``with switchtwin.threads.limited(): ...``), as the FMU
    does, since taking it at every step would cost a tenth of a 1-ms step.
    """

    @limited()
    def __init__(self, design: Design, inputs: str = "commands", controller: str | None = None,
                 settings: FastSettings | None = None) -> None:
        if inputs not in INPUT_KINDS:
            raise InputError("inputs", inputs, f"one of {list(INPUT_KINDS)}")
        self.design = design
        self.input_kind = inputs
        chosen = design.controller(controller)
        cascade = CascadedPI(chosen.gains, SigmoidCommand((), chosen.command_duration, 0.0),
                             len(design.drives), design.drive.supply_voltage)
        self.system = SwitchSystem(design, cascade)
        #: A direct-on-line contactor: fed the supply in the host's requested direction.
        self._contactor = chosen.gains.direct_on_line
        self.path = FastPath(self.system)
        self.settings = settings or FastSettings(method="ros2")
        self.drive_names = self.system.drive_names
        self.reset()

    @property
    def contactor(self) -> bool:
        """Whether the drives run on a direct-on-line contactor: a command is then a
        request for an end position (the supply switched the way it lies), not an angle
        to follow."""
        return self._contactor

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the static equilibrium at rest, t = 0, every drive powered, commands 0."""
        self.time = 0.0
        self.state = self.system.equilibrium()
        self.mode = self.system.initial_mode(self.state)
        self.inputs = self.system.inputs(0.0).copy()
        if self.input_kind == "commands":
            self.inputs[:, eq.IN_COMMAND] = 0.0
        else:
            self.inputs[:, eq.IN_VOLTAGE] = 0.0
        self._step = 1e-4
        self._pending = None
        #: The last end position the host asked each drive for [rad], and a direct-on-line
        #: contactor's direction, latched from the host's last change of it.
        self._request = self.inputs[:, eq.IN_COMMAND].copy() if self.input_kind == "commands" \
            else np.zeros(len(self.drive_names))
        self._direction = np.zeros(len(self.drive_names))
        #: The drives the host disabled (set_enabled gives these, and only these, back).
        self._disabled = np.zeros(len(self.drive_names), dtype=bool)
        self.events = StateEvents(self.system)
        self._tolerances = self.path.tolerances(self.settings)

    def _command_at(self, t: float) -> NDArray:
        """The command the drives follow at ``t`` [s] (the present ramp)."""
        return (self.inputs[:, eq.IN_COMMAND]
                + self.inputs[:, eq.IN_COMMAND_RATE] * (t - self.inputs[:, eq.IN_COMMAND_TIME]))

    def save(self) -> StepperState:
        """The present state, to :meth:`restore` later."""
        events = self.events
        return StepperState(self.time, self.state.copy(), self.mode, self.inputs.copy(),
                            self._step, dict(events.deadlines),
                            (dict(events.limited), set(events.returning),
                             set(events.supervised)),
                            self._request.copy(), self._direction.copy())

    def restore(self, saved: StepperState) -> None:
        self.time, self.state = saved.time, saved.state.copy()
        self.mode, self.inputs, self._step = saved.mode, saved.inputs.copy(), saved.step
        self.events.deadlines = dict(saved.deadlines)
        if saved.cuts:
            limited, returning, supervised = saved.cuts
            self.events.limited, self.events.returning = dict(limited), set(returning)
            self.events.supervised = set(supervised)
        if saved.request is not None:
            self._request, self._direction = saved.request.copy(), saved.direction.copy()

    # -- inputs --------------------------------------------------------------------------
    def set_commands(self, angles: NDArray, at: float | None = None) -> None:
        """Each drive's cam-angle command [rad] (``inputs="commands"``) for the time ``at``
        [s] (default: the end of the next step, when :meth:`step` is told it): the command
        ramps to it from the last one."""
        if self.input_kind != "commands":
            raise InputError("inputs", "commands", 'set with inputs="commands"')
        self._pending = (self._per_drive(angles, "commands"), at)

    def set_voltages(self, voltages: NDArray) -> None:
        """Each drive's motor voltage [V] (``inputs="voltages"``), limited to the supply."""
        if self.input_kind != "voltages":
            raise InputError("inputs", "voltages", 'set with inputs="voltages"')
        self.inputs[:, eq.IN_VOLTAGE] = self._per_drive(voltages, "voltages")

    def set_enabled(self, enabled: NDArray) -> None:
        """Which drives have power; a drive losing it becomes an open circuit.  Enabling
        gives power back to a drive the host disabled, not to one the drive's own
        protection cut (its end-of-stroke contact, a trip, the supervision: a command
        closes those again, as :meth:`step` says)."""
        flags = self._per_drive(enabled, "enabled").astype(bool)
        lost = self.mode.powered & ~flags
        if lost.any():
            self.mode, self.state = cut(self.system, self.mode, self.state,
                                        np.flatnonzero(lost))
        self._disabled |= lost
        back = flags & self._disabled & ~self.mode.powered
        self._disabled &= ~flags
        if back.any():
            self.mode = dataclasses.replace(
                self.mode, powered=self.mode.powered | back,
                brake_engaged=np.where(back, False, self.mode.brake_engaged),
                stuck=np.where(back, False, self.mode.stuck),
                terminal=np.where(back, 0, self.mode.terminal))

    def _per_drive(self, values: NDArray, name: str) -> NDArray:
        values = np.asarray(values, dtype=float).ravel()
        if values.size != len(self.drive_names) or not np.all(np.isfinite(values)):
            raise InputError(name, values.tolist(),
                             f"{len(self.drive_names)} finite values, one per drive "
                             f"({', '.join(self.drive_names)})")
        return values

    # -- stepping ------------------------------------------------------------------------
    def step(self, duration: float) -> None:
        """Advance by ``duration`` [s] with the present inputs held."""
        duration = require_positive("step", duration, "s")
        changed = np.zeros(len(self.drive_names), dtype=bool)
        if self._pending is not None:
            target, at = self._pending
            at = self.time + duration if at is None else at
            start = self._command_at(self.time)
            span = max(at - self.time, 1e-12)
            self.inputs[:, eq.IN_COMMAND] = start
            self.inputs[:, eq.IN_COMMAND_TIME] = self.time
            self.inputs[:, eq.IN_COMMAND_RATE] = (target - start) / span
            self._pending = None
            # (a host's interpolated input wanders by round-off: 1 urad is no new request)
            changed = np.abs(target - self._request) > REQUEST_CHANGE
            self._direction = np.where(changed, np.sign(target - self._request),
                                       self._direction)
            self._request = target.copy()
        # A limit switch opens the direction of travel only: a command (or a voltage) that
        # drives a cut drive back inside its travel closes it again.  A contactor's
        # direction is the host's last change of request (a point machine runs on to its
        # end-of-stroke contact, not to the angle asked); a cascade's, towards its command.
        angles = self.state[self.system.layout.unit_state[:, CAM_ANGLE]]
        if self.input_kind == "voltages":
            towards = np.sign(np.nan_to_num(self.inputs[:, eq.IN_VOLTAGE]))
        elif self._contactor:
            towards = self._direction
        else:
            towards = np.sign(self._command_at(self.time + duration) - angles)
        self.mode, self.state, _ = self.events.rearm_towards(
            self.time, self.mode, self.state, towards, supervision=bool(changed.any()))
        if changed.any():                  # a new request: a throw (locks, supervision)
            self.mode, _ = self.events.new_command(self.time, self.mode)
        if self._contactor and self.input_kind == "commands":
            self.inputs[:, eq.IN_VOLTAGE] = self._direction * self.design.drive.supply_voltage
        atol, rtol = self._tolerances
        table, gamma, order = wmethod.W_METHODS[self.settings.method
                                                if self.settings.method != "auto" else "ros2"]
        keep, filtered, max_step, forcing, safety = self.settings.for_method(
            self.settings.method if self.settings.method != "auto" else "ros2")
        stats = np.zeros(wmethod.LIMITED_)
        state = np.array(self.state, dtype=float)
        t, end = self.time, self.time + duration
        arrays = guard_arrays(self.system)
        step = min(self._step, duration)
        while True:
            self.mode, state, _ = self.events.at_segment_start(t, self.mode, state)
            target = min(end, max(self.events.next_stop(t), t + 1e-12))
            packed, drifts = self.system.packed_mode(self.mode)
            count, step = wmethod.integrate_segment(
                t, target, state, step, np.zeros(0), np.zeros((0, state.size)),
                np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, state.size)),
                np.zeros((0, state.size)), np.zeros(3, dtype=np.int64), 0, rtol,
                atol, max_step, keep, self.settings.max_steps, self.path.packed, packed,
                drifts, self.inputs, self.path.work, self.path.factors, stats, False,
                np.zeros(0), table, gamma, 1.0 / order, safety, filtered, forcing, *arrays,
                self.settings.transition_step)
            if count < 0 or not np.all(np.isfinite(state)):
                raise SwitchtwinError(f"the fast path failed in [{self.time:g}, "
                                      f"{self.time + duration:g}] s")
            found = arrays[3]
            if found[1] >= 0:
                t = float(found[2])
                self.mode, state, _ = self.events.handle(int(found[0]), int(found[1]), t,
                                                         self.mode, state)
                continue
            t = target
            if t >= end - 1e-12 * max(1.0, abs(end)):
                break
        self.state, self.time, self._step = state, end, step

    # -- outputs -------------------------------------------------------------------------
    def outputs(self) -> dict[str, NDArray]:
        """What the switch shows now (SI): per drive ``cam_angle``, ``cam_speed``,
        ``current``, ``voltage``, ``pin_force_lateral``, ``pin_force_vertical``; per rail
        and bearer ``lateral``, ``vertical`` (NaN where a bearer is not on a rail)."""
        x = self.state[None, :]
        out = self.system.outputs(np.array([self.time]), x, np.zeros(1, dtype=np.int64),
                                  [self.mode], [self.inputs])
        contact = out["interaction"]
        lay = self.system.layout
        current = np.where(self.mode.powered, self.state[lay.unit_state[:, CURRENT]], 0.0)
        return {"cam_angle": self.state[lay.unit_state[:, CAM_ANGLE]],
                "cam_speed": self.state[lay.unit_state[:, CAM_SPEED]],
                "current": current, "voltage": out["voltage"][0],
                "pin_force_lateral": contact.pin_force_lateral[0],
                "pin_force_vertical": contact.pin_force_vertical[0],
                "lateral": contact.node_lateral[0], "vertical": contact.node_vertical[0]}

    def throw_complete(self, target: float = np.pi) -> bool:
        """Whether every powered drive's cam is within 2 % of the step of ``target`` [rad]
        and the first bearer's rail within 1 mm of its cam throw (or back at 0)."""
        values = self.outputs()
        angles = values["cam_angle"][self.mode.powered]
        if angles.size == 0 or np.any(np.abs(angles - target) > 0.02 * np.pi):
            return False
        first = self.design.bearers[0]
        lateral = values["lateral"][0, 0]
        expected = 2 * first.cam_radius * (1 - np.cos(target)) / 2
        return bool(abs(lateral - expected) <= 1e-3)
