"""Figures (Matplotlib, no screen needed).  Each function returns a Figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from switchtwin.results import Result
from switchtwin.validation import ValidationReport


def rail_validation_figure(report: ValidationReport) -> Figure:
    """Deflected profiles of the four bearer cases, FE against analytical (paper Fig. 5)."""
    figure, (vertical, lateral) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for colour, profile in zip(colours, report.profiles, strict=False):
        label = f"case {profile.case}"
        for axis, fe, analytic in ((vertical, profile.fe_vertical,
                                    profile.euler_bernoulli_vertical),
                                   (lateral, profile.fe_lateral,
                                    profile.euler_bernoulli_lateral)):
            axis.plot(profile.x, 1e3 * analytic, color=colour, lw=1.2,
                      label=f"{label} analytical (E-B)")
            axis.plot(profile.fe_x, 1e3 * fe, "o", color=colour, ms=3.2, mfc="none",
                      label=f"{label} FE-Rail")
    for axis, title in ((vertical, "(a) vertical deflection, self-weight included"),
                        (lateral, "(b) lateral deflection")):
        axis.set_title(title)
        axis.set_xlabel("x along the rail from the clamp [m]")
        axis.set_ylabel("deflection [mm]")
        axis.grid(True, alpha=0.3)
    vertical.legend(fontsize=7, ncol=2)
    figure.suptitle(f"FE-Rail against the analytical cantilever: {report.design}, "
                    f"N = {report.n_elements}")
    return figure


@dataclass(frozen=True)
class RunMarks:
    """What a run figure draws beside the signals, from the run's scenario and its
    requirement checks: the command instants and the fault instants (time [s], label),
    the shaped command [rad] on the result's time, the tracking limit of each move
    (start, end [s], band [deg]), each move's settling deadline [s], the current limit
    [A], each bearer's least lift during a move (bearer, start, end [s], limit [mm]) and
    the targets at a move's end (axis "lateral" or "vertical", bearer, time [s], low,
    high [mm])."""

    commands: tuple[tuple[float, str], ...] = ()
    faults: tuple[tuple[float, str], ...] = ()
    command: np.ndarray | None = None
    tracking: tuple[tuple[float, float, float], ...] = ()
    settling: tuple[float, ...] = ()
    current_limit: float | None = None
    lifts: tuple[tuple[str, float, float, float], ...] = ()
    targets: tuple[tuple[str, str, float, float, float], ...] = ()


def _bearer_of(name: str, bearers: list[str]) -> str | None:
    """The bearer a limit's name is about ("lift at B2", "B3 on the rail's shape")."""
    for bearer in sorted(bearers, key=len, reverse=True):
        if name.endswith(f" at {bearer}") or name.startswith(f"{bearer} on "):
            return bearer
    return None


def run_marks(report) -> RunMarks:
    """The :class:`RunMarks` of a scenario's report (a
    :class:`switchtwin.casestudy.ScenarioReport`): its scenario's commands and faults,
    and the limits its requirements were judged against (their own bounds)."""
    from switchtwin.casestudy import limit_name
    from switchtwin.control.command import SigmoidCommand
    from switchtwin.report import fault_text

    run = report.run
    scenario, design, result = run.scenario, run.design, run.result
    commands, previous = [], 0.0
    for moment, angle in scenario.commands:
        commands.append((moment, f"command {np.rad2deg(previous):g} -> "
                                 f"{np.rad2deg(angle):g} deg"))
        previous = angle
    faults = tuple((f.time, fault_text(f, design)) for f in scenario.faults)
    shaping = design.controller(run.controller).command_duration
    command = SigmoidCommand(scenario.commands, shaping)(result.time)
    moves = {m.move.name: m.move for m in report.metrics.moves}
    tracking, settling, lifts, targets = [], [], [], []
    current = None
    bearers = list(result.bearers)
    for r in report.requirements:
        name, move = limit_name(r), moves.get(r.move)
        bearer = _bearer_of(name, bearers)
        if r.unit == "A" and r.high is not None:
            current = r.high
        elif move is None:
            continue
        elif name == "tracking error" and r.high is not None:
            tracking.append((move.command_time, move.window_end, r.high))
        elif name == "settling time" and r.high is not None:
            settling.append(move.command_time + r.high)
        elif bearer is not None and name.startswith("lift at ") and r.low is not None:
            lifts.append((bearer, move.command_time, move.window_end, r.low))
        elif bearer is not None and r.low is not None and r.high is not None:
            axis = "vertical" if name.startswith("level at ") else "lateral"
            targets.append((axis, bearer, move.window_end, r.low, r.high))
    return RunMarks(tuple(commands), faults, command, tuple(tracking), tuple(settling),
                    current, tuple(lifts), tuple(targets))


