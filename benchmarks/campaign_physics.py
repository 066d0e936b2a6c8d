"""The consistent-physics acceptance over the whole fault campaign (not a test: minutes).

    .venv/bin/python benchmarks/campaign_physics.py [--processes N] [--out FILE]

Runs the 1000-run fault campaign (``switchtwin.batch.fault_campaign``) and a frozen-sensor
run at the fast path's defaults, and prints, per kind of connector, the largest force
of any run against the bound the test states (``tests/test_campaign_physics.py``:
stiffness times a physical depth), the runs that hit their limit switches or trips, and
how many throws completed.  Writes the campaign table (CSV) with every run's peaks.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from switchtwin.batch import Case, fault_campaign, forward_throw, run_batch, write_table  # noqa: E402
from switchtwin.design import load_design  # noqa: E402
from switchtwin.faults import SensorFreeze  # noqa: E402
from tests.test_campaign_physics import force_bounds  # noqa: E402


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=None)
    parser.add_argument("--out", default=str(Path(__file__).with_name("campaign_physics.csv")))
    arguments = parser.parse_args(argv)
    design = load_design()
    cases = fault_campaign(design)
    for drive in design.drive_names:
        cases.append(Case(f"{drive} sensor freezes@1.5s", design, dataclasses.replace(
            forward_throw(), faults=(SensorFreeze(drive, 1.5),))))
    clock = time.perf_counter()
    rows = run_batch(cases, processes=arguments.processes)
    wall = time.perf_counter() - clock
    bounds = force_bounds(design)
    print(f"{len(rows)} runs in {wall:.1f} s; throws completed: "
          f"{sum(r.throw_completed for r in rows)} of {len(rows)}")
    print(f"{'connector':<10}{'largest':>14}{'bound':>14}  run")
    worst_ok = True
    for kind, attribute, unit in (("pin", "peak_pin_force", "N"), ("deck", "peak_deck_force", "N"),
                                  ("hopper", "peak_hopper_force", "N"),
                                  ("stop", "peak_stop_torque", "N m")):
        worst = max(rows, key=lambda r: getattr(r, attribute))
        value = getattr(worst, attribute)
        worst_ok &= value <= bounds[kind]
        print(f"{kind:<10}{value:>12.1f} {unit:<3}{bounds[kind]:>10.1f} {unit:<4} {worst.label}")
    events = [r for r in rows if r.events != "none"]
    print(f"runs with state events: {len(events)}")
    for row in events[:12]:
        print(f"  {row.label}: {row.events}")
    write_table(rows, arguments.out)
    print(f"table: {arguments.out}")
    print("ALL FORCES WITHIN THEIR BOUNDS" if worst_ok else "A FORCE EXCEEDS ITS BOUND")
    return 0 if worst_ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
