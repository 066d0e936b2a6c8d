"""End stops, limit switches, the over-current trip, terminal circuits and the stick-slip
brake: the parts' laws against closed forms and potentials, and their events on the switch
(both integration paths)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from switchtwin.design import load_design
from switchtwin.faults import PowerLoss, SensorFreeze
from switchtwin.parts import drive as drive_part
from switchtwin.parts import end_stop, protection
from switchtwin.scenarios import load_scenario, run_scenario
from switchtwin.simulate import SolverSettings

DESIGN = load_design()
DRIVE = DESIGN.drive
REFERENCE = SolverSettings(path="reference", rtol=1e-5)


def forward(duration: float = 3.0, **changes):
    return dataclasses.replace(load_scenario("normal"), duration=duration, **changes)


def with_drive(**values):
    return dataclasses.replace(DESIGN, drive=dataclasses.replace(DRIVE, **values), drives=())


# -- the laws -------------------------------------------------------------------------------
def test_end_stop_torque_derives_from_its_potential_and_is_bounded() -> None:
    """Without damping the stop's torque is -dV/dtheta of V = k R(overtravel) (so a closed
    path in and out of the stop does no work), it is zero inside the travel, never pulls,
    and stays within k x overtravel; its analytic slopes equal central differences."""
    p = DRIVE
    low, high, k, eps = p.stop_low, p.stop_high, p.stop_stiffness, p.stop_smoothing
    theta = np.linspace(low - 20 * eps, high + 20 * eps, 40001)
    torque = np.array([end_stop.torque(low, high, k, 0.0, eps, t, 0.0)[0] for t in theta])
    inside = (theta > low) & (theta < high)
    assert np.all(torque[inside] == 0.0)
    assert np.all(torque[theta >= high] <= 0.0) and np.all(torque[theta <= low] >= 0.0)
    overtravel = np.maximum(theta - high, low - theta)
    assert np.all(np.abs(torque) <= k * np.maximum(overtravel, 0.0) + 1e-12)
    # Work of the torque out and back along theta (trapezoid): zero to the quadrature.
    work = np.trapezoid(torque, theta)
    assert abs(work) <= 1e-9 * np.abs(torque).max() * (theta[-1] - theta[0])
    # Slopes against central differences (with damping), in the onset and beyond it.
    for angle, speed in ((high + 0.3 * eps, 0.4), (high + 5 * eps, -0.1), (low - 2 * eps, 0.2)):
        value, d_theta, d_omega = end_stop.torque(low, high, k, p.stop_damping, eps, angle,
                                                  speed)
        h = 1e-4 * eps
        plus = end_stop.torque(low, high, k, p.stop_damping, eps, angle + h, speed)[0]
        minus = end_stop.torque(low, high, k, p.stop_damping, eps, angle - h, speed)[0]
        assert d_theta == pytest.approx((plus - minus) / (2 * h), rel=1e-5)
        plus = end_stop.torque(low, high, k, p.stop_damping, eps, angle, speed + 1e-6)[0]
        minus = end_stop.torque(low, high, k, p.stop_damping, eps, angle, speed - 1e-6)[0]
        assert d_omega == pytest.approx((plus - minus) / 2e-6, rel=1e-5)


def _circuit(terminal, current, speed, blocked=False):
    p = DRIVE
    return drive_part.circuit(p.resistance, p.inductance, p.back_emf_constant,
                              p.diode_voltage, current, speed, 0.0, False, terminal, blocked)


def test_terminal_circuits_against_their_equations() -> None:
    """Open: nothing flows; shorted: L di/dt = -R i - K_b w, so a motor turning at w
    settles at i = -K_b w / R and brakes with K_T K_b / R (0.59 N m s/rad at the motor
    with the paper's constants); diode: conducts only its own direction, blocks once its
    current has decayed (an event: :func:`protection.diode_guard`) until it is
    forward-biased again."""
    p = DRIVE
    assert _circuit(drive_part.OPEN, 3.0, 100.0)[:2] == (0.0, 0.0)
    speed = 80.0
    settled = -p.back_emf_constant * speed / p.resistance
    flowing, rate = _circuit(drive_part.SHORTED, settled, speed)[:2]
    assert flowing == settled and abs(rate) <= 1e-12 * abs(settled) / p.inductance
    braking = -p.torque_constant * settled / speed
    assert braking == pytest.approx(p.torque_constant * p.back_emf_constant / p.resistance)
    # A forward diode carries a positive current down through -V_f - R i - K_b w ...
    flowing, rate = _circuit(drive_part.DIODE_FORWARD, 2.0, 10.0)[:2]
    assert flowing == 2.0
    assert rate == pytest.approx((-p.diode_voltage - p.resistance * 2.0
                                  - p.back_emf_constant * 10.0) / p.inductance)
    # ... its current decaying through 0 under a back EMF that reverse-biases it, so the
    # diode's guard crosses 0 and it blocks: nothing flows, nothing changes ...
    bias = drive_part.diode_bias(p.diode_voltage, p.back_emf_constant, 10.0,
                                 drive_part.DIODE_FORWARD)
    r = p.resistance
    assert bias < 0.0 and protection.crossed(
        protection.DIODE, protection.diode_guard(True, 1e-3, bias, 1.0, r),
        protection.diode_guard(True, -1e-9, bias, 1.0, r))
    assert _circuit(drive_part.DIODE_FORWARD, 0.0, 10.0, blocked=True)[:2] == (0.0, 0.0)
    assert protection.diode_guard(False, 0.0, bias, 1.0, r) > 0.0    # and it stays blocked
    # ... and conducts again when the motor is driven backwards past V_f / K_b.
    bias = drive_part.diode_bias(p.diode_voltage, p.back_emf_constant, -10.0,
                                 drive_part.DIODE_FORWARD)
    assert bias == pytest.approx(-p.diode_voltage + p.back_emf_constant * 10.0)
    assert protection.diode_guard(False, 0.0, bias, 1.0, r) < 0.0
    # A conducting diode whose current a step takes a hair below 0 under that forward
    # bias does not block: its guard is the bias current.
    assert protection.diode_guard(True, -1e-12, bias, 1.0, r) == pytest.approx(bias / r)
    flowing, rate = _circuit(drive_part.DIODE_FORWARD, 0.0, -10.0)[:2]
    assert flowing == 0.0 and rate > 0.0
    assert _circuit(drive_part.DIODE_REVERSE, 0.0, 10.0)[1] < 0.0


def test_crossing_rules() -> None:
    assert protection.crossed(protection.LIMIT, 0.1, -1e-9)
    assert not protection.crossed(protection.LIMIT, -0.1, -0.2)
    assert protection.crossed(protection.CURRENT, -1.0, 0.5)
    assert protection.crossed(protection.CURRENT, 0.5, -1.0)
    assert protection.crossed(protection.SLIP, 0.0, -1e-6)
    assert protection.crossed(protection.STICK, 2.0, -1.0)
    assert protection.crossed(protection.DIODE, 0.0, -1e-12)     # from i = 0, the wrong way
    assert not protection.crossed(protection.DIODE, -1e-12, 1.0)
    assert not protection.crossed(protection.STICK, -0.5, 1.0)   # a slip from rest
    # Stick: slower than the regularisation speed and within the capacity, both.
    assert protection.stick_guard(0.5, 0.2, 1.0, 10.0) < 0.0
    assert protection.stick_guard(0.5, 0.2, -0.1, 10.0) > 0.0
    assert protection.stick_guard(0.5, 0.8, 1.0, 10.0) > 0.0
    # Hysteresis: within 2 % of the capacity a slipping shaft is not held again.
    assert protection.stick_guard(0.5, 0.2, 0.1, 10.0) > 0.0


def test_protection_values_are_checked() -> None:
    from switchtwin.errors import InputError

    with pytest.raises(InputError, match="limit_low"):
        dataclasses.replace(DRIVE, limit_low=2.0)          # beyond mid-travel
    with pytest.raises(InputError, match="stop_low"):
        dataclasses.replace(DRIVE, stop_low=0.1)           # a stop inside the travel
    # a point machine's end-of-stroke cut-off, 5 deg before each end of its travel
    dataclasses.replace(DRIVE, limit_low=0.087, limit_high=3.054)
    with pytest.raises(InputError, match="trip_current"):
        dataclasses.replace(DRIVE, trip_current=0.0)


# -- events on the switch ---------------------------------------------------------------
def test_a_frozen_sensor_ends_at_a_limit_switch_not_hundreds_of_amperes() -> None:
    """B1M1's angle sensor freezes mid-throw: its controller drives the cam on at the speed
    limit, the limit switch 3 deg beyond the travel opens the drive and the cam coasts
    into its end stop.  The current stays within the controller's 19 A limit and the
    overtravel within what the stop's stiffness allows for the cam's energy."""
    scenario = forward(faults=(SensorFreeze("B1M1", 1.5),))
    run = run_scenario(DESIGN, scenario)
    result = run.result
    assert "limit switch B1M1" in result.attrs["events"]
    current = result.signal("current", drive="B1M1")
    assert np.abs(result.dataset["current"]).max() <= 20.0
    cut = float(result.attrs["events"].split("limit switch B1M1 at ")[1].split(" s")[0])
    # The label gives the event time to 0.1 ms (rounded): the samples after the rounding's
    # reach, 5e-5 s, are the ones after the event.
    after = result.time > cut + 5e-5
    assert np.all(current[after] == 0.0)
    angle = result.signal("cam_angle", drive="B1M1")
    assert math.degrees(angle[result.time <= cut].max()) <= 183.0 + 0.05
    # Beyond the stop: the drive's kinetic energy at the cut (rotor through the gear and
    # cam) bounds the stop's strain energy k d^2 / 2.
    speed = result.signal("cam_speed", drive="B1M1")
    energy = 0.5 * (DRIVE.rotor_inertia * DRIVE.gear_ratio**2 + DRIVE.cam_inertia) * (
        np.abs(speed).max() ** 2)
    depth = math.sqrt(2 * energy / DRIVE.stop_stiffness) + DRIVE.stop_smoothing
    assert angle.max() <= DRIVE.stop_high + depth


def test_limit_switch_event_is_the_same_on_both_paths() -> None:
    scenario = forward(faults=(SensorFreeze("B1M1", 1.5),))
    fast = run_scenario(DESIGN, scenario).result
    reference = run_scenario(DESIGN, scenario, REFERENCE).result

    def moment(result):
        return float(result.attrs["events"].split("limit switch B1M1 at ")[1].split(" s")[0])

    assert abs(moment(fast) - moment(reference)) <= 1e-3
    # On the output grid (the event samples sit where each path located the event), to
    # 0.1 % of the runaway's travel, the fast path's accuracy on runaways (test_fast.py).
    grid = [np.abs(r.time / 1e-3 - np.round(r.time / 1e-3)) < 1e-6 for r in (fast, reference)]
    ours = fast.signal("cam_angle", drive="B1M1")[grid[0]]
    truth = reference.signal("cam_angle", drive="B1M1")[grid[1]]
    assert np.abs(ours - truth).max() <= 1e-3 * np.ptp(truth)


def test_over_current_trip_opens_the_drive_after_its_time() -> None:
    """With the trip set at 6 A for 20 ms, the throw's currents (about 9-12 A at B1) trip
    the drives: each trips 20 ms after its current first exceeds 6 A, and carries no
    current after; with a 10-s trip time nothing trips."""
    design = with_drive(trip_current=6.0, trip_time=0.02)
    result = run_scenario(design, forward()).result
    events = result.attrs["events"]
    over = [d for d in result.drives
            if np.abs(result.signal("current", drive=d)).max() > 6.0]
    assert "B1M1" in over and "B1M2" in over            # twins: they cross together
    for drive in over:
        current = result.signal("current", drive=drive)
        tripped = [e for e in events.split("; ") if "over-current trip" in e and drive in e]
        assert tripped, (drive, events)
        moment = float(tripped[0].split(" at ")[1].split(" s")[0])
        # The trip comes 20 ms after the current last rose above 6 A (a current hovering
        # at the level restarts the timer each time it dips under it), to the 1-ms samples.
        above = np.abs(current) > 6.0
        rises = result.time[1:][above[1:] & ~above[:-1]]
        start = rises[rises < moment][-1]
        assert np.all(above[(result.time >= start) & (result.time < moment - 1e-4)])
        assert abs(moment - (start + 0.02)) <= 1.5e-3
        # (the event's time is printed to 0.1 ms: its samples lie within that of it)
        assert np.all(current[result.time > moment + 1e-4] == 0.0)
    patient = with_drive(trip_current=6.0, trip_time=10.0)
    assert "over-current" not in run_scenario(patient, forward()).result.attrs["events"]


@pytest.mark.parametrize("terminal", ["short", "diode"])
def test_power_loss_terminal_models(terminal) -> None:
    """B1 loses power mid-throw.  Shorted, its drives carry a generated current that
    brakes them (opposite to the speed); with a freewheel diode the current keeps its
    direction and decays; open, nothing flows."""
    fault = PowerLoss((), 1.8, bearer="B1", terminal=terminal)
    result = run_scenario(DESIGN, forward(faults=(fault,))).result
    after = result.time > 1.8 + 1e-9
    current = result.signal("current", drive="B1M1")[after]
    speed = result.signal("motor_speed", drive="B1M1")[after]
    if terminal == "short":
        # Shorted, the motor is a generator into its own resistance: it takes mechanical
        # power (K_b i w_M < 0 on the whole) and, once the powered current has decayed
        # (L / R = 5 ms: after 30 ms), its current stays within what the back EMF drives
        # through R, K_b max|w_M| / R (L di/dt = -R i - K_b w_M).
        p = DESIGN.drive_parameters("B1M1")
        time = result.time[after]
        generated = np.trapezoid(p.back_emf_constant * current * speed, time)
        assert generated < -1.0
        settled = time > 1.8 + 0.03
        limit = p.back_emf_constant * np.abs(speed).max() / p.resistance
        assert np.abs(current[settled]).max() <= limit
        assert np.abs(current).max() > 1.0
    else:
        before = result.signal("current", drive="B1M1")[~after][-1]
        assert np.all(np.sign(current[np.abs(current) > 1e-9]) == np.sign(before))
    open_run = run_scenario(DESIGN, forward(faults=(PowerLoss((), 1.8, bearer="B1"),))).result
    assert np.all(open_run.signal("current", drive="B1M1")[open_run.time > 1.8 + 1e-9] == 0.0)


def test_the_brake_holds_without_creep_and_slips_above_its_capacity() -> None:
    """B1 loses power with its brake engaged: once its motors stop, the brake holds them
    (stick) and the motor angle does not move at all while it holds, under the torque the
    rails put on it (the tanh law it replaces crept ~0.8 deg/s at the cam).  A brake
    weaker than that torque slips."""
    scenario = forward(duration=4.0, faults=(PowerLoss((), 1.8, bearer="B1"),), brake=True)
    result = run_scenario(DESIGN, scenario).result
    events = result.attrs["events"]
    assert "brake holds B1M1" in events, events
    held = [e for e in events.split("; ") if e.startswith("brake holds B1M1")][0]
    moment = float(held.split(" at ")[1].split(" s")[0]) if " at " in held else 1.8
    window = result.time > moment + 1e-9
    motor = result.signal("motor_angle", drive="B1M1")[window]
    assert np.ptp(motor) == 0.0
    holding = np.abs(result.signal("friction_torque", drive="B1M1")[window])
    capacity = DRIVE.brake_torque + DRIVE.gearhead_coulomb_torque
    assert holding.max() <= capacity * (1 + 1e-9)
    assert holding.max() > 0.05 * capacity                 # it does hold something
    weak = dataclasses.replace(DESIGN, drive=dataclasses.replace(
        DRIVE, brake_torque=0.1 * holding.max()), drives=())
    weak_run = run_scenario(weak, scenario).result
    # The weak brake slips under the rails' torque: its shaft turns while it carries
    # exactly its capacity (it slides; on its supported rails it is dragged from the cut
    # on, and holds only where the rails stop pushing).
    weak_capacity = weak.drive.brake_torque + weak.drive.gearhead_coulomb_torque
    after = weak_run.time > 1.8 + 1e-3
    friction = np.abs(weak_run.signal("friction_torque", drive="B1M1")[after])
    speed = np.abs(weak_run.signal("motor_speed", drive="B1M1")[after])
    sliding = (friction >= weak_capacity * (1 - 1e-9)) & (speed > 1.0)
    assert np.count_nonzero(sliding) > 10
    assert friction.max() <= weak_capacity * (1 + 1e-9)


def test_a_limit_switch_opens_only_the_direction_of_travel() -> None:
    """The frozen-sensor drive cut beyond the top of its travel is re-armed by the return
    command at 6 s (a limit switch opens the outward direction only): it then carries
    current again and its cam comes back inside the travel."""
    scenario = dataclasses.replace(load_scenario("normal"),
                                   faults=(SensorFreeze("B1M1", 1.5),))
    result = run_scenario(DESIGN, scenario).result
    events = result.attrs["events"]
    assert "limit switch B1M1 at" in events and "limit switch re-armed B1M1 at 6.0000 s" in events
    after = result.time > 6.0 + 1e-9
    assert np.abs(result.signal("current", drive="B1M1")[after]).max() > 1.0
    angle = result.signal("cam_angle", drive="B1M1")
    assert angle[after][-1] < DRIVE.limit_high - 0.1
