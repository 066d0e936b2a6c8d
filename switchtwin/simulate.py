"""Run the mechanical switch: design + controller + faults -> Result.

This is the library entry point that the command line and the scenarios
use.  It builds the :class:`~switchtwin.system.SwitchSystem`, starts it from
static equilibrium, integrates it on the fast path (or the reference path:
:class:`SolverSettings`), and labels what came out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from switchtwin.design import Design
from switchtwin.energy import energy_source
from switchtwin.errors import InputError, SwitchtwinError, require_positive
from switchtwin.events import StateEvents
from switchtwin.parts import drive as drive_part
from switchtwin.parts import lock as lock_part
from switchtwin.fast import FastPath, FastSettings, unsupported_reason
from switchtwin.faults import Fault
from switchtwin.results import Result, build_dataset
from switchtwin.solve import Trajectory, integrate
from switchtwin.system import Controller, SwitchSystem
from switchtwin.threads import limited

#: The integration paths: the compiled fast path, and the reference (SciPy, error-controlled).
PATHS = ("fast", "reference")
#: Fast-path tolerances at which a run's energy ledger closes within 0.5 % of the energy
#: drawn from the supply (:mod:`switchtwin.energy`), for :class:`FastSettings`.  The
#: ledger's residual is the integrator's energy error and follows its absolute tolerance.
#: Measured (residual / energy drawn, whole run; normal / single-bearer / bearer1-fails,
#: 2-ms samples): the fast path's defaults (atol_scale 50, rate_factor 10) -0.10 / +0.63 /
#: +0.25 % (single-bearer's return move +0.82 %); rate_factor 1: -0.09 / +0.24 / +0.14 %;
#: these (atol_scale 20, rate_factor 1): -0.016 / +0.090 / +0.043 %, every move within
#: 0.11 %, for 1.2 / 2.3 / 2.0x the defaults' steps (861 / 9435 / 6784 against 701 / 4180 /
#: 3396); atol_scale 10: -0.012 / +0.048 / +0.021 % for 1.4 / 3.0 / 2.8x.  The reference
#: path (Radau, rtol 1e-5) closes to 0.002 %.  Sampling at 0.5 ms instead of 2 ms changes
#: none of these by more than 0.002 % (the quadrature is not what is left).  They are the
#: fast path's defaults (:class:`FastSettings`): with the hopper-walls contact, fitted cams
#: and one motor constant the earlier defaults also missed the fast path's agreement with
#: the reference (0.01 deg, 0.05 A) on a jammed cam, a runaway and a random topology.
#: (The currents' absolute tolerance is ``current_factor`` 10 times the others', as it
#: was when these were measured; ROS34PW2's own default is 30 since.)
#: Since the fast path's defaults were made 30 times tighter (ROS34PW2 at rtol 3e-5,
#: atol_scale 2: :class:`FastSettings`), atol_scale 20 would loosen them: these are the
#: defaults but for the currents' factor 10 (measured on single-bearer at 1-ms samples:
#: residual -0.053 J of 262.7 J net, where atol_scale 20 left -1.6 J, 0.62 % of the net).
LEDGER_TOLERANCES = {"current_factor": 10.0}


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate a run.

    path: "fast" (the compiled W-method of :mod:`switchtwin.fast`, the default) or
    "reference" (SciPy's ``method``, tight enough to serve as truth).  A system the
    fast path cannot run (a sampled controller, an open-loop profile, a loop opened
    for a measurement) runs on the reference path, and the result says why.
    rtol, atol_scale: the reference path's tolerances; fast: the fast path's;
    output_step: the sample interval of the result [s].
    """

    rtol: float = 1e-5
    atol_scale: float = 1.0
    output_step: float = 1e-3
    method: str = "Radau"
    path: str = "fast"
    fast: FastSettings = field(default_factory=FastSettings)

    def __post_init__(self) -> None:
        if self.path not in PATHS:
            raise InputError("solver.path", self.path, f"one of {PATHS}")
        require_positive("solver.rtol", self.rtol)
        require_positive("solver.atol_scale", self.atol_scale)
        require_positive("solver.output_step", self.output_step, "s")


