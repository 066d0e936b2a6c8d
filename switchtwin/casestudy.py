"""The case study: scenarios, metrics, requirements, margins and the paper, together.

:func:`run_case_study` runs the named scenarios on a design, checks the paper's
requirements on each, finds the loop margins by linearisation and by a
frequency sweep, runs the three controllers for the paper's Table 6 / Fig. 8,
and runs the failure scenario again with the holding-brake model of a failed
drive.  Every figure it reports is computed here; the paper's come from the
bundled paper_tables.toml.  Rendering lives in :mod:`switchtwin.report`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from switchtwin.control.command import SigmoidCommand
from switchtwin.conventional import conventional_outcome, is_conventional, move_verdicts
from switchtwin.control.margins import (
    LoopSet,
    Margins,
    linearise_loop,
    loop_response,
    margins_from_response,
    single_loop,
    sweep_response,
)
from switchtwin.control.sampled_margins import (
    SampledLoopSet,
    analyse_loops,
    linearise_sampled_loops,
)
from switchtwin.design import Design, lateral_shape, lateral_statics
from switchtwin.errors import InputError
from switchtwin.faults import PowerLoss
from switchtwin.metrics import (
    PHYSICS,
    Requirement,
    ThrowMetrics,
    check_requirements,
    moves_of,
    throw_metrics,
)
from switchtwin.parts.drive import TERMINALS
from switchtwin.rail import PointForce
from switchtwin.reference import paper_tables
from switchtwin.scenarios import (
    PaperFigures,
    Scenario,
    ScenarioRun,
    load_scenario,
    run_scenario,
)
from switchtwin.simulate import SolverSettings
from switchtwin.threads import limited

#: Relative difference beyond which the report must name the model difference [-].
EXPLAIN_ABOVE = 0.25


@dataclass(frozen=True)
class ScenarioReport:
    """One scenario: its run, metrics, requirements and comparison with the paper."""

    run: ScenarioRun
    metrics: ThrowMetrics
    requirements: list[Requirement]
    compare: Callable[[], list[tuple[str, float, float | None, str]]] = field(repr=False)
    throw_completed: bool
    outcome: str
    loops: LoopSet | None = None
    headline: str = ""            # the outcome's first sentence (the throw, without notes)

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.requirements)

    @cached_property
    def comparisons(self) -> list[tuple[str, float, float | None, str]]:
        """(quantity, ours, paper, note) rows against the paper, made on first use (their
        notes read the run's forces and energy ledger, which a sweep does not need)."""
        return self.compare()

    @cached_property
    def energy_note(self) -> str:
        """Why a drive returns energy over the run (:func:`generator_note`), made when
        first asked for (a report that is not printed, a campaign's, never pays for it)."""
        return generator_note(self.run)


@dataclass(frozen=True)
class MarginReport:
    """Margins by linearisation and by the sweep, and the loop's frequency response."""

    drive: str
    angle_deg: float
    linear: Margins
    sweep: Margins | None
    sweep_points: list[tuple[float, complex, complex]]     # (omega, L_sweep, L_linear)
    frequencies: np.ndarray = field(repr=False)
    response: np.ndarray = field(repr=False)
    sampled: SampledLoopSet | None = field(default=None, repr=False)


@dataclass(frozen=True)
class ControllerRow:
    """Table 6: one controller's rise, settling and B1M1 peak current, ours and paper's."""

    name: str
    rise_time: float
    settling_time: float
    peak_current: float
    paper: tuple[float, float, float] | None
    time: np.ndarray = field(repr=False)
    angle: np.ndarray = field(repr=False)
    current: np.ndarray = field(repr=False)


#: What to look at when a stage of the main job fails, by stage.
STAGE_HINTS = {
    "equilibrium": "no rest state of the switch before the run (the cams at 0 deg): look "
                   "at the bearers' positions and cam radii, the cam clearance, and the "
                   "contact and deck stiffnesses",
    "simulation": "the integration stopped (the message says when): try --path reference "
                  "or another --method; its error control is FastSettings' or --rtol",
    "margins": "the live loops are linearised about a static equilibrium with the live "
               "cams at 90 deg and the dead ones where the run left them: a design whose "
               "rails no such equilibrium holds has no margins there, so the margin "
               "requirements are not judged (the run and its other requirements are kept)",
    "requirements": "the run completed and its results are written, but its metrics could "
                    "not be computed from them",
    "controllers": "the forward throw with each of the design's [control.NAME] tables "
                   "(paper Table 6, Fig. 8): the other results do not need it",
    "figure": "the results and the report are written; the figure's data are in the "
              "results files",
    "export": "the folder given with --out must be writable, with room for the file",
}


@dataclass(frozen=True)
class StageFailure:
    """One stage of the main job that failed: the scenario it was for (None: the design
    as a whole), the stage (a key of :data:`STAGE_HINTS`, a figure's or file's name after
    it), the error's message and a hint; ``bad_input``: the error was an
    :class:`~switchtwin.errors.InputError` (something given does not fit the design)."""

    scenario: str | None
    stage: str
    message: str
    hint: str
    bad_input: bool = False

    @property
    def where(self) -> str:
        return f"scenario {self.scenario}" if self.scenario else "the design"

    def describe(self) -> str:
        """One line: where, which stage, what, and the hint."""
        return (f"{self.where}, stage {self.stage} failed: {self.message} "
                f"(hint: {self.hint})")


def stage_failure(scenario: str | None, stage: str, error: Exception) -> StageFailure:
    """The :class:`StageFailure` of ``error`` in ``stage`` (its hint by the stage's first
    word: "figure fig10_normal.png" takes the figures' hint)."""
    from switchtwin.errors import SwitchtwinError

    message = str(error) if isinstance(error, SwitchtwinError) else (
        f"{type(error).__name__}: {error}")
    bad_input = isinstance(error, InputError)
    hint = ("the message names the field: the scenario or option given does not fit this "
            "design" if bad_input else STAGE_HINTS.get(stage.split()[0], ""))
    return StageFailure(scenario, stage, message, hint, bad_input)


@dataclass(frozen=True)
class TerminalRow:
    """A power-loss scenario run with its failed drives' terminals ``terminal`` ("open",
    "short", "diode"): whether it passed every requirement, those it failed, and the
    peak current of each drive [A] (the failed ones' through their own circuit)."""

    scenario: str
    terminal: str
    passed: bool
    failed: tuple[str, ...]
    peak_current: dict[str, float]


def terminal_rows(design: Design, scenario: Scenario, settings: SolverSettings
                  ) -> tuple[TerminalRow, ...]:
    """``scenario`` (with power-loss faults) run with each terminal state of its failed
    drives: which of them the redundancy survives (every requirement passes)."""
    if not any(isinstance(f, PowerLoss) for f in scenario.faults):
        return ()
    rows = []
    for terminal in TERMINALS:
        faults = tuple(replace(f, terminal=terminal) if isinstance(f, PowerLoss) else f
                       for f in scenario.faults)
        run = run_scenario(design, replace(scenario, faults=faults), settings, profiles=False)
        report = report_scenario(run)
        rows.append(TerminalRow(scenario.name, terminal, report.passed,
                                tuple(r.name for r in report.requirements if not r.passed),
                                dict(report.metrics.peak_current)))
    return tuple(rows)


@dataclass(frozen=True)
class CaseStudy:
    """Everything the main job reports; ``failures``: the stages that failed (the others'
    results are all here)."""

    design: Design
    scenarios: list[ScenarioReport]
    margins: MarginReport | None
    controllers: list[ControllerRow]
    brake_failure: ScenarioReport | None
    sensitivity: Sensitivity | None = None
    failures: tuple[StageFailure, ...] = ()
    terminals: tuple[TerminalRow, ...] = ()

    @property
    def passed(self) -> bool:
        """Every requirement of every scenario passes and no stage failed."""
        return all(s.passed for s in self.scenarios) and not self.failures


def _relative(ours: float, paper: float) -> float:
    return (ours - paper) / paper


TIMING_NOTE = ("the paper gives no gains: our settling is that of the command shaping we "
               "chose ({duration:g} s sigmoid), which alone settles in {command:.2f} s, since "
               "the drives track it to {tracking:.2f} deg at worst (speed feedforward removes "
               "the tracking lag); the paper's loop, without feedforward, trails its command")
FAILURE_NOTE = ("a failed drive here resists only by gearhead friction (and, in the brake run, "
                "a holding brake that the slot forces can overcome): the slot drags its cam "
                "along as a strut, so the healthy motors carry little extra (MODEL.md); the "
                "paper's failed cam seems to stop and load the others")


def _failure_note(run: ScenarioRun) -> str:
    """What the failed drives of a run did over its first move, from the run: where the
    rails dragged their cams, what they absorbed (the energy ledger), against what the
    healthy drives drew; and the paper's reading (a failed cam that stops)."""
    result, scenario = run.result, run.scenario
    start, end = scenario.first_command, scenario.forward_end
    window = (result.time >= start) & (result.time <= end)
    dead = _dead(run.design, scenario.all_faults(run.design))
    failed = [d for d in _failed_drives(run) if start < dead[d] < end]
    if not failed:
        return FAILURE_NOTE
    cut = min(dead[d] for d in failed)
    ledger = result.energy(cut, end)
    absorbed = {d: -sum(v for k, v in ledger.part(d).items()
                        if k in ("cam_work",)) for d in failed}
    moves = ", ".join(
        f"{d} dragged to {math.degrees(result.signal('cam_angle', drive=d)[window][-1]):.1f} "
        f"deg, taking {absorbed[d]:+.1f} J from the rails" for d in failed)
    healthy = [d for d in result.drives if d not in failed]
    before, after = window & (result.time < cut), window & (result.time >= cut)
    peaks = {d: (float(np.abs(result.signal("current", drive=d)[before]).max(initial=0.0)),
                 float(np.abs(result.signal("current", drive=d)[after]).max(initial=0.0)))
             for d in healthy}
    loaded = max(healthy, key=lambda d: peaks[d][1] - peaks[d][0]) if healthy else None
    load = ("" if loaded is None or peaks[loaded][1] <= peaks[loaded][0] else
            f"; the healthy drive whose peak current rises most after the cut, {loaded}, "
            f"peaks at {peaks[loaded][1]:.2f} A after it against {peaks[loaded][0]:.2f} A "
            f"before (the move's own phases included)")
    swept = max(float(np.rad2deg(np.ptp(result.signal("cam_angle", drive=d)[
        window & (result.time >= cut)]))) for d in failed)
    how = ("are dragged along by the slots" if swept >= 1.0 else
           f"are held where they were cut (their cams move {swept:.2f} deg at most)")
    return (f"from the cut at {cut:.2f} s the failed drives {how} "
            f"({moves}; brakes {ledger.total('brake'):.1f} J, gearhead friction of all drives "
            f"{ledger.total('gearhead_coulomb'):.1f} J, their circuits' copper "
            f"{sum(ledger.part(d)['copper'] for d in failed):.1f} J) while the healthy "
            f"drives draw {ledger.drawn:.1f} J and return {ledger.returned:.1f} J to the "
            f"supply{load}; the paper's failed cam seems to stop and load the others")


def lateral_fit(design: Design) -> list[tuple[str, float, float]]:
    """Each bearer's cam throw against the rail's own lateral shape through the first
    bearer's throw (the FE rail's static deflection under a lateral force there, no
    self-weight, which does not load the rail laterally): (bearer, cam throw, shape
    throw) [m], on the first rail, the cam throw of its drive there (2 a_y of its crank;
    the bearer's 2 r where no drive acts on that rail)."""
    rail = design.rails[0].name
    on = [b for b in design.bearers if rail in b.rails]
    shape = {name: ratio for name, r, ratio in lateral_shape(design.rails, design.bearers)
             if r == rail}
    fits = []
    for bearer in on:
        drives = [d for d in design.drives if d.bearer == bearer.name and d.rail == rail]
        radius = design.cam_radii(drives[0])[0] if drives else bearer.cam_radius
        fits.append((bearer.name, 2 * radius, 2 * on[0].cam_radius * shape[bearer.name]))
    return fits


def holding_forces(design: Design, throws: dict[tuple[str, str], float]) -> dict[str, float]:
    """The lateral force [N] each bearer must hold for its rails to stay on their own
    lateral shape through their first bearer's throw: on each rail, its first bearer holds
    throw / compliance (the FE rail's lateral static compliance there, no self-weight),
    the others nothing.  ``throws``: each (rail, first bearer)'s lateral displacement [m]."""
    needed = {b.name: 0.0 for b in design.bearers}
    for spec in design.rails:
        on = [b for b in design.bearers if spec.name in b.rails]
        if not on or (spec.name, on[0].name) not in throws:
            continue
        rail = spec.rail.build()
        deflection = rail.static([PointForce(x=on[0].position, lateral=1.0)],
                                 self_weight=False)
        compliance = float(np.interp(on[0].position, rail.positions, deflection.lateral))
        needed[on[0].name] += throws[(spec.name, on[0].name)] / compliance
    return needed


def _current_note(run: ScenarioRun) -> str:
    """Why the peak current differs from the paper's, from the run: the cams' fit to the
    rail's lateral shape and the lateral forces their slots lock in at the end of the
    throw (each bearer's pin forces beyond what it needs to hold the rails on their own
    shape: :func:`holding_forces`)."""
    design, result = run.design, run.result
    window = result.time <= run.scenario.forward_end
    end = int(np.flatnonzero(window)[-1])
    fits = lateral_fit(design)
    pins = {b.name: sum(result.value("pin_force_lateral", end, drive=d.name)
                        for d in design.drives if d.bearer == b.name)
            for b in design.bearers}
    throws = {}
    for spec in design.rails:
        first = next((b for b in design.bearers if spec.name in b.rails), None)
        if first is not None:
            throws[(spec.name, first.name)] = float(
                result.signal("lateral", bearer=first.name, rail=spec.name)[window][-1])
    needed = holding_forces(design, throws)
    worst = max(abs(cam - shape) for _, cam, shape in fits)
    text = (" / ".join(f"{1e3 * cam:.1f}" for _, cam, _ in fits) + " mm of cam throw at "
            + "/".join(name for name, _, _ in fits) + " against "
            + " / ".join(f"{1e3 * shape:.1f}" for _, _, shape in fits)
            + " mm of the rail's own lateral shape through the first throw")
    locked = ", ".join(f"{name} {(pins[name] - needed[name]) / 1e3:+.2f} kN"
                       for name in pins)
    holding = ", ".join(f"{name} {pins[name] / 1e3:+.2f} kN" for name in pins)
    forces = (f"{locked} locked in; pin forces {holding}, of which the rails' own shape "
              f"needs " + ", ".join(f"{name} {needed[name] / 1e3:+.2f} kN" for name in pins))
    if worst > 1e-3:
        return (f"the cams do not fit the rail laterally ({text}), so at the end of the throw "
                f"the slot walls lock in lateral pin forces ({forces}) that the motors carry; "
                f"the paper's lateral coupling is not known")
    return (f"the cams fit the rail laterally ({text}; lateral forces at the end of the "
            f"throw: {forces}); the rest is the drives' and the controller's, which the "
            f"paper does not give")


def _comparisons(scenario: Scenario, metrics: ThrowMetrics, duration: float,
                 run: ScenarioRun | None = None
                 ) -> list[tuple[str, float, float | None, str]]:
    rows = []
    paper = scenario.paper
    if paper.settling is not None:
        settling = max(s.settling_time for s in metrics.step.values())
        note = ""
        if abs(_relative(settling, paper.settling)) > EXPLAIN_ABOVE:
            first = metrics.moves[0] if metrics.moves else None
            note = TIMING_NOTE.format(
                duration=duration,
                command=first.command.settling_time if first else math.nan,
                tracking=math.degrees(max(first.tracking_error.values(), default=math.nan))
                if first else math.nan)
            if scenario.faults:
                note += "; and " + (_failure_note(run) if run is not None else FAILURE_NOTE)
        rows.append(("settling time [s]", settling, paper.settling, note))
    if (paper.peak_current is not None and paper.peak_current_drive is not None
            and paper.peak_current_drive in metrics.peak_current):
        peak = metrics.peak_current[paper.peak_current_drive]
        note = ""
        if abs(_relative(peak, paper.peak_current)) > EXPLAIN_ABOVE:
            note = (FAILURE_NOTE if run is None
                    else _failure_note(run) if scenario.faults else _current_note(run))
        elif not scenario.faults and run is not None:
            note = _current_note(run)          # the lateral forces the motors carry, always
        rows.append((f"peak current {paper.peak_current_drive} [A]", peak,
                     paper.peak_current, note))
    openings = paper_tables()["openings_mm"]
    for bearer, key in (("B2", "bearer2_lift"), ("B3", "bearer3_lift")):
        if bearer in metrics.lift and run is not None and paper_topology(run.design):
            rows.append((f"lift at {bearer} [mm]", 1e3 * metrics.lift[bearer], openings[key],
                         ""))
    return rows


def _outcome(run: ScenarioRun, metrics: ThrowMetrics) -> tuple[bool, str]:
    design = run.design
    first = design.bearers[0]
    throw = metrics.throw[first.name]
    completed = abs(throw - 2 * first.cam_radius) <= 1e-3
    cam = first.mechanism == "cam"              # else a point machine's crank
    if completed:
        return True, (f"the throw completes: {first.name} at {1e3 * throw:.2f} mm "
                      f"({'cam throw' if cam else 'crank stroke'} "
                      f"{2e3 * first.cam_radius:.1f} mm)")
    result = run.result
    time = result.time
    window = time <= run.scenario.forward_end
    stopped = {d: np.rad2deg(result.signal("cam_angle", drive=d)[window][-1])
               for d in result.drives}
    heights = {b.name: result.signal("vertical", bearer=b.name, rail=b.rails[0])[window][-1]
               for b in design.bearers}
    lifts = ", ".join(f"{name} {1e3 * z:.1f} mm" for name, z in heights.items())
    return False, (f"the throw does not complete: {first.name} rests at {1e3 * throw:.2f} mm "
                   f"laterally (needs {2e3 * first.cam_radius:.1f} mm), rails at {lifts} "
                   f"vertically; {'cams' if cam else 'cranks'} at " + ", ".join(f"{d} {a:.1f} deg"
                                                       for d, a in stopped.items()))


def _dead(design: Design, faults) -> dict[str, float]:
    """The drives that lose power in ``faults``, with the time each does [s]."""
    return {d: fault.time for fault in faults if hasattr(fault, "drive_names")
            for d in fault.drive_names(design)}


def _failed_drives(run: ScenarioRun) -> list[str]:
    dead = _dead(run.design, run.scenario.all_faults(run.design))
    return [d for d in run.design.drive_names if d in dead]


#: How a failed drive's circuit is named in the report, by its terminals.
CIRCUIT_WORD = {"open": "open", "short": "shorted", "diode": "diode"}


def _failed_note(run: ScenarioRun) -> str:
    """Where each failed drive's cam ended, what resisted it, and whether its pin is
    left under the hopper (the hopper's width decides)."""
    failed = _failed_drives(run)
    if not failed:
        return ""
    result, design = run.result, run.design
    time = result.time
    window = time <= run.scenario.forward_end
    width = getattr(design.contact, "hopper_width", None)
    cuts = _dead(design, run.scenario.all_faults(design))
    terminal = {d: getattr(f, "terminal", "open") for f in run.scenario.all_faults(design)
                if hasattr(f, "drive_names") for d in f.drive_names(design)}
    parts = []
    for drive in failed:
        angle = result.signal("cam_angle", drive=drive)
        after = window & (time >= cuts[drive])
        moved = np.rad2deg(np.ptp(angle[after])) if after.any() else 0.0
        final = np.rad2deg(angle[window][-1])
        spec = design.drive_spec(drive)
        bearer, rail = spec.bearer, spec.rail
        p = design.drive_parameters(spec)
        pin_y = design.cam_radii(spec)[0] * (1 - np.cos(angle[window][-1]))
        offset = pin_y - result.signal("lateral", bearer=bearer, rail=rail)[window][-1]
        force = result.value("pin_force_vertical", int(np.flatnonzero(window)[-1]),
                             drive=drive)
        low, high = (np.rad2deg(np.min(angle[after])), np.rad2deg(np.max(angle[after]))) \
            if after.any() else (final, final)
        if design.brake and moved < 1.0:
            how = f"held by its brake at {final:.1f} deg"
        elif design.brake:
            how = (f"moved by the slot forces on its pin over [{low:.1f}, {high:.1f}] deg "
                   f"from its cut, ending at {final:.1f} deg: they exceeded the brake's "
                   f"{p.brake_torque * p.gear_ratio:g} N m at the cam")
        else:
            how = (f"moved by the slot forces on its pin over [{low:.1f}, {high:.1f}] deg "
                   f"from its cut, ending at {final:.1f} deg ("
                   + ("friction only" if terminal[drive] == "open" else
                      f"friction and its {CIRCUIT_WORD[terminal[drive]]} circuit: peak "
                      f"{np.abs(result.signal('current', drive=drive)[after]).max():.1f} A")
                   + ")")
        if width is not None:
            under = abs(offset) < 0.5 * width
            how += (f"; its pin is {1e3 * offset:+.0f} mm from the hopper centre, "
                    + (f"under the {1e3 * width:.0f} mm hopper" if under else
                       f"outside the {1e3 * width:.0f} mm hopper")
                    + (f" and carries {force:.0f} N" if force > 1.0 else ""))
        parts.append(f"{drive} {how}")
    p = design.drive_parameters(design.drive_spec(failed[0]))
    terminals = {getattr(f, "terminal", "open") for f in run.scenario.all_faults(design)
                 if hasattr(f, "drive_names")}
    friction = (f"gearhead friction {p.gearhead_coulomb_torque:g} N m Coulomb, "
                f"{p.rotor_damping:.3g} N m s viscous at the motor")
    circuit = {"open": "open terminals (no current)",
               "short": (f"shorted terminals braking the motor by K_T K_b / R = "
                         f"{p.torque_constant * p.back_emf_constant / p.circuit_resistance:.3g}"
                         f" N m s"),
               "diode": "a freewheel diode (braking while it conducts)"}
    resistance = ", ".join(circuit[t] for t in sorted(terminals)) + ", " + (
        f"holding brake {p.brake_torque:g} N m at the motor plus gearhead friction"
        if design.brake else friction)
    return f". Failed drives ({resistance}): " + "; ".join(parts)


#: Phases of a throw by a cam's own angle [deg] (forward; mirrored on the return): the pin
#: moves mostly up below the first, mostly sideways between them, mostly down beyond.
PHASES = (("lift", 0.0, 45.0), ("hop", 45.0, 135.0), ("drop", 135.0, 180.0))


@dataclass(frozen=True)
class PhaseEnergy:
    """One drive's energy over one phase of one move [J]: its net supply, its cam's work on
    its contacts split into the pin's lateral and vertical motion, and the rails' changes
    of gravitational and strain energy over the same window; ``start``, ``end`` [s]."""

    drive: str
    move: str
    phase: str
    start: float
    end: float
    supply: float
    lateral: float
    vertical: float
    gravity: float
    strain: float


def phase_energies(run: ScenarioRun) -> list[PhaseEnergy]:
    """Each drive's :class:`PhaseEnergy` per move and phase (:data:`PHASES`, the phase
    boundaries where its cam angle first passes 45 and 135 deg, 135 and 45 on a return),
    each from the run's energy ledger over that window."""
    from switchtwin.energy import command_windows

    result = run.result
    time = result.time
    rails = [str(r) for r in result.dataset["rail"].to_numpy()]
    rows = []
    for label, start, end in command_windows(run.scenario.commands, float(time[-1])):
        window = (time >= start) & (time <= end)
        for drive in result.drives:
            angle = np.degrees(result.signal("cam_angle", drive=drive)[window])
            if angle.size < 2:
                continue
            forward = angle[-1] >= angle[0]
            bounds = [start]
            for _, low, _ in PHASES[1:]:
                level = low if forward else 180.0 - low
                passed = angle >= level if forward else angle <= level
                bounds.append(float(time[window][np.argmax(passed)]) if passed.any() else end)
            bounds.append(end)
            for (phase, _, _), first, last in zip(PHASES, bounds[:-1], bounds[1:], strict=True):
                if last <= first:
                    continue
                ledger = result.energy(first, last)
                lines = ledger.part(drive)
                rows.append(PhaseEnergy(
                    drive, label, phase, first, last, lines["supply"],
                    lines["cam_work_lateral"], lines["cam_work_vertical"],
                    sum(ledger.part(r)["rail_gravity"] for r in rails),
                    sum(ledger.part(r)["rail_strain"] for r in rails)))
    return rows


def vertical_shape_lifts(design: Design) -> dict[str, float]:
    """The rail's own lift [m] at each bearer of its first rail when its first bearer is
    lifted by that bearer's cam radius with self-weight (one FE static solve: a vertical
    force there plus self-weight, scaled to the lift), what a cam's vertical semi-axis
    must follow for its pin to carry the rail's own share."""
    spec = design.rails[0]
    on = [b for b in design.bearers if spec.name in b.rails]
    rail = spec.rail.build()
    unit = rail.static([PointForce(x=on[0].position, vertical=1.0)], self_weight=False)
    weight = rail.static([], self_weight=True)

    def height(deflection, x: float) -> float:
        return float(np.interp(x, rail.positions, deflection.vertical))

    force = (on[0].cam_radius - height(weight, on[0].position)) / height(unit, on[0].position)
    return {b.name: force * height(unit, b.position) + height(weight, b.position) for b in on}


def generator_note(run: ScenarioRun) -> str:
    """Why a drive returns more energy to the supply than it draws over the run (empty when
    none does), from the run: each drive's net supply and cam work split into lateral and
    vertical; per move and phase the generator's and the others' shares against the rails'
    gravity and strain changes; how often the generator's pin carries no vertical force in
    the hop, its cam angle against the first bearer's drive there, and its vertical
    semi-axis against the rail's own lift with self-weight (:func:`vertical_shape_lifts`)."""
    result, design = run.result, run.design
    whole = result.energy()
    parts = {d: whole.part(d) for d in result.drives}
    generators = [d for d in result.drives if parts[d]["supply"] < 0.0]
    if not generators:
        return ""
    failed = _failed_drives(run)
    drives = [d for d in result.drives if d not in generators and d not in failed]
    rows = phase_energies(run)
    if not any(r.phase == "hop" for r in rows if r.drive == generators[0]):
        return ""
    moves = list(dict.fromkeys(r.move for r in rows))

    def phases_of(drive: str) -> str:
        return "; ".join(
            f"{move}: " + ", ".join(f"{r.phase} {r.lateral:+.1f}/{r.vertical:+.1f}"
                                    for r in rows if r.drive == drive and r.move == move)
            for move in moves)

    totals = ", ".join(f"{d} {parts[d]['supply']:+.1f} J (cam lateral "
                       f"{parts[d]['cam_work_lateral']:+.1f}, vertical "
                       f"{parts[d]['cam_work_vertical']:+.1f})" for d in result.drives)
    lead = max(drives, key=lambda d: parts[d]["cam_work_lateral"]) if drives else None
    shown = [generators[0], *([lead] if lead else [])]
    def all_drives(move: str, phase: str, share: str) -> float:
        """A phase's cam work of every drive, each over its own phase window [J]."""
        return sum(getattr(r, share) for r in rows if r.move == move and r.phase == phase)

    rails = "; ".join(
        f"{move}: " + ", ".join(
            f"{r.phase} {all_drives(move, r.phase, 'lateral'):+.1f}/"
            f"{all_drives(move, r.phase, 'vertical'):+.1f} against {r.gravity:+.1f}/"
            f"{r.strain:+.1f}" for r in rows if r.drive == generators[0] and r.move == move)
        for move in moves)
    text = (f"{', '.join(generators)} return energy to the supply over the run; net supply "
            f"per drive: {totals}. Cam work lateral/vertical [J] by phase of the cam angle "
            f"(lift < 45 deg, hop 45-135, drop > 135; mirrored on the return): "
            + " | ".join(f"{d}: {phases_of(d)}" for d in shown)
            + "; all drives' lateral/vertical cam work against the rails' gravity/strain "
            f"change [J] (over {generators[0]}'s phases): {rails}")
    # Why: the generator's vertical share in the hop, and its cam against the leader's.
    g = generators[0]
    spec = design.drive_spec(g)
    force = result.signal("pin_force_vertical", drive=g)
    angle = np.degrees(result.signal("cam_angle", drive=g))
    hop = np.zeros(result.time.size, dtype=bool)
    for r in rows:
        if r.drive == g and r.phase == "hop":
            hop |= (result.time >= r.start) & (result.time <= r.end)
    unloaded = float(np.mean(force[hop] <= 0.0)) if hop.any() else math.nan
    text += (f". {g}'s pin carries no vertical force for {100 * unloaded:.0f} % of its hops")
    lifts = vertical_shape_lifts(design)
    if spec.bearer in lifts:
        vertical = design.cam_radii(spec)[1]
        short = lifts[spec.bearer] - vertical
        text += (f"; its vertical semi-axis {1e3 * vertical:.1f} mm is {1e3 * abs(short):.2f} "
                 f"mm {'below' if short > 0 else 'above'} the rail's own lift at "
                 f"{spec.bearer} with self-weight ({1e3 * lifts[spec.bearer]:.2f} mm; "
                 + ", ".join(f"{name} {1e3 * z:.2f} mm" for name, z in lifts.items()
                             if name != spec.bearer) + ")")
    if lead is not None:
        other = np.degrees(result.signal("cam_angle", drive=lead))
        halves, pattern = [], True
        for r in rows:
            if r.drive != g or r.phase != "hop":
                continue
            inside = (result.time >= r.start) & (result.time <= r.end)
            sign = 1.0 if angle[inside][-1] >= angle[inside][0] else -1.0
            ahead = []
            for how, part in (("rise", inside & (sign * (angle - 90.0) < 0.0)),
                              ("fall", inside & (sign * (angle - 90.0) >= 0.0))):
                if part.any():
                    mean = float(np.mean(sign * (angle[part] - other[part])))
                    pattern &= (mean > 0.0) if how == "rise" else (mean < 0.0)
                    ahead.append(f"{mean:+.2f} deg while the pins {how}")
            halves.append(f"{r.move}: " + ", ".join(ahead))
        if halves:
            text += (f"; its cam ahead of {lead}'s (the most lateral work) in the hop, "
                     + "; ".join(halves))
            if pattern and unloaded > 0.5:
                text += (f": {lead}'s loaded cam lags while it lifts the rails and leads while "
                         f"their weight drives it down while {g}'s carries no vertical load, so "
                         f"the fitted lateral throws are out of step and the stiff slot walls "
                         f"make the rails drive {g}'s cam (negative lateral work) once it lags")
    return text


def paper_topology(design: Design) -> bool:
    """Whether the design has the source paper's topology (bearers B1-B3 on two rails, two
    drives each), so that the paper's figures compare with it."""
    return ([b.name for b in design.bearers] == ["B1", "B2", "B3"]
            and len(design.rails) == 2 and len(design.drives) == 6)


def live_drives(design: Design, scenario: Scenario, until: float) -> list[str]:
    """The drives with power from the start up to ``until`` [s]: on a powered bearer and
    not cut at or before then."""
    failing = _dead(design, scenario.faults)
    return [d.name for d in design.drives
            if d.bearer in scenario.powered(design) and failing.get(d.name, np.inf) > until]


def operating_point(run: ScenarioRun, angle_deg: float = 90.0
                    ) -> tuple[tuple[str, ...], tuple[str, ...], tuple[float, ...]]:
    """(live drives, dead drives, dead cams' angles [deg]) of a run when its command
    passes ``angle_deg`` on the forward move: the drives that still have power at the end
    of the forward move are live, and each dead cam is where the run had it."""
    design, scenario, result = run.design, run.scenario, run.result
    live = tuple(live_drives(design, scenario, scenario.forward_end))
    dead = tuple(d for d in design.drive_names if d not in live)
    shaping = design.controller(run.controller).command_duration
    command = SigmoidCommand(scenario.commands, shaping)(result.time)
    passing = int(np.argmax(np.abs(command - command[0]) >= np.deg2rad(angle_deg)))
    at = tuple(round(float(np.rad2deg(result.signal("cam_angle", drive=d)[passing])), 1)
               for d in dead)
    return live, dead, at


def scenario_loops(run: ScenarioRun, angle_deg: float = 90.0
                   ) -> LoopSet | SampledLoopSet | None:
    """The live loops of a scenario's run at its operating point (:func:`operating_point`),
    the live cams held at ``angle_deg`` (mid-throw), the dead drives unpowered (open
    circuit, braked if the design has a brake), of the controller the run used,
    continuous or sampled (:func:`~switchtwin.control.sampled_margins.analyse_loops`);
    None if no drive is live."""
    live, dead, at = operating_point(run, angle_deg)
    if not live:
        return None
    return analyse_loops(run.design, live, dead, angle_deg, run.controller,
                         dead_angles_deg=at)


def sampled_requirements(loops: SampledLoopSet) -> list[Requirement]:
    """What a sampled controller must also show (beyond the position loops' margins): its
    whole closed loop stable as sampled (spectral radius < 1), and every inner loop with
    positive gain and phase margins at its own rate (a loop without is unstable as
    sampled; the loops outside it then have no margins)."""
    count = len(loops.drives)
    rows = [Requirement("sampled closed loop stable", "spectral radius < 1",
                        loops.spectral_radius, "", loops.stable, None, "", PHYSICS, None,
                        f"every loop of the {count} live drive{'s' * (count > 1)}, at "
                        f"{loops.sampling.position_rate:g} Hz", high=1.0)]
    for name, level in loops.levels.items():
        if name == "position":
            continue
        rate = f"{level.rate:g} Hz" if level.rate > 0 else "analog"
        for label, key, unit in (("gain", "gain_margin_db", "dB"),
                                 ("phase", "phase_margin_deg", "deg")):
            drive = min(level.single, key=lambda d, key=key: getattr(level.single[d], key))
            value = getattr(level.single[drive], key)
            rows.append(Requirement(f"{name} loop {label} margin as sampled",
                                    f"> 0 {unit} (stable)", value, unit, value > 0.0, None,
                                    "", PHYSICS, None,
                                    f"{drive}, worst of {count}, {rate}, outer loops open",
                                    low=0.0))
    return rows


def rail_shape(design: Design) -> dict[str, float]:
    """Each bearer's lateral position on the design's first rail as a fraction of the
    first bearer's, under a lateral load at the first bearer alone (the design's fitted
    shape, or one FE static solve: :func:`switchtwin.design.lateral_statics`)."""
    shape = design.lateral_shape or _lateral_shape(design.rails, design.bearers)
    rail = design.rails[0].name
    return {bearer: ratio for bearer, on, ratio in shape if on == rail}


@functools.lru_cache(maxsize=16)
def _lateral_shape(rails, bearers) -> tuple[tuple[str, str, float], ...]:
    return lateral_statics(rails, bearers)[0]


def report_scenario(run: ScenarioRun, loops: LoopSet | None = None) -> ScenarioReport:
    """Metrics, requirements and paper comparison of one run; ``loops``: the scenario's
    live loops (:func:`scenario_loops`), whose margins are then judged too.  A
    conventional switch's run is judged by its point machines' verdicts
    (:func:`switchtwin.conventional.move_verdicts`)."""
    scenario, design = run.scenario, run.design
    moves = moves_of(scenario.commands, scenario.duration)
    live = [live_drives(design, scenario, move.window_end) for move in moves]
    shaping = design.controller(run.controller).command_duration
    command = SigmoidCommand(scenario.commands, shaping)(run.result.time)
    metrics = throw_metrics(run.result, moves, live, command)
    if is_conventional(design):
        requirements = move_verdicts(run.result, design, scenario)
        headline = conventional_outcome(run.result, design, scenario)
        return ScenarioReport(run, metrics, requirements, list, all(r.passed for r in
                              requirements), headline, None, headline)
    tables = paper_tables()
    if not paper_topology(design):        # the paper's figures are for its three bearers
        scenario = replace(scenario, paper=PaperFigures())
    paper = {"settling": scenario.paper.settling, "peak_current": scenario.paper.peak_current}
    if scenario.name == "normal" and paper_topology(design):
        table6 = {row[0]: row for row in tables["table6_controllers"]["rows"]}
        paper.update(rise_time=table6["C_final"][1],
                     gain_margin=tables["table6_controllers"]["gain_margin_db_final"],
                     phase_margin=tables["table6_controllers"]["phase_margin_deg_final"])
    openings = tables["openings_mm"]
    if paper_topology(design):
        paper.update(lift_B2=openings["bearer2_lift"], lift_B3=openings["bearer3_lift"],
                     throw=openings["bearer1_throw"])
    requirements = check_requirements(
        metrics, tables["requirements"], {b.name: b.required_clearance for b in design.bearers},
        {b.name: 2 * b.cam_radius for b in design.bearers}, loops, paper,
        rail_shape(design))
    if isinstance(loops, SampledLoopSet):
        after = next((k + 1 for k, r in enumerate(requirements)
                      if r.name == "disk phase margin"), 0)        # after the loops' rows
        requirements = requirements[:after] + sampled_requirements(loops) + requirements[after:]
    completed, headline = _outcome(run, metrics)
    outcome = headline + _failed_note(run)
    return ScenarioReport(run, metrics, requirements,
                          functools.partial(_comparisons, scenario, metrics, shaping, run),
                          completed, outcome, loops, headline)


@limited()
def margin_report(design: Design, sweep: bool = True, drive: str | None = None,
                  angle_deg: float = 90.0) -> MarginReport:
    """Margins of ``drive``'s loop (default: the design's first drive) by linearisation and
    (optionally) by a sweep of three frequencies around each crossover; for a sampled
    default controller, its position loop as sampled, every drive live (no sweep: the
    nonlinear sweep injects into the continuous cascade)."""
    drive = drive or design.drive_names[0]
    if design.controller().digital is not None:
        loops = linearise_sampled_loops(design, tuple(design.drive_names), (), angle_deg)
        level = loops.levels["position"]
        frequencies = level.model.grid()
        index = loops.drives.index(drive)
        response = single_loop(level.model.loop_response(frequencies), index)
        return MarginReport(drive, angle_deg, loops.single[drive], None, [], frequencies,
                            response, loops)
    model = linearise_loop(design, drive, angle_deg)
    frequencies = np.logspace(-2, 4.5, 600)
    response = loop_response(model, frequencies)
    linear = model.margins
    if not sweep:
        return MarginReport(drive, angle_deg, linear, None, [], frequencies, response)
    points = np.concatenate([linear.gain_crossover * np.array([0.8, 1.0, 1.25]),
                             linear.phase_crossover * np.array([0.8, 1.0, 1.25])])
    measured = sweep_response(design, points, drive, angle_deg)
    low = margins_from_response(points[:3], measured[:3])
    high = margins_from_response(points[3:], measured[3:])
    swept = Margins(high.gain_margin_db, high.phase_crossover, low.phase_margin_deg,
                    low.gain_crossover)
    linear_points = loop_response(model, points)
    return MarginReport(drive, angle_deg, linear, swept,
                        list(zip(points.tolist(), measured.tolist(), linear_points.tolist(),
                                 strict=True)), frequencies, response)


def controller_rows(design: Design, settings: SolverSettings) -> list[ControllerRow]:
    """Table 6 / Fig. 8: each of the design's controllers on the forward throw."""
    base = load_scenario("normal")
    forward = replace(base, duration=5.0, commands=base.commands[:1])
    paper = {row[0]: tuple(row[1:]) for row in paper_tables()["table6_controllers"]["rows"]}
    rows = []
    for name in design.controllers:
        if design.controllers[name].digital is not None:
            continue     # a sampled run is a reference-path run, minutes long: not here
        run = run_scenario(design, forward, settings, controller=name)
        step = report_scenario(run).metrics
        drive = design.drive_names[0]
        rows.append(ControllerRow(name, step.step[drive].rise_time, step.step[drive].settling_time,
                                  step.peak_current[drive],
                                  paper.get("C_final" if name == "final" else name)
                                  if paper_topology(design) else None,
                                  run.result.time, run.result.signal("cam_angle", drive=drive),
                                  run.result.signal("current", drive=drive)))
    return rows


@limited()
def run_case_study(design: Design, scenarios: list[Scenario], settings: SolverSettings,
                   sweep: bool = True, controllers: bool = True,
                   brake_variant: bool = True) -> CaseStudy:
    """Run the scenarios and everything the report needs (see the module docstring).

    Each stage of each scenario (its switch's rest state, the simulation, the live loops'
    margins, the requirements), the design's own margins, the brake run and the
    controllers' throws runs on its own: one that fails is kept as a :class:`StageFailure`
    (scenario, stage, message, hint) and the others go on."""
    failures: list[StageFailure] = []

    def stage(scenario: str | None, name: str, work: Callable[[], object]) -> object:
        try:
            return work()
        except Exception as error:       # one stage's failure: recorded, the run goes on
            failures.append(stage_failure(scenario, name, error))
            return None

    # (a conventional switch's point machines run on line: no loops to judge, no
    # controllers to compare, no REPOINT brake or terminal variants)
    conventional = is_conventional(design)
    margins = (None if conventional else
               stage(None, "margins (every drive powered)",
                     lambda: margin_report(design, sweep=sweep)))
    found: dict[tuple, LoopSet | None] = {}

    def loops_of(run: ScenarioRun) -> LoopSet | None:
        # scenarios with the same live drives, brake and controller share one linearisation
        key = (run.design.brake, run.controller, operating_point(run))
        if key not in found:
            found[key] = scenario_loops(run)
        return found[key]

    def scenario_report(scenario: Scenario, label: str) -> ScenarioReport | None:
        system = stage(label, "equilibrium", lambda: _rest_switch(design, scenario))
        if system is None:
            return None
        run = stage(label, "simulation",
                    lambda: run_scenario(design, scenario, settings, system=system))
        if run is None:
            return None
        loops = None if conventional else stage(label, "margins", lambda: loops_of(run))
        return stage(label, "requirements", lambda: report_scenario(run, loops))

    reports = [r for r in (scenario_report(s, s.name) for s in scenarios) if r is not None]
    brake = None
    failing = [s for s in scenarios if s.faults]
    if conventional:
        controllers, brake_variant = False, False
    if brake_variant and failing and not design.brake:
        brake = scenario_report(replace(failing[0], brake=True), f"{failing[0].name} (brake)")
    rows = (stage(None, "controllers", lambda: controller_rows(design, settings)) or []
            if controllers else [])
    terminals = (stage(failing[0].name, "terminal states",
                       lambda: terminal_rows(design, failing[0], settings)) or ()
                 if failing and brake_variant else ())
    return CaseStudy(design, reports, margins, rows, brake, failures=tuple(failures),
                     terminals=terminals)


def _rest_switch(design: Design, scenario: Scenario):
    """The switch a scenario runs, with its rest state found (kept in it for the run)."""
    from switchtwin.scenarios import scenario_system

    system = scenario_system(design, scenario)
    system.equilibrium()
    return system


# -- sensitivity of the verdicts to the design file's assumed values ------------------------
#: The assumed values the sensitivity table scales: (label, dotted names scaled together,
#: what bounds them).  Names are the design file's (switchtwin.sweep.names); of a group,
#: the names the design file has are scaled (the rail damping's depend on its model).
ASSUMED_VALUES: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("contact stiffness", ("contact.stiffness_vertical_N_per_mm",
                           "contact.stiffness_lateral_N_per_mm"), ""),
    ("contact damping", ("contact.damping_vertical_N_s_per_mm",
                         "contact.damping_lateral_N_s_per_mm"), ""),
    ("deck stiffness", ("deck.stiffness_N_per_mm",), ""),
    ("slot half width", ("contact.slot_half_width_mm",),
     "at most half the hopper width"),
    ("hopper width", ("contact.hopper_width_mm",), "at least twice the slot half width"),
    ("rail damping ratio", ("rail.damping.ratio", "rail.damping.ratios",
                            "rail.damping.ratio_first_lateral",
                            "rail.damping.ratio_first_vertical"), "a ratio in [0, 1)"),
    ("gearhead Coulomb friction", ("drive.gearhead_coulomb_torque_Nm",), ""),
    ("cam clearance", ("cam.clearance_mm",), "smaller than every cam radius"),
)
#: The factors each assumed value is scaled by.
SENSITIVITY_FACTORS = (0.1, 10.0)


