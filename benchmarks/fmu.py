"""Real-time factor of the switch's FMU at 1-ms communication steps (a benchmark, not a test).

    .venv/bin/python benchmarks/fmu.py [--repeats 3] [--design repoint]

Builds the FMU (``switchtwin fmu``) for each input kind, loads it in this process
with fmpy's FMI 2.0 co-simulation API and times a 4-s forward throw (the ``normal``
command at 1 s, 0 -> 180 deg) stepped at 1 ms, after a warm-up (instantiation and the
fast path's kernels loaded from Numba's cache are not timed).  Per step the host sets
the inputs, calls doStep and reads either every output or only the cam angles.  The
``voltages`` FMU is driven by a plain PI per drive on its cam angles.  For scale, the
same throw with the Stepper called directly (no FMI layer).  The real-time factor is
simulated time / wall time (> 1: faster than real time); medians of ``--repeats``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from switchtwin.control.command import SigmoidCommand
from switchtwin.design import load_design
from switchtwin.fmu import build_fmu
from switchtwin.scenarios import load_scenario
from switchtwin.stepper import Stepper

STEP, END = 1e-3, 4.0


def throw_through_fmu(path: Path, kind: str, command, drives, read_all: bool) -> float:
    """Wall time [s] of the 4-s throw through the FMU at ``path``."""
    description = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    outputs = [v.valueReference for v in description.modelVariables
               if v.causality == "output" and v.type == "Real"]
    flags = [v.valueReference for v in description.modelVariables
             if v.causality == "output" and v.type == "Boolean"]
    angles = [refs[f"{d}.cam_angle"] for d in drives]
    inputs = [refs[f"{d}.{'command' if kind == 'commands' else 'voltage'}"] for d in drives]
    folder = extract(str(path))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                    modelIdentifier=description.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    integral = np.zeros(len(drives))
    start = time.perf_counter()
    for k in range(round(END / STEP)):
        t = k * STEP
        theta = np.array(fmu.getReal(angles))
        if kind == "commands":
            fmu.setReal(inputs, [float(command(t))] * len(drives))
        else:
            error = command(t) - theta
            voltage = 200.0 * error + 400.0 * integral
            integral += np.where(np.abs(voltage) > 110.0, 0.0, error * STEP)
            fmu.setReal(inputs, list(np.clip(voltage, -110.0, 110.0)))
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        if read_all:
            fmu.getReal(outputs)
            fmu.getBoolean(flags)
    wall = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
    return wall


def throw_through_stepper(design, command) -> float:
    stepper = Stepper(design, "commands")
    n = len(stepper.drive_names)
    start = time.perf_counter()
    for k in range(round(END / STEP)):
        t = k * STEP
        stepper.set_commands(np.full(n, command(t + STEP)))
        stepper.step(STEP)
        stepper.outputs()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--design", default="repoint")
    arguments = parser.parse_args()
    design = load_design(arguments.design)
    command = SigmoidCommand(load_scenario("normal").commands,
                             design.controller().command_duration)
    drives = design.drive_names
    print(f"FMU real-time factor, {arguments.design}, 4-s forward throw, 1-ms communication "
          f"steps, median of {arguments.repeats} (simulated / wall time)")
    with tempfile.TemporaryDirectory() as folder:
        for kind in ("commands", "voltages"):
            path = build_fmu(arguments.design, Path(folder) / f"{kind}.fmu", kind)
            throw_through_fmu(path, kind, command, drives, False)          # warm-up
            for read_all in (False, True):
                walls = [throw_through_fmu(path, kind, command, drives, read_all)
                         for _ in range(arguments.repeats)]
                wall = statistics.median(walls)
                what = "every output read" if read_all else "cam angles read"
                print(f"  FMU, inputs {kind:9s} {what:18s}: {wall:6.2f} s wall, "
                      f"real-time factor {END / wall:5.2f}, {1e6 * wall * STEP / END:6.0f} "
                      "us per step")
    throw_through_stepper(design, command)
    wall = statistics.median(throw_through_stepper(design, command)
                             for _ in range(arguments.repeats))
    print(f"  Stepper directly (no FMI), commands          : {wall:6.2f} s wall, "
          f"real-time factor {END / wall:5.2f}, {1e6 * wall * STEP / END:6.0f} us per step")


if __name__ == "__main__":
    main()
