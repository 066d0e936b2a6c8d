"""Faults as events, kept apart from the component equations.

A fault names what fails and when; applied, it maps the drives' discrete
mode and the state at that instant.  The component equations only read the
mode (for example, an unpowered drive's current derivative is zero).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from switchtwin.parts.drive import CAM_ANGLE, CAM_SPEED
from switchtwin.errors import InputError, require_nonnegative, require_positive
from switchtwin.events import cut
from switchtwin.parts.drive import TERMINALS
from switchtwin.solve import ScheduledEvent
from switchtwin.system import Drift, DriveMode, SwitchSystem

#: Parameters that a drift fault may change.
DRIFTING_PARAMETERS = ("resistance", "torque_constant")


def _drive_indices(system: SwitchSystem, drives: tuple[str, ...]) -> NDArray:
    unknown = [d for d in drives if d not in system.drive_names]
    if unknown:
        raise InputError("fault.drives", unknown[0], f"one of {list(system.drive_names)}")
    return np.array([system.drive_names.index(d) for d in drives])


def _drive_block(system: SwitchSystem, x: NDArray) -> NDArray:
    return x[system.layout.unit_state[:, :5]]


def _with_drive_state(system: SwitchSystem, x: NDArray, indices: NDArray, state: int,
                      value: float) -> NDArray:
    """A copy of ``x`` with drive state ``state`` of the ``indices`` drives set to ``value``."""
    x = x.copy()
    x[system.layout.unit_state[indices, state]] = value
    return x


@dataclass(frozen=True)
class PowerLoss:
    """Drives (by name, e.g. "B1M1") lose power at ``time`` [s].

    Their terminals are left in the ``terminal`` circuit
    (:data:`switchtwin.parts.drive.TERMINALS`): "open" (the default: the current is set
    to 0 at the cut and held at 0), "short" (shorted terminals: the motor brakes into its
    own resistance) or "diode" (a freewheel diode).  If the design has a holding brake,
    it engages.
    """

    drives: tuple[str, ...]
    time: float
    bearer: str | None = None
    terminal: str = "open"

    def __post_init__(self) -> None:
        require_nonnegative("fault.time", self.time, "s")
        if not self.drives and self.bearer is None:
            raise InputError("fault.drives", self.drives, "at least one drive name")
        if self.terminal not in TERMINALS:
            raise InputError("fault.terminal", self.terminal, f"one of {list(TERMINALS)}")

    def drive_names(self, design) -> tuple[str, ...]:
        """The drives that lose power (a bearer's: every drive on it)."""
        if self.bearer is None:
            return self.drives
        names = tuple(d.name for d in design.drives if d.bearer == self.bearer)
        if not names:
            raise InputError("fault.bearer", self.bearer,
                             f"a bearer with drives, one of "
                             f"{sorted({d.bearer for d in design.drives})}")
        return names

    def event(self, system: SwitchSystem) -> ScheduledEvent:
        """The scheduled event that applies this fault to ``system``."""
        indices = _drive_indices(system, self.drive_names(system.design))

        def apply(mode: DriveMode, x: NDArray) -> tuple[DriveMode, NDArray]:
            return cut(system, mode, x, indices, self.terminal, lost=True)

        return ScheduledEvent(self.time, apply,
                              f"power loss {'+'.join(self.drive_names(system.design))}")

    def describe(self) -> str:
        who = "+".join(self.drives) if self.bearer is None else f"bearer {self.bearer}"
        circuit = "" if self.terminal == "open" else f" ({self.terminal} terminals)"
        return f"{who} lose power at {self.time:g} s{circuit}"


@dataclass(frozen=True)
class _SingleDriveFault:
    """A fault of one drive at ``time`` [s]; subclasses say what changes."""

    drive: str
    time: float

    label = "fault"

    def __post_init__(self) -> None:
        require_nonnegative("fault.time", self.time, "s")

    def change(self, system: SwitchSystem, index: NDArray, mode: DriveMode, x: NDArray
               ) -> tuple[DriveMode, NDArray]:
        raise NotImplementedError

    def event(self, system: SwitchSystem) -> ScheduledEvent:
        index = _drive_indices(system, (self.drive,))
        return ScheduledEvent(self.time, lambda mode, x: self.change(system, index, mode, x),
                              f"{self.label} {self.drive}")


@dataclass(frozen=True)
class CamJam(_SingleDriveFault):
    """A cam jams at ``time`` [s]: it is locked at the angle it has then."""

    label = "cam jam"

    def change(self, system: SwitchSystem, index: NDArray, mode: DriveMode, x: NDArray
               ) -> tuple[DriveMode, NDArray]:
        jammed = mode.jammed.copy()
        jammed[index] = True
        return replace(mode, jammed=jammed), _with_drive_state(system, x, index, CAM_SPEED, 0.0)

    def describe(self) -> str:
        return f"{self.drive} cam jams at {self.time:g} s"


@dataclass(frozen=True)
class SensorFreeze(_SingleDriveFault):
    """A drive's cam-angle sensor freezes at ``time`` [s], reading its value then."""

    label = "sensor freeze"

    def change(self, system: SwitchSystem, index: NDArray, mode: DriveMode, x: NDArray
               ) -> tuple[DriveMode, NDArray]:
        frozen = mode.frozen_angle.copy()
        frozen[index] = _drive_block(system, x)[index, CAM_ANGLE]
        return replace(mode, frozen_angle=frozen), x

    def describe(self) -> str:
        return f"{self.drive} angle sensor freezes at {self.time:g} s"


@dataclass(frozen=True)
class ParameterDrift:
    """A motor's resistance or torque constant drifts from ``time`` [s]: linearly to
    ``factor`` x nominal over ``duration`` [s] (0: a step), then held.

    The torque constant of a motor with one motor constant (K_b = K_T, energy-consistent)
    is its back-EMF constant too: both drift together, so the motor stays consistent (a
    weakened magnet lowers both).  With the paper's pair (K_b != K_T) K_T drifts alone."""

    drive: str
    parameter: str
    time: float
    factor: float
    duration: float = 0.0

    def __post_init__(self) -> None:
        require_nonnegative("fault.time", self.time, "s")
        require_positive("fault.factor", self.factor)
        require_nonnegative("fault.duration", self.duration, "s")
        if self.parameter not in DRIFTING_PARAMETERS:
            raise InputError("fault.parameter", self.parameter, f"one of {DRIFTING_PARAMETERS}")

    def event(self, system: SwitchSystem) -> ScheduledEvent:
        index = int(_drive_indices(system, (self.drive,))[0])
        drifts = [Drift(index, self.parameter, self.time, self.factor, self.duration)]
        parameters = system.assembly.units[index].parameters
        if (self.parameter == "torque_constant"
                and parameters.back_emf_constant == parameters.torque_constant):
            drifts.append(Drift(index, "back_emf_constant", self.time, self.factor,
                                self.duration))

        def apply(mode: DriveMode, x: NDArray) -> tuple[DriveMode, NDArray]:
            return replace(mode, drifts=(*mode.drifts, *drifts)), x

        return ScheduledEvent(self.time, apply, f"{self.parameter} drift {self.drive}")

    def describe(self) -> str:
        return (f"{self.drive} {self.parameter} drifts to x{self.factor:g} from {self.time:g} s"
                f" over {self.duration:g} s")


Fault = PowerLoss | CamJam | SensorFreeze | ParameterDrift


def bearer_power_loss(system: SwitchSystem, bearer: str, time: float) -> PowerLoss:
    """Both drives of a bearer lose power at ``time`` [s]."""
    drives = tuple(d.name for d in system.design.drives if d.bearer == bearer)
    if not drives:
        names = [b.name for b in system.design.bearers]
        raise InputError("fault.bearer", bearer, f"one of {names}")
    return PowerLoss(drives, time)
