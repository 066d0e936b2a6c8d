"""Margins of every live loop at once: single-loop margins and the multi-loop disk margin.

Independent truths: closed-form loops (a constant gain, k / (s + 1)^3, a 2x2 constant
loop whose structured singular value is known), python-control's own SISO
``disk_margins`` and ``stability_margins``, the single-drive linearisation of
:func:`linearise_loop` (another cut of the same switch), and the bounds a disk margin
must obey (no larger than the classical margins of any one of its loops).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from switchtwin.control.margins import (
    DiskMargins,
    crossing_margins,
    disk_margins,
    linearise_loop,
    linearise_loops,
    single_loop,
    structured_norm,
)
from switchtwin.design import load_design

DESIGN = load_design()
GRID = np.logspace(-2, 3, 2000)


@pytest.mark.parametrize("gain", [0.3, 2.0, 5.0])
def test_disk_margin_of_a_constant_gain_is_the_closed_form(gain) -> None:
    """L = a: S - 1/2 = (1 - a) / (2 (1 + a)), so alpha = 2 (1 + a) / |1 - a| (exact)."""
    response = np.full(GRID.size, gain, dtype=complex)
    disk = disk_margins(response, GRID)
    assert disk.alpha == pytest.approx(2 * (1 + gain) / abs(1 - gain), rel=1e-12)
    reference = control.disk_margins(control.tf([gain], [1]), GRID)
    assert disk.alpha == pytest.approx(float(reference[0]), rel=1e-12)


def test_siso_disk_margins_are_python_controls() -> None:
    """A third-order loop: alpha, the disk gain and phase margins as control.disk_margins
    gives them on the same grid (its SISO form needs no slycot)."""
    loop = control.tf([4.0], [1, 3, 3, 1])
    response = loop(1j * GRID)
    ours = disk_margins(response, GRID)
    alpha, gain, phase = control.disk_margins(loop, GRID)
    assert ours.alpha == pytest.approx(float(alpha), rel=1e-12)
    assert ours.gain_margin_db == pytest.approx(float(gain), rel=1e-10)
    assert ours.phase_margin_deg == pytest.approx(float(phase), rel=1e-10)


def test_crossing_margins_of_k_over_s_plus_1_cubed_are_the_closed_form() -> None:
    """L = k / (s + 1)^3: phase crossover at sqrt(3) rad/s, GM = 8 / k; gain crossover
    at sqrt(k^(2/3) - 1), PM = 180 - 3 atan(w_gc).  Brent's method on the exact L:
    tolerance 1e-9."""
    k = 4.0
    loop = control.tf([k], [1, 3, 3, 1])
    margins = crossing_margins(lambda w: complex(loop(1j * w)), GRID, loop(1j * GRID))
    crossover = np.sqrt(k ** (2 / 3) - 1)
    assert margins.phase_crossover == pytest.approx(np.sqrt(3), rel=1e-9)
    assert margins.gain_margin_db == pytest.approx(20 * np.log10(8 / k), rel=1e-9)
    assert margins.gain_crossover == pytest.approx(crossover, rel=1e-9)
    assert margins.phase_margin_deg == pytest.approx(180 - 3 * np.rad2deg(np.arctan(crossover)),
                                                     rel=1e-9)
    _, phase, _, _, _, _ = control.stability_margins(loop)
    assert margins.phase_margin_deg == pytest.approx(phase, rel=1e-6)


@pytest.mark.parametrize(("a", "b"), [(0.5, 0.2), (3.0, 0.05), (0.1, 0.1)])
def test_structured_norm_of_a_coupled_constant_loop(a, b) -> None:
    """L = [[0, a], [b, 0]], c = sqrt(a b) < 1: D-scaling equalises the couplings, and the
    balanced S - I/2 has mu = 1 / (1 - c) - 1/2 (two blocks: the D-scaled bound is exact),
    so alpha = 2 (1 - c) / (1 + c).  Unscaled sigma_max is larger when a != b.
    Tolerance 1e-6: Nelder-Mead's."""
    loop = np.array([[0.0, a], [b, 0.0]], dtype=complex)
    balanced = np.linalg.inv(np.eye(2) + loop) - 0.5 * np.eye(2)
    c = np.sqrt(a * b)
    assert structured_norm(balanced) == pytest.approx(1 / (1 - c) - 0.5, rel=1e-6)
    few = GRID[::400]            # a constant loop: every frequency is the worst
    disk = disk_margins(np.broadcast_to(loop, (few.size, 2, 2)), few)
    assert disk.alpha == pytest.approx(2 * (1 - c) / (1 + c), rel=1e-6)
    if a != b:
        assert np.linalg.svd(balanced, compute_uv=False)[0] > structured_norm(balanced) * 1.01