@dataclass(frozen=True)
class SensitivityRow:
    """One assumed value scaled by ``factor`` on one scenario: the values set, whether the
    run completed ("ok") or failed (its ``error``), and the verdicts that differ from the
    unscaled design's (requirement name -> passed now; a failed run flips everything)."""

    label: str
    factor: float
    values: dict[str, float | list[float]]
    bound: str
    scenario: str
    status: str
    error: str | None
    flipped: dict[str, bool]
    passed: bool


@dataclass(frozen=True)
class Sensitivity:
    """The sensitivity table and what it cost [s]."""

    rows: list[SensitivityRow]
    wall_s: float
    runs: int


def requirement_name(requirement: Requirement) -> str:
    """A requirement's name without the drive it names (stable across designs)."""
    name = requirement.name
    return name.split(" (")[0] if name.endswith(")") and " (" in name else name


# -- the summary: the worst margin to each limit, the headline figures --------------------
def limit_name(requirement: Requirement) -> str:
    """The limit a requirement judges, the same for every move: its name without the
    move's prefix ("return: ") and the drive or detail in brackets."""
    name = requirement_name(requirement)
    prefix = f"{requirement.move}: "
    return name[len(prefix):] if requirement.move and name.startswith(prefix) else name


@dataclass(frozen=True)
class LimitMargin:
    """The worst of a scenario's rows that judge one limit (:func:`limit_name`), over
    every move: its margin (:attr:`Requirement.margin`: how far the measured value is
    inside the limit, in ``unit``; negative outside), the row's value and limit text,
    the move and drive it is of, and whether every row of the limit passes."""

    name: str
    limit: str
    unit: str
    value: float
    margin: float | None
    passed: bool
    move: str
    where: str
    rows: int


