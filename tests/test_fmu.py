"""The switch as an FMI 2.0 co-simulation FMU, run by fmpy in a pytest process of its own.

pythonfmu's FMU binary hosts its Python slave in the interpreter of the process that
loads it; loaded into the test session's own interpreter it left the heap corrupted for
later tests (segfaults in garbage collection and in Matplotlib, in about every second
full run, after every FMU test had passed).  So this module runs only in a child process
that ``tests/test_fmu_isolated.py`` starts (``SWITCHTWIN_FMU_CHILD=1``).

A 4-s forward throw (command at 1 s, 0 -> 180 deg over the controller's 1.6 s) at
1-ms communication steps: with ``--inputs commands`` it agrees with run_scenario;
with ``--inputs voltages`` a plain PI per drive written here closes the loop through
the FMU and every throw and lift requirement holds.
"""

from __future__ import annotations

import shutil
from dataclasses import replace

import numpy as np
import pytest

import os  # noqa: E402

if os.environ.get("SWITCHTWIN_FMU_CHILD") != "1":
    pytest.skip("run in a process of its own by tests/test_fmu_isolated.py",
                allow_module_level=True)
fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from switchtwin.cli import main  # noqa: E402
from switchtwin.control.command import SigmoidCommand  # noqa: E402
from switchtwin.design import load_design  # noqa: E402
from switchtwin.errors import InputError  # noqa: E402
from switchtwin.fmu import build_fmu  # noqa: E402
from switchtwin.metrics import THROW_TOLERANCE  # noqa: E402
from switchtwin.scenarios import load_scenario, run_scenario  # noqa: E402
from switchtwin.simulate import SolverSettings  # noqa: E402

STEP = 1e-3
END = 4.0


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    commands = folder / "commands.fmu"
    assert main(["fmu", "repoint", "--out", str(commands)]) == 0
    voltages = build_fmu("repoint", folder / "voltages.fmu", inputs="voltages")
    return {"commands": commands, "voltages": voltages}


@pytest.fixture(scope="module")
def design():
    return load_design("repoint")


@pytest.fixture(scope="module")
def command(design):
    return SigmoidCommand(load_scenario("normal").commands, design.controller().command_duration)


class Instance:
    """One FMU instance driven step by step through fmpy's FMI 2.0 API."""

    def __init__(self, path, parameters=None, logging=False) -> None:
        self.description = read_model_description(str(path))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.folder = extract(str(path))
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.folder,
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName="switch")
        self.fmu.instantiate(loggingOn=logging)
        try:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            for name, value in (parameters or {}).items():
                self.fmu.setReal([self.refs[name]], [value])
            self.fmu.exitInitializationMode()
        except Exception:
            self.fmu.freeInstance()
            shutil.rmtree(self.folder, ignore_errors=True)
            raise

    def get(self, names):
        return np.array(self.fmu.getReal([self.refs[name] for name in names]))

    def set(self, names, values) -> None:
        self.fmu.setReal([self.refs[name] for name in names], [float(v) for v in values])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


def test_model_description_is_valid_and_named(fmus, design):
    for kind, path in fmus.items():
        assert validate_fmu(str(path)) == [], kind
        description = read_model_description(str(path))
        assert description.coSimulation is not None
        assert description.coSimulation.canGetAndSetFMUstate
        variables = {v.name: v for v in description.modelVariables}
        assert all(v.description for v in variables.values())
        for drive in design.drive_names:
            assert variables[f"{drive}.cam_angle"].unit == "rad"
            assert variables[f"{drive}.current"].unit == "A"
            assert variables[f"{drive}.pin_force_lateral"].unit == "N"
            assert variables[f"{drive}.enable"].causality == "input"
            inputs = "command" if kind == "commands" else "voltage"
            assert variables[f"{drive}.{inputs}"].causality == "input"
        for rail in ("A", "B"):
            for bearer in ("B1", "B2", "B3"):
                assert variables[f"{rail}.{bearer}.lateral"].unit == "m"
                assert variables[f"{rail}.{bearer}.vertical"].causality == "output"
        assert variables["throw_complete"].type == "Boolean"
        assert variables["B1.cam_radius"].causality == "parameter"
        assert float(variables["B1.cam_radius"].start) == pytest.approx(66.6)
        assert variables["supply_voltage"].unit == "V"


