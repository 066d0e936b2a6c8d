"""Sweep files: which values to vary, how to sample them, what to run and keep.

A sweep file (TOML) holds::

    design = "repoint"                 # bundled name or path (relative to this file)
    scenarios = ["normal"]             # bundled names or scenario files, run on each point
    metrics = ["peak_current_A", "lift_*"]   # optional: metrics kept (default: all);
                                       # the verdicts of every requirement are always kept
    series = false                     # optional: keep each run's time series (NetCDF)

    [sampling]
    method = "grid"                    # grid | lhs | sobol | montecarlo
    points = 64                        # lhs, sobol (a power of 2), montecarlo
    seed = 0                           # lhs, sobol, montecarlo

    [[values]]                         # one table per value, by its dotted name
    name = "bearers.B2.cam_radius_mm"  # (see switchtwin.sweep.names)
    range = [54.0, 60.0]               # a range: grid needs count; log = true for log steps
    count = 7
    [[values]]
    name = "drive.gear_ratio"
    list = [15, 20, 25]                # a list of values (any TOML values)
    [[values]]
    name = "contact.stiffness_lateral_N_per_mm"
    distribution = "normal"            # uniform (low, high), normal (mean, std),
    mean = 10000.0                     # lognormal (median, sigma), triangular
    std = 1000.0                       # (low, mode, high); not for grid sampling

    [plot]                             # optional figures after the sweep
    map = ["bearers.B2.cam_radius_mm", "bearers.B3.cam_radius_mm"]
    contour = "peak_current_A"
    pareto = ["peak_current_A", "settling_time_s"]

``[sensitivity]`` and ``[optimise]`` tables are read by those commands
(:mod:`switchtwin.sweep.sensitivity`, :mod:`switchtwin.sweep.optimise`).

Grid sampling is the full product of the values; the other methods draw ``points``
unit samples (Latin hypercube and scrambled Sobol from ``scipy.stats.qmc``, plain
Monte Carlo from NumPy's generator) and map each column through its value: a range
uniformly (or log-uniformly), a list by equal shares, a distribution by its inverse CDF.
A value whose design field is an integer (``rail.elements``) is rounded.

Checking: every name must exist in the design (or in every scenario), and the design
(or scenario) is parsed with each value's ends (list items, range ends, a normal's
mean +- 3 std), so a value the design's validator refuses is an error naming the sweep
field and the design field's allowed range, before anything runs.
"""

from __future__ import annotations

import fnmatch
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from switchtwin.design import BUNDLED as BUNDLED_DESIGNS
from switchtwin.design import Design, parse_design
from switchtwin.errors import InputError, UsageError, require_int_range
from switchtwin.scenarios import BUNDLED_FILES as BUNDLED_SCENARIOS
from switchtwin.scenarios import parse_scenario
from switchtwin.sweep.names import (
    SCENARIO_PREFIX,
    file_field,
    get_value,
    is_scenario_value,
    resolve,
    with_values,
)
from switchtwin.tables import Table, read_toml, read_with

SAMPLING_METHODS = ("grid", "lhs", "sobol", "montecarlo")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                 "lognormal": ("median", "sigma"), "triangular": ("low", "mode", "high")}
#: Largest number of points a sweep may have.
MAX_POINTS = 10_000_000
MAX_COUNT = 100_000
#: The keys of a [[values]] table of each form.
VALUE_KEYS = {"list": ("name", "list"), "range": ("name", "range", "count", "log"),
              "distribution": ("name", "distribution",
                               *dict.fromkeys(k for keys in DISTRIBUTIONS.values() for k in keys))}
#: The keys of each table of a sweep file (switchtwin.tables.reading); the [sensitivity]
#: and [optimise] tables are those commands' (switchtwin.sweep.sensitivity, .optimise).
SWEEP_KEYS = {
    "": ("design", "scenarios", "metrics", "series", "sampling", "values", "plot",
         "sensitivity", "optimise"),
    "sampling": ("method", "points", "seed"),
    "values[]": tuple(dict.fromkeys(key for keys in VALUE_KEYS.values() for key in keys)),
    "plot": ("map", "contour", "pareto"),
}


