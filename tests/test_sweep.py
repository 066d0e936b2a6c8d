"""Sweeps: dotted names, sweep files and their errors, rows against the public API,
failed points, resuming after a kill, and an existing Dask cluster on 127.0.0.1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from switchtwin.casestudy import report_scenario
from switchtwin.cli import main
from switchtwin.design import load_design
from switchtwin.errors import InputError
from switchtwin.scenarios import load_scenario, run_scenario
from switchtwin.sweep import load_sweep, parse_sweep, read_results, run_sweep, sweep_table
from switchtwin.sweep.names import file_field, resolve
from switchtwin.sweep.spec import read_design_data
from switchtwin.sweep.store import part_files

EXAMPLES = Path(__file__).parents[1] / "examples"
FORWARD = str(EXAMPLES / "forward-throw.toml")
#: Columns compared between runs of the same points (timings and keys aside).
COMPARED = ["peak_current_A", "settling_time_s", "lift_B2_mm", "throw_B1_mm", "passed"]


def write_sweep(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(f'scenarios = ["{FORWARD}"]\n' + text)
    return path


RADII_40 = """
[[values]]
name = "bearers.B2.cam_radius_mm"
range = [55.5, 58.5]
count = 8
[[values]]
name = "bearers.B3.cam_radius_mm"
range = [46.5, 48.5]
count = 5
"""


def test_dotted_names_address_the_design_files_own_keys() -> None:
    data, _ = read_design_data("repoint")
    assert resolve(data, "bearers.B2.cam_radius_mm") == ["bearers", 1, "cam_radius_mm"]
    assert resolve(data, "bearers[1].cam_radius_mm") == ["bearers", 1, "cam_radius_mm"]
    assert resolve(data, "control.final.position_kp_per_s")[-1] == "position_kp_per_s"
    assert file_field(["bearers", 1, "cam_radius_mm"]) == "bearers[1].cam_radius_mm"
    with pytest.raises(InputError, match="'B7' under bearers should be an entry name"):
        resolve(data, "bearers.B7.cam_radius_mm")
    with pytest.raises(InputError, match="a value, not a table"):
        resolve(data, "drive")


def test_grid_and_sampled_points_cover_the_ranges() -> None:
    grid = parse_sweep({"scenarios": [FORWARD], "values": [
        {"name": "bearers.B2.cam_radius_mm", "range": [55.0, 59.0], "count": 3},
        {"name": "drive.gear_ratio", "list": [18.0, 20.0]},
        {"name": "rail.elements", "range": [11, 33], "count": 3}]})
    rows = grid.input_rows()
    assert grid.size == len(rows) == 18
    assert sorted({r["bearers.B2.cam_radius_mm"] for r in rows}) == [55.0, 57.0, 59.0]
    assert {r["rail.elements"] for r in rows} == {11, 22, 33}          # an integer field
    point = next(grid.points())
    assert point.design["bearers"][1]["cam_radius_mm"] == 55.0
    for method, count in (("lhs", 20), ("sobol", 16), ("montecarlo", 20)):
        spec = parse_sweep({"scenarios": [FORWARD], "sampling": {"method": method,
                                                                 "points": count, "seed": 3},
                            "values": [{"name": "supply.voltage_V", "range": [90.0, 130.0]},
                                       {"name": "contact.stiffness_lateral_N_per_mm",
                                        "distribution": "normal", "mean": 1e4, "std": 500.0}]})
        values = np.array([[r["supply.voltage_V"], r["contact.stiffness_lateral_N_per_mm"]]
                           for r in spec.input_rows()])
        assert values.shape == (count, 2)
        assert np.all((values[:, 0] >= 90.0) & (values[:, 0] <= 130.0))
        assert abs(values[:, 1].mean() - 1e4) < 4 * 500.0 / np.sqrt(count)
    lhs = parse_sweep({"scenarios": [FORWARD], "sampling": {"method": "lhs", "points": 10},
                       "values": [{"name": "supply.voltage_V", "range": [100.0, 110.0]}]})
    strata = np.floor([r["supply.voltage_V"] - 100.0 for r in lhs.input_rows()])
    assert sorted(strata) == list(range(10))                   # one sample per stratum


@pytest.mark.parametrize(("values", "field", "allowed"), [
    ([{"name": "bearers.B9.cam_radius_mm", "list": [50.0]}], "values[0].name",
     "'B9' under bearers should be an entry name (B1, B2, B3)"),
    ([{"name": "drive.gear_ratoi", "range": [10.0, 30.0], "count": 3}], "values[0].name",
     "'gear_ratoi' under drive should be one of"),
    ([{"name": "bearers.B2.cam_radius_mm", "range": [-5.0, 60.0], "count": 3}],
     "values[0] bearers.B2.cam_radius_mm = -5.0",
     "> 0 mm (the design's bearers[1].cam_radius_mm)"),
    ([{"name": "rail.damping.ratio_first_lateral", "range": [0.0, 1.5], "count": 2}],
     "values[0] rail.damping.ratio_first_lateral = 1.5",
     "in [0, 1) (the design's rail.damping.ratio_first_lateral)"),
    ([{"name": "drive.gear_ratio", "range": [10.0, 30.0], "count": -3}], "values[0].count",
     "an integer from 1 to 100000"),
    ([{"name": "scenario.faults[0].time_s", "list": [1.0]}], "values[0].name",
     "'faults' under the scenario's top level should be one of ['commands'"),
    ([{"name": "scenario.commands[0].time_s", "list": [1.0, 9.0]}],
     "values[0] scenario.commands[0].time_s = 9.0", "< duration_s = 4 s"),
])
def test_bad_sweep_files_end_in_one_line_naming_the_field(tmp_path, capsys, values, field,
                                                          allowed) -> None:
    from switchtwin.sweep.store import write_part

    lines = []
    for k, entry in enumerate(values):
        lines.append("[[values]]")
        lines += [f"{key} = {json.dumps(value)}" for key, value in entry.items()]
        assert k == 0
    path = write_sweep(tmp_path, "\n".join(lines) + "\n")
    out = tmp_path / "out"
    earlier = write_part(out, [{"key": "k", "point": 0, "scenario": "s", "status": "ok",
                                "error": None}])
    before = earlier.read_bytes()
    assert main(["sweep", str(path), "--out", str(out), "--serial", "--quiet"]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1, error
    assert error.startswith(f"switchtwin: error: {path}: {field}"), error
    assert allowed in error, error
    assert part_files(out) == [earlier] and earlier.read_bytes() == before


def test_a_row_holds_what_the_public_api_reports(tmp_path) -> None:
    spec = load_sweep(write_sweep(tmp_path, """