def test_commands_agree_with_run_scenario(fmus, design, command):
    names = design.drive_names
    time = np.arange(0.0, END + STEP / 2, STEP)
    signals = np.zeros(time.size, dtype=[("time", float)]
                       + [(f"{n}.command", float) for n in names]
                       + [(f"{n}.enable", bool) for n in names])
    signals["time"] = time
    for name in names:
        signals[f"{name}.command"] = command(time)
        signals[f"{name}.enable"] = True
    result = simulate_fmu(str(fmus["commands"]), start_time=0.0, stop_time=END,
                          step_size=STEP, output_interval=STEP, input=signals,
                          output=[f"{n}.{k}" for n in names for k in ("cam_angle", "current")]
                          + ["throw_complete"])
    scenario = load_scenario("normal")
    run = run_scenario(design, replace(scenario, duration=END, commands=scenario.commands[:1]),
                       SolverSettings(output_step=STEP)).result
    assert result["time"][-1] == pytest.approx(END)
    for name in names:
        angle = np.interp(result["time"], run.time, run.signal("cam_angle", drive=name))
        current = np.interp(result["time"], run.time, run.signal("current", drive=name))
        assert np.degrees(np.abs(result[f"{name}.cam_angle"] - angle)).max() < 0.05, name
        assert np.abs(result[f"{name}.current"] - current).max() < 0.1, name
    assert result["throw_complete"][-1] and not result["throw_complete"][0]


def test_voltages_with_a_pi_per_drive_complete_the_throw(fmus, design, command):
    """A plain loop per drive on the FMU's cam angles (voltage limited to the supply),
    sampled and stepped at 1 ms.  Proportional only: with an integral (400 V/(rad s),
    held while the voltage is limited) it winds up over the 1.6-s move and every cam
    overshoots past its limit switch (3 deg beyond 180) into its end stop (185 deg,
    measured through the stepper), so that the drives are cut and the throw is not
    complete."""
    names = design.drive_names
    instance = Instance(fmus["voltages"])
    angles = [f"{n}.cam_angle" for n in names]
    voltages = [f"{n}.voltage" for n in names]
    bearers = [b.name for b in design.bearers]
    verticals = [f"{rail}.{bearer}.vertical" for bearer in bearers for rail in ("A", "B")]
    kp, ki, supply = 200.0, 0.0, design.drive.supply_voltage
    integral = np.zeros(len(names))
    lift = np.full(len(bearers), -np.inf)
    try:
        for k in range(round(END / STEP)):
            t = k * STEP
            error = command(t) - instance.get(angles)
            voltage = kp * error + ki * integral
            integral += np.where(np.abs(voltage) > supply, 0.0, error * STEP)
            instance.set(voltages, np.clip(voltage, -supply, supply))
            instance.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
            if t + STEP >= 1.0:              # the move: from the command on
                lift = np.maximum(lift, instance.get(verticals).reshape(-1, 2).min(axis=1))
        throw = instance.get(["A.B1.lateral"])[0]
        complete = instance.fmu.getBoolean([instance.refs["throw_complete"]])[0]
    finally:
        instance.close()
    first = design.bearers[0]
    assert abs(throw - 2 * first.cam_radius) <= THROW_TOLERANCE, throw
    for bearer, lifted in zip(design.bearers, lift, strict=True):
        assert lifted > bearer.required_clearance, (bearer.name, lifted)
    assert complete


def test_state_restore_repeats_steps_exactly(fmus, design):
    names = design.drive_names
    instance = Instance(fmus["voltages"])
    voltages = [f"{n}.voltage" for n in names]
    observed = [f"{n}.cam_angle" for n in names] + [f"{n}.current" for n in names]
    try:
        instance.set(voltages, np.full(len(names), 30.0))
        for k in range(20):
            instance.fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        state = instance.fmu.getFMUstate()
        runs = []
        for _ in range(2):
            instance.fmu.setFMUstate(state)
            for k in range(20, 60):
                instance.fmu.doStep(currentCommunicationPoint=k * STEP,
                                    communicationStepSize=STEP)
            runs.append(instance.get(observed))
        instance.fmu.freeFMUstate(state)
    finally:
        instance.close()
    assert np.array_equal(runs[0], runs[1])
    assert np.all(np.abs(runs[0][:len(names)]) > 0.0)


def test_parameters_apply_at_initialisation(fmus, design):
    names = design.drive_names
    commands = [f"{n}.command" for n in names]
    applied = [f"{n}.voltage" for n in names]
    peaks = {}
    for supply in (110.0, 20.0):
        instance = Instance(fmus["commands"], {"supply_voltage": supply})
        try:
            instance.set(commands, np.full(len(names), 0.5))
            peak = 0.0
            for k in range(30):
                instance.fmu.doStep(currentCommunicationPoint=k * STEP,
                                    communicationStepSize=STEP)
                peak = max(peak, np.abs(instance.get(applied)).max())
            peaks[supply] = peak
        finally:
            instance.close()
    assert peaks[20.0] <= 20.0 + 1e-9 < peaks[110.0]


