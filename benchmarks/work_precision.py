"""Work-precision study of the fast path's error-control defaults (not a test).

    .venv/bin/python benchmarks/work_precision.py [--out benchmarks/work_precision.json]
                                                  [--repeats 7] [--seeds 0 3 7 11]

For each candidate error control of ROS34PW2, the W-method of healthy segments
(its own relative tolerance, ``atol_scale`` and ``current_factor``,
:data:`switchtwin.fast.METHOD_TOLERANCES`, and the shared
:class:`switchtwin.fast.FastSettings` fields ``rate_factor``, ``jacobian_every``; ROS2
keeps its own), it runs the three bundled
scenarios and a few of the random topologies of ``tests/test_topology.py`` (2-s throws,
every bearer powered, at that test's rtol 3e-4), and records:

- step counts (accepted, rejected; exact) and the integration wall time (median of
  ``--repeats`` after a warm-up: on the bundled scenarios only);
- the largest differences from the reference (SciPy Radau, rtol 1e-5, 1-ms output
  grid): cam angle [deg], current [A], settling time [s], against the speed issue's
  tolerances 0.01 deg, 0.05 A, 5 ms;
- the energy ledger's closure residual on the bundled scenarios, as a % of the energy
  drawn and of the net energy supplied, each against the 0.5 % of
  ``tests/test_energy.py``.

The reference runs are computed once per process.  Timings are wall-clock on a shared
machine; step counts are what to compare.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from switchtwin.casestudy import report_scenario
from switchtwin.design import load_design, parse_design
from switchtwin import fast as fast_path
from switchtwin.fast import FastSettings
from switchtwin.scenarios import BUNDLED, load_scenario, run_scenario, scenario_system
from switchtwin.simulate import SolverSettings

REFERENCE = SolverSettings(path="reference", rtol=1e-5, output_step=1e-3)
#: The speed issue's tolerances.
CAM_ANGLE_DEG, CURRENT_A, SETTLING_S = 0.01, 0.05, 5e-3
#: Candidates: (label, ROS34PW2's (rtol, atol_scale, current_factor[, step-size
#: controller's safety factor, default 0.8]), FastSettings changes).  The one marked
#: "chosen" is the default now; the earlier defaults were 1e-3 / x20 / x10 and then
#: 1e-3 / x60 / x10.
CANDIDATES = [
    ("rtol 1e-3, atol x20, currents x10 (first)", (1e-3, 20.0, 10.0), {}),
    ("rtol 2e-3, atol x20, currents x10", (2e-3, 20.0, 10.0), {}),
    ("rtol 3e-3, atol x20, currents x10", (3e-3, 20.0, 10.0), {}),
    ("rtol 1e-3, atol x40, currents x10", (1e-3, 40.0, 10.0), {}),
    ("rtol 1e-3, atol x60, currents x10 (earlier)", (1e-3, 60.0, 10.0), {}),
    ("rtol 1e-3, atol x60, currents x20", (1e-3, 60.0, 20.0), {}),
    ("rtol 1e-3, atol x60, currents x30 (chosen)", (1e-3, 60.0, 30.0), {}),
    ("rtol 1e-3, atol x60, currents x50", (1e-3, 60.0, 50.0), {}),
    ("rtol 1e-3, atol x60, currents x100", (1e-3, 60.0, 100.0), {}),
    ("rtol 1e-3, atol x100, currents x10", (1e-3, 100.0, 10.0), {}),
    ("rtol 1e-3, atol x150, currents x10", (1e-3, 150.0, 10.0), {}),
    ("rtol 2e-3, atol x40, currents x10", (2e-3, 40.0, 10.0), {}),
    ("rtol 1e-3, atol x60, currents x30, W kept 2 steps", (1e-3, 60.0, 30.0),
     {"jacobian_every": 2}),
    ("rtol 1e-3, atol x60, currents x30, safety 0.85", (1e-3, 60.0, 30.0, 0.85), {}),
    ("rtol 1e-3, atol x60, currents x30, safety 0.9", (1e-3, 60.0, 30.0, 0.9), {}),
    ("rtol 1e-3, atol x60, currents x20, safety 0.9", (1e-3, 60.0, 20.0, 0.9), {}),
]


def differences(run, truth) -> dict[str, float]:
    """Largest cam-angle [deg] and current [A] differences on the common 1-ms grid, and
    the largest settling-time difference [s]."""
    cam, current = 0.0, 0.0
    for drive in truth.result.drives:
        cam = max(cam, float(np.abs(run.result.signal("cam_angle", drive=drive)
                                    - truth.result.signal("cam_angle", drive=drive)).max()))
        current = max(current, float(np.abs(run.result.signal("current", drive=drive)
                                            - truth.result.signal("current", drive=drive)
                                            ).max()))
    ours, theirs = report_scenario(run).metrics, report_scenario(truth).metrics
    settling = 0.0
    for drive, step in theirs.step.items():
        if np.isfinite(step.settling_time):
            settling = max(settling, abs(ours.step[drive].settling_time - step.settling_time))
    return {"cam_angle_deg": float(np.rad2deg(cam)), "current_A": current,
            "settling_s": settling}


def cases(seeds):
    """(name, design, scenario, fast rtol override or None, timed) of every case."""
    from tests.test_topology import powered, random_design, throw

    design = load_design()
    out = [(name, design, load_scenario(name), None, True) for name in BUNDLED]
    for seed in seeds:
        random = parse_design(random_design(seed))
        out.append((f"topology-{seed}", random, powered(throw(), random), 3e-4, False))
    return out


def run_case(design, scenario, system, settings, repeats):
    runs = [run_scenario(design, scenario, settings, system=system, profiles=False)
            for _ in range(1 + repeats)]
    walls = [r.result.attrs["solver_wall_s"] for r in runs[1:]] or [
        runs[0].result.attrs["solver_wall_s"]]
    return runs[-1], statistics.median(walls)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/work_precision.json")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 3, 7, 11])
    parser.add_argument("--only", nargs="*", default=None, help="candidate labels to run")
    parser.add_argument("--cases", nargs="*", default=None, help="case names to run")
    arguments = parser.parse_args(argv)
    all_cases = [c for c in cases(arguments.seeds)
                 if arguments.cases is None or c[0] in arguments.cases]
    references, systems = {}, {}
    for name, design, scenario, _, _ in all_cases:
        systems[name] = scenario_system(design, scenario)
        references[name] = run_scenario(design, scenario, REFERENCE, system=systems[name],
                                        profiles=False)
    output = {"tolerances": {"cam_angle_deg": CAM_ANGLE_DEG, "current_A": CURRENT_A,
                             "settling_s": SETTLING_S},
              "load_average": os.getloadavg(), "candidates": {}}
    for label, own, changes in CANDIDATES:
        if arguments.only and label not in arguments.only:
            continue
        if hasattr(fast_path, "METHOD_TOLERANCES"):
            fast_path.METHOD_TOLERANCES["ros34pw2"] = own[:3]
            defaults = fast_path.METHOD_DEFAULTS["ros34pw2"]
            if len(defaults) > 4:
                fast_path.METHOD_DEFAULTS["ros34pw2"] = (*defaults[:4],
                                                         own[3] if len(own) > 3 else 0.8)
        elif own[:3] != (1e-3, 20.0, 10.0):  # an earlier checkout: one default for both
            continue
        entry = {"ros34pw2": {"rtol": own[0], "atol_scale": own[1], "current_factor": own[2],
                              "safety": own[3] if len(own) > 3 else 0.8},
                 "settings": changes,
                 "cases": {}}
        for name, design, scenario, rtol, timed in all_cases:
            fast = FastSettings(**changes)
            if rtol is not None:                 # as the test runs it
                fast = dataclasses.replace(fast, rtol=rtol)
            settings = SolverSettings(output_step=1e-3, fast=fast)
            run, wall = run_case(design, scenario, systems[name], settings,
                                 arguments.repeats if timed else 0)
            attrs = run.result.attrs
            row = {"steps": attrs["solver_steps"], "rejected": attrs["solver_rejected"],
                   "wall_ms": 1e3 * wall if timed else None,
                   **differences(run, references[name])}
            if timed:
                ledger = run.result.energy()
                row["energy_residual_pct"] = 100 * ledger.relative_residual
                row["energy_residual_of_net_pct"] = 100 * ledger.residual / ledger.supplied
            entry["cases"][name] = row
            print(f"{label:36s} {name:14s} {row['steps']:6.0f} steps {row['rejected']:5.0f} rej "
                  + (f"{row['wall_ms']:6.1f} ms " if timed else " " * 10)
                  + f"cam {row['cam_angle_deg']:.4f} deg current {row['current_A']:.4f} A "
                  f"settling {1e3 * row['settling_s']:.1f} ms"
                  + (f" energy {row['energy_residual_pct']:+.3f} % "
                     f"({row['energy_residual_of_net_pct']:+.2f} % of net)" if timed else ""),
                  flush=True)
        output["candidates"][label] = entry
    Path(arguments.out).write_text(json.dumps(output, indent=2))
    print(f"written: {arguments.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
