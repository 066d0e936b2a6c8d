"""The source paper's literal cam-hopper law (kept as an option; see MODEL.md).

A spring-damper between pin and hopper in y and z, switched off entirely
whenever its vertical force would pull the hopper down or the hopper is lifted
clear of the pin.  After the drop nothing holds the rail laterally, and the
contact toggles: use it to reproduce the paper, not for design work.
Kinematics and signs as in :mod:`switchtwin.parts.pin_in_slot`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from switchtwin.errors import require_nonnegative, require_positive


@njit(cache=True, error_model="numpy")
def force(kv, cv, kl, cl, offset, penetration, offset_rate, penetration_rate):
    """(f_y, f_z) [N] and their derivatives by (offset, penetration, offset rate,
    penetration rate), in the order of :func:`switchtwin.parts.pin_in_slot.force`."""
    vertical = kv * penetration + cv * penetration_rate
    if penetration > 0.0 and vertical > 0.0:
        return (kl * offset + cl * offset_rate, vertical,
                kl, 0.0, cl, 0.0, 0.0, kv, 0.0, cv)
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class PaperLaw:
    """Parameters of the paper's law, SI: stiffness_vertical, stiffness_lateral [N/m];
    damping_vertical, damping_lateral [N s/m]."""

    stiffness_vertical: float
    damping_vertical: float
    stiffness_lateral: float
    damping_lateral: float
    name: str = "paper"

    def __post_init__(self) -> None:
        require_positive("contact.stiffness_vertical", self.stiffness_vertical)
        require_positive("contact.stiffness_lateral", self.stiffness_lateral)
        require_nonnegative("contact.damping_vertical", self.damping_vertical)
        require_nonnegative("contact.damping_lateral", self.damping_lateral)

    def parameters(self) -> tuple[float, ...]:
        """The law's parameters in the order :func:`force` takes them."""
        return (self.stiffness_vertical, self.damping_vertical, self.stiffness_lateral,
                self.damping_lateral)

    def force(self, offset: NDArray, penetration: NDArray, offset_rate: NDArray,
              penetration_rate: NDArray) -> tuple[NDArray, NDArray]:
        """Force of the pin on the hopper (lateral, vertical) [N], for arrays."""
        values = np.vectorize(force, otypes=[float] * 10)(
            *self.parameters(), offset, penetration, offset_rate, penetration_rate)
        return values[0], values[1]