def run_figure(result: Result, title: str = "", marks: RunMarks | None = None) -> Figure:
    """One run: cam angles, motor currents, and every rail's lateral and vertical
    displacement at its bearers (one line style per rail); with ``marks``, the shaped
    command, the requirement limits, and the command and fault instants."""
    time = result.time
    figure, axes = plt.subplots(2, 2, figsize=(11, 7.4), sharex=True, constrained_layout=True)
    (angles, currents), (lateral, vertical) = axes
    styles = ("-", "--", ":", "-.")
    for index, drive in enumerate(result.drives):
        style = styles[(int(drive[-1]) - 1) % 4 if drive[-1].isdigit() else index % 4]
        angles.plot(time, np.rad2deg(result.signal("cam_angle", drive=drive)), style,
                    label=drive)
        currents.plot(time, result.signal("current", drive=drive), style, label=drive)
    rails = result._label_list("rail")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {b: colours[k % len(colours)] for k, b in enumerate(result.bearers)}
    for k, rail in enumerate(rails):
        for bearer in result.bearers:
            y = result.signal("lateral", bearer=bearer, rail=rail)
            if np.isnan(y[0]):
                continue
            style = dict(color=colour[bearer], ls=styles[k % 4], lw=1.3 if k == 0 else 1.0)
            lateral.plot(time, 1e3 * y, label=f"{bearer} {rail}", **style)
            vertical.plot(time, 1e3 * result.signal("vertical", bearer=bearer, rail=rail),
                          label=f"{bearer} {rail}", **style)
    rail_names = ", ".join(f"{rail} {'solid' if k == 0 else 'dashed' if k == 1 else styles[k % 4]}"
                           for k, rail in enumerate(rails))
    angles.set_ylabel("cam angle [deg]")
    currents.set_ylabel("armature current [A]")
    lateral.set_ylabel(f"lateral at bearer [mm] (rail {rail_names})")
    vertical.set_ylabel(f"vertical at bearer [mm] (rail {rail_names})")
    if marks is not None:
        _draw_marks(marks, time, angles, currents, lateral, vertical, colour)
    for axis in axes.ravel():
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=6.5, ncol=3)
    for axis in axes[1]:
        axis.set_xlabel("time [s]")
    figure.suptitle(title or f"{result.attrs.get('design', '')}: "
                    f"faults {result.attrs.get('faults', 'none')}", fontsize=10)
    return figure


def _draw_marks(marks: RunMarks, time: np.ndarray, angles, currents, lateral, vertical,
                colour: dict[str, str]) -> None:
    """The requirement limits, the shaped command, the command and fault instants."""
    if marks.command is not None:
        angles.plot(time, np.rad2deg(marks.command), color="k", lw=0.8, ls=(0, (4, 2)),
                    label="shaped command")
        for k, (start, end, band) in enumerate(marks.tracking):
            inside = (time >= start) & (time <= end)
            command = np.rad2deg(marks.command[inside])
            angles.fill_between(time[inside], command - band, command + band, color="k",
                                alpha=0.12, lw=0,
                                label=f"tracking limit +-{band:.3g} deg" if k == 0 else None)
    for k, moment in enumerate(marks.settling):
        angles.axvline(moment, color="tab:purple", lw=0.9, ls=(0, (1, 2)),
                       label="settling deadline (requirement)" if k == 0 else None)
    if marks.current_limit is not None:
        for sign in (1.0, -1.0):
            currents.axhline(sign * marks.current_limit, color="tab:red", lw=1.0, ls="--",
                             label=f"requirement |i| < {marks.current_limit:g} A"
                             if sign > 0 else None)
    seen: set[str] = set()
    for bearer, start, end, low in marks.lifts:
        vertical.hlines(low, start, end, colors=colour.get(bearer, "k"), linestyles=":",
                        lw=1.2, label=f"{bearer} lift limit {low:g} mm"
                        if bearer not in seen else None)
        seen.add(bearer)
    labelled = False
    for axis_name, bearer, moment, low, high in marks.targets:
        axis = lateral if axis_name == "lateral" else vertical
        axis.errorbar(moment, 0.5 * (low + high), yerr=0.5 * (high - low), fmt="none",
                      ecolor=colour.get(bearer, "k"), elinewidth=2.0, capsize=5,
                      label=None if labelled else "target at the move's end")
        labelled = True
    for axis in (angles, currents, lateral, vertical):
        for moment, label in marks.commands:
            axis.axvline(moment, color="0.45", lw=0.8, ls=":",
                         label=f"{label} at {moment:g} s" if axis is angles else None)
        for moment, label in marks.faults:
            axis.axvline(moment, color="tab:red", lw=1.0, ls="-.",
                         label=label if axis is angles else None)


