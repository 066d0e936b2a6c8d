"""The FMU's slave: a :class:`switchtwin.stepper.Stepper` behind FMI 2.0 co-simulation.

pythonfmu copies this file into the FMU (``resources/switchtwin_slave.py``) with two
resources beside it: ``design.toml`` (the design's text) and ``switchtwin_fmu.json``
(the input kind and the parameter table).  The host's tool loads the FMU's binary,
which runs this class in the host's Python; that Python must have switchtwin.

Inputs are sampled at each communication point t and held over [t, t + h], except the
cam-angle commands: each is continued over the step at the slope of its last two
samples (a first-order hold), so the twin's command ramp and speed feedforward see the
command's rate, as in ``run_scenario``.  Parameters (user units, as in the design file)
are applied when initialisation ends, by re-parsing the design with the changed values.
"""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from xml.etree.ElementTree import SubElement

from pythonfmu import (  # pythonfmu itself travels in the FMU (resources/pythonfmu)
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Real,
)
from pythonfmu.enums import Fmi2Status

try:          # the host's Python must have switchtwin: say so, not just "failed to load"
    import numpy as np

    from switchtwin.design import parse_design
    from switchtwin.errors import InputError, SwitchtwinError
    from switchtwin.stepper import Stepper
    from switchtwin.threads import Held
except ModuleNotFoundError as missing:
    raise ModuleNotFoundError(
        f"this FMU runs switchtwin in the Python that loads it ({sys.executable}, Python "
        f"{sys.version.split()[0]}), where {(missing.name or '').split('.')[0]} is not "
        f"installed: install "
        f"switchtwin there (pip install 'switchtwin[fmu]')", name=missing.name) from missing

#: FMI unit definitions: name -> (SI base-unit exponents, factor to SI).
UNITS = {
    "rad": ({"rad": 1}, 1.0), "rad/s": ({"rad": 1, "s": -1}, 1.0),
    "A": ({"A": 1}, 1.0), "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0), "m": ({"m": 1}, 1.0),
    "mm": ({"m": 1}, 1e-3), "N/mm": ({"kg": 1, "s": -2}, 1e3),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0),
    "N.m/A": ({"kg": 1, "m": 2, "s": -2, "A": -1}, 1.0), "1": ({}, 1.0),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
}

#: Per-drive outputs: (key in Stepper.outputs, unit, description).
DRIVE_OUTPUTS = (
    ("cam_angle", "rad", "cam angle"),
    ("cam_speed", "rad/s", "cam speed"),
    ("current", "A", "motor current (0 when the drive has no power)"),
    ("pin_force_lateral", "N", "lateral force of the cam pin on the rail"),
    ("pin_force_vertical", "N", "vertical force of the cam pin on the rail"),
)


def _xml_units(root, units: set[str]) -> None:
    """Insert <UnitDefinitions> for ``units`` where FMI 2.0 puts it (after CoSimulation)."""
    from xml.etree.ElementTree import Element

    definitions = Element("UnitDefinitions")
    for name in sorted(units):
        exponents, factor = UNITS[name]
        unit = SubElement(definitions, "Unit", name=name)
        base = SubElement(unit, "BaseUnit", {key: str(value) for key, value in exponents.items()})
        if factor != 1.0:
            base.set("factor", f"{factor:.16g}")
    children = list(root)
    root.insert(children.index(root.find("CoSimulation")) + 1, definitions)


