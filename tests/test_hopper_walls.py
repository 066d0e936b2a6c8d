"""The hopper-walls contact law (parts/hopper_walls.py) against independent truths.

Truths used:
- its forces are the gradient of its potential (central differences of V, step 1e-8 m,
  to 1e-5 of the force scale) and its analytic derivatives are central differences of
  its forces (to 1e-5 of the stiffness);
- a force from a potential does no net work on a closed path: F . dp integrated by the
  trapezoidal rule (16 000 segments) around loops that cross the floor's edge, a wall's
  face and lower edge, both walls right through, and into the hopper from its side, is
  zero to the quadrature's error (second order: at most 2/3 of the change from 8000
  segments, which a non-zero loop work would not be, and below 1e-6 of the loop's
  absolute work), while the earlier pin-in-slot law, not from a potential, does about a
  hundred percent of it on the loops that cross its fades;
- damping only removes energy: F_d . v_rel >= 0 (F_d: the force on the hopper less its
  elastic part, v_rel: the pin's velocity relative to the node) on 20 000 random states;
- bounded: on a dense grid of cam angles over 0-720 deg (2 deg) and hopper positions over
  its travel (lateral 0 to the throw, vertical 0 to the lift, 2 mm steps), |F| stays
  below k_floor w / 2 + k_walls (s - g + eps / 2) / 2, the stiffnesses times the
  solids' half thicknesses (the pin is in at most one wall);
- the geometry, in closed form: beside the hopper nothing; in the slot exactly
  k_lateral offset both ways; below the walls' lower edge nothing; under the floor
  beside the slot k_vertical ramp(penetration) upwards;
- C1: along lines that cross every face, edge and corner, the largest change of the
  analytic Jacobian between neighbouring points halves when the spacing halves (a jump
  would not shrink).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from switchtwin.design import load_design
from switchtwin.parts import cam
from switchtwin.parts import hopper_walls as hw
from switchtwin.parts.hopper_walls import HopperWalls
from switchtwin.parts.pin_in_slot import PinInSlot
from switchtwin.parts.smooth import ramp

DESIGN = load_design()
LAW: HopperWalls = DESIGN.contact
PIN = PinInSlot(**{key: getattr(LAW, key) for key in (
    "stiffness_vertical", "damping_vertical", "stiffness_lateral", "damping_lateral",
    "engagement_depth", "slot_half_width", "hopper_width", "edge_fade", "smoothing")})
MM = 1e-3
RNG = np.random.default_rng(20261216)


def all_outputs(law: HopperWalls, offset, penetration, offset_rate=0.0, penetration_rate=0.0):
    """The compiled law's ten outputs (forces, then their derivatives)."""
    return np.array(hw.force(*law.parameters(), offset, penetration, offset_rate,
                             penetration_rate))


def test_the_bundled_design_uses_it() -> None:
    assert isinstance(LAW, HopperWalls)
    assert LAW.name == "hopper-walls"


def test_forces_are_the_gradient_of_the_potential_and_derivatives_are_exact() -> None:
    h = 1e-8
    worst_gradient, worst_jacobian = 0.0, 0.0
    for _ in range(3000):
        o, p = RNG.uniform(-40 * MM, 40 * MM), RNG.uniform(-15 * MM, 35 * MM)
        rates = RNG.normal(0.0, 0.3, 2)
        elastic = all_outputs(LAW, o, p)
        grad = [(LAW.potential(o + h, p) - LAW.potential(o - h, p)) / (2 * h),
                (LAW.potential(o, p + h) - LAW.potential(o, p - h)) / (2 * h)]
        worst_gradient = max(worst_gradient,
                             np.abs(np.array(grad) - elastic[:2]).max() / 1e3)
        value = all_outputs(LAW, o, p, *rates)
        for j, step in enumerate(np.eye(4) * h):
            plus = all_outputs(LAW, o + step[0], p + step[1], *(rates + step[2:]))
            minus = all_outputs(LAW, o - step[0], p - step[1], *(rates - step[2:]))
            for axis in range(2):
                numeric = (plus[axis] - minus[axis]) / (2 * h)
                scale = LAW.stiffness_lateral if j < 2 else LAW.damping_lateral
                worst_jacobian = max(worst_jacobian,
                                     abs(value[2 + 4 * axis + j] - numeric) / scale)
    print(f"gradient of V vs force: {worst_gradient:.2e} kN; Jacobian: {worst_jacobian:.2e}"
          f" of the stiffness (damping for the rate columns)")
    assert worst_gradient <= 1e-5
    assert worst_jacobian <= 1e-5


def _circle(centre, radius):
    def path(t):
        return (centre[0] + radius * np.cos(2 * np.pi * t),
                centre[1] + radius * np.sin(2 * np.pi * t))
    return path


def _rectangle(low, high):
    corners = np.array([low, (high[0], low[1]), high, (low[0], high[1]), low])

    def path(t):
        s = 4 * t
        k = np.minimum(s.astype(int), 3)
        points = corners[k] + (corners[k + 1] - corners[k]) * (s - k)[:, None]
        return points[:, 0], points[:, 1]
    return path


