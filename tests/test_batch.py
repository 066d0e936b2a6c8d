"""Batches: the campaign's make-up and a parallel run of a few cases."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from switchtwin.batch import (
    TABLE_COLUMNS,
    Case,
    Summary,
    failure_windows,
    fault_campaign,
    run_batch,
    summarise,
)
from switchtwin.cli import main
from switchtwin.design import load_design
from switchtwin.errors import InputError
from switchtwin.simulate import SolverSettings

DESIGN = load_design()


def test_campaign_has_the_issues_thousand_runs() -> None:
    cases = fault_campaign(DESIGN)
    assert len(cases) == 1000
    faulted = [c for c in cases if c.scenario.faults]
    assert len(faulted) == 900
    groups = {c.label.split("@")[0] for c in faulted}
    assert len(groups) == 9 and "B1M1+B1M2" in groups
    times = sorted({c.scenario.faults[0].time for c in faulted})
    assert len(times) == 100 and times[0] == 1.0
    perturbed = [c for c in cases if not c.scenario.faults]
    resistances = {c.design.drive.resistance for c in perturbed}
    assert len(resistances) == 100
    assert all(0.9 * 0.54 <= r <= 1.1 * 0.54 for r in resistances)


def test_parallel_batch_equals_serial() -> None:
    cases = fault_campaign(DESIGN, fault_times=1, perturbed=1)
    short = [dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, duration=2.0))
             for c in (cases[0], cases[-1])]
    settings = SolverSettings(rtol=1e-4)
    parallel = run_batch(short, settings, processes=2)
    serial = [summarise(case, settings) for case in short]
    for a, b in zip(parallel, serial, strict=True):
        assert a.label == b.label
        assert np.isclose(a.peak_current, b.peak_current, rtol=1e-9)
    assert isinstance(short[0], Case)


def test_failure_windows_group_consecutive_failed_fault_times() -> None:
    def row(label: str, completed: bool) -> Summary:
        return Summary(label, 1.4, 9.0, "B2M1", 133.0 if completed else 129.9, completed,
                       completed)

    rows = [row("B1M1+B1M2@1.000s", False), row("B1M1+B1M2@1.100s", False),
            row("B1M1+B1M2@1.200s", True), row("B1M1+B1M2@2.500s", False),
            row("B2M1@1.000s", True), row("perturbed-0", True)]
    assert failure_windows(rows) == {"B1M1+B1M2": [(1.0, 1.1), (2.5, 2.5)]}


def test_campaign_command_writes_its_table(tmp_path) -> None:
    code = main(["campaign", "--fault-times", "1", "--perturbed", "1", "--processes", "1",
                 "--out", str(tmp_path)])
    assert code == 0
    with (tmp_path / "campaign.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 10 and tuple(rows[0]) == TABLE_COLUMNS
    assert {r["run"] for r in rows} >= {"B1M1@1.000s", "B1M1+B1M2@1.000s", "perturbed-0"}
    for r in rows:
        assert float(r["peak_current_A"]) > 0.0 and 0.0 < float(r["settling_time_s"]) < 4.0


def test_campaign_rejects_bad_counts(capsys) -> None:
    assert main(["campaign", "--fault-times", "0", "--out", "unused"]) == 2
    assert "campaign.fault_times = 0" in capsys.readouterr().err
    with pytest.raises(InputError, match="campaign.spread"):
        fault_campaign(DESIGN, spread=1.5)
