"""The consistent-physics acceptance on campaign runs: the energy ledger closes on 20
random runs of the fault campaign, and no contact, deck, hopper or end-stop force
exceeds the bound its stiffness and a physical depth give, there and in a frozen-sensor
run (``benchmarks/campaign_physics.py`` checks all 1000 runs)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from switchtwin.batch import fault_campaign, forward_throw, peak_forces
from switchtwin.design import load_design
from switchtwin.energy import CLOSURE
from switchtwin.faults import SensorFreeze
from switchtwin.scenarios import run_scenario
from switchtwin.fast import FastSettings
from switchtwin.simulate import LEDGER_TOLERANCES, SolverSettings

DESIGN = load_design()
LEDGER = SolverSettings(fast=FastSettings(**LEDGER_TOLERANCES), output_step=2e-3)
#: The pins' speed stays below this [m/s] (66.6 mm crank at the cam's 10 rad/s speed
#: limit is 0.67 m/s); it bounds the contact's damping forces.
PIN_SPEED = 1.0


def force_bounds(design) -> dict[str, float]:
    """What each connector may carry: stiffness times the largest depth its geometry
    allows, plus damping at the pins' largest speed.

    - cam pin (hopper-walls law): the floor's stiffness times half the hopper's width
      (the deepest a pin can be inside the floor) plus the walls' stiffness times the
      slot's half width (inside a wall);
    - deck: its stiffness times 1 mm (the rail's weight is ~4.6 kN: 0.1 mm of the
      assumed 5e7 N/m), and its damping at 1 m/s;
    - hopper link: its stiffness times 1 mm of stretch, and its damping at 1 m/s;
    - end stop: its stiffness times the stop's margin beyond the travel (5 deg).
    """
    c, p = design.contact, design.drive
    pin = (c.stiffness_vertical * 0.5 * c.hopper_width + c.stiffness_lateral * c.slot_half_width
           + (c.damping_vertical + c.damping_lateral) * PIN_SPEED)
    return {"pin": pin,
            "deck": design.deck.stiffness * 1e-3 + design.deck.damping * 1.0,
            "hopper": math.sqrt(2) * (design.hopper.stiffness * 1e-3 + design.hopper.damping),
            "stop": p.stop_stiffness * (p.stop_high - math.pi)}


def _check_bounds(design, result) -> None:
    bounds = force_bounds(design)
    peaks = dict(zip(("pin", "deck", "hopper", "stop"), peak_forces(design, result),
                     strict=True))
    for kind, peak in peaks.items():
        assert peak <= bounds[kind], (kind, peak, bounds[kind])


def _campaign_sample(count: int = 20, seed: int = 11):
    cases = fault_campaign(DESIGN)
    rng = np.random.default_rng(seed)
    return [cases[k] for k in sorted(rng.choice(len(cases), count, replace=False))]


@pytest.mark.parametrize("case", _campaign_sample(), ids=lambda case: case.label)
def test_campaign_run_closes_its_ledger_and_keeps_its_forces_bounded(case) -> None:
    run = run_scenario(case.design, case.scenario, LEDGER, profiles=False)
    ledger = run.result.energy()
    assert abs(ledger.relative_residual) <= CLOSURE, (ledger.relative_residual,
                                                      run.result.attrs["events"])
    _check_bounds(case.design, run.result)


def test_a_frozen_sensor_keeps_every_force_bounded() -> None:
    scenario = dataclasses.replace(forward_throw(), faults=(SensorFreeze("B1M1", 1.5),))
    run = run_scenario(DESIGN, scenario, LEDGER, profiles=False)
    assert "limit switch B1M1" in run.result.attrs["events"]
    _check_bounds(DESIGN, run.result)
    assert abs(run.result.energy().relative_residual) <= CLOSURE
