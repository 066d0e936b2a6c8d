"""Scenarios: what happens in a run (commands, faults, duration), as data.

A scenario file (TOML) holds:

    name, description, duration_s, powered_bearers = ["B1", ...] or "all"
    controller = "final"            (optional: a [control.NAME] of the design)
    brake = true | false            (optional: override the design's brake)
    [[commands]]  time_s, angle_deg           cam-angle steps, shaped by the controller
    [[faults]]    kind = "power_loss", drives = [...] or bearer = "B1", time_s,
                  terminal = "open" | "short" | "diode"  (optional, default "open")
                  kind = "cam_jam" | "sensor_freeze", drive, time_s
                  kind = "drift", drive, parameter = "resistance" | "torque_constant",
                                  time_s, factor, duration_s
    [paper]       settling_s, peak_current_A, peak_current_drive   (optional)

Bearers not in ``powered_bearers`` have no power from t = 0 ("all": every bearer of
the design it runs on).  Scenarios
describe; they do not integrate (see :func:`run_scenario`).
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from switchtwin.control.cascade import CascadedPI, SampledCascade
from switchtwin.control.command import SigmoidCommand
from switchtwin.control.sampled_switch import SampledSwitch
from switchtwin.design import Design, obstructed
from switchtwin.errors import InputError
from switchtwin.faults import CamJam, Fault, ParameterDrift, PowerLoss, SensorFreeze
from switchtwin.parts.drive import TERMINALS
from switchtwin.results import Result
from switchtwin.simulate import SolverSettings, simulate
from switchtwin.system import SwitchSystem
from switchtwin.tables import Table, read_toml, read_with
from switchtwin.threads import limited

BUNDLED = ("normal", "single-bearer", "bearer1-fails")
#: The bundled scenarios of a conventional switch moved by a point machine (its bearers
#: all drive rods): a throw there and back, and the same with a gauge in the gap.
CONVENTIONAL = ("throw", "gauge-1.5mm", "gauge-3.5mm", "gauge-5mm")
#: Every bundled scenario's file, by name.
BUNDLED_FILES = {name: f"{name}.toml" for name in (*BUNDLED, *CONVENTIONAL)}
FAULT_KINDS = ("power_loss", "cam_jam", "sensor_freeze", "drift")
#: The keys of each kind of fault.
FAULT_KEYS = {"power_loss": ("kind", "time_s", "terminal", "bearer", "drives"),
              "cam_jam": ("kind", "time_s", "drive"),
              "sensor_freeze": ("kind", "time_s", "drive"),
              "drift": ("kind", "time_s", "drive", "parameter", "factor", "duration_s")}
#: The keys of each table of a scenario file (switchtwin.tables.reading).
SCENARIO_KEYS = {
    "": ("name", "description", "duration_s", "powered_bearers", "controller", "brake",
         "commands", "faults", "paper", "obstructions", "expect"),
    "obstructions[]": ("contact", "thickness_mm"),
    "expect": ("locked", "detected"),
    "commands[]": ("time_s", "angle_deg"),
    "faults[]": tuple(dict.fromkeys(key for keys in FAULT_KEYS.values() for key in keys)),
    "paper": ("settling_s", "peak_current_A", "peak_current_drive"),
}
MAX_DURATION = 3600.0


@dataclass(frozen=True)
class PaperFigures:
    """The source paper's figures for a scenario (None where it gives none)."""

    settling: float | None = None
    peak_current: float | None = None
    peak_current_drive: str | None = None


@dataclass(frozen=True)
class Scenario:
    """A named run: duration [s], command steps (time [s], angle [rad]), faults."""

    name: str
    description: str
    duration: float
    commands: tuple[tuple[float, float], ...]
    powered_bearers: tuple[str, ...]
    faults: tuple[Fault, ...]
    controller: str | None = None
    brake: bool | None = None
    paper: PaperFigures = PaperFigures()
    #: Obstructions (a gauge, a stone) put in the gap at stock-rail contacts for the run:
    #: (contact name, thickness [m]).
    obstructions: tuple[tuple[str, float], ...] = ()
    #: What a standard's gauge test expects of the first move where it differs from a
    #: normal throw (``[expect]``: "locked", "detected"), as (key, value) pairs.
    expected: tuple[tuple[str, bool], ...] = ()

    @property
    def expect(self) -> dict[str, bool]:
        """The first move's expectations (:attr:`expected`) by name."""
        return dict(self.expected)

    def powered(self, design: Design) -> tuple[str, ...]:
        """The bearers of ``design`` that have power from t = 0."""
        names = [b.name for b in design.bearers]
        if self.powered_bearers == ("all",):
            return tuple(names)
        for bearer in self.powered_bearers:
            if bearer not in names:
                raise InputError("scenario.powered_bearers", bearer, f"names from {names}")
        return self.powered_bearers

    def all_faults(self, design: Design) -> list[Fault]:
        """The scenario's faults, with unpowered bearers as power losses at t = 0."""
        powered = self.powered(design)
        dead = tuple(d.name for d in design.drives if d.bearer not in powered)
        return ([PowerLoss(dead, 0.0)] if dead else []) + list(self.faults)

    @property
    def first_command(self) -> float:
        return self.commands[0][0]

    @property
    def forward_end(self) -> float:
        """End of the first move's window: the next command, or the end of the run [s]."""
        return self.commands[1][0] if len(self.commands) > 1 else self.duration


