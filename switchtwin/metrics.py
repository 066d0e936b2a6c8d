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
  of the rails it is on) during a move, against the bearer's required clearance;
- throw (position): each bearer's lateral displacement (on the first rail it is on)
  at the end of a move's window, against the cam's lateral pin position at the
  commanded angle, r (1 - cos theta) (2 r for the forward throw, 0 for the return);
  B1 must be within 1 mm of it;
- tracking error: max |theta - theta_command| of each live drive's cam angle during a
  move's window, theta_command the shaped command the controller follows.  Limit: the
  settling band (2 % of the step, 3.6 deg for 180 deg), so that a drive that passes
  follows its command closer than the band it must settle in, and the rise and
  settling times are then those of the command itself; at B1's 66.6 mm crank 3.6 deg
  is at most 4.2 mm of pin travel, inside the 10 mm half width of the slot.

- seated: at the end of a move every bearer deck and sleeper support carries the rail
  (the least of their upward forces above 1 N): a rail that floats over a support, or
  lands on its pins instead of its decks, fails;
- on the rail's shape: each bearer after the first at the end of a move within 1 mm of
  where the rail's own lateral bending shape through the first bearer's position puts it
  (the shape of an FE static solve under a lateral load at the first bearer alone,
  :func:`switchtwin.design.lateral_statics`): cams that throw a bearer off the shape
  lock a lateral force in its slot;
- level at the toe: the first bearer's vertical displacement at the end of a move within
  0.5 mm of its deck, so that the toe lines up with the rail it meets.

Every move of a run is judged (the forward throw and the return): its rise, settling,
overshoot, tracking error, the lift at each bearer with a required clearance, B1's
lateral position and level at the end of the move, the other bearers' positions against
the rail's shape, and the seating on every deck and support.  Each requirement says what decides it: the
chosen command (rise and settling of a shaped command, which a drive that tracks it
reproduces: the table shows the command's own figures beside ours) or the physics
(tracking error, overshoot, peak current, lifts, throws, stability margins).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from switchtwin.results import Result

#: Settling band, as a fraction of the step.
SETTLING_BAND = 0.02
#: Tolerance on B1's final throw [m].
THROW_TOLERANCE = 1e-3
#: Tolerance on the other bearers' positions against the rail's lateral shape [m].
SHAPE_TOLERANCE = 1e-3
#: Tolerance on the first bearer's level against its deck at the end of a move [m].
LEVEL_TOLERANCE = 0.5e-3
#: The least upward force [N] a deck or support must carry for the rail to be seated.
SEATED_LOAD = 1.0
#: Tracking-error limit, as a fraction of the step (the settling band: module docstring).
TRACKING_FRACTION = SETTLING_BAND
#: Disk-based gain margin required of all live loops together [dB]: the paper's 6 dB
#: single-loop gain requirement, asked of simultaneous gain and phase changes in every
#: live loop.  The same balanced disk (alpha = 2 (g - 1) / (g + 1), g = 10^(6/20))
#: guarantees 2 arctan(alpha / 2) = 36.8 deg of phase in every loop at once.
DISK_GAIN_MARGIN_DB_MIN = 6.0
_DISK_HALF = (10 ** (DISK_GAIN_MARGIN_DB_MIN / 20) - 1) / (10 ** (DISK_GAIN_MARGIN_DB_MIN / 20) + 1)
#: Disk-based phase margin of the same disk [deg].
DISK_PHASE_MARGIN_DEG_MIN = float(np.rad2deg(2 * np.arctan(_DISK_HALF)))
#: What decides a requirement's figure.
COMMAND, PHYSICS = "command", "physics"


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of one drive's cam angle for one move (SI: s, %)."""

    rise_time: float
    settling_time: float
    overshoot_percent: float
    final_error: float


def _first_crossings(time: NDArray, signals: NDArray, level: float) -> NDArray:
    """(D,) when each row of ``signals`` (D, n) first reaches ``level`` from below, linear
    between samples (``time[0]`` if it starts there, NaN if it never does)."""
    hits = signals >= level
    k = np.argmax(hits, axis=1)
    out = np.full(signals.shape[0], np.nan)
    for row in np.flatnonzero(hits.any(axis=1)):
        at = int(k[row])
        if at == 0:
            out[row] = time[0]
            continue
        s0, s1 = signals[row, at - 1], signals[row, at]
        fraction = 0.0 if s1 == s0 else (level - s0) / (s1 - s0)
        out[row] = time[at - 1] + fraction * (time[at] - time[at - 1])
    return out


def _window(time: NDArray, start: float, end: float) -> slice:
    """The samples of ``time`` (non-decreasing) in [start, end], as a slice."""
    return slice(int(np.searchsorted(time, start, "left")),
                 int(np.searchsorted(time, end, "right")))


def step_table(time: NDArray, angles: NDArray, command_time: float, start: float,
               target: float, window_end: float) -> list[StepMetrics]:
    """Rise, settling and overshoot of each row of ``angles`` (D, n) [rad] for a step
    start -> target at ``command_time``, judged on samples in [command_time,
    window_end] (see module): one :class:`StepMetrics` per row (each row one signal on
    ``time`` (n,); rows, so that each signal's samples are contiguous)."""
    inside = _window(time, command_time, window_end)
    t, a = time[inside], angles[:, inside]
    step = target - start
    rising = step > 0
    progress = (a - start) / step
    rise = _first_crossings(t, progress, 0.9) - _first_crossings(t, progress, 0.1)
    outside = np.abs(a - target) > SETTLING_BAND * abs(step)
    last = outside.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1)
    beyond = ((a - target) if rising else (target - a)).max(axis=1)
    rows = []
    for row in range(a.shape[0]):
        if not outside[row].any():
            settling = 0.0
        elif outside[row, -1]:
            settling = float("inf")
        else:
            settling = float(t[last[row] + 1] - command_time)
        overshoot = max(0.0, float(beyond[row])) / abs(step) * 100.0
        rows.append(StepMetrics(float(rise[row]), settling, overshoot,
                                float(a[row, -1] - target)))
    return rows


