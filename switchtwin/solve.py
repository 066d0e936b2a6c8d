"""Time integration.  Knows nothing of rails or motors: it integrates systems.

- :func:`newmark_linear`: the Newmark average-acceleration scheme for linear
  second-order systems ``M u'' + D u' + K u = f(t)`` (the rail alone).  It is
  unconditionally stable and adds no numerical damping; its period error is
  about ``(omega dt)^2 / 12``.
- :func:`integrate`: the reference path for hybrid systems (continuous
  dynamics plus scheduled events), an error-controlled SciPy solver restarted
  at every event.  The compiled fast path for the switch, with the same
  contract, is :mod:`switchtwin.fast`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau

from switchtwin.errors import InputError, SwitchtwinError, require_int_range, require_positive

#: Largest number of steps one transient call may take (memory and time guard).
MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class SecondOrderHistory:
    """Sampled solution of a second-order system.

    ``time`` [s] has shape (n,); ``displacement`` and ``velocity`` have shape
    (n, ndof) in the system's own units.
    """

    time: NDArray
    displacement: NDArray
    velocity: NDArray


def newmark_linear(mass: sp.spmatrix, damping: sp.spmatrix, stiffness: sp.spmatrix,
                   load: Callable[[float], NDArray] | NDArray,
                   initial_displacement: NDArray, initial_velocity: NDArray,
                   time_step: float, n_steps: int, record_every: int = 1,
                   beta: float = 0.25, gamma: float = 0.5) -> SecondOrderHistory:
    """Integrate ``M u'' + D u' + K u = f(t)`` with the Newmark method.

    The effective stiffness ``K + gamma/(beta dt) D + 1/(beta dt^2) M`` is
    factorised once.  ``load`` is a constant vector or a function of time.
    States are recorded every ``record_every`` steps, the initial one included.
    """
    dt = require_positive("solver.time_step", time_step, "s")
    n_steps = require_int_range("solver.n_steps", n_steps, 1, MAX_STEPS)
    record_every = require_int_range("solver.record_every", record_every, 1, n_steps)
    if callable(load):
        load_at = load
    else:
        constant_load = np.asarray(load, dtype=float)

        def load_at(_t: float) -> NDArray:
            return constant_load

    mass = sp.csc_matrix(mass)
    damping = sp.csc_matrix(damping)
    stiffness = sp.csc_matrix(stiffness)
    a1 = 1.0 / (beta * dt**2)
    a2 = 1.0 / (beta * dt)
    a3 = 1.0 / (2.0 * beta) - 1.0
    a4 = gamma / (beta * dt)
    a5 = gamma / beta - 1.0
    a6 = dt * (gamma / (2.0 * beta) - 1.0)
    effective = spla.splu(sp.csc_matrix(stiffness + a4 * damping + a1 * mass))

    u = np.array(initial_displacement, dtype=float)
    v = np.array(initial_velocity, dtype=float)
    acceleration = spla.spsolve(mass, load_at(0.0) - damping @ v - stiffness @ u)

    n_records = n_steps // record_every + 1
    times = np.empty(n_records)
    displacements = np.empty((n_records, u.size))
    velocities = np.empty((n_records, u.size))
    times[0], displacements[0], velocities[0] = 0.0, u, v
    record = 1
    for step in range(1, n_steps + 1):
        t = step * dt
        rhs = (load_at(t) + mass @ (a1 * u + a2 * v + a3 * acceleration)
               + damping @ (a4 * u + a5 * v + a6 * acceleration))
        u_next = effective.solve(rhs)
        acceleration_next = a1 * (u_next - u) - a2 * v - a3 * acceleration
        v = v + dt * ((1.0 - gamma) * acceleration + gamma * acceleration_next)
        u, acceleration = u_next, acceleration_next
        if step % record_every == 0:
            times[record], displacements[record], velocities[record] = t, u, v
            record += 1
    return SecondOrderHistory(times[:record], displacements[:record], velocities[:record])


# -- hybrid systems: continuous dynamics with scheduled discrete events ---------------
class HybridSystem(Protocol):
    """What the reference integrator needs from a system (nothing physical)."""

    @property
    def n_states(self) -> int: ...

    def rhs(self, t: float, x: NDArray, mode: Any) -> NDArray: ...

    def absolute_tolerance(self, scale: float = 1.0) -> NDArray: ...


@dataclass(frozen=True)
class ScheduledEvent:
    """A discrete change at a known time: ``apply(mode, x) -> (mode, x)``."""

    time: float
    apply: Callable[[Any, NDArray], tuple[Any, NDArray]]
    label: str


@dataclass(frozen=True)
class Segment:
    """A time interval [start, end] [s] integrated in one discrete mode."""

    start: float
    end: float
    mode: Any
    label: str


@dataclass(frozen=True)
class Trajectory:
    """Sampled solution of a hybrid system.

    ``time`` [s] (n,) may repeat an event time: the sample before and the one
    after the event.  ``segment`` (n,) gives each sample's segment index.
    ``samples``: the states (n, N), or a source that makes them when read
    (:class:`switchtwin.fast.dense.DenseStates`: ``full``, ``columns``, ``rows``,
    ``project``); read them through :attr:`states` or, for a part of them, through
    :meth:`columns`, :meth:`rows` and :meth:`project`.
    """

    time: NDArray
    samples: Any
    segment: NDArray
    segments: list[Segment]
    statistics: dict[str, float]
    events: list[tuple[float, str]] = field(default_factory=list)

    @property
    def states(self) -> NDArray:
        """(n, N) every state at every sample."""
        samples = self.samples
        return samples if isinstance(samples, np.ndarray) else samples.full()

    def columns(self, index) -> NDArray:
        """(n, C) the states ``index`` at every sample."""
        samples = self.samples
        if isinstance(samples, np.ndarray):
            return samples[:, np.asarray(index, dtype=np.int64).ravel()]
        return samples.columns(index)

    def rows(self, rows) -> NDArray:
        """(r, N) every state at the samples ``rows``."""
        samples = self.samples
        return samples[rows] if isinstance(samples, np.ndarray) else samples.rows(rows)

    def project(self, columns, matrix: NDArray) -> NDArray:
        """(n, M) ``states[:, columns] @ matrix`` at every sample (``columns`` a slice or
        state indices)."""
        samples = self.samples
        if isinstance(samples, np.ndarray):
            return samples[:, columns] @ matrix
        return samples.project(columns, matrix)


def run_plan(duration: float, output_step: float, events: Sequence[ScheduledEvent]
             ) -> tuple[float, list[ScheduledEvent], NDArray]:
    """Check a run's duration, output step and event times; return (duration, the events
    in time order, the output grid [s]).  Shared by every integration path."""
    duration = require_positive("solver.duration", duration, "s")
    output_step = require_positive("solver.output_step", output_step, "s")
    if output_step > duration:
        raise InputError("solver.output_step", output_step, f"<= the duration {duration} s")
    for event in events:
        if not 0.0 <= event.time <= duration:
            raise InputError(f"event '{event.label}'.time", event.time,
                             f"within the run, [0, {duration}] s")
    grid = np.arange(0.0, duration + 0.5 * output_step, output_step)
    grid[-1] = min(grid[-1], duration)
    return duration, sorted(events, key=lambda e: e.time), grid


#: SciPy's implicit and explicit integrators the reference path may use.
METHODS = {"Radau": Radau, "BDF": BDF, "LSODA": LSODA, "RK45": RK45, "RK23": RK23,
           "DOP853": DOP853}


class StateWatch(Protocol):
    """What the reference integrator needs to stop at state events (nothing physical):
    see :class:`switchtwin.events.StateEvents`."""

    log: list[tuple[float, str]]

    def guards(self, t: float, mode: Any, x: NDArray) -> NDArray: ...

    def crossings(self, before: NDArray, after: NDArray) -> NDArray: ...

    def crossed(self, guard: int, before: float, after: float) -> bool: ...

    def handle(self, guard: int, index: int, t: float, mode: Any, x: NDArray
               ) -> tuple[Any, NDArray, str | None]: ...

    def at_segment_start(self, t: float, mode: Any, x: NDArray
                         ) -> tuple[Any, NDArray, str | None]: ...

    def next_stop(self, t: float) -> float: ...


def _first_crossing(watch: StateWatch, mode: Any, before: NDArray, after: NDArray,
                    dense: Callable[[float], NDArray], t_old: float, t_new: float
                    ) -> tuple[float, int, int] | None:
    """The earliest guard crossing in (t_old, t_new], located on the solver's dense
    output to 1e-10 of the step by bisection: (t, index, guard) or None.

    The bisection runs on the step's fraction (34 halvings), so it ends however short
    the step is beside its time: on times themselves, a step of 1e-6 s at t = 7 s has
    1e-10 of itself below the spacing of doubles there, and halving would never end."""
    best: tuple[float, int, int] | None = None
    span = t_new - t_old
    for index, guard in zip(*np.nonzero(watch.crossings(before, after)), strict=True):
        lo, hi = 0.0, 1.0
        while hi - lo > 1e-10:
            mid = 0.5 * (lo + hi)
            moment = t_old + mid * span
            value = watch.guards(moment, mode, dense(moment))[index, guard]
            if watch.crossed(guard, before[index, guard], value):
                hi = mid
            else:
                lo = mid
        moment = t_new if hi == 1.0 else t_old + hi * span
        if best is None or moment < best[0]:
            best = (moment, int(index), int(guard))
    return best


def integrate(system: HybridSystem, initial_state: NDArray, initial_mode: Any,
              duration: float, output_step: float, events: Sequence[ScheduledEvent] = (),
              method: str = "Radau", rtol: float = 1e-6, atol_scale: float = 1.0,
              max_step: float = math.inf,
              jacobian: Callable[[float, NDArray, Any], NDArray] | None = None,
              watch: StateWatch | None = None) -> Trajectory:
    """Integrate a hybrid system with an error-controlled SciPy solver.

    The run is split at every scheduled event, so each event lands exactly
    at its time; the event maps the state and mode, and integration restarts.
    With ``watch``, the run also stops at every state event (a guard crossing, located
    on the solver's dense output; and a watch's deadlines), which the watch applies.
    Samples are taken every ``output_step`` and at both sides of each event.
    """
    if method not in METHODS:
        raise InputError("solver.method", method, f"one of {list(METHODS)}")
    duration, ordered, grid = run_plan(duration, output_step, events)
    atol = system.absolute_tolerance(atol_scale)
    x = np.array(initial_state, dtype=float)
    mode = initial_mode
    times, states, segment_index, segments = [], [], [], []
    statistics = {"nfev": 0.0, "njev": 0.0, "nlu": 0.0, "wall_s": 0.0}
    boundaries = [e.time for e in ordered] + [duration]
    start = 0.0
    pending = list(ordered)
    label = "start"
    clock = time.perf_counter()
    changed = True

    def sample(t: float, state: NDArray) -> None:
        times.append(t), states.append(np.array(state)), segment_index.append(len(segments))

    while True:
        while pending and pending[0].time <= start:
            event = pending.pop(0)
            mode, x = event.apply(mode, x)
            label, changed = event.label, True
        if watch is not None:
            mode, x, happened = watch.at_segment_start(start, mode, x)
            if happened:                         # (the state before: the last segment's end)
                label, changed = happened, True
        end = next((b for b in boundaries if b > start), None)
        if end is None:
            break
        if watch is not None and start < watch.next_stop(start) < end:
            end = watch.next_stop(start)
        if changed or not times:
            sample(start, x)
        changed = False
        local = grid[(grid > start) & (grid < end)]
        solver = METHODS[method](
            lambda t, y, m=mode: system.rhs(t, y, m), start, x, end, rtol=rtol, atol=atol,
            max_step=max_step,
            **({} if jacobian is None or method in ("RK45", "RK23", "DOP853")
               else {"jac": lambda t, y, m=mode: jacobian(t, y, m)}))
        before = None if watch is None else watch.guards(start, mode, x)
        stopped: tuple[float, int, int] | None = None
        taken = 0
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                raise SwitchtwinError(f"the solver failed at t = {solver.t:.6g} s: {message}")
            t_old, t_new = solver.t_old, solver.t
            dense = solver.dense_output()
            if watch is not None:
                after = watch.guards(t_new, mode, solver.y)
                stopped = _first_crossing(watch, mode, before, after, dense, t_old, t_new)
                before = after
            reach = t_new if stopped is None else stopped[0]
            ahead = local[taken:]
            inside = ahead[ahead <= reach]
            for t in inside:
                sample(float(t), dense(t))
            taken += inside.size
            if stopped is not None:
                break
        for key in ("nfev", "njev", "nlu"):
            statistics[key] += getattr(solver, key)
        if stopped is None:
            x = np.array(solver.y)
            sample(end, x)
            segments.append(Segment(start, end, mode, label))
            start = end
            if end >= duration:
                break
            continue
        moment, index, guard = stopped
        x = np.array(solver.dense_output()(moment))
        sample(moment, x)
        segments.append(Segment(start, moment, mode, label))
        mode, x, happened = watch.handle(guard, index, moment, mode, x)
        if happened:
            label, changed = happened, True
        start = moment
    statistics["wall_s"] = time.perf_counter() - clock
    return Trajectory(np.array(times), np.array(states), np.array(segment_index), segments,
                      statistics, [] if watch is None else list(watch.log))
