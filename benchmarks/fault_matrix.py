"""The fast path against a converged reference in every fault regime (not a test).

    .venv/bin/python benchmarks/fault_matrix.py [--out benchmarks/fault_matrix.json]
                                                [--processes 2] [--only NAME ...]

Each case is a whole 12-s run (the ``normal`` commands: throw, hold, return) with its
faults, on a bundled design.  Each runs five ways: the fast path at its defaults, the
fast path at 10x tighter tolerances (``FastSettings.tightened``), the reference
(SciPy Radau at rtol 1e-7) and the reference at rtol 1e-8 and 1e-9 (how far the reference
itself is defined: its spread).  Written per case: the largest current [A] and cam-angle
[deg] differences over every drive and every sample of the common 1-ms output grid (no
window left out around events), with where they are, for fast against reference and
tightened against reference (does tightening move the fast path toward it?), the cam
angles' curves within a 5-ms shift (where a fall's timing is ill-conditioned), the final
throws' difference [mm], the number of events of each run, steps and wall times
(``run_scenario``, one core, the fast runs' the median of three after the kernels are
loaded).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from multiprocessing import Pool
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from switchtwin.accuracy import largest_changes, on_grid, shifted_difference  # noqa: E402
from switchtwin.design import load_design  # noqa: E402
from switchtwin.faults import CamJam, ParameterDrift, PowerLoss, SensorFreeze  # noqa: E402
from switchtwin.fast import FastSettings, compile_kernels  # noqa: E402
from switchtwin.scenarios import load_scenario, run_scenario  # noqa: E402
from switchtwin.simulate import SolverSettings  # noqa: E402

STEP = 1e-3
#: Timed runs of each fast setting (their median; the kernels compiled or loaded first).
REPEATS = 3
FAST = SolverSettings(path="fast", output_step=STEP)
TIGHT_FAST = SolverSettings(path="fast", output_step=STEP, fast=FastSettings().tightened(10))
REFERENCE = SolverSettings(path="reference", rtol=1e-7, output_step=STEP)
#: The reference against itself, 10x and 100x tighter: how well the run is defined at
#: all.  (Both: in B1 shorted at 1.8 s the rtol-1e-8 run stands 0.052 A off the rtol-1e-7
#: one, the 1e-9 run 0.019 A; in single-bearer the dead cams' resting angles move by
#: 0.14 deg at rtol 1e-8 with a round-off change of the rail's factorisation: runs that
#: are ill-conditioned in themselves.)
TIGHTER_REFERENCES = {"1e-8": SolverSettings(path="reference", rtol=1e-8, output_step=STEP),
                      "1e-9": SolverSettings(path="reference", rtol=1e-9, output_step=STEP)}
#: The time shift [s] within which the cam angles' curves are compared besides.
SHIFT = 5e-3


def shifted_angle(first, second) -> float:
    """The largest cam-angle difference [deg] of two results' curves within SHIFT."""
    grids = on_grid(first, STEP), on_grid(second, STEP)
    time = first.time[grids[0]]
    return max(float(shifted_difference(
        time, np.rad2deg(first.signal("cam_angle", drive=d)[grids[0]]),
        np.rad2deg(second.signal("cam_angle", drive=d)[grids[1]]), SHIFT).max())
        for d in first.drives)


