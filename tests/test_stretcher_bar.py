"""The stretcher bar: an axial link with play between two rails' nodes.

Truths:

- the law against its piecewise definition written again here (beyond the play
  k (|s| - p/2), a quadratic onset of length eps centred on |s| = p/2, the damper's
  engaged share d / eps), its derivatives against central differences, its elastic part
  the gradient of its potential, its damping never producing energy, odd in (s, s');
- on a switch: the compiled equations against tests/numpy_switch.py (its own NumPy
  statement of the law), the analytic Jacobian against differences, the energy ledger's
  closure with the bar's own lines, and fast against reference.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from switchtwin.design import load_design, parse_design
from switchtwin.errors import InputError
from switchtwin.parts import stretcher_bar as bar
from switchtwin.sweep.spec import read_design_data

K, C, EPS = 2.0e7, 500.0, 0.2e-3


def piecewise(stretch: float, rate: float, play: float) -> float:
    """The bar's force on the first node, from the module docstring's definition."""
    total = 0.0
    for sign in (1.0, -1.0):
        depth = sign * stretch - play / 2 + EPS / 2
        if depth <= 0.0:
            continue
        spring = depth**2 / (2 * EPS) if depth < EPS else depth - EPS / 2
        total += sign * K * spring + C * rate * min(depth / EPS, 1.0)
    return total


STRETCHES = np.concatenate([np.linspace(-3e-3, 3e-3, 121), [1e-3 - EPS / 2, 1e-3 + EPS / 2,
                                                            -1e-3 + EPS / 4, 0.0]])


@pytest.mark.parametrize("play", [0.0, 2e-3, EPS / 2])
def test_the_law_is_its_definition_with_its_derivatives(play) -> None:
    for s in STRETCHES:
        for rate in (-0.05, 0.0, 0.03):
            value, slope, rate_slope = bar.force(K, C, play, EPS, s, rate)
            assert value == pytest.approx(piecewise(s, rate, play), rel=1e-12, abs=1e-9)
            h = 1e-9
            depths = [sign * s - play / 2 + EPS / 2 for sign in (1.0, -1.0)]
            if any(min(abs(d), abs(d - EPS)) < 10 * h for d in depths):
                continue                    # on a kink of the fade: one-sided slopes
            assert slope == pytest.approx(
                (piecewise(s + h, rate, play) - piecewise(s - h, rate, play)) / (2 * h),
                rel=1e-5, abs=1e-3)
            assert rate_slope == pytest.approx(
                (piecewise(s, rate + 1e-6, play) - piecewise(s, rate - 1e-6, play)) / 2e-6,
                rel=1e-6, abs=1e-6)
            # odd in (s, s')
            assert bar.force(K, C, play, EPS, -s, -rate)[0] == pytest.approx(-value, abs=1e-9)


def test_a_tight_bar_is_the_linear_spring_and_play_is_free_travel() -> None:
    for s in STRETCHES:
        assert bar.force(K, 0.0, 0.0, EPS, s, 0.0)[0] == pytest.approx(K * s, rel=1e-12,
                                                                        abs=1e-9)
    play = 2e-3
    assert bar.force(K, C, play, EPS, 0.9e-3 - EPS / 2, 0.1) == (0.0, 0.0, 0.0)
    assert bar.force(K, 0.0, play, EPS, 1.5e-3, 0.0)[0] == pytest.approx(K * 0.5e-3, rel=1e-12)


@pytest.mark.parametrize("play", [0.0, 2e-3])
def test_the_elastic_force_is_the_gradient_of_the_potential(play) -> None:
    h = 1e-8
    for s in STRETCHES:
        gradient = (bar.potential(K, play, EPS, s + h) - bar.potential(K, play, EPS, s - h)) / (
            2 * h)
        # the force on the first node pulls it toward the second: +dV/ds
        assert bar.force(K, 0.0, play, EPS, s, 0.0)[0] == pytest.approx(gradient, rel=1e-6,
                                                                         abs=1e-3)
        for rate in (-0.05, 0.03):
            damping = bar.force(K, C, play, EPS, s, rate)[0] - bar.force(K, 0.0, play, EPS, s,
                                                                          0.0)[0]
            dissipated = bar.dissipation(C, play, EPS, s, rate)
            assert dissipated >= 0.0
            assert dissipated == pytest.approx(damping * rate, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(("field", "value"), [("stiffness", 0.0), ("damping", -1.0),
                                              ("play", -1e-3), ("smoothing", 0.0)])
def test_bad_law_parameters_name_the_field(field, value) -> None:
    values = {"stiffness": K, "damping": C, "play": 0.0, "smoothing": EPS} | {field: value}
    with pytest.raises(InputError) as error:
        bar.StretcherBarLaw(**values)
    assert error.value.field == f"stretcher_bar.{field}"


# -- on a switch -------------------------------------------------------------------------
def with_bars(*entries: dict) -> dict:
    data, _ = read_design_data("repoint")
    data = copy.deepcopy(data)
    data["stretcher_bars"] = [dict(entry) for entry in entries]
    return data


#: A bar near the toe (node 31 of 33: 7327 mm), 20 kN/mm axial, 1 mm play.
TOE_BAR = {"name": "SB1", "position_mm": 7800.0 * 31 / 33, "stiffness_kN_per_mm": 20.0,
           "damping_N_s_per_mm": 0.5, "play_mm": 1.0, "smoothing_mm": 0.2}


def test_a_design_file_places_the_bar_on_both_rails() -> None:
    design = parse_design(with_bars(TOE_BAR))
    (site,) = design.stretcher_bars
    assert site.rails == ("A", "B") and site.position == pytest.approx(7.8 * 31 / 33)
    assert site.law == bar.StretcherBarLaw(2.0e7, 500.0, 1e-3, 0.2e-3)
    from switchtwin.assembly import Assembly
    assembly = Assembly(design)
    (con,) = [c for c in assembly.connectors if c.kind == "stretcher-bar"]
    first, second = (assembly.ports[p] for p in con.ports)
    assert (first.bearer, second.bearer) == ("SB1", "SB1")
    assert first.rail != second.rail and first.node == second.node == 31


@pytest.mark.parametrize(("change", "field"), [
    ({"position_mm": 7000.0}, "stretcher_bars[0].position_mm"),
    ({"position_mm": 7800.0 * 30 / 33}, "stretcher_bars[0].position_mm"),   # bearer B2
    ({"rails": ["A", "A"]}, "stretcher_bars[0].rails"),
    ({"stiffness_kN_per_mm": 0.0}, "stretcher_bars[0].stiffness_kN_per_mm"),
    ({"play_mm": -1.0}, "stretcher_bars[0].play_mm"),
    ({"name": "B1"}, "stretcher_bars[0].name"),
])
def test_bad_bars_name_the_field(change, field) -> None:
    with pytest.raises(InputError) as error:
        parse_design(with_bars(TOE_BAR | change))
    assert error.value.field == field


@pytest.fixture(scope="module")
def barred_system():
    from tests.test_fast import build_controller, forward
    from switchtwin.system import SwitchSystem

    design = parse_design(with_bars(TOE_BAR, TOE_BAR | {
        "name": "SB2", "position_mm": 7800.0 * 25 / 33, "play_mm": 0.0}))
    return SwitchSystem(design, build_controller(design, forward()))


def test_compiled_equations_and_jacobian_carry_the_bar(barred_system) -> None:
    from tests.numpy_switch import assert_jacobian_matches_differences, numpy_rhs

    system = barred_system
    rng = np.random.default_rng(7)
    x0 = system.equilibrium()
    mode = system.initial_mode()
    bars = [c for c, con in enumerate(system.assembly.connectors)
            if con.kind == "stretcher-bar"]
    assert len(bars) == 2
    # rails pulled apart laterally at the bars by millimetres, both ways, moving: past
    # the 1-mm bar's play and through its onsets (checked below)
    lay = system.layout
    engaged = 0
    for trial in range(6):
        x = x0.copy()
        for r in range(len(lay.rail_q)):
            q, v = lay.rail_q[r], lay.rail_v[r]
            x[q] += rng.normal(scale=2e-3, size=q.stop - q.start) * (1 if r == 0 else -1)
            x[v] += rng.normal(scale=2e-2, size=v.stop - v.start)
        outputs = system.outputs(np.array([1.2]), x[None, :], np.zeros(1, dtype=np.int64),
                                 [mode])["stretcher_bar"]
        engaged += int(np.abs(outputs["stretcher_bar_force"][0, 0]) > 0.0)
        truth = numpy_rhs(system, 1.2, x, mode)
        compiled = system.rhs(1.2, x, mode)
        assert np.abs(compiled - truth).max() <= 1e-9 * np.abs(truth).max() + 1e-9
        assert_jacobian_matches_differences(
            system, 1.2, x, mode, [*range(lay.rail_q[0].start, lay.rail_q[0].stop),
                                  *range(lay.rail_v[1].start, lay.rail_v[1].start + 6)])
    assert engaged >= 2                          # the play-limited bar took load


def test_a_barred_switch_closes_its_ledger_and_agrees_on_both_paths() -> None:
    """Without the hoppers (the bars alone tie the rails), B1M1 (rail A's drive at B1)
    losing its power at 1.4 s makes the rails' lateral motion differ, so the bars take
    load (measured: up to 0.040 J stored, about 1.3 kN); the ledger books them as their
    own link and closes within 0.5 %, and the fast path stays with the reference."""
    from switchtwin.accuracy import largest_changes
    from switchtwin.faults import PowerLoss
    from switchtwin.scenarios import load_scenario, run_scenario, scenario_system
    from switchtwin.simulate import SolverSettings

    data = with_bars(TOE_BAR, TOE_BAR | {"name": "SB2", "position_mm": 7800.0 * 25 / 33,
                                         "play_mm": 0.0})
    for bearer in data["bearers"]:
        bearer["hopper"] = False
    design = parse_design(data)
    normal = load_scenario("normal")
    scenario = dataclasses.replace(normal, duration=3.0, commands=normal.commands[:1],
                                   faults=(PowerLoss(("B1M1",), 1.4),))
    fast = run_scenario(design, scenario, SolverSettings(output_step=1e-3), profiles=False)
    reference = run_scenario(design, scenario, SolverSettings(path="reference", rtol=1e-7,
                                                              output_step=1e-3),
                             profiles=False)
    ledger = fast.result.energy()
    assert abs(ledger.relative_residual) < 5e-3
    bars = ledger.part("stretcher-bars")
    assert bars["link_dissipation"] >= 0.0
    samples = fast.result._energy()
    kinds = [c.kind for c in scenario_system(design, scenario).assembly.connectors]
    stored = samples.con_energy[:, [c for c, k in enumerate(kinds) if k == "stretcher-bar"]]
    assert stored.max() > 0.01                                 # J: the bars carry the load
    print(f"bars: {bars}, most stored {stored.max(axis=0)} J")
    current, _, angle, _, throw = largest_changes(fast.result, reference.result, 1e-3)
    assert current <= 0.05 and angle <= 0.02 and throw <= 0.02, (current, angle, throw)


def test_the_symmetric_half_carries_the_bars() -> None:
    """A bar maps onto itself under the rails' mirror (its ports swapped, its law odd), so
    a barred switch in a symmetric state still runs on its half, and the half gives the
    whole switch's run (tolerances as tests/test_fast.py's check of the half)."""
    from switchtwin.accuracy import on_grid
    from switchtwin.fast import FastSettings
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.simulate import SolverSettings

    design = parse_design(with_bars(TOE_BAR, TOE_BAR | {
        "name": "SB2", "position_mm": 7800.0 * 25 / 33, "play_mm": 0.0}))
    normal = load_scenario("normal")
    scenario = dataclasses.replace(normal, duration=2.8, commands=normal.commands[:1])
    tight = FastSettings(rtol=1e-5, atol_scale=1.0)
    half = run_scenario(design, scenario, SolverSettings(output_step=1e-3, fast=tight),
                        profiles=False).result
    whole = run_scenario(design, scenario, SolverSettings(
        output_step=1e-3, fast=dataclasses.replace(tight, symmetry=False)),
        profiles=False).result
    assert half.dataset.attrs["solver_symmetric_segments"] == half.dataset.attrs[
        "solver_segments"] > 1
    assert whole.dataset.attrs["solver_symmetric_segments"] == 0
    grids = on_grid(half, 1e-3), on_grid(whole, 1e-3)
    for name, unit in (("cam_angle", np.deg2rad(1e-4)), ("current", 1e-3), ("lateral", 1e-7)):
        difference = np.abs(half[name].to_numpy()[grids[0]]
                            - whole[name].to_numpy()[grids[1]]).max()
        assert difference <= unit, (name, difference)


def test_a_run_shows_each_bars_tension_and_stretch() -> None:
    """The result's bar signals are the bar's law at the rails' own stretch there."""
    from switchtwin.accuracy import on_grid
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.simulate import SolverSettings

    from switchtwin.faults import PowerLoss

    data = with_bars(TOE_BAR | {"damping_N_s_per_mm": 0.0})
    for bearer in data["bearers"]:                   # the bar alone ties the rails
        bearer["hopper"] = False
    design = parse_design(data)
    normal = load_scenario("normal")
    scenario = dataclasses.replace(normal, duration=2.5, commands=normal.commands[:1],
                                   faults=(PowerLoss(("B1M1",), 1.4),))
    result = run_scenario(design, scenario, SolverSettings(output_step=1e-3),
                          profiles=False).result
    assert result.stretcher_bars == ["SB1"]
    grid = on_grid(result, 1e-3)
    stretch = result.signal("stretcher_bar_stretch", stretcher_bar="SB1")[grid]
    tension = result.signal("stretcher_bar_force", stretcher_bar="SB1")[grid]
    law = design.stretcher_bars[0].law
    expected = np.array([bar.force(law.stiffness, 0.0, law.play, law.smoothing, s, 0.0)[0]
                         for s in stretch])
    assert np.abs(expected).max() > 100.0                      # N: the bar does work
    assert np.abs(tension - expected).max() <= 1e-3 * np.abs(expected).max()
    # within its play it carries nothing
    slack = np.abs(stretch) < 0.5 * law.play - law.smoothing
    assert slack.any() and np.all(tension[slack] == 0.0)
    assert result.dataset["stretcher_bar_force"].attrs["units"] == "N"
    with pytest.raises(InputError):
        result.signal("stretcher_bar_force", stretcher_bar="SB9")


