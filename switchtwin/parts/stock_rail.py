"""The stock rail: the fixed rail a closed switch blade bears on, a unilateral lateral contact.

Along its planed length a closed blade lies against its stock rail; the open blade
stands off by the flangeway.  Here the stock rail is rigid (fixed) and each contact
node of the blade meets it at a face: at the blade's lateral displacement ``face``
y_s [m], on the ``side`` s = +1 (the stock rail at +y of the blade: the blade closes
moving +y) or -1.  The gap is g = s (y_s - y) (> 0 open); the blade penetrates by
p = -g = s (y - y_s) and the stock rail pushes it back, along -s, with the deck's
unilateral law (:func:`switchtwin.parts.smooth.unilateral`: k ramp(p) plus damping
faded in over ``smoothing``, never pulling):

    f_y = -s F(p, p'),    p' = s v_y.

An **obstruction** (an object of thickness t between the blade and the stock rail at a
contact node) moves the face the node meets by t towards the open side: y_s - s t.  The
gap to the stock rail itself, s (y_s - y), at the toe's node is what detection and the
lock gauges measure.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from numba import njit

from switchtwin.errors import InputError, require_finite, require_nonnegative, require_positive
from switchtwin.parts.smooth import ramp_integral, unilateral, unilateral_damping

#: Parameter columns.
K_, C_, EPS_, SIDE_, FACE_, STOCK_FACE_ = range(6)


@njit(cache=True, error_model="numpy")
def gap(side, face, y):
    """The gap [m] between the blade's node at ``y`` [m] and its stock rail (> 0 open)."""
    return side * (face - y)


@njit(cache=True, error_model="numpy")
def force(stiffness, damping, eps, side, face, y, vy):
    """Lateral force [N] of the stock rail on the blade's node at ``y`` [m] moving at
    ``vy`` [m/s], and its derivatives by y and by vy."""
    value, slope, rate_slope = unilateral(side * (y - face), side * vy, stiffness, damping,
                                          eps)
    return -side * value, -slope, -rate_slope


@njit(cache=True, error_model="numpy")
def potential(stiffness, eps, side, face, y):
    """Elastic energy [J] in the contact: k times the ramp's integral at the penetration."""
    return stiffness * ramp_integral(side * (y - face), eps)


@njit(cache=True, error_model="numpy")
def dissipation(stiffness, damping, eps, side, face, y, vy):
    """Power [W] the contact's damping dissipates (never negative)."""
    rate = side * vy
    return unilateral_damping(side * (y - face), rate, stiffness, damping, eps) * rate


@dataclass(frozen=True)
class StockRailContact:
    """One contact node's law: stiffness k [N/m], damping c [N s/m], smoothing eps [m]
    (the C1 onset), side s (+1 or -1: where the stock rail is, see the module docstring),
    face y_s [m] (the blade's lateral displacement where it touches the stock rail) and
    the thickness of an obstruction against that face [m] (0: none); the contact acts at
    :attr:`contact_face`."""

    stiffness: float
    damping: float
    smoothing: float
    side: float
    face: float
    obstruction: float = 0.0

    def __post_init__(self) -> None:
        require_positive("stock_rail.stiffness", self.stiffness, "N/m")
        require_nonnegative("stock_rail.damping", self.damping, "N s/m")
        require_positive("stock_rail.smoothing", self.smoothing, "m")
        if self.side not in (1.0, -1.0):
            raise InputError("stock_rail.side", self.side, "+1 or -1")
        require_finite("stock_rail.face", self.face)
        require_nonnegative("stock_rail.obstruction", self.obstruction, "m")

    @property
    def contact_face(self) -> float:
        """Where the rail's node meets what it bears on [m]: the stock rail's face, or an
        obstruction's, moved by its thickness towards the open side."""
        return self.face - self.side * self.obstruction

    def obstructed(self, thickness: float) -> StockRailContact:
        """This contact with an obstruction of ``thickness`` [m] against its face."""
        require_positive("obstruction.thickness", thickness, "m")
        return replace(self, obstruction=thickness)

    def parameters(self) -> tuple[float, ...]:
        """The connector's parameter row (columns :data:`K_` ... :data:`STOCK_FACE_`: the
        face the contact acts at, :attr:`contact_face`, then the stock rail's own face,
        from which a gap is measured: a lock's gauge, detection)."""
        return (self.stiffness, self.damping, self.smoothing, self.side, self.contact_face,
                self.face)