class Switchtwin(Fmi2Slave):
    """The switch twin: FE rails, drives and (``commands``) the cascade."""

    author = "switchtwin"
    description = ("switchtwin: railway switch twin (3D Timoshenko FE rails, DC motor + "
                   "gearhead + cam drives, cascaded PI control)")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        # BLAS / OpenMP pools limited from initialisation to terminate() (switchtwin.threads):
        # per step, taking and giving back the limit would cost a tenth of a 1-ms step.  Not
        # from here: pythonfmu's builder makes an instance only to write the XML.
        self._threads = Held()
        resources = Path(self.resources)
        config = json.loads((resources / "switchtwin_fmu.json").read_text(encoding="utf-8"))
        experiment = config.get("default_experiment")
        if experiment is not None:          # the modelDescription's <DefaultExperiment>
            self.default_experiment = DefaultExperiment(
                start_time=experiment["start_s"], stop_time=experiment["stop_s"],
                step_size=experiment["step_s"])
        self._design_text = (resources / "design.toml").read_text(encoding="utf-8")
        self._inputs = config["inputs"]
        self._parameters = config["parameters"]
        design = parse_design(tomllib.loads(self._design_text), "FMU resources/design.toml")
        self._design = design
        drives = design.drive_names
        self._drives = drives
        self._units: dict[int, str] = {}
        self._stepper: Stepper | None = None
        self._built_for: tuple | None = None
        self._values: dict | None = None
        self._complete: bool | None = None
        self._start = 0.0
        self._last_command: np.ndarray | None = None
        self._last_step = 0.0
        self._initialised = False

        # inputs
        self.command = np.zeros(len(drives))
        self.voltage = np.zeros(len(drives))
        self.enable = np.ones(len(drives), dtype=bool)
        for index, name in enumerate(drives):
            if self._inputs == "commands":
                self._real(f"{name}.command", "rad", f"{name}: cam-angle command", index,
                           self.command, Fmi2Causality.input)
            else:
                self._real(f"{name}.voltage", "V", f"{name}: motor voltage (limited to the "
                           "supply)", index, self.voltage, Fmi2Causality.input)
            self.register_variable(Boolean(
                f"{name}.enable", causality=Fmi2Causality.input,
                variability=Fmi2Variability.discrete,
                description=f"{name}: power on (false: the motor is an open circuit)",
                getter=lambda i=index: bool(self.enable[i]),
                setter=lambda value, i=index: self.enable.__setitem__(i, bool(value))),
                nested=False)

        # parameters (user units, as in the design file)
        self.parameter_values = {p["name"]: float(p["value"]) for p in self._parameters}
        for spec in self._parameters:
            variable = Real(spec["name"], causality=Fmi2Causality.parameter,
                            variability=Fmi2Variability.fixed, description=spec["description"],
                            getter=lambda key=spec["name"]: self.parameter_values[key],
                            setter=lambda value, key=spec["name"]: self._set_parameter(key,
                                                                                       value))
            self.register_variable(variable, nested=False)
            self._units[variable.value_reference] = spec["unit"]

        # outputs
        for index, name in enumerate(drives):
            for key, unit, text in DRIVE_OUTPUTS:
                self._output(f"{name}.{key}", unit, f"{name}: {text}", key, (index,))
            if self._inputs == "commands":
                self._output(f"{name}.voltage", "V", f"{name}: motor voltage the cascade "
                             "applies", "voltage", (index,))
        rail_names = [spec.name for spec in design.rails]
        for bearer_index, bearer in enumerate(design.bearers):
            for rail in bearer.rails:
                at = (rail_names.index(rail), bearer_index)
                self._output(f"{rail}.{bearer.name}.lateral", "m",
                             f"rail {rail} at bearer {bearer.name}: lateral deflection",
                             "lateral", at)
                self._output(f"{rail}.{bearer.name}.vertical", "m",
                             f"rail {rail} at bearer {bearer.name}: vertical deflection",
                             "vertical", at)
        self.register_variable(Boolean(
            "throw_complete", causality=Fmi2Causality.output,
            variability=Fmi2Variability.discrete,
            description="every powered cam within 2 % of 180 deg and the first bearer's "
                        "rail within 1 mm of its throw",
            getter=self._throw_complete), nested=False)

    # -- variables -----------------------------------------------------------------------
    def _real(self, name, unit, text, index, array, causality) -> None:
        variable = Real(name, causality=causality, variability=Fmi2Variability.continuous,
                        description=text, getter=lambda: float(array[index]),
                        setter=lambda value: array.__setitem__(index, float(value)))
        self.register_variable(variable, nested=False)
        self._units[variable.value_reference] = unit

    def _set_parameter(self, name: str, value: float) -> None:
        if self._initialised and float(value) != self.parameter_values[name]:
            error = InputError(name, value, "set before initialisation ends (a fixed "
                               "parameter; re-instantiate the FMU to change it)")
            self.log(f"switchtwin: {error}", Fmi2Status.error)
            raise error
        self.parameter_values[name] = float(value)

    def _output(self, name, unit, text, key, at) -> None:
        variable = Real(name, causality=Fmi2Causality.output,
                        variability=Fmi2Variability.continuous, description=text,
                        getter=lambda: float(self._outputs()[key][at]))
        self.register_variable(variable, nested=False)
        self._units[variable.value_reference] = unit

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        for element in root.iter("ScalarVariable"):
            unit = self._units.get(int(element.get("valueReference")))
            if unit is not None:
                element.find("Real").set("unit", unit)
        _xml_units(root, set(self._units.values()))
        # Outputs are calculated from the parameters at initialisation: FMI 2.0 lists them
        # as initial unknowns too (dependencies not given: on every known).
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root

    # -- the twin ------------------------------------------------------------------------
    def _build(self) -> Stepper:
        """The stepper for the present parameter values (rebuilt when they change)."""
        key = tuple(sorted(self.parameter_values.items()))
        if self._stepper is None or key != self._built_for:
            data = tomllib.loads(self._design_text)
            for spec in self._parameters:
                table = data
                for part in spec["path"][:-1]:
                    table = table[part]
                table[spec["path"][-1]] = self.parameter_values[spec["name"]]
            design = parse_design(data, "FMU resources/design.toml")
            self._stepper = Stepper(design, inputs=self._inputs)
            self._built_for = key
            self._values, self._complete = None, None
        return self._stepper

    def _outputs(self) -> dict:
        if self._values is None:
            self._values = self._build().outputs()
        return self._values

    def _throw_complete(self) -> bool:
        if self._complete is None:
            self._complete = self._build().throw_complete()
        return self._complete

    def _fail(self, error: Exception) -> bool:
        self.log(f"switchtwin: {error}", Fmi2Status.error)
        return False

    # -- FMI -----------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time, tolerance) -> None:
        self._start = float(start_time or 0.0)

    def enter_initialization_mode(self) -> None:
        self._threads.hold()

    def terminate(self) -> None:
        self._threads.release()

    def exit_initialization_mode(self) -> None:
        try:
            self._build()
        except SwitchtwinError as error:
            self._fail(error)
            self._threads.release()     # the host may free the instance without terminate
            raise
        self._initialised = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            stepper = self._build()
            if abs(current_time - (self._start + stepper.time)) > 1e-6 * max(1.0, step_size):
                return self._fail(ValueError(
                    f"communication point {current_time:.9g} s is not the FMU's time "
                    f"{self._start + stepper.time:.9g} s"))
            stepper.set_enabled(self.enable)       # (a host's switch: cheap when unchanged)
            if self._inputs == "commands":
                command = self.command.copy()
                slope = (np.zeros_like(command) if self._last_command is None
                         else (command - self._last_command) / self._last_step)
                # (a point machine's contactor takes the end position asked for as it
                # is: a request, not a trajectory to extrapolate)
                stepper.set_commands(command if stepper.contactor
                                     else command + slope * step_size)
                self._last_command, self._last_step = command, step_size
            else:
                stepper.set_voltages(self.voltage)
            stepper.step(step_size)
        except SwitchtwinError as error:
            return self._fail(error)
        finally:
            self._values, self._complete = None, None
        return True

    def _get_fmu_state(self) -> dict:
        return {"stepper": self._build().save(), "command": self.command.copy(),
                "voltage": self.voltage.copy(), "enable": self.enable.copy(),
                "last_command": None if self._last_command is None
                else self._last_command.copy(), "last_step": self._last_step}

    def _set_fmu_state(self, state: dict) -> None:
        self._build().restore(state["stepper"])
        self.command[:] = state["command"]
        self.voltage[:] = state["voltage"]
        self.enable[:] = state["enable"]
        self._last_command = (None if state["last_command"] is None
                              else state["last_command"].copy())
        self._last_step = state["last_step"]
        self._values, self._complete = None, None
