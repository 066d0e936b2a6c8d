"""The fast path: the switch integrated by a compiled, structured W-method.

:class:`FastPath` packs a :class:`~switchtwin.system.SwitchSystem` (rails,
drives, contacts, cascade, discrete mode) into flat arrays and runs the
kernel of :mod:`switchtwin.fast.kernel` between events, with the same
contract as the reference :func:`switchtwin.solve.integrate`: samples on
the output grid and on both sides of every event, events applied exactly at
their times by the fault objects themselves.

What it supports: the continuous cascade (:class:`CascadedPI`, loop not
opened), the pin-in-slot and paper contact laws, and every fault.  Anything
else (a sampled controller, an open-loop profile, a loop opened for margins)
raises :class:`NotSupportedError`; :func:`switchtwin.simulate.simulate` then says
so, or uses the reference path when asked to fall back.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from switchtwin.actuation.contact import PaperLaw, PinInSlot
from switchtwin.actuation.drive import CAM_ANGLE, CURRENT, MOTOR_ANGLE
from switchtwin.control.cascade import CascadedPI
from switchtwin.errors import InputError, SwitchtwinError, require_int_range, require_positive
from switchtwin.fast import kernel
from switchtwin.solve import ScheduledEvent, Segment, Trajectory, run_plan
from switchtwin.system import DriveMode, Interaction, SwitchSystem


class NotSupportedError(SwitchtwinError):
    """The fast path cannot run this system (the reason says what to use instead)."""


#: Each W-method's own settings: accepted steps W is kept for, whether the error
#: estimate is filtered, and the largest step [s].  Measured on the bundled scenarios
#: against the reference: ROS2's order-1 estimate is filtered so that the stiff,
#: decaying components do not count, and a W 3 steps old costs it little; steps over
#: 0.05 s double its current errors.  ROS34PW2 with W kept for 3 steps rejects 586 of
#: 1568 tries in ``normal`` (mostly the second step on a W, the current loop answering a
#: load change), with a fresh W 91 of 790; filtering its estimate hides current errors
#: (0.08 A against 0.01 A); 0.25-s steps through the holds cost it no accuracy.
METHOD_DEFAULTS = {"ros2": (3, True, 0.05), "ros34pw2": (1, False, 0.25)}
METHODS = ("auto", *kernel.W_METHODS)


@dataclass(frozen=True)
class FastSettings:
    """Error control of the fast path.

    ``method``: the W-method (:data:`switchtwin.fast.kernel.W_METHODS`), or ``"auto"``:
    ROS34PW2 (order 3) while every drive is powered and reads its cam angle, ROS2
    (order 2) in a segment with an unpowered drive or a frozen sensor.  An unpowered
    cam that the rail lets go of coasts to rest against little friction, so where it
    stops grows with the square of its speed at release: in ``bearer1-fails`` ROS34PW2
    releases B1's cams 5 % fast and they end 0.2 deg off the reference, while ROS2's
    pessimistic order-1 estimate holds them to 0.009 deg (measured).  A frozen sensor
    makes its drive run away to hundreds of amperes, where ROS34PW2 is 0.21 % of the
    peak current off the reference and ROS2 0.1 %.
    ``jacobian_every`` (how many accepted steps W, the local Jacobians, is kept for),
    ``filtered_error`` (whether the error estimate is filtered through
    (I - gamma h W)^-1) and ``max_step`` (the largest step [s]) default to the method's
    own (:data:`METHOD_DEFAULTS`).

    The rest: relative tolerance, a scale on the system's absolute tolerances
    (:meth:`SwitchSystem.absolute_tolerance`; see :meth:`FastPath.tolerances`, with
    ``rate_factor`` and ``current_factor``), the first step of each segment [s], the
    most steps one segment may try (a guard against dynamics that switch faster than
    they can be resolved), and whether to integrate a symmetric switch (identical rails
    and drive pairs, symmetric mode and state) on its symmetric half."""

    rtol: float = 1e-3
    atol_scale: float = 50.0
    max_step: float | None = None
    initial_step: float = 1e-5
    jacobian_every: int | None = None
    max_steps: int = 1_000_000
    symmetry: bool = True
    rate_factor: float = 10.0
    current_factor: float = 10.0
    method: str = "auto"
    filtered_error: bool | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError("solver.fast_method", self.method, f"one of {list(METHODS)}")
        require_positive("solver.fast_rtol", self.rtol)
        require_positive("solver.fast_atol_scale", self.atol_scale)
        if self.max_step is not None:
            require_positive("solver.fast_max_step", self.max_step, "s")
        require_positive("solver.fast_initial_step", self.initial_step, "s")
        if self.jacobian_every is not None:
            require_int_range("solver.fast_jacobian_every", self.jacobian_every, 1, 1000)
        require_int_range("solver.fast_max_steps", self.max_steps, 1, 10**9)
        require_positive("solver.fast_rate_factor", self.rate_factor)
        require_positive("solver.fast_current_factor", self.current_factor)


    def for_method(self, method: str) -> tuple[int, bool, float]:
        """(accepted steps W is kept for, filtered error estimate, largest step [s]) of
        ``method``: its own (:data:`METHOD_DEFAULTS`) where these settings leave them."""
        keep, filtered, max_step = METHOD_DEFAULTS[method]
        return (keep if self.jacobian_every is None else self.jacobian_every,
                filtered if self.filtered_error is None else self.filtered_error,
                max_step if self.max_step is None else self.max_step)


class FastPath:
    """A switch packed for the compiled kernel."""

    def __init__(self, system: SwitchSystem) -> None:
        reason = unsupported_reason(system)
        if reason:
            raise NotSupportedError(f"the fast path cannot run this system: {reason}")
        self.system = system
        rail, lay = system.rail, system.layout
        self.omega2 = np.ascontiguousarray(rail.omega**2)
        self.damping = np.ascontiguousarray(2.0 * rail.damping_ratio * rail.omega)
        self.gravity = np.ascontiguousarray(rail.gravity_load, dtype=float)
        self.shapes = np.ascontiguousarray(np.vstack([rail.lateral_shapes,
                                                      rail.vertical_shapes]))
        p = system.drives
        columns = [p.resistance, p.inductance, p.torque_constant, p.back_emf_constant,
                   p.rotor_inertia, p.rotor_damping, p.gear_ratio, p.gearhead_stiffness,
                   p.cam_inertia, p.cam_damping, p.gearhead_coulomb_torque, p.brake_torque,
                   p.friction_speed, p.supply_voltage, system.cam_radius]
        self.drive = np.ascontiguousarray(np.column_stack(columns), dtype=float)
        assert self.drive.shape == (lay.n_drives, kernel.N_DRIVE_PARAMETERS)
        design = system.design
        contact = np.zeros(kernel.N_CONTACT_PARAMETERS)
        law = design.contact
        contact[[kernel.KV_, kernel.CV_, kernel.KL_, kernel.CL_]] = (
            law.stiffness_vertical, law.damping_vertical, law.stiffness_lateral,
            law.damping_lateral)
        if isinstance(law, PinInSlot):
            contact[kernel.LAW_] = 0.0
            contact[[kernel.DEPTH_, kernel.SLOT_, kernel.WIDTH_, kernel.EDGE_,
                     kernel.SMOOTH_]] = (law.engagement_depth, law.slot_half_width,
                                         law.hopper_width, law.edge_fade, law.smoothing)
        else:
            contact[kernel.LAW_] = 1.0
        contact[kernel.CLEAR_] = system.cam_clearance
        contact[[kernel.DECK_K_, kernel.DECK_C_, kernel.DECK_S_]] = (
            design.deck.stiffness, design.deck.damping, design.deck.smoothing)
        contact[[kernel.HOP_K_, kernel.HOP_C_]] = design.hopper.stiffness, design.hopper.damping
        self.contact = contact
        cascade: CascadedPI = system.controller
        g = cascade.gains
        control = np.zeros(kernel.N_CONTROL_PARAMETERS)
        control[:] = (g.position_kp, g.position_ki, g.speed_kp, g.speed_ki, g.current_kp,
                      g.current_ki, g.speed_limit, g.current_limit,
                      g.gear_ratio if g.feedforward else 0.0, cascade.supply_voltage,
                      cascade.command.duration, cascade.command.initial)
        self.control = control
        self.steps = np.array(cascade.command.steps, dtype=float).reshape(-1, 2)
        #: Where the command's moves start and end: every step ends there.
        self.stops = np.unique(np.concatenate([self.steps[:, 0],
                                               self.steps[:, 0] + cascade.command.duration]))

    # -- packing ------------------------------------------------------------------
    def pack_mode(self, mode: DriveMode) -> tuple[NDArray, NDArray]:
        """(mode array (n_drives, 4), drifts array (n, 5)) for the kernel."""
        packed = np.column_stack([mode.powered.astype(float), mode.brake_engaged.astype(float),
                                  mode.jammed.astype(float), mode.frozen_angle.astype(float)])
        codes = {"resistance": 0.0, "torque_constant": 1.0}
        drifts = np.array([[d.drive, codes[d.parameter], d.start, d.factor, d.duration]
                           for d in mode.drifts], dtype=float).reshape(-1, 5)
        return np.ascontiguousarray(packed), drifts

    def rhs(self, t: float, x: NDArray, mode: DriveMode) -> NDArray:
        """The compiled dx/dt (for checks against :meth:`SwitchSystem.rhs`)."""
        out = np.empty_like(x, dtype=float)
        packed, drifts = self.pack_mode(mode)
        nb = self.system.layout.n_bearers
        work = np.zeros((12, max(12, 16 * nb)))
        kernel.rhs(float(t), np.ascontiguousarray(x, dtype=float), out, self.omega2,
                   self.damping, self.gravity, self.shapes, self.drive, self.contact,
                   self.control, self.steps, packed, drifts, work, np.zeros((2, 2 * nb)),
                   np.zeros(2 * nb), False)
        return out

    @property
    def mirrored_design(self) -> bool:
        """Whether each bearer's two drives (and so the rails' loads) are identical."""
        return bool(np.array_equal(self.drive[0::2], self.drive[1::2]))

    def symmetric(self, x: NDArray, packed: NDArray, drifts: NDArray,
                  tolerance: float = 1e-9) -> bool:
        """Whether the switch in state ``x`` and mode (``packed``, ``drifts``) is symmetric:
        rail B moves as rail A and each M2 drive as its M1, to ``tolerance`` of each part's
        size (the rest state is symmetric to round-off)."""
        if not self.mirrored_design or drifts.size:
            return False
        if not np.array_equal(packed[0::2], packed[1::2], equal_nan=True):
            return False
        lay = self.system.layout
        a, b = self._halves(x)
        return all(np.abs(u - v).max() <= tolerance * max(np.abs(u).max(), 1e-30)
                   for u, v in zip(a, b, strict=True)) and lay.n_drives % 2 == 0

    def _halves(self, x: NDArray) -> tuple[list[NDArray], list[NDArray]]:
        lay = self.system.layout
        drives = x[lay.drives].reshape(lay.n_drives, 5)
        control = x[lay.controller].reshape(3, lay.n_drives)
        return ([x[:2 * lay.n_modes], drives[0::2], control[:, 0::2]],
                [x[2 * lay.n_modes:4 * lay.n_modes], drives[1::2], control[:, 1::2]])

    def _limiting(self, counts: NDArray, top: int = 3) -> str:
        """The states whose error estimate limited the most accepted steps."""
        names = self.system.layout.names(self.system.drive_names)
        order = np.argsort(counts)[::-1][:top]
        total = max(counts.sum(), 1.0)
        return ", ".join(f"{names[i]} {100 * counts[i] / total:.0f} %" for i in order
                         if counts[i] > 0)

    def symmetrise(self, x: NDArray) -> NDArray:
        """``x`` with rail B set to rail A and each M2 drive to its M1, exactly."""
        x = x.copy()
        kernel.mirror(x, self.system.layout.n_modes, self.system.layout.n_drives)
        return x

    def tolerances(self, settings: FastSettings) -> tuple[NDArray, NDArray]:
        """Per-state (absolute, relative) tolerances of the error control.

        Absolute: the system's (10 nm and 1 um/s at the bearer nodes, 1 uA, 1 urad at
        the cam, ...) times ``atol_scale``, and ``current_factor`` times that on the
        currents (5e-4 A by default: a current's error does not accumulate, and 1e-4 of
        a 5-A current is what its relative tolerance asks anyway).  Relative: ``rtol``,
        except none on the motor and cam angles, whose error must be absolute (an
        angle's size says nothing of its accuracy), and ``rate_factor`` times looser on
        the rails' modal velocities, which are not what a run is judged by (measured:
        node displacements still within 0.005 mm of the reference).  The price of both
        factors is measured in the benchmarks; ``rate_factor=1`` halves the largest
        current difference of ``single-bearer`` (0.048 -> 0.024 A) for 43 % more steps.
        """
        lay = self.system.layout
        atol = self.system.absolute_tolerance(settings.atol_scale)
        rtol = np.full(lay.size, settings.rtol)
        block = rtol[lay.drives].reshape(lay.n_drives, 5)
        block[:, [MOTOR_ANGLE, CAM_ANGLE]] = 0.0
        rtol[lay.drives] = block.ravel()
        for rail in (0, 1):
            atol[lay.modal_rate(rail)] *= settings.rate_factor
            rtol[lay.modal_rate(rail)] *= settings.rate_factor
        block = atol[lay.drives].reshape(lay.n_drives, 5)
        block[:, CURRENT] *= settings.current_factor
        atol[lay.drives] = block.ravel()
        return atol, rtol

    def interaction(self, x: NDArray) -> Interaction:
        """:meth:`SwitchSystem.interaction` of states ``x`` (n, N), compiled."""
        states = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
        n, nb, nd = states.shape[0], self.system.layout.n_bearers, self.system.layout.n_drives
        ports, pins = np.empty((n, 4, 2, nb)), np.empty((n, 5, nd))
        nodes, hopper = np.empty((n, 3, 2, nb)), np.empty((n, 2, nb))
        kernel.sample_outputs(states, self.shapes, self.drive, self.contact, ports, pins, nodes,
                              hopper)
        return Interaction(ports[:, 0], ports[:, 1], ports[:, 2], ports[:, 3], pins[:, 0],
                           pins[:, 1], pins[:, 2], pins[:, 3], nodes[:, 0], hopper[:, 0],
                           hopper[:, 1], pins[:, 4], nodes[:, 1], nodes[:, 2])

    # -- integration --------------------------------------------------------------
    @staticmethod
    def method_for(settings: FastSettings, packed: NDArray) -> str:
        """The W-method of a segment whose packed mode is ``packed``."""
        if settings.method != "auto":
            return settings.method
        healthy = (np.all(packed[:, kernel.POWERED_] > 0.0)
                   and np.all(np.isnan(packed[:, kernel.FROZEN_])))
        return "ros34pw2" if healthy else "ros2"

    def integrate(self, initial_state: NDArray, initial_mode: DriveMode, duration: float,
                  output_step: float, events: Sequence[ScheduledEvent] = (),
                  settings: FastSettings | None = None) -> Trajectory:
        """Integrate like :func:`switchtwin.solve.integrate`, on the compiled kernel."""
        settings = settings or FastSettings()
        duration, ordered, grid = run_plan(duration, output_step, events)
        atol, rtol = self.tolerances(settings)
        x = np.array(initial_state, dtype=float)
        mode = initial_mode
        stats = np.zeros(kernel.LIMITED_ + 2 * x.size)  # counters, steps limited, rejected
        boundaries = sorted({e.time for e in ordered} | {duration})
        # One buffer for every sample: the grid, each segment's ends, both sides of events.
        capacity = grid.size + 2 * len(boundaries) + 2
        times, states = np.empty(capacity), np.empty((capacity, x.size))
        segment_index = np.empty(capacity, dtype=int)
        row = 0
        segments: list[Segment] = []
        pending = list(ordered)
        start, label, step = 0.0, "start", settings.initial_step
        halves = 0
        methods: set[str] = set()
        clock = time.perf_counter()

        def record(t: float, state: NDArray) -> None:
            nonlocal row
            times[row], states[row], segment_index[row] = t, state, len(segments)
            row += 1

        while True:
            applied = False
            while pending and pending[0].time <= start:
                event = pending.pop(0)
                mode, x = event.apply(mode, x)
                label, applied = event.label, True
            end = next((b for b in boundaries if b > start), None)
            if end is None:
                break
            packed, drifts = self.pack_mode(mode)
            half = settings.symmetry and self.symmetric(x, packed, drifts)
            if half:
                x = self.symmetrise(x)
            halves += half
            if row == 0 or applied:
                record(start, x)                 # the start, or the state after an event
            local = grid[(grid > start) & (grid < end)]
            method = self.method_for(settings, packed)
            methods.add(method)
            table, gamma, order = kernel.W_METHODS[method]
            keep, filtered, max_step = settings.for_method(method)
            count, step = kernel.integrate_segment(
                start, end, x, settings.initial_step, local, states[row:row + local.size], 0,
                rtol, atol, max_step, keep, settings.max_steps,
                self.omega2, self.damping, self.gravity, self.shapes, self.drive,
                self.contact, self.control, self.steps, packed, drifts, stats, half,
                self.stops, table, gamma, 1.0 / order, filtered)
            if count == -2:
                raise SwitchtwinError(
                    f"the fast path tried {settings.max_steps} steps in [{start:g}, {end:g}] s "
                    f"and stopped at t = {step:.6g} s: the dynamics switch faster than they "
                    f"can be resolved")
            if count < 0 or not np.all(np.isfinite(x)):
                raise SwitchtwinError(f"the fast path failed in [{start:g}, {end:g}] s "
                                      f"(step size fell below 1e-12 s)")
            times[row:row + local.size] = local
            segment_index[row:row + local.size] = len(segments)
            row += local.size
            record(end, x)
            segments.append(Segment(start, end, mode, label))
            start = end
            if end >= duration:
                break
        statistics = {"steps": float(stats[kernel.STEPS_]),
                      "rejected": float(stats[kernel.REJECTED_]),
                      "nfev": float(stats[kernel.RHS_]),
                      "njev": float(stats[kernel.JACOBIANS_]),
                      "limiting_states": self._limiting(stats[kernel.LIMITED_:][:x.size]),
                      "rejecting_states": self._limiting(stats[kernel.LIMITED_:][x.size:]),
                      "symmetric_segments": float(halves), "segments": float(len(segments)),
                      "methods": ", ".join(sorted(methods)),
                      "wall_s": time.perf_counter() - clock}
        return Trajectory(times[:row], states[:row], segment_index[:row], segments, statistics)


def unsupported_reason(system: SwitchSystem) -> str | None:
    """Why the fast path cannot run ``system`` (None: it can)."""
    controller = system.controller
    if not isinstance(controller, CascadedPI):
        return (f"its controller is a {type(controller).__name__}; the fast path runs the "
                f"continuous cascade (sampled controllers and open-loop profiles use the "
                f"reference path)")
    if controller.opened is not None:
        return "a position loop is opened for a loop measurement (use the reference path)"
    if not isinstance(system.design.contact, PinInSlot | PaperLaw):
        return f"its contact law {system.design.contact.name!r} has no compiled form"
    if controller.n_drives != system.layout.n_drives:
        return "the controller's drive count differs from the switch's"
    return None


def compile_kernels() -> float:
    """Compile (or load from Numba's on-disk cache) the kernels a run uses, on a tiny
    problem; returns the seconds taken (a cold compile or a cache load)."""
    clock = time.perf_counter()
    nm, nb = 2, 1
    nd = 2 * nb
    n = 4 * nm + 8 * nd
    drive = np.ones((nd, kernel.N_DRIVE_PARAMETERS))
    contact = np.ones(kernel.N_CONTACT_PARAMETERS)
    control = np.ones(kernel.N_CONTROL_PARAMETERS)
    mode = np.ones((nd, 4))
    mode[:, kernel.FROZEN_] = math.nan
    table, gamma, _ = kernel.W_METHODS["ros2"]
    kernel.integrate_segment(0.0, 1e-3, np.zeros(n), 1e-4, np.zeros(0), np.zeros((0, n)), 0,
                             np.full(n, 1e-3), np.ones(n), 1e-3, 1, 1000, np.ones(nm), np.ones(nm),
                             np.zeros(nm), np.ones((2 * nb, nm)), drive, contact, control,
                             np.zeros((1, 2)), mode, np.zeros((0, 5)),
                             np.zeros(kernel.LIMITED_), True, np.zeros(1), table, gamma, 0.5,
                             True)
    kernel.sample_outputs(np.zeros((1, n)), np.ones((2 * nb, nm)), drive, contact,
                          np.zeros((1, 4, 2, nb)), np.zeros((1, 5, nd)), np.zeros((1, 3, 2, nb)),
                          np.zeros((1, 2, nb)))
    return time.perf_counter() - clock