LOOPS = {
    "around the floor's edge": _circle((30 * MM, 0.0), 3 * MM),
    "around a wall's lower edge": _circle((2 * MM, -10 * MM), 3 * MM),
    "through both walls and under the floor": _rectangle((-15 * MM, -12 * MM),
                                                         (12 * MM, 1 * MM)),
    "round the slot's centre": _circle((0.0, -0.2 * MM), 1.5 * MM),
    "into the hopper from its side": _rectangle((20 * MM, -3 * MM), (45 * MM, 20 * MM)),
}


def loop_work(law, path, segments=16000) -> tuple[float, float]:
    """Net work of the elastic force around the closed ``path`` [J] (trapezoidal rule),
    and the sum of the absolute work of its segments [J]."""
    y, z = path(np.arange(segments + 1) / segments)
    fy, fz = law.force(y, z, np.zeros_like(y), np.zeros_like(y))
    pieces = (0.5 * (fy[1:] + fy[:-1]) * np.diff(y) + 0.5 * (fz[1:] + fz[:-1]) * np.diff(z))
    return float(pieces.sum()), float(np.abs(pieces).sum())


@pytest.mark.parametrize("name", list(LOOPS))
def test_no_net_work_on_a_closed_path(name) -> None:
    work, scale = loop_work(LAW, LOOPS[name])
    coarse, _ = loop_work(LAW, LOOPS[name], 8000)
    earlier, earlier_scale = loop_work(PIN, LOOPS[name])
    print(f"{name}: hopper-walls {work:+.2e} J (8000 segments: {coarse:+.2e}) of "
          f"{scale:.3g} J; pin-in-slot {earlier:+.3g} J of {earlier_scale:.3g} J")
    assert scale > 1.0                                  # the loop does meet the hopper
    assert closed_to_quadrature(work, coarse, scale)


def closed_to_quadrature(work: float, coarse: float, scale: float) -> bool:
    """Whether a loop's work [J] is zero to its trapezoidal rule's error: at most 2/3 of
    its change from half the segments (the error of a second-order rule is 1/3 of it),
    plus round-off, and below 1e-6 of the loop's absolute work ``scale``."""
    return (abs(work) <= 2.0 / 3.0 * abs(coarse - work) + 1e-12 * scale
            and abs(work) <= 1e-6 * scale)


def test_the_check_would_catch_a_law_not_from_a_potential() -> None:
    for name in ("around the floor's edge", "around a wall's lower edge",
                 "into the hopper from its side"):
        work, scale = loop_work(PIN, LOOPS[name])
        coarse, _ = loop_work(PIN, LOOPS[name], 8000)
        assert not closed_to_quadrature(work, coarse, scale), name
        assert abs(work) >= 0.5 * scale, name


def test_damping_only_removes_energy_and_the_floor_never_pulls() -> None:
    n = 20000
    o, p = RNG.uniform(-40 * MM, 40 * MM, n), RNG.uniform(-15 * MM, 35 * MM, n)
    vy, vz = RNG.normal(0.0, 0.5, n), RNG.normal(0.0, 0.5, n)
    fy, fz = LAW.force(o, p, vy, vz)
    ey, ez = LAW.force(o, p, 0 * o, 0 * o)
    power = (fy - ey) * vy + (fz - ez) * vz          # removed from the relative motion
    scale = (np.hypot(fy, fz) + np.hypot(ey, ez)) * np.hypot(vy, vz)
    assert power.min() >= -1e-12 * scale.max()
    assert (power > 0).sum() > n / 20                 # the contact is met and damped
    # Pressing up into the floor beside the slot (nearer its underside than its sides) only
    # the floor acts: its force points up, whatever the rates (the damping is limited so
    # that it never pulls).
    beside = ((np.abs(o) > LAW.slot_half_width + LAW.edge_fade) & (p > 0)
              & (p < 0.5 * LAW.hopper_width - np.abs(o) - LAW.edge_fade))
    assert beside.sum() > 100
    assert fz[beside].min() > 0.0


