"""A back drive: the linkage that carries a point machine's throw from its drive point
to a second point further along the switch rails.

A long switch rail is driven at more than one point; where a second machine is not
fitted, a back drive (rods and cranks) takes the motion of the toe's drive point to a
second point, scaled by the linkage's ratio rho (the stroke there over the stroke at the
toe, set by the cranks' arms) and offset by its **adjustment error** e [m] (the rods'
length set wrong by e at the second point).  It acts along y between the node at the
drive point (a, the first port) and the node at its own point (b), on the stretch

    s = y_b - (rho y_a + e)     [m]

with the **stretcher bar's law** (:func:`switchtwin.parts.stretcher_bar.force`: the
linkage's stiffness k, its damping, the play p of its joints, C1 over ``smoothing``):
the force on b is -f(s, s') and, by virtual work (the linkage stores and dissipates only
what its law does), the force on a is rho f(s, s').  Its potential and dissipation are
the stretcher bar's of s.  With rho = 1 and e = 0 it is a stretcher bar between two points
of one rail's throw.

Units: lengths in m, forces in N, the ratio rho [-].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from switchtwin.errors import InputError, require_nonnegative, require_positive
from switchtwin.parts import stretcher_bar

#: Parameter columns: the stretcher bar's four, then the ratio and the adjustment error.
K_, C_, PLAY_, EPS_ = stretcher_bar.K_, stretcher_bar.C_, stretcher_bar.PLAY_, stretcher_bar.EPS_
RATIO_, ADJUST_ = 4, 5


@njit(cache=True, error_model="numpy")
def stretch(ratio, adjustment, driving, driven):
    """s = y_b - (rho y_a + e) [m], from the driving node's y_a and the driven node's
    y_b [m]."""
    return driven - (ratio * driving + adjustment)


@njit(cache=True, error_model="numpy")
def force(stiffness, damping, play, eps, ratio, adjustment, driving, driven, driving_rate,
          driven_rate):
    """(force on the driving node a, on the driven node b) [N] along y, and the
    stretcher-bar law's derivatives by s and s' (k_s, c_s): d f_b / d y_b = -k_s,
    d f_b / d y_a = rho k_s, d f_a / d y_a = -rho^2 k_s, and so on."""
    s = stretch(ratio, adjustment, driving, driven)
    rate = driven_rate - ratio * driving_rate
    value, slope, rate_slope = stretcher_bar.force(stiffness, damping, play, eps, s, rate)
    return ratio * value, -value, slope, rate_slope


@dataclass(frozen=True)
class BackDriveLaw:
    """A back drive (SI): ``ratio`` rho [-] of its stroke to the drive point's,
    ``adjustment`` e [m], its linkage's ``stiffness`` [N/m], ``damping`` [N s/m],
    ``play`` [m] (total) and ``smoothing`` [m]."""

    ratio: float
    adjustment: float
    stiffness: float
    damping: float
    play: float = 0.0
    smoothing: float = 1e-4

    def __post_init__(self) -> None:
        if not (math.isfinite(self.ratio) and 0.0 < self.ratio <= 2.0):
            raise InputError("back_drive.ratio", self.ratio, "a stroke ratio in (0, 2]")
        if not math.isfinite(self.adjustment):
            raise InputError("back_drive.adjustment", self.adjustment, "a finite length [m]")
        require_positive("back_drive.stiffness", self.stiffness, "N/m")
        require_nonnegative("back_drive.damping", self.damping, "N s/m")
        require_nonnegative("back_drive.play", self.play, "m")
        require_positive("back_drive.smoothing", self.smoothing, "m")

    def parameters(self) -> tuple[float, ...]:
        """The connector's parameter row (:data:`K_` ... :data:`ADJUST_`)."""
        return (self.stiffness, self.damping, self.play, self.smoothing, self.ratio,
                self.adjustment)
