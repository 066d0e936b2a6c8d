"""The cascaded controller, its design procedure and the loop margins."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from switchtwin.control.command import SigmoidCommand
from switchtwin.control.margins import linearise_loop, loop_response, sweep_response
from switchtwin.control.tuning import PRESETS, tune_cascade
from switchtwin.design import load_design
from tests.numpy_switch import linear_drive_matrices

DESIGN = load_design()


def test_design_file_gains_are_the_tuning_procedures() -> None:
    for name, targets in PRESETS.items():
        tuned = tune_cascade(DESIGN, targets)
        stored = DESIGN.controller(name)
        assert stored.command_duration == targets.command_duration
        for field in dataclasses.fields(tuned):
            assert getattr(stored.gains, field.name) == pytest.approx(
                getattr(tuned, field.name), rel=1e-12), (name, field.name)


def test_current_loop_bandwidth_is_the_designed_one() -> None:
    """Closed current loop of the linear drive (motor locked: omega = 0) has its
    -3 dB bandwidth at w_i: the PI zero cancels the electrical pole."""
    p = DESIGN.drive
    gains = DESIGN.controller().gains
    plant = control.tf([1.0], [p.inductance, p.resistance])
    pi = control.tf([gains.current_kp, gains.current_ki], [1.0, 0.0])
    closed = control.feedback(pi * plant, 1)
    bandwidth = control.bandwidth(closed)
    assert bandwidth == pytest.approx(PRESETS["final"].current_bandwidth, rel=0.01)


def test_speed_loop_crossover_with_the_full_drive_model() -> None:
    """The speed loop, closed around the 5-state drive with the current loop, crosses
    over near the designed w_s (the rail's mass is lumped at the cam for this check)."""
    p = DESIGN.drive
    gains = DESIGN.controller().gains
    A, B, _ = linear_drive_matrices(p)
    current_of_voltage = control.ss2tf(A, B[:, None], np.eye(5)[[0]], [[0.0]])
    speed_of_voltage = control.ss2tf(A, B[:, None], np.eye(5)[[2]], [[0.0]])
    current_pi = control.tf([gains.current_kp, gains.current_ki], [1, 0])
    # i_ref -> omega_M with the current loop closed: C_i G_wV / (1 + C_i G_iV)
    speed_plant = current_pi * speed_of_voltage / (1 + current_pi * current_of_voltage)
    speed_pi = control.tf([gains.speed_kp, gains.speed_ki], [1, 0])
    loop = control.minreal(speed_pi * speed_plant, verbose=False)
    response = control.frd(loop, np.logspace(0, 5, 3000))
    _, phase_margin, _, _, crossover, _ = control.stability_margins(response)
    # without the rail mass the plant is lighter, so the crossover is higher than w_s
    assert crossover > PRESETS["final"].speed_bandwidth
    assert phase_margin > 45.0


def test_sigmoid_command_shape_and_rate() -> None:
    command = SigmoidCommand(((1.0, np.pi), (6.0, 0.0)), duration=1.6)
    assert command(0.5) == 0.0 and command(2.6) == pytest.approx(np.pi)
    assert command(1.8) == pytest.approx(np.pi / 2)
    t = np.linspace(0.9, 2.7, 400)
    values = np.array([command(x) for x in t])
    assert np.all(np.diff(values) >= -1e-15)
    numeric = np.gradient(values, t)
    rates = np.array([command.rate(x) for x in t])
    np.testing.assert_allclose(rates, numeric, atol=2e-3 * rates.max())
    assert rates.max() == pytest.approx(1.875 * np.pi / 1.6, rel=1e-3)
    # S(s) = 6 s^5 - 15 s^4 + 10 s^3, held at 0 before the step and at 1 after it.
    values = command(np.array([0.0, 1.0, 2.6, 3.0]))
    np.testing.assert_allclose(values, [0.0, 0.0, np.pi, np.pi], atol=1e-15)
    s = 0.3
    assert command(1.0 + 1.6 * s) == pytest.approx(np.pi * (6 * s**5 - 15 * s**4 + 10 * s**3))
    with pytest.raises(ValueError, match="steps"):
        SigmoidCommand(((1.0, 1.0), (1.5, 0.0)), duration=1.0)


def test_margins_meet_requirements_and_the_sweep_agrees() -> None:
    """Gain and phase margins of B1M1's loop by linearisation; the nonlinear model,
    swept at both crossovers, gives L within 1 dB and 3 deg."""
    model = linearise_loop(DESIGN)
    margins = model.margins
    print(f"GM {margins.gain_margin_db:.2f} dB at {margins.phase_crossover:.1f} rad/s, "
          f"PM {margins.phase_margin_deg:.2f} deg at {margins.gain_crossover:.3f} rad/s")
    assert margins.gain_margin_db > 6.0 and margins.phase_margin_deg > 60.0
    frequencies = np.array([margins.gain_crossover, margins.phase_crossover])
    swept = sweep_response(DESIGN, frequencies)
    linear = loop_response(model, frequencies)
    gain_error = 20 * np.log10(np.abs(swept) / np.abs(linear))
    phase_error = np.rad2deg(np.angle(swept / linear))
    assert np.all(np.abs(gain_error) < 1.0), gain_error
    assert np.all(np.abs(phase_error) < 3.0), phase_error
    # At the gain crossover |L| = 1, at the phase crossover the phase is -180 deg.
    assert abs(20 * np.log10(abs(linear[0]))) < 0.05
    assert abs(abs(np.rad2deg(np.angle(linear[1]))) - 180.0) < 0.5