def controllers_figure(rows, drive: str = "B1M1", design: str = "") -> Figure:
    """Paper Fig. 8: the first drive's (``drive``) cam angle and current for each
    controller."""
    figure, (angles, currents) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                                              constrained_layout=True)
    for row in rows:
        angles.plot(row.time, np.rad2deg(row.angle), label=row.name)
        currents.plot(row.time, row.current, label=row.name)
    angles.set_ylabel(f"{drive} cam angle [deg]")
    currents.set_ylabel(f"{drive} current [A]")
    currents.set_xlabel("time [s]")
    for axis in (angles, currents):
        axis.grid(True, alpha=0.3)
        axis.legend()
    figure.suptitle(f"{design + ': ' if design else ''}each controller on the 0 -> 180 deg "
                    f"throw, {drive} (paper Fig. 8)")
    return figure


def margins_figure(report) -> Figure:
    """Paper Fig. 9: Bode and Nichols charts of the loop, sweep points marked."""
    frequencies, response = report.frequencies, report.response
    gain = 20 * np.log10(np.abs(response))
    phase = np.rad2deg(np.unwrap(np.angle(response)))
    figure = plt.figure(figsize=(12, 5.5), constrained_layout=True)
    grid = figure.add_gridspec(2, 2)
    magnitude = figure.add_subplot(grid[0, 0])
    angle = figure.add_subplot(grid[1, 0], sharex=magnitude)
    nichols = figure.add_subplot(grid[:, 1])
    magnitude.semilogx(frequencies, gain, label="linearisation")
    angle.semilogx(frequencies, phase)
    nichols.plot(phase, gain, label="linearisation")
    if report.sweep_points:
        omega = np.array([p[0] for p in report.sweep_points])
        swept = np.array([p[1] for p in report.sweep_points])
        sweep_gain = 20 * np.log10(np.abs(swept))
        sweep_phase = np.rad2deg(np.angle(swept))
        # Put each sweep phase on the branch of the plotted (unwrapped) linear phase.
        reference = np.interp(np.log(omega), np.log(frequencies), phase)
        sweep_phase = sweep_phase + 360.0 * np.round((reference - sweep_phase) / 360.0)
        magnitude.semilogx(omega, sweep_gain, "o", mfc="none", label="nonlinear sweep")
        angle.semilogx(omega, sweep_phase, "o", mfc="none")
        nichols.plot(sweep_phase, sweep_gain, "o", mfc="none", label="nonlinear sweep")
    m = report.linear
    magnitude.axhline(0.0, color="k", lw=0.6)
    angle.axhline(-180.0, color="k", lw=0.6)
    nichols.axhline(0.0, color="k", lw=0.6)
    nichols.axvline(-180.0, color="k", lw=0.6)
    magnitude.set_ylabel("|L| [dB]")
    angle.set_ylabel("phase of L [deg]")
    angle.set_xlabel("frequency [rad/s]")
    nichols.set_xlabel("open-loop phase [deg]")
    nichols.set_ylabel("open-loop gain [dB]")
    nichols.set_title(f"Nichols: GM {m.gain_margin_db:.1f} dB at {m.phase_crossover:.0f} rad/s, "
                      f"PM {m.phase_margin_deg:.1f} deg at {m.gain_crossover:.2f} rad/s")
    for axis in (magnitude, angle, nichols):
        axis.grid(True, which="both", alpha=0.3)
    magnitude.legend()
    figure.suptitle(f"Loop of {report.drive}'s position controller, cams at "
                    f"{report.angle_deg:g} deg (paper Fig. 9)")
    return figure