def step_metrics(time: NDArray, angle: NDArray, command_time: float, start: float,
                 target: float, window_end: float) -> StepMetrics:
    """:func:`step_table` of one signal ``angle`` (n,) [rad]."""
    return step_table(time, np.asarray(angle)[None, :], command_time, start, target,
                      window_end)[0]


@dataclass(frozen=True)
class Move:
    """One commanded move of the cams: ``start`` -> ``target`` [rad] at ``command_time``
    [s], judged on [command_time, window_end] [s]; ``name`` ("forward", "return")."""

    name: str
    command_time: float
    window_end: float
    start: float
    target: float


def moves_of(commands: tuple[tuple[float, float], ...], duration: float,
             initial: float = 0.0) -> list[Move]:
    """The moves of a scenario's command steps (time [s], angle [rad]): each judged until
    the next step or the end of the run [s]; the first is "forward", one back to the
    starting angle "return", any other "move k"."""
    moves, previous = [], initial
    for k, (moment, angle) in enumerate(commands):
        end = commands[k + 1][0] if k + 1 < len(commands) else duration
        name = ("forward" if k == 0 else "return" if np.isclose(angle, initial)
                else f"move {k + 1}")
        moves.append(Move(name, float(moment), float(end), float(previous), float(angle)))
        previous = angle
    return moves


@dataclass(frozen=True)
class MoveMetrics:
    """What one move did (SI: s, %, rad, m).

    ``step`` and ``tracking_error`` per live drive; ``lift`` (max during the window),
    ``position`` (lateral at its end) and ``level`` (vertical at its end, the lowest rail)
    per bearer; ``command``: the shaped command's own step figures (what rise and settling
    are when a drive tracks it exactly); ``seating``: (the least loaded deck or support,
    its upward force [N]) at the move's end (None without either)."""

    move: Move
    step: dict[str, StepMetrics]
    tracking_error: dict[str, float]
    lift: dict[str, float]
    position: dict[str, float]
    command: StepMetrics
    level: dict[str, float] | None = None
    seating: tuple[str, float] | None = None


@dataclass(frozen=True)
class ThrowMetrics:
    """What a run did: per drive, per bearer (SI).  ``step``, ``lift`` and ``throw`` are
    the first move's (``moves[0]``); ``moves`` holds every move."""

    step: dict[str, StepMetrics]          # per live drive, first move
    peak_current: dict[str, float]        # per drive [A]
    lift: dict[str, float]                # per bearer [m]
    throw: dict[str, float]               # per bearer [m], end of the first move
    final_position: dict[str, float]      # per bearer [m], end of the run
    moves: tuple[MoveMetrics, ...] = ()


