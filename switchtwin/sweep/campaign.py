"""The fault campaign as a sweep: the same points as :func:`switchtwin.batch.fault_campaign`,
run by the sweep engine (Dask, Parquet parts, resumable, progress).

Every single-motor and single-bearer power loss at ``fault_times`` times across the
forward throw (the ``normal`` scenario cut to its first move, 4 s), and ``perturbed``
fault-free runs with the drive's resistance, torque constant, back-EMF constant (a
design with one motor constant scales it as one: K_b = K_T) and cam damping and the contact's vertical and lateral stiffnesses scaled by factors
uniform in [1 - spread, 1 + spread] (the same generator and order as the batch, so the
same factors).  Each point's ``run`` input is the batch's label (``B1M1@1.000s``,
``perturbed-0``).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from switchtwin.batch import Summary
from switchtwin.design import parse_design
from switchtwin.errors import InputError, require_int_range
from switchtwin.sweep.spec import Point, ScenarioData, read_design_data, read_scenario_data

#: Design values a perturbed run scales, in the batch's order.
PERTURBED = ("drive.resistance_ohm", "drive.torque_constant_Nm_per_A",
             "drive.back_emf_V_s_per_rad", "drive.cam_damping_Nm_s_per_rad",
             "contact.stiffness_vertical_N_per_mm", "contact.stiffness_lateral_N_per_mm")
#: Of those, the values a design with one motor constant (``motor_constants =
#: "consistent"``) does not have: its torque constant is its back-EMF constant.
CONSISTENT_SKIPPED = ("drive.back_emf_V_s_per_rad",)


def forward_throw_document(duration: float = 4.0) -> dict[str, Any]:
    """The ``normal`` scenario's document cut to its first move."""
    normal, _ = read_scenario_data("normal")
    document = copy.deepcopy(normal)
    document.update(name="forward-throw", duration_s=duration,
                    description="normal cut to its first move, 0 -> 180 deg at t = 1 s",
                    commands=normal["commands"][:1])
    document.pop("paper", None)
    return document


def campaign_points(design_name: str = "repoint", fault_times: int = 100,
                    perturbed: int = 100, seed: int = 0, spread: float = 0.1) -> list[Point]:
    """The campaign's points (module docstring)."""
    fault_times = require_int_range("campaign.fault_times", fault_times, 1, 100_000)
    perturbed = require_int_range("campaign.perturbed", perturbed, 0, 100_000)
    require_int_range("campaign.seed", seed, 0, 2**32 - 1)
    if not 0.0 <= spread < 1.0:
        raise InputError("campaign.spread", spread, "a fraction in [0, 1)")
    data, source = read_design_data(design_name)
    design = parse_design(data, source)
    base = forward_throw_document()
    start = base["commands"][0]["time_s"]
    times = np.linspace(start, start + design.controller().command_duration, fault_times)
    groups = [[name] for name in design.drive_names] + [
        [f"{b.name}M1", f"{b.name}M2"] for b in design.bearers]
    points = []
    for drives in groups:
        for moment in times:
            scenario = copy.deepcopy(base)
            scenario["faults"] = [{"kind": "power_loss", "drives": list(drives),
                                   "time_s": float(moment)}]
            label = f"{'+'.join(drives)}@{moment:.3f}s"
            points.append(Point(len(points), {"run": label, "fault.drives": "+".join(drives),
                                              "fault.time_s": float(moment)},
                                data, source, (ScenarioData("forward-throw", scenario,
                                                            "campaign"),)))
    rng = np.random.default_rng(seed)
    for k in range(perturbed):
        factor = rng.uniform(1 - spread, 1 + spread, len(PERTURBED))
        edited = copy.deepcopy(data)
        inputs: dict[str, Any] = {"run": f"perturbed-{k}"}
        for name, scale in zip(PERTURBED, factor, strict=True):
            table, key = name.split(".")
            if key not in edited[table] and name in CONSISTENT_SKIPPED:
                continue        # one motor constant: K_b follows K_T (the factor is unused)
            edited[table][key] = float(edited[table][key] * scale)
            inputs[name] = edited[table][key]
        points.append(Point(len(points), inputs, edited, source,
                            (ScenarioData("forward-throw", base, "campaign"),)))
    return points


def summaries(table: Any, first_bearer: str = "B1") -> list[Summary]:
    """The batch's summary rows from a campaign sweep's table (failed runs left out)."""
    rows = []
    for _, row in table[table["status"] == "ok"].iterrows():
        rows.append(Summary(row["run"], float(row["settling_time_s"]),
                            float(row["peak_current_A"]), row["peak_current_drive"],
                            float(row[f"throw_{first_bearer}_mm"]), bool(row["throw_completed"]),
                            bool(row["passed"])))
    return rows
