"""The fast path: the switch integrated by a compiled, structured W-method.

:class:`FastPath` runs the W-method of :mod:`switchtwin.fast.wmethod` on a
:class:`~switchtwin.system.SwitchSystem`'s packed equations (the same compiled
parts the reference path integrates) between events, with the same
contract as the reference :func:`switchtwin.solve.integrate`: samples on
the output grid and on both sides of every event, events applied exactly at
their times by the fault objects themselves.

What it supports: the continuous cascade (:class:`CascadedPI`, loop not
opened), every part of :mod:`switchtwin.parts`, any topology, and every fault.  Anything
else (a sampled controller, an open-loop profile, a loop opened for margins)
raises :class:`NotSupportedError`; :func:`switchtwin.simulate.simulate` then says
so, or uses the reference path when asked to fall back.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from switchtwin import equations as eq
from switchtwin.control.cascade import CascadedPI
from switchtwin.errors import InputError, SwitchtwinError, require_int_range, require_positive
from switchtwin.events import StateEvents
from switchtwin.fast import wmethod
from switchtwin.fast.dense import DenseStates
from switchtwin.parts import protection
from switchtwin.parts.drive import CAM_ANGLE, CURRENT, MOTOR_ANGLE
from switchtwin.solve import ScheduledEvent, Segment, Trajectory, run_plan
from switchtwin.system import DriveMode, SwitchSystem


class NotSupportedError(SwitchtwinError):
    """The fast path cannot run this system (the reason says what to use instead)."""


#: Each W-method's own settings: accepted steps W is kept for, whether the error
#: estimate is filtered, the largest step [s], whether its stages use df/dt, and the
#: step-size controller's safety factor.  Measured on the bundled scenarios
#: against the reference: ROS2's order-1 estimate is filtered so that the stiff,
#: decaying components do not count, and a W 3 steps old costs it little; steps over
#: 0.05 s double its current errors.  ROS34PW2 with W kept for 3 steps rejects 586 of
#: 1568 tries in ``normal`` (mostly the second step on a W, the current loop answering a
#: load change), with a fresh W 91 of 790; filtering its estimate hides current errors
#: (0.08 A against 0.01 A); 0.25-s steps through the holds cost it no accuracy.
#: df/dt: a W-method keeps its order for any W, so W may leave out the time column of
#: the autonomous system's Jacobian (the command's df/dt) and the stages their gamma_i h
#: df/dt.  ROS34PW2 without it takes 701 + 66 steps in ``normal`` against 691 + 67 at the
#: same accuracy (0.0004 deg, 0.0066 A from the reference, as measured then) and saves the units' second
#: pass at every step's end (0.6 us of 14.8 per attempt); ROS2 needs it: without it,
#: ``bearer1-fails`` took 36 310 steps against 7 948 when ROS2 ran it after the cut.
METHOD_DEFAULTS = {"ros2": (3, True, 0.05, True, 0.8), "ros34pw2": (1, False, 0.25, False, 0.8)}
#: Each W-method's own error control where :class:`FastSettings` leaves it: (relative
#: tolerance, scale on the system's absolute tolerances, further scale on the
#: currents').  See :class:`FastSettings` for how they were chosen
#: (``benchmarks/work_precision.py``).
METHOD_TOLERANCES = {"ros2": (1e-3, 20.0, 10.0), "ros34pw2": (3e-5, 2.0, 30.0)}
#: Each W-method's own scale on the absolute tolerance of a drive's cam angle from the
#: moment the drive loses its power during a run (see :class:`FastSettings`,
#: ``released_factor``).
RELEASED_FACTORS = {"ros2": 1.0, "ros34pw2": 0.005}
#: The drive states ``released_factor`` scales: the cam angle (its motor's and the
#: speeds as well: 8-51 % more steps for no better agreement, measured).
RELEASED_STATES = (CAM_ANGLE,)
METHODS = ("auto", *wmethod.W_METHODS)


@dataclass(frozen=True)
class FastSettings:
    """Error control of the fast path.

    ``method``: the W-method (:data:`switchtwin.fast.wmethod.W_METHODS`), or ``"auto"``:
    ROS34PW2 (order 3, L-stable) in every segment.  (Until the rails rested on their
    sleepers "auto" ran ROS2 after a frozen sensor; on the supported rails, with the
    gearheads' structural damping, ROS34PW2 is the closer there by far: the frozen B2M1
    of a whole 12-s run 0.013 A and 0.031 deg from the reference in 6,452 steps at the
    earlier tolerances, ROS2 0.22 A and 0.67 deg in 50,469: measured,
    ``benchmarks/fault_matrix.py``.)  ROS2 remains for the step-by-step
    :class:`switchtwin.stepper.Stepper` (the FMU) and on request.

    The defaults (:data:`METHOD_TOLERANCES`) are held to a converged reference (SciPy
    Radau at rtol 1e-7, itself checked at 1e-8 and 1e-9) over whole 12-s runs in every
    fault regime: twenty-one runs on the four bundled designs (power lost with open,
    diode and shorted terminals at several times, braked, jam, frozen sensor, drift, a
    bearer unpowered from the start), the table and its command in
    ``benchmarks/fault_matrix.json``.  ROS34PW2 runs at rtol 3e-5, ``atol_scale`` 2 and
    ``current_factor`` 30: one uniform factor of 3 on the previous defaults (rtol 1e-4,
    ``atol_scale`` 6), chosen on the matrix's first sixteen runs as the least that
    brought all of them within 0.05 A and 0.02 deg.  At the previous defaults three
    missed, each where a dragged cam's pin meets its slot sharply (the current swings
    4 -> 23 A within 3 ms, so 13 us of timing is 0.09 A): B3 shorted at 2.2 s 0.094 A,
    B1 shorted at 1.8 s 0.098 A, B1 on diodes at 1.8 s 0.050 A.  Tightening only the
    relative tolerance (3e-5: 0.102 A on B1 shorted), only the currents'
    (``current_factor`` 10: 0.101 A) or only the released cams' (B3 shorted 0.110 A) did
    not bring them in.  The last five runs of the matrix were added after the choice, to
    check it.  At these defaults (and with a state event's step taken again to end at the
    event, :func:`switchtwin.fast.wmethod.integrate_segment`) every run is within 0.032 A
    and 0.007 deg (the largest: B3 shorted 0.032 A; B1 shorted 0.019 A, where the
    reference itself moves by 0.019 and 0.052 A between rtol 1e-7, 1e-9 and 1e-8; paper
    cams, B3 shorted 0.017 A, whose stick-slip sequence differs from the reference's, 400
    events against 386, and stays 0.020 A off when tightened), in 1.3-1.5x the previous
    defaults' steps (``normal`` 2,128), each 12-s run 0.14-1.9 s of wall time, the
    reference 2.2-39 s.  Tightened again (``tightened``,
    ``run --check-accuracy``), eighteen of the twenty-one runs move toward the reference
    in both currents and cam angles; single-bearer's cam angles (0.0005 -> 0.0007 deg)
    and the paper cams' bearer1-fails currents (0.0003 -> 0.0003 A) move within the
    reference's own spread, and the paper cams with B3 shorted stay 0.020 A off.

    ``tolerance_scale`` multiplies both methods' relative and absolute tolerances
    (whichever they are: their own or those given here), so that one number tightens the
    whole error control (:meth:`tightened`, the ``--check-accuracy`` of the command line).
    ``rtol`` (relative tolerance), ``atol_scale`` (a scale on the system's absolute
    tolerances, :meth:`SwitchSystem.absolute_tolerance`) and ``current_factor`` (a further
    scale on the currents'; see :meth:`FastPath.tolerances`, with ``rate_factor``)
    default to the method's own (:data:`METHOD_TOLERANCES`); given here, they apply to
    both methods.

    ``released_factor`` (default: the method's own, :data:`RELEASED_FACTORS`: 0.005 for
    ROS34PW2, 1 for ROS2) scales the absolute tolerance of a drive's cam angle from the
    moment the drive loses its power during the run: nothing but friction and the slots
    holds such a cam (no position loop corrects its angle), so its errors add up.  (On
    floating rails, at the earlier tolerances, it took B1's cams in ``bearer1-fails``
    from 0.086 to 0.013 deg of the reference; drives unpowered from the start are not
    released.)  ``transition_step`` [s]: the largest step after a contact or end-stop
    transition (:func:`switchtwin.equations.transitions`; 0 disables).
    ``jacobian_every`` (how many accepted steps W, the local Jacobians, is kept for),
    ``filtered_error`` (whether the error estimate is filtered through
    (I - gamma h W)^-1), ``max_step`` (the largest step [s]) and ``safety`` (the step-size
    controller's factor on error^(-1/(q+1)), q the embedded order) default to the
    method's own (:data:`METHOD_DEFAULTS`).  The rest: the first step of each segment
    [s], the most steps one segment may try (a guard against dynamics that switch faster
    than they can be resolved), and whether to integrate a symmetric switch (identical
    rails and drive pairs, symmetric mode and state) on its symmetric half.

    ROS2 keeps rtol 1e-3, ``atol_scale`` 20, ``current_factor`` 10 and ``rate_factor`` 1
    (``benchmarks/work_precision.py``: its energy ledger closes within 0.5 %)."""

    rtol: float | None = None
    atol_scale: float | None = None
    max_step: float | None = None
    initial_step: float = 1e-5
    jacobian_every: int | None = None
    max_steps: int = 1_000_000
    symmetry: bool = True
    rate_factor: float = 1.0
    current_factor: float | None = None
    method: str = "auto"
    filtered_error: bool | None = None
    safety: float | None = None
    released_factor: float | None = None
    transition_step: float = 1e-4
    tolerance_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError("solver.fast_method", self.method, f"one of {list(METHODS)}")
        require_positive("solver.fast_tolerance_scale", self.tolerance_scale)
        if self.rtol is not None:
            require_positive("solver.fast_rtol", self.rtol)
        if self.atol_scale is not None:
            require_positive("solver.fast_atol_scale", self.atol_scale)
        if self.max_step is not None:
            require_positive("solver.fast_max_step", self.max_step, "s")
        require_positive("solver.fast_initial_step", self.initial_step, "s")
        if self.jacobian_every is not None:
            require_int_range("solver.fast_jacobian_every", self.jacobian_every, 1, 1000)
        require_int_range("solver.fast_max_steps", self.max_steps, 1, 10**9)
        if self.safety is not None and not 0.1 <= self.safety <= 1.0:
            raise InputError("solver.fast_safety", self.safety, "a number in [0.1, 1]")
        require_positive("solver.fast_rate_factor", self.rate_factor)
        if self.transition_step != 0.0:
            require_positive("solver.fast_transition_step", self.transition_step, "s")
        if self.current_factor is not None:
            require_positive("solver.fast_current_factor", self.current_factor)
        if self.released_factor is not None and not (
                0.0 < require_positive("solver.fast_released_factor", self.released_factor)
                <= 1.0):
            raise InputError("solver.fast_released_factor", self.released_factor,
                             "a number in (0, 1]")


    def tolerances_for(self, method: str) -> tuple[float, float, float]:
        """(relative tolerance, ``atol_scale``, ``current_factor``) of ``method``: its own
        (:data:`METHOD_TOLERANCES`) where these settings leave them."""
        rtol, atol_scale, current_factor = METHOD_TOLERANCES[method]
        scale = self.tolerance_scale
        return (scale * (rtol if self.rtol is None else self.rtol),
                scale * (atol_scale if self.atol_scale is None else self.atol_scale),
                current_factor if self.current_factor is None else self.current_factor)

    def tightened(self, factor: float = 10.0) -> FastSettings:
        """These settings with every method's relative and absolute tolerances ``factor``
        times tighter (``tolerance_scale`` divided by it)."""
        if not factor > 1.0:
            raise InputError("check_accuracy.factor", factor,
                             "a factor > 1 (how many times tighter the tolerances are)")
        return replace(self, tolerance_scale=self.tolerance_scale / factor)

    def released_for(self, method: str) -> float:
        """``released_factor`` of ``method``: its own (:data:`RELEASED_FACTORS`) unless
        these settings give one."""
        return (RELEASED_FACTORS[method] if self.released_factor is None
                else self.released_factor)

    def for_method(self, method: str) -> tuple[int, bool, float, bool, float]:
        """(accepted steps W is kept for, filtered error estimate, largest step [s],
        stages with df/dt, the step controller's safety factor) of ``method``: its own
        (:data:`METHOD_DEFAULTS`) where these settings leave them."""
        keep, filtered, max_step, forcing, safety = METHOD_DEFAULTS[method]
        return (keep if self.jacobian_every is None else self.jacobian_every,
                filtered if self.filtered_error is None else self.filtered_error,
                max_step if self.max_step is None else self.max_step, forcing,
                safety if self.safety is None else self.safety)


#: Knots per sample of the last runs (any switch, any thread: a size hint only, see
#: :meth:`FastPath.integrate`; their maximum, forgetting by 20 % a run), at first the
#: bound (one knot per two samples).
_KNOT_SHARE = [0.5]


class FastPath:
    """A switch ready for the compiled W-method (its packed arrays and workspaces)."""

    def __init__(self, system: SwitchSystem) -> None:
        reason = unsupported_reason(system)
        if reason:
            raise NotSupportedError(f"the fast path cannot run this system: {reason}")
        self.system = system
        self.packed = system.packed
        self.work = eq.work_for(self.packed)
        self.factors = wmethod.factors_for(self.packed, system.n_states)
        self.inputs = system.inputs(0.0)
        cascade: CascadedPI = system.controller
        steps = np.array(cascade.command.steps, dtype=float).reshape(-1, 2)
        #: Where the command's moves start and end: every step ends there.
        self.stops = np.unique(np.concatenate([steps[:, 0],
                                               steps[:, 0] + cascade.command.duration]))
        #: Per-state tolerances by method (:meth:`tolerances`), by settings.
        self._tolerances: dict[tuple, dict[str, tuple[NDArray, NDArray]]] = {}
        #: The state indices of each part whose size scales its symmetry test.
        self._size_groups: list[NDArray] | None = None
        #: Each mode row's mirror image (:attr:`SwitchSystem.mode_fold`), made once.
        self._mode_fold: NDArray | None = None
        #: Keep steps with several samples as knots (False: every sample written out as
        #: the integrator goes, the same values; for checks and measurements).
        self.knot_output = True

    def rhs(self, t: float, x: NDArray, mode: DriveMode, half: bool = False) -> NDArray:
        """The compiled dx/dt (``half``: computed on the symmetric half and mirrored)."""
        out = np.zeros_like(x, dtype=float)
        packed, drifts = self.system.packed_mode(mode)
        eq.rhs(float(t), np.ascontiguousarray(x, dtype=float), out, self.packed, packed,
               drifts, self.inputs, self.work, half)
        return out

    @property
    def mirrored_design(self) -> bool:
        """Whether the switch has a mirror symmetry (two identical rails whose parts pair
        up exactly)."""
        return self.system.assembly.mirror is not None

    def symmetric(self, x: NDArray, packed: NDArray, drifts: NDArray,
                  tolerance: float = 1e-9) -> bool:
        """Whether the switch in state ``x`` and mode (``packed``, ``drifts``) is mirror
        symmetric, to ``tolerance`` of each part's size (the rest state is symmetric to
        round-off)."""
        if not self.mirrored_design or drifts.size:
            return False
        sw = self.packed
        if self._mode_fold is None:
            self._mode_fold = self.system.mode_fold
        if not np.array_equal(packed, packed[self._mode_fold], equal_nan=True):
            return False
        source, target = x[sw.mirror_src], x[sw.mirror_dst]
        if self._size_groups is None:
            groups = [np.concatenate([np.arange(q.start, q.stop), np.arange(v.start, v.stop)])
                      for q, v in zip(self.system.layout.rail_q, self.system.layout.rail_v,
                                      strict=True)] + [self.system.layout.unit_state[:, k]
                                                       for k in range(8)]
            self._size_groups = [g[g >= 0] for g in groups if np.any(g >= 0)]
        scale = np.zeros(x.size)
        for group in self._size_groups:
            scale[group] = max(np.abs(x[group]).max(), 1e-30)
        return bool(np.all(np.abs(source - target) <= tolerance * scale[sw.mirror_dst]))

    def _limiting(self, counts: NDArray, top: int = 3) -> str:
        """The states whose error estimate limited the most accepted steps."""
        names = self.system.layout.state_names
        order = np.argsort(counts)[::-1][:top]
        total = max(counts.sum(), 1.0)
        return ", ".join(f"{names[i]} {100 * counts[i] / total:.0f} %" for i in order
                         if counts[i] > 0)

    def symmetrise(self, x: NDArray) -> NDArray:
        """``x`` with each mirror state set to its representative's, exactly."""
        x = x.copy()
        x[self.packed.mirror_dst] = x[self.packed.mirror_src]
        return x

    def tolerances(self, settings: FastSettings, method: str | None = None
                   ) -> tuple[NDArray, NDArray]:
        """Per-state (absolute, relative) tolerances of the error control of ``method``
        (default: the settings' method; ROS2 for ``"auto"``).

        Absolute: the system's (10 nm and 1 um/s at the bearer nodes, 1 uA, 1 urad at the
        cam, ...) times ``atol_scale``, and ``current_factor`` times that on the currents
        (0.06 mA for ROS34PW2, 0.2 mA for ROS2 by default: a current's error does not
        accumulate, and its relative tolerance asks 5 mA of a 5-A current anyway).
        Relative: ``rtol``, except none on the motor and cam angles, whose error must be
        absolute (an angle's size says nothing of its accuracy), and ``rate_factor`` times
        looser on the rails' modal velocities, which are not what a run is judged by
        (measured: node displacements still within 0.005 mm of the reference).  The price of
        both factors is measured in the benchmarks; ``rate_factor=1`` halves the largest
        current difference of ``single-bearer`` (0.048 -> 0.024 A) for 43 % more steps.
        """
        method = method or (settings.method if settings.method != "auto" else "ros2")
        relative, atol_scale, current_factor = settings.tolerances_for(method)
        lay = self.system.layout
        atol = self.system.absolute_tolerance(atol_scale)
        rtol = np.full(lay.size, relative)
        rtol[lay.unit_state[:, [MOTOR_ANGLE, CAM_ANGLE]].ravel()] = 0.0
        for v in lay.rail_v:
            atol[v] *= settings.rate_factor
            rtol[v] *= settings.rate_factor
        atol[lay.unit_state[:, CURRENT]] *= current_factor
        return atol, rtol

    # -- integration --------------------------------------------------------------
    def method_for(self, settings: FastSettings, packed: NDArray) -> str:
        """The W-method of a segment whose packed mode is ``packed``: the settings' own, or
        for ``"auto"`` ROS34PW2 in every segment (see :class:`FastSettings`)."""
        if settings.method != "auto":
            return settings.method
        return "ros34pw2"

    def released(self, packed: NDArray, start: NDArray | None = None) -> NDArray:
        """(D,) the drives unpowered in the packed mode ``packed`` that were powered in
        ``start``, the run's first segment's mode (default: every drive powered)."""
        n = self.system.layout.n_drives
        powered = packed[:n, eq.POWERED_] > 0.0
        at_start = (np.ones_like(powered) if start is None
                    else start[:n, eq.POWERED_] > 0.0)
        return at_start & ~powered

    def segment_tolerances(self, settings: FastSettings, method: str,
                           tolerances: tuple[NDArray, NDArray], released: NDArray
                           ) -> tuple[NDArray, NDArray]:
        """The (absolute, relative) tolerances of a segment on ``method`` whose
        ``released`` drives (D,) lost their power during the run: ``tolerances`` with
        those drives' own states' absolute ones times ``released_factor``."""
        factor = settings.released_for(method)
        if factor == 1.0 or not released.any():
            return tolerances
        atol, rtol = tolerances
        atol = atol.copy()
        chosen = self.system.layout.unit_state[np.flatnonzero(released)][
            :, list(RELEASED_STATES)].ravel()
        atol[chosen[chosen >= 0]] *= factor
        return atol, rtol

    def integrate(self, initial_state: NDArray, initial_mode: DriveMode, duration: float,
                  output_step: float, events: Sequence[ScheduledEvent] = (),
                  settings: FastSettings | None = None) -> Trajectory:
        """Integrate like :func:`switchtwin.solve.integrate`, on the compiled W-method."""
        settings = settings or FastSettings()
        duration, ordered, grid = run_plan(duration, output_step, events)
        # Made once per settings and method defaults (each run's own cost otherwise).
        key = (settings, tuple(settings.tolerances_for(m) for m in wmethod.W_METHODS))
        tolerances = self._tolerances.get(key)
        if tolerances is None:
            tolerances = {method: self.tolerances(settings, method)
                          for method in wmethod.W_METHODS}
            self._tolerances[key] = tolerances
        x = np.array(initial_state, dtype=float)
        mode = initial_mode
        initial_packed = None        # the first segment's mode (after any events at t = 0)
        stats = np.zeros(wmethod.LIMITED_ + 2 * x.size)  # counters, steps limited, rejected
        boundaries = sorted({e.time for e in ordered} | {duration})
        watch = StateEvents(self.system)
        n_rows = self.system.layout.n_drives + self.packed.con_kind.size
        guard_before = np.zeros((n_rows, protection.N_GUARDS))
        guard_after, guard_scratch = np.zeros_like(guard_before), np.zeros_like(guard_before)
        found = np.zeros(3)
        # One buffer for every sample: the grid, each segment's ends, both sides of events
        # (grown if state events need more).
        capacity = grid.size + 2 * len(boundaries) + 2
        times, states = np.empty(capacity), np.empty((capacity, x.size))
        segment_index = np.empty(capacity, dtype=int)
        source = np.empty(capacity, dtype=np.int64)
        # The steps' knots (see :mod:`switchtwin.fast.dense`): a step is kept as knots
        # only if it holds two samples per knot it adds, so half the samples bound them;
        # the buffers are sized by the last runs' share of knots per sample (a full
        # buffer sends the rest of the samples to ``states``: the same values).
        bound = capacity // 2 + 2 * len(boundaries) + 8
        room = min(bound, int(1.25 * _KNOT_SHARE[0] * capacity) + 2 * len(boundaries) + 64) \
            if self.knot_output else 0
        knot_t, knot_y, knot_f = np.empty(room), np.empty((room, x.size)), np.empty((room, x.size))
        knots = np.zeros(3, dtype=np.int64)
        row = 0
        segments: list[Segment] = []
        pending = list(ordered)
        start, label = 0.0, "start"
        halves = 0
        methods: set[str] = set()
        clock = time.perf_counter()

        def reserve(needed: int) -> None:
            """Room for ``needed`` more samples (state events add some)."""
            nonlocal times, states, segment_index, source
            extra = row + needed - times.size
            if extra > 0:
                extra = max(extra, times.size // 4)
                times = np.concatenate([times, np.empty(extra)])
                states = np.concatenate([states, np.empty((extra, x.size))])
                segment_index = np.concatenate([segment_index, np.empty(extra, dtype=int)])
                source = np.concatenate([source, np.empty(extra, dtype=np.int64)])

        def record(t: float, state: NDArray) -> None:
            nonlocal row
            reserve(1)
            times[row], states[row], segment_index[row] = t, state, len(segments)
            source[row] = -1
            row += 1

        applied = False
        n_drives = self.system.layout.n_drives
        first_step = settings.initial_step
        while True:
            while pending and pending[0].time <= start:
                event = pending.pop(0)
                mode, x = event.apply(mode, x)
                label, applied = event.label, True
            mode, x, changed = watch.at_segment_start(start, mode, x)
            if changed:                          # (the state before: the last segment's end)
                label, applied = changed, True
            end = next((b for b in boundaries if b > start), None)
            if end is None:
                break
            if start < watch.next_stop(start) < end:
                end = watch.next_stop(start)
            packed, drifts = self.system.packed_mode(mode)
            half = settings.symmetry and self.symmetric(x, packed, drifts)
            if half:
                x = self.symmetrise(x)
            halves += half
            if row == 0 or applied:
                record(start, x)                 # the start, or the state after an event
            applied = False
            local = grid[(grid > start) & (grid < end)]
            reserve(local.size + 2)
            if initial_packed is None:
                initial_packed = packed
            method = self.method_for(settings, packed)
            methods.add(method)
            table, gamma, order = wmethod.W_METHODS[method]
            keep, filtered, max_step, forcing, safety = settings.for_method(method)
            atol, rtol = self.segment_tolerances(settings, method, tolerances[method],
                                                 self.released(packed, initial_packed))
            count, step = wmethod.integrate_segment(
                start, end, x, first_step, local, states[row:row + local.size],
                source[row:row + local.size], knot_t, knot_y, knot_f, knots, 0,
                rtol, atol, max_step, keep, settings.max_steps, self.packed, packed, drifts,
                self.inputs, self.work, self.factors, stats, half, self.stops, table, gamma,
                1.0 / order, safety, filtered, forcing, guard_before, guard_after,
                guard_scratch, found, settings.transition_step)
            if count == -2:
                raise SwitchtwinError(
                    f"the fast path tried {settings.max_steps} steps in [{start:g}, {end:g}] s "
                    f"and stopped at t = {step:.6g} s: the dynamics switch faster than they "
                    f"can be resolved")
            if count < 0 or not np.all(np.isfinite(x)):
                raise SwitchtwinError(f"the fast path failed in [{start:g}, {end:g}] s "
                                      f"(step size fell below 1e-12 s)")
            times[row:row + count] = local[:count]
            segment_index[row:row + count] = len(segments)
            row += count
            first_step = settings.initial_step
            if found[1] >= 0:                    # a state event stopped the segment
                moment = float(found[2])
                record(moment, x)
                segments.append(Segment(start, moment, mode, label))
                before = x.copy()
                mode, x, happened = watch.handle(int(found[0]), int(found[1]), moment, mode, x)
                if happened:
                    label, applied = happened, True
                # A connector's event that leaves the state as it was (a support's stick
                # or slip: its force continuous, its stiffness not) goes on with the step
                # the segment had reached; the others restart from the first step.
                if int(found[1]) >= n_drives and np.array_equal(x, before):
                    first_step = max(settings.initial_step, step)
                start = moment
                continue
            record(end, x)
            segments.append(Segment(start, end, mode, label))
            start = end
            if end >= duration:
                break
        statistics = {"steps": float(stats[wmethod.STEPS_]),
                      "rejected": float(stats[wmethod.REJECTED_]),
                      "transitions": float(stats[wmethod.TRANSITIONS_]),
                      "nfev": float(stats[wmethod.RHS_]),
                      "njev": float(stats[wmethod.JACOBIANS_]),
                      "limiting_states": self._limiting(stats[wmethod.LIMITED_:][:x.size]),
                      "rejecting_states": self._limiting(stats[wmethod.LIMITED_:][x.size:]),
                      "symmetric_segments": float(halves), "segments": float(len(segments)),
                      "methods": ", ".join(sorted(methods)),
                      "wall_s": time.perf_counter() - clock}
        stored = int(knots[0])
        if self.knot_output:                     # a slowly forgetting maximum
            _KNOT_SHARE[0] = max((stored + int(knots[2])) / capacity, 0.8 * _KNOT_SHARE[0])
        samples = DenseStates(times[:row], source[:row], states[:row], knot_t[:stored],
                              knot_y[:stored], knot_f[:stored])
        return Trajectory(times[:row], samples, segment_index[:row], segments, statistics,
                          watch.log)


def guard_arrays(system: SwitchSystem) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Work arrays of the state events for :func:`wmethod.integrate_segment`: the guards
    before and after a step and a scratch (D + C, N_GUARDS), and the event found (3,)."""
    shape = (system.layout.n_drives + system.packed.con_kind.size, protection.N_GUARDS)
    return np.zeros(shape), np.zeros(shape), np.zeros(shape), np.zeros(3)


def unsupported_reason(system: SwitchSystem) -> str | None:
    """Why the fast path cannot run ``system`` (None: it can)."""
    controller = system.controller
    if not isinstance(controller, CascadedPI):
        return (f"its controller is a {type(controller).__name__}; the fast path runs the "
                f"continuous cascade (sampled controllers and open-loop profiles use the "
                f"reference path)")
    if controller.opened is not None:
        return "a position loop is opened for a loop measurement (use the reference path)"
    if controller.n_drives != system.layout.n_drives:
        return "the controller's drive count differs from the switch's"
    return None


def compile_kernels() -> float:
    """Compile (or load from Numba's on-disk cache) every kernel a run uses, by running the
    smallest switch for a few milliseconds through the public path (equilibrium, the
    W-method with its state events, the labelled result, its outputs and energy
    ledger); returns the seconds taken (a cold compile, or a cache load and Numba's own
    start-up, once per process).  A run after it costs what later runs cost."""
    clock = time.perf_counter()
    from switchtwin.control.cascade import CascadeGains
    from switchtwin.control.command import SigmoidCommand
    from switchtwin.design import load_design
    from switchtwin.simulate import simulate

    design = load_design()
    gains = CascadeGains(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    command = SigmoidCommand(((0.0, 0.1),), 1.0)
    small = dataclasses_replace_bearers(design)
    controller = CascadedPI(gains, command, len(small.drives), small.drive.supply_voltage)
    result = simulate(small, controller, 2e-3)
    command(np.array([0.0, 0.05]))
    from switchtwin.batch import _peak_stop_torque   # a campaign's summary

    _peak_stop_torque(-0.1, 3.2, 5e4, 5.0, 3e-3, np.zeros(2), np.zeros(2))
    result.signal("voltage", drive=result.drives[0])
    result.energy()
    # The dense output's sampler (a run this short keeps no knots).
    one, index = np.zeros((2, 1)), np.zeros(1, dtype=np.int64)
    wmethod.dense_samples(np.zeros(1), index, one[:1], np.array([0.0, 1.0]), one, one, index,
                          np.zeros((1, 1)))
    return time.perf_counter() - clock


def dataclasses_replace_bearers(design):
    """The design cut to its first bearer and a coarse rail (a tiny switch to compile on)."""
    import dataclasses

    from switchtwin.design import default_drives

    rail = dataclasses.replace(design.rail, n_elements=3, length=design.bearers[0].position,
                               segments=())
    bearer = dataclasses.replace(design.bearers[0], position=rail.length)
    rails = tuple(dataclasses.replace(spec, rail=rail) for spec in design.rails)
    model = dataclasses.replace(design.model, low_modes=2)
    # One sleeper support (if the design has any) at the first node, so its kernels load too.
    supports = tuple(dataclasses.replace(site, position=rail.length / 3)
                     for site in design.supports[:1])
    return dataclasses.replace(design, rail=rail, rails=rails, bearers=(bearer,),
                               drives=default_drives((bearer,)), model=model,
                               supports=supports, stretcher_bars=(), stock_rail_contacts=())
