"""The Dash app: the design form, scenario and fault, and what a run shows.

Why Dash: it serves its JavaScript (React, Plotly) from the pip package, so the
page needs nothing from the internet; its callbacks are plain functions of what
the browser sends, so the server holds no per-tab state and tabs cannot mix
their runs; and Plotly animates the rails' shape in the browser (frames, slider,
play button) without a round trip per frame.

Every edit sends the whole form: the callback rebuilds the design and scenario
dicts, the validators check them (a rejected value is shown at its field and
nothing runs), and :class:`switchtwin.web.twin.Twin` runs them (cached by content).
"""

from __future__ import annotations

import base64
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import dash
from dash import ALL, Input, Output, State, ctx, dcc, html, no_update

from switchtwin.design import BUNDLED as BUNDLED_DESIGNS
from switchtwin.design import parse_design
from switchtwin.errors import InputError, SwitchtwinError
from switchtwin.scenarios import parse_scenario
from switchtwin.tables import read_toml
from switchtwin.web import figures
from switchtwin.web.form import (
    Field,
    design_fields,
    file_notes,
    format_entry,
    get_value,
    group_title,
    parse_entry,
    to_toml,
    with_value,
)
from switchtwin.web.twin import (
    BUNDLED_SCENARIOS,
    FAULT_KINDS,
    RESULT_FORMATS,
    Evaluation,
    Twin,
    bundled_scenario,
    with_fault,
)

UPLOADED = "uploaded file"
NO_FAULT = "none"
#: Groups open when the page loads.
OPEN_GROUPS = ("bearers",)
#: Drift parameters a scenario file may name.
DRIFT_PARAMETERS = ("resistance", "torque_constant")


def read_design(name_or_path: str | Path) -> tuple[dict[str, Any], str, str]:
    """A design file: (parsed TOML, source, text); an error if it does not validate."""
    data, source = read_toml(name_or_path, "switchtwin.designs", BUNDLED_DESIGNS, "design")
    key = str(name_or_path)
    if key in BUNDLED_DESIGNS:
        text = resources.files("switchtwin.designs").joinpath(BUNDLED_DESIGNS[key]).read_text()
    else:
        text = Path(key).read_text(encoding="utf-8")
    parse_design(data, source)
    return data, source, text


# -- layout -------------------------------------------------------------------------

def _field_input(field: Field) -> Any:
    ident = {"type": "field", "name": field.name}
    if field.kind == "boolean":
        return dcc.RadioItems(id=ident, options=[{"label": "true", "value": True},
                                                 {"label": "false", "value": False}],
                              value=field.value, inline=True, className="boolean")
    if field.kind == "choice":
        return dcc.Dropdown(id=ident, options=list(field.options), value=field.value,
                            clearable=False, searchable=False, className="choice")
    return dcc.Input(id=ident, name=field.name, type="text", value=format_entry(field.value),
                     debounce=True, autoComplete="off", spellCheck=False, className="entry")


def _field_row(field: Field) -> html.Div:
    key = field.name.rsplit(".", 1)[-1]
    return html.Div(className="field", title=field.note or None, children=[
        html.Label(key, htmlFor=field.name, className="key"),
        _field_input(field),
        html.Div(f"allowed: {field.allowed}; in the file: {format_entry(field.value)}",
                 className="allowed"),
        html.Div(id={"type": "field-error", "name": field.name}, className="error"),
    ])


def _design_groups(data: dict[str, Any], fields: list[Field]) -> list[html.Details]:
    groups: dict[str, list[Field]] = {}
    for field in fields:
        groups.setdefault(field.group, []).append(field)
    return [html.Details(id={"type": "group", "name": group or "design"},
                         open=group.startswith(OPEN_GROUPS), className="group", children=[
        html.Summary(group_title(data, group)), *[_field_row(f) for f in members]])
        for group, members in groups.items()]


