"""The conventional switch's scenarios: speed through ``run_scenario`` beside agreement
with the reference, in one run (not a test).

    .venv/bin/python benchmarks/conventional.py [--out benchmarks/conventional.json]

For each bundled conventional scenario on ``uk-conventional``: the fast path's wall time
through ``run_scenario`` (the median of 3 after the kernels are loaded; profiles off),
its ratio to real time, its steps, events and retaken steps; the reference path (SciPy
Radau at rtol 1e-7) once, its wall time, and the largest differences over every common
1-ms sample: motor current [A] and the drive rod's stroke (the crank pin's lateral
position r (1 - cos theta)) [mm]; and the energy ledger's closure on the fast run.  The
integration's cost per step attempt is in ``benchmarks/attempt_breakdown.py throw
--design uk-conventional``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from switchtwin.design import load_design  # noqa: E402
from switchtwin.fast import compile_kernels  # noqa: E402
from switchtwin.scenarios import CONVENTIONAL, load_scenario, run_scenario  # noqa: E402
from switchtwin.simulate import SolverSettings  # noqa: E402

FAST = SolverSettings(output_step=1e-3)
REFERENCE = SolverSettings(path="reference", rtol=1e-7, output_step=1e-3)
REPEATS = 3


def measure(design, name: str) -> dict:
    scenario = load_scenario(name)
    run_scenario(design, scenario, FAST, profiles=False)             # the switch built
    walls = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fast = run_scenario(design, scenario, FAST, profiles=False).result
        walls.append(time.perf_counter() - start)
    start = time.perf_counter()
    reference = run_scenario(design, scenario, REFERENCE, profiles=False).result
    reference_s = time.perf_counter() - start
    radius = design.bearer("PM").cam_radius
    common = np.intersect1d(fast.time, reference.time)
    pick = [np.searchsorted(run.time, common) for run in (fast, reference)]
    current = [run.signal("current", drive="PMM1")[k] for run, k in zip(
        (fast, reference), pick, strict=True)]
    stroke = [radius * (1 - np.cos(run.signal("cam_angle", drive="PMM1")[k]))
              for run, k in zip((fast, reference), pick, strict=True)]
    wall = statistics.median(walls)
    ledger = fast.energy()
    return {"scenario": name, "duration_s": scenario.duration, "run_s": wall,
            "real_time_factor": scenario.duration / wall,
            "steps": fast.attrs["solver_steps"], "events": len(fast.attrs["events"].split("; ")),
            "retaken_steps": fast.attrs.get("solver_transitions"),
            "reference_s": reference_s,
            "current_A": float(np.abs(current[0] - current[1]).max()),
            "stroke_mm": float(1e3 * np.abs(stroke[0] - stroke[1]).max()),
            "ledger_residual_percent": 100 * ledger.relative_residual}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_name("conventional.json")))
    arguments = parser.parse_args(argv)
    compile_kernels()
    design = load_design("uk-conventional")
    rows = []
    for name in CONVENTIONAL:
        rows.append(measure(design, name))
        row = rows[-1]
        print(f"{name:12s} {1e3 * row['run_s']:7.1f} ms  {row['real_time_factor']:6.1f}x real "
              f"time  {row['steps']:6.0f} steps {row['events']:4d} events  reference "
              f"{row['reference_s']:5.1f} s  |dI| {row['current_A']:.4f} A  |d stroke| "
              f"{row['stroke_mm']:.5f} mm  ledger {row['ledger_residual_percent']:+.4f} %",
              flush=True)
    Path(arguments.out).write_text(json.dumps({"load_average": os.getloadavg(),
                                               "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