def test_decoupled_loops_have_the_smallest_single_loop_disk_margin() -> None:
    """diag(L1, L2): independent perturbations of two independent loops; the disk margin is
    the smaller one's."""
    first, second = control.tf([4.0], [1, 3, 3, 1]), control.tf([1.0], [1, 1, 0])
    one, two = first(1j * GRID), second(1j * GRID)
    both = np.zeros((GRID.size, 2, 2), dtype=complex)
    both[:, 0, 0], both[:, 1, 1] = one, two
    expected = min(disk_margins(one, GRID).alpha, disk_margins(two, GRID).alpha)
    assert disk_margins(both, GRID).alpha == pytest.approx(expected, rel=1e-6)


def test_disk_from_alpha() -> None:
    """The balanced disk of 6.02 dB (gain 2) is alpha = 2/3 and 2 atan(1/3) = 36.87 deg."""
    disk = DiskMargins.from_alpha(2 / 3, 1.0)
    assert disk.gain_margin_db == pytest.approx(20 * np.log10(2.0), rel=1e-12)
    assert disk.phase_margin_deg == pytest.approx(np.rad2deg(2 * np.arctan(1 / 3)), rel=1e-12)


@pytest.fixture(scope="module")
def normal_loops():
    return linearise_loops(DESIGN, DESIGN.drive_names)


def test_single_loop_margins_are_the_single_cut_linearisations(normal_loops) -> None:
    """B1M1 and B2M1 with the other loops closed, from the loop matrix of every loop cut,
    against linearise_loop (that drive's loop alone cut, a separate Jacobian; its margins
    by python-control's FRD method on 4000 points): 1e-4 dB and deg."""
    for drive in ("B1M1", "B2M1"):
        alone = linearise_loop(DESIGN, drive).margins
        ours = normal_loops.single[drive]
        assert ours.gain_margin_db == pytest.approx(alone.gain_margin_db, abs=1e-4)
        assert ours.phase_margin_deg == pytest.approx(alone.phase_margin_deg, abs=1e-4)
        assert ours.gain_crossover == pytest.approx(alone.gain_crossover, rel=1e-5)


def test_disk_margins_are_bounded_by_the_classical_ones(normal_loops) -> None:
    """Each loop's disk margin (that loop perturbed alone) is no larger than its classical
    gain and phase margins; all loops perturbed together have a disk margin no larger
    than any one loop's."""
    response = -np.array([normal_loops.plant(1j * w) for w in GRID]).reshape(GRID.size, 6, 6)
    alphas = []
    for k, drive in enumerate(normal_loops.drives):
        own = disk_margins(single_loop(response, k), GRID)
        classical = normal_loops.single[drive]
        assert own.gain_margin_db <= classical.gain_margin_db
        assert own.phase_margin_deg <= classical.phase_margin_deg
        alphas.append(own.alpha)
    assert normal_loops.disk.alpha <= min(alphas) * (1 + 1e-9)
    assert normal_loops.disk.gain_margin_db > 6.0 and normal_loops.disk.phase_margin_deg > 36.8


def test_a_dead_drive_is_not_a_loop() -> None:
    loops = linearise_loops(DESIGN, ("B2M1", "B2M2", "B3M1", "B3M2"), ("B1M1", "B1M2"))
    assert set(loops.single) == {"B2M1", "B2M2", "B3M1", "B3M2"}
    assert loops.plant.ninputs == 4 and loops.dead == ("B1M1", "B1M2")