def _fault_targets(data: dict[str, Any], kind: str) -> list[dict[str, str]]:
    bearers = [b["name"] for b in data["bearers"]]
    drives = [f"{b}M{side}" for b in bearers for side in (1, 2)]
    options = [{"label": f"drive {d}", "value": f"drive:{d}"} for d in drives]
    if kind == "power_loss":
        options = [{"label": f"bearer {b} (both drives)", "value": f"bearer:{b}"}
                   for b in bearers] + options
    return options


def _scenario_panel(data: dict[str, Any]) -> html.Div:
    options = [{"label": name, "value": name} for name in BUNDLED_SCENARIOS]
    return html.Div(className="panel", children=[
        html.H2("Scenario"),
        dcc.Dropdown(id="scenario", options=options, value=BUNDLED_SCENARIOS[0],
                     clearable=False, searchable=False),
        dcc.Upload(id="upload", className="upload", multiple=False,
                   children=html.Div(["or drop / ", html.A("choose a scenario file"),
                                      " (TOML)"])),
        html.Div(id="upload-message", className="error"),
        html.H2("Fault"),
        html.Div(className="fault", children=[
            html.Label("kind"),
            dcc.Dropdown(id="fault-kind", options=[NO_FAULT, *FAULT_KINDS], value=NO_FAULT,
                         clearable=False, searchable=False),
            html.Label("on"),
            dcc.Dropdown(id="fault-target", options=_fault_targets(data, "power_loss"),
                         value=f"bearer:{data['bearers'][0]['name']}", clearable=False,
                         searchable=False),
            html.Label("time_s"),
            dcc.Input(id="fault-time", type="text", value="1.8", debounce=True,
                      className="entry"),
            html.Label("drift: parameter"),
            dcc.Dropdown(id="fault-parameter", options=list(DRIFT_PARAMETERS),
                         value=DRIFT_PARAMETERS[0], clearable=False, searchable=False),
            html.Label("drift: factor"),
            dcc.Input(id="fault-factor", type="text", value="1.5", debounce=True,
                      className="entry"),
            html.Label("drift: duration_s"),
            dcc.Input(id="fault-duration", type="text", value="0.5", debounce=True,
                      className="entry"),
        ]),
        html.Div(id="fault-error", className="error"),
    ])


def _actions_panel() -> html.Div:
    return html.Div(className="panel actions", children=[
        html.Button("Pin this run", id="pin-button", n_clicks=0),
        html.Button("Clear pin", id="unpin-button", n_clicks=0),
        html.Button("Download design (.toml)", id="download-design-button", n_clicks=0),
        *[html.Button(f"Results .{suffix}", id=f"download-{suffix}-button", n_clicks=0)
          for suffix in RESULT_FORMATS],
        html.Div(id="download-message", className="error"),
        dcc.Download(id="download"),
    ])


def build_layout(data: dict[str, Any], source: str, fields: list[Field]) -> html.Div:
    graphs = [dcc.Graph(id=graph, config={"displaylogo": False}, className="graph")
              for graph in figures.TIME_PLOTS]
    return html.Div(className="page", children=[
        html.Header([html.H1("switchtwin"),
                     html.Span(f"{data.get('name', '')}  ({source})", className="source"),
                     html.Div(id="status", className="status")]),
        html.Div(className="columns", children=[
            html.Aside(className="editor", children=[
                _scenario_panel(data), _actions_panel(),
                html.H2("Design"),
                html.P("Values in the design file's user units; hover a key for the "
                       "file's note. Enter or leave a field to run.", className="hint"),
                *_design_groups(data, fields)]),
            html.Main(className="view", children=[
                html.Div(className="verdicts", children=[
                    html.Table(id="verdicts"), html.P(id="outcome", className="outcome")]),
                html.Div(className="grid", children=graphs),
                dcc.Graph(id="shape", config={"displaylogo": False}, className="graph"),
            ]),
        ]),
        dcc.Store(id="uploaded"), dcc.Store(id="pin"), dcc.Store(id="current-inputs"),
    ])