def _bearer_signals(result: Result, bearer: str) -> tuple[NDArray, NDArray]:
    """(lowest vertical of the rails the bearer is on, lateral on its first rail) [m]."""
    rails = result._label_list("rail")
    on = [np.asarray(result.signal("vertical", bearer=bearer, rail=rail)) for rail in rails]
    vertical = np.min([values for values in on if not np.isnan(values[0])], axis=0)
    lateral = next(values for values in (result.signal("lateral", bearer=bearer, rail=rail)
                                         for rail in rails) if not np.isnan(values[0]))
    return vertical, np.asarray(lateral)


def move_metrics(result: Result, move: Move, live: list[str], command: NDArray,
                 bearers: dict[str, tuple[NDArray, NDArray]] | None = None) -> MoveMetrics:
    """The metrics of one move (module docstring); ``command`` [rad] is the shaped
    command on ``result.time``; ``bearers``: each bearer's :func:`_bearer_signals`, if
    already read."""
    time = result.time
    window = _window(time, move.command_time, move.window_end)
    end = window.stop - 1
    args = (move.command_time, move.start, move.target, move.window_end)
    drives = result.drives
    chosen = [drives.index(d) for d in live]
    angles = np.ascontiguousarray(result.array("cam_angle")[window, :][:, chosen].T)
    steps = dict(zip(live, step_table(time[window], angles, *args), strict=True))
    error = np.abs(angles - command[window]).max(axis=1, initial=0.0)
    tracking = {drive: float(error[k]) for k, drive in enumerate(live)}
    lift, position, level = {}, {}, {}
    for bearer in result.bearers:
        vertical, lateral = (bearers[bearer] if bearers is not None
                             else _bearer_signals(result, bearer))
        lift[bearer] = float(vertical[window].max())
        position[bearer] = float(lateral[end])
        level[bearer] = float(vertical[end])
    return MoveMetrics(move, steps, tracking, lift, position,
                       step_metrics(time, command, *args), level, seating(result, end))


def seating(result: Result, index: int) -> tuple[str, float] | None:
    """The least loaded of the result's bearer decks and sleeper supports at sample
    ``index``: (its name, e.g. "deck B2 A" or "support S4 B", its upward force [N]); None
    where the design has neither."""
    names = ["deck_force"] + (["support_force_vertical"] if result.supports else [])
    forces = result.sample(names, [index])
    rails = result._label_list("rail")
    least = None
    for name, labels, what in (("deck_force", result.bearers, "deck"),
                               ("support_force_vertical", result.supports, "support")):
        if name not in forces:
            continue
        values = forces[name][0]                     # (rails, sites), NaN where none
        for r, rail in enumerate(rails):
            for k, site in enumerate(labels):
                value = float(values[r, k])
                if value == value and (least is None or value < least[1]):
                    least = (f"{what} {site} {rail}", value)
    return least


def throw_metrics(result: Result, moves: list[Move], live: list[list[str]],
                  command: NDArray) -> ThrowMetrics:
    """The metrics of every move of a run (``live[k]``: the drives live through move k;
    ``command`` [rad] the shaped command on ``result.time``)."""
    bearers = {bearer: _bearer_signals(result, bearer) for bearer in result.bearers}
    per_move = tuple(move_metrics(result, move, drives, command, bearers)
                     for move, drives in zip(moves, live, strict=True))
    currents = result.array("current")
    peaks = {drive: float(np.abs(currents[:, k]).max())
             for k, drive in enumerate(result.drives)}
    final = {bearer: float(signals[1][-1]) for bearer, signals in bearers.items()}
    first = per_move[0]
    return ThrowMetrics(first.step, peaks, first.lift, first.position, final, per_move)


@dataclass(frozen=True)
class Requirement:
    """One requirement checked: name, limit text, our value, pass, the paper's value;
    ``move`` it judges ("" for the run or the loops), ``decided_by`` ("command": set by
    the chosen command; "physics": by the model), the command's own figure where it has
    one, ``where`` (the drive or loops the value is of), and the bounds the value must lie
    within, ``low`` and ``high`` (None: no bound on that side; in ``unit``)."""

    name: str
    limit: str
    value: float
    unit: str
    passed: bool
    paper: float | None
    move: str = ""
    decided_by: str = PHYSICS
    command: float | None = None
    where: str = ""
    low: float | None = None
    high: float | None = None

    @property
    def margin(self) -> float | None:
        """How far ``value`` is inside its bounds ``low`` / ``high`` (the numbers of
        ``limit``, in ``unit``): the distance to the nearer one, negative outside; None
        for a requirement without numeric bounds."""
        sides = [self.value - self.low] if self.low is not None else []
        sides += [self.high - self.value] if self.high is not None else []
        return min(sides) if sides else None