def worst_margins(requirements: list[Requirement]) -> list[LimitMargin]:
    """One :class:`LimitMargin` per limit, in the order the requirements first judge it:
    the row with the least margin (a failed row before any that passes)."""
    groups: dict[str, list[Requirement]] = {}
    for requirement in requirements:
        groups.setdefault(limit_name(requirement), []).append(requirement)
    out = []
    for name, rows in groups.items():
        worst = min(rows, key=lambda r: (r.passed, math.inf if r.margin is None
                                         else r.margin))
        out.append(LimitMargin(name, worst.limit, worst.unit, worst.value, worst.margin,
                               all(r.passed for r in rows), worst.move, worst.where,
                               len(rows)))
    return out


@dataclass(frozen=True)
class MoveFigures:
    """One move's figures: the slowest live drive's settling time from the command and
    10-90 % rise time [s] (with those drives), the first bearer's lateral position at
    the move's end [m]; a conventional switch's: its throw time from the command to
    detection in ``settling`` (NaN: not detected), no rise time."""

    move: str
    command_time: float
    settling: float
    settling_drive: str
    rise: float
    rise_drive: str
    position: float


@dataclass(frozen=True)
class Headline:
    """The figures an engineer quotes of one scenario's run: each move's times, every
    drive's peak current [A], the live loops' worst single-loop margins and their disk
    margins (None without live loops), and the energy drawn from the supply [J] (NaN
    where the run has no ledger)."""

    moves: tuple[MoveFigures, ...]
    first_bearer: str
    peak_current: dict[str, float]
    gain_margin: tuple[float, str] | None
    phase_margin: tuple[float, str] | None
    disk: tuple[float, float] | None
    drawn: float