def test_sweeps_and_written_designs_carry_the_bars_and_the_blade() -> None:
    """A sweep names a bar's and a segment's values by their dotted names; a design the
    optimiser writes (the TOML writer) keeps the segments, the heel and the bars."""
    import tomllib

    from switchtwin.sweep.names import resolve, with_values
    from switchtwin.sweep.toml_out import dumps
    from tests.test_switch_rail import PLANED, repoint_with

    data = repoint_with(PLANED)
    data["stretcher_bars"] = [TOE_BAR]
    assert tomllib.loads(dumps(data, "written")) == data
    edited = with_values(data, [(resolve(data, "stretcher_bars.SB1.play_mm"), 3.0),
                                (resolve(data, "rail.segments[1].area_mm2"), 5000.0),
                                (resolve(data, "rail.heel.rotational_stiffness_kNm_per_rad"),
                                 800.0)])
    design = parse_design(edited)
    assert design.stretcher_bars[0].law.play == pytest.approx(3e-3)
    assert design.rail.segments[1][1].area == pytest.approx(5e-3)
    assert design.rail.heel.rotational_stiffness == pytest.approx(8e5)


def test_the_web_form_and_the_stepper_carry_the_bars_and_the_blade() -> None:
    """The web page's form lists the new keys with the validator's own ranges; the
    step-by-step stepper (the FMU's engine) follows a barred switch on a planed rail as
    a run in one go does (the stepper test's 0.05 deg and 0.1 A)."""
    from switchtwin.scenarios import load_scenario
    from switchtwin.web.form import design_fields
    from tests.test_stepper import check_stepped_against_whole
    from tests.test_switch_rail import PLANED, repoint_with

    data = repoint_with(PLANED)
    data["stretcher_bars"] = [TOE_BAR]
    fields = {f.name: f for f in design_fields(data)}
    assert fields["stretcher_bars[0].play_mm"].allowed == ">= 0 mm"
    assert fields["rail.heel.kind"].options == ("clamp", "spring")
    assert fields["rail.segments[1].area_mm2"].allowed == "> 0 mm^2"
    design = parse_design(data)
    normal = load_scenario("normal")
    check_stepped_against_whole(design, dataclasses.replace(normal, duration=2.6,
                                                            commands=normal.commands[:1]))


def test_a_bars_default_name_may_not_be_taken() -> None:
    with pytest.raises(InputError) as error:
        parse_design(with_bars(TOE_BAR | {"name": "SB2"},
                               {k: v for k, v in TOE_BAR.items() if k != "name"}
                               | {"position_mm": 7800.0 * 25 / 33}))
    assert error.value.field == "stretcher_bars[1].name"
