"""Speed and accuracy benchmarks of the switch simulation (not tests).

    python3 tasks.py bench [--quick] [--repeats N] [--out benchmarks/results.json]
                           [--only SECTION ...]

Prints tables and writes JSON with:

- compilation: the fast path's kernels compiled cold (an empty Numba cache) and
  loaded from the cache, each in a fresh process;
- per bundled scenario: wall time of the fast path (median of ``--repeats`` runs
  after a warm-up, one core, compilation excluded; its default W-method choice and
  each W-method on its own) and of the reference path
  (SciPy Radau, rtol 1e-5), their ratio, the real-time factors, the accuracy of
  the fast path against the reference (max cam-angle and current differences,
  differences in peak current, settling time and final throw), and the reference
  against itself at rtol 1e-5 and 1e-7 (is it converged?);
- cost growth of the fast path with the rail elements N (11, 33, 99, 330: set-up
  and integration apart), with the bearers (3, 6, 12, 24, all powered; each
  W-method; per step attempt and per call of each kernel part, on the symmetric
  half and the whole switch, with each part's exponent, the log-log slope fitted
  over the counts, and its cost per bearer at 24 against 3) and with simulated time;
- the fault campaign of the speed issue (1000 runs; ``--quick``: a 100-run sample,
  extrapolated) on every core, with its table of settling time, peak current and
  throw per run (CSV next to the JSON);
- a profile of the kernel: microseconds per call of its parts and per step.

Timings are wall-clock on a shared machine: medians, not minima, are reported.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from switchtwin.casestudy import report_scenario
from switchtwin.design import Bearer, default_drives, lateral_statics, load_design
from switchtwin.fast import FastSettings
from switchtwin.scenarios import BUNDLED, load_scenario, run_scenario, scenario_system
from switchtwin.simulate import SolverSettings

FAST = SolverSettings(path="fast")
REFERENCE = SolverSettings(path="reference", rtol=1e-5)
TIGHT = SolverSettings(path="reference", rtol=1e-7)


def kernel_methods() -> tuple[str, ...]:
    from switchtwin.fast import wmethod

    return tuple(wmethod.W_METHODS)


def timed(function, repeats: int, warm_up: bool = True):
    """(median wall [s], last value) of ``repeats`` calls, after one warm-up call."""
    if warm_up:
        function()
    walls, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        walls.append(time.perf_counter() - start)
    return statistics.median(walls), value


def solver_wall(run) -> float:
    """The integration's own wall time [s] (no set-up, no labelling)."""
    return float(run.result.attrs["solver_wall_s"])


def accuracy(run, truth) -> dict[str, float]:
    """Differences of ``run`` against ``truth`` on a common time grid."""
    grid = np.linspace(0.0, truth.scenario.duration, 12001)
    cam, current = 0.0, 0.0
    for drive in truth.result.drives:
        def on(r, name, d=drive):
            return np.interp(grid, r.result.time, r.result.signal(name, drive=d))
        cam = max(cam, float(np.abs(on(run, "cam_angle") - on(truth, "cam_angle")).max()))
        current = max(current, float(np.abs(on(run, "current") - on(truth, "current")).max()))
    a, b = report_scenario(run).metrics, report_scenario(truth).metrics
    settling = max(abs(a.step[d].settling_time - b.step[d].settling_time) for d in b.step)
    return {"max_cam_angle_difference_deg": float(np.rad2deg(cam)),
            "max_current_difference_A": current,
            "peak_current_difference_A": max(abs(a.peak_current[d] - b.peak_current[d])
                                             for d in b.peak_current),
            "settling_time_difference_s": settling,
            "final_throw_difference_mm": 1e3 * max(abs(a.throw[k] - b.throw[k])
                                                   for k in b.throw)}