[[values]]
name = "bearers.B2.cam_radius_mm"
list = [57.0]
[[values]]
name = "supply.voltage_V"
list = [100.0]
"""))
    outcome = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    row = sweep_table(outcome).iloc[0]
    data, source = read_design_data("repoint")
    data["bearers"][1]["cam_radius_mm"] = 57.0
    data["supply"]["voltage_V"] = 100.0
    from switchtwin.design import parse_design

    report = report_scenario(run_scenario(parse_design(data, source), load_scenario(FORWARD),
                                          profiles=False))
    metrics = report.metrics
    assert row["status"] == "ok" and row["scenario"] == "forward-throw"
    assert row["peak_current_A"] == max(metrics.peak_current.values())
    assert row["lift_B2_mm"] == 1e3 * metrics.lift["B2"]
    assert row["throw_B1_mm"] == 1e3 * metrics.throw["B1"]
    assert row["passed"] == report.passed
    verdicts = {k: v for k, v in row.items() if k.startswith("ok_")}
    assert len(verdicts) == len(report.requirements)
    assert list(verdicts.values()) == [r.passed for r in report.requirements]


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path) -> None:
    # Each value alone is valid; together the clearance exceeds B3's cam radius.
    spec = load_sweep(write_sweep(tmp_path, """
metrics = ["peak_current_A"]
[[values]]
name = "cam.clearance_mm"
list = [0.5, 45.0]
[[values]]
name = "bearers.B3.cam_radius_mm"
list = [47.2, 44.0]
"""))
    outcome = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    table = sweep_table(outcome)
    assert len(table) == 4 and outcome.failed == 1
    failed = table[table["status"] == "failed"].iloc[0]
    assert failed["cam.clearance_mm"] == 45.0 and failed["bearers.B3.cam_radius_mm"] == 44.0
    assert "cam.clearance_mm" in failed["error"] and "smaller than every cam radius" in (
        failed["error"])
    ok = table[table["status"] == "ok"]
    assert ok["peak_current_A"].gt(0).all() and "lift_B2_mm" not in table   # metrics kept
    rerun = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    assert rerun.ran == 0 and rerun.done_before == 4                         # failed: done


def _stored_rows(out: Path) -> int:
    return len(read_results(out)) if part_files(out) else 0


def _sweep_command(path: Path, out: Path, *options: str) -> list[str]:
    return [sys.executable, "-m", "switchtwin", "sweep", str(path), "--out", str(out),
            "--quiet", "--no-plot", "--flush-seconds", "0", *options]


def _start_and_stop(command: list[str], out: Path, stop: signal.Signals, group: bool
                    ) -> tuple[subprocess.CompletedProcess | None, str]:
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=environment, start_new_session=True)
    deadline = time.monotonic() + 120
    while not part_files(out) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    if group:
        os.killpg(process.pid, stop)
    else:
        process.send_signal(stop)
    _, error = process.communicate(timeout=60)
    return process, error


def test_a_killed_sweep_resumes_to_exactly_its_rows(tmp_path) -> None:
    """Acceptance: 40 points, stopped part-way (Ctrl-C on Dask, then SIGKILL to the whole
    process group), rerun: exactly 40 rows, no duplicates, equal to a serial run."""
    path = write_sweep(tmp_path, RADII_40)
    spec = load_sweep(path)
    assert spec.size == 40
    out = tmp_path / "out"
    # Ctrl-C on a local Dask cluster: says how many points are done, keeps them.
    process, error = _start_and_stop(_sweep_command(path, out, "--workers", "2"), out,
                                     signal.SIGINT, group=False)
    stored = _stored_rows(out)
    assert 0 < stored < 40, f"the sweep was not stopped part-way ({stored} rows)"
    assert process.returncode == 130, error
    assert f"interrupted: {stored} of 40 points done" in error
    # SIGKILL to the driver (no chance to flush): parts already written stay whole.
    process, _ = _start_and_stop(_sweep_command(path, out, "--serial"), out,
                                 signal.SIGKILL, group=True)
    assert process.returncode == -signal.SIGKILL
    killed = _stored_rows(out)
    assert stored <= killed <= 40
    rerun = run_sweep(spec, out, workers=0, progress=False)
    assert rerun.done_before == killed and rerun.ran == 40 - killed
    table = sweep_table(rerun)
    assert len(table) == 40 and table["key"].is_unique and table["point"].is_unique
    serial = sweep_table(run_sweep(spec, tmp_path / "serial", workers=0, progress=False))
    pd.testing.assert_frame_equal(table[["point", *COMPARED]], serial[["point", *COMPARED]])
    assert not list((out / "parts").glob(".*"))             # no temporary files left


def test_an_existing_dask_cluster_on_loopback_gives_the_local_rows(tmp_path) -> None:
    """Acceptance: a scheduler and a worker started here on 127.0.0.1."""
    path = write_sweep(tmp_path, """
