"""The drive rod of a point machine: the machine's crank pin pushing a switch rail's node
laterally through a rod with stiffness and play.

A point machine at a conventional switch's toe turns its output shaft through half a turn
(the drive unit's output angle theta, 0 to pi, as a REPOINT cam's); a crank of radius r
on it moves the drive rod's end along y by the crank pin's lateral position
p_y = r (1 - cos theta) (:func:`switchtwin.parts.cam.crank`), so the stroke is 2 r and the
rod moves slowly at both ends of the throw, where the crank's leverage is greatest.  The
rod is pinned to the rail's node (its vertical motion is free: a rod does not carry the
rail's weight) and acts on it along y with the **stretcher bar's law**
(:func:`switchtwin.parts.stretcher_bar.force`: axial stiffness, damping, and the total
play of its pins, C1 over ``smoothing``) on the stretch s = p_y - y [m] (the pin ahead of
the node pulls it along).  So the force on the node is

    f_y = k [ramp(s - p/2 + eps/2) - ramp(-s - p/2 + eps/2)] + c s' F(s),   f_z = 0,

and the load torque on the machine's output is f_y dp_y/dtheta.  The law's potential and
dissipation are the stretcher bar's.

Units: lengths in m, forces in N.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from switchtwin.errors import require_nonnegative, require_positive
from switchtwin.parts import stretcher_bar

#: Parameter columns of the rod's law (after a pin connector's cam profile): the
#: stretcher bar's.
K_, C_, PLAY_, EPS_ = stretcher_bar.K_, stretcher_bar.C_, stretcher_bar.PLAY_, stretcher_bar.EPS_


@njit(cache=True, error_model="numpy")
def force(stiffness, damping, play, eps, offset, offset_rate):
    """The rod's force on the node, in a pin law's layout: (f_y, f_z, d f_y / d (offset,
    penetration, offset rate, penetration rate), d f_z / d (the same)), at ``offset`` s =
    p_y - y [m] (the crank pin's lateral position less the node's) and its rate [m/s]."""
    value, slope, rate_slope = stretcher_bar.force(stiffness, damping, play, eps, offset,
                                                   offset_rate)
    return value, 0.0, slope, 0.0, rate_slope, 0.0, 0.0, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class DriveRodLaw:
    """The drive rod (SI): stiffness k [N/m] of the rod and its pins, damping c [N s/m],
    play p [m] of its pins (total), smoothing eps [m] of the onsets."""

    stiffness: float
    damping: float
    play: float = 0.0
    smoothing: float = 1e-4

    name = "drive-rod"

    def __post_init__(self) -> None:
        require_positive("drive_rod.stiffness", self.stiffness, "N/m")
        require_nonnegative("drive_rod.damping", self.damping, "N s/m")
        require_nonnegative("drive_rod.play", self.play, "m")
        require_positive("drive_rod.smoothing", self.smoothing, "m")

    def parameters(self) -> tuple[float, ...]:
        """The law's parameter row (:data:`K_` ... :data:`EPS_`)."""
        return self.stiffness, self.damping, self.play, self.smoothing
