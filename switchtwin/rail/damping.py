"""Rail damping laws: each gives the modal damping ratio zeta_k [-] of every mode.

Two laws, both diagonal in the undamped modes (mass-normalised shapes Phi, so that
Phi^T M Phi = I and Phi^T K Phi = diag(omega_k^2)):

- Rayleigh, ``D = phi1 M + phi2 K`` (:class:`switchtwin.rail.clamped.RayleighDamping`):
  zeta(omega) = phi1 / (2 omega) + phi2 omega / 2.  Fitted at two frequencies, it
  grows linearly with frequency above the upper one (fitted at 1.2 and 2.9 Hz with
  2 %: 3.9 % at 7.5 Hz, 24 % at 50 Hz, 145 % at 300 Hz).
- Constant modal damping (:class:`ModalDamping`): one ratio for every mode, or one
  ratio per mode of the basis, lowest mode first.  In physical coordinates
  ``D = M Phi diag(2 zeta_k omega_k) Phi^T M`` (the mass-weighted sum over the modes
  of the basis: :func:`modal_damping_matrix`), so that ``Phi^T D Phi =
  diag(2 zeta_k omega_k)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from switchtwin.errors import InputError


@dataclass(frozen=True)
class ModalDamping:
    """Constant modal damping: ``ratio`` [-] for every mode, or ``ratios`` [-], one per mode
    of the basis it damps, lowest frequency first (``ratio`` is then unused).

    ``field`` names the design value in errors (the per-mode count is only known once the
    basis is built)."""

    ratio: float = 0.02
    ratios: tuple[float, ...] = ()
    field: str = "rail.damping"

    def __post_init__(self) -> None:
        for index, value in enumerate((self.ratio, *self.ratios)):
            name = (f"{self.field}.ratio" if index == 0
                    else f"{self.field}.ratios[{index - 1}]")
            if not (isinstance(value, int | float) and 0.0 <= float(value) < 1.0):
                raise InputError(name, value, "in [0, 1)")

    def ratio_at(self, omega: float | NDArray) -> NDArray:
        """zeta_k [-] of the modes at ``omega`` [rad/s] (given lowest first)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if not self.ratios:
            return np.full(omega.shape, float(self.ratio))
        if len(self.ratios) != omega.size:
            raise InputError(f"{self.field}.ratios", list(self.ratios),
                             f"a list of {omega.size} ratios, one per mode of the rail's "
                             f"basis (it has {omega.size} modes)")
        order = np.argsort(omega, kind="stable")
        values = np.empty(omega.size)
        values[order] = np.asarray(self.ratios, dtype=float)
        return values


def modal_damping_matrix(mass: NDArray, shapes: NDArray, omega: NDArray,
                         ratios: NDArray) -> NDArray:
    """Physical damping matrix ``D = M Phi diag(2 zeta omega) Phi^T M`` [N s/m] from the
    mass matrix, mass-normalised shapes Phi (n_dofs, n_modes), omega [rad/s] and zeta."""
    weighted = mass @ shapes
    return (weighted * (2.0 * np.asarray(ratios) * np.asarray(omega))) @ weighted.T