def margin_requirements(loops: Any, requirements: dict[str, float],
                 paper: dict[str, float | None]) -> list[Requirement]:
    """Worst single-loop margins of the live loops, and their disk margin together."""
    rows: list[Requirement] = []
    if not loops.single:
        return rows
    phase_drive = min(loops.single, key=lambda d: loops.single[d].phase_margin_deg)
    gain_drive = min(loops.single, key=lambda d: loops.single[d].gain_margin_db)
    phase = loops.single[phase_drive].phase_margin_deg
    gain = loops.single[gain_drive].gain_margin_db
    count = f"{len(loops.single)} live loop{'s' if len(loops.single) > 1 else ''}"
    rows.append(Requirement("phase margin", f"> {requirements['phase_margin_deg_min']:g} deg",
                            phase, "deg", phase > requirements["phase_margin_deg_min"],
                            paper.get("phase_margin"),
                            where=f"{phase_drive}, worst of {count}, each alone",
                            low=requirements["phase_margin_deg_min"]))
    rows.append(Requirement("gain margin", f"> {requirements['gain_margin_db_min']:g} dB",
                            gain, "dB", gain > requirements["gain_margin_db_min"],
                            paper.get("gain_margin"),
                            where=f"{gain_drive}, worst of {count}, each alone",
                            low=requirements["gain_margin_db_min"]))
    disk = loops.disk
    rows.append(Requirement("disk gain margin", f"> {DISK_GAIN_MARGIN_DB_MIN:g} dB",
                            disk.gain_margin_db, "dB",
                            disk.gain_margin_db > DISK_GAIN_MARGIN_DB_MIN, None,
                            where=f"all {count} at once", low=DISK_GAIN_MARGIN_DB_MIN))
    rows.append(Requirement("disk phase margin", f"> {DISK_PHASE_MARGIN_DEG_MIN:.1f} deg",
                            disk.phase_margin_deg, "deg",
                            disk.phase_margin_deg > DISK_PHASE_MARGIN_DEG_MIN, None,
                            where=f"all {count} at once", low=DISK_PHASE_MARGIN_DEG_MIN))
    return rows


