"""Step-response metrics (:mod:`switchtwin.metrics`) against closed forms.

Truths: a first-order step response 1 - exp(-t/tau), whose 10-90 % rise time is
tau ln 9 and whose 2 % settling time is tau ln 50, with no overshoot; an underdamped
second-order response, whose overshoot is exp(-pi zeta / sqrt(1 - zeta^2)).  Both
sampled at 0.1 ms, shifted to a command at 1 s and scaled to a 180-deg throw (and
mirrored for the return).  Tolerances: the rise time is interpolated between samples
(error ~ the curvature times the sample step squared: 1e-6 s asked); the settling
time is the first sample after the last one outside the band (within one sample
step); the overshoot is a sampled maximum (within 1e-6 of the step).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from switchtwin.metrics import step_metrics, step_table

DT = 1e-4
COMMAND_S, END_S, STEP = 1.0, 6.0, np.pi


def response(time: np.ndarray, shape) -> np.ndarray:
    t = np.clip(time - COMMAND_S, 0.0, None)
    return STEP * shape(t)


@pytest.fixture(scope="module")
def time() -> np.ndarray:
    return np.arange(0.0, END_S + DT / 2, DT)


def test_first_order_rise_and_settling_are_the_closed_forms(time):
    tau = 0.3
    angle = response(time, lambda t: 1.0 - np.exp(-t / tau))
    forward = step_metrics(time, angle, COMMAND_S, 0.0, STEP, END_S)
    assert forward.rise_time == pytest.approx(tau * np.log(9.0), abs=1e-6)
    assert forward.settling_time == pytest.approx(tau * np.log(50.0), abs=DT)
    assert forward.overshoot_percent == 0.0
    # The return throw (pi -> 0) of the mirrored signal: the same figures.
    back = step_metrics(time, STEP - angle, COMMAND_S, STEP, 0.0, END_S)
    assert back.rise_time == pytest.approx(forward.rise_time, abs=1e-12)
    assert back.settling_time == pytest.approx(forward.settling_time, abs=1e-12)
    assert back.overshoot_percent == 0.0


def test_second_order_overshoot_is_the_closed_form(time):
    zeta, omega = 0.3, 6.0
    damped = omega * np.sqrt(1.0 - zeta**2)
    phase = np.arccos(zeta)
    angle = response(time, lambda t: 1.0 - np.exp(-zeta * omega * t)
                     * np.sin(damped * t + phase) / np.sqrt(1.0 - zeta**2))
    metrics = step_metrics(time, angle, COMMAND_S, 0.0, STEP, END_S)
    expected = 100.0 * np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2))
    assert metrics.overshoot_percent == pytest.approx(expected, abs=1e-4)
    assert metrics.final_error == pytest.approx(angle[-1] - STEP, abs=0.0)


def test_each_row_of_a_table_is_its_own_closed_form(time):
    """One table of several drives (rows): each row's figures are its own closed form,
    whatever the other rows do: three first-order responses, an overshooting
    second-order one (its band left last at a different sample), one that never reaches
    90 % (NaN rise, never settles) and one already there; and the return throw of the
    same signals mirrored."""
    taus = (0.1, 0.3, 0.9)
    zeta, omega = 0.3, 6.0
    damped = omega * np.sqrt(1.0 - zeta**2)
    rows = [response(time, lambda t, tau=tau: 1.0 - np.exp(-t / tau)) for tau in taus]
    rows.append(response(time, lambda t: 1.0 - np.exp(-zeta * omega * t)
                         * np.sin(damped * t + np.arccos(zeta)) / np.sqrt(1.0 - zeta**2)))
    rows += [0.5 * STEP * np.ones_like(time), STEP * np.ones_like(time)]
    angles = np.stack(rows)
    overshoot = 100.0 * np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2))
    for table in (step_table(time, angles, COMMAND_S, 0.0, STEP, END_S),
                  step_table(time, STEP - angles, COMMAND_S, STEP, 0.0, END_S)):
        for tau, metrics in zip(taus, table[:3], strict=True):
            assert metrics.rise_time == pytest.approx(tau * np.log(9.0), abs=1e-6)
            assert metrics.settling_time == pytest.approx(tau * np.log(50.0), abs=DT)
            assert metrics.overshoot_percent == 0.0
        assert table[3].overshoot_percent == pytest.approx(overshoot, abs=1e-4)
        assert table[3].settling_time > table[0].settling_time
        assert np.isnan(table[4].rise_time) and table[4].settling_time == float("inf")
        assert table[5].settling_time == 0.0 and table[5].overshoot_percent == 0.0
        single = step_metrics(time, angles[1], COMMAND_S, 0.0, STEP, END_S)
        assert dataclasses.astuple(single) == dataclasses.astuple(
            step_table(time, angles, COMMAND_S, 0.0, STEP, END_S)[1])
