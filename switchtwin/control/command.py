"""Command shaping: cam-angle steps turned into sigmoids.

A step of the cam-angle command from one angle to the next at time t_k is
shaped into the C2 sigmoid ("smootherstep")

    S(s) = 6 s^5 - 15 s^4 + 10 s^3,   s = (t - t_k) / T_s clipped to [0, 1],

so that the command, its rate and its acceleration start and end at zero and
the motor sees no voltage spike at the start (the paper's reason).  T_s is
the shaping duration; the peak command rate is 1.875 (step) / T_s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from switchtwin.errors import InputError, require_finite, require_positive


@dataclass(frozen=True)
class SigmoidCommand:
    """Cam-angle command [rad]: ``steps`` of (time [s], angle [rad]) from ``initial``."""

    steps: tuple[tuple[float, float], ...]
    duration: float
    initial: float = 0.0

    def __post_init__(self) -> None:
        require_positive("command.duration", self.duration, "s")
        require_finite("command.initial", self.initial)
        previous = -np.inf
        for index, (moment, angle) in enumerate(self.steps):
            require_finite(f"command.steps[{index}].time", moment)
            require_finite(f"command.steps[{index}].angle", angle)
            if moment < previous + self.duration:
                raise InputError(f"command.steps[{index}].time", moment,
                                 f">= the previous step's time + the shaping duration "
                                 f"({previous + self.duration:g} s)")
            previous = moment

    def __call__(self, t: ArrayLike) -> float | NDArray:
        """The command at ``t`` [s] (a float, or an array for an array of times) [rad]."""
        return self._evaluate(t, 0)

    def rate(self, t: ArrayLike) -> float | NDArray:
        """d(command)/dt [rad/s]: S'(s) = 30 s^2 (1 - s)^2 per step, over the duration."""
        return self._evaluate(t, 1)

    def _evaluate(self, t: ArrayLike, which: int) -> float | NDArray:
        steps = np.array(self.steps, dtype=float).reshape(-1, 2)
        times = np.asarray(t, dtype=float)
        values = sigmoid_commands(np.ascontiguousarray(times.ravel()), steps, self.duration,
                                  self.initial, which)
        return float(values[0]) if times.ndim == 0 else values.reshape(times.shape)

    def direction(self, t: float) -> float:
        """The direction of the move commanded last by ``t`` (+1, -1; 0 before the first
        step, or for a step to where the command already is): what a direct-on-line
        contactor switches the supply to (:func:`move_direction`)."""
        steps = np.array(self.steps, dtype=float).reshape(-1, 2)
        return float(move_direction(float(t), steps, self.initial))

    def target_at(self, t: float) -> float:
        """The commanded final angle of the step under way at ``t`` [rad]."""
        level = self.initial
        for moment, target in self.steps:
            if t >= moment:
                level = target
        return level


@njit(cache=True, error_model="numpy")
def sigmoid_command(t, steps, duration, initial):
    """The command of :class:`SigmoidCommand` at ``t`` [s], compiled: (angle [rad], rate
    [rad/s]); ``steps`` is an (n, 2) array of (time [s], angle [rad])."""
    angle, level, rate = initial, initial, 0.0
    for m in range(steps.shape[0]):
        s = (t - steps[m, 0]) / duration
        delta = steps[m, 1] - level
        if s >= 1.0:
            angle += delta
        elif s > 0.0:
            angle += delta * s * s * s * (s * (6.0 * s - 15.0) + 10.0)
            rate += delta * 30.0 * s * s * (1.0 - s) ** 2 / duration
        level = steps[m, 1]
    return angle, rate


@njit(cache=True, error_model="numpy")
def move_direction(t, steps, initial):
    """The sign of the last step taken by ``t`` [s] (its angle less the level before it):
    +1, -1, or 0 before the first step (``steps``: (n, 2) of (time [s], angle [rad]))."""
    level, direction = initial, 0.0
    for m in range(steps.shape[0]):
        if t < steps[m, 0]:
            break
        delta = steps[m, 1] - level
        direction = 1.0 if delta > 0.0 else -1.0 if delta < 0.0 else 0.0
        level = steps[m, 1]
    return direction


@njit(cache=True, error_model="numpy")
def sigmoid_commands(times, steps, duration, initial, which):
    """:func:`sigmoid_command` at each of ``times`` (n,) [s]: its angle [rad] (``which``
    0) or rate [rad/s] (1)."""
    out = np.empty(times.size)
    for i in range(times.size):
        out[i] = sigmoid_command(times[i], steps, duration, initial)[which]
    return out
