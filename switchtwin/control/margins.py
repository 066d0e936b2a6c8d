"""Stability margins of one drive's position loop, by two routes.

1. Linearisation.  The whole switch (rails, contacts, all six drives and their
   controllers) is linearised by finite differences around a static operating
   point: every cam held at ``angle`` by its closed loops.  One drive's position
   loop is cut at its output (the motor-speed reference): with u the reference
   the plant receives and y the one the position controller computes, the loop
   transfer is L(s) = -y/u, inner loops (speed, current) closed and the rail's
   load on that cam included.  python-control gives the gain and phase margins
   and their crossover frequencies.
2. Frequency sweep.  The nonlinear model, loop closed, with a small sinusoid d
   added to the same motor-speed reference (u = y + d); L(jw) = -Y(jw)/U(jw) from
   the fundamental Fourier components of y and u over whole periods after the
   transient.  Margins follow by interpolating L near the crossovers.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from switchtwin.control.cascade import CascadedPI
from switchtwin.control.command import SigmoidCommand
from switchtwin.design import Design
from switchtwin.solve import integrate
from switchtwin.system import SwitchSystem


@dataclass(frozen=True)
class Margins:
    """Gain margin [dB] at the phase crossover [rad/s]; phase margin [deg] at the gain
    crossover [rad/s]."""

    gain_margin_db: float
    phase_crossover: float
    phase_margin_deg: float
    gain_crossover: float


@dataclass(frozen=True)
class LoopModel:
    """The linearised loop of one drive: L(s) as a python-control state space."""

    loop: control.StateSpace
    drive: str
    angle: float
    margins: Margins


def _holding_controller(design: Design, controller: str | None, angle: float,
                        drive_index: int, injection: object = 0.0,
                        additive: bool = False) -> CascadedPI:
    chosen = design.controller(controller)
    return CascadedPI(chosen.gains, SigmoidCommand((), chosen.command_duration, angle),
                      len(design.drives), design.drive.supply_voltage,
                      opened=drive_index, injection=injection, additive=additive)


#: Frequency grid [rad/s] on which margins are found (python-control's FRD method: the
#: polynomial method loses all precision on a loop of ~140 states).
MARGIN_GRID = np.logspace(-2, 5, 4000)


def _margins(loop) -> Margins:
    response = control.frd(loop, MARGIN_GRID)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(response)
    return Margins(float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"), float(wpc),
                   float(pm), float(wgc))


def linearise_loop(design: Design, drive: str = "B1M1", angle_deg: float = 90.0,
                   controller: str | None = None) -> LoopModel:
    """L(s) of ``drive``'s position loop around the cams held at ``angle_deg``."""
    angle = np.deg2rad(angle_deg)
    index = design.drive_names.index(drive)
    probe = SwitchSystem(design, _holding_controller(design, controller, angle, index))
    x0 = probe.equilibrium(angle)
    mode = probe.initial_mode()
    state_a = probe.jacobian(0.0, x0, mode)
    # B: the plant's response to the injected reference; C: the position output.
    step = 1e-4
    plus = probe.with_controller(_holding_controller(design, controller, angle, index, step))
    minus = probe.with_controller(_holding_controller(design, controller, angle, index, -step))
    input_b = (plus.rhs(0.0, x0, mode) - minus.rhs(0.0, x0, mode)) / (2 * step)
    def output(x: NDArray) -> float:
        return float(probe.position_outputs(0.0, x, mode)[index])

    scale = probe.absolute_tolerance(1e3)
    output_c = np.array([(output(x0 + scale[k] * np.eye(x0.size)[k])
                          - output(x0 - scale[k] * np.eye(x0.size)[k])) / (2 * scale[k])
                         for k in range(x0.size)])
    plant = control.ss(state_a, input_b[:, None], output_c[None, :], [[0.0]])
    loop = -plant
    return LoopModel(loop, drive, angle, _margins(loop))


def loop_response(model: LoopModel, frequencies: NDArray) -> NDArray:
    """L(jw) of the linear model at ``frequencies`` [rad/s]."""
    return np.array([complex(model.loop(1j * w)) for w in frequencies])


def sweep_response(design: Design, frequencies: NDArray, drive: str = "B1M1",
                   angle_deg: float = 90.0, amplitude: float = 0.5, settle: float = 1.5,
                   periods: int = 4, controller: str | None = None,
                   rtol: float = 1e-6) -> NDArray:
    """L(jw) from simulated small sinusoids on the nonlinear model (module docstring).

    ``amplitude`` [rad/s] of the injected motor-speed reference; each frequency runs
    ``settle`` [s] plus ``periods`` whole periods, measured over the periods.
    """
    angle = np.deg2rad(angle_deg)
    index = design.drive_names.index(drive)
    base = SwitchSystem(design, _holding_controller(design, controller, angle, index))
    x0 = base.equilibrium(angle)
    values = []
    for omega in frequencies:
        period = 2 * np.pi / omega
        start = np.ceil(settle / period) * period
        duration = start + periods * period
        law = _holding_controller(design, controller, angle, index,
                                  injection=lambda t, w=omega: amplitude * np.sin(w * t),
                                  additive=True)
        system = base.with_controller(law)
        step = period / 64
        trajectory = integrate(system, x0, system.initial_mode(), duration, step,
                               rtol=rtol, jacobian=system.jacobian)
        keep = trajectory.time >= start - 1e-12
        t = trajectory.time[keep]
        x = trajectory.states[keep]
        mode = system.initial_mode()
        y = np.array([system.position_outputs(tk, xk, mode)[index]
                      for tk, xk in zip(t, x, strict=True)])
        u = y + amplitude * np.sin(omega * t)
        basis = np.exp(-1j * omega * t)
        weights = np.full(t.size, 1.0)
        weights[[0, -1]] = 0.5
        y_hat, u_hat = (weights * y * basis).sum(), (weights * u * basis).sum()
        values.append(-y_hat / u_hat)
    return np.array(values)


def margins_from_response(frequencies: NDArray, response: NDArray) -> Margins:
    """Margins by interpolating a measured L(jw) (log-frequency, dB and unwrapped phase)."""
    order = np.argsort(frequencies)
    w, values = np.log(frequencies[order]), response[order]
    gain = 20 * np.log10(np.abs(values))
    phase = np.rad2deg(np.unwrap(np.angle(values)))
    gain_margin, phase_crossover, phase_margin, gain_crossover = (float("nan"),) * 4
    for k in range(w.size - 1):
        if gain[k] >= 0.0 > gain[k + 1] or gain[k] <= 0.0 < gain[k + 1]:
            f = gain[k] / (gain[k] - gain[k + 1])
            gain_crossover = float(np.exp(w[k] + f * (w[k + 1] - w[k])))
            phase_margin = 180.0 + float(phase[k] + f * (phase[k + 1] - phase[k]))
        wrapped = (phase + 180.0) % 360.0 - 180.0
        if (phase[k] + 180.0) * (phase[k + 1] + 180.0) <= 0.0 or (
                abs(wrapped[k]) > 170 and np.sign(wrapped[k]) != np.sign(wrapped[k + 1])):
            f = (-180.0 - phase[k]) / (phase[k + 1] - phase[k])
            phase_crossover = float(np.exp(w[k] + f * (w[k + 1] - w[k])))
            gain_margin = -float(gain[k] + f * (gain[k + 1] - gain[k]))
    return Margins(gain_margin, phase_crossover, phase_margin, gain_crossover)
