"""The twin behind the page: validate an edited design and scenario, run, report.

Every request carries the whole design and scenario (as parsed TOML dicts), so the
server keeps no state per browser tab: two tabs cannot mix their runs.  Runs are
cached by the content they were made from (the same design and scenario give the
same run), which makes a pinned run, a download and a re-render free.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import tempfile
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from switchtwin.casestudy import ScenarioReport, report_scenario
from switchtwin.design import Design, parse_design
from switchtwin.errors import InputError, SwitchtwinError
from switchtwin.scenarios import BUNDLED_FILES
from switchtwin.scenarios import FAULT_KINDS, ScenarioRun, parse_scenario, run_scenario
from switchtwin.tables import read_toml

LOG = logging.getLogger("switchtwin.web")
#: The bundled scenarios a page offers (REPOINT's and the conventional switch's).
BUNDLED_SCENARIOS = tuple(BUNDLED_FILES)
__all__ = ["BUNDLED_SCENARIOS", "FAULT_KINDS", "Evaluation", "Twin"]

#: Rail profiles kept per run, evenly over its duration (the animation's frames).
PROFILE_COUNT = 41
#: Runs kept by content; a pinned run, the current run and a few recent ones.
CACHE_SIZE = 16
#: Result files offered for download: suffix -> Result method.
RESULT_FORMATS = {"csv": "to_csv", "nc": "to_netcdf", "mat": "to_mat"}


def bundled_scenario(name: str) -> dict[str, Any]:
    """A bundled scenario file as its parsed TOML dict."""
    data, _ = read_toml(name, "switchtwin.scenarios_data", BUNDLED_FILES, "scenario")
    return data


def with_fault(scenario: dict[str, Any], fault: dict[str, Any] | None) -> dict[str, Any]:
    """The scenario with one more ``[[faults]]`` table (None: unchanged)."""
    if not fault:
        return scenario
    edited = copy.deepcopy(scenario)
    edited["faults"] = [*edited.get("faults", []), fault]
    return edited


def content_key(design: dict[str, Any], scenario: dict[str, Any]) -> str:
    """A run's identity: a hash of the design and scenario it is made from."""
    text = json.dumps([design, scenario], sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Evaluation:
    """One run of an edited design: the run and its report, or the message of the
    failure; timings [s] of validation, build + integration, and the solver alone."""

    key: str
    run: ScenarioRun | None
    report: ScenarioReport | None
    failure: str | None
    validate_s: float
    run_s: float

    @property
    def solver_s(self) -> float:
        if self.run is None:
            return float("nan")
        return float(self.run.result.attrs.get("solver_wall_s", float("nan")))


class Twin:
    """Validates and runs designs for the page, one run at a time, cached by content."""

    def __init__(self, cache_size: int = CACHE_SIZE) -> None:
        self._cache: OrderedDict[str, Evaluation] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()        # guards the cache
        self._run_lock = threading.Lock()    # one integration at a time

    @staticmethod
    def validate(design: dict[str, Any], scenario: dict[str, Any]
                 ) -> tuple[Design, Any]:
        """The validated design and scenario; an ``InputError`` names the field.

        A scenario's field is prefixed ``scenario:`` (e.g. ``scenario: faults[0].time_s``)."""
        checked = parse_design(copy.deepcopy(design), "<web form>")
        try:
            parsed = parse_scenario(copy.deepcopy(scenario), "<web form>")
        except InputError as error:
            raise error.at("scenario: ") from None
        return checked, parsed

    def cached(self, design: dict[str, Any], scenario: dict[str, Any]) -> bool:
        """Whether the run of this content is in the cache."""
        with self._lock:
            return content_key(design, scenario) in self._cache

    def evaluate(self, design: dict[str, Any], scenario: dict[str, Any]) -> Evaluation:
        """Run ``scenario`` on ``design`` (or return the cached run of the same content).

        Raises ``InputError`` for input the validators reject: nothing runs then.  A
        run that fails (a solver failure, a fault naming an unknown drive) returns an
        :class:`Evaluation` with ``failure`` set."""
        key = content_key(design, scenario)
        with self._lock:
            if key in self._cache:
                self._cache.move_to_end(key)
                return self._cache[key]
        start = time.perf_counter()
        checked, parsed = self.validate(design, scenario)
        validated = time.perf_counter()
        run = report = failure = None
        with self._run_lock:
            try:
                times = tuple(float(t) for t in np.linspace(0.0, parsed.duration,
                                                            PROFILE_COUNT))
                run = run_scenario(checked, parsed, profile_times=times)
                report = report_scenario(run)
            except SwitchtwinError as error:
                run, report, failure = None, None, f"the run failed: {error}"
            except Exception as error:   # a face keeps working whatever the core raises
                LOG.exception("run failed")
                run, report = None, None
                failure = f"the run failed ({type(error).__name__}): {error}"
        finished = time.perf_counter()
        evaluation = Evaluation(key, run, report, failure, validated - start,
                                finished - validated)
        with self._lock:
            self._cache[key] = evaluation
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        return evaluation

    def result_file(self, design: dict[str, Any], scenario: dict[str, Any], suffix: str
                    ) -> tuple[str, bytes]:
        """The run's results as a file: (file name, bytes) in CSV, NetCDF or MAT."""
        if suffix not in RESULT_FORMATS:
            raise InputError("format", suffix, f"one of {list(RESULT_FORMATS)}")
        evaluation = self.evaluate(design, scenario)
        if evaluation.run is None:
            raise SwitchtwinError(evaluation.failure or "no run")
        name = f"{evaluation.run.scenario.name}.{suffix}"
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / name
            written = getattr(evaluation.run.result, RESULT_FORMATS[suffix])(path)
            return name, Path(written).read_bytes()
