"""Figures (Matplotlib, no screen needed).  Each function returns a Figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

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


def run_figure(result: Result, title: str = "") -> Figure:
    """One run: cam angles, motor currents, and the first rail's displacement at its
    bearers."""
    time = result.time
    figure, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    (angles, currents), (lateral, vertical) = axes
    styles = ("-", "--", ":", "-.")
    for index, drive in enumerate(result.drives):
        style = styles[(int(drive[-1]) - 1) % 4 if drive[-1].isdigit() else index % 4]
        angles.plot(time, np.rad2deg(result.signal("cam_angle", drive=drive)), style,
                    label=drive)
        currents.plot(time, result.signal("current", drive=drive), style, label=drive)
    rail = result._label_list("rail")[0]
    for bearer in result.bearers:
        y = result.signal("lateral", bearer=bearer, rail=rail)
        if np.isnan(y[0]):
            continue
        lateral.plot(time, 1e3 * y, label=bearer)
        vertical.plot(time, 1e3 * result.signal("vertical", bearer=bearer, rail=rail),
                      label=bearer)
    angles.set_ylabel("cam angle [deg]")
    currents.set_ylabel("armature current [A]")
    lateral.set_ylabel(f"rail {rail} lateral at bearer [mm]")
    vertical.set_ylabel(f"rail {rail} vertical at bearer [mm]")
    for axis in axes.ravel():
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7, ncol=3)
    for axis in axes[1]:
        axis.set_xlabel("time [s]")
    figure.suptitle(title or f"{result.attrs.get('design', '')}: "
                    f"faults {result.attrs.get('faults', 'none')}")
    return figure


def controllers_figure(rows) -> Figure:
    """Paper Fig. 8: the first drive's cam angle and current for each controller."""
    figure, (angles, currents) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                                              constrained_layout=True)
    for row in rows:
        angles.plot(row.time, np.rad2deg(row.angle), label=row.name)
        currents.plot(row.time, row.current, label=row.name)
    angles.set_ylabel("B1M1 cam angle [deg]")
    currents.set_ylabel("B1M1 current [A]")
    currents.set_xlabel("time [s]")
    for axis in (angles, currents):
        axis.grid(True, alpha=0.3)
        axis.legend()
    figure.suptitle("Dynamic performance of the controllers (paper Fig. 8)")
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
