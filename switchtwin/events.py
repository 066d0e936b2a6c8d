"""State events of the drives: what a guard crossing does (both integration paths).

The guards and the rule of which crossing is an event are compiled
(:mod:`switchtwin.parts.protection`, :func:`switchtwin.equations.guards`); an
integrator stops at the first crossing and calls :meth:`StateEvents.handle`, which
maps the drives' mode and the state:

- a **limit switch** or an **over-current trip** opens the drive (open circuit,
  its current set to 0, its brake engaged if the design has one); a limit switch
  opens the direction of travel only: the next command that moves the cam back
  re-arms its drive (:meth:`StateEvents.rearm`);
- the over-current and stall time-out guards only start and stop their timers: the
  trip itself is a deadline (:meth:`StateEvents.next_deadline`) that the integrator
  stops at, where the drive is cut (open);
- a **thermal trip** cuts a powered drive whose winding reaches its trip temperature;
- a braked motor **sticks** (held at rest, omega_M = 0) where it turns slower than
  its friction law's regularisation speed with a holding torque within the brake's
  capacity, and **slips** where the holding torque exceeds it;
- a freewheel diode **blocks** when its current has decayed to 0 (the current is then
  held at 0 exactly) and **conducts** again when the back EMF forward-biases it;
- a friction clutch **slips** when the gearhead spring's torque reaches its set torque (the
  way that torque points) and **sticks** when the slip's relative speed reverses (its
  anchor placed so that the spring holds the set torque, :mod:`switchtwin.parts.clutch`);
- a point machine's **lock**, entering a lock zone, engages if the closing rail is within
  the lock's gap of its stock rail, and is blocked (a stop at the lock's angle) if not
  (:mod:`switchtwin.parts.lock`); the next command releases it;
- the **throw-time supervision** is a deadline from each command: a drive still powered
  then is cut;
- a sleeper support's friction **slips** when its pad's spring force reaches mu N_k (in
  the direction its deflection points), and **sticks** when its slip's plastic rate
  reverses or the node lands on it (its anchor placed so that the spring holds the
  Coulomb force, :mod:`switchtwin.parts.support`).

Guards come in rows: one per drive, then one per connector (``row - n_drives``).

A drive that loses power (a fault, a limit switch, a trip) goes through
:func:`cut`; at every segment's start :meth:`StateEvents.settle` sticks a braked
motor that is (nearly) at rest and can be held (a brake engaged on a still shaft).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from switchtwin import equations as eq
from switchtwin.errors import SwitchtwinError
from switchtwin.parts import drive as drive_part
from switchtwin.parts import clutch as clutch_part
from switchtwin.parts import lock as lock_part
from switchtwin.parts import protection
from switchtwin.parts import stock_rail as stock_rail_part
from switchtwin.parts import support as support_part
from switchtwin.parts.drive import CAM_ANGLE, CURRENT, MOTOR_SPEED


def cut(system, mode, x: NDArray, indices: NDArray, terminal: str = "open",
        lost: bool = False):
    """``mode`` and ``x`` with the ``indices`` drives unpowered, their terminals in the
    ``terminal`` circuit ("open", "short", "diode": conducting the current's direction at
    the cut), their brakes engaged if the design has one; an open circuit's current is
    set to 0.  ``lost``: their power is lost to a fault (no command powers them again,
    :meth:`StateEvents.rearm_towards`)."""
    indices = np.asarray(indices, dtype=int)
    code = np.full(indices.size, drive_part.TERMINALS[terminal])
    current = x[system.layout.unit_state[indices, CURRENT]]
    if terminal == "diode":
        code = np.where(current >= 0.0, drive_part.DIODE_FORWARD, drive_part.DIODE_REVERSE)
    powered, engaged = mode.powered.copy(), mode.brake_engaged.copy()
    terminals, stuck, blocked = mode.terminal.copy(), mode.stuck.copy(), mode.blocked.copy()
    powered[indices] = False
    engaged[indices] = system.design.brake
    terminals[indices] = code
    stuck[indices] = False
    # A diode carries the current of the cut (its direction); with none it blocks until
    # the back EMF forward-biases it (:meth:`StateEvents.settle`).
    blocked[indices] = (terminal == "diode") & (current == 0.0)
    x = x.copy()
    if terminal == "open":
        x[system.layout.unit_state[indices, CURRENT]] = 0.0
    gone = mode.lost.copy()
    if lost:
        gone[indices] = True
    return replace(mode, powered=powered, brake_engaged=engaged, terminal=terminals,
                   stuck=stuck, blocked=blocked, lost=gone), x


#: The guards that start and stop a timer rather than act at once.
TIMERS = (protection.CURRENT, protection.STALL)
#: How fast [rad/s] an output must be driven into a lock zone at a segment's start for a
#: watching lock to be decided there (a throw's crank turns at about 1 rad/s; one at rest
#: in its zone, pressed on its stop, a new command released, is not entering it).
LOCK_ENTRY_SPEED = 1e-3
#: The key of a drive's throw-time supervision among the deadlines (not a guard: set at
#: each command).
SUPERVISION = protection.N_GUARDS
#: A run whose events come faster than CHATTER_EVENTS within CHATTER_WINDOW [s] stops
#: with an error (:meth:`StateEvents.settle`): a support's stick and slip on one landing, a
#: diode's few turns, come at tens of microseconds at the closest.
CHATTER_EVENTS, CHATTER_WINDOW = 200, 1e-4
#: ... and faster than STORM_EVENTS within STORM_WINDOW [s] (one every 5 us on average).
STORM_EVENTS, STORM_WINDOW = 2000, 1e-2


class StateEvents:
    """The state events of one run of ``system`` (it keeps the trip timers)."""

    def __init__(self, system) -> None:
        self.system = system
        #: Running timers, (drive, guard) -> when they trip [s]: the over-current trip's
        #: (guard CURRENT) and the stall time-out's (STALL).
        self.deadlines: dict[tuple[int, int], float] = {}
        self.log: list[tuple[float, str]] = []
        #: Drives a limit switch has cut, and the side (+1: beyond the top of the travel,
        #: -1: below its bottom): the switch opens the direction of travel only, so the
        #: next command that moves the cam back re-arms the drive (:meth:`rearm`).
        self.limited: dict[int, float] = {}
        #: Drives re-armed while still beyond their limit switch (moving back): not cut
        #: again until they are inside the travel.
        self.returning: set[int] = set()
        #: Drives their throw-time supervision cut: the next command powers them again.
        self.supervised: set[int] = set()
        #: Drives whose watching lock has been seen between its zones since its release.
        self._outside: set[int] = set()
        command = getattr(system.controller, "command", None)
        self._steps = tuple(getattr(command, "steps", ()))
        units = [unit.parameters for unit in system.assembly.units]
        #: Whether a command step is an event of its own: where a drive has a lock (which
        #: a command releases) or a throw-time supervision (which a command starts).
        self._commands_act = any(math.isfinite(p.throw_time_limit)
                                 or math.isfinite(p.lock_high) for p in units)

    def _name(self, drive: int) -> str:
        return self.system.drive_names[drive]

    def handle(self, guard: int, drive: int, t: float, mode, x: NDArray):
        """Apply the event of ``guard`` on ``drive`` (a guard row: a drive, or n_drives +
        a connector) at ``t``: (mode, x, label), label None where nothing a reader needs
        changed (a timer, a slip that turns)."""
        n_drives = self.system.layout.n_drives
        if drive >= n_drives:
            mode, label = self._support(guard, drive - n_drives, mode, x)
            if label:
                self.log.append((t, label))
            return mode, x, label
        name = self._name(drive)
        if guard in TIMERS:
            current = abs(float(x[self.system.layout.unit_state[drive, CURRENT]]))
            level, delay = self._timer(drive, guard)
            if current >= level:
                self.deadlines.setdefault((drive, guard), t + delay)
            else:
                self.deadlines.pop((drive, guard), None)
            return mode, x, None
        if guard == protection.HEAT:
            mode, x = cut(self.system, mode, x, [drive])
            label = f"thermal trip {name}"
        elif guard == protection.LIMIT:
            self._note_limit(drive, x)
            mode, x = cut(self.system, mode, x, [drive])
            label = f"limit switch {name}"
        elif guard == protection.SLIP:
            stuck = mode.stuck.copy()
            stuck[drive] = False
            mode, label = replace(mode, stuck=stuck), f"brake slips {name}"
        elif guard in (protection.CLUTCH_SLIP, protection.CLUTCH_STICK):
            mode, label = self._clutch(guard, drive, mode, x)
        elif guard == protection.LOCK:
            mode, label = self._lock(drive, mode, x)
        elif guard == protection.DIODE:
            mode, x, label = self._diode(mode, x, drive)
        else:
            mode, x = self._stick(mode, x, drive)
            label = f"brake holds {name}"
        if not mode.powered[drive]:
            self._forget(drive)
        self.log.append((t, label))
        return mode, x, label

    def _timer(self, drive: int, guard: int) -> tuple[float, float]:
        """(level [A], delay [s]) of ``drive``'s timer of ``guard`` (:data:`TIMERS`)."""
        p = self.system.assembly.units[drive].parameters
        return ((p.trip_current, p.trip_time) if guard == protection.CURRENT
                else (p.stall_current, p.stall_time))

    def _forget(self, drive: int) -> None:
        """Stop every timer of ``drive`` (an unpowered drive has none)."""
        for key in [key for key in self.deadlines if key[0] == drive]:
            del self.deadlines[key]

    # -- clutches and locks ---------------------------------------------------------------
    def _clutch(self, guard: int, drive: int, mode, x: NDArray):
        """Drive ``drive``'s clutch slips (the way the gearhead spring's torque points) or
        sticks (its anchor where the spring holds the set torque).  (mode, label)."""
        p = self.system.assembly.units[drive].parameters
        s = self.system.layout.unit_state[drive]
        motor, cam = float(x[s[1]]), float(x[s[CAM_ANGLE]])
        state, direction = mode.clutch.copy(), mode.clutch_direction.copy()
        anchor = mode.clutch_anchor.copy()
        if guard == protection.CLUTCH_SLIP:
            spring = clutch_part.spring_torque(p.gearhead_stiffness, p.gear_ratio, motor, cam,
                                               anchor[drive])
            direction[drive] = np.sign(spring) or 1.0
            state[drive] = clutch_part.SLIPPING
            label = f"clutch slips {self._name(drive)}"
        else:
            anchor[drive] = clutch_part.stick_anchor(p.gearhead_stiffness, p.gear_ratio, motor,
                                                     cam, direction[drive], p.clutch_torque)
            state[drive] = clutch_part.STUCK
            label = f"clutch holds {self._name(drive)}"
        return replace(mode, clutch=state, clutch_direction=direction,
                       clutch_anchor=anchor), label

    def lock_gap(self, drive: int, high: bool, x: NDArray) -> float:
        """The gap [m] the lock of ``drive`` reads at its high (or low) end: its stock-rail
        contact's, to the stock rail itself."""
        sw = self.system.packed
        c = int(sw.drive_par[drive, drive_part.LOCK_CON_HI_ if high else drive_part.LOCK_CON_LO_])
        par = sw.con_par[c]
        y = eq.port_value(x, sw, 2 * int(sw.con_port[c, 0]))[0]
        return float(stock_rail_part.gap(par[stock_rail_part.SIDE_],
                                         par[stock_rail_part.STOCK_FACE_], y))

    def _lock(self, drive: int, mode, x: NDArray):
        """Drive ``drive``'s output enters a lock zone: the lock engages if the closing
        rail is within its gap, else it is blocked there.  (mode, label)."""
        p = self.system.assembly.units[drive].parameters
        high = float(x[self.system.layout.unit_state[drive, CAM_ANGLE]]) > 0.5 * math.pi
        gap = self.lock_gap(drive, high, x)
        state = mode.lock.copy()
        self._outside.discard(drive)
        if lock_part.engages(gap, p.lock_gap):
            state[drive] = lock_part.ENGAGED
            what = "engages"
        else:
            state[drive] = lock_part.BLOCKED_HIGH if high else lock_part.BLOCKED_LOW
            what = "blocked"
        label = f"lock {what} {self._name(drive)} (gap {1e3 * gap:.2f} mm)"
        return replace(mode, lock=state), label

    def command(self, t: float, mode):
        """At a command step ``t`` [s]: :meth:`new_command`.  (mode, label or None)."""
        if not self._commands_act or not any(abs(moment - t) <= 1e-12
                                             for moment, _ in self._steps):
            return mode, None
        return self.new_command(t, mode)

    def new_command(self, t: float, mode):
        """A new command at ``t`` [s] (a command step, a host's new request): every lock
        released, and the throw-time supervision of each powered drive that has one
        started.  (mode, label or None)."""
        for d, unit in enumerate(self.system.assembly.units):
            limit = unit.parameters.throw_time_limit
            if mode.powered[d] and math.isfinite(limit):
                self.deadlines[(d, SUPERVISION)] = t + limit
        self._outside.clear()               # (a released lock may be inside its zone)
        if not np.any(mode.lock != lock_part.FREE):
            return mode, None
        label = "lock released " + "+".join(self._name(d) for d in
                                            np.flatnonzero(mode.lock != lock_part.FREE))
        self.log.append((t, label))
        return replace(mode, lock=np.full(mode.lock.size, lock_part.FREE)), label

    # -- sleeper supports ---------------------------------------------------------------
    def _support_state(self, c: int, x: NDArray) -> tuple[float, float, float]:
        """Support ``c``'s node: lateral displacement y [m], its rate [m/s] and its
        friction load N_k [N] (:func:`switchtwin.parts.support.friction_load`)."""
        sw = self.system.packed
        j = 2 * int(sw.con_port[c, 0])
        y, vy = eq.port_value(x, sw, j)
        z, vz = eq.port_value(x, sw, j + 1)
        par = sw.con_par[c]
        load = support_part.friction_load(par[support_part.K_], par[support_part.EPS_], z)[0]
        return y, vy, load

    def _support(self, guard: int, c: int, mode, x: NDArray):
        """Support ``c``'s friction event: breakaway (``SLIP``) or the reversal of its slip,
        or a landing against it (``STICK``).  Returns (mode, label or None)."""
        par = self.system.packed.con_par[c]
        name = self.system.assembly.connectors[c].label
        y, vy, normal = self._support_state(c, x)
        friction, direction = mode.friction.copy(), mode.direction.copy()
        anchor = mode.anchor.copy()
        label = None
        if guard == protection.SLIP:
            # Its anchor slides the way the held deflection points (the elasto-plastic
            # contact flows along its spring's reaction), whichever way the node moves.
            stretch = y - anchor[c]
            direction[c] = np.sign(stretch) if stretch != 0.0 else (np.sign(vy) or 1.0)
            friction[c] = support_part.SLIPPING
            label = f"{name} slips"
        elif normal > support_part.WATCHED_LOAD:
            # The slip stops (its plastic rate reversed, or the node landed against it):
            # stuck with the force it had slipping, the spring holding the Coulomb force,
            # k_t (y - a) = mu N s (a hair inside it, so that its breakaway guard starts at
            # >= 0 to round-off); it breaks away again the way its load then pushes it.
            held = direction[c] * par[support_part.MU_] * normal * (1.0 - 1e-9)
            anchor[c] = y - held / par[support_part.KT_]
            friction[c] = support_part.STUCK
            label = f"{name} sticks"
        return replace(mode, friction=friction, direction=direction, anchor=anchor), label

    def _note_limit(self, drive: int, x: NDArray) -> None:
        angle = float(x[self.system.layout.unit_state[drive, CAM_ANGLE]])
        self.limited[drive] = 1.0 if angle > 0.5 * math.pi else -1.0

    def next_rearm(self, t: float) -> float:
        """The next command step after ``t`` [s] while a limit switch has cut a drive (the
        moment it may re-arm it) or where commands act (locks, supervision), else inf: the
        integrators end a segment there."""
        if not self.limited and not self.supervised and not self._commands_act:
            return math.inf
        return min((moment for moment, _ in self._steps if moment > t + 1e-12),
                   default=math.inf)

    def rearm(self, t: float, mode, x: NDArray):
        """At a command step starting at ``t``: give power back to each drive a limit
        switch cut whose new command moves its cam back inside the travel, and to each
        drive its throw-time supervision cut (a new command is a new throw; its cascade's
        integrators restart from 0).  Returns (mode, x, label or None)."""
        step = next((angle for moment, angle in self._steps if abs(moment - t) <= 1e-12),
                    None)
        if step is None or not (self.limited or self.supervised):
            return mode, x, None
        angles = x[self.system.layout.unit_state[:, CAM_ANGLE]]
        return self.rearm_towards(t, mode, x, np.sign(step - angles), supervision=True)

    def rearm_towards(self, t: float, mode, x: NDArray, directions: NDArray,
                      supervision: bool = False):
        """Power back at ``t`` each drive a limit switch cut that ``directions`` (per drive:
        +1, -1, 0; a host's command or voltage, a command step) now moves back inside its
        travel, and with ``supervision`` each drive its throw-time supervision cut.
        Returns (mode, x, label or None)."""
        # (a drive whose power a fault took stays unpowered, whatever it was cut by before)
        back = [d for d, side in self.limited.items()
                if side * directions[d] < 0.0 and not mode.lost[d]]
        supervised = (sorted(d for d in self.supervised - set(back) if not mode.lost[d])
                      if supervision else [])
        if supervision:
            self.supervised.clear()
        if not back and not supervised:
            return mode, x, None
        powered, engaged = mode.powered.copy(), mode.brake_engaged.copy()
        stuck, terminal = mode.stuck.copy(), mode.terminal.copy()
        x = x.copy()
        for d in back:
            del self.limited[d]
            self.returning.add(d)
        for d in (*back, *supervised):
            powered[d], engaged[d], stuck[d], terminal[d] = True, False, False, 0
            for k in range(5, 8):
                index = self.system.layout.unit_state[d, k]
                if index >= 0:
                    x[index] = 0.0
        labels = []
        if back:
            labels.append("limit switch re-armed " + "+".join(self._name(d) for d in back))
        if supervised:
            labels.append("re-armed after its supervision "
                          + "+".join(self._name(d) for d in supervised))
        label = "; ".join(labels)
        self.log.append((t, label))
        return (replace(mode, powered=powered, brake_engaged=engaged, stuck=stuck,
                        terminal=terminal), x, label)

    def _diode(self, mode, x: NDArray, drive: int):
        """Drive ``drive``'s freewheel diode switches: a conducting one blocks (its current,
        decayed to 0, held at 0), a blocking one conducts.  (mode, x, label)."""
        blocked = mode.blocked.copy()
        blocked[drive] = not blocked[drive]
        x = x.copy()
        x[self.system.layout.unit_state[drive, CURRENT]] = 0.0     # either way, from i = 0
        action = "blocks" if blocked[drive] else "conducts"
        return replace(mode, blocked=blocked), x, f"diode {action} {self._name(drive)}"

    def _stick(self, mode, x: NDArray, drive: int):
        stuck = mode.stuck.copy()
        stuck[drive] = True
        x = x.copy()
        x[self.system.layout.unit_state[drive, MOTOR_SPEED]] = 0.0
        return replace(mode, stuck=stuck), x

    def next_deadline(self) -> float:
        """The earliest pending trip [s] (inf: none)."""
        return min(self.deadlines.values(), default=math.inf)

    def at_segment_start(self, t: float, mode, x: NDArray):
        """Everything due at a segment's start ``t`` [s], in order: trips whose deadline has
        come (:meth:`trip`), drives a command re-arms (:meth:`rearm`), and the mode made to
        agree with every guard's level (:meth:`settle`).  Returns (mode, x, label of what
        changed, or None)."""
        labels = []
        if self.next_deadline() <= t + 1e-12:
            mode, x, label = self.trip(t, mode, x)
            labels.append(label)
        mode, x, label = self.rearm(t, mode, x)
        labels.append(label)
        mode, label = self.command(t, mode)
        labels.append(label)
        mode, x, label = self.settle(t, mode, x)
        labels.append(label)
        return mode, x, "; ".join(label for label in labels if label) or None

    def next_stop(self, t: float) -> float:
        """Where a segment from ``t`` [s] must end at the latest: a trip's deadline or a
        command step that may re-arm a drive (inf: none)."""
        return min(self.next_deadline(), self.next_rearm(t))

    def trip(self, t: float, mode, x: NDArray):
        """Cut every drive whose timer is due at ``t`` (an over-current trip, a stall
        time-out): (mode, x, label)."""
        due = sorted(key for key, moment in self.deadlines.items() if moment <= t + 1e-12)
        for key in due:
            del self.deadlines[key]
        due = [(d, guard) for d, guard in due if mode.powered[d]]
        if not due:
            return mode, x, None
        drives = sorted({d for d, _ in due})
        mode, x = cut(self.system, mode, x, drives)
        self.supervised |= {d for d, kind in due if kind == SUPERVISION}
        for d in drives:
            self._forget(d)
        labels = []
        for guard, what in ((protection.CURRENT, "over-current trip"),
                            (protection.STALL, "stall time-out"),
                            (SUPERVISION, "throw-time supervision")):
            names = [self._name(d) for d, kind in due if kind == guard]
            if names:
                labels.append(f"{what} " + "+".join(names))
        label = "; ".join(labels)
        self.log.append((t, label))
        return mode, x, label

    def settle(self, t: float, mode, x: NDArray):
        """Make the mode agree with the state at a segment's start ``t`` [s], for every
        guard by its level (an integrator stops at the first crossing only, and a drive
        whose guard crossed at the same instant, a twin drive, or one already beyond at a
        scheduled event, would otherwise never see its event): a powered drive beyond a
        limit switch or over its trip temperature is cut, one over a timer's level
        (over-current, stall time-out) without that timer starts it (and one under it
        stops it), a stuck
        brake over its capacity slips, a slipping braked motor slower than the
        regularisation speed within the capacity sticks, and a freewheel diode blocks
        (conducting, its current at or past 0) or conducts (blocking, forward-biased).
        Forgets the timers of unpowered
        drives.  Returns (mode, x, label: what changed, or None)."""
        for d in {key[0] for key in self.deadlines}:
            if not mode.powered[d]:
                self._forget(d)
        guards = self.guards(t, mode, x)
        n_drives = self.system.layout.n_drives
        changed = []
        self.returning -= {d for d in self.returning if guards[d, protection.LIMIT] > 0.0}
        beyond = [d for d in range(n_drives)
                  if mode.powered[d] and guards[d, protection.LIMIT] <= 0.0
                  and d not in self.returning]
        if beyond:
            for d in beyond:
                self._note_limit(d, x)
            mode, x = cut(self.system, mode, x, beyond)
            changed += [f"limit switch {self._name(d)}" for d in beyond]
        hot = [d for d in range(n_drives)
               if mode.powered[d] and guards[d, protection.HEAT] <= 0.0]
        if hot:
            mode, x = cut(self.system, mode, x, hot)
            changed += [f"thermal trip {self._name(d)}" for d in hot]
        for d in range(n_drives):
            for guard in TIMERS:
                over = mode.powered[d] and guards[d, guard] > 0.0
                if over and (d, guard) not in self.deadlines:
                    self.deadlines[(d, guard)] = t + self._timer(d, guard)[1]
                elif not over:
                    self.deadlines.pop((d, guard), None)
        guards = self.guards(t, mode, x)
        for d in range(n_drives):
            if not mode.powered[d] and guards[d, protection.DIODE] < 0.0:
                mode, x, label = self._diode(mode, x, d)
                changed.append(label)
        for c in np.flatnonzero(self.system.packed.con_kind == eq.SUPPORT):
            row = n_drives + c
            if mode.friction[c] == support_part.STUCK and guards[row, protection.SLIP] < 0.0:
                mode, label = self._support(protection.SLIP, c, mode, x)
            elif (mode.friction[c] == support_part.SLIPPING
                  and guards[row, protection.STICK] <= 0.0):
                mode, label = self._support(protection.STICK, c, mode, x)
            else:
                continue
            if label:
                changed.append(label)
        # A watching lock already in a zone that its output is driven into (its crossing
        # at this very instant, ended by another event): decided now.
        layout = self.system.layout
        for d in range(n_drives):
            if mode.lock[d] != lock_part.FREE:
                continue
            if guards[d, protection.LOCK] > 0.0:
                self._outside.add(d)        # seen between the zones since its release
                continue
            if d not in self._outside:      # released inside a zone: not entering it
                continue
            high = float(x[layout.unit_state[d, CAM_ANGLE]]) > 0.5 * math.pi
            speed = float(x[layout.unit_state[d, drive_part.CAM_SPEED]])
            if mode.powered[d] and (speed if high else -speed) > LOCK_ENTRY_SPEED:
                mode, label = self._lock(d, mode, x)
                changed.append(label)
        for d in range(n_drives):
            if mode.clutch[d] == clutch_part.STUCK and guards[d, protection.CLUTCH_SLIP] < 0.0:
                mode, label = self._clutch(protection.CLUTCH_SLIP, d, mode, x)
            elif (mode.clutch[d] == clutch_part.SLIPPING
                  and guards[d, protection.CLUTCH_STICK] <= 0.0):
                mode, label = self._clutch(protection.CLUTCH_STICK, d, mode, x)
            else:
                continue
            changed.append(label)
        for d in range(n_drives):
            if mode.powered[d] or not mode.brake_engaged[d]:
                continue
            if mode.stuck[d] and guards[d, protection.SLIP] < 0.0:
                stuck = mode.stuck.copy()
                stuck[d] = False
                mode = replace(mode, stuck=stuck)
                changed.append(f"brake slips {self._name(d)}")
            elif not mode.stuck[d] and guards[d, protection.STICK] <= 0.0:
                mode, x = self._stick(mode, x, d)
                changed.append(f"brake holds {self._name(d)}")
        for label in changed:
            self.log.append((t, label))
        self._check_chatter(t)
        return mode, x, ("; ".join(changed) or None)

    def _check_chatter(self, t: float) -> None:
        """Raise where the events come faster than any law here makes them: more than
        :data:`CHATTER_EVENTS` within :data:`CHATTER_WINDOW` (a mode switching back and
        forth without time passing, a Zeno sequence) or more than :data:`STORM_EVENTS`
        within :data:`STORM_WINDOW` (a slower storm, one every few microseconds): a
        law's or a guard's defect, never a result to wait for.  (A whole normal run makes
        about a hundred.)"""
        log = self.log
        for count, window in ((CHATTER_EVENTS, CHATTER_WINDOW), (STORM_EVENTS, STORM_WINDOW)):
            if len(log) <= count or t - log[-count - 1][0] > window:
                continue
            label, times = Counter(label for _, label in log[-count:]).most_common(1)[0]
            raise SwitchtwinError(
                f"the run's events chatter: {count} events within {1e3 * window:g} ms "
                f"before t = {t:.6f} s ('{label}' {times} times); a mode that switches "
                "without time passing is a defect of its law or guard")

    def crossings(self, before: NDArray, after: NDArray) -> NDArray:
        """Which guards' change from ``before`` to ``after`` (D + C, N_GUARDS) is an
        event."""
        out = np.zeros(before.shape, dtype=bool)
        for d, k in zip(*np.nonzero(before != after), strict=True):
            out[d, k] = protection.crossed(int(k), before[d, k], after[d, k])
        return out

    @staticmethod
    def crossed(guard: int, before: float, after: float) -> bool:
        """Whether one guard's change is an event (:func:`protection.crossed`)."""
        return bool(protection.crossed(int(guard), float(before), float(after)))

    def guards(self, t: float, mode, x: NDArray) -> NDArray:
        """Every guard at time ``t`` [s] and state ``x`` (D + C, N_GUARDS: the drives',
        then the connectors'), with the mode's drifts at ``t``."""
        out = np.empty((self.system.layout.n_drives + self.system.packed.con_kind.size,
                        protection.N_GUARDS))
        packed, drifts = self.system.packed_mode(mode)
        eq.guards(float(t), np.ascontiguousarray(x, dtype=float), self.system.packed, packed,
                  drifts, out)
        return out