[sampling]
method = "lhs"
points = 6
seed = 1
[[values]]
name = "bearers.B2.cam_radius_mm"
range = [55.5, 58.5]
[[values]]
name = "drive.gear_ratio"
range = [18.0, 22.0]
""")
    spec = load_sweep(path)
    binary = Path(sys.executable).parent
    scheduler_file = tmp_path / "scheduler.json"
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    started = [subprocess.Popen([str(binary / "dask"), "scheduler", "--host", "127.0.0.1",
                                 "--port", "0", "--no-dashboard", "--scheduler-file",
                                 str(scheduler_file)], env=environment,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        started.append(subprocess.Popen(
            [str(binary / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1",
             "--no-dashboard", "--host", "127.0.0.1"], env=environment,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        remote = run_sweep(spec, tmp_path / "remote", scheduler=address, progress=False)
    finally:
        for process in reversed(started):
            process.terminate()
        for process in started:
            process.wait(timeout=30)
    assert remote.workers == 1 and remote.ran == 6
    local = run_sweep(spec, tmp_path / "local", workers=0, progress=False)
    remote_table, local_table = sweep_table(remote), sweep_table(local)
    assert list(remote_table["key"]) == list(local_table["key"])
    pd.testing.assert_frame_equal(remote_table[["point", *COMPARED]],
                                  local_table[["point", *COMPARED]])


def test_campaign_points_are_the_batchs_cases() -> None:
    from switchtwin.batch import fault_campaign
    from switchtwin.sweep.campaign import campaign_points

    cases = fault_campaign(load_design(), fault_times=5, perturbed=4)
    points = campaign_points("repoint", fault_times=5, perturbed=4)
    assert [p.inputs["run"] for p in points] == [c.label for c in cases]
    for point, case in zip(points, cases, strict=True):
        faults = point.scenarios[0].data.get("faults", [])
        assert [f["time_s"] for f in faults] == [f.time for f in case.scenario.faults]
        if not faults:
            assert point.design["drive"]["resistance_ohm"] == pytest.approx(
                case.design.drive.resistance, rel=1e-12)
            assert 1e3 * point.design["contact"]["stiffness_lateral_N_per_mm"] == (
                pytest.approx(case.design.contact.stiffness_lateral, rel=1e-12))


def test_campaign_command_resumes_its_sweep(tmp_path, capsys) -> None:
    arguments = ["campaign", "--fault-times", "2", "--perturbed", "1", "--processes", "1",
                 "--out", str(tmp_path), "--quiet"]
    assert main(arguments) == 0
    first = (tmp_path / "campaign.csv").read_text()
    assert len(first.splitlines()) == 1 + 19
    assert main(arguments) == 0
    assert "0 run now" in capsys.readouterr().out
    assert (tmp_path / "campaign.csv").read_text() == first


def test_morris_finds_the_radius_and_not_a_brake_that_is_off(tmp_path) -> None:
    """With brake = false the brake torque cannot act: its elementary effects are 0."""
    from switchtwin.sweep.sensitivity import run_sensitivity

    path = write_sweep(tmp_path, """