def headline(report: ScenarioReport) -> Headline:
    """A scenario's :class:`Headline`, from its metrics, loops and energy ledger."""
    metrics, design = report.metrics, report.run.design
    first = design.bearers[0].name
    moves = []
    conventional = is_conventional(design)
    for move in metrics.moves:
        if conventional:        # a point machine's move: its throw time to detection
            times = [r.value for r in report.requirements
                     if r.name == "throw time" and r.move == move.move.name]
            where = next((r.where for r in report.requirements if r.move == move.move.name),
                         "")
            moves.append(MoveFigures(move.move.name, move.move.command_time,
                                     min(times) if times else math.nan, where, math.nan,
                                     where, move.position[first]))
            continue
        if not move.step:
            continue
        settle = max(move.step, key=lambda d: move.step[d].settling_time)
        rise = max(move.step, key=lambda d: move.step[d].rise_time)
        moves.append(MoveFigures(move.move.name, move.move.command_time,
                                 move.step[settle].settling_time, settle,
                                 move.step[rise].rise_time, rise, move.position[first]))
    gain = phase = disk = None
    loops = report.loops
    if loops is not None and loops.single:
        g = min(loops.single, key=lambda d: loops.single[d].gain_margin_db)
        p = min(loops.single, key=lambda d: loops.single[d].phase_margin_deg)
        gain = (loops.single[g].gain_margin_db, g)
        phase = (loops.single[p].phase_margin_deg, p)
        disk = (loops.disk.gain_margin_db, loops.disk.phase_margin_deg)
    try:
        drawn = report.run.result.energy().drawn
    except InputError:                     # a result read from a file has no ledger
        drawn = math.nan
    return Headline(tuple(moves), first, dict(metrics.peak_current), gain, phase, disk, drawn)