@limited()
def simulate(design: Design, controller: Controller, duration: float,
             faults: Sequence[Fault] = (), profile_times: Sequence[float] = (),
             settings: SolverSettings | None = None, system: SwitchSystem | None = None
             ) -> Result:
    """Simulate ``duration`` seconds of the switch from static equilibrium."""
    settings = settings or SolverSettings()
    system = system or SwitchSystem(design, controller)
    if system.controller is not controller:
        system = system.with_controller(controller)
    for index, moment in enumerate(profile_times):
        if not 0.0 <= moment <= duration:
            raise InputError(f"profile_times[{index}]", moment, f"within [0, {duration}] s")
    x0 = system.equilibrium()
    events = [fault.event(system) for fault in faults]
    fallback = unsupported_reason(system) if settings.path == "fast" else None
    try:
        if settings.path == "fast" and fallback is None:
            trajectory = fast_path(system).integrate(x0, system.initial_mode(x0), duration,
                                                     settings.output_step, events,
                                                     settings.fast)
        else:
            trajectory = integrate(system, x0, system.initial_mode(x0), duration,
                                   settings.output_step,
                                   events=events + system.controller_events(duration),
                                   method=settings.method, rtol=settings.rtol,
                                   atol_scale=settings.atol_scale, jacobian=system.jacobian,
                                   watch=StateEvents(system))
    except SwitchtwinError as error:
        if design.contact is not None and design.contact.name == "paper":
            reason = ("with the paper's literal contact law the pin-hopper force switches on "
                      "and off discontinuously and chatters, so an error-controlled solver "
                      "cannot get past the first lift-off (MODEL.md section 3); use "
                      "law = \"pin-in-slot\"")
            raise SwitchtwinError(f"{str(error).rstrip('.')}; {reason}") from None
        raise
    result = label(system, trajectory, profile_times, faults)
    used = "fast" if settings.path == "fast" and fallback is None else "reference"
    result.attrs["solver_path"] = used
    if fallback:
        result.attrs["solver_fallback"] = f"reference path used: {fallback}"
    return result


def fast_path(system: SwitchSystem) -> FastPath:
    """The system packed for the fast path, kept on the system (packing is done once)."""
    packed = system.__dict__.get("_fast_path")
    if packed is None:
        packed = FastPath(system)
        system.__dict__["_fast_path"] = packed
    return packed


#: The signals a result computes only when first asked for (forces, torques, voltages:
#: one pass of the compiled output equations over every sample, about as dear as the
#: integration); the rest (currents, angles, speeds, rail motion at the bearers) come
#: from the states: currents and cam angles when the run is labelled, the others when
#: first read.
DEFERRED = ("voltage", "gearhead_torque", "load_torque", "friction_torque",
            "pin_force_lateral", "pin_force_vertical", "deck_force",
            "hopper_force_lateral", "hopper_force_vertical", "support_lateral",
            "support_vertical", "support_force_lateral", "support_force_vertical",
            "support_friction", "stretcher_bar_force", "stretcher_bar_stretch",
            "stock_rail_gap", "stock_rail_force", "back_drive_force", "back_drive_stretch")