def _fault(table: Table) -> Fault:
    kind = table.choice("kind", FAULT_KINDS)
    table.expect(FAULT_KEYS[kind], f'kind = "{kind}"')
    moment = table.nonnegative("time_s", "s")
    if kind == "power_loss":
        terminal = (table.choice("terminal", tuple(TERMINALS)) if "terminal" in table.data
                    else "open")
        if "bearer" in table.data:
            bearer = table.take("bearer")
            table.finish()
            return PowerLoss((), moment, bearer=bearer, terminal=terminal)
        drives = table.take("drives")
        if not isinstance(drives, list) or not drives:
            raise InputError(table.field("drives"), drives, "a non-empty list of drives")
        table.finish()
        return PowerLoss(tuple(drives), moment, terminal=terminal)
    drive = table.take("drive")
    if kind == "drift":
        parameter = table.choice("parameter", ("resistance", "torque_constant"))
        factor = table.positive("factor", "")
        duration = table.nonnegative("duration_s", "s")
        table.finish()
        return ParameterDrift(drive, parameter, moment, factor, duration)
    table.finish()
    return CamJam(drive, moment) if kind == "cam_jam" else SensorFreeze(drive, moment)


@read_with(SCENARIO_KEYS)
def parse_scenario(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a parsed TOML document."""
    top = Table(data, "")
    name = top.take("name")
    description = top.take("description")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str) or not value.strip():
            raise InputError(key, value, "a non-empty string")
    duration = top.positive("duration_s", "s")
    if duration > MAX_DURATION:
        raise InputError("duration_s", duration, f"<= {MAX_DURATION:g} s")
    powered = top.take("powered_bearers")
    if powered == "all":
        powered = ["all"]
    if not isinstance(powered, list) or not all(isinstance(b, str) for b in powered):
        raise InputError("powered_bearers", powered, 'a list of bearer names, or "all"')
    entries = top.take("commands")
    if not isinstance(entries, list) or not entries:
        raise InputError("commands", entries, "a non-empty list of [[commands]] tables")
    commands = []
    for index, entry in enumerate(entries):
        table = Table(entry, f"commands[{index}]")
        moment = table.nonnegative("time_s", "s")
        angle = table.number("angle_deg")
        table.finish()
        if moment >= duration:
            raise InputError(table.field("time_s"), moment, f"< duration_s = {duration:g} s")
        if commands and moment <= commands[-1][0]:
            raise InputError(table.field("time_s"), moment,
                             f"later than commands[{index - 1}] ({commands[-1][0]:g} s)")
        commands.append((moment, math.radians(angle)))
    faults = []
    for index, entry in enumerate(top.data.get("faults", [])):
        faults.append(_fault(Table(entry, f"faults[{index}]")))
        if faults[-1].time > duration:
            raise InputError(f"faults[{index}].time_s", faults[-1].time,
                             f"<= duration_s = {duration:g} s")
    top.used.add("faults")
    controller = top.take("controller") if "controller" in top.data else None
    brake = top.boolean("brake") if "brake" in top.data else None
    paper = PaperFigures()
    if "paper" in top.data:
        table = top.table("paper")
        values = {key: table.positive(key, unit) for key, unit in
                  (("settling_s", "s"), ("peak_current_A", "A")) if key in table.data}
        drive = table.take("peak_current_drive") if "peak_current_drive" in table.data else None
        table.finish()
        paper = PaperFigures(values.get("settling_s"), values.get("peak_current_A"), drive)
    obstructions = []
    for index, entry in enumerate(top.take("obstructions") if "obstructions" in top.data
                                  else []):
        table = Table(entry, f"obstructions[{index}]")
        contact = table.take("contact")
        if not isinstance(contact, str):
            raise InputError(table.field("contact"), contact, "a stock-rail contact's name")
        obstructions.append((contact, table.positive("thickness_mm", "mm") * 1e-3))
        table.finish()
    expected = ()
    if "expect" in top.data:
        table = top.table("expect")
        expected = tuple((key, table.boolean(key)) for key in ("locked", "detected")
                         if key in table.data)
        table.finish()
    top.finish()
    return Scenario(name, description, duration, tuple(commands), tuple(powered),
                    tuple(faults), controller, brake, paper, tuple(obstructions), expected)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A bundled scenario by name ("normal", ...) or a scenario file by path."""
    data, source = read_toml(name_or_path, "switchtwin.scenarios_data",
                             BUNDLED_FILES, "scenario")
    try:
        return parse_scenario(data, source)
    except InputError as error:
        raise error.at(f"{source}: ") from None


def build_controller(design: Design, scenario: Scenario, controller: str | None = None
                     ) -> CascadedPI | SampledCascade:
    """The scenario's cascaded controller from the design's gains: continuous, or sampled
    as the design says (:attr:`~switchtwin.design.ControllerDesign.digital`)."""
    chosen = design.controller(controller or scenario.controller)
    command = SigmoidCommand(scenario.commands, chosen.command_duration)
    cascade = CascadedPI(chosen.gains, command, len(design.drives),
                         design.drive.supply_voltage)
    if chosen.digital is not None:
        return SampledCascade(cascade, sampling=chosen.digital)
    return cascade


@dataclass(frozen=True)
class ScenarioRun:
    """A scenario, the design it ran on (after the scenario's overrides), its result."""

    scenario: Scenario
    design: Design
    controller: str
    result: Result


def scenario_design(design: Design, scenario: Scenario) -> Design:
    """The design a scenario runs on (with the scenario's brake override and its
    obstructions in the gaps of the stock-rail contacts it names)."""
    if scenario.brake is not None:
        design = replace(design, brake=scenario.brake)
    if scenario.obstructions:
        sites = list(design.stock_rail_contacts)
        names = [site.name for site in sites]
        for index, (contact, thickness) in enumerate(scenario.obstructions):
            field = f"scenario.obstructions[{index}]"
            if contact not in names:
                raise InputError(f"{field}.contact", contact,
                                 f"a stock-rail contact of the design, one of {names}")
            k = names.index(contact)
            sites[k] = obstructed(sites[k], thickness, (f"{field}.contact", contact),
                                  (f"{field}.thickness_mm", thickness * 1e3))
        design = replace(design, stock_rail_contacts=tuple(sites))
    return design


def scenario_system(design: Design, scenario: Scenario, controller: str | None = None
                    ) -> SwitchSystem:
    """The switch a scenario runs: its design with the scenario's controller."""
    design = scenario_design(design, scenario)
    name = controller or scenario.controller or design.default_controller
    law = build_controller(design, scenario, name)
    if isinstance(law, SampledCascade):           # its Jacobian: analytic but where it acts
        return SampledSwitch(design, law)
    return SwitchSystem(design, law)


#: Switches built by :func:`run_scenario`, per thread (a switch's work arrays are not
#: shared between threads): (design, scenario, controller) -> switch, the last few (each
#: keeps its design alive; a design is frozen, but its ``controllers`` table is a dict:
#: a design changed in place is a new design only if it is a new object).
_BUILT = threading.local()
_BUILT_KEPT = 4


def _built_system(design: Design, scenario: Scenario, controller: str | None
                  ) -> SwitchSystem:
    """The switch of an earlier call with these very design and scenario objects (frozen,
    so the same switch; its rest state and packed fast path kept), else a new one."""
    kept = getattr(_BUILT, "systems", None)
    if kept is None:
        kept = _BUILT.systems = OrderedDict()
    key = (id(design), id(scenario), controller)
    entry = kept.get(key)
    if entry is not None and entry[0]() is design and entry[1]() is scenario:
        kept.move_to_end(key)
        return entry[2]
    system = scenario_system(design, scenario, controller)
    kept[key] = (weakref.ref(design), weakref.ref(scenario), system)
    while len(kept) > _BUILT_KEPT:
        kept.popitem(last=False)
    return system


@limited()
def run_scenario(design: Design, scenario: Scenario, settings: SolverSettings | None = None,
                 controller: str | None = None, profile_times: tuple[float, ...] = (),
                 system: SwitchSystem | None = None, profiles: bool = True) -> ScenarioRun:
    """Run ``scenario`` on ``design`` from static equilibrium.

    ``profile_times`` [s]: when to keep rail deflection profiles (default: 7 across the
    run; none with ``profiles=False``).  ``system`` may pass the :func:`scenario_system`
    of an earlier run of the same design, controller and commands (a batch does), so it
    is not rebuilt; without it, a call with the same design and scenario objects as one
    of the last few calls in this thread reuses that call's switch."""
    system = system or _built_system(design, scenario, controller)
    design = scenario_design(design, scenario)
    name = controller or scenario.controller or design.default_controller
    law = system.controller
    times = (profile_times or tuple(np.linspace(0.0, scenario.duration, 7))) if profiles else ()
    result = simulate(design, law, scenario.duration, faults=scenario.all_faults(design),
                      profile_times=times, settings=settings or SolverSettings(),
                      system=system)
    result.attrs.update(scenario=scenario.name, controller=name)
    return ScenarioRun(scenario, design, name, result)
