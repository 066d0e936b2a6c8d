"""Design exploration: sweeps, sensitivity and optimisation of any design value.

A face on the public API (``parse_design``, ``run_scenario``, ``report_scenario``): it
edits design and scenario documents by dotted names (:mod:`.names`), reads sweep files
(:mod:`.spec`), runs points on Dask or here (:mod:`.engine`, :mod:`.evaluate`), keeps
rows in Parquet parts (:mod:`.store`), and builds on those for the fault campaign
(:mod:`.campaign`), sensitivity (:mod:`.sensitivity`), optimisation (:mod:`.optimise`)
and figures (:mod:`.figures`).

::

    from switchtwin.sweep import load_sweep, run_sweep, read_results

    spec = load_sweep("examples/radii_sweep.toml")
    outcome = run_sweep(spec, "out/radii")          # LocalCluster, one worker per core
    table = read_results("out/radii")               # pandas, one row per point x scenario
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from switchtwin.sweep.engine import SweepOutcome, dask_client, plan, run_tasks
from switchtwin.sweep.spec import Point, SweepSpec, load_sweep, parse_sweep
from switchtwin.sweep.store import read_results


def run_sweep(spec: SweepSpec, out: str | Path, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True, flush_seconds: float = 1.0,
              retry_failed: bool = False, client: Any = None, settings: Any = None
              ) -> SweepOutcome:
    """Run every point of ``spec`` not yet stored in ``out`` (see :mod:`.engine` for
    ``scheduler``, ``workers`` and ``client``)."""
    tasks, total, done, keys = plan(spec.points(), out, spec.metrics, spec.series, settings,
                                    retry_failed)
    outcome = run_tasks(tasks, out, total, done, scheduler=scheduler, workers=workers,
                        progress=progress, flush_seconds=flush_seconds, client=client)
    outcome.keys = keys
    return outcome


def sweep_table(outcome: SweepOutcome):
    """The stored rows of the sweep ``outcome`` ran (a folder may hold other sweeps')."""
    table = read_results(outcome.out)
    return table[table["key"].isin(set(outcome.keys))].reset_index(drop=True)


__all__ = ["Point", "SweepOutcome", "SweepSpec", "dask_client", "load_sweep", "parse_sweep",
           "plan", "read_results", "run_sweep", "run_tasks", "sweep_table"]