def test_bad_parameter_and_bad_options_are_refused(fmus, tmp_path, capfd):
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        Instance(fmus["commands"], {"gear_ratio": -1.0}, logging=True)
    assert "drive.gear_ratio = -1.0 is not allowed: it must be > 0" in capfd.readouterr().out
    instance = Instance(fmus["commands"])
    try:
        with pytest.raises(FMICallException, match="fmi2SetReal"):
            instance.set(["gear_ratio"], [25.0])           # fixed: only before initialisation
    finally:
        instance.close()
    with pytest.raises(InputError, match="inputs"):
        build_fmu("repoint", tmp_path / "x.fmu", inputs="torques")
    with pytest.raises(InputError, match="out"):
        build_fmu("repoint", tmp_path / "x.zip")
    assert main(["fmu", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "y.fmu")]) == 2


def test_the_fmu_carries_its_default_experiment(fmus):
    from switchtwin.fmu import DEFAULT_EXPERIMENT

    for kind, path in fmus.items():
        experiment = read_model_description(str(path)).defaultExperiment
        assert experiment is not None, kind
        assert float(experiment.startTime) == DEFAULT_EXPERIMENT["start_s"] == 0.0
        assert float(experiment.stopTime) == DEFAULT_EXPERIMENT["stop_s"] == 12.0
        assert float(experiment.stepSize) == DEFAULT_EXPERIMENT["step_s"] == STEP


def test_the_command_says_what_a_host_needs(tmp_path, capsys):
    import sys
    import sysconfig

    assert main(["fmu", "repoint", "--out", str(tmp_path / "z.fmu")]) == 0
    out = capsys.readouterr().out
    assert f"FMU written: {tmp_path / 'z.fmu'}" in out
    assert "default experiment 0-12 s at 1-ms communication steps" in out
    assert sys.executable in out and sys.version.split()[0] in out
    assert "pip install 'switchtwin[fmu]'" in out
    assert sysconfig.get_config_var("LDLIBRARY") in out          # the library to preload


def test_an_instance_holds_the_thread_limit_until_terminated(fmus):
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})

    with threadpool_limits(limits=2, user_api="blas"):
        if blas_threads() != [2]:
            pytest.skip("this machine's BLAS cannot run two threads")
        instance = Instance(fmus["commands"])
        try:
            assert blas_threads() == [1]              # the slave runs in this process
            instance.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=STEP)
            assert blas_threads() == [1]
        finally:
            instance.close()
        assert blas_threads() == [2]


def test_a_conventional_switch_as_an_fmu(tmp_path):
    """The point machine's FMU: its parameters are the design's own (the crank, the
    clutch), and an interlocking's request for reverse at 0.5 s (the end position, the
    power on) throws it as run_scenario does the bundled throw (same lock, same stroke
    end, 10-ms communication steps: within 0.05 deg and 0.1 A)."""
    fmu = build_fmu("uk-conventional", tmp_path / "conventional.fmu")
    names = {v.name for v in read_model_description(str(fmu)).modelVariables}
    assert {"PMM1.command", "PMM1.enable", "PM.crank_radius", "clutch_torque"} <= names
    assert "PM.cam_radius" not in names
    # (fmpy sets an input at the start of each communication step: the request stands
    # from the step that starts at 0.5 s)
    inputs = np.array([(0.0, 0.0, 1.0), (0.49, 0.0, 1.0), (0.49 + 1e-9, np.pi, 1.0),
                       (6.0, np.pi, 1.0)],
                      dtype=[("time", float), ("PMM1.command", float), ("PMM1.enable", float)])
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=6.0, output_interval=0.01,
                          input=inputs)
    throw = load_scenario("throw")
    truth = run_scenario(load_design("uk-conventional"),
                         replace(throw, duration=6.0, commands=throw.commands[:1]),
                         SolverSettings(output_step=1e-3), profiles=False).result
    angle = np.interp(result["time"], truth.time, truth.signal("cam_angle", drive="PMM1"))
    current = np.interp(result["time"], truth.time, truth.signal("current", drive="PMM1"))
    assert np.rad2deg(np.abs(result["PMM1.cam_angle"] - angle).max()) <= 0.05
    assert np.abs(result["PMM1.current"] - current).max() <= 0.1
