"""Plotly figures of a run (and of a pinned run beside it), as plain dicts.

Plain dicts rather than ``plotly.graph_objects``: the browser gets the same JSON,
and building them costs a few milliseconds instead of a validation pass per trace.
The time plots show every ``DISPLAY_STEP`` (the result itself, and every verdict,
keep the solver's full output).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from switchtwin.scenarios import ScenarioRun

#: Time step of the plotted curves [s]: the result is sampled every 1 ms (an event
#: time twice); the plots take it every 20 ms on a uniform grid (Plotly's x0 and dx,
#: no time arrays), which keeps each update small (12 s: 600 points a curve) and
#: still draws the current transients (about 1 s long) with 50 points a second.
DISPLAY_STEP = 0.02
#: One colour per bearer (cycled); the second drive or rail B is dashed.
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
           "#17becf")
#: (signal, title, unit shown, scale from SI) of the time plots, keyed by graph id.
TIME_PLOTS = {
    "cam-angle": ("cam_angle", "Cam angles", "deg", 180.0 / np.pi),
    "current": ("current", "Motor currents", "A", 1.0),
    "lateral": ("lateral", "Rail lateral deflection at the bearers", "mm", 1e3),
    "vertical": ("vertical", "Rail vertical deflection at the bearers", "mm", 1e3),
}
PINNED_OPACITY = 0.35


def _layout(title: str, unit: str, x_title: str = "time [s]") -> dict[str, Any]:
    return {"title": {"text": title, "x": 0.01, "font": {"size": 14}},
            "margin": {"l": 55, "r": 10, "t": 34, "b": 38}, "height": 260,
            "xaxis": {"title": {"text": x_title}}, "yaxis": {"title": {"text": unit}},
            "legend": {"font": {"size": 10}}, "uirevision": "keep",
            "template": "plotly_white"}


def _channels(run: ScenarioRun, signal: str) -> list[tuple[str, dict[str, str], str, str]]:
    """(label, selection, colour, dash) of each curve of a signal."""
    result = run.result
    bearers = result.bearers
    channels = []
    if signal in ("cam_angle", "current"):
        for drive in result.drives:
            bearer = next((b for b in bearers if drive.startswith(b)), bearers[0])
            colour = COLOURS[bearers.index(bearer) % len(COLOURS)]
            dash = "dash" if drive.endswith("2") else "solid"
            channels.append((drive, {"drive": drive}, colour, dash))
    else:
        rails = result.rails
        for index, bearer in enumerate(bearers):
            on = run.design.bearer(bearer).rails
            for rail in (r for r in rails if r in on):
                channels.append((f"{bearer} rail {rail}", {"bearer": bearer, "rail": rail},
                                 COLOURS[index % len(COLOURS)],
                                 "dash" if rail != rails[0] else "solid"))
    return channels


def time_figure(graph: str, run: ScenarioRun, pinned: ScenarioRun | None = None
                ) -> dict[str, Any]:
    """One time plot (``graph`` a key of :data:`TIME_PLOTS`) of a run, and the pinned
    run's curves faintly beneath it."""
    signal, title, unit, scale = TIME_PLOTS[graph]
    traces = []
    for label, each, faint in ((" (pinned)", pinned, True), ("", run, False)):
        if each is None:
            continue
        time = each.result.time
        grid = np.arange(0, round((time[-1] - time[0]) / DISPLAY_STEP) + 1) * DISPLAY_STEP
        for index, (name, selection, colour, dash) in enumerate(_channels(each, signal)):
            values = scale * each.result.signal(signal, **selection)
            traces.append({"type": "scatter", "mode": "lines",
                           "name": "pinned run" if faint else name,
                           "showlegend": not faint or index == 0,
                           "hovertemplate": f"{name}{label}: %{{y:.4g}} {unit} at %{{x}} s"
                                            "<extra></extra>",
                           "x0": float(time[0]), "dx": DISPLAY_STEP,
                           "y": np.interp(time[0] + grid, time, values).round(4).tolist(),
                           "line": {"color": colour, "dash": dash, "width": 3 if faint else 1.6},
                           "opacity": PINNED_OPACITY if faint else 1.0,
                           "legendgroup": "pinned" if faint else "run"})
    return {"data": traces, "layout": _layout(title, unit)}


def _profiles(run: ScenarioRun) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          list[str]]:
    """(profile times [s], x [m], lateral and vertical (time, rail, x) [mm], the rails'
    names) of the run's first two rails (the switch's pair, whatever a design calls
    them)."""
    dataset = run.result.dataset
    lateral = dataset["profile_lateral"]
    vertical = dataset["profile_vertical"]
    names = list(map(str, lateral["rail"].values))[:2]
    order = [list(map(str, lateral["rail"].values)).index(rail) for rail in names]
    return (lateral["profile_time"].to_numpy(), lateral["x"].to_numpy(),
            1e3 * lateral.to_numpy()[:, order, :], 1e3 * vertical.to_numpy()[:, order, :],
            names)