[[values]]
name = "bearers.B2.cam_radius_mm"
range = [56.0, 58.0]
[[values]]
name = "drive.brake_torque_Nm"
range = [1.0, 3.0]
[sensitivity]
method = "morris"
metrics = ["peak_current_A", "lift_B2_mm"]
trajectories = 3
""")
    report = run_sensitivity(path, tmp_path / "out", workers=0, progress=False)
    peak, lift = report.indices["peak_current_A"], report.indices["lift_B2_mm"]
    assert peak["names"] == ["bearers.B2.cam_radius_mm", "drive.brake_torque_Nm"]
    assert peak["mu_star"][0] > 1.0 and peak["mu_star"][1] == 0.0
    # Lift at B2 is near linear in B2's radius: SALib's elementary effect (per unit of
    # the normalised range) is the end-to-end change, by two direct runs.
    from switchtwin.design import parse_design

    lifts = []
    for radius in (56.0, 58.0):
        data, source = read_design_data("repoint")
        data["bearers"][1]["cam_radius_mm"] = radius
        run = run_scenario(parse_design(data, source), load_scenario(FORWARD), profiles=False)
        lifts.append(1e3 * report_scenario(run).metrics.lift["B2"])
    assert lift["mu"][0] == pytest.approx(lifts[1] - lifts[0], rel=0.05)
    assert lift["mu_star"][0] == pytest.approx(lift["mu"][0], rel=1e-9)     # one sign
    assert (tmp_path / "out" / "sensitivity.png").stat().st_size > 10_000
    data = json.loads((tmp_path / "out" / "sensitivity.json").read_text())
    assert data["method"] == "morris" and data["points"] == 3 * 3


def test_optimise_writes_a_runnable_design_better_than_the_bundled_one(tmp_path) -> None:
    from switchtwin.sweep.optimise import run_optimisation

    path = write_sweep(tmp_path, """
