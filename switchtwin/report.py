"""Rendering of reports: terminal text, JSON-ready dictionaries and a self-contained HTML
page.

The main job's report (:func:`render_case_study`) starts with its answer
(:func:`render_summary`: each scenario's verdict, the worst margin to each limit, the
headline figures), then the detail; :func:`render_brief` is what ``switchtwin run``
prints without ``--verbose``: the summary and the tables over every scenario.  Prose is
wrapped to a width; tables keep their rows (a cell of a named column wraps, and a table
still too wide is split into column groups).
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import html
import math
import re
import textwrap
from typing import Any

import numpy as np

from switchtwin.reference import paper_tables
from switchtwin.validation import ValidationReport

#: Width of the report's lines when none is given (a file, a pipe) [characters].
DEFAULT_WIDTH = 100


def _plain(value: Any) -> Any:
    """Convert numpy scalars/arrays and tuples to JSON-ready Python values."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def validation_to_dict(report: ValidationReport) -> dict[str, Any]:
    """The validation report as plain data (profiles left out)."""
    data = {field.name: getattr(report, field.name) for field in dataclasses.fields(report)
            if field.name != "profiles"}
    for key in ("forces", "cases", "frequencies", "convergence"):
        data[key] = [dataclasses.asdict(row) for row in data[key]]
    data["summary"] = {
        "max_static_error_vs_euler_bernoulli_percent":
            report.max_static_error_vs_euler_bernoulli_percent,
        "max_static_relative_error_vs_timoshenko": report.max_static_error_vs_timoshenko,
    }
    return _plain(data)


class Pre(str):
    """A line laid out as it is (a table's row): :func:`wrap_lines` leaves it alone."""

    __slots__ = ()


def indent(lines: list[str], prefix: str = "  ") -> list[str]:
    """``lines`` with ``prefix`` before each, a table's rows still marked :class:`Pre`."""
    return [Pre(prefix + line) if isinstance(line, Pre) else prefix + line for line in lines]


def wrap_lines(lines: list[str], width: int) -> list[str]:
    """Each prose line longer than ``width`` wrapped at spaces, its continuation indented
    four more than its first line; :class:`Pre` lines (tables) are kept."""
    out: list[str] = []
    for line in lines:
        if isinstance(line, Pre) or len(line) <= width:
            out.append(line)
            continue
        lead = " " * (len(line) - len(line.lstrip(" ")))
        out += textwrap.wrap(line.lstrip(" "), width, initial_indent=lead,
                             subsequent_indent=lead + "    ", break_long_words=False,
                             break_on_hyphens=False) or [line]
    return out


def _width_of(header: list[str], rows: list[list[str]], column: int) -> int:
    return max([len(part) for part in header[column].split("\n")]
               + [len(row[column]) for row in rows])


def _layout(header: list[str], rows: list[list[str]], align: str) -> list[str]:
    """Header (a cell may hold several lines, split at newlines), rule and rows."""
    widths = [_width_of(header, rows, i) for i in range(len(header))]
    heads = [h.split("\n") for h in header]
    depth = max(len(h) for h in heads)
    heads = [[""] * (depth - len(h)) + h for h in heads]

    def line(cells: list[str]) -> Pre:
        return Pre("  ".join(c.ljust(w) if a == "l" else c.rjust(w)
                             for c, w, a in zip(cells, widths, align, strict=True)).rstrip())

    out = [line([h[k] for h in heads]) for k in range(depth)]
    out.append(Pre("-" * (sum(widths) + 2 * (len(widths) - 1))))
    return out + [line(row) for row in rows]


def _table(header: list[str], rows: list[list[str]], width: int | None = None,
           align: str | None = None, wrap: int | None = None, keep: int = 1) -> list[str]:
    """A text table (:class:`Pre` lines): cells right-aligned, or as ``align`` says per
    column ("l" or "r").  With a ``width``: the cells of column ``wrap`` are wrapped
    onto more rows to fit it, and a table still wider is split into column groups, each
    with the first ``keep`` columns again."""
    count = len(header)
    align = align or "r" * count
    rows = [list(row) for row in rows]
    if width is not None and wrap is not None:
        others = sum(_width_of(header, rows, i) for i in range(count) if i != wrap)
        room = width - others - 2 * (count - 1)
        if _width_of(header, rows, wrap) > room >= 12:
            wrapped = []
            for row in rows:
                pieces = textwrap.wrap(row[wrap], room, subsequent_indent=" ",
                                       break_long_words=False, break_on_hyphens=False) or [""]
                wrapped.append([*row[:wrap], pieces[0], *row[wrap + 1:]])
                wrapped += [[""] * wrap + [piece] + [""] * (count - wrap - 1)
                            for piece in pieces[1:]]
            rows = wrapped
    lines = _layout(header, rows, align)
    if width is None or max(len(line) for line in lines) <= width or count <= keep + 1:
        return lines
    groups: list[list[int]] = [[]]
    fixed = sum(_width_of(header, rows, i) + 2 for i in range(keep))
    for column in range(keep, count):
        used = fixed + sum(_width_of(header, rows, i) + 2 for i in groups[-1])
        if groups[-1] and used + _width_of(header, rows, column) > width:
            groups.append([])
        groups[-1].append(column)
    out: list[str] = []
    for group in groups:
        chosen = list(range(keep)) + group
        out += [*_layout([header[i] for i in chosen], [[row[i] for i in chosen] for row in rows],
                         "".join(align[i] for i in chosen)), Pre("")]
    return out[:-1]