def _move_rows(move: MoveMetrics, requirements: dict[str, float],
               required_clearance: dict[str, float], cam_throw: dict[str, float],
               paper: dict[str, float | None],
               shape: dict[str, float] | None = None) -> list[Requirement]:
    """Rise, settling, overshoot and tracking of the worst live drive, the lifts, B1's
    position and level, the other bearers' positions against the rail's lateral ``shape``
    (each bearer's position as a fraction of the first's), and the seating at the end of
    one move."""
    forward = move.move.name == "forward"
    prefix = "" if forward else f"{move.move.name}: "
    given = paper if forward else {}
    name = move.move.name
    rows: list[Requirement] = []
    steps = move.step
    if steps:
        rise_drive = max(steps, key=lambda d: steps[d].rise_time)
        settle_drive = max(steps, key=lambda d: steps[d].settling_time)
        over_drive = max(steps, key=lambda d: steps[d].overshoot_percent)
        track_drive = max(move.tracking_error, key=move.tracking_error.__getitem__)
        rise, settling = steps[rise_drive].rise_time, steps[settle_drive].settling_time
        overshoot = steps[over_drive].overshoot_percent
        tracking = np.rad2deg(move.tracking_error[track_drive])
        band = np.rad2deg(TRACKING_FRACTION * abs(move.move.target - move.move.start))
        rows += [
            Requirement(f"{prefix}rise time (10-90 %)", f"< {requirements['rise_time_s_max']:g} s",
                        rise, "s", rise < requirements["rise_time_s_max"],
                        given.get("rise_time"), name, COMMAND, move.command.rise_time,
                        rise_drive, high=requirements["rise_time_s_max"]),
            Requirement(f"{prefix}settling time (2 % band, from the command)",
                        f"< {requirements['settling_time_s_max']:g} s", settling, "s",
                        settling < requirements["settling_time_s_max"], given.get("settling"),
                        name, COMMAND, move.command.settling_time, settle_drive,
                        high=requirements["settling_time_s_max"]),
            Requirement(f"{prefix}overshoot", f"< {requirements['overshoot_percent_max']:g} %",
                        overshoot, "%", overshoot < requirements["overshoot_percent_max"], None,
                        name, PHYSICS, move.command.overshoot_percent, over_drive,
                        high=requirements["overshoot_percent_max"]),
            Requirement(f"{prefix}tracking error", f"< {band:.1f} deg", tracking, "deg",
                        tracking < band, None, name, PHYSICS, 0.0, track_drive, high=band),
        ]
    for bearer, clearance in required_clearance.items():
        if clearance > 0.0:
            lift = move.lift[bearer]
            rows.append(Requirement(f"{prefix}lift at {bearer}", f"> {1e3 * clearance:.1f} mm",
                                    1e3 * lift, "mm", lift > clearance,
                                    given.get(f"lift_{bearer}"), name, PHYSICS,
                                    low=1e3 * clearance))
    first = next(iter(cam_throw))
    reached = move.position[first]
    wanted = cam_throw[first] * (1 - np.cos(move.move.target)) / 2
    label = "throw" if forward else "position"
    rows.append(Requirement(f"{prefix}{label} at {first}", f"{1e3 * wanted:.1f} +- "
                            f"{1e3 * THROW_TOLERANCE:g} mm", 1e3 * reached, "mm",
                            abs(reached - wanted) <= THROW_TOLERANCE, given.get("throw"),
                            name, PHYSICS, low=1e3 * (wanted - THROW_TOLERANCE),
                            high=1e3 * (wanted + THROW_TOLERANCE)))
    if move.level is not None:
        level = move.level[first]
        rows.append(Requirement(f"{prefix}level at {first} (on its deck)",
                                f"0.0 +- {1e3 * LEVEL_TOLERANCE:g} mm", 1e3 * level, "mm",
                                abs(level) <= LEVEL_TOLERANCE, None, name, PHYSICS,
                                low=-1e3 * LEVEL_TOLERANCE, high=1e3 * LEVEL_TOLERANCE))
    for bearer, ratio in (shape or {}).items():
        if bearer == first or bearer not in move.position:
            continue
        on_shape = ratio * reached
        at = move.position[bearer]
        rows.append(Requirement(f"{prefix}{bearer} on the rail's shape",
                                f"{1e3 * on_shape:.1f} +- {1e3 * SHAPE_TOLERANCE:g} mm",
                                1e3 * at, "mm", abs(at - on_shape) <= SHAPE_TOLERANCE, None,
                                name, PHYSICS, low=1e3 * (on_shape - SHAPE_TOLERANCE),
                                high=1e3 * (on_shape + SHAPE_TOLERANCE)))
    if move.seating is not None:
        where, load = move.seating
        rows.append(Requirement(f"{prefix}seated: least deck or support load",
                                f"> {SEATED_LOAD:g} N", load, "N", load > SEATED_LOAD, None,
                                name, PHYSICS, None, where, low=SEATED_LOAD))
    return rows


def check_requirements(metrics: ThrowMetrics, requirements: dict[str, float],
                       required_clearance: dict[str, float], cam_throw: dict[str, float],
                       loops: Any = None,
                       paper: dict[str, float | None] | None = None,
                       shape: dict[str, float] | None = None) -> list[Requirement]:
    """The paper's requirements (``requirements`` from paper_tables.toml) and ours (the
    tracking error, the disk margins) on a run: every move, the worst live drive of each.

    ``loops`` (a :class:`switchtwin.control.margins.LoopSet`, or None) holds the live
    loops' single-loop margins and their disk margin at the scenario's operating point;
    ``shape``: the rail's lateral shape at each bearer as a fraction of the first
    bearer's (None: not judged).
    """
    paper = paper or {}
    rows: list[Requirement] = ([] if loops is None
                               else margin_requirements(loops, requirements, paper))
    moves = metrics.moves
    rows += _move_rows(moves[0], requirements, required_clearance, cam_throw, paper, shape)
    peak_drive = max(metrics.peak_current, key=metrics.peak_current.__getitem__)
    peak = metrics.peak_current[peak_drive]
    rows.append(Requirement(f"peak motor current ({peak_drive})",
                            f"< {requirements['motor_current_A_max']:g} A", peak, "A",
                            peak < requirements["motor_current_A_max"],
                            paper.get("peak_current"), "", PHYSICS, None, peak_drive,
                            high=requirements["motor_current_A_max"]))
    for move in moves[1:]:
        rows += _move_rows(move, requirements, required_clearance, cam_throw, paper, shape)
    return rows