def cases() -> dict[str, tuple[str, object]]:
    """name -> (design name, scenario)."""
    normal = load_scenario("normal")

    def faulty(*faults, brake=None):
        return dataclasses.replace(normal, faults=tuple(faults), brake=brake)

    both = ("B1M1", "B1M2")
    return {
        "normal": ("repoint", normal),
        "bearer1-fails (open, 1.8 s)": ("repoint", load_scenario("bearer1-fails")),
        "B1 diode 1.8 s": ("repoint", faulty(PowerLoss(both, 1.8, terminal="diode"))),
        "B1 shorted 1.8 s": ("repoint", faulty(PowerLoss(both, 1.8, terminal="short"))),
        "B1M1 open 1.4 s": ("repoint", faulty(PowerLoss(("B1M1",), 1.4))),
        "B2 pair diode 2.0 s": ("repoint", faulty(PowerLoss(("B2M1", "B2M2"), 2.0,
                                                              terminal="diode"))),
        "B3 shorted 2.2 s": ("repoint", faulty(PowerLoss(("B3M1", "B3M2"), 2.2,
                                                           terminal="short"))),
        "B1 open 1.8 s, braked": ("repoint", faulty(PowerLoss(both, 1.8), brake=True)),
        "B3M2 jam 1.5 s": ("repoint", faulty(CamJam("B3M2", 1.5))),
        "B2M1 sensor freeze 1.7 s": ("repoint", faulty(SensorFreeze("B2M1", 1.7))),
        "B1M2 resistance drift": ("repoint", faulty(ParameterDrift("B1M2", "resistance", 1.2,
                                                                   1.6, 0.4))),
        "single-bearer": ("repoint", load_scenario("single-bearer")),
        "long-stub normal": ("long-stub", normal),
        "long-stub bearer1-fails": ("long-stub", load_scenario("bearer1-fails")),
        "single-drive normal": ("repoint-single-drive", normal),
        "paper-cams bearer1-fails": ("repoint-paper-cams", load_scenario("bearer1-fails")),
        # Held out: added after the defaults were chosen on the cases above, to check them.
        "B1 shorted 1.4 s": ("repoint", faulty(PowerLoss(both, 1.4, terminal="short"))),
        "B2 shorted 2.0 s": ("repoint", faulty(PowerLoss(("B2M1", "B2M2"), 2.0,
                                                           terminal="short"))),
        "B1M1 diode 2.4 s": ("repoint", faulty(PowerLoss(("B1M1",), 2.4, terminal="diode"))),
        "long-stub B1 shorted 1.8 s": ("long-stub", faulty(PowerLoss(both, 1.8,
                                                                     terminal="short"))),
        "paper-cams B3 shorted 2.2 s": ("repoint-paper-cams", faulty(PowerLoss(
            ("B3M1", "B3M2"), 2.2, terminal="short"))),
    }


def measure(name: str) -> dict:
    design_name, scenario = cases()[name]
    design = load_design(design_name)
    runs, walls = {}, {}
    for key, settings in (("fast", FAST), ("tight", TIGHT_FAST), ("reference", REFERENCE),
                          *((f"reference {rtol}", tighter)
                            for rtol, tighter in TIGHTER_REFERENCES.items())):
        times = []
        for _ in range(REPEATS if key in ("fast", "tight") else 1):
            start = time.perf_counter()
            try:
                runs[key] = run_scenario(design, scenario, settings, profiles=False).result
            except Exception as error:                # a run that fails is a finding
                runs[key] = None
                break
            times.append(time.perf_counter() - start)
        walls[key] = statistics.median(times) if runs[key] is not None else "failed"
    row = {"case": name, "design": design_name, "wall_s": walls}
    reference = runs["reference"]
    for key in ("fast", "tight"):
        if runs[key] is None or reference is None:
            continue
        current, current_at, angle, angle_at, throw = largest_changes(
            runs[key], reference, STEP)
        row[key] = {"current_A": current, "current_at": current_at, "cam_angle_deg": angle,
                    "cam_angle_at": angle_at, "cam_angle_within_shift_deg": shifted_angle(
                        runs[key], reference), "throw_mm": throw,
                    "steps": runs[key].attrs.get("solver_steps"),
                    "events": runs[key].attrs["events"].count(" at ")}
    if reference is not None:
        row["reference_events"] = reference.attrs["events"].count(" at ")
        for rtol in TIGHTER_REFERENCES:
            if runs[f"reference {rtol}"] is not None:
                current, _, angle, angle_at, _ = largest_changes(
                    reference, runs[f"reference {rtol}"], STEP)
                row[f"reference_spread_{rtol}"] = {"current_A": current, "cam_angle_deg": angle,
                                                   "cam_angle_at": angle_at}
    print(json.dumps(row), flush=True)
    return row


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_name("fault_matrix.json")))
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--only", nargs="*", default=None)
    arguments = parser.parse_args(argv)
    names = arguments.only or list(cases())
    compile_kernels()
    with Pool(arguments.processes) as pool:
        rows = pool.map(measure, names, chunksize=1)
    Path(arguments.out).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
