"""The stretcher bar: an axial link between two switch rails at one x, with play.

A conventional switch's blades are tied by stretcher bars (at, e.g., 465, 1400 and
3100 mm from the toe of a 1 in 12 switch), so that they move as one and keep their
gauge.  The bar acts along y, the rails' lateral direction, on the lateral stretch
s = y_second - y_first [m] of the two rails' nodes at its x (its vertical stiffness is
left out: a flat bar bolted to the blades' webs, its bending about y small beside the
rails' own support).  Its bolts' holes give it a total ``play`` p [m]: within
|s| < p / 2 it carries nothing, beyond it the bar's axial stiffness k [N/m].

The onsets are C1 over ``smoothing`` eps [m], each centred on |s| = p / 2 (the depth
past the play is d = |s| - p / 2 + eps / 2, and the elastic force k ramp(d)), so that
beyond the onset the force is exactly k (|s| - p / 2), and a bar without play is
exactly the linear spring k s (the two onsets overlap and their quadratic parts cancel).
The force on the first rail's node (the second gets its opposite),

    f = k [ramp(s - p/2 + eps/2) - ramp(-s - p/2 + eps/2)] + c s' F(s),

is odd in (s, s'); F (the fade, 0 to 1) is the damping's share engaged, d / eps
clipped to [0, 1] on each side.  The elastic part is the gradient of the potential
V = k [Phi(d_tension) + Phi(d_compression)] (Phi: :func:`switchtwin.parts.smooth.ramp_integral`),
and the damper dissipates c F s'^2 >= 0.  A loose bar is this bar with a large play; a
broken one is no bar.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from switchtwin.errors import require_nonnegative, require_positive
from switchtwin.parts.smooth import ramp, ramp_integral

#: Parameter columns.
K_, C_, PLAY_, EPS_ = range(4)


@njit(cache=True, error_model="numpy")
def depths(play, eps, stretch):
    """The depths past the play in tension and in compression [m] (each > 0 where that
    side is engaged, see the module docstring)."""
    half = 0.5 * play - 0.5 * eps
    return stretch - half, -stretch - half


@njit(cache=True, error_model="numpy")
def _fade(depth, eps):
    """The damping's share of one side, min(max(d / eps, 0), 1), and its slope by d."""
    if depth <= 0.0:
        return 0.0, 0.0
    if depth < eps:
        return depth / eps, 1.0 / eps
    return 1.0, 0.0


@njit(cache=True, error_model="numpy")
def force(stiffness, damping, play, eps, stretch, stretch_rate):
    """Force [N] on the first rail's node at ``stretch`` s = y_second - y_first [m] and
    its rate [m/s] (the second node gets the opposite), and its derivatives by the
    stretch and by its rate."""
    tension, compression = depths(play, eps, stretch)
    pull, pull_slope = ramp(tension, eps)
    push, push_slope = ramp(compression, eps)
    fade_t, fade_t_slope = _fade(tension, eps)
    fade_c, fade_c_slope = _fade(compression, eps)
    fade = fade_t + fade_c
    value = stiffness * (pull - push) + damping * stretch_rate * fade
    slope = stiffness * (pull_slope + push_slope) + damping * stretch_rate * (
        fade_t_slope - fade_c_slope)
    return value, slope, damping * fade


@njit(cache=True, error_model="numpy")
def potential(stiffness, play, eps, stretch):
    """Elastic energy [J] of the bar at ``stretch`` [m]: k (Phi(d_t) + Phi(d_c))."""
    tension, compression = depths(play, eps, stretch)
    return stiffness * (ramp_integral(tension, eps) + ramp_integral(compression, eps))


@njit(cache=True, error_model="numpy")
def dissipation(damping, play, eps, stretch, stretch_rate):
    """Power [W] the bar's damper dissipates: c F(s) s'^2, never negative."""
    tension, compression = depths(play, eps, stretch)
    fade = _fade(tension, eps)[0] + _fade(compression, eps)[0]
    return damping * fade * stretch_rate * stretch_rate


@njit(cache=True, error_model="numpy")
def storage(stiffness, damping, play, eps, stretch, stretch_rate):
    """(elastic energy [J], power its damper dissipates [W]) at ``stretch`` [m] and its
    rate [m/s]: :func:`potential` and :func:`dissipation` together, as the energy ledger
    books every link on this law (the bar, a drive rod, a back drive)."""
    return (potential(stiffness, play, eps, stretch),
            dissipation(damping, play, eps, stretch, stretch_rate))


@dataclass(frozen=True)
class StretcherBarLaw:
    """stiffness k: the bar's axial stiffness [N/m]; damping c [N s/m]; play p: the total
    free travel of its bolts [m]; smoothing eps: each onset's C1 length [m]."""

    stiffness: float
    damping: float
    play: float
    smoothing: float

    def __post_init__(self) -> None:
        require_positive("stretcher_bar.stiffness", self.stiffness, "N/m")
        require_nonnegative("stretcher_bar.damping", self.damping, "N s/m")
        require_nonnegative("stretcher_bar.play", self.play, "m")
        require_positive("stretcher_bar.smoothing", self.smoothing, "m")

    def parameters(self) -> tuple[float, ...]:
        """The connector's parameter row (columns :data:`K_` ... :data:`EPS_`)."""
        return self.stiffness, self.damping, self.play, self.smoothing