def render_validation(report: ValidationReport) -> str:
    """The validation report as terminal text."""
    p = report.parameters
    lines = [
        f"FE-Rail validation (paper section 2.2): {report.design}",
        f"  L = {p['length_m']} m, N = {report.n_elements}, E = {p['youngs_modulus_Pa']:.3g} Pa, "
        f"nu = {p['poisson_ratio']}, m = {p['mass_per_length_kg_m']} kg/m, "
        f"I_lat = {p['inertia_lateral_m4'] * 1e8:.1f} cm^4, "
        f"I_vert = {p['inertia_vertical_m4'] * 1e8:.1f} cm^4, "
        f"kappa_lat = {p['shear_coefficient_lateral']}, "
        f"kappa_vert = {p['shear_coefficient_vertical']}",
        "",
        "Table 2: force at B1 for a deflection at B1 (vertical includes self-weight)",
    ]
    rows = [[r.direction, f"{r.deflection_mm:.2f}", f"{r.fe_N:.1f}", f"{r.euler_bernoulli_N:.1f}",
             f"{r.error_vs_euler_bernoulli_percent:+.4f}", f"{r.timoshenko_N:.1f}",
             f"{r.relative_error_vs_timoshenko:.1e}", f"{r.paper_fe_N:g}",
             f"{r.paper_analytical_N:g}", f"{r.paper_error_percent:g}"] for r in report.forces]
    lines += _table(["direction", "defl mm", "FE N", "E-B N", "FE-EB %", "Timo N", "FE/Timo-1",
                     "paper FE N", "paper an. N", "paper err %"], rows)
    lines += ["", "Tables 3/4: max displacement, 2000 N vertical and 500 N lateral per active "
              "bearer (vertical includes self-weight)"]
    rows = [[str(r.case), "+".join(r.bearers), r.direction, f"{r.fe_mm:.3f}",
             f"{r.euler_bernoulli_mm:.3f}", f"{r.error_vs_euler_bernoulli_percent:+.4f}",
             f"{r.timoshenko_mm:.3f}", f"{r.relative_error_vs_timoshenko:.1e}",
             f"{r.paper_fe_mm:g}", f"{r.paper_analytical_mm:g}"] for r in report.cases]
    lines += _table(["case", "bearers", "direction", "FE mm", "E-B mm", "FE-EB %", "Timo mm",
                     "FE/Timo-1", "paper FE mm", "paper an. mm"], rows)
    lines += ["", f"Natural frequencies at N = {report.n_elements} (Hz)"]
    rows = [[r.direction, str(r.mode), f"{r.fe_timoshenko_Hz:.4f}", f"{r.timoshenko_Hz:.4f}",
             f"{r.error_timoshenko_percent:+.4f}", f"{r.fe_euler_bernoulli_Hz:.4f}",
             f"{r.euler_bernoulli_Hz:.4f}", f"{r.error_euler_bernoulli_percent:+.4f}",
             f"{r.shear_and_rotary_shift_percent:+.3f}"] for r in report.frequencies]
    lines += _table(["direction", "mode", "FE Timo", "Timo eq.", "err %", "FE E-B lim",
                     "E-B an.", "err %", "Timo vs E-B %"], rows)
    lines += ["", "Mesh convergence: frequency error [%] of the Euler-Bernoulli-limit FE, "
              "Timoshenko FE vertical, and tip-load static error"]
    rows = [[str(r.n_elements), *(f"{v:.2e}" for v in r.lateral_frequency_error_percent),
             *(f"{v:.2e}" for v in r.vertical_frequency_error_percent),
             f"{r.timoshenko_vertical_frequency_error_percent[2]:.2e}",
             f"{r.tip_load_relative_error:.1e}"] for r in report.convergence]
    lines += _table(["N", "lat 1", "lat 2", "lat 3", "vert 1", "vert 2", "vert 3",
                     "Timo vert 3", "tip static"], rows)
    lines += [f"  observed convergence rate of the 3rd vertical mode: "
              f"{report.convergence_rate_mode3:.2f} (consistent-mass cubic element: 4)", ""]
    lines += [f"Largest static |FE - Euler-Bernoulli|: "
              f"{report.max_static_error_vs_euler_bernoulli_percent:.4f} %; largest static "
              f"|FE / Timoshenko - 1|: {report.max_static_error_vs_timoshenko:.1e}", ""]
    lines += [f"Note: {note}" for note in report.notes]
    return "\n".join(lines)


# -- the case study ----------------------------------------------------------------------
def _format(value: float | None, digits: int = 2) -> str:
    if value is None:
        return "-"
    if not math.isfinite(value):
        return str(value)
    return f"{value:.{digits}f}"


def healthy_current_changes(study) -> list[tuple[str, float, float, float | None]]:
    """Peak current per drive healthy in every failure run: (drive, normal, failure,
    failure with brake) [A]."""
    normal = next((s for s in study.scenarios if s.run.scenario.name == "normal"), None)
    failing = next((s for s in study.scenarios if s.run.scenario.faults), None)
    if normal is None or failing is None:
        return []
    design = failing.run.design
    dead = {d for f in failing.run.scenario.all_faults(design) if hasattr(f, "drive_names")
            for d in f.drive_names(design)}
    rows = []
    for drive, peak in normal.metrics.peak_current.items():
        if drive in dead:
            continue
        brake = None if study.brake_failure is None else \
            study.brake_failure.metrics.peak_current[drive]
        rows.append((drive, peak, failing.metrics.peak_current[drive], brake))
    return rows


def render_loops(loops) -> list[str]:
    """The live loops of a scenario: each loop's margins alone (the others closed), and the
    disk margin of all of them at once."""
    dead = ("; not loops (no power): " + ", ".join(
        f"{d} (cam at {np.rad2deg(a):.1f} deg)" for d, a in zip(loops.dead, loops.dead_angles,
                                                                strict=True))
        if loops.dead else "")
    lines = [f"Live position loops at {np.rad2deg(loops.angle):g} deg{dead}:"]
    rows = [[drive, "alone, others closed", _format(m.gain_margin_db),
             _format(m.phase_margin_deg), _format(m.phase_crossover, 1),
             _format(m.gain_crossover, 3), "-"] for drive, m in loops.single.items()]
    disk = loops.disk
    rows.append([f"all {len(loops.single)}", "disk, all at once",
                 _format(disk.gain_margin_db), _format(disk.phase_margin_deg), "-",
                 _format(disk.frequency, 3), _format(disk.alpha, 3)])
    levels = getattr(loops, "levels", None)
    if levels is not None:                    # a sampled controller: every loop, as sampled
        lines[0] = (f"Live position loops at {np.rad2deg(loops.angle):g} deg, as sampled "
                    f"({sampling_summary(loops.sampling)}){dead}:")
        for name, level in levels.items():
            if name == "position":
                continue
            rate = f"{level.rate:g} Hz" if level.rate > 0 else "analog"
            worst_gain = min(level.single, key=lambda d: level.single[d].gain_margin_db)
            worst_phase = min(level.single, key=lambda d: level.single[d].phase_margin_deg)
            g, p = level.single[worst_gain], level.single[worst_phase]
            rows.append([f"{name} loops ({rate})",
                         f"worst alone: GM {worst_gain}, PM {worst_phase}",
                         _format(g.gain_margin_db), _format(p.phase_margin_deg),
                         _format(g.phase_crossover, 1), _format(p.gain_crossover, 3),
                         _format(level.disk.alpha, 3)])
    lines += _table(["loop", "margin", "GM dB", "PM deg", "w_pc rad/s", "w rad/s",
                     "disk alpha"], rows)
    if levels is not None:
        unstable = ", ".join(loops.unstable_loops)
        lines.append(f"sampled closed loop (every loop, quantisation left out): spectral "
                     f"radius {loops.spectral_radius:.6f}, "
                     + ("stable" if loops.stable else "UNSTABLE")
                     + (f"; no positive margin: {unstable} loop (the loops outside it have "
                        f"none)" if unstable else "")
                     + "; inner loops with the outer ones open")
    return lines


