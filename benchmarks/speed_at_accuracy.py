"""Work and precision of the fast path on the paper's scenarios and the hardest faults.

    .venv/bin/python benchmarks/speed_at_accuracy.py [--out benchmarks/speed_at_accuracy.json]
                                                     [--repeats 5] [--figure PATH]

For each paper scenario (``normal``, ``single-bearer``, ``bearer1-fails`` on the bundled
REPOINT design) and the three fault runs that decided the fast path's defaults
(``benchmarks/fault_matrix.py``: power lost with shorted terminals at B1, 1.8 s, and
at B3, 2.2 s; on diodes at B1, 1.8 s), at the defaults' tolerances scaled by
``tolerance_scale`` 10, 3, 1 (the defaults), 1/3 and 1/10 (:class:`FastSettings`):

- ``run_s``: the wall time of ``run_scenario`` (the switch built from the design and the
  scenario every time, as a user's call does; the median of ``--repeats`` after one
  warm-up, one core, ``OPENBLAS_NUM_THREADS=1``), its real-time factor and the steps;
- the largest current [A] and cam-angle [deg] difference from a converged reference
  (SciPy Radau at rtol 1e-7) on every sample of the common 1-ms grid (no window left
  out), against the fast path's accuracy requirement: 0.05 A, 0.02 deg.

The figure plots time against current error per run, with the requirement's 0.05 A and
the 12-ms time target: which settings meet both, and what accuracy 12 ms buys.
Timings are wall-clock on a shared machine; step counts are exact.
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

from switchtwin.accuracy import largest_changes  # noqa: E402
from switchtwin.design import load_design  # noqa: E402
from switchtwin.faults import PowerLoss  # noqa: E402
from switchtwin.fast import FastSettings, compile_kernels  # noqa: E402
from switchtwin.scenarios import load_scenario, run_scenario  # noqa: E402
from switchtwin.simulate import SolverSettings  # noqa: E402

STEP = 1e-3
REFERENCE = SolverSettings(path="reference", rtol=1e-7, output_step=STEP)
SCALES = (10.0, 3.0, 1.0, 1.0 / 3.0, 0.1)
CURRENT_A, CAM_ANGLE_DEG, TARGET_S = 0.05, 0.02, 0.012


def cases() -> dict[str, object]:
    normal = load_scenario("normal")
    both = ("B1M1", "B1M2")
    return {
        "normal": normal,
        "single-bearer": load_scenario("single-bearer"),
        "bearer1-fails": load_scenario("bearer1-fails"),
        "B1 shorted 1.8 s": dataclasses.replace(
            normal, faults=(PowerLoss(both, 1.8, terminal="short"),)),
        "B3 shorted 2.2 s": dataclasses.replace(
            normal, faults=(PowerLoss(("B3M1", "B3M2"), 2.2, terminal="short"),)),
        "B1 diode 1.8 s": dataclasses.replace(
            normal, faults=(PowerLoss(both, 1.8, terminal="diode"),)),
    }


def measure(repeats: int) -> list[dict]:
    design = load_design("repoint")
    rows = []
    for name, scenario in cases().items():
        reference = run_scenario(design, scenario, REFERENCE, profiles=False).result
        for scale in SCALES:
            settings = SolverSettings(path="fast", output_step=STEP,
                                      fast=FastSettings(tolerance_scale=scale))
            result = run_scenario(design, scenario, settings, profiles=False).result
            walls = []
            for _ in range(repeats):
                start = time.perf_counter()
                run_scenario(design, scenario, settings, profiles=False)
                walls.append(time.perf_counter() - start)
            current, current_at, angle, angle_at, throw = largest_changes(
                result, reference, STEP)
            wall = statistics.median(walls)
            row = {"case": name, "tolerance_scale": scale, "run_s": wall,
                   "real_time_factor": scenario.duration / wall,
                   "steps": result.attrs.get("solver_steps"), "current_A": current,
                   "current_at": current_at, "cam_angle_deg": angle, "cam_angle_at": angle_at,
                   "throw_mm": throw,
                   "within": bool(current <= CURRENT_A and angle <= CAM_ANGLE_DEG),
                   "within_12_ms": bool(wall <= TARGET_S)}
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for name in dict.fromkeys(r["case"] for r in rows):
        mine = sorted((r for r in rows if r["case"] == name), key=lambda r: r["run_s"])
        line, = ax.loglog([1e3 * r["run_s"] for r in mine], [r["current_A"] for r in mine],
                          "o-", label=name)
        for r in mine:
            if r["tolerance_scale"] == 1.0:
                ax.plot(1e3 * r["run_s"], r["current_A"], "s", ms=10, mfc="none",
                        color=line.get_color())
    ax.axhline(CURRENT_A, color="k", ls="--", lw=1)
    ax.axvline(1e3 * TARGET_S, color="k", ls=":", lw=1)
    ax.text(1e3 * TARGET_S, ax.get_ylim()[1], " 12 ms", va="top", fontsize=8)
    ax.text(ax.get_xlim()[1], CURRENT_A, "0.05 A ", ha="right", va="bottom", fontsize=8)
    ax.set_xlabel("run_scenario wall time per 12-s run [ms] (one core)")
    ax.set_ylabel("largest current difference from the reference [A]")
    ax.set_title("Fast path: work and precision (squares: the defaults;\n"
                 "points: tolerance_scale 10, 3, 1, 1/3, 1/10)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str]) -> int:
    here = Path(__file__).with_name("speed_at_accuracy")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(here.with_suffix(".json")))
    parser.add_argument("--figure", default=str(here.with_suffix(".png")))
    parser.add_argument("--repeats", type=int, default=5)
    arguments = parser.parse_args(argv)
    compile_kernels()
    rows = measure(arguments.repeats)
    document = {"load_average": list(os.getloadavg()), "rows": rows}
    Path(arguments.out).write_text(json.dumps(document, indent=1) + "\n")
    figure(rows, Path(arguments.figure))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
