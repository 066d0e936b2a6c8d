"""Benchmarks of design exploration (not tests): sweeps through the sweep engine.

    .venv/bin/python benchmarks/sweep.py [--points 10000] [--workers N]
                                         [--skip-campaign] [--skip-kill] [--cli]
                                         [--out benchmarks/sweep.json]

Prints and writes JSON with:

- point cost on one core, in this process: a new design per point on the ``normal``
  scenario, split into parsing the design, building the switch (``scenario_system``),
  ``run_scenario`` and ``report_scenario`` (medians of 30 points after a warm-up);
- ``--points`` points of ``normal``, each a new design (Monte Carlo over the contact's
  lateral stiffness), through ``run_sweep`` on a LocalCluster of ``--workers`` (default:
  every core): wall time with the cluster's start-up, and points per second per core;
- the 1000-run fault campaign as a sweep (``campaign_points`` through the engine), and
  the same campaign through ``switchtwin.batch.run_batch`` (a process pool) to compare;
- kill and resume: ``switchtwin sweep`` of 1000 forward throws in a subprocess, stopped
  by SIGTERM (handled as Ctrl-C) once two parts are stored; what it stored and said, and the rerun's
  count and time;
- ``--cli``: the issue's 10,000 new designs of ``normal`` as a user runs them,
  ``switchtwin sweep benchmarks/normal-10000.toml --out TMP --quiet`` in a subprocess:
  its wall time, the engine's own (what it prints), and the CPU time and largest
  resident set of it and its workers (``getrusage`` of the children).

A run keeps the sections of ``--out`` it does not make (``--skip-*``, no ``--cli``).
Timings are wall-clock on a shared 2-core machine (the load average is recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
FORWARD = ROOT / "examples" / "forward-throw.toml"


def write_spec(folder: Path, scenario: str, points: int, seed: int = 0) -> Path:
    path = folder / f"bench-{scenario.replace('/', '_').replace('.', '_')}-{points}.toml"
    path.write_text(f"""