def read_design_data(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    """A design file's parsed TOML document and its source (bundled name or path)."""
    return read_toml(name_or_path, "switchtwin.designs", BUNDLED_DESIGNS, "design")


def read_scenario_data(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    """A scenario file's parsed TOML document and its source."""
    return read_toml(name_or_path, "switchtwin.scenarios_data",
                     BUNDLED_SCENARIOS, "scenario")


def _local(name: str, folder: Path, bundled: Any) -> str:
    """A bundled name as it is; a relative path from the sweep file's folder if a file
    is there, else as given (from the working directory)."""
    if name in bundled or Path(name).is_absolute():
        return name
    nearby = folder / name
    return str(nearby) if nearby.is_file() else name


@dataclass(frozen=True)
class Value:
    """One swept value: its dotted name, where it lives and how it is sampled."""

    name: str
    path: tuple[str | int, ...]      # in the design or in each scenario (without prefix)
    scenario: bool
    kind: str                        # "list", "range" or "distribution"
    items: tuple[Any, ...] = ()
    low: float = math.nan
    high: float = math.nan
    count: int = 0
    log: bool = False
    distribution: str = ""
    parameters: tuple[float, ...] = ()
    integer: bool = False

    def _cast(self, values: list[Any]) -> list[Any]:
        if self.integer:
            return [round(float(v)) for v in values]
        return [float(v) if isinstance(v, np.floating) else v for v in values]

    def grid(self) -> list[Any]:
        """The values a full grid takes."""
        if self.kind == "list":
            return list(self.items)
        if self.kind == "range":
            space = np.geomspace if self.log else np.linspace
            return self._cast(list(space(self.low, self.high, self.count)))
        raise AssertionError("distributions have no grid (checked when parsed)")

    def from_unit(self, unit: np.ndarray) -> list[Any]:
        """Map unit samples in [0, 1) to values of this one."""
        if self.kind == "list":
            picks = np.minimum((unit * len(self.items)).astype(int), len(self.items) - 1)
            return [self.items[k] for k in picks]
        if self.kind == "range":
            if self.log:
                a, b = math.log(self.low), math.log(self.high)
                return self._cast(list(np.exp(a + unit * (b - a))))
            return self._cast(list(self.low + unit * (self.high - self.low)))
        return self._cast(list(self._frozen().ppf(np.clip(unit, 1e-12, 1 - 1e-12))))

    def _frozen(self):
        from scipy import stats

        p = self.parameters
        if self.distribution == "uniform":
            return stats.uniform(p[0], p[1] - p[0])
        if self.distribution == "normal":
            return stats.norm(p[0], p[1])
        if self.distribution == "lognormal":
            return stats.lognorm(s=p[1], scale=p[0])
        return stats.triang((p[1] - p[0]) / (p[2] - p[0]), loc=p[0], scale=p[2] - p[0])

    def ends(self) -> list[Any]:
        """The values checked against the design's validator before a sweep runs."""
        if self.kind == "list":
            return list(self.items)
        if self.kind == "range":
            return self._cast([self.low, self.high])
        p = self.parameters
        if self.distribution == "normal":
            return self._cast([p[0] - 3 * p[1], p[0] + 3 * p[1]])
        if self.distribution == "lognormal":
            return self._cast([p[0] * math.exp(-3 * p[1]), p[0] * math.exp(3 * p[1])])
        return self._cast([p[0], p[-1]])

    @property
    def bounds(self) -> tuple[float, float]:
        """(low, high) of a range or a bounded distribution (sensitivity, optimisation)."""
        if self.kind == "range":
            return self.low, self.high
        if self.kind == "distribution" and self.distribution in ("uniform", "triangular"):
            return self.parameters[0], self.parameters[-1]
        raise InputError(f"values ({self.name})", self.kind,
                         "a range (or a uniform or triangular distribution) here")


@dataclass(frozen=True)
class ScenarioData:
    """A scenario as a parsed TOML document, with its short name and source."""

    name: str
    data: dict[str, Any]
    source: str


@dataclass(frozen=True)
class PlotSpec:
    """Figures asked for after a sweep."""

    map: tuple[str, str] | None = None
    contour: str | None = None
    pareto: tuple[str, str] | None = None


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its index, its inputs by dotted name, and the design and
    scenario documents with those inputs set."""

    index: int
    inputs: dict[str, Any]
    design: dict[str, Any]
    design_source: str
    scenarios: tuple[ScenarioData, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file."""

    source: str
    design_data: dict[str, Any] = field(repr=False)
    design_source: str
    design: Design = field(repr=False)
    scenarios: tuple[ScenarioData, ...]
    values: tuple[Value, ...]
    sampling: str
    n_points: int
    seed: int
    metrics: tuple[str, ...]
    series: bool
    plot: PlotSpec
    extra: dict[str, dict[str, Any]] = field(default_factory=dict, repr=False)

    @property
    def size(self) -> int:
        """Number of points (0 for a sensitivity or optimisation file)."""
        if self.sampling == "bounds":
            return 0
        if self.sampling == "grid":
            return math.prod(len(v.grid()) for v in self.values)
        return self.n_points

    def unit_samples(self) -> np.ndarray:
        """(points, values) samples in [0, 1) of a non-grid sampling."""
        d = len(self.values)
        if self.sampling == "montecarlo":
            return np.random.default_rng(self.seed).random((self.n_points, d))
        from scipy.stats import qmc

        if self.sampling == "lhs":
            return qmc.LatinHypercube(d, seed=self.seed).random(self.n_points)
        return qmc.Sobol(d, scramble=True, seed=self.seed).random_base2(
            round(math.log2(self.n_points)))

    def input_rows(self) -> list[dict[str, Any]]:
        """Each point's inputs by dotted name, in point order."""
        names = [v.name for v in self.values]
        if self.sampling == "grid":
            return [dict(zip(names, combo, strict=True))
                    for combo in itertools.product(*(v.grid() for v in self.values))]
        unit = self.unit_samples()
        columns = [v.from_unit(unit[:, k]) for k, v in enumerate(self.values)]
        return [dict(zip(names, row, strict=True)) for row in zip(*columns, strict=True)]

    def point(self, index: int, inputs: dict[str, Any]) -> Point:
        """The point with these inputs (any values of this sweep's names)."""
        return make_point(index, inputs, self.values, self.design_data, self.design_source,
                          self.scenarios)

    def points(self) -> Iterator[Point]:
        """Every point, in order (built lazily: a point is a few kB)."""
        for index, inputs in enumerate(self.input_rows()):
            yield self.point(index, inputs)


def make_point(index: int, inputs: dict[str, Any], values: tuple[Value, ...],
               design_data: dict[str, Any], design_source: str,
               scenarios: tuple[ScenarioData, ...]) -> Point:
    """Apply ``inputs`` (by the names of ``values``) to copies of the documents."""
    design_edits = [(list(v.path), inputs[v.name]) for v in values if not v.scenario]
    scenario_edits = [(list(v.path), inputs[v.name]) for v in values if v.scenario]
    design = with_values(design_data, design_edits)
    edited = tuple(ScenarioData(s.name, with_values(s.data, scenario_edits), s.source)
                   if scenario_edits else s for s in scenarios)
    return Point(index, dict(inputs), design, design_source, edited)


def _number(table: Table, key: str) -> float:
    return table.number(key)


def _value(table: Table, index: int, design_data: dict[str, Any],
           scenarios: tuple[ScenarioData, ...], sampling: str) -> Value:
    name = table.take("name")
    field_name = table.field("name")
    if not isinstance(name, str):
        raise InputError(field_name, name, "a dotted name such as drive.gear_ratio")
    scenario = is_scenario_value(name)
    if scenario:
        inner = name[len(SCENARIO_PREFIX):]
        try:
            paths = [tuple(resolve(s.data, inner, field_name)) for s in scenarios]
        except InputError as error:
            raise InputError(field_name, name, error.allowed.replace(
                "the file's top level", "the scenario's top level")) from None
        if len(set(paths)) != 1:
            raise InputError(field_name, name, "a scenario value at the same place in every "
                             "scenario of the sweep")
        path = paths[0]
        base = get_value(scenarios[0].data, list(path))
    else:
        path = tuple(resolve(design_data, name, field_name))
        base = get_value(design_data, list(path))
    integer = isinstance(base, int) and not isinstance(base, bool)
    table.check_known()                  # a misspelt "range" is named, not "none of them"
    forms = [key for key in ("list", "range", "distribution") if key in table.data]
    if len(forms) != 1:
        raise InputError(table.field("list|range|distribution"), forms or "<none>",
                         "exactly one of list, range (with count for a grid) or distribution")
    kind = forms[0]
    table.expect(VALUE_KEYS[kind], f"{kind} = ...")
    if kind == "list":
        items = table.take("list")
        if not isinstance(items, list) or not items:
            raise InputError(table.field("list"), items, "a non-empty list of values")
        table.finish()
        return Value(name, path, scenario, "list", tuple(items), integer=integer)
    if kind == "range":
        bounds = table.take("range")
        if (not isinstance(bounds, list) or len(bounds) != 2
                or not all(isinstance(b, int | float) and not isinstance(b, bool)
                           and math.isfinite(b) for b in bounds) or not bounds[0] < bounds[1]):
            raise InputError(table.field("range"), bounds, "[low, high] with low < high")
        log = table.boolean("log") if "log" in table.data else False
        if log and bounds[0] <= 0:
            raise InputError(table.field("range"), bounds, "> 0 at both ends with log = true")
        count = 0
        if sampling == "grid" or "count" in table.data:
            count = require_int_range(table.field("count"), table.take("count"), 1, MAX_COUNT)
        table.finish()
        return Value(name, path, scenario, "range", low=float(bounds[0]),
                     high=float(bounds[1]), count=count, log=log, integer=integer)
    if sampling == "grid":
        raise InputError(table.field("distribution"), table.data["distribution"],
                         "a list or a range with a count under grid sampling (distributions "
                         "need lhs, sobol or montecarlo)")
    distribution = table.choice("distribution", tuple(DISTRIBUTIONS))
    table.expect(("name", "distribution", *DISTRIBUTIONS[distribution]),
                 f'distribution = "{distribution}"')
    parameters = tuple(_number(table, key) for key in DISTRIBUTIONS[distribution])
    table.finish()
    if distribution in ("normal", "lognormal") and parameters[1] <= 0:
        raise InputError(table.field(DISTRIBUTIONS[distribution][1]), parameters[1], "> 0")
    if distribution == "lognormal" and parameters[0] <= 0:
        raise InputError(table.field("median"), parameters[0], "> 0")
    if distribution in ("uniform", "triangular") and not parameters[0] < parameters[-1]:
        raise InputError(table.field("high"), parameters[-1], f"> low = {parameters[0]:g}")
    if distribution == "triangular" and not parameters[0] <= parameters[1] <= parameters[2]:
        raise InputError(table.field("mode"), parameters[1], "between low and high")
    return Value(name, path, scenario, "distribution", distribution=distribution,
                 parameters=parameters, integer=integer)


def check_value_ends(value: Value, index: int, design_data: dict[str, Any],
                     scenarios: tuple[ScenarioData, ...], where: str = "") -> None:
    """Parse the design (or each scenario) with each of the value's ends; an error names
    the sweep field and the file field's allowed range, in one line."""
    for end in value.ends():
        try:
            if value.scenario:
                for s in scenarios:
                    parse_scenario(with_values(s.data, [(list(value.path), end)]), s.source)
            else:
                parse_design(with_values(design_data, [(list(value.path), end)]), "<sweep>")
        except InputError as error:
            kind = "scenario" if value.scenario else "design"
            raise InputError(f"{where}values[{index}] {value.name}", end,
                             f"{error.allowed} (the {kind}'s {error.field})") from None


def metric_names(design: Design) -> list[str]:
    """Every metric a sweep row can hold for ``design`` (see switchtwin.sweep.evaluate)."""
    names = ["peak_current_A", "peak_current_drive", "rms_current_A", "peak_motor_torque_Nm",
             "rms_motor_torque_Nm", "energy_drawn_J", "energy_net_J", "energy_copper_J",
             "rise_time_s", "settling_time_s", "overshoot_percent"]
    names += [f"peak_current_{d}_A" for d in design.drive_names]
    names += [f"lift_{b.name}_mm" for b in design.bearers]
    names += [f"throw_{b.name}_mm" for b in design.bearers]
    return names


def check_metrics(patterns: Any, field_name: str, design: Design) -> tuple[str, ...]:
    """Metric names or patterns (``lift_*``), each matching a known metric."""
    known = metric_names(design)
    if not isinstance(patterns, list) or not all(isinstance(p, str) for p in patterns):
        raise InputError(field_name, patterns, "a list of metric names")
    for pattern in patterns:
        if not fnmatch.filter(known, pattern):
            raise InputError(field_name, pattern, f"a metric name or pattern among {known}")
    return tuple(patterns)


def known_columns(spec: SweepSpec) -> list[str]:
    """Names a figure or an objective may use: metrics, verdicts' ``passed`` and inputs."""
    return [v.name for v in spec.values] + metric_names(spec.design) + [
        "passed", "throw_completed"]


@read_with(SWEEP_KEYS)
def parse_sweep(data: dict[str, Any], source: str = "<dict>", folder: Path | None = None,
                extra_tables: tuple[str, ...] = ("sensitivity", "optimise"),
                purpose: str = "sweep") -> SweepSpec:
    """Validate a sweep file given as a parsed TOML document (see the module docstring).

    ``folder`` resolves relative design and scenario paths (default: the working
    directory).  Tables named in ``extra_tables`` are handed back raw in ``.extra``.
    ``purpose`` "sensitivity" or "optimise" reads the values as bounds: ranges need no
    count, and the ``[sampling]`` table is that command's own business."""
    folder = folder or Path.cwd()
    top = Table(data, "")
    design_name = top.take("design") if "design" in top.data else "repoint"
    if not isinstance(design_name, str):
        raise InputError("design", design_name, "a bundled design name or a file path")
    design_data, design_source = read_design_data(_local(design_name, folder, BUNDLED_DESIGNS))
    design = parse_design(design_data, design_source)
    names = top.take("scenarios")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError("scenarios", names, "a non-empty list of scenario names or files")
    scenarios = []
    for name in names:
        scenario_data, scenario_source = read_scenario_data(_local(name, folder,
                                                                   BUNDLED_SCENARIOS))
        parse_scenario(scenario_data, scenario_source)
        scenarios.append(ScenarioData(str(scenario_data.get("name", name)), scenario_data,
                                      scenario_source))
    if len({s.name for s in scenarios}) != len(scenarios):
        raise InputError("scenarios", names, "scenarios with different names")
    scenarios_t = tuple(scenarios)
    sampling_table = top.table("sampling") if "sampling" in top.data else Table({}, "sampling")
    method = (sampling_table.choice("method", SAMPLING_METHODS)
              if "method" in sampling_table.data else "grid")
    if purpose != "sweep":
        method = "bounds"
        sampling_table = Table({}, "sampling")
    n_points, seed = 0, 0
    if method not in ("grid", "bounds"):
        n_points = require_int_range(sampling_table.field("points"),
                                     sampling_table.take("points"), 1, MAX_POINTS)
        if method == "sobol" and n_points & (n_points - 1):
            raise InputError(sampling_table.field("points"), n_points,
                             "a power of 2 for Sobol sampling (its balance needs it)")
    if "seed" in sampling_table.data:
        seed = require_int_range(sampling_table.field("seed"), sampling_table.take("seed"),
                                 0, 2**32 - 1)
    sampling_table.finish()
    entries = top.take("values")
    if not isinstance(entries, list) or not entries:
        raise InputError("values", entries, "a non-empty list of [[values]] tables")
    values = []
    for index, entry in enumerate(entries):
        value = _value(Table(entry, f"values[{index}]"), index, design_data, scenarios_t,
                       method)
        if purpose != "sweep":
            try:
                value.bounds  # noqa: B018  (raises unless the value has bounds)
            except InputError:
                raise InputError(f"values[{index}] {value.name}", value.kind,
                                 f"a range [low, high] for {purpose}") from None
        if value.name in {v.name for v in values}:
            raise InputError(f"values[{index}].name", value.name, "a name not swept above")
        values.append(value)
    for index, value in enumerate(values):
        check_value_ends(value, index, design_data, scenarios_t)
    metrics = (check_metrics(top.take("metrics"), "metrics", design) if "metrics" in top.data
               else ("*",))
    series = top.boolean("series") if "series" in top.data else False
    plot = PlotSpec()
    spec = SweepSpec(source, design_data, design_source, design, scenarios_t, tuple(values),
                     method, n_points, seed, metrics, series, plot)
    if "plot" in top.data:
        plot_table = top.table("plot")
        known = known_columns(spec)

        def pair(key: str) -> tuple[str, str] | None:
            if key not in plot_table.data:
                return None
            entry = plot_table.take(key)
            if (not isinstance(entry, list) or len(entry) != 2
                    or not all(isinstance(e, str) for e in entry)):
                raise InputError(plot_table.field(key), entry, "two names [x, y]")
            for name in entry:
                if name not in known:
                    raise InputError(plot_table.field(key), name, f"one of {known}")
            return entry[0], entry[1]

        swept = [v.name for v in values]
        map_pair = pair("map")
        if map_pair is not None and not all(n in swept for n in map_pair):
            raise InputError("plot.map", list(map_pair), f"two swept values among {swept}")
        contour = None
        if "contour" in plot_table.data:
            contour = plot_table.take("contour")
            if contour not in metric_names(design):
                raise InputError("plot.contour", contour,
                                 f"one of {metric_names(design)}")
        plot = PlotSpec(map_pair, contour, pair("pareto"))
        plot_table.finish()
    extra = {}
    for key in extra_tables:
        if key in top.data:
            extra[key] = dict(top.table(key).data)
    top.finish()
    spec = SweepSpec(source, design_data, design_source, design, scenarios_t, tuple(values),
                     method, n_points, seed, metrics, series, plot, extra)
    if purpose == "sweep" and spec.size > MAX_POINTS:
        raise InputError("values", f"{spec.size} points", f"at most {MAX_POINTS} points")
    return spec


def load_sweep(path: str | Path, purpose: str = "sweep") -> SweepSpec:
    """Read and validate a sweep file; errors name the file and the field."""
    import tomllib

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"sweep file {str(path)!r} not found")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise UsageError(f"sweep file {path}: not valid TOML: {error}") from None
    try:
        return parse_sweep(data, str(path), path.parent, purpose=purpose)
    except InputError as error:
        raise error.at(f"{path}: ") from None


__all__ = ["Point", "ScenarioData", "SweepSpec", "Value", "file_field", "load_sweep",
           "make_point", "metric_names", "parse_sweep", "read_design_data",
           "read_scenario_data"]
