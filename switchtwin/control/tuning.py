"""Controller design, in the paper's order: current loop, then speed, then position.

Each loop is a PI designed on a first-order model of what it controls, with the
loop inside it taken as ideal (each loop is made several times slower than the
one inside):

1. current:  i / V ~ 1 / (L_a s + R) (back EMF as a disturbance).  The PI zero
   cancels the electrical pole: Kp_i = L_a w_i, Ki_i = R w_i, so the closed
   current loop is w_i / (s + w_i).
2. speed:    omega_M / i_ref ~ K_T / (J_eq s + B_eq), with the cam and the rail's
   effective mass at the bearer reflected through the gear,
   J_eq = J_M + J_GH + (J_C + m_rail r^2) / n^2.  Kp_w = J_eq w_s / K_T puts the
   crossover at w_s; the PI zero at w_s / speed_zero_ratio.
3. position: theta_C / omega_ref ~ 1 / (n s).  Kp_p = n w_p sets the crossover at
   w_p; the PI zero at w_p / position_zero_ratio.

The bandwidths are the design choices; :data:`PRESETS` holds the project's
final controller and two faster ones (like the paper's C1 and C2) that trade
peak current for speed.  ``switchtwin tune`` prints the gains this gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from switchtwin.control.cascade import CascadeGains
from switchtwin.design import Design
from switchtwin.errors import InputError, require_positive
from switchtwin.rail.modal import ModalRail


@dataclass(frozen=True)
class TuningTargets:
    """Loop bandwidths [rad/s], PI zero ratios [-], limits and command shaping.

    current_bandwidth w_i, speed_bandwidth w_s, position_bandwidth w_p;
    speed_zero_ratio and position_zero_ratio place each PI zero at w / ratio;
    speed_limit [rad/s] (motor), current_limit [A]; command_duration [s].
    """

    current_bandwidth: float
    speed_bandwidth: float
    position_bandwidth: float
    speed_zero_ratio: float
    position_zero_ratio: float
    speed_limit: float
    current_limit: float
    command_duration: float

    def __post_init__(self) -> None:
        for name in ("current_bandwidth", "speed_bandwidth", "position_bandwidth",
                     "speed_zero_ratio", "position_zero_ratio", "speed_limit",
                     "current_limit", "command_duration"):
            require_positive(f"tuning.{name}", getattr(self, name))
        if not self.current_bandwidth > 4 * self.speed_bandwidth > 16 * self.position_bandwidth:
            raise InputError("tuning.speed_bandwidth", self.speed_bandwidth,
                             "at most 1/4 of the current bandwidth and at least 4x the "
                             "position bandwidth (cascade separation)")


#: The project's controllers: "final" meets every requirement with margin; C1 and C2
#: are faster and draw more current.
PRESETS = {
    "final": TuningTargets(current_bandwidth=2000.0, speed_bandwidth=150.0,
                           position_bandwidth=8.0, speed_zero_ratio=4.0,
                           position_zero_ratio=10.0, speed_limit=200.0, current_limit=19.0,
                           command_duration=1.6),
    "C2": TuningTargets(current_bandwidth=2000.0, speed_bandwidth=200.0,
                        position_bandwidth=12.0, speed_zero_ratio=4.0,
                        position_zero_ratio=10.0, speed_limit=200.0, current_limit=19.0,
                        command_duration=1.0),
    "C1": TuningTargets(current_bandwidth=2000.0, speed_bandwidth=250.0,
                        position_bandwidth=20.0, speed_zero_ratio=4.0,
                        position_zero_ratio=10.0, speed_limit=240.0, current_limit=19.0,
                        command_duration=0.5),
}


def effective_rail_mass(design: Design) -> float:
    """Rail mass seen by one cam at B1 [kg]: 1 / phi^2 of the first lateral mode there
    (mass-normalised), a rail's modal mass at its free end."""
    rail = design.rail.build()
    damping = rail.rayleigh_damping(0.02, 0.02)
    node = rail.node_at(design.bearers[0].position)
    modal = ModalRail.reduced(rail, [node], damping, low_modes=2)
    first = int(np.argmin(modal.omega))
    return float(1.0 / modal.lateral_shapes[0, first] ** 2)


def tune_cascade(design: Design, targets: TuningTargets) -> CascadeGains:
    """PI gains for the design's drives from the targets (see the module docstring)."""
    p = design.drive
    radius = design.bearers[0].cam_radius
    inertia = p.rotor_inertia + (p.cam_inertia + effective_rail_mass(design) * radius**2) \
        / p.gear_ratio**2
    current_kp = p.inductance * targets.current_bandwidth
    current_ki = p.circuit_resistance * targets.current_bandwidth   # a supply cable's too
    speed_kp = inertia * targets.speed_bandwidth / p.torque_constant
    speed_ki = speed_kp * targets.speed_bandwidth / targets.speed_zero_ratio
    position_kp = p.gear_ratio * targets.position_bandwidth
    position_ki = position_kp * targets.position_bandwidth / targets.position_zero_ratio
    return CascadeGains(position_kp=position_kp, position_ki=position_ki, speed_kp=speed_kp,
                        speed_ki=speed_ki, current_kp=current_kp, current_ki=current_ki,
                        speed_limit=targets.speed_limit, current_limit=targets.current_limit,
                        gear_ratio=p.gear_ratio, feedforward=True)
