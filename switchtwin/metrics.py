"""Metrics and requirement checks: pure functions of a Result.

Definitions (each computed where it is defined below):

- rise time: the time between the cam angle first crossing 10 % and 90 % of the
  commanded step (10-90 % rise, as python-control's ``step_info``);
- settling time: from the command time to the last moment the cam angle is
  outside a band of +-2 % of the step around the commanded final angle
  (+-3.6 deg for the 180 deg throw), within the move's window;
- overshoot: the largest excursion beyond the final commanded angle, in % of
  the step (0 when it never goes beyond);
- peak current: max |i| of each motor over the run;
- lift: the largest vertical displacement of each bearer's rail node (the lowest
  of the rails it is on) during the first move, against the bearer's required
  clearance;
- throw: each bearer's lateral displacement (on the first rail it is on) at the
  end of the first move's window, against 2 r of its cam; B1 must be within 1 mm of
  it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from switchtwin.results import Result

#: Settling band, as a fraction of the step.
SETTLING_BAND = 0.02
#: Tolerance on B1's final throw [m].
THROW_TOLERANCE = 1e-3


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of one drive's cam angle for one move (SI: s, %)."""

    rise_time: float
    settling_time: float
    overshoot_percent: float
    final_error: float


def _first_crossing(time: NDArray, signal: NDArray, level: float, rising: bool) -> float:
    hits = np.nonzero(signal >= level if rising else signal <= level)[0]
    if hits.size == 0:
        return float("nan")
    k = int(hits[0])
    if k == 0:
        return float(time[0])
    s0, s1 = signal[k - 1], signal[k]
    fraction = 0.0 if s1 == s0 else (level - s0) / (s1 - s0)
    return float(time[k - 1] + fraction * (time[k] - time[k - 1]))


def step_metrics(time: NDArray, angle: NDArray, command_time: float, start: float,
                 target: float, window_end: float) -> StepMetrics:
    """Rise, settling and overshoot of ``angle`` [rad] for a step start -> target at
    ``command_time``, judged on samples in [command_time, window_end] (see module)."""
    inside = (time >= command_time) & (time <= window_end)
    t, a = time[inside], angle[inside]
    step = target - start
    rising = step > 0
    progress = (a - start) / step
    rise = (_first_crossing(t, progress, 0.9, True) - _first_crossing(t, progress, 0.1, True))
    outside = np.abs(a - target) > SETTLING_BAND * abs(step)
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float("inf")
    else:
        settling = float(t[np.nonzero(outside)[0][-1] + 1] - command_time)
    beyond = (a - target) if rising else (target - a)
    overshoot = max(0.0, float(beyond.max())) / abs(step) * 100.0
    return StepMetrics(float(rise), settling, overshoot, float(a[-1] - target))


@dataclass(frozen=True)
class ThrowMetrics:
    """What a run did: per drive, per bearer (SI)."""

    step: dict[str, StepMetrics]          # per powered drive, first move
    peak_current: dict[str, float]        # per drive [A]
    lift: dict[str, float]                # per bearer [m]
    throw: dict[str, float]               # per bearer [m], end of the first move
    final_position: dict[str, float]      # per bearer [m], end of the run


def throw_metrics(result: Result, command_time: float, window_end: float,
                  start: float, target: float, powered: list[str]) -> ThrowMetrics:
    """The metrics of the first move of a run (see the module docstring)."""
    time = result.time
    steps = {drive: step_metrics(time, result.signal("cam_angle", drive=drive), command_time,
                                 start, target, window_end) for drive in powered}
    peaks = {drive: float(np.abs(result.signal("current", drive=drive)).max())
             for drive in result.drives}
    window = (time >= command_time) & (time <= window_end)
    end = int(np.nonzero(window)[0][-1])
    lift, throw, final = {}, {}, {}
    rails = result._label_list("rail")
    for bearer in result.bearers:
        on = [np.asarray(result.signal("vertical", bearer=bearer, rail=rail)) for rail in rails]
        on = [values for values in on if not np.isnan(values[0])]
        vertical = np.min(on, axis=0)
        lift[bearer] = float(vertical[window].max())
        lateral = next(values for values in (result.signal("lateral", bearer=bearer, rail=rail)
                                             for rail in rails) if not np.isnan(values[0]))
        throw[bearer] = float(lateral[end])
        final[bearer] = float(lateral[-1])
    return ThrowMetrics(steps, peaks, lift, throw, final)


@dataclass(frozen=True)
class Requirement:
    """One requirement checked: name, limit text, our value, pass, the paper's value."""

    name: str
    limit: str
    value: float
    unit: str
    passed: bool
    paper: float | None


def check_requirements(metrics: ThrowMetrics, requirements: dict[str, float],
                       required_clearance: dict[str, float], cam_throw: dict[str, float],
                       margins: tuple[float, float] | None = None,
                       paper: dict[str, float | None] | None = None) -> list[Requirement]:
    """The paper's requirements (``requirements`` from paper_tables.toml) on a run.

    The worst powered drive is judged for rise, settling and overshoot.  ``margins``
    is (gain margin [dB], phase margin [deg]) of the design's loop.
    """
    paper = paper or {}
    rows: list[Requirement] = []
    if margins is not None:
        gain, phase = margins
        rows.append(Requirement("phase margin", f"> {requirements['phase_margin_deg_min']:g} deg",
                                phase, "deg", phase > requirements["phase_margin_deg_min"],
                                paper.get("phase_margin")))
        rows.append(Requirement("gain margin", f"> {requirements['gain_margin_db_min']:g} dB",
                                gain, "dB", gain > requirements["gain_margin_db_min"],
                                paper.get("gain_margin")))
    steps = list(metrics.step.values())
    if steps:
        rise = max(s.rise_time for s in steps)
        settling = max(s.settling_time for s in steps)
        overshoot = max(s.overshoot_percent for s in steps)
        rows += [
            Requirement("rise time (10-90 %)", f"< {requirements['rise_time_s_max']:g} s", rise,
                        "s", rise < requirements["rise_time_s_max"], paper.get("rise_time")),
            Requirement("settling time (2 % band, from the command)",
                        f"< {requirements['settling_time_s_max']:g} s", settling, "s",
                        settling < requirements["settling_time_s_max"], paper.get("settling")),
            Requirement("overshoot", f"< {requirements['overshoot_percent_max']:g} %", overshoot,
                        "%", overshoot < requirements["overshoot_percent_max"], None),
        ]
    peak_drive = max(metrics.peak_current, key=metrics.peak_current.__getitem__)
    peak = metrics.peak_current[peak_drive]
    rows.append(Requirement(f"peak motor current ({peak_drive})",
                            f"< {requirements['motor_current_A_max']:g} A", peak, "A",
                            peak < requirements["motor_current_A_max"],
                            paper.get("peak_current")))
    for bearer, clearance in required_clearance.items():
        if clearance > 0.0:
            lift = metrics.lift[bearer]
            rows.append(Requirement(f"lift at {bearer}", f"> {1e3 * clearance:.1f} mm",
                                    1e3 * lift, "mm", lift > clearance,
                                    paper.get(f"lift_{bearer}")))
    first = next(iter(cam_throw))
    throw = metrics.throw[first]
    rows.append(Requirement(f"throw at {first}", f"{1e3 * cam_throw[first]:.1f} +- "
                            f"{1e3 * THROW_TOLERANCE:g} mm", 1e3 * throw, "mm",
                            abs(throw - cam_throw[first]) <= THROW_TOLERANCE,
                            paper.get("throw")))
    return rows