def label(system: SwitchSystem, trajectory: Trajectory, profile_times: Sequence[float] = (),
          faults: Sequence[Fault] = ()) -> Result:
    """Turn a trajectory of ``system`` into a labelled :class:`Result`.

    The currents and cam angles are made here; the other states' own signals (motor
    angle and speed, cam speed), the rails' motion at the bearers (u = Phi q, projected
    from the trajectory's knots: :meth:`SwitchSystem.node_motion`) and the hoppers'
    stretch when first read (from the trajectory alone, so in any thread); the signals
    of :data:`DEFERRED` come from one pass
    of the compiled output equations (:meth:`SwitchSystem.outputs`) when the result is
    first asked for one of them, for its dataset, or for its energy ledger, in the work
    arrays of ``system`` (so a result is read in the thread that ran it, or after that
    thread's runs on the same switch)."""
    modes = [segment.mode for segment in trajectory.segments]
    n = trajectory.time.size
    unit_state = system.layout.unit_state

    def drive_states(*which: int) -> NDArray:
        """(n, drives, len(which)) the drive states ``which`` at every sample."""
        chosen = unit_state[:, list(which)]
        return trajectory.columns(chosen).reshape(n, *chosen.shape)

    read = drive_states(drive_part.CURRENT, drive_part.CAM_ANGLE)
    current = read[..., 0]              # a view of ``read`` (changed in place below)
    # The samples of each segment: a run's segments follow each other in time.
    if np.any(np.diff(trajectory.segment) < 0):
        raise SwitchtwinError("a trajectory's samples must be in segment order")
    bounds = np.searchsorted(trajectory.segment, np.arange(len(modes) + 1))
    for index, segment in enumerate(trajectory.segments):
        rows = slice(bounds[index], bounds[index + 1])
        mode = segment.mode
        # What flows: an open circuit carries nothing, a diode only its own direction.
        flowing = mode.powered | ((mode.terminal != drive_part.OPEN) & ~mode.blocked)
        forward = ~mode.powered & (mode.terminal == drive_part.DIODE_FORWARD)
        reverse = ~mode.powered & (mode.terminal == drive_part.DIODE_REVERSE)
        block = current[rows]                     # a view: changed in place
        block[:, ~flowing] = 0.0
        block[:, forward] = np.maximum(block[:, forward], 0.0)
        block[:, reverse] = np.minimum(block[:, reverse], 0.0)
    # Made when first read: the rest of the drive states (a sweep's metrics read none of
    # them), the rails' motion at the bearers and the hoppers' stretch.
    later: dict[str, NDArray] = {}

    def rail_motion(k: int) -> NDArray:
        if "rails" not in later:
            later["rails"] = system.node_motion(trajectory)
        return later["rails"][k]

    def motion(k: int) -> NDArray:
        if "motion" not in later:
            later["motion"] = drive_states(drive_part.MOTOR_ANGLE, drive_part.MOTOR_SPEED,
                                           drive_part.CAM_SPEED)
        return later["motion"][..., k]

    def winding() -> NDArray:
        """(n, drives) each winding's temperature [degC] (NaN without a thermal model)."""
        heat = system.packed.unit_heat
        out = np.full((n, heat.size), np.nan)
        if np.any(heat >= 0):
            out[:, heat >= 0] = trajectory.columns(heat[heat >= 0])
        return out

    def stretch(k: int) -> NDArray:
        if "stretch" not in later:
            later["stretch"] = _hopper_stretch(system, rail_motion(0), rail_motion(1))
        return later["stretch"][k]

    eager = {
        "current": (("time", "drive"), current),
        "motor_angle": (("time", "drive"), lambda: motion(0)),
        "motor_speed": (("time", "drive"), lambda: motion(1)),
        "cam_angle": (("time", "drive"), read[..., 1]),
        "cam_speed": (("time", "drive"), lambda: motion(2)),
        "winding_temperature": (("time", "drive"), winding),
        "lateral": (("time", "rail", "bearer"), lambda: rail_motion(0)),
        "vertical": (("time", "rail", "bearer"), lambda: rail_motion(1)),
        "hopper_stretch_lateral": (("time", "bearer"), lambda: stretch(0)),
        "hopper_stretch_vertical": (("time", "bearer"), lambda: stretch(1)),
    }
    held: dict[str, dict] = {}
    if system.detectors:
        design = system.design

        def detection_gap() -> NDArray:
            """(n, detectors) the gap each detector reads [m]."""
            gaps = deferred()["stock_rail_gap"][1]
            return gaps[:, [index for _, index in system.detectors]]

        def detection() -> NDArray:
            """(n, detectors) 1 where detection is made (hysteresis over the run)."""
            gaps = detection_gap()
            return np.column_stack([lock_part.detection(gaps[:, k], *design.detection)
                                    for k in range(gaps.shape[1])])

        eager["detection_gap"] = (("time", "detector"), detection_gap)
        eager["detection"] = (("time", "detector"), detection)

    def deferred(rows: NDArray | None = None) -> dict[str, tuple[tuple[str, ...], NDArray]]:
        """The :data:`DEFERRED` signals: at every sample (computed once and kept), or at
        the sample indices ``rows`` only (not kept)."""
        if "arrays" in held:
            arrays = held["arrays"]
            return arrays if rows is None else {
                name: (dims, values[rows]) for name, (dims, values) in arrays.items()}
        picked = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        time, segment = trajectory.time[picked], trajectory.segment[picked]
        states = trajectory.states if rows is None else trajectory.rows(picked)
        outputs = system.outputs(time, states, segment, modes)
        if not system.compiled_controller or system.controller.opened is not None:
            # A controller outside, or an injection: the voltages sample by sample.
            voltage = np.empty((states.shape[0], system.layout.n_drives))
            for index, piece in enumerate(trajectory.segments):
                chosen = segment == index
                voltage[chosen] = system.applied_voltages(time[chosen], states[chosen],
                                                          piece.mode)
            outputs["voltage"] = voltage
        contact = outputs["interaction"]
        by_drive = ("time", "drive")
        arrays = {
            "voltage": (by_drive, outputs["voltage"]),
            "gearhead_torque": (by_drive, outputs["gearhead_torque"]),
            "load_torque": (by_drive, outputs["load_torque"]),
            "friction_torque": (by_drive, outputs["friction_torque"]),
            "pin_force_lateral": (by_drive, contact.pin_force_lateral),
            "pin_force_vertical": (by_drive, contact.pin_force_vertical),
            "deck_force": (("time", "rail", "bearer"), contact.deck_force),
            "hopper_force_lateral": (("time", "bearer"), contact.hopper_force_lateral),
            "hopper_force_vertical": (("time", "bearer"), contact.hopper_force_vertical),
        }
        if system.support_names:
            arrays.update({name: (("time", "rail", "support"), values)
                           for name, values in outputs["supports"].items()})
        for dimension, names in links.items():
            if names and dimension in outputs:     # (detection: from the gaps, eager)
                arrays.update({name: (("time", dimension), values)
                               for name, values in outputs[dimension].items()})
        if rows is None:
            held["arrays"] = arrays
        return arrays

    design = system.design
    attributes = {
        "design": design.name, "design_source": design.source,
        "rail_basis": system.rail_basis,
        "rail_modes": int(sum(body.modal.n_modes for body in system.assembly.bodies)
                          // len(system.assembly.bodies)),
        "contact_law": design.contact.name if design.contact is not None else "none",
        "brake": int(design.brake),
        "motor_constants": design.motor_constants,
        "faults": "; ".join(f.describe() for f in faults) or "none",
        "segments": "; ".join(f"{s.label} [{s.start:g}, {s.end:g}] s"
                              for s in trajectory.segments if s.label != "controller sample"),
        "events": "; ".join(f"{label} at {moment:.4f} s" if moment == moment else label
                            for moment, label in trajectory.events) or "none",
        **{f"solver_{key}": value for key, value in trajectory.statistics.items()},
    }
    drives, bearers = list(system.drive_names), list(system.bearer_names)
    rails, supports = list(system.rail_names), list(system.support_names)
    links = {"stretcher_bar": list(system.stretcher_bar_names),
             "stock_rail_contact": list(system.stock_rail_names),
             "back_drive": list(system.back_drive_names),
             "detector": [label for label, _ in system.detectors]}

    def build(attrs: dict) -> xr.Dataset:
        arrays = {**{name: (dims, values() if callable(values) else values)
                     for name, (dims, values) in eager.items()}, **deferred()}
        groups: dict[tuple[str, ...], dict[str, NDArray]] = {
            ("time", "drive"): {}, ("time", "rail", "bearer"): {}, ("time", "bearer"): {},
            ("time", "rail", "support"): {},
            **{("time", dimension): {} for dimension in links}}
        for name, (dims, values) in arrays.items():
            groups[dims][name] = values
        per_drive, per_node, per_bearer, per_support = list(groups.values())[:4]
        dataset = build_dataset(trajectory.time, drives, bearers, per_drive, per_node,
                                per_bearer, attrs, rails, supports, per_support,
                                {dimension: (names, groups[("time", dimension)])
                                 for dimension, names in links.items()})
        if profile_times:
            dataset = dataset.merge(_profiles(system, trajectory, profile_times))
        return dataset

    labels = {"drive": drives, "bearer": bearers, "rail": rails}
    if supports:
        labels["support"] = supports
    labels.update({dimension: names for dimension, names in links.items() if names})
    result = Result.from_arrays(trajectory.time, labels, eager, attributes, build,
                                deferred=(DEFERRED, deferred))
    energy: dict[str, Callable] = {}

    def samples():
        """The run's energy samples (made on first use, with the applied voltages)."""
        if "source" not in energy:
            energy["source"] = energy_source(system, trajectory, deferred()["voltage"][1])
        return energy["source"]()

    result.attach_energy(samples)
    return result


def _hopper_stretch(system: SwitchSystem, node_lateral: NDArray, node_vertical: NDArray
                    ) -> tuple[NDArray, NDArray]:
    """Per bearer, y and z of its hopper's second rail node minus its first's (NaN without
    a hopper), from the rails' motion at the bearers (n, rails, bearers) [m]."""
    n = node_lateral.shape[0]
    lateral = np.full((n, len(system.bearer_names)), np.nan)
    vertical = np.full_like(lateral, np.nan)
    for con in system.assembly.connectors:
        if con.kind != "hopper":
            continue
        first, second = (system.assembly.ports[p] for p in con.ports)
        b = system.bearer_names.index(first.bearer)
        if np.isnan(lateral[0, b]):
            lateral[:, b] = (node_lateral[:, second.rail, b]
                             - node_lateral[:, first.rail, b])
            vertical[:, b] = (node_vertical[:, second.rail, b]
                              - node_vertical[:, first.rail, b])
    return lateral, vertical


def _profiles(system: SwitchSystem, trajectory: Trajectory,
              profile_times: Sequence[float]) -> xr.Dataset:
    """Rail deflection profiles at the samples nearest the requested times (rails on one
    grid of x: the longest rail's nodes, NaN beyond a shorter rail)."""
    lay, bodies = system.layout, system.assembly.bodies
    grid = max((body.modal.positions for body in bodies), key=len)
    lateral, vertical, taken = [], [], []
    for moment in profile_times:
        row = int(np.argmin(np.abs(trajectory.time - moment)))
        state: NDArray = trajectory.states[row]
        per_rail_y, per_rail_z = [], []
        for r, body in enumerate(bodies):
            q = state[lay.rail_q[r]]
            y, z = body.modal.node_lateral @ q, body.modal.node_vertical @ q
            if body.modal.positions.size != grid.size or not np.allclose(
                    body.modal.positions, grid):
                y = np.interp(grid, body.modal.positions, y, right=np.nan)
                z = np.interp(grid, body.modal.positions, z, right=np.nan)
            per_rail_y.append(y)
            per_rail_z.append(z)
        lateral.append(per_rail_y)
        vertical.append(per_rail_z)
        taken.append(trajectory.time[row])
    dims = ("profile_time", "rail", "x")
    return xr.Dataset(
        {"profile_lateral": (dims, np.array(lateral), {"units": "m",
                                                      "long_name": "lateral deflection"}),
         "profile_vertical": (dims, np.array(vertical), {"units": "m",
                                                        "long_name": "vertical deflection"})},
        coords={"profile_time": ("profile_time", np.array(taken), {"units": "s"}),
                "x": ("x", grid, {"units": "m"}), "rail": list(system.rail_names)})