def with_bearers(design, count: int):
    """The design with ``count`` bearers on the last nodes, cam radii following the
    cantilever's tip-load shape (for cost scaling only; the design's cam fit, if any,
    redone for these bearers)."""
    rail = design.rail.build()
    length, tip = rail.length, design.bearers[0]
    spacing = length / 11 if count <= 3 else rail.element_length * max(1, 11 // count)
    bearers = []
    for k in range(count):
        x = float(rail.positions[rail.node_at(length - k * spacing)])
        shape = x**2 * (3 * length - x) / (2 * length**3)
        bearers.append(Bearer(f"B{k + 1}", x, tip.cam_radius * shape, 0.0))
    bearers = tuple(bearers)
    shape, flexibility = (lateral_statics(design.rails, bearers)
                          if design.cam_fit == "lateral" else ((), ()))
    return dataclasses.replace(design, bearers=bearers, drives=default_drives(bearers),
                               lateral_shape=shape, lateral_flexibility=flexibility)


def compile_times() -> dict[str, float]:
    """Kernel compilation cold (empty cache) and warm (cache hit), fresh processes."""
    code = "from switchtwin.fast import compile_kernels; print(compile_kernels())"
    times = {}
    with tempfile.TemporaryDirectory() as cache:
        environment = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_compile_s", "cached_load_s"):
            output = subprocess.run([sys.executable, "-c", code], env=environment, check=True,
                                    capture_output=True, text=True).stdout
            times[label] = float(output.strip().splitlines()[-1])
    return times


def kernel_profile(design, scenario=None) -> dict[str, float]:
    """Microseconds per call of the W-method's parts (right-hand side, local Jacobians,
    factorisation, solve, and the right-hand side with the local Jacobians in one pass, as
    a step's end evaluates them) at a mid-throw state, on the whole switch and its half."""
    from numba import njit

    from switchtwin import equations as eq
    from switchtwin.fast import FastPath, wmethod
    from switchtwin.solve import integrate

    scenario = scenario or load_scenario("normal")
    system = scenario_system(design, scenario)
    trajectory = integrate(system, system.equilibrium(), system.initial_mode(), 1.7, 1e-3,
                           rtol=1e-5, jacobian=system.jacobian)
    fast = FastPath(system)
    x = fast.symmetrise(trajectory.states[-1]) if fast.mirrored_design else \
        trajectory.states[-1].copy()
    mode, drifts = system.initial_mode().packed()

    @njit
    def loop(part, count, x, sw, mode, drifts, inputs, work, fw, half):
        sw, work, fw = (eq.borrow_packed(sw), eq.borrow_work(work),
                        wmethod._borrow_factors(fw))
        out, z = np.zeros(x.size), np.zeros(x.size)
        eq.local_jacobians(1.7, x, sw, mode, drifts, inputs, work, half)
        wmethod.factor(1e-3, sw, work, fw, half)
        for _ in range(count):
            if part == 0:
                eq.rhs(1.7, x, out, sw, mode, drifts, inputs, work, half)
            elif part == 1:
                eq.local_jacobians(1.7, x, sw, mode, drifts, inputs, work, half)
            elif part == 2:
                wmethod.factor(1e-3, sw, work, fw, half)
            elif part == 3:
                wmethod.solve(1e-3, x, z, sw, work, fw, half)
            else:
                eq.rhs_and_jacobians(1.7, x, out, sw, mode, drifts, inputs, work, half)
        return out[0] + z[0]

    arguments = (x, fast.packed, mode, drifts, fast.inputs, fast.work, fast.factors)
    profile = {}
    for half in (False, True) if fast.mirrored_design else (False,):
        for part, name in enumerate(("rhs", "jacobian", "factor", "solve",
                                     "rhs_and_jacobians")):
            loop(part, 10, *arguments, half)
            count = 20000
            walls = []
            for _ in range(5):
                start = time.perf_counter()
                loop(part, count, *arguments, half)
                walls.append((time.perf_counter() - start) / count * 1e6)
            profile[f"{name}{'_half' if half else ''}_us"] = statistics.median(walls)
    run = run_scenario(design, scenario, FAST, system=system)
    profile["limiting_states"] = run.result.attrs["solver_limiting_states"]
    return profile


def campaign(design, quick: bool, out: Path) -> dict:
    from switchtwin.batch import failure_windows, fault_campaign, run_batch, write_table

    cases = fault_campaign(design)
    sample = cases[:: len(cases) // 100] if quick else cases
    start = time.perf_counter()
    rows = run_batch(sample, FAST)
    wall = time.perf_counter() - start
    table = write_table(rows, out.with_name("campaign.csv"))
    completed = sum(r.throw_completed for r in rows)
    return {"runs": len(sample), "wall_s": wall, "processes": os.cpu_count(),
            "extrapolated_1000_runs_s": 1000 * wall / len(sample),
            "throws_completed": completed, "failure_windows_s": failure_windows(rows),
            "table": str(table)}


def growth(counts, costs) -> tuple[float, float]:
    """(exponent: the log-log slope of ``costs`` over ``counts``, fitted by least squares;
    cost per count at the last count over the first)."""
    slope = float(np.polyfit(np.log(counts), np.log(costs), 1)[0])
    return slope, (costs[-1] / counts[-1]) / (costs[0] / counts[0])


#: Why the parts grow faster than the bearers (see :mod:`switchtwin.fast.wmethod`).
BEARER_GROWTH = (
    "each rail's Ritz basis holds one static shape per port dof (2 per bearer) besides "
    "its low modes, so the modes grow with the bearers: the port motion and modal loads "
    "(rhs, solve) cost ports x modes, ~B^2; the rail couples every port to every other "
    "through its flexibility, so the port-force system is dense: its LU grows as the "
    "cube of the ports and the flexibility as the ports squared times the modes, ~B^3")

SECTIONS = ("scenarios", "elements", "bearers", "time", "campaign", "profile")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true",
                        help="3 repeats, N up to 99, 3 to 12 bearers, a 100-run campaign "
                             "sample")
    parser.add_argument("--out", default="benchmarks/results.json")
    parser.add_argument("--only", nargs="*", choices=SECTIONS, default=list(SECTIONS),
                        help="run these sections only (default: all)")
    arguments = parser.parse_args(argv)
    only = set(arguments.only)
    repeats = 3 if arguments.quick else arguments.repeats
    out = Path(arguments.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # A partial run updates the sections it runs and keeps the file's others (read
    # first, so that a file that cannot be read stops the run before it starts).
    kept = (json.loads(out.read_text()) if only != set(SECTIONS) and out.exists() else {})
    design = load_design()
    output: dict = {"machine": {"cpus": os.cpu_count()}, "scenarios": {}, "scaling": {}}

    if "scenarios" in only:
        output["compilation"] = compile_times()
        print("fast-path kernels: compiled cold in {cold_compile_s:.1f} s, loaded from the "
              "cache in {cached_load_s:.2f} s".format(**output["compilation"]))
        scenarios(design, output, repeats)
    normal = load_scenario("normal")
    forward = dataclasses.replace(normal, duration=4.0, commands=normal.commands[:1])
    if only & {"elements", "bearers", "time"}:
        print("\nfast path, forward throw (4 s), cost growth:")
    if "elements" in only:
        elements(design, output, forward, repeats, arguments.quick)
    if "bearers" in only:
        bearers(design, output, forward, repeats, arguments.quick)
    if "time" in only:
        simulated_time(design, output, normal, repeats)
    if "campaign" in only:
        output["campaign"] = campaign(design, arguments.quick, out)
        c = output["campaign"]
        print(f"\ncampaign: {c['runs']} runs in {c['wall_s']:.1f} s on {c['processes']} "
              f"cores (1000 runs: {c['extrapolated_1000_runs_s']:.1f} s); "
              f"{c['throws_completed']} throws completed; table {c['table']}")
    if "profile" in only:
        output["profile"] = kernel_profile(design)
        print("kernel profile [us per call]: " + ", ".join(
            f"{k[:-3]} {v:.2f}" for k, v in output["profile"].items() if k.endswith("_us")))
        print(f"steps limited by {output['profile']['limiting_states']}")
    for key, value in output.items():
        if isinstance(value, dict) and isinstance(kept.get(key), dict):
            kept[key].update(value)
        elif value or key not in kept:
            kept[key] = value
    output = kept
    if "profile" in output and "normal" in output["scenarios"]:
        # From the file's scenarios and profile, whichever this run made.
        normal_fast = output["scenarios"]["normal"]["fast"]
        output["profile"]["normal_us_per_step"] = (
            1e6 * normal_fast["integration_wall_s"] / normal_fast["steps"])
        output["profile"]["normal_us_per_attempt"] = (
            1e6 * normal_fast["integration_wall_s"]
            / (normal_fast["steps"] + normal_fast["rejected"]))
        print(f"normal: {output['profile']['normal_us_per_step']:.1f} us per accepted "
              f"step, {output['profile']['normal_us_per_attempt']:.1f} us per attempt")
    out.write_text(json.dumps(output, indent=2, default=float))
    print(f"written: {out}")
    return 0


def scenarios(design, output: dict, repeats: int) -> None:
    """Each bundled scenario: fast and reference walls, accuracy, each W-method."""
    print(f"\n{'scenario':14s} {'fast ms':>8s} {'x real':>7s} {'reference s':>12s} "
          f"{'x real':>7s} {'ratio':>6s}  fast vs reference")
    for name in BUNDLED:
        scenario = load_scenario(name)
        system = scenario_system(design, scenario)
        fast_wall, fast = timed(lambda sc=scenario, s=system: run_scenario(design, sc, FAST,
                                                                            system=s), repeats)
        walls = [solver_wall(run_scenario(design, scenario, FAST, system=system))
                 for _ in range(repeats)]
        reference_wall, reference = timed(
            lambda sc=scenario, s=system: run_scenario(design, sc, REFERENCE, system=s),
            max(1, repeats // 3), warm_up=False)
        tight = run_scenario(design, scenario, TIGHT, system=system)
        integration = statistics.median(walls)
        reference_integration = solver_wall(reference)
        entry = {
            "simulated_s": scenario.duration,
            "fast": {"integration_wall_s": integration, "run_wall_s": fast_wall,
                     "real_time_factor": scenario.duration / integration,
                     "steps": fast.result.attrs["solver_steps"],
                     "rejected": fast.result.attrs["solver_rejected"],
                     "methods": fast.result.attrs["solver_methods"],
                     "symmetric_segments": fast.result.attrs["solver_symmetric_segments"]},
            "reference": {"integration_wall_s": reference_integration,
                          "run_wall_s": reference_wall,
                          "real_time_factor": scenario.duration / reference_integration},
            "speed_ratio_reference_over_fast": reference_integration / integration,
            "fast_vs_reference": accuracy(fast, reference),
            "reference_vs_tight": accuracy(reference, tight),
        }
        output["scenarios"][name] = entry
        diff = entry["fast_vs_reference"]
        print(f"{name:14s} {1e3 * integration:8.1f} {scenario.duration / integration:7.0f} "
              f"{reference_integration:12.2f} {scenario.duration / reference_integration:7.1f} "
              f"{entry['speed_ratio_reference_over_fast']:6.0f}  "
              f"cam {diff['max_cam_angle_difference_deg']:.4f} deg, current "
              f"{diff['max_current_difference_A']:.4f} A, settling "
              f"{1e3 * diff['settling_time_difference_s']:.1f} ms, throw "
              f"{diff['final_throw_difference_mm']:.4f} mm")
        entry["fast_by_method"] = {}
        for method in kernel_methods():
            settings = dataclasses.replace(FAST, fast=FastSettings(method=method))
            walls = [solver_wall(run_scenario(design, scenario, settings, system=system))
                     for _ in range(repeats)]
            run = run_scenario(design, scenario, settings, system=system)
            entry["fast_by_method"][method] = {
                "integration_wall_s": statistics.median(walls),
                "steps": run.result.attrs["solver_steps"],
                "rejected": run.result.attrs["solver_rejected"],
                "vs_reference": accuracy(run, reference)}
            got = entry["fast_by_method"][method]
            print(f"{'':14s} {method:8s} {1e3 * got['integration_wall_s']:6.1f} ms, "
                  f"{got['steps']:5.0f} steps ({got['rejected']:.0f} rejected), cam "
                  f"{got['vs_reference']['max_cam_angle_difference_deg']:.4f} deg, current "
                  f"{got['vs_reference']['max_current_difference_A']:.4f} A")
        self_check = entry["reference_vs_tight"]
        print(f"{'':14s} reference 1e-5 vs 1e-7: cam "
              f"{self_check['max_cam_angle_difference_deg']:.2g} deg, current "
              f"{self_check['max_current_difference_A']:.2g} A, settling "
              f"{self_check['settling_time_difference_s']:.2g} s")


def elements(design, output: dict, forward, repeats: int, quick: bool) -> None:
    output["scaling"]["elements"] = {}
    for count in (11, 33, 99) if quick else (11, 33, 99, 330):
        sized = dataclasses.replace(design, rail=dataclasses.replace(design.rail,
                                                                     n_elements=count))
        start = time.perf_counter()
        system = scenario_system(sized, forward)
        system.equilibrium()
        setup = time.perf_counter() - start
        wall, run = timed(lambda d=sized, s=system: solver_wall(
            run_scenario(d, forward, FAST, system=s)), repeats)
        steps = run_scenario(sized, forward, FAST, system=system).result.attrs[
            "solver_steps"]
        output["scaling"]["elements"][count] = {"setup_s": setup, "integration_s": run,
                                                "modes_per_rail": system.rail.n_modes,
                                                "steps": steps}
        print(f"  N = {count:4d}: set-up {setup:6.2f} s, integration {1e3 * run:6.1f} ms, "
              f"{system.rail.n_modes} modes per rail, {steps:.0f} steps")


def bearers(design, output: dict, forward, repeats: int, quick: bool) -> None:
    """Cost per step attempt and per kernel part against the bearers (all powered)."""
    table = output["scaling"]["bearers"] = {}
    for count in (3, 6, 12) if quick else (3, 6, 12, 24):
        # Every bearer powered (an unpowered one would switch the default method).
        many = with_bearers(design, count)
        powered = dataclasses.replace(forward, powered_bearers=tuple(b.name
                                                                     for b in many.bearers))
        system = scenario_system(many, powered)
        entry = {"states": system.n_states, "modes_per_rail": system.rail.n_modes,
                 "port_dofs": int(system.packed.dof_rail.size)}
        for method in kernel_methods():
            settings = dataclasses.replace(FAST, fast=FastSettings(method=method))
            _, wall = timed(lambda d=many, sc=powered, s=system, st=settings: solver_wall(
                run_scenario(d, sc, st, system=s)), repeats)
            attrs = run_scenario(many, powered, settings, system=system).result.attrs
            attempts = attrs["solver_steps"] + attrs["solver_rejected"]
            entry[method] = {"integration_s": wall, "steps": attrs["solver_steps"],
                             "attempts": attempts, "per_attempt_us": 1e6 * wall / attempts}
            print(f"  bearers {count:2d}, {method:8s}: integration {1e3 * wall:6.1f} ms, "
                  f"{attempts:.0f} step attempts, {1e6 * wall / attempts:.1f} us per attempt, "
                  f"{system.n_states} states, {system.rail.n_modes} modes per rail")
        entry["parts_us"] = kernel_profile(many, powered)
        print("    per call [us]: " + ", ".join(f"{k} {v:.2f}" for k, v in entry["parts_us"].items()
                                                if k.endswith("_us")))
        table[count] = entry
    counts = sorted(table)
    growths = {}
    keys = [k for k in table[counts[0]]["parts_us"] if k.endswith("_us")]
    for key in keys:
        growths[key[:-3]] = growth(counts, [table[c]["parts_us"][key] for c in counts])
    for method in kernel_methods():
        growths[f"{method}_per_attempt"] = growth(
            counts, [table[c][method]["per_attempt_us"] for c in counts])
    output["scaling"]["bearer_growth"] = {
        name: {"exponent": slope, f"per_bearer_{counts[-1]}_over_{counts[0]}": ratio}
        for name, (slope, ratio) in growths.items()}
    output["scaling"]["bearer_growth_why"] = BEARER_GROWTH
    print(f"  growth {counts[0]} -> {counts[-1]} bearers: exponent (fitted log-log slope, "
          f"1 = linear) and cost per bearer at {counts[-1]} over {counts[0]}:")
    for name, (slope, ratio) in growths.items():
        print(f"    {name:22s} exponent {slope:5.2f}, per bearer x{ratio:5.2f}")
    print(f"  why: {BEARER_GROWTH}")


def simulated_time(design, output: dict, normal, repeats: int) -> None:
    output["scaling"]["simulated_time"] = {}
    for trips in (1, 2, 4):
        # Round trips of 6 s each: 0 -> 180 deg at 6k + 1 s, back at 6k + 4 s.
        commands = tuple(c for k in range(trips) for c in ((6.0 * k + 1.0, np.pi),
                                                           (6.0 * k + 4.0, 0.0)))
        scenario = dataclasses.replace(normal, duration=6.0 * trips, commands=commands)
        system = scenario_system(design, scenario)
        _, wall = timed(lambda s=scenario, sy=system: solver_wall(
            run_scenario(design, s, FAST, system=sy)), repeats)
        steps = run_scenario(design, scenario, FAST, system=system).result.attrs[
            "solver_steps"]
        output["scaling"]["simulated_time"][6.0 * trips] = {"integration_s": wall,
                                                            "steps": steps}
        print(f"  simulated {6.0 * trips:4.1f} s ({trips} round trips): {1e3 * wall:6.1f} ms, "
              f"{steps:.0f} steps")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