[[values]]
name = "bearers.B2.cam_radius_mm"
range = [55.5, 58.5]
[[values]]
name = "bearers.B3.cam_radius_mm"
range = [46.5, 49.5]
[optimise]
metric = "peak_current_A"
maxiter = 2
popsize = 3
""")
    report = run_optimisation(path, tmp_path / "out", workers=0, progress=False)
    assert report.best is not None and report.best_value < report.reference_value
    design = load_design(tmp_path / "out" / "best_design.toml")
    assert design.bearer("B2").cam_radius == pytest.approx(
        1e-3 * report.best["bearers.B2.cam_radius_mm"], rel=1e-12)
    rerun = report_scenario(run_scenario(design, load_scenario(FORWARD), profiles=False))
    assert rerun.passed
    assert max(rerun.metrics.peak_current.values()) == pytest.approx(report.best_value,
                                                                     rel=1e-9)
    replay = run_optimisation(path, tmp_path / "out", workers=0, progress=False)
    assert replay.best == report.best                       # replayed from the store


def test_toml_writer_round_trips_the_bundled_design() -> None:
    import tomllib

    from switchtwin.sweep.toml_out import dumps

    data, _ = read_design_data("repoint")
    data["extra"] = {"inf": float("inf"), "quoted key": "a \"b\"", "list": [1, 2.5, True]}
    assert tomllib.loads(dumps(data, "header\nlines")) == data


def test_pareto_mask_is_the_non_dominated_set() -> None:
    from switchtwin.sweep.figures import pareto_mask

    rng = np.random.default_rng(0)
    a, b = rng.random(60), rng.random(60)
    mask = pareto_mask(a, b)
    for k in range(60):
        dominated = any(a[j] <= a[k] and b[j] <= b[k] and (a[j] < a[k] or b[j] < b[k])
                        for j in range(60))
        assert mask[k] == (not dominated)
    assert mask[np.argmin(a)] and mask[np.argmin(b)]


def test_radii_example_beats_the_bundled_peak_current(tmp_path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("radii_sweep", EXAMPLES / "radii_sweep.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    best, bundled = module.main(tmp_path, plot=True, workers=0)
    assert best < 0.7 * bundled
    assert (tmp_path / "radii_map.png").stat().st_size > 10_000


def test_series_are_kept_one_run_per_file_on_request(tmp_path) -> None:
    import xarray as xr

    spec = load_sweep(write_sweep(tmp_path, """
