"""The command line: a thin layer over the library that parses and prints."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path

from switchtwin.errors import InputError, SwitchtwinError, UsageError
from switchtwin.results import write_atomic
from switchtwin.threads import limited

DESCRIPTION = """\
switchtwin: a simulation twin of railway track switches.

Commands:
  run        the main job: run the case-study scenarios (normal, single-bearer,
             bearer1-fails) on a design, check the requirements, compare with the
             source paper, write figures and results
  margins    stability margins of a drive's position loop (linearisation and a
             nonlinear frequency sweep), with Bode and Nichols charts
  campaign   a fault campaign (every single-motor and single-bearer power loss at
             many times, perturbed fault-free runs) on every core, one table row per run
  sweep      run a sweep file: any design or scenario values on a grid or sampled,
             on Dask (local or an existing cluster), resumable, one Parquet row per run
  sensitivity  Morris screening or Sobol indices of metrics to a sweep file's values
  optimise   minimise a metric over a sweep file's values, every requirement holding;
             writes the best design as a design file
  tune       design the cascaded PI gains (current, speed, position) and print
             them as the design file's [control] tables
  validate   FE-Rail validation against closed forms and the source paper
  serve      the interactive twin in the browser: edit the design, see the throw
  fmu        export the switch as an FMI 2.0 co-simulation FMU (pythonfmu), for
             Simulink, Modelica tools and any FMI host