def sampling_summary(sampling) -> str:
    """One line on how a sampled controller samples (its rates, readings and delay)."""
    rates = ", ".join(f"{loop} {sampling.rate(loop):g} Hz" if sampling.rate(loop) > 0
                      else f"{loop} analog" for loop in ("position", "speed", "current"))
    readings = [f"cam encoder {sampling.cam_encoder_counts} counts/rev"
                if sampling.cam_encoder_counts else "cam angle exact"]
    if sampling.speed_sensor == "encoder":
        readings.append(f"speed from a {sampling.motor_encoder_counts}-count motor encoder"
                        if sampling.motor_encoder_counts else "speed from the exact motor angle")
    else:
        readings.append("speed from a tachometer")
    if sampling.adc_bits:
        readings.append(f"{sampling.adc_bits}-bit ADC over +-{sampling.adc_full_scale:g} A")
    return (f"{rates}; {', '.join(readings)}; delay {1e3 * sampling.delay:g} ms")


def render_requirements(requirements, width: int | None = None) -> list[str]:
    """The requirement table: what each judges, our figure, how far inside its limit it
    is (the margin, in its unit; negative outside), the command's own figure where it has
    one, and whether the chosen command or the physics sets it."""
    rows = [[r.name + (f" ({r.where})" if r.where and r.where not in r.name else ""),
             r.limit, f"{_format(r.value)} {r.unit}".rstrip(), _signed(r.margin),
             "-" if r.command is None else _format(r.command),
             r.decided_by, "pass" if r.passed else "FAIL", _format(r.paper)]
            for r in requirements]
    lines = _table(["requirement", "limit", "ours", "margin", "command\nalone", "set by",
                    "check", "paper"], rows, width, "lrrrrlrr", wrap=0)
    lines.append("set by: command = the shaped command's own figure, reproduced by any drive "
                 "that tracks it (see the tracking error); physics = decided by the model")
    return lines


def _signed(value: float | None) -> str:
    """A margin with its sign: two decimals, or two significant digits below 0.1."""
    if value is None:
        return "-"
    if not math.isfinite(value):
        return str(value)
    return f"{value:+.2f}" if abs(value) >= 0.1 or value == 0.0 else f"{value:+.2g}"


def render_sensitivity(sensitivity, width: int | None = None,
                       flipping_only: bool = False) -> list[str]:
    """The assumed values at each factor: which verdicts flip, per scenario (with
    ``flipping_only``, only the runs that flip one, and how many flip none)."""
    lines = [f"Sensitivity of the verdicts to the design file's assumed values "
             f"({sensitivity.runs} runs, {sensitivity.wall_s:.0f} s): each value scaled, "
             f"the verdicts that differ from the unscaled design's (a run that fails "
             f"flips every verdict):"]
    rows = []
    shown = [r for r in sensitivity.rows
             if not flipping_only or r.status != "ok" or r.flipped]
    for r in shown:
        values = ", ".join(f"{name.split('.')[-1]} = {_number(value)}"
                           for name, value in r.values.items())
        if r.status != "ok":
            flips = f"run failed: {r.error}"
        elif r.flipped:
            flips = ", ".join(f"{name} -> {'pass' if now else 'FAIL'}"
                              for name, now in r.flipped.items())
        else:
            flips = "none"
        rows.append([r.label, f"x{r.factor:g}", values, r.scenario, flips])
    if rows:
        lines += _table(["assumed value", "factor", "values", "scenario",
                         "verdicts that flip"], rows, width, "lrlll", wrap=4)
    if len(shown) < len(sensitivity.rows):
        lines.append(f"{'The other' if shown else 'All'} {len(sensitivity.rows) - len(shown)} "
                     f"scaled runs flip no verdict (report.txt lists every run).")
    bounds = sorted({f"{r.label}: {r.bound}" for r in sensitivity.rows if r.bound})
    if bounds:
        lines.append("bounded by the design's validator: " + "; ".join(bounds))
    lines.append("")
    return lines


def _number(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_number(v) for v in value) + "]"
    return f"{value:.4g}"


def render_failures(failures) -> list[str]:
    """The stages that failed, one line each (scenario, stage, message, hint)."""
    if not failures:
        return []
    return [f"Stages that failed ({len(failures)}; every other result is written):",
            *(f"  {failure.describe()}" for failure in failures), ""]