series = true
[[values]]
name = "supply.voltage_V"
list = [100.0, 110.0]
"""))
    outcome = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    for _, row in sweep_table(outcome).iterrows():
        with xr.open_dataset(tmp_path / "out" / "series" / f"{row['key']}.nc",
                             engine="scipy") as dataset:
            assert float(abs(dataset["current"]).max()) == pytest.approx(
                row["peak_current_A"], rel=1e-12)


def test_campaign_as_a_sweep_gives_the_batchs_rows(tmp_path) -> None:
    """Runs sharing a switch (same design and commands, other fault times) match
    the batch, which shares it the same way, and a fresh run of each."""
    from switchtwin.batch import fault_campaign, run_batch, summarise
    from switchtwin.simulate import SolverSettings
    from switchtwin.sweep import plan, run_tasks
    from switchtwin.sweep.campaign import campaign_points, summaries

    points = campaign_points("repoint", fault_times=2, perturbed=1)
    picked = [points[k] for k in (0, 1, 16, 17, 18)]          # B1M1 x 2, B3 x 2, perturbed
    tasks, total, done, keys = plan(picked, tmp_path)
    outcome = run_tasks(tasks, tmp_path, total, done, workers=0, progress=False)
    outcome.keys = keys
    rows = summaries(sweep_table(outcome))
    cases = fault_campaign(load_design(), fault_times=2, perturbed=1)
    cases = [c for c in cases if c.label in {p.inputs["run"] for p in picked}]
    batch = {r.label: r for r in run_batch(cases, processes=1)}
    fresh = {c.label: summarise(c, SolverSettings()) for c in cases[:1]}
    assert len(rows) == 5
    for row in rows:
        assert row.peak_current == pytest.approx(batch[row.label].peak_current, rel=1e-6)
        assert row.throw_mm == pytest.approx(batch[row.label].throw_mm, abs=1e-6)
        assert row.throw_completed == batch[row.label].throw_completed
        if row.label in fresh:
            assert row.peak_current == pytest.approx(fresh[row.label].peak_current, rel=1e-6)


def test_energy_and_torque_metrics_are_the_runs_ledger_and_each_motors_constant(
        tmp_path) -> None:
    """Energy metrics equal the public API's ledger of the same run; motor torques use
    each drive's own K_T (repoint-single-drive: a weaker motor at B3)."""
    path = tmp_path / "energy.toml"
    path.write_text(f"""design = "repoint-single-drive"
scenarios = ["{FORWARD}"]
metrics = ["peak_motor_torque_Nm", "rms_motor_torque_Nm", "energy_*"]
[[values]]
name = "supply.voltage_V"
list = [100.0]
""")
    outcome = run_sweep(load_sweep(path), tmp_path / "out", workers=0, progress=False)
    row = sweep_table(outcome).iloc[0]
    data, source = read_design_data("repoint-single-drive")
    data["supply"]["voltage_V"] = 100.0
    from switchtwin.design import parse_design

    design = parse_design(data, source)
    run = run_scenario(design, load_scenario(FORWARD), profiles=False)
    ledger = run.result.energy()
    assert row["energy_drawn_J"] == pytest.approx(ledger.drawn, rel=1e-12)
    assert row["energy_net_J"] == pytest.approx(ledger.supplied, rel=1e-12)
    assert row["energy_copper_J"] == pytest.approx(ledger.total("copper"), rel=1e-12)
    assert 0.0 < row["energy_copper_J"] < row["energy_drawn_J"]
    constants = {d: design.drive_parameters(d).torque_constant for d in run.result.drives}
    assert len(set(constants.values())) > 1
    currents = {d: run.result.signal("current", drive=d) for d in run.result.drives}
    assert row["peak_motor_torque_Nm"] == pytest.approx(
        max(constants[d] * np.abs(currents[d]).max() for d in currents), rel=1e-12)
    assert row["rms_motor_torque_Nm"] == pytest.approx(
        max(constants[d] * np.sqrt(np.mean(currents[d] ** 2)) for d in currents), rel=1e-12)
    assert "rise_time_s" not in row.index


def test_local_workers_keep_the_memory_they_free() -> None:
    """Dask's nannies make glibc return every freed block over 64 kB, so a run's states
    were page-faulted in afresh at every point (5 ms of system time a point): a
    LocalCluster's workers start with a heap that keeps them, and a worker started
    elsewhere sets the same through mallopt."""
    from switchtwin.sweep.engine import QUIET_CLUSTER, WORKER_MALLOC, dask_client
    from switchtwin.sweep.evaluate import keep_freed_memory

    def config():
        import dask

        return {key: dask.config.get(key) for key in QUIET_CLUSTER}

    with dask_client(workers=1) as client:
        seen = client.run(lambda: {name: os.environ.get(name) for name in WORKER_MALLOC})
        # Dask's house-keeping slowed on the workers (their configuration) and the
        # scheduler (made under it, in this process: its event loop's tick) alike.
        assert list(client.run(config).values()) == [QUIET_CLUSTER]
        ticks = [client.run_on_scheduler(lambda dask_scheduler: dask_scheduler._tick_interval),
                 *client.run(lambda dask_worker: dask_worker._tick_interval).values()]
        assert ticks == [1.0, 1.0]                            # [s], 0.02 by default
    assert list(seen.values()) == [WORKER_MALLOC]
    assert int(WORKER_MALLOC["MALLOC_MMAP_THRESHOLD_"]) >= 16 * 2**20   # > normal's states
    if sys.platform.startswith("linux"):
        assert keep_freed_memory()
