"""Rail damping laws: constant modal damping and the Rayleigh option.

Independent truths: the complex eigenvalues of the damped FE rail (M, D, K), whose
ratios -Re(lambda) / |lambda| are each mode's damping ratio whatever produced D; and the
Rayleigh closed form zeta = phi1 / (2 omega) + phi2 omega / 2 of the earlier model.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la

from switchtwin.assembly import Assembly
from switchtwin.design import RailDamping, load_design, parse_design
from switchtwin.errors import InputError
from switchtwin.rail import ModalDamping
from switchtwin.rail.damping import modal_damping_matrix
from switchtwin.rail.modal import ModalRail, _bending_matrices
from switchtwin.sweep.spec import read_design_data

DESIGN = load_design()
RAIL = DESIGN.rail.build()
NODES = [RAIL.node_at(b.position) for b in DESIGN.bearers]


def _damped_ratios(mass, damping, stiffness, count):
    """Damping ratios of the ``count`` lowest modes from the quadratic eigenproblem
    (lambda^2 M + lambda D + K) x = 0, in first-order form."""
    n = mass.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-la.solve(mass, stiffness), -la.solve(mass, damping)]])
    eigenvalues = la.eigvals(a)
    eigenvalues = eigenvalues[eigenvalues.imag > 0]
    eigenvalues = eigenvalues[np.argsort(np.abs(eigenvalues))][:count]
    return -eigenvalues.real / np.abs(eigenvalues), np.abs(eigenvalues)


def _modal_design(**damping):
    """The bundled design with [rail.damping] replaced (through the design file reader)."""
    data, source = read_design_data("repoint")
    data["rail"]["damping"] = {"model": "modal", **damping}
    return parse_design(data, source)


def test_the_design_file_reads_both_laws() -> None:
    assert DESIGN.rail.damping == RailDamping("rayleigh", ratio_first_lateral=0.02,
                                              ratio_first_vertical=0.02)
    assert _modal_design(ratio=0.03).rail.damping == RailDamping("modal", ratio=0.03)
    assert _modal_design(ratios=[0.01, 0.02]).rail.damping == RailDamping(
        "modal", ratios=(0.01, 0.02))


@pytest.mark.parametrize("basis", ["full", "reduced"])
def test_every_mode_of_the_basis_has_the_ratio_asked_for(basis) -> None:
    """From the modal damping matrix: Phi^T D Phi with D = M Phi diag(2 zeta omega) Phi^T M
    (built on the bending DOFs) is diag(2 zeta omega) to round-off, zeta = 0.02 for every
    mode (tolerance 1e-9 relative: the shapes are M-orthonormal to ~1e-12)."""
    law = ModalDamping(0.02)
    modal = (ModalRail.full(RAIL, NODES, law) if basis == "full"
             else ModalRail.reduced(RAIL, NODES, law, low_modes=16))
    np.testing.assert_array_equal(modal.damping_ratio, np.full(modal.n_modes, 0.02))
    stiffness, mass, _ = _bending_matrices(RAIL)
    eigenvalues, shapes = la.eigh(stiffness, mass)
    omega = np.sqrt(eigenvalues)
    damping = modal_damping_matrix(mass, shapes, omega, law.ratio_at(omega))
    projected = shapes.T @ damping @ shapes
    np.testing.assert_allclose(np.diag(projected) / (2 * omega), 0.02, rtol=1e-9)
    off = projected - np.diag(np.diag(projected))
    assert np.abs(off).max() < 1e-9 * np.abs(np.diag(projected)).max()


def test_constant_modal_damping_on_the_fe_rail_by_its_damped_eigenvalues() -> None:
    """The full FE rail (6 N DOFs) with ClampedRail.damping_matrix(ModalDamping): the 12
    lowest damped eigenvalues give 0.02 each (tolerance 1e-6: a 396-state eigenproblem),
    and |lambda| is each mode's undamped frequency (proportional damping keeps the modes)."""
    damping = RAIL.damping_matrix(ModalDamping(0.02)).toarray()
    ratios, magnitude = _damped_ratios(RAIL.mass_matrix.toarray(), damping,
                                       RAIL.stiffness_matrix.toarray(), 12)
    np.testing.assert_allclose(ratios, 0.02, rtol=1e-6)
    np.testing.assert_allclose(magnitude, RAIL.modes(count=12).angular_frequencies,
                               rtol=1e-7)


def test_rayleigh_option_reproduces_the_earlier_damping() -> None:
    """model = "rayleigh" with 0.02 / 0.02 is D = phi1 M + phi2 K fitted at the 1st lateral
    and 1st vertical mode: the same ratios, to the last digit, as the earlier model built
    (rail.rayleigh_damping(0.02, 0.02)), and by the damped eigenvalues of the FE rail the
    over-damping of the higher modes (3.9 % at 7.5 Hz, 24 % at 50 Hz, 145 % at 300 Hz)."""
    option = RailDamping("rayleigh", ratio_first_lateral=0.02, ratio_first_vertical=0.02)
    law = option.build(RAIL)
    earlier = RAIL.rayleigh_damping(0.02, 0.02)
    assert law == earlier
    modal = ModalRail.reduced(RAIL, NODES, law, low_modes=16)
    np.testing.assert_array_equal(modal.damping_ratio, earlier.ratio_at(modal.omega))
    ratios, magnitude = _damped_ratios(RAIL.mass_matrix.toarray(),
                                       RAIL.damping_matrix(law).toarray(),
                                       RAIL.stiffness_matrix.toarray(), 6)
    np.testing.assert_allclose(ratios, earlier.ratio_at(magnitude), rtol=1e-6)
    frequencies = 2 * np.pi * np.array([7.5, 50.0, 300.0])
    np.testing.assert_allclose(law.ratio_at(frequencies), [0.039, 0.24, 1.45], rtol=0.03)


def test_ratios_per_mode_follow_the_modes_in_frequency_order() -> None:
    count = ModalRail.reduced(RAIL, NODES, ModalDamping(0.02), low_modes=16).n_modes
    asked = tuple(0.01 + 0.001 * k for k in range(count))
    modal = ModalRail.reduced(RAIL, NODES, ModalDamping(ratios=asked), low_modes=16)
    order = np.argsort(modal.omega)
    np.testing.assert_array_equal(modal.damping_ratio[order], asked)
    with pytest.raises(InputError) as caught:
        ModalRail.reduced(RAIL, NODES, ModalDamping(ratios=asked[:-1]), low_modes=16)
    assert caught.value.field == "rail.damping.ratios"
    assert f"{count} ratios" in caught.value.allowed


def test_the_assembled_switch_damps_every_rail_mode_with_the_design_ratio() -> None:
    """What the integrators see: the packed 2 zeta omega of every rail mode of the switch,
    for a design file asking for 2 % modal damping and for the bundled (Rayleigh) one;
    and a wrong count of per-mode ratios is an error naming the design field."""
    packed = Assembly(_modal_design(ratio=0.02), None, None).packed
    np.testing.assert_allclose(packed.mode_damping / (2 * np.sqrt(packed.omega2)), 0.02,
                               rtol=1e-12)
    with pytest.raises(InputError) as caught:
        Assembly(_modal_design(ratios=[0.02] * 3), None, None)
    assert caught.value.field == "rail.damping.ratios"
    packed = Assembly(DESIGN, None, None).packed
    omega = np.sqrt(packed.omega2)
    np.testing.assert_allclose(packed.mode_damping / (2 * omega),
                               RAIL.rayleigh_damping(0.02, 0.02).ratio_at(omega), rtol=1e-12)
