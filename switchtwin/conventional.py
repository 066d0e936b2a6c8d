"""The verdicts of a conventional switch's throws: each move of a point machine judged from
the run's own events and signals (its lock, its detection, its protection), against the
limits below and against what a scenario's gauge test expects.

Per move of the command (:func:`switchtwin.metrics.moves_of`) and per point machine (a
drive on a drive-rod bearer whose lock reads two stock-rail contacts):

- **locked**: its lock engaged in the move (the event
  :mod:`switchtwin.parts.lock` makes: the closing rail within the lock's gap of its stock
  rail as the crank entered the lock zone); "blocked" where it could not;
- **detected**: the end the move goes to is detected at the move's end (the closing
  rail's gap within the detection's make gap, :func:`switchtwin.parts.lock.detection`);
- **throw time**: from the command to detection made [s], within :data:`THROW_TIME_LIMIT`
  (a normal throw; no value where detection is never made);
- **no protection cut**: no over-current trip, stall time-out, thermal trip nor throw-time
  supervision in the move.

A scenario may expect otherwise of its first move (``[expect]`` in its file: a gauge that
must not lock, or must not be detected): then "locked" and "detected" pass where the run
does what the standard expects, and a cut by the supervision is what the machine is meant
to do when it cannot lock.  Every value is the run's: the lock's gap from its event, the
detection from the gap signal, the times from the events.
"""

from __future__ import annotations

import math

import numpy as np

from switchtwin.design import Design
from switchtwin.metrics import PHYSICS, Requirement, moves_of
from switchtwin.results import Result
from switchtwin.scenarios import Scenario

#: The longest throw a normal throw may take [s] (assumed from the S700K's <= 6.6 s; UK
#: throws take 3-5 s and its M70 machines cut the motor at about 10 s).
THROW_TIME_LIMIT = 6.6
#: The events that mean the machine was cut by its protection.
PROTECTION = ("over-current trip", "stall time-out", "thermal trip", "throw-time supervision")


def point_machines(design: Design) -> list[str]:
    """The drives that are point machines with a lock (their bearer a drive rod that names
    its lock's contacts)."""
    return [spec.name for spec in design.drives
            if design.bearer(spec.bearer).mechanism == "drive-rod"
            and design.bearer(spec.bearer).lock_contacts]


def is_conventional(design: Design) -> bool:
    """Whether every bearer of ``design`` is a point machine's drive rod."""
    return all(bearer.mechanism == "drive-rod" for bearer in design.bearers)


def _events(result: Result, drive: str, start: float, end: float) -> list[tuple[float, str]]:
    """(time, label) of ``drive``'s events in [start, end) [s], from the run's log."""
    out = []
    for entry in result.attrs.get("events", "none").split("; "):
        if " at " not in entry:
            continue
        label, _, moment = entry.rpartition(" at ")
        t = float(moment.split()[0])
        if start <= t < end and drive in label.replace("+", " ").split():
            out.append((t, label))
    return out


def _lock_gap(label: str) -> float:
    """The gap [mm] a lock event's label gives ("lock engages PMM1 (gap 0.72 mm)"; NaN
    for none)."""
    return float(label.split("gap ")[1].split()[0]) if "gap " in label else math.nan


def move_verdicts(result: Result, design: Design, scenario: Scenario) -> list[Requirement]:
    """Every verdict of every move of every point machine (see the module docstring)."""
    rows: list[Requirement] = []
    time = result.time
    for k, move in enumerate(moves_of(scenario.commands, scenario.duration)):
        expect = scenario.expect if k == 0 else {}
        high = move.target > 0.5 * math.pi
        for drive in point_machines(design):
            lock_gap = 1e3 * design.drive_parameters(drive).lock_gap          # [mm]
            make = 1e3 * design.detection[0] if design.detection else math.nan
            events = _events(result, drive, move.command_time, move.window_end)
            labels = [label for _, label in events]
            engaged = [label for label in labels if label.startswith("lock engages")]
            blocked = [label for label in labels if label.startswith("lock blocked")]
            gap_mm = _lock_gap((engaged or blocked or [""])[0])
            want_lock = expect.get("locked", True)
            rows.append(Requirement(
                "locked" if want_lock else "not locked",
                "the lock engages" if want_lock else "the lock must not engage",
                gap_mm, "mm (gap at the lock)", bool(engaged) == want_lock, None,
                move.name, PHYSICS, where=drive,
                low=None if want_lock else lock_gap, high=lock_gap if want_lock else None))
            window = (time >= move.command_time) & (time < move.window_end)
            detected = result.signal("detection", detector=f"{drive} {'high' if high else 'low'}")
            inside = detected[window]
            final = bool(inside.size and inside[-1] > 0.5)
            want_detection = expect.get("detected", True)
            closing = result.signal("detection_gap",
                                    detector=f"{drive} {'high' if high else 'low'}")[window]
            rows.append(Requirement(
                "detected" if want_detection else "not detected",
                "detection made at the move's end" if want_detection
                else "detection not made", 1e3 * float(closing[-1]) if closing.size else math.nan,
                "mm (gap at the end)", final == want_detection, None, move.name, PHYSICS,
                where=drive, low=None if want_detection else make,
                high=make if want_detection else None))
            made = np.flatnonzero(inside > 0.5)
            if want_lock and want_detection:
                throw = (float(time[window][made[0]]) - move.command_time if made.size
                         else math.nan)
                rows.append(Requirement(
                    "throw time", f"<= {THROW_TIME_LIMIT:g} s", throw, "s",
                    bool(made.size) and throw <= THROW_TIME_LIMIT, None, move.name, PHYSICS,
                    where=drive, high=THROW_TIME_LIMIT))
            cuts = [label for label in labels if label.startswith(PROTECTION)]
            allowed = () if want_lock else ("throw-time supervision",)
            unexpected = [label for label in cuts if not label.startswith(allowed)]
            rows.append(Requirement(
                "no protection cut", "no trip" if want_lock else "no trip but the supervision",
                float(len(unexpected)), "cuts", not unexpected, None, move.name, PHYSICS,
                where=drive, high=0.0))
    return rows


def conventional_outcome(result: Result, design: Design, scenario: Scenario) -> str:
    """What each move did, from the run's events and detection: one clause per move and
    point machine ("forward: PMM1 locked at a 0.72-mm gap, detected 2.94 s after the
    command; ...")."""
    clauses = []
    time = result.time
    for move in moves_of(scenario.commands, scenario.duration):
        high = move.target > 0.5 * math.pi
        for drive in point_machines(design):
            events = _events(result, drive, move.command_time, move.window_end)
            parts = []
            for t, label in events:
                if label.startswith(("lock engages", "lock blocked")):
                    parts.append(("locked" if "engages" in label else
                                  "blocked at its lock") + f" at a {_lock_gap(label):.2f}-mm gap")
                elif label.startswith("clutch slips") and "clutch slipped" not in parts:
                    parts.append("clutch slipped")
                elif label.startswith(PROTECTION):
                    parts.append(f"{label.replace(' ' + drive, '')} cut it at {t:.2f} s")
            window = (time >= move.command_time) & (time < move.window_end)
            detected = result.signal("detection",
                                     detector=f"{drive} {'high' if high else 'low'}")[window]
            made = np.flatnonzero(detected > 0.5)
            parts.append(f"detected {time[window][made[0]] - move.command_time:.2f} s after "
                         "the command" if made.size and detected[-1] > 0.5
                         else "not detected")
            clauses.append(f"{move.name}: {drive} " + ", ".join(parts))
    return "; ".join(clauses) + "."