# -- rendering a run -----------------------------------------------------------------

def _number(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if abs(value) < 10 else f"{value:.2f}"


def _requirement_key(name: str) -> str:
    return name.split(" (")[0] if name.endswith(")") and " (" in name else name


def verdict_table(evaluation: Evaluation, pinned: Evaluation | None) -> list[Any]:
    header = ["requirement", "limit", "value", "verdict", "paper"]
    show_pin = pinned is not None and pinned.report is not None
    if show_pin:
        header.insert(3, "pinned")
    rows = [html.Tr([html.Th(h) for h in header])]
    # a requirement's name may name a drive ("peak motor current (B1M1)"): match on the rest
    pinned_values = ({_requirement_key(r.name): r for r in pinned.report.requirements}
                     if show_pin else {})
    for requirement in evaluation.report.requirements:
        cells = [html.Td(requirement.name), html.Td(requirement.limit),
                 html.Td(f"{_number(requirement.value)} {requirement.unit}".strip(),
                         className="value")]
        if show_pin:
            old = pinned_values.get(_requirement_key(requirement.name))
            text = "-"
            if old is not None:
                where = old.name.removeprefix(_requirement_key(old.name)).strip()
                where = f" {where}" if where and old.name != requirement.name else ""
                text = f"{_number(old.value)}{where} {'pass' if old.passed else 'FAIL'}"
            cells.append(html.Td(text, className="pinned"))
        cells.append(html.Td("pass" if requirement.passed else "FAIL",
                             className="pass" if requirement.passed else "fail"))
        cells.append(html.Td(_number(requirement.paper)))
        rows.append(html.Tr(cells))
    return rows


def _status(evaluation: Evaluation, scenario_name: str, cached: bool) -> str:
    attrs = evaluation.run.result.attrs
    how = ("already run" if cached else
           f"built and ran in {1e3 * evaluation.run_s:.0f} ms, of which "
           f"{1e3 * evaluation.solver_s:.0f} ms integration")
    return (f"{scenario_name}: {how} ({attrs.get('solver_path', '?')} path, "
            f"{attrs.get('solver_methods', '')}); run {evaluation.key}")


# -- the app --------------------------------------------------------------------------

def create_app(design: str | Path = "repoint", twin: Twin | None = None) -> dash.Dash:
    """The Dash app over one design file (bundled name or path)."""
    data, source, text = read_design(design)
    fields = design_fields(data, file_notes(text))
    paths = {field.name: field.path for field in fields}
    kinds = {field.name: field.kind for field in fields}
    groups_of = {field.name: field.group or "design" for field in fields}
    twin = twin or Twin()
    app = dash.Dash(__name__, title="switchtwin", serve_locally=True,
                    assets_folder=str(Path(__file__).with_name("assets")),
                    update_title=None)
    app.layout = build_layout(data, source, fields)

    def edited_design(entries: list[dict[str, Any]]) -> dict[str, Any]:
        edited = data
        for entry in entries:
            name = entry["id"]["name"]
            value = parse_entry(entry.get("value"), kinds[name])
            if value != get_value(data, paths[name]) or type(value) is not type(
                    get_value(data, paths[name])):
                edited = with_value(edited, paths[name], value)
        return edited

    def chosen_scenario(choice: str, uploaded: dict[str, Any] | None) -> dict[str, Any]:
        if choice == UPLOADED and uploaded:
            return uploaded["data"]
        return bundled_scenario(choice if choice in BUNDLED_SCENARIOS else
                                BUNDLED_SCENARIOS[0])

    def fault_table(kind: str, target: str | None, moment: Any, parameter: str,
                    factor: Any, duration: Any) -> dict[str, Any] | None:
        if kind in (None, NO_FAULT):
            return None
        what, _, name = (target or "").partition(":")
        fault: dict[str, Any] = {"kind": kind, "time_s": parse_entry(moment, "number")}
        if kind == "power_loss":
            if what == "bearer":
                fault["bearer"] = name
            else:
                fault["drives"] = [name]
        else:
            fault["drive"] = name
        if kind == "drift":
            fault.update(parameter=parameter, factor=parse_entry(factor, "number"),
                         duration_s=parse_entry(duration, "number"))
        return fault

    def inputs_of(entries, choice, uploaded, fault) -> dict[str, Any]:
        name = uploaded["name"] if choice == UPLOADED and uploaded else choice
        if fault:
            target = fault.get("bearer") or fault.get("drive") or ",".join(fault["drives"])
            name += f" + {fault['kind']} of {target} at {fault['time_s']} s"
        return {"design": edited_design(entries),
                "scenario": with_fault(chosen_scenario(choice, uploaded), fault),
                "scenario_name": name}

    # In the browser, after each run: the fault's targets follow the bearer names of the
    # design that ran.  Downstream of the run, so an edit does not wait for it; the
    # chosen target is left alone (no second run) unless its bearer was renamed.
    app.clientside_callback(
        """function(kind, current, target) {
            const noUpdate = window.dash_clientside.no_update;
            const triggered = window.dash_clientside.callback_context.triggered.map(
                t => t.prop_id);
            if (!current || !Array.isArray(current.design.bearers)) { return [noUpdate, noUpdate]; }
            const bearers = current.design.bearers.map(b => b.name);
            const options = [];
            if (kind === 'power_loss') {
                bearers.forEach(b => options.push(
                    {label: 'bearer ' + b + ' (both drives)', value: 'bearer:' + b}));
            }
            bearers.forEach(b => [1, 2].forEach(side => options.push(
                {label: 'drive ' + b + 'M' + side, value: 'drive:' + b + 'M' + side})));
            const values = options.map(o => o.value);
            const kept = values.includes(target);
            if (kept && triggered.every(id => id.startsWith('current-inputs'))) {
                return [options, noUpdate];
            }
            return [options, kept ? target : values[0]];
        }""",
        Output("fault-target", "options"), Output("fault-target", "value"),
        Input("fault-kind", "value"), Input("current-inputs", "data"),
        State("fault-target", "value"))

    @app.callback(Output("uploaded", "data"), Output("upload-message", "children"),
                  Output("scenario", "options"), Output("scenario", "value"),
                  Input("upload", "contents"), State("upload", "filename"),
                  prevent_initial_call=True)
    def upload(contents: str | None, filename: str | None):
        options = [{"label": n, "value": n} for n in BUNDLED_SCENARIOS]
        if not contents:
            return no_update, no_update, no_update, no_update
        try:
            text = base64.b64decode(contents.split(",", 1)[1]).decode("utf-8")
            scenario = tomllib.loads(text)
            parse_scenario(scenario, filename or "<upload>")
        except (UnicodeDecodeError, ValueError, IndexError) as error:
            return None, f"{filename}: not a valid scenario file: {error}", options, \
                BUNDLED_SCENARIOS[0]
        options.append({"label": f"{UPLOADED}: {filename}", "value": UPLOADED})
        return {"name": filename, "data": scenario}, "", options, UPLOADED

    time_graphs = list(figures.TIME_PLOTS)

    @app.callback(
        Output({"type": "field-error", "name": ALL}, "children"),
        Output("fault-error", "children"),
        Output("status", "children"), Output("status", "className"),
        Output("verdicts", "children"), Output("outcome", "children"),
        *[Output(graph, "figure") for graph in time_graphs],
        Output("shape", "figure"),
        Output("current-inputs", "data"),
        Output({"type": "group", "name": ALL}, "open"),
        Input({"type": "field", "name": ALL}, "value"),
        Input("scenario", "value"), Input("uploaded", "data"),
        Input("fault-kind", "value"), Input("fault-target", "value"),
        Input("fault-time", "value"), Input("fault-parameter", "value"),
        Input("fault-factor", "value"), Input("fault-duration", "value"),
        Input("pin", "data"),
    )
    def update(_values, choice, uploaded, kind, target, moment, parameter, factor,
               duration, pin):
        entries = ctx.inputs_list[0]
        names = [entry["id"]["name"] for entry in entries]
        field_errors = [""] * len(names)
        keep = [no_update] * (len(time_graphs) + 1)
        group_ids = [output["id"]["name"] for output in ctx.outputs_list[-1]]
        groups_kept = [no_update] * len(group_ids)
        fault = fault_table(kind, target, moment, parameter, factor, duration)
        inputs = inputs_of(entries, choice, uploaded, fault)
        started = time.perf_counter()
        cached = twin.cached(inputs["design"], inputs["scenario"])
        try:
            evaluation = twin.evaluate(inputs["design"], inputs["scenario"])
        except InputError as error:
            fault_error = ""
            where = error.field
            opened = list(groups_kept)
            if where in names:
                field_errors[names.index(where)] = str(error)
                # the rejected field may be another one than the edited (a range that
                # depends on other values): open its group so its message shows
                opened[group_ids.index(groups_of[where])] = True
            elif fault and where.startswith("scenario: faults["):
                index = len(inputs["scenario"]["faults"]) - 1
                if where.startswith(f"scenario: faults[{index}]"):
                    fault_error = str(error)
            message = f"Not run: {error}. The plots show the last run."
            return (field_errors, fault_error, message, "status rejected", no_update,
                    no_update, *keep, None, opened)
        if evaluation.run is None:
            message = f"{evaluation.failure}. The plots show the last run."
            return (field_errors, "", message, "status failed", no_update, no_update,
                    *keep, inputs, groups_kept)
        pinned = None
        if pin:
            try:
                pinned = twin.evaluate(pin["design"], pin["scenario"])
            except SwitchtwinError:
                pinned = None
        pinned_run = pinned.run if pinned is not None else None
        graphs = [figures.time_figure(graph, evaluation.run, pinned_run)
                  for graph in time_graphs]
        shape = figures.shape_figure(evaluation.run, pinned_run)
        status = _status(evaluation, inputs["scenario_name"], cached)
        if pinned_run is not None:
            status += f"; pinned run {pinned.key} drawn faintly"
        status += f"; page update made in {1e3 * (time.perf_counter() - started):.0f} ms"
        return (field_errors, "", status, "status ok", verdict_table(evaluation, pinned),
                evaluation.report.outcome, *graphs, shape, inputs, groups_kept)

    @app.callback(Output("pin", "data"), Input("pin-button", "n_clicks"),
                  Input("unpin-button", "n_clicks"), State("current-inputs", "data"),
                  prevent_initial_call=True)
    def pin_run(_pin, _unpin, current):
        if ctx.triggered_id == "unpin-button" or not current:
            return None
        return current

    @app.callback(Output("download", "data"), Output("download-message", "children"),
                  Input("download-design-button", "n_clicks"),
                  *[Input(f"download-{suffix}-button", "n_clicks") for suffix in
                    RESULT_FORMATS],
                  State("current-inputs", "data"), prevent_initial_call=True)
    def download(*arguments):
        current = arguments[-1]
        if not current:
            return no_update, "Nothing to download: the form holds a rejected value."
        if ctx.triggered_id == "download-design-button":
            stem = Path(source).stem if source.endswith(".toml") else source.split(":")[-1]
            return (dict(content=to_toml(current["design"], source),
                         filename=f"{stem}-edited.toml"), "")
        suffix = str(ctx.triggered_id).removeprefix("download-").removesuffix("-button")
        try:
            name, content = twin.result_file(current["design"], current["scenario"], suffix)
        except SwitchtwinError as error:
            return no_update, str(error)
        return dcc.send_bytes(content, name), ""

    return app
