"""The stepper (co-simulation): stepped by a host, it follows the whole run.

Truths used: ``run_scenario`` of the same throw (the fast path in one go), a state
saved and restored against the same steps taken twice, and the open circuit of a
drive whose power is cut (current exactly 0)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from switchtwin.control.command import SigmoidCommand
from switchtwin.design import load_design
from switchtwin.errors import InputError
from switchtwin.scenarios import load_scenario, run_scenario
from switchtwin.simulate import SolverSettings
from switchtwin.stepper import Stepper

DESIGN = load_design()


def forward(duration: float = 2.8):
    normal = load_scenario("normal")
    return dataclasses.replace(normal, duration=duration, commands=normal.commands[:1])


def check_stepped_against_whole(design, scenario) -> Stepper:
    """Step ``design`` through ``scenario``'s commands at 1 ms (each sampled at its
    step's end) and hold it within the FMU issue's 0.05 deg and 0.1 A of the run in one
    go; return the stepper."""
    truth = run_scenario(design, scenario, SolverSettings(output_step=1e-3),
                         profiles=False).result
    command = SigmoidCommand(scenario.commands, design.controller().command_duration)
    stepper = Stepper(design)
    times, angles, currents = [], [], []
    n = len(stepper.drive_names)
    while stepper.time < scenario.duration - 1e-9:
        stepper.set_commands(np.full(n, command(stepper.time + 1e-3)))
        stepper.step(1e-3)
        values = stepper.outputs()
        times.append(stepper.time)
        angles.append(values["cam_angle"])
        currents.append(values["current"])
    angles, currents = np.array(angles), np.array(currents)
    for k, drive in enumerate(stepper.drive_names):
        angle = np.interp(times, truth.time, truth.signal("cam_angle", drive=drive))
        current = np.interp(times, truth.time, truth.signal("current", drive=drive))
        assert np.rad2deg(np.abs(angles[:, k] - angle).max()) <= 0.05, drive
        assert np.abs(currents[:, k] - current).max() <= 0.1, drive
    return stepper


def test_stepped_commands_follow_the_whole_run() -> None:
    """1-ms steps with the normal command sampled at each step's end: within the FMU
    issue's 0.05 deg and 0.1 A of the run in one go."""
    assert check_stepped_against_whole(DESIGN, forward()).throw_complete()


def test_a_saved_state_replays_the_same_steps() -> None:
    stepper = Stepper(DESIGN, inputs="voltages")
    n = len(stepper.drive_names)
    stepper.set_voltages(np.full(n, 20.0))
    stepper.step(0.05)
    saved = stepper.save()
    stepper.step(0.05)
    first = stepper.outputs()["cam_angle"]
    stepper.restore(saved)
    stepper.step(0.05)
    np.testing.assert_array_equal(stepper.outputs()["cam_angle"], first)
    assert first.min() > 0.0                               # 20 V turned every cam


def test_a_drive_without_power_is_an_open_circuit() -> None:
    stepper = Stepper(DESIGN, inputs="voltages")
    n = len(stepper.drive_names)
    stepper.set_voltages(np.full(n, 30.0))
    stepper.step(0.05)
    enabled = np.ones(n, dtype=bool)
    enabled[0] = False
    stepper.set_enabled(enabled)
    for _ in range(5):
        stepper.step(0.01)
        assert stepper.outputs()["current"][0] == 0.0
    assert abs(stepper.outputs()["current"][1]) > 0.1


@pytest.mark.parametrize(("call", "field"), [
    (lambda s: s.set_commands([0.0]), "commands"),
    (lambda s: s.set_voltages(np.zeros(6)), "inputs"),
    (lambda s: s.step(-1e-3), "step"),
    (lambda s: s.set_enabled([1, 1, np.nan, 1, 1, 1]), "enabled"),
])
def test_bad_stepper_input_names_the_field(call, field) -> None:
    stepper = Stepper(DESIGN)
    with pytest.raises(InputError) as error:
        call(stepper)
    assert error.value.field == field


def test_stepper_inputs_are_checked() -> None:
    with pytest.raises(InputError, match="inputs"):
        Stepper(DESIGN, inputs="torques")
