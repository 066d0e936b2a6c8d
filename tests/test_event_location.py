"""The reference path's event location: a guard crossing found on the dense output.

Truth: a guard linear in time, g(t) = t - t_c, whose crossing t_c is known exactly.  The
bisection must end (it once ran forever on a step so short beside its time that 1e-10 of
it fell below the spacing of doubles: the reference hung at t = 7.22 s in a shorted-terminal
power loss) and land within 1e-10 of the step after the crossing.
"""

from __future__ import annotations

import numpy as np
import pytest

from switchtwin.solve import _first_crossing


class LinearWatch:
    """One guard, g = t - crossing, crossed where it goes from negative to >= 0."""

    def __init__(self, crossing: float) -> None:
        self.crossing = crossing
        self.calls = 0

    def guards(self, t, mode, x):
        self.calls += 1
        return np.array([[t - self.crossing]])

    def crossings(self, before, after):
        return (before < 0.0) & (after >= 0.0)

    def crossed(self, guard, before, after):
        return before < 0.0 <= after


@pytest.mark.parametrize("t_old, span", [(0.0, 1e-3), (7.224462, 8.8e-6), (11.9, 1e-9),
                                         (1e3, 1e-11)])
def test_a_crossing_is_located_however_short_the_step(t_old, span) -> None:
    t_new = t_old + span
    crossing = t_old + 0.3 * span
    watch = LinearWatch(crossing)
    found = _first_crossing(watch, None, watch.guards(t_old, None, None),
                            watch.guards(t_new, None, None), lambda t: None, t_old, t_new)
    assert found is not None
    moment, index, guard = found
    assert (index, guard) == (0, 0)
    assert t_old < moment <= t_new
    # on or after the crossing, within 1e-10 of the step (or the doubles' own spacing there)
    assert crossing - 2 * np.spacing(t_new) <= moment <= crossing + 1e-10 * span + 2 * np.spacing(t_new)
    assert watch.calls <= 2 + 40                 # 34 halvings: it ends


def test_no_crossing_is_none() -> None:
    watch = LinearWatch(5.0)
    assert _first_crossing(watch, None, watch.guards(1.0, None, None),
                           watch.guards(2.0, None, None), lambda t: None, 1.0, 2.0) is None
