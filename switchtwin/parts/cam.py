"""Cam profiles: where a cam's pin is at cam angle theta.

The crank (the REPOINT cam) moves its pin top in the (y, z) plane of its
bearer on a half ellipse with semi-axes ``a_y`` (lateral) and ``a_z``
(vertical), a semicircle of radius r when both equal r:

    p(theta) = (a_y (1 - cos theta), a_z sin theta - c)

from (0, -c) at theta = 0 through the lift a_z - c at theta = pi/2 to the
throw (2 a_y, -c) at theta = pi; ``c`` is the pin's clearance below the hopper
at rest.  A force f [N] that the pin exerts on the hopper loads the cam with
the torque T_L = f . dp/dtheta [N m] (virtual work).

:func:`crank` is the one definition of the pin's kinematics: every contact
law that a cam drives takes its pin position and derivatives from here.  A
new profile is a new function of the same signature.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

#: Profile kinds a pin contact may name (its parameter ``profile``).
CRANK = 0
PROFILES = {"crank": CRANK}


@njit(cache=True, error_model="numpy")
def crank(theta, lateral_radius, vertical_radius, clearance):
    """Pin position p [m], dp/dtheta [m/rad] and d2p/dtheta2 [m/rad^2] of the crank at
    ``theta`` [rad]: (p_y, p_z, dp_y, dp_z, ddp_y, ddp_z)."""
    s, c = math.sin(theta), math.cos(theta)
    return (lateral_radius * (1.0 - c), vertical_radius * s - clearance,
            lateral_radius * s, vertical_radius * c,
            lateral_radius * c, -vertical_radius * s)


def pin_position(theta: ArrayLike, radius: ArrayLike, clearance: ArrayLike = 0.0,
                 vertical_radius: ArrayLike | None = None) -> tuple[NDArray, NDArray]:
    """Pin position (y, z) [m] of a crank of ``radius`` at ``theta`` [rad] (NumPy arrays)."""
    vertical = radius if vertical_radius is None else vertical_radius
    values = np.vectorize(crank, otypes=[float] * 6)(theta, radius, vertical, clearance)
    return values[0], values[1]


def pin_jacobian(theta: ArrayLike, radius: ArrayLike,
                 vertical_radius: ArrayLike | None = None) -> tuple[NDArray, NDArray]:
    """dp/dtheta (y, z) [m/rad] of a crank of ``radius`` at ``theta`` [rad]."""
    vertical = radius if vertical_radius is None else vertical_radius
    values = np.vectorize(crank, otypes=[float] * 6)(theta, radius, vertical, 0.0)
    return values[2], values[3]


def load_torque(force_y: ArrayLike, force_z: ArrayLike, theta: ArrayLike,
                radius: ArrayLike) -> NDArray:
    """T_L = f . dp/dtheta [N m] for the force f [N] the pin exerts on the hopper."""
    dy, dz = pin_jacobian(theta, radius)
    return np.asarray(force_y) * dy + np.asarray(force_z) * dz
