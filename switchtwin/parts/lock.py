"""A point machine's internal lock and its detection: the lock engages over the last part
of the stroke only if the closed switch rail lies within its gauge of its stock rail.

At each end of its travel a point machine locks the switch: over the last part of the
stroke (its output beyond ``lock_high``, or below ``lock_low`` on the way back [rad]) a
lock dog enters the notch of the lock slide, which lines up only if the switch rail that
closes there has come within the lock's gap of its stock rail (``lock_gap`` [m], set
between the gauges it must and must not lock with: UK practice, locks with 1.5 mm at the
first slide chair, does not with 3.5 mm).  The gap is read at a stock-rail contact of the
closing rail that the design names (:func:`switchtwin.parts.stock_rail.gap`, to the stock
rail itself), at the instant the output **enters** the lock zone: the blade is then within
the rest of the stroke (a crank's last ``zone_deg``: about a millimetre) and the drive
rod's own give of its final position, so ``lock_gap`` is a gap at the zone's entry.

As a state event (:func:`lock_guard` falling through 0, the output entering a lock zone):

- within the gap, the lock **engages**: the stroke goes on to its end (its end-of-stroke
  contacts cut the motor, :func:`switchtwin.parts.protection.limit_guard`);
- beyond it the dog meets the slide: the lock is **blocked** and the stroke ends there,
  the output against a stop at the lock angle (the drive's end-stop law,
  :func:`switchtwin.parts.end_stop.torque`, with its stop moved to ``lock_high`` or
  ``lock_low``), where the machine stalls, or its clutch slips
  (:mod:`switchtwin.parts.clutch`), until its protection or the throw-time supervision
  cuts it.

A new command (the next throw) releases the lock.  **Detection** (the switch proved in
its position) is made while the closed rail's gap is at most ``make`` and stays made
until it reaches ``break`` (UK practice: made with 3.5 mm, broken with 5 mm): a switch
with hysteresis on the run's own gap signal, :func:`detection`.

Units: angles in rad, lengths in m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

#: The lock's states (the drive's mode): watching (between the zones), engaged, blocked at
#: the high end (its stop at ``lock_high``), blocked at the low end.
FREE, ENGAGED, BLOCKED_HIGH, BLOCKED_LOW = 0.0, 1.0, 2.0, 3.0


@njit(cache=True, error_model="numpy")
def lock_guard(lock_low, lock_high, cam_angle):
    """> 0 while the output is between the lock zones [rad] (+1 for a drive without a
    lock)."""
    if math.isinf(lock_low) and math.isinf(lock_high):
        return 1.0
    return min(lock_high - cam_angle, cam_angle - lock_low)


@njit(cache=True, error_model="numpy")
def stops(stop_low, stop_high, lock_low, lock_high, state):
    """The output's end stops [rad] in lock ``state``: the drive's own, or a blocked
    lock's angle in place of the stop at its end."""
    if state == BLOCKED_HIGH:
        return stop_low, lock_high
    if state == BLOCKED_LOW:
        return lock_low, stop_high
    return stop_low, stop_high


def engages(gap: float, lock_gap: float) -> bool:
    """Whether the lock engages with the closing rail ``gap`` [m] from its stock rail."""
    return gap <= lock_gap


def detection(gap: NDArray, make: float, release: float) -> NDArray:
    """Detection (1 made, 0 not) over a gap signal [m] sampled in time: made where the gap
    falls to ``make`` or below, kept until it rises to ``release`` (> make) or above; not
    made at the start unless the gap is within ``make`` there."""
    gap = np.asarray(gap, dtype=float)
    out = np.zeros(gap.shape)
    made = False
    for k, value in enumerate(gap):
        if made and value >= release:
            made = False
        elif not made and value <= make:
            made = True
        out[k] = 1.0 if made else 0.0
    return out