# -- what a run was, in words made from its design and scenario ---------------------------
def _and(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def fault_text(fault, design) -> str:
    """A fault as this design meets it: the drives a bearer's power loss cuts, by name."""
    if hasattr(fault, "drive_names"):
        drives = fault.drive_names(design)
        who = (f"{fault.bearer} ({'+'.join(drives)})" if fault.bearer is not None
               else "+".join(drives))
        verb = "loses" if fault.bearer is not None or len(drives) == 1 else "lose"
        circuit = "" if fault.terminal == "open" else f", {fault.terminal} terminals"
        return f"{who} {verb} power at {fault.time:g} s{circuit}"
    return fault.describe()


def describe_run(run) -> str:
    """What a scenario's run did on its design, from both: the bearers powered, each
    commanded move, each fault (with the drives it cuts), the duration and controller."""
    design, scenario = run.design, run.scenario
    names = [b.name for b in design.bearers]
    powered = scenario.powered(design)
    unpowered = [b for b in names if b not in powered]
    power = (f"every bearer powered ({_and(names)})" if not unpowered else
             f"{_and(powered)} powered, {_and(unpowered)} unpowered" if powered
             else "no bearer powered")
    moves, previous = [], 0.0
    for moment, angle in scenario.commands:
        moves.append(f"{math.degrees(previous):g} -> {math.degrees(angle):g} deg at "
                     f"{moment:g} s")
        previous = angle
    parts = [power, ", ".join(moves), *(fault_text(f, design) for f in scenario.faults)]
    tail = f"{scenario.duration:g} s, controller {run.controller}"
    if design.brake:
        tail += ", holding brakes on power loss"
    return "; ".join([*parts, tail])


def run_label(study, report) -> str:
    """A run's name in the report: its scenario's, "(brake)" after the brake variant's."""
    name = report.run.scenario.name
    return f"{name} (brake)" if report is study.brake_failure else name


def figure_title(study, report, width: int = 110) -> str:
    """A run figure's title, from this run: the scenario's own description, then what it
    did on this design (:func:`describe_run`) and its verdict."""
    run = report.run
    first = f"{run_label(study, report)}: {run.scenario.description}"
    second = (f"{run.design.name}: {describe_run(run)}. "
              f"{'PASS' if report.passed else 'FAIL'}: {report.headline or report.outcome}")
    return "\n".join(textwrap.fill(line, width, break_on_hyphens=False)
                     for line in (first, second))


def _runs(study) -> list:
    return study.scenarios + ([study.brake_failure] if study.brake_failure else [])


def verdict(study, failures: list) -> str:
    """The run's one-line verdict: every requirement passes, some fail, or a stage
    failed; with the scenarios judged."""
    if study.failures or failures:
        word = "SOME STAGES FAILED"
    else:
        word = "ALL REQUIREMENTS PASS" if study.passed else "SOME REQUIREMENTS FAIL"
    return f"{word} in: {', '.join(s.run.scenario.name for s in study.scenarios)}"


# -- the summary ----------------------------------------------------------------------------
def _limit_text(limits: list[str]) -> str:
    """The limit column of the margin table: the one limit, or the common tolerance of
    targets that differ by run or move ("target +- 1 mm")."""
    unique = list(dict.fromkeys(limits))
    if len(unique) == 1:
        return unique[0]
    tolerances = {m.group(1) for m in (re.match(r"^\S+ (\+- .*)$", t) for t in unique) if m}
    if len(tolerances) == 1 and all("+-" in t for t in unique):
        return f"target {tolerances.pop()}"
    return " / ".join(unique)


def margin_matrix(study) -> tuple[list[str], list[list[str]], list[list[bool | None]]]:
    """The worst margin to each limit (rows) in each run (columns): the header, the rows
    (limit, its bound, one cell per run: the margin, with FAIL where a row of that limit
    fails) and each cell's verdict (None: not judged in that run)."""
    from switchtwin.casestudy import worst_margins

    runs = _runs(study)
    worst = [{m.name: m for m in worst_margins(r.requirements)} for r in runs]
    names = list(dict.fromkeys(name for table in worst for name in table))
    header = ["limit", "bound"] + [run_label(study, r).replace(" (", "\n(") for r in runs]
    rows, verdicts = [], []
    for name in names:
        present = [table[name] for table in worst if name in table]
        cells, passed = [], []
        for table in worst:
            m = table.get(name)
            cells.append("" if m is None else
                         _signed(m.margin) + ("" if m.passed else " FAIL"))
            passed.append(None if m is None else m.passed)
        rows.append([name, _limit_text([m.limit for m in present]), *cells])
        verdicts.append(passed)
    return header, rows, verdicts


def headline_matrix(study) -> tuple[list[str], list[list[str]]]:
    """The figures an engineer quotes (rows) of each run (columns): each move's settling
    and rise times, the throw, every drive's peak current, the live loops' worst margins
    and disk margins, the energy drawn."""
    from switchtwin.casestudy import headline

    from switchtwin.conventional import is_conventional

    runs = _runs(study)
    figures = [headline(r) for r in runs]
    header = ["figure"] + [run_label(study, r).replace(" (", "\n(") for r in runs]
    rows: list[list[str]] = []
    # (a conventional switch's moves: the throw time to detection; no control loops)
    conventional = is_conventional(study.design)
    moves = list(dict.fromkeys(m.move for f in figures for m in f.moves))
    for move in moves:
        cells = []
        for f in figures:
            m = next((m for m in f.moves if m.move == move), None)
            if m is None or (conventional and not math.isfinite(m.settling)):
                cells.append("-")             # (a move that is not a normal throw)
            else:
                cells.append(_format(m.settling) if conventional
                             else f"{_format(m.settling)} / {_format(m.rise)}")
        rows.append([f"{move}: " + ("throw time to detection [s]" if conventional
                                    else "settling / rise [s]"), *cells])
    first = figures[0].first_bearer if figures else ""
    if figures and figures[0].moves:
        rows.append([f"throw at {first} [mm]",
                     *(_format(1e3 * f.moves[0].position) if f.moves else "-"
                       for f in figures)])
    drives = list(dict.fromkeys(d for f in figures for d in f.peak_current))
    for drive in drives:
        rows.append([f"peak current {drive} [A]",
                     *(_format(f.peak_current.get(drive)) for f in figures)])

    def pair(value) -> str:
        return "-" if value is None else f"{_format(value[0])} {value[1]}"

    if not conventional:
        rows.append(["loop gain margin, worst [dB]",
                     *(pair(f.gain_margin) for f in figures)])
        rows.append(["loop phase margin, worst [deg]",
                     *(pair(f.phase_margin) for f in figures)])
        rows.append(["disk margins [dB / deg]",
                     *("-" if f.disk is None else f"{_format(f.disk[0])} / {_format(f.disk[1])}"
                       for f in figures)])
    rows.append(["energy drawn [J]", *(_format(f.drawn, 1) for f in figures)])
    return header, rows


def motors_text(design) -> str:
    """The design's motor constants, per drive where they differ."""
    from switchtwin.casestudy import motor_constants

    groups = motor_constants(design)
    every = len(groups) == 1

    def who(drives) -> str:
        return "every drive" if every else ", ".join(drives)

    return "; ".join(
        (f"K_T = K_b = {kt:g} N m/A" if kt == kb else
         f"K_T = {kt:g} N m/A, K_b = {kb:g} V s/rad") + f" ({who(drives)})"
        for kt, kb, drives in groups)


def _design_loop_text(study) -> str:
    m = study.margins
    if m is None:
        return ""
    routes = [("linearisation" + (" as sampled" if getattr(m, "sampled", None) else ""),
               m.linear)] + ([("nonlinear sweep", m.sweep)] if m.sweep is not None else [])
    from switchtwin.casestudy import paper_topology

    table6 = paper_tables()["table6_controllers"]
    cams = any(b.mechanism == "cam" for b in study.design.bearers)
    return (f"{m.drive}'s position loop, {'cams' if cams else 'cranks'} at {m.angle_deg:g} "
            f"deg, every drive powered: "
            + "; ".join(f"GM {_format(x.gain_margin_db)} dB, PM {_format(x.phase_margin_deg)} "
                        f"deg ({route})" for route, x in routes)
            + (f"; paper {table6['gain_margin_db_final']:g} dB, "
               f"{table6['phase_margin_deg_final']:g} deg" if paper_topology(study.design)
               else ""))


def render_summary(study, failures: list | None = None,
                   width: int = DEFAULT_WIDTH) -> list[str]:
    """The report's answer: the verdict, the stages that failed, each run's verdict and
    what it did on this design, the worst margin to each limit in each run, and the
    headline figures; every sentence from this run's design and scenarios."""
    failures = list(study.failures) + [f for f in (failures or []) if f not in study.failures]
    lines = [f"switchtwin case study: {study.design.name} ({study.design.source})",
             verdict(study, failures), ""]
    lines += render_failures(failures)
    lines.append("Runs (each scenario's verdict, what it did on this design, its file's "
                 "description):")
    for report in _runs(study):
        label = run_label(study, report)
        lines.append(f"  {label}: {'PASS' if report.passed else 'FAIL'}: "
                     f"{report.headline or report.outcome}")
        lines.append(f"    ran: {describe_run(report.run)}"
                     + ("; a variant of the failure scenario with holding brakes, outside "
                        "the verdict" if report is study.brake_failure else ""))
        lines.append(f'    described as: "{report.run.scenario.description}"')
        failed = [r for r in report.requirements if not r.passed]
        if failed:
            lines.append("    fails: " + "; ".join(
                f"{r.name}" + (f" ({r.where})" if r.where and r.where not in r.name else "")
                + f": {_format(r.value)} {r.unit} against {r.limit}" for r in failed))
    missing = [f for f in failures if f.scenario and not any(
        run_label(study, r) == f.scenario for r in _runs(study))]
    for failure in missing:
        lines.append(f"  {failure.scenario}: NO RESULT: stage {failure.stage} failed "
                     f"(above)")
    lines.append("")
    if _runs(study):
        header, rows, _ = margin_matrix(study)
        lines.append("Worst margin to each limit over every move (how far the measured value "
                     "is inside the limit, in the bound's unit; negative: outside, FAIL):")
        lines += _table(header, rows, width, "ll" + "r" * (len(header) - 2), wrap=0, keep=2)
        lines.append("")
        header, rows = headline_matrix(study)
        lines.append("Headline figures:")
        lines += _table(header, rows, width, "l" + "r" * (len(header) - 1), wrap=0)
        lines.append("")
    loop = _design_loop_text(study)
    if loop:
        lines.append(f"Stability margins: {loop}")
    lines.append(f"Motors: {motors_text(study.design)}")
    return wrap_lines(lines, width)


#: The heading that separates the summary from the detail in the full report.
DETAIL_HEADING = "Detail"


def render_case_study(study, failures: list | None = None,
                      width: int = DEFAULT_WIDTH) -> str:
    """The main job's report as text: the summary (:func:`render_summary`), then the
    detail (the design's loop margins, each run's requirements on every move, its live
    loops, energy ledger and notes, the tables over every run), wrapped to ``width``.  A
    scenario whose section cannot be made (its comparisons or ledger fail) says so in
    place and is added to ``failures`` (a list, given to collect them), listed with
    ``study.failures`` in the summary and before the closing verdict."""
    from switchtwin.casestudy import stage_failure

    failures = [] if failures is None else failures
    detail: list[str] = []
    for report in _runs(study):
        label = run_label(study, report)
        try:
            section = _scenario_lines(study, report, label, width)
        except Exception as error:       # this scenario's section: reported, the rest goes on
            failure = stage_failure(report.run.scenario.name, "report", error)
            failures.append(failure)
            section = [f"Scenario {label}: its report stopped: {failure.message}", ""]
        detail += section
    try:
        detail += _study_lines(study, width)
    except Exception as error:           # the sections over every scenario: reported
        failures.append(stage_failure(None, "report", error))
    every = list(study.failures) + [f for f in failures if f not in study.failures]
    lines = [*render_summary(study, failures, width), ""]
    lines += [f"{DETAIL_HEADING} (every requirement of every move, the live loops, the energy "
              "ledgers, the notes against the paper):", ""]
    lines += _design_margin_lines(study, width) + detail
    lines += render_failures(every)
    lines.append(verdict(study, every))
    return "\n".join(wrap_lines(lines, width))


def render_brief(study, failures: list | None = None, width: int = DEFAULT_WIDTH) -> str:
    """What ``switchtwin run`` prints without ``--verbose``: the summary, then the tables
    over every run (healthy drives' currents, terminal states, controllers, sensitivity);
    the detail is in report.txt / report.html."""
    lines = [*render_summary(study, failures, width), ""]
    with contextlib.suppress(Exception):   # (the full report records it: render_case_study)
        lines += _study_lines(study, width, brief=True)
    return "\n".join(wrap_lines(lines, width)).rstrip("\n")


def _design_margin_lines(study, width: int) -> list[str]:
    m = study.margins
    if m is None:
        return []
    sampled = getattr(m, "sampled", None)
    lines = [f"Stability margins of {m.drive}'s position loop, cams held at {m.angle_deg:g} "
             f"deg, every drive powered (inner loops closed, rail load included; each "
             f"scenario's live loops are below)"
             + ("" if sampled is None else
                f", as sampled ({sampling_summary(sampled.sampling)}): closed loop "
                f"{'stable' if sampled.stable else 'UNSTABLE'}, spectral radius "
                f"{sampled.spectral_radius:.6f}") + ":"]
    rows = [["linearisation" + (" as sampled" if sampled is not None else ""),
             _format(m.linear.gain_margin_db),
             _format(m.linear.phase_crossover, 1), _format(m.linear.phase_margin_deg),
             _format(m.linear.gain_crossover, 3)]]
    if m.sweep is not None:
        rows.append(["nonlinear sweep", _format(m.sweep.gain_margin_db),
                     _format(m.sweep.phase_crossover, 1), _format(m.sweep.phase_margin_deg),
                     _format(m.sweep.gain_crossover, 3)])
    table6 = paper_tables()["table6_controllers"]
    rows.append(["paper (final)", f"{table6['gain_margin_db_final']:g}", "-",
                 f"{table6['phase_margin_deg_final']:g}", "-"])
    lines += _table(["route", "GM dB", "w_pc rad/s", "PM deg", "w_gc rad/s"], rows, width,
                    "lrrrr")
    return [*lines, ""]


def _scenario_lines(study, report, label: str, width: int = DEFAULT_WIDTH) -> list[str]:
    """One run's section of the report."""
    scenario = report.run.scenario
    lines: list[str] = []
    lines += [f"Scenario {label}: {scenario.description}",
              f"  on {report.run.design.name}: {describe_run(report.run)}",
              f"  {'PASS' if report.passed else 'FAIL'}: {report.outcome}",
              f"  solver: {solver_summary(report.run)}"]
    if report.loops is not None:
        lines += indent(render_loops(report.loops))
    lines += indent(render_requirements(report.requirements, width - 2))
    peaks = ", ".join(f"{d} {v:.2f}" for d, v in report.metrics.peak_current.items())
    lines.append(f"  peak currents [A]: {peaks}")
    lines += render_energy(report.run, width)
    if report.energy_note:
        lines.append(f"  energy returned: {report.energy_note}")
    for quantity, ours, paper, note in report.comparisons:
        difference = "" if paper is None else f" ({100 * (ours - paper) / paper:+.0f} %)"
        lines.append(f"  vs paper: {quantity}: ours {ours:.2f}, paper {_format(paper)}"
                     f"{difference}" + (f"; why: {note}" if note else ""))
    lines.append("")
    return lines


def _study_lines(study, width: int = DEFAULT_WIDTH, brief: bool = False) -> list[str]:
    """The sections over every scenario: healthy currents, controllers, sensitivity (in
    ``brief``, only its runs that flip a verdict)."""
    lines: list[str] = []
    changes = healthy_current_changes(study)
    if changes:
        lines.append("Healthy drives' peak currents [A], normal against the failure runs:")
        rows = [[d, f"{n:.2f}", f"{f:.2f} ({f - n:+.2f})",
                 "-" if b is None else f"{b:.2f} ({b - n:+.2f})"] for d, n, f, b in changes]
        lines += _table(["drive", "normal", "failure, friction only", "failure, brake"], rows,
                        width, "lrrr")
        lines.append("")
    terminals = getattr(study, "terminals", ())
    if terminals:
        name = terminals[0].scenario
        words = {"open": "open", "short": "shorted", "diode": "freewheel diode"}
        survived = [words[r.terminal] for r in terminals if r.passed]
        lines.append(f"{name} with the failed drives' terminals open, shorted or on a "
                     "freewheel diode (every requirement but the loop margins judged on "
                     "each run; a failed drive's peak current is its own circuit's):")
        rows = [[words[r.terminal], "PASS" if r.passed else "FAIL",
                 f"{max(r.peak_current.values()):.1f} "
                 f"({max(r.peak_current, key=r.peak_current.get)})",
                 ", ".join(r.failed) or "-"] for r in terminals]
        lines += _table(["terminals", "verdict", "peak A (drive)", "failed requirements"],
                        rows, width, "llrl", wrap=3)
        lines.append("  The redundancy survives " + (
            "with " + " and ".join(survived) + " terminals" if survived else "none of them")
            + ".")
        lines.append("")
    if study.controllers:
        first = study.design.drive_names[0]
        lines.append(f"Controllers (paper Table 6), {first} on the 0 -> 180 deg throw:")
        rows = [[r.name, _format(r.rise_time), _format(r.settling_time), _format(r.peak_current),
                 "-" if r.paper is None else f"{r.paper[0]:g} / {r.paper[1]:g} / {r.paper[2]:g}"]
                for r in study.controllers]
        lines += _table(["controller", "rise s", "settling s", "peak A",
                         "paper rise / settling / peak"], rows, width, "lrrrr")
        sampled = [name for name, c in study.design.controllers.items()
                   if c.digital is not None]
        if sampled:
            lines.append(f"  Not in the table: {', '.join(sampled)} (sampled; its runs take the "
                         f"reference path, an event at every sample, minutes for this throw: "
                         f"run a scenario with it by name)")
        faster = [r for r in study.controllers if r.paper is not None and r.name != "final"]
        if faster and all(r.peak_current < r.paper[2] for r in faster):
            papers = sorted(r.paper[2] for r in faster)
            ours = sorted(r.peak_current for r in faster)
            lines.append(f"  Our faster controllers peak at {ours[0]:.1f}-{ours[-1]:.1f} A, "
                         f"below the paper's {papers[0]:g}-{papers[-1]:g} A: the speed "
                         f"feedforward supplies the move's speed, so the loops do not need "
                         f"large errors (and currents) to make it.")
        lines.append("")
    if study.sensitivity is not None:
        lines += render_sensitivity(study.sensitivity, width, flipping_only=brief)
    return lines


def energy_ledgers(run) -> tuple[Any, list[tuple[str, Any]]]:
    """A run's energy ledger over the whole run, and over each move (label, ledger)."""
    from switchtwin.energy import command_windows

    result = run.result
    whole = result.energy()
    moves = [(label, result.energy(start, end)) for label, start, end in
             command_windows(run.scenario.commands, float(result.time[-1]))]
    return whole, moves


def _motor_constants_line(run, ledger) -> str:
    """The run's motor constants, per drive where they differ, and what a pair that is
    not one constant makes from nowhere (the ledger's mismatch line)."""
    from switchtwin.casestudy import motor_constants

    groups = motor_constants(run.design)
    every = len(groups) == 1

    def who(drives) -> str:
        return "" if every else f" ({', '.join(drives)})"

    if ledger.energy_consistent:
        values = ", ".join(f"{kt:g} N m/A{who(drives)}" for kt, _, drives in groups)
        return (f"  motors: one motor constant{'' if every else ' each'}, K_T = K_b = "
                f"{values} (energy-consistent)")
    share = 100 * ledger.made / ledger.supplied if ledger.supplied > 0 else math.nan
    pairs = "; ".join(f"K_T = {kt:g} N m/A, K_b = {kb:g} V s/rad{who(drives)}"
                      for kt, kb, drives in groups)
    return (f"  motors: the paper's pair {pairs}: NOT ENERGY-CONSISTENT, the mismatch makes "
            f"{ledger.made:.2f} J from nowhere ({share:.1f} % of the supplied energy)")


def render_energy(run, width: int = DEFAULT_WIDTH) -> list[str]:
    """A run's energy ledger as report lines: J per line, per drive, the rails, the links
    (decks, hoppers), the total, the closure residual, and the supply of each move."""
    from switchtwin.energy import CLOSURE, LOSS, NONCONSERVATIVE, SOURCE, STORED, TERMS

    whole, moves = energy_ledgers(run)
    values = whole.values
    drives = list(run.result.drives)
    rails = [str(r) for r in run.result.dataset["rail"].to_numpy()]
    links = [str(p) for p in values["part"].to_numpy() if str(p) not in drives + rails]
    columns = [*drives, "rails", "links"]
    groups = [[d] for d in drives] + [rails, links]
    prefix = {SOURCE: "+", LOSS: "-", STORED: "-d ", NONCONSERVATIVE: "-nc "}
    rows = []
    for term in TERMS:
        line = values.sel(term=term.name).to_numpy()
        cells = []
        for group in groups:
            picked = values.sel(term=term.name, part=group).to_numpy()
            cells.append("" if np.all(np.isnan(picked)) else f"{np.nansum(picked):.2f}")
        total = whole.total(term.name)
        if np.nanmax(np.abs(line)) < 5e-4 and term.name not in ("supply",
                                                                  "motor_constant_mismatch"):
            continue
        label = f"{prefix.get(term.kind, '  ')}{term.name}"
        if term.kind not in (SOURCE, LOSS, STORED, NONCONSERVATIVE):
            label = f"({term.name})"
            total_text = ""
        else:
            total_text = f"{total:.2f}"
        rows.append([label, *cells, total_text])
    residual = whole.residual
    rows.append(["= residual", *([""] * len(columns)), f"{residual:.3f}"])
    state = "closes" if whole.closes() else "DOES NOT CLOSE"
    lines = [f"  energy ledger [J], {whole.start:g}-{whole.end:g} s (+ given, - lost, -d "
             f"stored change, -nc taken by a law without a potential, (in brackets) moved "
             f"between parts): {whole.drawn:.1f} J drawn from the supply, "
             f"{whole.returned:.1f} J returned by back-driven motors; residual "
             f"{residual:+.3f} J = {100 * whole.relative_residual:+.3f} % of the energy drawn, "
             f"{state} within {100 * CLOSURE:g} %"]
    lines += indent(_table(["line", *columns, "total"], rows, width - 4,
                           "l" + "r" * (len(columns) + 1)), "    ")
    lines.append(_motor_constants_line(run, whole))
    if moves:
        lines.append("  per move, drawn / net supply [J]: " + "; ".join(
            f"{label} ({ledger.start:g}-{ledger.end:g} s) {ledger.drawn:.1f} / "
            f"{ledger.supplied:.1f} (residual {100 * ledger.relative_residual:+.2f} %)"
            for label, ledger in moves))
    return lines


def energy_to_dict(run) -> dict[str, Any]:
    """A run's ledger (whole run and each move) as plain data."""
    whole, moves = energy_ledgers(run)
    data = whole.to_dict()
    data["moves"] = [{"move": label, **ledger.to_dict()} for label, ledger in moves]
    for move in data["moves"]:
        move.pop("descriptions")
    return data


def solver_summary(run) -> str:
    """Which path integrated a run, its wall time and the real-time factor."""
    attrs = run.result.attrs
    wall = float(attrs.get("solver_wall_s", float("nan")))
    methods = attrs.get("solver_methods")
    text = (f"{attrs.get('solver_path', 'reference')} path"
            f"{f' ({methods.upper()})' if methods else ''}, {1e3 * wall:.0f} ms wall for "
            f"{run.scenario.duration:g} s simulated ({run.scenario.duration / wall:.0f}x real "
            f"time)")
    if "solver_steps" in attrs:
        text += f", {attrs['solver_steps']:.0f} steps"
    if attrs.get("solver_fallback"):
        text += f"; {attrs['solver_fallback']}"
    return text


def case_study_to_dict(study, failures: list | None = None) -> dict[str, Any]:
    """The case study as plain data; ``failures`` as in :func:`render_case_study` (a
    scenario whose data cannot be made is added, and left out of ``scenarios``), and
    ``failures`` in the data: ``study.failures`` and those."""
    from switchtwin.casestudy import stage_failure

    failures = [] if failures is None else failures

    def margins(value):
        return None if value is None else dataclasses.asdict(value)

    data: dict[str, Any] = {"design": study.design.name, "passed": study.passed}
    if study.margins is not None:
        data["margins"] = {"drive": study.margins.drive, "angle_deg": study.margins.angle_deg,
                           "linear": margins(study.margins.linear),
                           "sweep": margins(study.margins.sweep),
                           "paper": {"gain_margin_db":
                                     paper_tables()["table6_controllers"]["gain_margin_db_final"],
                                     "phase_margin_deg":
                                     paper_tables()["table6_controllers"]["phase_margin_deg_final"]},
                           "sweep_points": [{"omega": w, "sweep_db": 20 * math.log10(abs(a)),
                                             "sweep_deg": math.degrees(np.angle(a)),
                                             "linear_db": 20 * math.log10(abs(b)),
                                             "linear_deg": math.degrees(np.angle(b))}
                                            for w, a, b in study.margins.sweep_points]}
    runs = study.scenarios + ([study.brake_failure] if study.brake_failure else [])
    data["scenarios"] = []
    for r in runs:
        try:
            data["scenarios"].append(_scenario_dict(r))
        except Exception as error:       # this scenario's data: reported, the rest goes on
            failures.append(stage_failure(r.run.scenario.name, "report", error))
    try:
        changes = healthy_current_changes(study)
    except Exception as error:
        failures.append(stage_failure(None, "report", error))
        changes = []
    data["terminal_states"] = [dataclasses.asdict(row)
                               for row in getattr(study, "terminals", ())]
    data["healthy_current_changes"] = [{"drive": d, "normal_A": n, "failure_A": f,
                                        "failure_brake_A": b} for d, n, f, b in changes]
    if study.sensitivity is not None:
        data["sensitivity"] = {"wall_s": study.sensitivity.wall_s,
                               "runs": study.sensitivity.runs,
                               "rows": [dataclasses.asdict(r) for r in study.sensitivity.rows]}
    data["controllers"] = [{"name": r.name, "rise_time_s": r.rise_time,
                            "settling_time_s": r.settling_time, "peak_current_B1M1_A":
                            r.peak_current, "paper": r.paper} for r in study.controllers]
    every = list(study.failures) + [f for f in failures if f not in study.failures]
    data["failures"] = [dataclasses.asdict(f) for f in every]
    data["passed"] = study.passed and not every
    try:
        summary = summary_to_dict(study, every)
    except Exception as error:           # the summary's data: reported, the rest is kept
        failures.append(stage_failure(None, "report", error))
        summary = None
    data = {"design": data.pop("design"), "passed": data.pop("passed"), "summary": summary,
            **data}
    return _plain(data)


def summary_to_dict(study, failures: list) -> dict[str, Any]:
    """The summary (:func:`render_summary`) as plain data: the verdict, and per run its
    verdict, outcome, what it did, its file's description, the requirements it fails,
    the worst margin to each limit (:class:`switchtwin.casestudy.LimitMargin`) and the
    headline figures (:class:`switchtwin.casestudy.Headline`)."""
    from switchtwin.casestudy import headline, worst_margins

    runs = []
    for r in _runs(study):
        runs.append({
            "run": run_label(study, r), "scenario": r.run.scenario.name,
            "variant": "brake" if r is study.brake_failure else None,
            "passed": r.passed, "outcome": r.headline or r.outcome,
            "ran": describe_run(r.run), "description": r.run.scenario.description,
            "failed": [q.name for q in r.requirements if not q.passed],
            "limits": [dataclasses.asdict(m) for m in worst_margins(r.requirements)],
            "figures": dataclasses.asdict(headline(r))})
    return {"verdict": verdict(study, failures), "runs": runs,
            "stability": _design_loop_text(study), "motors": motors_text(study.design)}


def _scenario_dict(r) -> dict[str, Any]:
    """One scenario's report as plain data."""
    return {
        "name": r.run.scenario.name, "brake": r.run.design.brake, "controller": r.run.controller,
        "solver": {key[len("solver_"):]: value for key, value in
                   r.run.result.attrs.items() if key.startswith("solver_")},
        "passed": r.passed, "throw_completed": r.throw_completed, "outcome": r.outcome,
        "requirements": [{**dataclasses.asdict(q), "margin": q.margin} for q in r.requirements],
        "loops": None if r.loops is None else {
            "angle_deg": math.degrees(r.loops.angle), "live": list(r.loops.drives),
            "dead": list(r.loops.dead),
            "dead_cam_angles_deg": [math.degrees(a) for a in r.loops.dead_angles],
            "single": {d: dataclasses.asdict(m) for d, m in r.loops.single.items()},
            "disk": dataclasses.asdict(r.loops.disk),
            **({} if getattr(r.loops, "levels", None) is None else {"sampled": {
                "sampling": sampling_summary(r.loops.sampling),
                "spectral_radius": r.loops.spectral_radius, "stable": r.loops.stable,
                "levels": {name: {"rate_Hz": level.rate, "unstable": level.unstable,
                                  "single": {d: dataclasses.asdict(m)
                                             for d, m in level.single.items()},
                                  "disk": dataclasses.asdict(level.disk)}
                           for name, level in r.loops.levels.items()}}})},
        "tracking_error_deg": [{"move": m.move.name, **{d: math.degrees(e) for d, e in
                                                      m.tracking_error.items()}}
                               for m in r.metrics.moves],
        "peak_current_A": r.metrics.peak_current,
        "lift_mm": {k: 1e3 * v for k, v in r.metrics.lift.items()},
        "throw_mm": {k: 1e3 * v for k, v in r.metrics.throw.items()},
        "step": {k: dataclasses.asdict(v) for k, v in r.metrics.step.items()},
        "paper_comparison": [{"quantity": q, "ours": o, "paper": p, "why": n}
                             for q, o, p, n in r.comparisons],
        "energy": energy_to_dict(r.run),
        "energy_note": r.energy_note,
    }


# -- the page: report.html -------------------------------------------------------------------
_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 72em;
       padding: 0 1em; color: #1b1b1b; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.55em; vertical-align: top; }
th { background: #f1f1f1; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.pass { color: #116b2b; } .fail { color: #b00020; font-weight: bold; }
p.verdict { font-size: 1.15em; font-weight: bold; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; white-space: pre-line; color: #333; }
pre { font-size: 0.8em; background: #fafafa; border: 1px solid #ddd; padding: 0.8em;
      overflow-x: auto; }
"""


def _html_table(header: list[str], rows: list[list[str]], numeric_from: int = 1,
                classes: list[list[str]] | None = None) -> str:
    head = "".join(f"<th>{html.escape(h).replace(chr(10), '<br>')}</th>" for h in header)
    body = []
    for k, row in enumerate(rows):
        cells = []
        for i, cell in enumerate(row):
            names = ["num"] if i >= numeric_from else []
            if classes is not None and classes[k][i]:
                names.append(classes[k][i])
            attribute = f' class="{" ".join(names)}"' if names else ""
            cells.append(f"<td{attribute}>{html.escape(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def render_html(study, text: str, figures: list[tuple[str, bytes]],
                failures: list | None = None) -> str:
    """report.html: one self-contained page (no file or address outside it) with the
    summary's tables, every figure as an embedded PNG (``figures``: (title, PNG bytes))
    and the full text report."""
    failures = list(study.failures) + [f for f in (failures or []) if f not in study.failures]
    every_pass = study.passed and not failures
    title = f"switchtwin case study: {study.design.name}"
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(title)} ({html.escape(study.design.source)})</h1>",
             f'<p class="verdict {"pass" if every_pass else "fail"}" id="verdict">'
             f"{html.escape(verdict(study, failures))}</p>"]
    if failures:
        parts.append("<h2>Stages that failed</h2><ul>" + "".join(
            f"<li>{html.escape(f.describe())}</li>" for f in failures) + "</ul>")
    runs = _runs(study)
    parts.append('<h2 id="summary">Summary</h2>')
    rows = [[run_label(study, r), "PASS" if r.passed else "FAIL", r.headline or r.outcome,
             describe_run(r.run), r.run.scenario.description] for r in runs]
    parts.append(_html_table(["run", "verdict", "outcome", "what it ran on this design",
                              "its file's description"], rows, numeric_from=99,
                             classes=[["", "pass" if r.passed else "fail", "", "", ""]
                                      for r in runs]))
    if runs:
        header, rows, verdicts = margin_matrix(study)
        parts.append("<h2>Worst margin to each limit</h2><p>Over every move: how far the "
                     "measured value is inside the limit, in the bound's unit; negative: "
                     "outside.</p>")
        parts.append(_html_table(header, rows, numeric_from=2, classes=[
            ["", ""] + ["" if v is None else "pass" if v else "fail" for v in row]
            for row in verdicts]))
        header, rows = headline_matrix(study)
        parts.append("<h2>Headline figures</h2>" + _html_table(header, rows))
    loop = _design_loop_text(study)
    if loop:
        parts.append(f"<p>Stability margins: {html.escape(loop)}</p>")
    parts.append(f"<p>Motors: {html.escape(motors_text(study.design))}</p>")
    parts.append('<h2 id="figures">Figures</h2>')
    if not figures:
        parts.append("<p>No figures in this run.</p>")
    for caption, png in figures:
        data = base64.b64encode(png).decode("ascii")
        first = caption.splitlines()[0] if caption else ""
        parts.append(f'<figure><img alt="{html.escape(first)}" '
                     f'src="data:image/png;base64,{data}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append('<h2 id="report">Full report</h2>'
                 f"<pre>{html.escape(text)}</pre></body></html>")
    return "\n".join(parts) + "\n"