@pytest.mark.parametrize("bearer", ["B1", "B2", "B3"])
def test_forces_are_bounded_for_every_cam_angle_and_hopper_position(bearer) -> None:
    spec = next(d for d in DESIGN.drives if d.bearer == bearer)
    lateral, vertical = DESIGN.cam_radii(spec)
    theta = np.deg2rad(np.arange(0.0, 720.0 + 1e-9, 2.0))
    hopper_y = np.arange(0.0, 2 * lateral + 1e-9, 2 * MM)
    hopper_z = np.arange(0.0, vertical + 1e-9, 2 * MM)
    t, y, z = np.meshgrid(theta, hopper_y, hopper_z, indexing="ij")
    py, pz = cam.pin_position(t, lateral, DESIGN.cam_clearance, vertical)
    offset, penetration = (py - y).ravel(), (pz - z).ravel()
    zero = np.zeros_like(offset)
    fy, fz = LAW.force(offset, penetration, zero, zero)
    largest = np.hypot(fy, fz).max()
    bound = LAW.force_bound
    assert bound == pytest.approx(
        0.5 * LAW.stiffness_vertical * LAW.hopper_width + 0.5 * LAW.stiffness_lateral
        * (LAW.slot_half_width - LAW.slot_clearance + 0.5 * LAW.smoothing))
    earlier = np.hypot(*PIN.force(offset, penetration, zero, zero)).max()
    print(f"{bearer}: {offset.size} states, largest |F| {largest / 1e3:.1f} kN, bound "
          f"{bound / 1e3:.1f} kN (pin-in-slot on the same grid: {earlier / 1e3:.1f} kN)")
    assert largest <= bound
    assert largest >= 0.5 * bound                      # the grid reaches deep states


def test_geometry_in_closed_form() -> None:
    law = LAW
    half, slot, depth = 0.5 * law.hopper_width, law.slot_half_width, law.engagement_depth
    rates = RNG.normal(0.0, 0.5, (2, 400))
    # Beside the hopper (outside its width): nothing, at any height and rate.
    o = np.concatenate([RNG.uniform(half, 0.2, 200), -RNG.uniform(half, 0.2, 200)])
    p = RNG.uniform(-0.03, 0.08, 400)
    fy, fz = law.force(o, p, *rates)
    assert np.all(fy == 0.0) and np.all(fz == 0.0)
    # Below the walls' lower edge: nothing.
    o = RNG.uniform(-0.2, 0.2, 400)
    p = RNG.uniform(-0.1, -depth, 400)
    fy, fz = law.force(o, p, *rates)
    assert np.all(fy == 0.0) and np.all(fz == 0.0)
    # In the slot under the floor, clear of the rounding of the walls' lower corners: the
    # walls drive the hopper both ways, exactly k offset (the walls' onsets overlap), and
    # the floor is not touched.
    o = np.linspace(-3 * MM, 3 * MM, 61)
    for p in (-0.5 * MM, -2 * MM, -depth + law.edge_fade + 3.1 * MM):
        fy, fz = law.force(o, np.full(o.size, p), 0 * o, 0 * o)
        np.testing.assert_allclose(fy, law.stiffness_lateral * o, rtol=1e-12, atol=1e-9)
        assert np.all(fz == 0.0)
    # Under the floor beside the slot: the floor holds the rail up, k ramp(p).
    for o in (-20 * MM, 20 * MM):
        for p in (0.01 * MM, 0.1 * MM, 0.5 * MM):
            fy, fz = law.force(np.array([o]), np.array([p]), np.zeros(1), np.zeros(1))
            assert fy[0] == 0.0
            assert fz[0] == pytest.approx(law.stiffness_vertical * ramp(p, law.smoothing)[0],
                                          rel=1e-12)


LINES = {
    "across the hopper just under its underside": ((-35 * MM, 0.01 * MM), (35 * MM, 0.01 * MM)),
    "across the hopper inside it": ((-35 * MM, 3 * MM), (35 * MM, 3 * MM)),
    "down a wall through its lower edge": ((1 * MM, 2 * MM), (1 * MM, -12 * MM)),
    "diagonally through the floor's corner": ((25 * MM, -2 * MM), (33 * MM, 4 * MM)),
    "through a wall's outer face and its middle": ((3 * MM, -4 * MM), (14 * MM, -4.5 * MM)),
}


@pytest.mark.parametrize("name", list(LINES))
def test_forces_are_c1(name) -> None:
    """The analytic Jacobian is continuous along the line: its largest change between
    neighbours halves with the spacing (a jump in it would stay)."""
    (y0, z0), (y1, z1) = LINES[name]
    jumps = []
    for n in (40001, 80001):
        s = np.linspace(0.0, 1.0, n)
        o, p = y0 + (y1 - y0) * s, z0 + (z1 - z0) * s
        rate = np.full(n, 0.05)
        values = np.vectorize(hw.force, otypes=[float] * 10)(*LAW.parameters(), o, p, rate,
                                                             -rate)
        jacobian = np.array(values[2:])
        jumps.append(np.abs(np.diff(jacobian, axis=1)).max())
    print(f"{name}: largest Jacobian change {jumps[0]:.3g} -> {jumps[1]:.3g} N/m")
    assert jumps[0] > 0.0                               # the line meets the hopper
    assert jumps[1] <= 0.6 * jumps[0]


def test_parameters_are_checked() -> None:
    with pytest.raises(ValueError, match="contact.slot_clearance"):
        dataclasses.replace(LAW, slot_clearance=LAW.slot_half_width)
    with pytest.raises(ValueError, match="contact.hopper_width"):
        dataclasses.replace(LAW, hopper_width=0.0)
    with pytest.raises(ValueError, match="contact.damping_lateral"):
        dataclasses.replace(LAW, damping_lateral=-1.0)