scenarios = [{json.dumps(scenario)}]
metrics = ["peak_current_A", "settling_time_s", "throw_*"]
[sampling]
method = "montecarlo"
points = {points}
seed = {seed}
[[values]]
name = "contact.stiffness_lateral_N_per_mm"
range = [9000.0, 11000.0]
""")
    return path


def point_cost(samples: int = 30) -> dict[str, float]:
    from switchtwin.casestudy import report_scenario
    from switchtwin.design import parse_design
    from switchtwin.fast import compile_kernels
    from switchtwin.scenarios import load_scenario, run_scenario, scenario_system
    from switchtwin.sweep.spec import read_design_data

    compile_kernels()
    scenario = load_scenario("normal")
    data, source = read_design_data("repoint")
    parts: dict[str, list[float]] = {"parse_design": [], "scenario_system": [],
                                     "run_scenario": [], "report_scenario": []}
    cpu: list[float] = []
    for k in range(samples + 1):
        data["contact"]["stiffness_lateral_N_per_mm"] = 9000.0 + 50.0 * k
        clock, start_cpu = time.perf_counter(), time.process_time()
        design = parse_design(data, source)
        t1 = time.perf_counter()
        system = scenario_system(design, scenario)
        t2 = time.perf_counter()
        run = run_scenario(design, scenario, system=system, profiles=False)
        t3 = time.perf_counter()
        report_scenario(run)
        t4 = time.perf_counter()
        if k:                                   # the first run of a process is a warm-up
            cpu.append(time.process_time() - start_cpu)
            for name, seconds in zip(parts, (t1 - clock, t2 - t1, t3 - t2, t4 - t3),
                                     strict=True):
                parts[name].append(seconds)
    result = {f"{name}_ms": 1e3 * statistics.median(values) for name, values in parts.items()}
    result["point_ms"] = sum(result.values())
    result["point_cpu_ms"] = 1e3 * statistics.median(cpu)
    return result


def _process_cpu() -> float:
    import psutil

    times = psutil.Process().cpu_times()
    return times.user + times.system


def normal_sweep(folder: Path, points: int, workers: int | None) -> dict[str, float]:
    from switchtwin.sweep import dask_client, load_sweep, run_sweep, sweep_table

    spec = load_sweep(write_spec(folder, "normal", points))
    clock, driver = time.perf_counter(), _process_cpu()
    with dask_client(workers=workers) as client:
        started = time.perf_counter() - clock
        before = sum(client.run(_process_cpu).values())
        outcome = run_sweep(spec, folder / "normal-store", client=client, progress=True)
        worker_cpu = sum(client.run(_process_cpu).values()) - before
    wall = time.perf_counter() - clock
    driver = _process_cpu() - driver
    assert outcome.ran == points and outcome.failed == 0
    table = sweep_table(outcome)
    return {"points": points, "workers": outcome.workers, "wall_s": wall,
            "cluster_start_s": started, "engine_wall_s": outcome.wall_s,
            "points_per_s": points / wall,
            "points_per_s_per_core": points / wall / outcome.workers,
            "worker_run_s_median": float(table["run_s"].median()),
            "worker_cpu_s_median": float(table["cpu_s"].median()),
            "worker_process_cpu_per_point_ms": 1e3 * worker_cpu / points,
            "driver_cpu_per_point_ms": 1e3 * driver / points,
            "points_per_cpu_s": points / (worker_cpu + driver),
            "parts": len(outcome.parts)}


def campaign(folder: Path, workers: int | None) -> dict[str, float]:
    from switchtwin.batch import fault_campaign, run_batch
    from switchtwin.design import load_design
    from switchtwin.sweep import dask_client, plan, run_tasks
    from switchtwin.sweep.campaign import campaign_points

    points = campaign_points()
    clock, driver = time.perf_counter(), _process_cpu()
    with dask_client(workers=workers) as client:
        before = sum(client.run(_process_cpu).values())
        tasks, total, done, _ = plan(points, folder / "campaign-store")
        outcome = run_tasks(tasks, folder / "campaign-store", total, done, client=client,
                            progress=True)
        worker_cpu = sum(client.run(_process_cpu).values()) - before
    sweep_wall = time.perf_counter() - clock
    driver = _process_cpu() - driver
    cases = fault_campaign(load_design())
    clock = time.perf_counter()
    rows = run_batch(cases, processes=workers)
    batch_wall = time.perf_counter() - clock
    return {"runs": len(points), "workers": outcome.workers, "sweep_wall_s": sweep_wall,
            "sweep_points_per_s_per_core": len(points) / sweep_wall / outcome.workers,
            "failed": outcome.failed, "points_per_cpu_s": len(points) / (worker_cpu + driver),
            "batch_wall_s": batch_wall, "batch_runs": len(rows)}


def kill_resume(folder: Path, points: int = 1000) -> dict[str, object]:
    from switchtwin.sweep import load_sweep, read_results, run_sweep

    spec_path = write_spec(folder, str(FORWARD), points, seed=1)
    out = folder / "kill-store"
    command = [sys.executable, "-m", "switchtwin", "sweep", str(spec_path), "--out", str(out),
               "--quiet", "--no-plot"]
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=environment)
    parts = out / "parts"
    clock = time.perf_counter()
    while process.poll() is None and len(list(parts.glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)      # as Ctrl-C (SIGINT is ignored in background jobs)
    _, error = process.communicate(timeout=120)
    stopped_after = time.perf_counter() - clock
    stored = len(read_results(out))
    clock = time.perf_counter()
    rerun = run_sweep(load_sweep(spec_path), out, workers=0, progress=False)
    return {"points": points, "stopped_after_s": stopped_after, "exit_code": process.returncode,
            "message": error.strip().splitlines()[-1] if error.strip() else "",
            "stored_when_stopped": stored, "rerun_skipped": rerun.done_before,
            "rerun_ran": rerun.ran, "rerun_s": time.perf_counter() - clock,
            "rows_after_rerun": len(read_results(out))}


def cli_sweep(folder: Path) -> dict[str, object]:
    """``switchtwin sweep benchmarks/normal-10000.toml`` as a user runs it (module doc)."""
    import re
    import resource

    spec = ROOT / "benchmarks" / "normal-10000.toml"
    command = [str(Path(sys.executable).with_name("switchtwin")), "sweep", str(spec),
               "--out", str(folder / "normal-10000"), "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    clock = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - clock
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    found = re.search(r"(\d+) run now in ([0-9.]+) s on (\d+) workers", done.stdout)
    failed = re.search(r"; (\d+) failed", done.stdout)
    points = int(found.group(1))
    return {"points": points, "wall_s": wall, "engine_wall_s": float(found.group(2)),
            "workers": int(found.group(3)), "points_per_s": points / wall,
            "failed": int(failed.group(1)) if failed else None,
            "user_cpu_s": after.ru_utime - before.ru_utime,
            "system_cpu_s": after.ru_stime - before.ru_stime,
            "max_rss_kB": after.ru_maxrss,
            "command": "switchtwin sweep benchmarks/normal-10000.toml --out DIR --quiet"}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--skip-campaign", action="store_true")
    parser.add_argument("--skip-kill", action="store_true")
    parser.add_argument("--cli", action="store_true",
                        help="also time switchtwin sweep of benchmarks/normal-10000.toml")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "sweep.json"))
    arguments = parser.parse_args(argv)
    out = Path(arguments.out)
    kept = json.loads(out.read_text()) if out.exists() else {}
    results: dict[str, object] = {"load_average_start": os.getloadavg()}
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        results["point_cost_one_core"] = cost = point_cost()
        print("one core, new design per point (normal): " + ", ".join(
            f"{k} {v:.1f}" for k, v in cost.items()), flush=True)
        results["normal_sweep"] = sweep = normal_sweep(folder, arguments.points,
                                                       arguments.workers)
        print(f"normal sweep: {sweep['points']} points in {sweep['wall_s']:.1f} s on "
              f"{sweep['workers']} workers: {sweep['points_per_s']:.1f} points/s, "
              f"{sweep['points_per_s_per_core']:.1f} per core; in a worker a point takes "
              f"{1e3 * sweep['worker_run_s_median']:.0f} ms wall, "
              f"{1e3 * sweep['worker_cpu_s_median']:.0f} ms CPU (medians); CPU per point: "
              f"workers {sweep['worker_process_cpu_per_point_ms']:.1f} ms, driver and "
              f"scheduler {sweep['driver_cpu_per_point_ms']:.1f} ms "
              f"({sweep['points_per_cpu_s']:.1f} points per CPU second)", flush=True)
        if not arguments.skip_campaign:
            results["campaign"] = runs = campaign(folder, arguments.workers)
            print(f"campaign as a sweep: {runs['runs']} runs in {runs['sweep_wall_s']:.1f} s "
                  f"({runs['sweep_points_per_s_per_core']:.1f} per s per core, "
                  f"{runs['points_per_cpu_s']:.1f} per CPU second); run_batch: "
                  f"{runs['batch_wall_s']:.1f} s", flush=True)
        if not arguments.skip_kill:
            results["kill_resume"] = kill = kill_resume(folder)
            print(f"kill and resume: stopped after {kill['stopped_after_s']:.1f} s with "
                  f"{kill['stored_when_stopped']} of {kill['points']} stored "
                  f"({kill['message']!r}); rerun skipped {kill['rerun_skipped']}, ran "
                  f"{kill['rerun_ran']} in {kill['rerun_s']:.1f} s -> "
                  f"{kill['rows_after_rerun']} rows", flush=True)
        if arguments.cli:
            results["normal_10000_cli"] = cli = cli_sweep(folder)
            print(f"switchtwin sweep of {cli['points']} normal points: {cli['wall_s']:.1f} s "
                  f"({cli['engine_wall_s']:.1f} s in the engine, {cli['points_per_s']:.1f} "
                  f"points/s), {cli['user_cpu_s']:.1f} s user and {cli['system_cpu_s']:.1f} "
                  f"s system CPU, {cli['failed']} failed", flush=True)
    results["load_average_end"] = os.getloadavg()
    if "kill_resume" in results:
        kept.pop("kill_resume_note", None)          # a note on an earlier measurement
    out.write_text(json.dumps({**kept, **results}, indent=2))
    print(f"written: {arguments.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