def shape_figure(run: ScenarioRun, pinned: ScenarioRun | None = None,
                 frame_ms: int = 80) -> dict[str, Any]:
    """Both rails' deflected shape seen from above (lateral) and from the side
    (vertical), one frame per profile time, with a time slider and a play button.
    The pinned run, if any, moves with it (faint), at its own nearest profile time."""
    times, x, lateral, vertical, names = _profiles(run)
    pinned_profiles = _profiles(pinned)[:4] if pinned is not None else None
    bearer_x = [b.position for b in run.design.bearers]

    def frame_traces(index: int) -> list[dict[str, Any]]:
        traces = []
        sets = [(x, lateral[index], vertical[index], False)]
        if pinned_profiles is not None:
            p_times, p_x, p_lateral, p_vertical = pinned_profiles
            near = int(np.argmin(np.abs(p_times - times[index])))
            sets.insert(0, (p_x, p_lateral[near], p_vertical[near], True))
        for xs, lat, vert, faint in sets:
            for axis, values in (("y", lat), ("y2", vert)):
                for k, (rail, row) in enumerate(zip(names, values, strict=False)):
                    traces.append({
                        "type": "scatter", "mode": "lines+markers", "x": xs.round(4).tolist(),
                        "y": row.round(3).tolist(), "yaxis": axis, "xaxis": "x",
                        "name": "pinned run" if faint else f"rail {rail}",
                        "showlegend": axis == "y" and (not faint or k == 0),
                        "marker": {"size": 3},
                        "line": {"color": COLOURS[k], "width": 3 if faint else 1.8,
                                 "dash": "dash" if k else "solid"},
                        "opacity": PINNED_OPACITY if faint else 1.0})
        return traces

    # open on the frame of the highest lift, where both views show the throw under way
    start = int(np.argmax(np.abs(vertical).max(axis=(1, 2))))
    frames = [{"name": f"{t:.2f}", "data": frame_traces(i)} for i, t in enumerate(times)]
    every = [lateral, vertical] + (list(pinned_profiles[2:]) if pinned_profiles else [])
    low_lat = min(float(v.min()) for v in every[::2])
    high_lat = max(float(v.max()) for v in every[::2])
    low_vert = min(float(v.min()) for v in every[1::2])
    high_vert = max(float(v.max()) for v in every[1::2])

    def padded(low: float, high: float) -> list[float]:
        pad = 0.08 * max(high - low, 1.0)
        return [low - pad, high + pad]

    play = {"frame": {"duration": frame_ms, "redraw": False}, "fromcurrent": True,
            "transition": {"duration": 0}, "mode": "immediate"}
    layout = {
        "title": {"text": "Deflected rails: top view (lateral) and side view (vertical)",
                  "x": 0.01, "font": {"size": 14}},
        "height": 430, "margin": {"l": 55, "r": 10, "t": 34, "b": 40},
        "template": "plotly_white", "uirevision": "keep",
        "xaxis": {"title": {"text": "x from the clamp [m]"}, "anchor": "y2",
                  "range": [0.0, float(x[-1]) * 1.02]},
        "yaxis": {"title": {"text": "lateral [mm]"}, "domain": [0.56, 1.0],
                  "range": padded(low_lat, high_lat)},
        "yaxis2": {"title": {"text": "vertical [mm]"}, "domain": [0.0, 0.44],
                   "range": padded(low_vert, high_vert)},
        "shapes": [{"type": "line", "xref": "x", "yref": "paper", "x0": p, "x1": p,
                    "y0": 0, "y1": 1, "line": {"color": "#bbb", "width": 1, "dash": "dot"}}
                   for p in bearer_x],
        "legend": {"font": {"size": 10}},
        "updatemenus": [{
            "type": "buttons", "direction": "left", "x": 0.0, "y": -0.12, "xanchor": "left",
            "yanchor": "top", "pad": {"t": 0, "r": 8}, "showactive": False,
            "buttons": [{"label": "Play", "method": "animate", "args": [None, play]},
                        {"label": "Pause", "method": "animate",
                         "args": [[None], {"frame": {"duration": 0, "redraw": False},
                                           "mode": "immediate"}]}]}],
        "sliders": [{
            "active": start, "x": 0.16, "len": 0.84, "y": -0.05, "yanchor": "top",
            "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 12}},
            "pad": {"t": 20}, "transition": {"duration": 0},
            "steps": [{"label": f"{t:.1f}", "method": "animate",
                       "args": [[f"{t:.2f}"], {"frame": {"duration": 0, "redraw": False},
                                              "mode": "immediate",
                                              "transition": {"duration": 0}}]}
                      for t in times]}],
    }
    layout["margin"]["b"] = 95
    return {"data": frame_traces(start), "layout": layout, "frames": frames}
