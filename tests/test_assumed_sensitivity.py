"""The sensitivity table: assumed values scaled, verdicts that flip.

Truth: the same point run directly through the public API (parse_design, run_scenario,
report_scenario) on the edited design document; and the design validator's own message
for a value it refuses.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from switchtwin.casestudy import assumed_sensitivity, report_scenario, requirement_name
from switchtwin.design import parse_design
from switchtwin.scenarios import load_scenario, run_scenario
from switchtwin.sweep.spec import read_design_data

FORWARD = str(Path(__file__).parent.parent / "examples" / "forward-throw.toml")
VALUES = (("cam clearance", ("cam.clearance_mm",), "smaller than every cam radius"),
          ("slot half width", ("contact.slot_half_width_mm",), "at most half the hopper"))


@pytest.fixture(scope="module")
def table():
    return assumed_sensitivity("repoint", [FORWARD], factors=(10.0,), values=VALUES)


def test_flips_are_those_of_the_same_design_run_directly(table) -> None:
    """Cam clearance x10 (5 mm): the lifts at B2 and B3 lose ~4.5 mm and fall below the
    paper's clearances; the direct run of that design says the same, verdict by verdict."""
    row = next(r for r in table.rows if r.label == "cam clearance")
    assert row.status == "ok" and row.values == {"cam.clearance_mm": 5.0}
    data, source = read_design_data("repoint")
    data["cam"]["clearance_mm"] = 5.0
    scenario = load_scenario(FORWARD)
    edited = report_scenario(run_scenario(parse_design(data, source), scenario,
                                          profiles=False))
    base = report_scenario(run_scenario(parse_design(read_design_data("repoint")[0], source),
                                        scenario, profiles=False))
    direct = {requirement_name(r): r.passed for r in edited.requirements}
    before = {requirement_name(r): r.passed for r in base.requirements}
    expected = {name: now for name, now in direct.items() if before[name] != now}
    margins = {"phase margin", "gain margin", "disk gain margin", "disk phase margin"}
    assert {k: v for k, v in row.flipped.items() if k not in margins} == expected
    assert expected == {"lift at B2": False, "lift at B3": False}
    assert not row.passed


def test_a_value_the_validator_refuses_is_a_failed_run_with_its_message(table) -> None:
    row = next(r for r in table.rows if r.label == "slot half width")
    assert row.status == "failed" and "contact.slot_half_width_mm" in row.error
    assert row.flipped and not any(row.flipped.values())
    assert table.runs == 3 and table.wall_s > 0
