"""The pin-in-slot contact law: a cam pin in a vertical slot of the hopper (the default).

- Vertically the pin only pushes up: a unilateral penalty on the penetration,
  where the pin is under the hopper's underside (|offset| < width / 2, faded
  over ``edge_fade`` at the edges).
- Laterally the slot walls drive the hopper both ways with a stiff
  spring-damper while the hopper is less than ``engagement_depth`` above the
  pin, fading smoothly (C1) to nothing at that depth, and while the pin is
  inside the slot's capture width (|offset| < ``slot_half_width``, faded over
  ``edge_fade``).

So a stopped cam lets the others carry the hopper away once it has lifted
clear of the pin, and a pin left under the hopper can still hold it up.

Kinematics, per pin: ``offset`` = y_pin - y_node [m], ``penetration`` =
z_pin - z_node [m] (> 0: the pin presses into the hopper), and their rates
[m/s].  The force is the pin's on the hopper (on the rail node) [N].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from switchtwin.errors import require_nonnegative, require_positive
from switchtwin.parts.smooth import smoothstep_down, unilateral


@njit(cache=True, error_model="numpy")
def force(kv, cv, kl, cl, depth, slot, width, edge, eps, offset, penetration, offset_rate,
          penetration_rate):
    """(f_y, f_z) of the pin on the hopper [N] and their derivatives by (offset,
    penetration, offset rate, penetration rate): returns f_y, f_z, then d f_y / d (4), then
    d f_z / d (4)."""
    sign = 1.0 if offset >= 0.0 else -1.0
    half = 0.5 * width
    under, under_slope = smoothstep_down(abs(offset), half - edge, half)
    push, push_p, push_rate = unilateral(penetration, penetration_rate, kv, cv, eps)
    vertical = under * push
    depth_fade, depth_slope = smoothstep_down(-penetration, 0.0, depth)
    slot_fade, slot_slope = smoothstep_down(abs(offset), slot - edge, slot)
    spring = kl * offset + cl * offset_rate
    engaged = depth_fade * slot_fade
    lateral = engaged * spring
    return (lateral, vertical,
            depth_fade * sign * slot_slope * spring + engaged * kl,
            -depth_slope * slot_fade * spring, engaged * cl, 0.0,
            sign * under_slope * push, under * push_p, 0.0, under * push_rate)


@dataclass(frozen=True)
class PinInSlot:
    """Parameters of the pin-in-slot law (see the module docstring), SI.

    stiffness_vertical, stiffness_lateral [N/m]; damping_vertical, damping_lateral
    [N s/m]; engagement_depth [m]; slot_half_width [m]; hopper_width [m];
    edge_fade [m]; smoothing [m] (C1 onset of the vertical contact).
    """

    stiffness_vertical: float
    damping_vertical: float
    stiffness_lateral: float
    damping_lateral: float
    engagement_depth: float
    slot_half_width: float
    hopper_width: float
    edge_fade: float
    smoothing: float
    name: str = "pin-in-slot"

    def __post_init__(self) -> None:
        for key in ("stiffness_vertical", "stiffness_lateral", "engagement_depth",
                    "slot_half_width", "hopper_width", "edge_fade", "smoothing"):
            require_positive(f"contact.{key}", getattr(self, key))
        require_nonnegative("contact.damping_vertical", self.damping_vertical)
        require_nonnegative("contact.damping_lateral", self.damping_lateral)

    def parameters(self) -> tuple[float, ...]:
        """The law's parameters in the order :func:`force` takes them."""
        return (self.stiffness_vertical, self.damping_vertical, self.stiffness_lateral,
                self.damping_lateral, self.engagement_depth, self.slot_half_width,
                self.hopper_width, self.edge_fade, self.smoothing)

    def force(self, offset: NDArray, penetration: NDArray, offset_rate: NDArray,
              penetration_rate: NDArray) -> tuple[NDArray, NDArray]:
        """Force of the pin on the hopper (lateral, vertical) [N], for arrays."""
        values = np.vectorize(force, otypes=[float] * 10)(
            *self.parameters(), offset, penetration, offset_rate, penetration_rate)
        return values[0], values[1]