def motor_constants(design: Design) -> list[tuple[float, float, tuple[str, ...]]]:
    """The design's motor constants, each pair with the drives that have it: (K_T [N m/A],
    K_b [V s/rad], drives), in the drives' order."""
    groups: dict[tuple[float, float], list[str]] = {}
    for spec in design.drives:
        p = design.drive_parameters(spec)
        groups.setdefault((p.torque_constant, p.back_emf_constant), []).append(spec.name)
    return [(kt, kb, tuple(names)) for (kt, kb), names in groups.items()]


@limited()
def assumed_sensitivity(design_name: str, scenario_names: list[str],
                        settings: SolverSettings | None = None,
                        factors: tuple[float, ...] = SENSITIVITY_FACTORS,
                        values: tuple[tuple[str, tuple[str, ...], str], ...] = ASSUMED_VALUES
                        ) -> Sensitivity:
    """Each assumed value of the design file ``design_name`` (bundled name or path) at
    each factor, on each scenario (bundled names or scenario files): which verdicts flip
    against the unscaled design.

    The points run through the sweep engine's evaluation (serially, here, into a
    temporary store: rows of an earlier code are never reused); margins are judged too,
    at each scenario's operating point (its live loops, the dead cams where the unscaled
    run had them).  A point whose design the validator refuses, or whose run fails, is
    reported with its message and counts as flipping every verdict."""
    import tempfile
    import time

    from switchtwin.design import parse_design
    from switchtwin.metrics import margin_requirements
    from switchtwin.scenarios import parse_scenario
    from switchtwin.sweep.engine import plan, run_tasks
    from switchtwin.sweep.names import get_value, resolve, with_values
    from switchtwin.sweep.spec import Point, ScenarioData, read_design_data, read_scenario_data

    start = time.perf_counter()
    data, source = read_design_data(design_name)
    read = [read_scenario_data(name) for name in scenario_names]
    scenarios = [parse_scenario(document, where) for document, where in read]
    documents = tuple(ScenarioData(s.name, document, where)
                      for s, (document, where) in zip(scenarios, read, strict=True))
    points = [Point(0, {}, data, source, documents)]
    meta = []
    def present(name: str) -> bool:
        try:
            resolve(data, name)
        except InputError:
            return False
        return True

    def times(value, factor: float):
        return ([factor * float(v) for v in value] if isinstance(value, list)
                else factor * float(value))

    for label, group, bound in values:
        names = [name for name in group if present(name)]
        paths = [resolve(data, name) for name in names]
        for factor in factors:
            scaled = {name: times(get_value(data, path), factor)
                      for name, path in zip(names, paths, strict=True)}
            edits = [(path, scaled[name]) for name, path in zip(names, paths, strict=True)]
            points.append(Point(len(points), {f"value.{k}": v for k, v in scaled.items()},
                                with_values(data, edits), source, documents))
            meta.append((label, factor, scaled, bound))
    rows_of: dict[int, dict[str, dict]] = {}
    with tempfile.TemporaryDirectory(prefix="switchtwin-sensitivity-") as folder:
        tasks, total, done, _ = plan(points, folder, ("*",), False, settings)

        def take(rows: list[dict]) -> None:
            for row in rows:
                rows_of.setdefault(int(row["point"]), {})[row["scenario"]] = row

        run_tasks(tasks, folder, total, done, workers=0, progress=False, on_rows=take)
    base_design = parse_design(data, source)
    base_runs = {s.name: run_scenario(base_design, s, settings, profiles=False)
                 for s in scenarios}
    base_points = {name: operating_point(run) for name, run in base_runs.items()}
    requirements = paper_tables()["requirements"]

    def margin_verdicts(design: Design, scenario: Scenario) -> dict[str, bool]:
        live, dead, at = base_points[scenario.name]
        if not live:
            return {}
        loops = analyse_loops(design, live, dead, 90.0, base_runs[scenario.name].controller,
                              dead_angles_deg=at)
        return {requirement_name(r): r.passed
                for r in margin_requirements(loops, requirements, {})}

    def verdicts_of(index: int, design: Design | None, scenario: Scenario
                    ) -> tuple[str, str | None, dict[str, bool]]:
        row = rows_of.get(index, {}).get(scenario.name)
        if row is None or row["status"] != "ok" or design is None:
            return "failed", (None if row is None else row["error"]), {}
        verdicts = {key[3:]: bool(value) for key, value in row.items()
                    if key.startswith("ok_") and value is not None and value == value}
        try:
            verdicts.update(margin_verdicts(design, scenario))
        except Exception as error:          # a linearisation that fails is a flip too
            return "failed", f"margins: {type(error).__name__}: {error}", {}
        return "ok", None, verdicts

    from switchtwin.sweep.evaluate import requirement_key

    base = {s.name: verdicts_of(0, base_design, s)[2] for s in scenarios}
    names = {s.name: {requirement_key(r.name): requirement_name(r) for r in
                      report_scenario(base_runs[s.name]).requirements} for s in scenarios}
    for s in scenarios:
        names[s.name].update({k: k for k in base[s.name] if k not in names[s.name]})
    rows = []
    for index, (label, factor, scaled, bound) in enumerate(meta, start=1):
        try:
            design = parse_design(points[index].design, source)
        except Exception:
            design = None
        for scenario in scenarios:
            status, error, verdicts = verdicts_of(index, design, scenario)
            reference = base[scenario.name]
            if status == "ok":
                flipped = {names[scenario.name].get(k, k): v for k, v in verdicts.items()
                           if k in reference and reference[k] != v}
            else:
                flipped = {names[scenario.name].get(k, k): False for k in reference}
            rows.append(SensitivityRow(label, factor, scaled, bound, scenario.name, status,
                                       error, flipped,
                                       status == "ok" and all(verdicts.values())))
    return Sensitivity(rows, time.perf_counter() - start, len(points) * len(scenarios))

