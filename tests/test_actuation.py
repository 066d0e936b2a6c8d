"""Cam kinematics, drive dynamics and contact laws, each against an independent truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from switchtwin.design import load_design
from switchtwin.parts import cam
from switchtwin.parts import drive as drive_part
from switchtwin.parts.deck import DeckSupport
from switchtwin.parts.drive import free_steady_state
from switchtwin.parts.paper_contact import PaperLaw
from switchtwin.parts.pin_in_slot import PinInSlot
from tests.numpy_switch import linear_drive_matrices

DESIGN = load_design()
# No Coulomb friction and no end stops (a free drive turns its cam on and on).
FRICTIONLESS = dataclasses.replace(DESIGN.drive, gearhead_coulomb_torque=0.0,
                                   stop_stiffness=0.0, stop_damping=0.0)
RNG = np.random.default_rng(20261212)


# -- cam -------------------------------------------------------------------------------
def test_pin_moves_on_the_semicircle() -> None:
    r, c = 0.0666, 0.0005
    y, z = cam.pin_position(np.array([0.0, np.pi / 2, np.pi]), r, c)
    np.testing.assert_allclose(y, [0.0, r, 2 * r], atol=1e-15)
    np.testing.assert_allclose(z, [-c, r - c, -c], atol=1e-15)
    theta = RNG.uniform(0, np.pi, 50)
    y, z = cam.pin_position(theta, r, c)
    np.testing.assert_allclose((y - r) ** 2 + (z + c) ** 2, r**2, rtol=1e-12)


def test_jacobian_matches_finite_differences_and_torque_is_virtual_work() -> None:
    r = 0.0562
    theta = RNG.uniform(-0.5, 3.5, 40)
    h = 1e-7
    y1, z1 = cam.pin_position(theta + h, r)
    y0, z0 = cam.pin_position(theta - h, r)
    dy, dz = cam.pin_jacobian(theta, r)
    np.testing.assert_allclose(dy, (y1 - y0) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(dz, (z1 - z0) / (2 * h), rtol=1e-6, atol=1e-9)
    fy, fz = RNG.normal(0, 1000, 40), RNG.uniform(0, 3000, 40)
    work = fy * (y1 - y0) + fz * (z1 - z0)            # work of f over d(theta) = 2h
    np.testing.assert_allclose(cam.load_torque(fy, fz, theta, r) * 2 * h, work, rtol=1e-6,
                               atol=1e-9)


# -- drive -----------------------------------------------------------------------------
def drive_rates(parameters, y, voltage, load_torque=0.0, powered=True, brake=False,
                jammed=False, terminal=drive_part.OPEN, stuck=False):
    """The compiled drive equations (parts/drive.py), its five rates."""
    return np.array(drive_part.rates(*parameters.packed()[:drive_part.N_RATE_PARAMETERS], *y,
                                     voltage, load_torque, powered, brake, jammed, terminal,
                                     stuck)[:5])


def drive_rhs(voltage: float, parameters=FRICTIONLESS):
    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return drive_rates(parameters, y, voltage)
    return rhs


def test_free_drive_reaches_the_analytical_steady_state() -> None:
    # The paper's cam damping leaves the gearhead-cam mode ringing for seconds
    # (zeta ~ 2e-4); a larger B_C damps it, and the steady state depends on B_C too.
    drive = dataclasses.replace(FRICTIONLESS, cam_damping=0.5)
    voltage = 48.0
    solution = solve_ivp(drive_rhs(voltage, drive), (0, 1.0), np.zeros(5), method="Radau",
                         rtol=1e-10, atol=1e-12)
    speed, current = free_steady_state(drive, voltage)
    assert solution.y[2, -1] == pytest.approx(speed, rel=1e-6)
    assert solution.y[0, -1] == pytest.approx(current, rel=1e-6)
    assert solution.y[4, -1] == pytest.approx(speed / drive.gear_ratio, rel=1e-6)
    print(f"steady speed {speed:.3f} rad/s, current {current:.4f} A")


def test_free_drive_follows_its_linear_model() -> None:
    """The nonlinear right-hand side, integrated, equals expm of the linear model."""
    A, B, _ = linear_drive_matrices(FRICTIONLESS)
    voltage = 24.0
    solution = solve_ivp(drive_rhs(voltage), (0, 0.05), np.zeros(5), method="Radau",
                         rtol=1e-11, atol=1e-13, dense_output=True)
    augmented = np.zeros((6, 6))
    augmented[:5, :5], augmented[:5, 5] = A, B * voltage
    for t in (0.002, 0.005, 0.01, 0.03):
        exact = (expm(augmented * t) @ np.r_[np.zeros(5), 1.0])[:5]
        np.testing.assert_allclose(solution.sol(t), exact, rtol=1e-6,
                                   atol=1e-9 * np.abs(exact).max())


def test_time_constants_match_the_rigid_motor_formula() -> None:
    """The slow eigenvalue pair of the 5-state drive equals the classical 2-state DC motor
    with the cam inertia reflected through the gear (the gearhead mode is far faster)."""
    p = FRICTIONLESS
    A, _, _ = linear_drive_matrices(p)
    eigenvalues = np.linalg.eigvals(A)
    n = p.gear_ratio
    inertia = p.rotor_inertia + p.cam_inertia / n**2
    damping = p.rotor_damping + p.cam_damping / n**2
    rigid = np.roots([1.0, p.resistance / p.inductance + damping / inertia,
                      (p.resistance * damping + p.torque_constant * p.back_emf_constant)
                      / (p.inductance * inertia)])
    slow = eigenvalues[np.argsort(np.abs(eigenvalues))][1:3]      # skip the angle's zero
    np.testing.assert_allclose(np.sort_complex(slow), np.sort_complex(rigid), rtol=0.01)
    fast = eigenvalues[np.argmax(np.abs(eigenvalues.imag))]
    assert 2500 < abs(fast.imag) < 5000                          # the gearhead-cam mode
    print(f"electrical/mechanical pair {rigid}, gearhead-cam mode {fast:.0f} 1/s")


def test_unpowered_drive_keeps_zero_current() -> None:
    state = np.array([0.0, 3.0, 150.0, 0.15, 7.5])
    derivative = drive_rates(DESIGN.drive, state, 110.0, 5.0, powered=False)
    assert derivative[0] == 0.0
    assert derivative[2] < 0.0                                   # friction slows it


# -- contact laws --------------------------------------------------------------------------
#: The pin-in-slot law with the bundled design's contact values (its default is hopper-walls,
#: tested in tests/test_hopper_walls.py).
PIN = PinInSlot(**{key: getattr(DESIGN.contact, key) for key in (
    "stiffness_vertical", "damping_vertical", "stiffness_lateral", "damping_lateral",
    "engagement_depth", "slot_half_width", "hopper_width", "edge_fade", "smoothing")})
PAPER = PaperLaw(1e7, 1e4, 1e7, 1e4)
DECK = DESIGN.deck


@pytest.mark.parametrize("law", [PIN, PAPER], ids=["pin-in-slot", "paper"])
def test_pin_force_is_never_tensile(law) -> None:
    offset = RNG.uniform(-0.05, 0.05, 20000)
    penetration = RNG.uniform(-0.02, 0.002, 20000)
    rates = RNG.normal(0, 0.5, (2, 20000))
    _, vertical = law.force(offset, penetration, *rates)
    assert vertical.min() >= 0.0
    assert vertical.max() > 0.0


def test_deck_force_is_never_tensile() -> None:
    height = RNG.uniform(-0.002, 0.01, 20000)
    assert DECK.force(height, RNG.normal(0, 1.0, 20000)).min() >= 0.0
    assert DECK.force(np.array([-1e-3]), np.array([0.0]))[0] == pytest.approx(
        DECK.stiffness * (1e-3 - DECK.smoothing / 2))


def test_slot_drives_both_ways_and_fades_with_height() -> None:
    offset = np.array([-0.002, 0.002])
    lateral, _ = PIN.force(offset, np.zeros(2), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(lateral, PIN.stiffness_lateral * offset)
    heights = np.linspace(0.0, 1.2 * PIN.engagement_depth, 200)
    lateral, _ = PIN.force(np.full(200, 0.002), -heights, np.zeros(200), np.zeros(200))
    assert np.all(np.diff(lateral) <= 1e-9)                      # fades monotonically
    assert lateral[heights >= PIN.engagement_depth].max() == 0.0
    # C1 fade: no jump in force between neighbouring heights.
    assert np.abs(np.diff(lateral)).max() < 0.02 * lateral[0]


def test_pin_outside_the_hopper_cannot_touch_it() -> None:
    offset = np.array([0.0, 0.5 * PIN.hopper_width + 1e-4])
    lateral, vertical = PIN.force(offset, np.full(2, 1e-3), np.zeros(2), np.zeros(2))
    assert vertical[0] > 0.0 and vertical[1] == 0.0 and lateral[1] == 0.0


def test_paper_law_switches_off_when_it_would_pull() -> None:
    lateral, vertical = PAPER.force(np.array([0.01, 0.01]), np.array([1e-4, 1e-4]),
                                    np.zeros(2), np.array([0.0, -1.0]))
    assert vertical[0] > 0 and lateral[0] > 0
    assert vertical[1] == 0.0 and lateral[1] == 0.0


def test_deck_type_checks() -> None:
    with pytest.raises(ValueError, match="deck.stiffness"):
        DeckSupport(0.0, 1.0, 1e-5)
    with pytest.raises(ValueError, match="contact.hopper_width"):
        dataclasses.replace(PIN, hopper_width=-1.0)
    assert isinstance(PIN, PinInSlot)