A DESIGN is "repoint" (bundled) or the path of a design TOML file; a SCENARIO is
"normal", "single-bearer", "bearer1-fails" or the path of a scenario TOML file.
Run "switchtwin COMMAND --help" for a command's options.
"""

SCENARIO_FIGURES = {"normal": "fig10_normal", "single-bearer": "fig11_single_bearer",
                    "bearer1-fails": "fig12_bearer1_fails"}


def _validate(arguments: argparse.Namespace) -> int:
    from switchtwin.design import load_design
    from switchtwin.report import render_validation, validation_to_dict
    from switchtwin.validation import validate_rail

    design = load_design(arguments.design)
    report = validate_rail(design)
    figure_path = None
    if not arguments.no_plot:
        from switchtwin.plots import rail_validation_figure

        figure_path = Path(arguments.out) / "fe_rail_validation.png"
        figure = rail_validation_figure(report)
        write_atomic(figure_path, lambda name: figure.savefig(name, dpi=130, format="png"))
    if arguments.json:
        data = validation_to_dict(report)
        data["figure"] = None if figure_path is None else str(figure_path)
        print(json.dumps(data, indent=2))
    else:
        print(render_validation(report))
        if figure_path is not None:
            print(f"\nFigure written: {figure_path}")
    return 0


def _save_figure(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    write_atomic(path, lambda name: figure.savefig(name, dpi=120, format="png"))
    plt.close(figure)
    return path


def terminal_width() -> int:
    """The width to wrap printed text to: $COLUMNS, else the terminal's where standard
    output is one, else 100 (a pipe, a file); kept within 60-160 columns."""
    from switchtwin.report import DEFAULT_WIDTH

    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit():
        width = int(columns)
    elif sys.stdout.isatty():
        width = shutil.get_terminal_size((DEFAULT_WIDTH, 24)).columns
    else:
        width = DEFAULT_WIDTH
    return min(max(width, 60), 160)


def _run(arguments: argparse.Namespace) -> int:
    from switchtwin.casestudy import run_case_study, stage_failure
    from switchtwin.design import load_design
    from switchtwin.fast import FastSettings
    from switchtwin.report import (
        DEFAULT_WIDTH,
        case_study_to_dict,
        figure_title,
        render_brief,
        render_case_study,
        render_html,
        wrap_lines,
    )
    from switchtwin.conventional import is_conventional
    from switchtwin.scenarios import BUNDLED, CONVENTIONAL, load_scenario
    from switchtwin.simulate import SolverSettings

    design = load_design(arguments.design)
    names = arguments.scenario or list(CONVENTIONAL if is_conventional(design) else BUNDLED)
    scenarios = [load_scenario(name) for name in names]
    if arguments.check_accuracy is not None and not arguments.check_accuracy > 1.0:
        raise InputError("--check-accuracy", arguments.check_accuracy,
                         "a factor > 1 (how many times tighter the rerun's tolerances are)")
    fast = FastSettings(method=arguments.method, rtol=arguments.fast_rtol,
                        atol_scale=arguments.fast_atol_scale)
    settings = SolverSettings(rtol=arguments.rtol, output_step=arguments.output_step,
                              path=arguments.path, fast=fast)
    if arguments.path == "fast" and not arguments.json:
        from switchtwin.fast import compile_kernels

        print(f"fast-path kernels ready in {compile_kernels():.2f} s (compiled once per "
              f"machine, then loaded from Numba's cache)", file=sys.stderr, flush=True)
    study = run_case_study(design, scenarios, settings, sweep=not arguments.no_sweep,
                           controllers=not arguments.scenario, brake_variant=True)
    if arguments.assumed_sensitivity:
        from switchtwin.casestudy import assumed_sensitivity

        study = dataclasses.replace(study, sensitivity=assumed_sensitivity(
            arguments.design, names, settings))
    out = Path(arguments.out)
    written, failures = [], list(study.failures)
    figures: list[tuple[str, Path]] = []        # (title, file) of each figure written

    def attempt(scenario: str | None, stage: str, work) -> None:
        """Write one file; a failure is reported with its scenario and stage, and the
        other files are still written."""
        try:
            written.append(work())
        except Exception as error:              # one file's failure: the run goes on
            failures.append(stage_failure(scenario, stage, error))

    runs = [(report, report.run.scenario.name) for report in study.scenarios]
    if study.brake_failure:
        runs.append((study.brake_failure, study.brake_failure.run.scenario.name + "-brake"))
    for report, name in runs:
        result = report.run.result
        for suffix, write in (("csv", result.to_csv), ("nc", result.to_netcdf),
                              ("mat", result.to_mat)):
            path = out / "results" / f"{name}.{suffix}"
            attempt(name, f"export {path.name}", lambda w=write, p=path: w(p))
    if not arguments.no_plot:
        from switchtwin import plots

        def figure(scenario: str | None, stem: str, title: str, draw) -> None:
            def work() -> Path:
                path = _save_figure(draw(), out / f"{stem}.png")
                figures.append((title, path))
                return path

            attempt(scenario, f"figure {stem}.png", work)

        for report, name in runs:
            scenario = report.run.scenario
            stem = SCENARIO_FIGURES.get(scenario.name, f"fig_{scenario.name}")
            if report is study.brake_failure:
                stem += "_brake"
            title = figure_title(study, report)
            figure(name, stem, title, lambda r=report, t=title: plots.run_figure(
                r.run.result, t, plots.run_marks(r)))
        if study.controllers:
            drive = study.design.drive_names[0]
            figure(None, "fig08_controllers",
                   f"{study.design.name}: each controller on the forward throw, {drive}",
                   lambda: plots.controllers_figure(study.controllers, drive,
                                                    study.design.name))
        if study.margins is not None:
            figure(None, "fig09_margins",
                   f"{study.design.name}: loop of {study.margins.drive}'s position "
                   f"controller, cams at {study.margins.angle_deg:g} deg",
                   lambda: plots.margins_figure(study.margins))
    study = dataclasses.replace(study, failures=tuple(failures))
    reported: list = []                          # a scenario's section that cannot be made
    text = render_case_study(study, reported)
    data = case_study_to_dict(study, reported)
    failures += [f for f in reported if f not in failures]
    width = terminal_width()
    if arguments.verbose:                        # the full report, at this width
        shown = text if width == DEFAULT_WIDTH else render_case_study(study, [], width)
    else:
        shown = render_brief(study, reported, width)
    data["files"] = [str(path) for path in written]
    if arguments.check_accuracy is not None:
        from switchtwin.accuracy import check_accuracy, describe

        checks = []
        for report in study.scenarios:
            try:
                checks.append(check_accuracy(report.run, settings, arguments.check_accuracy))
            except Exception as error:           # one check's failure: the others go on
                failures.append(stage_failure(report.run.scenario.name, "accuracy check",
                                              error))
        data["accuracy"] = [dataclasses.asdict(check) for check in checks]
        accuracy = ["", "Accuracy (each run again at tighter tolerances):",
                    *("  " + describe(check) for check in checks)]
        text += "\n" + "\n".join(wrap_lines(accuracy, DEFAULT_WIDTH))
        shown += "\n" + "\n".join(wrap_lines(accuracy, width))
    attempt(None, "export report.txt",
            lambda: write_atomic(out / "report.txt", lambda name: Path(name).write_text(text)))
    attempt(None, "export report.json", lambda: write_atomic(
        out / "report.json", lambda name: Path(name).write_text(json.dumps(data, indent=2))))
    attempt(None, "export report.html", lambda: write_atomic(
        out / "report.html", lambda name: Path(name).write_text(render_html(
            study, text, [(title, path.read_bytes()) for title, path in figures],
            failures))))
    if arguments.json:
        print(json.dumps(data, indent=2))
    else:
        print(shown)
        if not arguments.verbose:
            print("\n" + "\n".join(wrap_lines([
                f"The full detail (every requirement of every move, the live loops, the "
                f"energy ledgers, the notes) is in {out}/report.txt, report.html (with the "
                f"figures) and report.json; --verbose prints it."], width)))
        print("\n" + "\n".join(wrap_lines([f"Written to {out}/: " + ", ".join(
            str(p.relative_to(out)) for p in written)], width)))
    for failure in failures:
        print(f"switchtwin: error: {failure.describe()}", file=sys.stderr)
    if any(failure.bad_input for failure in failures):
        return 2
    return 0 if study.passed and not failures else 1


def _margins(arguments: argparse.Namespace) -> int:
    from switchtwin.casestudy import margin_report
    from switchtwin.design import load_design

    design = load_design(arguments.design)
    if arguments.drive not in design.drive_names:
        raise InputError("--drive", arguments.drive, f"one of {list(design.drive_names)}")
    report = margin_report(design, sweep=not arguments.no_sweep, drive=arguments.drive,
                           angle_deg=arguments.angle)
    data = {"drive": report.drive, "angle_deg": report.angle_deg,
            "linear": dataclasses.asdict(report.linear),
            "sweep": None if report.sweep is None else dataclasses.asdict(report.sweep)}
    if not arguments.no_plot:
        from switchtwin.plots import margins_figure

        data["figure"] = str(_save_figure(margins_figure(report),
                                          Path(arguments.out) / "fig09_margins.png"))
    if arguments.json:
        print(json.dumps(data, indent=2))
        return 0
    for route in ("linear", "sweep"):
        m = data[route]
        if m is not None:
            print(f"{route:>7}: gain margin {m['gain_margin_db']:.2f} dB at "
                  f"{m['phase_crossover']:.1f} rad/s, phase margin {m['phase_margin_deg']:.2f} "
                  f"deg at {m['gain_crossover']:.3f} rad/s")
    print("  paper: gain margin 38.8 dB, phase margin 88.6 deg")
    if "figure" in data:
        print(f"Figure written: {data['figure']}")
    return 0


def _workers(arguments: argparse.Namespace, name: str = "--workers") -> int | None:
    from switchtwin.errors import require_int_range

    if getattr(arguments, "serial", False):
        return 0
    count = getattr(arguments, name.strip("-"))
    return None if count is None else require_int_range(name, count, 1, 4096)


def _interrupted(outcome) -> str:
    return (f"interrupted: {outcome.done} of {outcome.points} points done and stored in "
            f"{outcome.out}/parts ({outcome.in_flight_lost} in flight lost); rerun the same "
            f"command to go on")


def _campaign(arguments: argparse.Namespace) -> int:
    from switchtwin.batch import failure_windows, write_table
    from switchtwin.design import load_design
    from switchtwin.sweep import plan, run_tasks, sweep_table
    from switchtwin.sweep.campaign import campaign_points, summaries

    design = load_design(arguments.design)
    points = campaign_points(arguments.design, arguments.fault_times, arguments.perturbed,
                             arguments.seed, arguments.spread)
    workers = _workers(arguments, "--processes")
    if workers == 1 and arguments.scheduler is None:
        workers = 0                                  # one process: run here
    store = Path(arguments.out) / "campaign"
    tasks, total, done, runs = plan(points, store)
    quiet = arguments.quiet or arguments.json
    outcome = run_tasks(tasks, store, total, done, scheduler=arguments.scheduler,
                        workers=workers, progress=not quiet)
    outcome.runs = runs
    if outcome.interrupted:
        print(f"switchtwin: {_interrupted(outcome)}", file=sys.stderr)
        return 130
    wall = outcome.wall_s
    rows = summaries(sweep_table(outcome), design.bearers[0].name)
    table = write_table(rows, Path(arguments.out) / "campaign.csv")
    completed = sum(r.throw_completed for r in rows)
    worst = max(rows, key=lambda r: r.peak_current)
    windows = failure_windows(rows)
    data = {"runs": len(rows), "wall_s": wall, "ran_now": outcome.ran,
            "stored_before": outcome.done_before, "failed": outcome.failed,
            "workers": outcome.workers, "throws_completed": completed,
            "highest_peak_current": {"run": worst.label, "drive": worst.peak_current_drive,
                                     "A": worst.peak_current},
            "failure_windows_s": windows, "table": str(table)}
    if arguments.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"{len(rows)} runs ({outcome.ran} run now in {wall:.1f} s on {outcome.workers} "
          f"workers, {outcome.done_before} stored before, {outcome.failed} failed): "
          f"{completed} throws complete, {len(rows) - completed} do not")
    print(f"highest peak current: {worst.peak_current:.2f} A ({worst.peak_current_drive}, "
          f"run {worst.label})")
    for group, spans in windows.items():
        text = ", ".join(f"{a:.3f}-{b:.3f} s" if a != b else f"{a:.3f} s" for a, b in spans)
        print(f"  {group} losing power at {text}: the throw does not complete")
    print(f"Table written: {table}")
    return 0


def _sweep(arguments: argparse.Namespace) -> int:
    from switchtwin.sweep import load_sweep, run_sweep, sweep_table
    from switchtwin.sweep.figures import best_passing, sweep_figures

    spec = load_sweep(arguments.spec)
    out = Path(arguments.out or Path("out") / Path(arguments.spec).stem)
    quiet = arguments.quiet or arguments.json
    if not quiet:
        print(f"sweep {spec.source}: {spec.size} points x {len(spec.scenarios)} scenarios "
              f"({spec.sampling}), stored in {out}/parts", file=sys.stderr, flush=True)
    outcome = run_sweep(spec, out, scheduler=arguments.scheduler, workers=_workers(arguments),
                        progress=not quiet, flush_seconds=arguments.flush_seconds,
                        retry_failed=arguments.retry_failed)
    if outcome.interrupted:
        print(f"switchtwin: {_interrupted(outcome)}", file=sys.stderr)
        return 130
    table = sweep_table(outcome)
    written = [write_atomic(out / "results.csv", lambda name: table.to_csv(name, index=False))]
    if not arguments.no_plot:
        written += sweep_figures(spec, table, out)
    ok = table[table["status"] == "ok"]
    passed_points = int(table.groupby("point")["passed"].agg(
        lambda p: bool(p.fillna(False).astype(bool).all())).sum()) if len(table) else 0
    rate = outcome.ran / outcome.wall_s if outcome.wall_s > 0 else 0.0
    data = {"sweep": spec.source, "points": outcome.points, "rows": len(table),
            "stored_before": outcome.done_before, "ran_now": outcome.ran,
            "failed_points": int(table.loc[table["status"] != "ok", "point"].nunique()),
            "points_passing": passed_points, "wall_s": outcome.wall_s,
            "workers": outcome.workers, "points_per_s": rate,
            "points_per_s_per_worker": rate / max(outcome.workers, 1),
            "lost": outcome.lost, "out": str(out), "files": [str(p) for p in written]}
    if "peak_current_A" in ok:
        best = best_passing(table, "peak_current_A")
        if best is not None:
            data["lowest_peak_current_passing"] = {
                "point": int(best["point"]), "peak_current_A": float(best["peak_current_A"]),
                "inputs": {v.name: getattr(best[v.name], "item", lambda v=best[v.name]: v)()
                           for v in spec.values}}
    if arguments.json:
        print(json.dumps(data, indent=2, default=str))
        return 0
    print(f"{data['points']} points, {data['rows']} rows: {outcome.ran} run now in "
          f"{outcome.wall_s:.1f} s on {outcome.workers} workers ({rate:.1f} points/s, "
          f"{data['points_per_s_per_worker']:.1f} per worker), {outcome.done_before} stored "
          f"before; {data['failed_points']} failed, {passed_points} pass every requirement")
    if outcome.lost:
        print(f"{outcome.lost} points lost with their worker: rerun to run them")
    if "lowest_peak_current_passing" in data:
        best = data["lowest_peak_current_passing"]
        inputs = ", ".join(f"{k} = {v}" for k, v in best["inputs"].items())
        print(f"lowest peak current with every requirement passing: "
              f"{best['peak_current_A']:.2f} A at {inputs}")
    print("Written: " + ", ".join(str(p) for p in written))
    return 0


def _sensitivity(arguments: argparse.Namespace) -> int:
    from switchtwin.sweep.sensitivity import run_sensitivity

    report = run_sensitivity(arguments.spec, arguments.out, scheduler=arguments.scheduler,
                             workers=_workers(arguments),
                             progress=not (arguments.quiet or arguments.json),
                             plot=not arguments.no_plot)
    if report.outcome.interrupted:
        print(f"switchtwin: {_interrupted(report.outcome)}", file=sys.stderr)
        return 130
    if arguments.json:
        print(json.dumps(report.to_dict(), indent=2, default=str))
    else:
        print(report.render())
    return 0


def _optimise(arguments: argparse.Namespace) -> int:
    from switchtwin.sweep.optimise import run_optimisation

    report = run_optimisation(arguments.spec, arguments.out, scheduler=arguments.scheduler,
                              workers=_workers(arguments),
                              progress=not (arguments.quiet or arguments.json))
    if arguments.json:
        print(json.dumps(report.to_dict(), indent=2, default=str))
    else:
        print(report.render())
    return 0 if report.best is not None else 1


def _tune(arguments: argparse.Namespace) -> int:
    from switchtwin.control.tuning import PRESETS, tune_cascade
    from switchtwin.design import load_design

    design = load_design(arguments.design)
    print("# Cascaded PI gains from switchtwin.control.tuning (paste into the design's "
          "[control] section)")
    for name, targets in PRESETS.items():
        gains = tune_cascade(design, targets)
        print(f"\n[control.{name}]   # w_i {targets.current_bandwidth:g}, "
              f"w_s {targets.speed_bandwidth:g}, w_p {targets.position_bandwidth:g} rad/s")
        print(f"command_duration_s = {targets.command_duration!r}")
        for key, value in (("position_kp_per_s", gains.position_kp),
                           ("position_ki_per_s2", gains.position_ki),
                           ("speed_kp_A_s_per_rad", gains.speed_kp),
                           ("speed_ki_A_per_rad", gains.speed_ki),
                           ("current_kp_V_per_A", gains.current_kp),
                           ("current_ki_V_per_A_s", gains.current_ki),
                           ("speed_limit_rad_s", gains.speed_limit),
                           ("current_limit_A", gains.current_limit)):
            print(f"{key} = {value!r}")
        print(f"speed_feedforward = {'true' if gains.feedforward else 'false'}")
    return 0


def _serve(arguments: argparse.Namespace) -> int:
    from switchtwin.web import serve

    serve(arguments.design, host=arguments.host, port=arguments.port)
    return 0


def _fmu(arguments: argparse.Namespace) -> int:
    from switchtwin.fmu import DEFAULT_EXPERIMENT, build_fmu, host_requirements

    path = build_fmu(arguments.design, arguments.out, arguments.inputs)
    experiment = DEFAULT_EXPERIMENT
    print(f"FMU written: {path} (FMI 2.0 co-simulation, inputs: {arguments.inputs}; default "
          f"experiment {experiment['start_s']:g}-{experiment['stop_s']:g} s at "
          f"{1e3 * experiment['step_s']:g}-ms communication steps)")
    print("To run it, a host needs:")
    for line in host_requirements():
        print(f"  - {line}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="switchtwin", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    def design_argument(command: argparse.ArgumentParser) -> None:
        command.add_argument("design", nargs="?", default="repoint",
                             help="bundled design name or path to a design TOML "
                                  "(default: repoint)")
        command.add_argument("--json", action="store_true", help="print JSON instead of text")
        command.add_argument("--out", default="out",
                             help="folder for figures and files (default: out)")
        command.add_argument("--no-plot", action="store_true", help="do not write figures")

    run = commands.add_parser("run", help="the main job: scenarios, requirements, paper",
                              description="Run the case-study scenarios on a design, check "
                              "the requirements, compare with the source paper, and write "
                              "figures (paper Figs. 8-12), results (CSV, NetCDF, MAT) and the "
                              "report to --out.  A stage that fails (a scenario's rest state, "
                              "simulation, margins or requirements, a figure, a file) is "
                              "reported with its scenario and a hint, and the others go on.  "
                              "Exit status 1 if a requirement or a stage fails, 2 for bad "
                              "input.")
    design_argument(run)
    run.add_argument("--scenario", action="append", metavar="SCENARIO",
                     help="run only this scenario (bundled name or TOML file); repeatable")
    run.add_argument("--no-sweep", action="store_true",
                     help="margins from the linearisation only (skip the nonlinear sweep)")
    run.add_argument("--path", choices=("fast", "reference"), default="fast",
                     help="integration path: the compiled fast path (default) or the "
                     "reference solver (SciPy Radau)")
    run.add_argument("--method", choices=("auto", "ros2", "ros34pw2"), default="auto",
                     help="the fast path's W-method: ROS34PW2 in every segment (auto, "
                     "default), or one of them")
    run.add_argument("--rtol", type=float, default=1e-5,
                     help="relative tolerance of the reference solver (default 1e-5)")
    run.add_argument("--fast-rtol", type=float, default=None, metavar="RTOL",
                     help="relative tolerance of the fast path (default: each W-method's "
                     "own, 3e-5 for ROS34PW2, 1e-3 for ROS2)")
    run.add_argument("--fast-atol-scale", type=float, default=None, metavar="SCALE",
                     help="scale on the fast path's absolute tolerances (default: each "
                     "W-method's own, 2 for ROS34PW2, 20 for ROS2)")
    run.add_argument("--check-accuracy", type=float, nargs="?", const=10.0, default=None,
                     metavar="FACTOR",
                     help="rerun each scenario at FACTOR (default 10) times tighter "
                     "tolerances and report how far its currents, cam angles and throws "
                     "moved")
    run.add_argument("--output-step", type=float, default=2e-3,
                     help="sampling step of the results [s] (default 0.002)")
    run.add_argument("--verbose", action="store_true",
                     help="print the full report (every requirement of every move, the live "
                     "loops, the energy ledgers, the notes), as report.txt holds it; by "
                     "default the summary and the tables over every scenario")
    run.add_argument("--assumed-sensitivity", action="store_true",
                     help="also run each assumed value of the design file at x0.1 and x10 "
                     "on every scenario and report which verdicts flip (extra runs and "
                     "linearisations: about a minute)")
    run.set_defaults(handler=_run)

    margins = commands.add_parser("margins", help="stability margins, Bode and Nichols",
                                  description="Gain and phase margins of one drive's position "
                                  "loop around the cams held at --angle, by linearisation and "
                                  "by a small-signal frequency sweep of the nonlinear model.")
    design_argument(margins)
    margins.add_argument("--drive", default="B1M1", help="the drive whose loop is cut")
    margins.add_argument("--angle", type=float, default=90.0, help="operating cam angle [deg]")
    margins.add_argument("--no-sweep", action="store_true", help="skip the nonlinear sweep")
    margins.set_defaults(handler=_margins)

    campaign = commands.add_parser(
        "campaign", help="fault campaign: many runs of one design on every core",
        description="Every single-motor and single-bearer power loss at --fault-times "
        "times across the forward throw, plus --perturbed fault-free runs with motor and "
        "contact parameters scaled by up to +-spread, on every core (fast path).  Writes "
        "campaign.csv (settling time, peak current, throw per run) to --out.")
    design_argument(campaign)
    campaign.add_argument("--fault-times", type=int, default=100,
                          help="fault times per motor and per bearer (default 100)")
    campaign.add_argument("--perturbed", type=int, default=100,
                          help="fault-free runs with perturbed parameters (default 100)")
    campaign.add_argument("--spread", type=float, default=0.1,
                          help="relative spread of the perturbations (default 0.1)")
    campaign.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    campaign.add_argument("--processes", type=int, default=None,
                          help="worker processes (default: every core; 1 runs here)")
    campaign.add_argument("--scheduler", metavar="ADDRESS", default=None,
                          help="run on an existing Dask cluster (tcp://HOST:PORT)")
    campaign.add_argument("--quiet", action="store_true", help="no progress bar")
    campaign.set_defaults(handler=_campaign)

    def engine_arguments(command: argparse.ArgumentParser, default_out: str | None) -> None:
        command.add_argument("spec", help="sweep file (TOML)")
        command.add_argument("--out", default=default_out,
                             help="folder for the parts, tables and figures "
                                  "(default: out/<sweep file name>)" if default_out is None
                             else f"folder for the results (default: {default_out})")
        command.add_argument("--scheduler", metavar="ADDRESS", default=None,
                             help="run on an existing Dask cluster (tcp://HOST:PORT); "
                                  "default: a local cluster, one worker per core")
        command.add_argument("--workers", type=int, default=None,
                             help="workers of the local cluster (default: one per core)")
        command.add_argument("--serial", action="store_true",
                             help="run every point in this process (no Dask)")
        command.add_argument("--quiet", action="store_true", help="no progress bar")
        command.add_argument("--json", action="store_true", help="print JSON instead of text")
        command.add_argument("--no-plot", action="store_true", help="do not write figures")

    sweep = commands.add_parser(
        "sweep", help="sweep any design or scenario values (Dask, resumable)",
        description="Run a sweep file: every point (a grid, Latin hypercube, Sobol or "
        "Monte Carlo sample of the named values) on each of its scenarios, on a local Dask "
        "cluster or --scheduler.  Rows (inputs, metrics, verdicts) go to Parquet parts in "
        "--out as points complete; a rerun skips the points already stored.  Writes "
        "results.csv and the figures of the file's [plot].")
    engine_arguments(sweep, None)
    sweep.add_argument("--flush-seconds", type=float, default=1.0,
                       help="write a new part at most this often (default 1 s)")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="run again the points stored as failed")
    sweep.set_defaults(handler=_sweep)

    sensitivity = commands.add_parser(
        "sensitivity", help="Morris or Sobol sensitivity of metrics to values (SALib)",
        description="Morris screening or Sobol indices (SALib) of the [sensitivity] "
        "table's metrics to the sweep file's values (ranges), run as a resumable sweep; "
        "writes sensitivity.json and a bar figure.")
    engine_arguments(sensitivity, None)
    sensitivity.set_defaults(handler=_sensitivity)

    optimise = commands.add_parser(
        "optimise", help="minimise a metric subject to every requirement",
        description="Minimise the [optimise] table's metric over the sweep file's values "
        "(ranges) with SciPy's differential evolution, each generation on the Dask "
        "cluster, every requirement of every scenario holding; writes the best design "
        "as a design file (best_design.toml) and optimise.json.")
    engine_arguments(optimise, None)
    optimise.set_defaults(handler=_optimise)

    tune = commands.add_parser("tune", help="design the controller gains",
                               description="Design the cascaded PI gains loop by loop and "
                               "print them as [control.NAME] tables for the design file.")
    tune.add_argument("design", nargs="?", default="repoint", help="design name or file")
    tune.set_defaults(handler=_tune)

    validate = commands.add_parser("validate", help="FE-Rail validation report (paper "
                                   "section 2.2)", description="FE-Rail against closed forms "
                                   "and the source paper's section 2.2.")
    design_argument(validate)
    validate.set_defaults(handler=_validate)

    serve = commands.add_parser("serve", help="the interactive twin in the browser",
                                description="Serve a local web app: edit every value of the "
                                "design, pick a scenario and a fault, and see the throw, the "
                                "requirement verdicts and the rails' shape after each edit. "
                                "Listens on 127.0.0.1 (this machine only) unless --host says "
                                "otherwise.")
    serve.add_argument("design", nargs="?", default="repoint", help="design name or file")
    serve.add_argument("--port", type=int, default=8050, help="TCP port (default 8050)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to listen on (default 127.0.0.1: this machine only; "
                       "0.0.0.0 opens it to the network)")
    serve.set_defaults(handler=_serve)

    fmu = commands.add_parser("fmu", help="export the switch as an FMI 2.0 FMU",
                              description="Write an FMI 2.0 co-simulation FMU of the design "
                              "(pythonfmu): the host's tool runs it in a Python that has "
                              "switchtwin installed.")
    fmu.add_argument("design", nargs="?", default="repoint", help="design name or file")
    fmu.add_argument("--out", default="switch.fmu", help="FMU file (default switch.fmu)")
    fmu.add_argument("--inputs", choices=["commands", "voltages"], default="commands",
                     help="commands (default): each drive's cam-angle command and power "
                     "flag, the twin's cascade inside; voltages: the motor voltages, the "
                     "host's controller outside")
    fmu.set_defaults(handler=_fmu)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    arguments = parser.parse_args(argv)
    if arguments.command is None:
        parser.print_help()
        return 0
    try:
        with limited():              # the process's BLAS / OpenMP pools (switchtwin.threads)
            return arguments.handler(arguments)
    except (InputError, UsageError) as error:        # what was given: exit status 2
        print(f"switchtwin: error: {error}", file=sys.stderr)
        return 2
    except SwitchtwinError as error:                  # a computation that failed: 1
        print(f"switchtwin: error: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
