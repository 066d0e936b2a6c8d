"""The point machine and its conventional switch (the bundled ``uk-conventional``): the
drive rod, the back drive, the friction clutch, the lock, detection, the contactor and the
throw-time supervision, each against an independent truth (a potential's gradient, a
closed-form steady state, the second implementation in ``tests/numpy_switch.py``, the
reference path), and the standards' gauge tests decided by the computed gap."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from switchtwin.control.cascade import CascadeGains
from switchtwin.control.command import SigmoidCommand
from switchtwin.conventional import move_verdicts
from switchtwin.design import load_design
from switchtwin.errors import InputError
from switchtwin.parts import back_drive, clutch, drive_rod, lock, stretcher_bar
from switchtwin.scenarios import load_scenario, run_scenario, scenario_system
from switchtwin.simulate import SolverSettings

K, C, PLAY, EPS = 5e6, 2e4, 1e-3, 1e-4


# -- the laws ---------------------------------------------------------------------------
@pytest.mark.parametrize("offset", [-3e-3, -6e-4, -5e-4, 0.0, 4.9e-4, 5.3e-4, 2e-3])
def test_the_drive_rod_is_the_gradient_of_its_potential(offset) -> None:
    """Force on the node = dV/ds, s = p_y - y (the node's displacement lowers s), with V
    the stretcher bar's potential; nothing vertical; its damping acts past the play."""
    f, fz, f_s, f_z, f_rate, *_ = drive_rod.force(K, 0.0, PLAY, EPS, offset, 0.0)
    h = 1e-8
    gradient = (stretcher_bar.potential(K, PLAY, EPS, offset + h)
                - stretcher_bar.potential(K, PLAY, EPS, offset - h)) / (2 * h)
    assert f == pytest.approx(gradient, rel=1e-6, abs=1e-6)
    assert fz == 0.0 and f_z == 0.0 and f_rate == 0.0
    assert f_s == pytest.approx((drive_rod.force(K, 0.0, PLAY, EPS, offset + h, 0.0)[0]
                                 - drive_rod.force(K, 0.0, PLAY, EPS, offset - h, 0.0)[0])
                                / (2 * h), rel=1e-5, abs=1e-3)


@pytest.mark.parametrize(("ya", "yb"), [(0.0, 0.0), (0.1, 0.044), (0.1, 0.05), (0.05, 0.0)])
def test_the_back_drive_is_the_gradient_of_its_potential(ya, yb) -> None:
    """(f_a, f_b) = -grad V(y_a, y_b), V the stretcher bar's potential of
    s = y_b - (rho y_a + e): so the linkage does no work of its own and f_a = -rho f_b."""
    ratio, adjustment = 0.437, 2e-3

    def potential(a, b):
        return stretcher_bar.potential(K, PLAY, EPS, back_drive.stretch(ratio, adjustment, a, b))

    f_a, f_b, _, _ = back_drive.force(K, 0.0, PLAY, EPS, ratio, adjustment, ya, yb, 0.0, 0.0)
    h = 1e-8
    assert f_a == pytest.approx(-(potential(ya + h, yb) - potential(ya - h, yb)) / (2 * h),
                                rel=1e-6, abs=1e-6)
    assert f_b == pytest.approx(-(potential(ya, yb + h) - potential(ya, yb - h)) / (2 * h),
                                rel=1e-6, abs=1e-6)
    assert f_a == pytest.approx(-ratio * f_b, rel=1e-12, abs=1e-12)
    with pytest.raises(InputError) as error:
        back_drive.BackDriveLaw(2.5, 0.0, K, C)
    assert error.value.field == "back_drive.ratio"


def test_a_clutch_slips_at_its_set_torque_and_keeps_its_energy_through_its_events() -> None:
    """Stuck: the gearhead's spring less the anchor (and its damper); slipping: exactly the
    set torque.  At a stick the anchor makes the spring hold the set torque, so the
    transmitted torque and the strain energy are continuous through stick and slip."""
    k, c, n, setting = 1e5, 50.0, 280.0, 300.0
    motor, cam = 280.0 * 1.2, 1.2 - 0.004          # 4 mrad of twist: 400 N m on the spring
    spring = clutch.spring_torque(k, n, motor, cam, 0.0)
    assert spring == pytest.approx(400.0)
    assert clutch.breakaway_guard(setting, spring) == pytest.approx(-100.0)
    assert clutch.breakaway_guard(math.inf, spring) > 0.0          # no clutch: never slips
    assert clutch.output_torque(k, c, n, motor, cam, 0.0, 0.0, True, 1.0, 0.0, setting) == (
        setting, 0.0, 0.0)
    anchor = clutch.stick_anchor(k, n, motor, cam, 1.0, setting)
    stuck = clutch.output_torque(k, c, n, motor, cam, 0.0, 0.0, False, 1.0, anchor, setting)
    assert stuck[0] == pytest.approx(setting, rel=1e-8)
    assert clutch.strain(k, n, motor, cam, False, anchor, setting) == pytest.approx(
        clutch.strain(k, n, motor, cam, True, anchor, setting), rel=1e-8)
    # the slip dissipates T_s times the relative speed along it; reversing, it sticks
    assert clutch.dissipation(c, n, 280.0, 0.5, True, 1.0, setting) == (0.0, setting * 0.5)
    assert clutch.reversal_guard(1.0, n, 280.0, 0.5) > 0.0
    assert clutch.reversal_guard(1.0, n, 280.0 * 0.4, 0.5) < 0.0


def test_detection_has_its_hysteresis_and_a_blocked_lock_moves_its_stop() -> None:
    """Made where the gap falls to 3.5 mm, kept until it rises to 5 mm (UK practice)."""
    gap = np.array([110.0, 20.0, 4.0, 3.5, 1.0, 3.6, 4.9, 5.0, 4.0, 3.4]) * 1e-3
    np.testing.assert_array_equal(lock.detection(gap, 3.5e-3, 5e-3),
                                  [0, 0, 0, 1, 1, 1, 1, 0, 0, 1])
    assert lock.stops(-0.03, 3.17, 0.2, 2.94, lock.BLOCKED_HIGH) == (-0.03, 2.94)
    assert lock.stops(-0.03, 3.17, 0.2, 2.94, lock.BLOCKED_LOW) == (0.2, 3.17)
    assert lock.stops(-0.03, 3.17, 0.2, 2.94, lock.ENGAGED) == (-0.03, 3.17)
    assert lock.lock_guard(-math.inf, math.inf, 3.0) == 1.0          # no lock
    assert lock.lock_guard(0.2, 2.94, 2.95) < 0.0 < lock.lock_guard(0.2, 2.94, 1.5)


def test_a_contactor_switches_the_supply_the_way_the_last_step_moved() -> None:
    command = SigmoidCommand(((0.5, math.pi), (8.0, 0.0), (9.0, 0.0)), 0.5)
    assert [command.direction(t) for t in (0.0, 0.5, 7.9, 8.0, 8.5, 9.5)] == [
        0.0, 1.0, 1.0, -1.0, -1.0, 0.0]
    gains = CascadeGains.contactor(280.0)
    assert gains.direct_on_line and gains.current_limit == math.inf
    with pytest.raises(InputError):
        CascadeGains(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, direct_on_line=True)


# -- on the switch ----------------------------------------------------------------------
DESIGN = load_design("uk-conventional")


def test_the_compiled_switch_is_its_second_implementation_in_every_mode() -> None:
    """The compiled right-hand side against tests/numpy_switch.py (written from the parts'
    docstrings) and its analytic Jacobian against differences: stuck and slipping clutch
    (both ways), a lock blocked at either end, the rails pressed into a stock rail."""
    from tests.numpy_switch import assert_jacobian_matches_differences, numpy_rhs

    system = scenario_system(DESIGN, load_scenario("throw"))
    lay = system.layout
    rng = np.random.default_rng(7)
    s = lay.unit_state[0]
    base = system.initial_mode()
    modes = [base,
             dataclasses.replace(base, clutch=np.array([1.0]), clutch_direction=np.array([1.0])),
             dataclasses.replace(base, clutch=np.array([1.0]),
                                 clutch_direction=np.array([-1.0])),
             dataclasses.replace(base, clutch_anchor=np.array([3e-3]),
                                 lock=np.array([lock.BLOCKED_HIGH])),
             dataclasses.replace(base, lock=np.array([lock.BLOCKED_LOW]))]
    for k, mode in enumerate(modes):
        x = system.equilibrium()
        for r in range(len(lay.rail_q)):
            q, v = lay.rail_q[r], lay.rail_v[r]
            x[q] += rng.normal(scale=2e-4, size=q.stop - q.start)
            x[v] += rng.normal(scale=1e-3, size=v.stop - v.start)
        angle = (2.97, 0.1, 1.6, 2.99, 0.15)[k]              # past a lock angle in 3 and 4
        x[s[3]], x[s[4]] = angle, 0.8
        x[s[1]], x[s[2]] = 280.0 * (angle + 2e-3), 280.0 * 1.0
        truth = numpy_rhs(system, 1.0, x, mode)
        got = system.rhs(1.0, x, mode)
        assert np.abs(got - truth).max() <= 1e-9 * np.abs(truth).max(), k
        assert_jacobian_matches_differences(system, 1.0, x, mode, [*s[:5],
                                            *range(lay.rail_q[0].start, lay.rail_q[0].start + 8)])


@pytest.fixture(scope="module")
def throws():
    """Every bundled conventional scenario, fast, and two of them on the reference path."""
    fast = SolverSettings(output_step=1e-3)
    reference = SolverSettings(path="reference", rtol=1e-7, output_step=1e-3)
    runs = {}
    for name in ("throw", "gauge-1.5mm", "gauge-3.5mm", "gauge-5mm"):
        runs[name] = run_scenario(DESIGN, load_scenario(name), fast, profiles=False).result
    for name in ("throw", "gauge-3.5mm"):
        runs[name, "reference"] = run_scenario(DESIGN, load_scenario(name), reference,
                                               profiles=False).result
    return runs


def events(result, start: str) -> list[float]:
    return [float(entry.split(" at ")[1].split()[0])
            for entry in result.attrs["events"].split("; ") if entry.startswith(start)]


def test_a_throw_locks_and_is_detected_at_both_ends(throws) -> None:
    """normal -> reverse at 0.5 s, back at 8 s: the lock engages at each end (the closing
    blade within its 2.5-mm gap as the crank enters the lock zone), the end-of-stroke
    contacts cut the motor, detection is made at each end; the toe opens by the blade's
    bending over its 100-mm stroke at the drive point (measured 109.5 mm, UK typically
    108); the throw takes 2.9 s (UK 3-5 s); the inrush stays under the circuit's stall
    current V / (R + R_cable), which the motor's back EMF and inductance keep it from."""
    run = throws["throw"]
    assert len(events(run, "lock engages")) == 2 and not events(run, "lock blocked")
    assert len(events(run, "limit switch PMM1")) == 3            # at rest, at each end
    t = run.time
    high = run.signal("detection", detector="PMM1 high")
    low = run.signal("detection", detector="PMM1 low")
    made = t[np.flatnonzero(np.diff(high) > 0) + 1]
    assert made.size == 1 and 2.0 < made[0] - 0.5 < 4.0          # the throw time
    assert low[0] == 1.0 and low[-1] == 1.0 and high[-1] == 0.0
    opening = run.signal("stock_rail_gap", stock_rail_contact="SRL4")[np.searchsorted(t, 7.9)]
    assert 0.105 < opening < 0.115 and opening > 2 * 0.05        # more than the stroke
    p = DESIGN.drive
    stall = p.supply_voltage / p.circuit_resistance
    peak = np.abs(run.signal("current", drive="PMM1")).max()
    assert 0.8 * stall < peak < stall


def test_the_gauges_lock_and_detect_as_the_standard_requires(throws) -> None:
    """UK: locks with a 1.5-mm gauge, not with 3.5 mm; detected with 3.5 mm, not with 5 mm.
    Where it cannot lock the crank stops at the lock, the clutch slips and the motor runs
    on at the slip load until the throw-time supervision cuts it 10 s after the command;
    the next command throws it back."""
    gauge = {g: throws[f"gauge-{g}mm"] for g in ("1.5", "3.5", "5")}
    assert events(gauge["1.5"], "lock engages")[0] < 4.0 and not events(gauge["1.5"],
                                                                         "lock blocked")
    for g in ("3.5", "5"):
        assert len(events(gauge[g], "lock blocked")) == 1
        assert events(gauge[g], "clutch slips")
        assert events(gauge[g], "throw-time supervision") == [pytest.approx(10.5)]
        assert events(gauge[g], "re-armed after its supervision") == [pytest.approx(13.0)]
        assert len(events(gauge[g], "lock engages")) == 1       # the throw back locks
    detected = {g: run.signal("detection", detector="PMM1 high").max()
                for g, run in gauge.items()}
    assert detected == {"1.5": 1.0, "3.5": 1.0, "5": 0.0}


def test_a_slipping_clutch_draws_its_closed_form_current(throws) -> None:
    """Blocked at the lock, the crank still and the clutch slipping, the motor turns at a
    steady speed where K_T i = B_R w + T_c + T_s / n and V = (R + R_cable) i + K_b w:
    i = (T_c + T_s / n + B_R V / K_b) / (K_T + B_R (R + R_cable) / K_b)."""
    run = throws["gauge-3.5mm"]
    p = DESIGN.drive
    load = p.gearhead_coulomb_torque + p.clutch_torque / p.gear_ratio
    expected = ((load + p.rotor_damping * p.supply_voltage / p.back_emf_constant)
                / (p.torque_constant + p.rotor_damping * p.circuit_resistance
                   / p.back_emf_constant))
    t = run.time
    current = run.signal("current", drive="PMM1")[(t > 6.0) & (t < 10.0)]
    assert np.ptp(current) < 1e-3
    assert current.mean() == pytest.approx(expected, rel=2e-3)


def test_fast_agrees_with_the_reference_and_every_ledger_closes(throws) -> None:
    """Within 0.05 A and 0.05 mm of stroke (the crank pin's lateral position, r (1 - cos
    theta)) on every sample both paths have; every scenario's ledger within 0.5 %."""
    r = DESIGN.bearer("PM").cam_radius
    for name in ("throw", "gauge-3.5mm"):
        fast, reference = throws[name], throws[name, "reference"]
        common = np.intersect1d(fast.time, reference.time)
        assert common.size > 0.9 * fast.time.size
        pick = [np.searchsorted(run.time, common) for run in (fast, reference)]
        currents = [run.signal("current", drive="PMM1")[k] for run, k in zip(
            (fast, reference), pick, strict=True)]
        strokes = [r * (1 - np.cos(run.signal("cam_angle", drive="PMM1")[k])) for run, k in zip(
            (fast, reference), pick, strict=True)]
        assert np.abs(currents[0] - currents[1]).max() < 0.05, name
        assert np.abs(strokes[0] - strokes[1]).max() < 0.05e-3, name
    for key, run in throws.items():
        assert abs(run.energy().relative_residual) < 0.005, key


def test_gauges_between_the_thresholds_show_where_lock_and_detection_change() -> None:
    """Gauges from 2.0 to 5.2 mm at the toe: the lock engages exactly where the gap the run
    computes at the lock (the gauge pressed by the blade: less than its thickness) is
    within the lock's 2.5 mm, and detection is made exactly where the computed gap ends
    within 3.5 mm; so each changes once along the gauges, between the two that bracket
    its threshold once pressed."""
    throw = load_scenario("throw")
    locks, detections = [], []
    for gauge in (2.0, 2.4, 2.6, 3.0, 3.6, 4.5, 5.2):
        scenario = dataclasses.replace(throw, duration=4.5, commands=throw.commands[:1],
                                       obstructions=(("SRR4", gauge * 1e-3),))
        run = run_scenario(DESIGN, scenario, profiles=False)
        result = run.result
        verdicts = {v.name: v for v in move_verdicts(result, run.design, scenario)}
        entry = [e for e in result.attrs["events"].split("; ") if e.startswith("lock ")][0]
        at_lock = float(entry.split("gap ")[1].split()[0])
        engaged = entry.startswith("lock engages")
        assert at_lock < gauge                                    # pressed in
        # the decision read the closing rail's gap where and when the crank entered the
        # zone: the run's own gap signal there, and the crank at the lock angle
        moment = float(entry.split(" at ")[1].split()[0])
        gap = np.interp(moment, result.time,
                        result.signal("stock_rail_gap", stock_rail_contact="SRR4"))
        assert 1e3 * gap == pytest.approx(at_lock, abs=0.006)
        crank = np.interp(moment, result.time, result.signal("cam_angle", drive="PMM1"))
        assert crank == pytest.approx(DESIGN.drive.lock_high, abs=2e-4)
        assert engaged == (at_lock <= 2.5)
        end_gap = result.signal("detection_gap", detector="PMM1 high")[-1] * 1e3
        detected = bool(result.signal("detection", detector="PMM1 high")[-1])
        assert detected == (end_gap <= 3.5)
        assert verdicts["locked"].passed == engaged and verdicts["detected"].passed == detected
        locks.append(engaged)
        detections.append(detected)
    # (measured: a gauge is pressed in by 0.09-0.19 mm, so the lock changes between the
    # 2.6- and the 3.0-mm gauge, detection between the 3.6- and the 4.5-mm one)
    assert locks == [True, True, True, False, False, False, False]
    assert detections == [True, True, True, True, True, False, False]


def requested(stepper, scenario, step: float):
    """Step ``stepper`` through ``scenario`` as an interlocking would: each step asks for
    the end position the scenario's last command by the step's end names; yields the
    outputs after each step."""
    while stepper.time < scenario.duration - 1e-9:
        t = stepper.time + step
        target = 0.0
        for moment, angle in scenario.commands:
            if t > moment + 1e-9:
                target = angle
        stepper.set_commands(np.array([target]))
        stepper.step(step)
        yield stepper.outputs()


def test_a_host_steps_the_point_machine_as_the_whole_run_goes() -> None:
    """The FMU's stepper on the conventional switch, 1-ms steps, the host commanding the
    end position (as an interlocking asks for normal or reverse): its end-of-stroke contact
    closes again for a command back, and the run stays within the FMU's 0.05 deg and
    0.1 A of the run in one go (measured 0.0016 deg, 0.062 A)."""
    from switchtwin.stepper import Stepper

    scenario = load_scenario("throw")
    truth = run_scenario(DESIGN, scenario, SolverSettings(output_step=1e-3),
                         profiles=False).result
    stepper = Stepper(DESIGN)
    times, angles, currents = [], [], []
    for values in requested(stepper, scenario, 1e-3):
        times.append(stepper.time)
        angles.append(values["cam_angle"][0])
        currents.append(values["current"][0])
    angle = np.interp(times, truth.time, truth.signal("cam_angle", drive="PMM1"))
    current = np.interp(times, truth.time, truth.signal("current", drive="PMM1"))
    assert np.rad2deg(np.abs(np.array(angles) - angle).max()) <= 0.05
    assert np.abs(np.array(currents) - current).max() <= 0.1
    assert sum(label.startswith("limit switch re-armed") for _, label in stepper.events.log) == 2


def test_the_main_job_runs_the_conventional_switch(tmp_path, capsys) -> None:
    """``switchtwin run uk-conventional``: the conventional scenarios by default, every
    verdict of each passing (the gauges' as the standard expects), exit 0, the report
    and every result written; a sweep point of it is judged by the same verdicts."""
    from switchtwin.cli import main
    from switchtwin.scenarios import CONVENTIONAL

    assert main(["run", "uk-conventional", "--out", str(tmp_path), "--no-plot"]) == 0
    out = " ".join(capsys.readouterr().out.split())          # (wrapped to the terminal)
    assert f"ALL REQUIREMENTS PASS in: {', '.join(CONVENTIONAL)}" in out
    assert "blocked at its lock" in out and "throw-time supervision cut it at 10.50 s" in out
    # its headline figures are a point machine's: throw times, no control loops
    assert "forward: throw time to detection [s] 2.94 2.94 - -" in out
    assert "loop gain margin" not in out
    for name in CONVENTIONAL:
        assert (tmp_path / "results" / f"{name}.csv").is_file()
    assert (tmp_path / "report.html").is_file()


def test_the_web_page_carries_the_conventional_switch() -> None:
    """The page's twin runs a conventional scenario and judges it by its verdicts; the
    plots follow the design's own rails (L, R) and the bearers' rails; every value of
    the file is a field, the lists (contact positions, faces, the lock's contacts) as
    TOML arrays that read back as the file's."""
    from switchtwin.web.app import create_app, read_design
    from switchtwin.web.figures import TIME_PLOTS, shape_figure, time_figure
    from switchtwin.web.form import design_fields, format_entry, parse_entry
    from switchtwin.web.twin import BUNDLED_SCENARIOS, Twin, bundled_scenario

    assert {"throw", "gauge-3.5mm"} <= set(BUNDLED_SCENARIOS)
    data, _, _ = read_design("uk-conventional")
    evaluation = Twin().evaluate(data, bundled_scenario("gauge-3.5mm"))
    assert evaluation.failure is None and evaluation.report.passed
    assert {r.name for r in evaluation.report.requirements} >= {"not locked", "detected"}
    lateral = time_figure("lateral", evaluation.run)
    assert [trace["name"] for trace in lateral["data"]] == ["PM rail L"]
    assert all(time_figure(graph, evaluation.run)["data"] for graph in TIME_PLOTS)
    names = {trace["name"] for trace in shape_figure(evaluation.run)["data"]}
    assert names == {"rail L", "rail R"}
    lists = [f for f in design_fields(data) if f.kind == "list"]
    assert {f.name for f in lists} >= {"bearers[0].lock_contacts",
                                       "stock_rail_contacts[1].face_mm"}
    for field in lists:
        assert parse_entry(format_entry(field.value), "list") == field.value
    create_app("uk-conventional")


# -- what a field review found ------------------------------------------------------------
def test_a_machine_whose_power_a_fault_took_stays_cut() -> None:
    """Power lost between the throws (at 6 s, the machine already cut by its end-of-stroke
    contact): the next command does not power it again, so the return throw is not made;
    the same after a supervision cut."""
    from switchtwin.faults import PowerLoss

    throw = load_scenario("throw")
    run = run_scenario(DESIGN, dataclasses.replace(throw, faults=(PowerLoss(("PMM1",), 6.0),)),
                       profiles=False).result
    assert not events(run, "limit switch re-armed PMM1")[1:]        # (only at 0.5 s)
    assert np.degrees(run.signal("cam_angle", drive="PMM1")[-1]) > 170.0
    gauge = load_scenario("gauge-3.5mm")
    run = run_scenario(DESIGN, dataclasses.replace(gauge, faults=(PowerLoss(("PMM1",), 11.0),)),
                       profiles=False).result
    assert events(run, "throw-time supervision") and not events(run, "re-armed after")


def test_a_host_releases_the_lock_and_starts_the_supervision_with_each_request() -> None:
    """Stepped by a host (the FMU) through the 3.5-mm gauge test: the lock is blocked, the
    supervision cuts the machine 10 s after the request, the request back releases the lock
    and the machine locks at the other end, at the run in one go's times; with no holding
    brake the crank coasts past its cut-off and the contactor, latched to the request, does
    not drive it back."""
    from switchtwin.stepper import Stepper

    scenario = load_scenario("gauge-3.5mm")
    truth = run_scenario(DESIGN, scenario, profiles=False).result
    stepper = Stepper(scenario_system(DESIGN, scenario).design)
    for _ in requested(stepper, scenario, 1e-2):
        pass
    log = [(t, label) for t, label in stepper.events.log if not label.startswith("S")]
    for start in ("lock blocked", "throw-time supervision", "lock released", "lock engages"):
        mine = [t for t, label in log if label.startswith(start)]
        assert mine == pytest.approx(events(truth, start), abs=0.011), start
    free = dataclasses.replace(DESIGN, brake=False)
    stepper = Stepper(free)
    powered = []
    while stepper.time < 8.0 - 1e-9:
        stepper.set_commands(np.array([np.pi if stepper.time >= 0.5 - 1e-9 else 0.0]))
        stepper.step(1e-2)
        powered.append(bool(stepper.mode.powered[0]))
    assert not powered[-1] and not any(powered[500:])            # cut, and kept cut
    assert sum(label.startswith("limit switch re-armed") for _, label in stepper.events.log) == 1


def test_a_jammed_crank_slips_its_clutch_and_runs_without_transition_steps() -> None:
    """A jam of the crank mid-throw: the clutch slips at its set torque (the gearhead passes
    no more than it), where a jam without it held the stall current; the fast path runs with
    its transition steps disabled (0), as documented."""
    from switchtwin.faults import CamJam
    from switchtwin.fast import FastSettings

    throw = load_scenario("throw")
    jammed = dataclasses.replace(throw, duration=6.0, commands=throw.commands[:1],
                                 faults=(CamJam("PMM1", 2.0),))
    run = run_scenario(DESIGN, jammed, profiles=False).result
    assert events(run, "clutch slips")
    t = run.time
    torque = np.abs(run.signal("gearhead_torque", drive="PMM1")[t > 2.5])
    assert torque.max() <= DESIGN.drive.clutch_torque * (1 + 1e-6)
    plain = run_scenario(DESIGN, throw, SolverSettings(fast=FastSettings(transition_step=0.0)),
                         profiles=False).result
    assert len(events(plain, "lock engages")) == 2
