"""The supply cable: the loop resistance between a drive's supply and its motor.

Truths: the cable's resistance from its length, cross-section and copper's resistivity
(2 L rho / A); the energy balance of a throw through it (the ledger closes only if the
circuit's equation carries the cable, and the cable's line is R_cable times the integral
of i^2 from the run's own current); and what a distant supply does, decided by the
controller and the motor: a cascade with voltage in hand makes up the cable's drop (the
same current, a higher voltage), one without it saturates at the supply and the throw
slows.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from switchtwin.design import COPPER_RESISTIVITY, parse_design
from switchtwin.errors import InputError
from switchtwin.sweep.spec import read_design_data


def with_cable(**supply) -> dict:
    data, _ = read_design_data("repoint")
    data = copy.deepcopy(data)
    data["supply"].update(supply)
    return data


def test_the_cable_is_its_two_conductors() -> None:
    design = parse_design(with_cable(cable_length_m=200.0, cable_cross_section_mm2=2.5))
    assert COPPER_RESISTIVITY == pytest.approx(0.017241, rel=1e-4)       # IEC 60228
    assert design.drive.cable_resistance == pytest.approx(2 * 200.0 / (58.0 * 2.5), rel=1e-12)
    assert design.drive.circuit_resistance == pytest.approx(0.54 + 2.7586, rel=1e-4)
    aluminium = parse_design(with_cable(cable_length_m=200.0, cable_cross_section_mm2=2.5,
                                        cable_resistivity_ohm_mm2_per_m=0.0282))
    assert aluminium.drive.cable_resistance == pytest.approx(2 * 200.0 * 0.0282 / 2.5)
    assert parse_design(with_cable()).drive.cable_resistance == 0.0      # no cable


@pytest.mark.parametrize(("supply", "field"), [
    ({"cable_length_m": 200.0}, "supply.cable_cross_section_mm2"),
    ({"cable_cross_section_mm2": 2.5}, "supply.cable_length_m"),
    ({"cable_length_m": -1.0, "cable_cross_section_mm2": 2.5}, "supply.cable_length_m"),
    ({"cable_length_m": 10.0, "cable_cross_section_mm2": 0.0}, "supply.cable_cross_section_mm2"),
    ({"cable_lenght_m": 10.0, "cable_cross_section_mm2": 2.5}, "supply.cable_lenght_m"),
])
def test_bad_cable_input_names_the_field(supply, field) -> None:
    with pytest.raises(InputError) as error:
        parse_design(with_cable(**supply))
    assert error.value.field == field


@pytest.fixture(scope="module")
def throws():
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.simulate import SolverSettings

    normal = load_scenario("normal")
    throw = dataclasses.replace(normal, duration=4.0, commands=normal.commands[:1])
    return {length: run_scenario(
        parse_design(with_cable(cable_length_m=length, cable_cross_section_mm2=2.5)), throw,
        SolverSettings(output_step=1e-3), profiles=False)
        for length in (0.0, 300.0, 1000.0, 3000.0)}


def test_the_ledger_books_the_cable_and_closes(throws) -> None:
    from switchtwin.accuracy import on_grid

    run = throws[300.0]
    result, cable = run.result, run.design.drive.cable_resistance
    ledger = result.energy()
    assert abs(ledger.relative_residual) < 5e-3
    grid = on_grid(result, 1e-3)
    time = result.time[grid]
    for drive in result.drives:
        current = result.signal("current", drive=drive)[grid]
        integral = float(np.sum(0.5 * (current[1:] ** 2 + current[:-1] ** 2) * np.diff(time)))
        assert ledger.part(drive)["cable"] == pytest.approx(cable * integral, rel=1e-2)
    assert throws[0.0].result.energy().part("B1M1")["cable"] == 0.0


def test_a_distant_supply_costs_voltage_then_speed(throws) -> None:
    """300 m of 2.5 mm^2 (4.1 ohm against the winding's 0.54): the cascade raises the
    voltage (measured 56.5 -> 86.8 V peak) and keeps the current and the winding's copper
    loss; 1 km (13.8 ohm): the voltage saturates at the 110-V supply (measured 0.34 s),
    the current falls (7.96 -> 5.27 A peak) and B1M1's cam lags the near supply's by up to
    1.1 deg, the throw still made; 3 km (41 ohm): the drives cannot make it (the cam
    never reaches 179 deg)."""
    from switchtwin.accuracy import on_grid

    def peak(run, name):
        return float(np.abs(run.result.signal(name, drive="B1M1")).max())

    def on(run, name):
        return run.result.signal(name, drive="B1M1")[on_grid(run.result, 1e-3)]

    none, near, far, farther = (throws[length] for length in (0.0, 300.0, 1000.0, 3000.0))
    assert peak(near, "voltage") > peak(none, "voltage") + 20.0
    assert peak(near, "current") == pytest.approx(peak(none, "current"), rel=0.01)
    assert near.result.energy().part("B1M1")["copper"] == pytest.approx(
        none.result.energy().part("B1M1")["copper"], rel=0.01)
    assert peak(far, "voltage") == pytest.approx(110.0, rel=1e-6)
    assert np.count_nonzero(np.abs(on(far, "voltage")) > 109.9) * 1e-3 > 0.1      # s
    assert peak(far, "current") < 0.8 * peak(none, "current")
    lag = np.rad2deg(np.abs(on(far, "cam_angle") - on(none, "cam_angle")).max())
    assert 0.5 < lag < 5.0
    for run in (none, near, far):                              # these throws are made
        assert run.result.signal("lateral", bearer="B1", rail="A")[-1] == pytest.approx(
            0.1332, abs=2e-4)
    assert np.rad2deg(on(farther, "cam_angle")).max() < 179.0


def test_a_drive_may_have_its_own_cable() -> None:
    """A [[drives]] entry's ``cable_resistance_ohm`` is that drive's loop alone (a machine
    further from its supply than the others); its cable loss is its own."""
    from switchtwin.scenarios import load_scenario, run_scenario

    data = with_cable(cable_length_m=100.0, cable_cross_section_mm2=2.5)
    data["drives"] = [{"bearer": b, "rail": r} for b in ("B1", "B2", "B3") for r in ("A", "B")]
    data["drives"][0]["cable_resistance_ohm"] = 3.0
    design = parse_design(data)
    assert design.drive_parameters("B1M1").cable_resistance == 3.0
    assert design.drive_parameters("B1M2").cable_resistance == pytest.approx(2 * 100 / 145.0)
    data["drives"][0]["cable_resistance_ohm"] = -1.0
    with pytest.raises(InputError) as error:
        parse_design(data)
    assert error.value.field == "drives[0].cable_resistance_ohm"
    normal = load_scenario("normal")
    throw = dataclasses.replace(normal, duration=3.0, commands=normal.commands[:1])
    data["drives"][0]["cable_resistance_ohm"] = 3.0
    ledger = run_scenario(parse_design(data), throw, profiles=False).result.energy()
    ratio = ledger.part("B1M1")["cable"] / ledger.part("B1M2")["cable"]
    assert ratio == pytest.approx(3.0 / (2 * 100 / 145.0), rel=0.02)   # the same current


def test_compiled_equations_carry_the_cable() -> None:
    """The compiled equations with a cable against tests/numpy_switch.py's NumPy statement
    (the circuit R + R_cable), in the powered mode and with drifted resistances."""
    from switchtwin.system import Drift, SwitchSystem
    from tests.numpy_switch import numpy_rhs
    from tests.test_fast import build_controller, forward

    data = with_cable(cable_length_m=300.0, cable_cross_section_mm2=2.5)
    data["drives"] = [{"bearer": b, "rail": r} for b in ("B1", "B2", "B3") for r in ("A", "B")]
    data["drives"][2]["cable_resistance_ohm"] = 1.5
    design = parse_design(data)
    system = SwitchSystem(design, build_controller(design, forward()))
    x = system.equilibrium()
    lay = system.layout
    x[lay.unit_state[:, 0]] = np.linspace(-6.0, 7.0, lay.n_drives)      # currents [A]
    x[lay.unit_state[:, 2]] = np.linspace(30.0, -20.0, lay.n_drives)    # motor speeds
    base = system.initial_mode()
    for mode in (base, dataclasses.replace(base, drifts=(Drift(2, "resistance", 0.0, 1.6,
                                                                0.5),))):
        truth = numpy_rhs(system, 1.3, x, mode)
        compiled = system.rhs(1.3, x, mode)
        assert np.abs(compiled - truth).max() <= 1e-9 * np.abs(truth).max() + 1e-9
