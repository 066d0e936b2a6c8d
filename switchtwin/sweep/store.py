"""A sweep's results on disk: Parquet part files, each written once, never rewritten.

``OUT/parts/part-<time>-<pid>-<n>.parquet`` holds the rows flushed together (one row per
point and scenario, keyed by :func:`switchtwin.sweep.evaluate.run_key`).  A part is
written to a temporary sibling and renamed, so a part is either whole or absent; a
killed sweep leaves every part it flushed.  A rerun reads the keys already there and
skips them.  :func:`read_results` joins the parts into one table (the last row of a
key wins, should two runs of a sweep have overlapped).
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

PARTS = "parts"
SERIES = "series"

_counter = itertools.count()


def part_files(out: str | Path) -> list[Path]:
    """The complete part files of a sweep folder, oldest first."""
    folder = Path(out) / PARTS
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def done_keys(out: str | Path, include_failed: bool = True) -> set[str]:
    """Keys of the rows already stored (failed ones too unless ``include_failed`` is
    False, to retry them)."""
    import pyarrow.parquet as pq

    keys: set[str] = set()
    for path in part_files(out):
        table = pq.read_table(path, columns=["key", "status"])
        for key, status in zip(table.column("key").to_pylist(),
                               table.column("status").to_pylist(), strict=True):
            if include_failed or status == "ok":
                keys.add(key)
    return keys


def write_part(out: str | Path, rows: Sequence[dict[str, Any]]) -> Path | None:
    """Write ``rows`` as a new part file (atomically); None if there are none."""
    if not rows:
        return None
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = Path(out) / PARTS
    folder.mkdir(parents=True, exist_ok=True)
    names: list[str] = []
    for row in rows:
        names += [k for k in row if k not in names]
    columns = {name: [row.get(name) for row in rows] for name in names}
    table = pa.table(columns)
    stem = f"part-{time.time_ns():020d}-{os.getpid()}-{next(_counter):05d}"
    temporary = folder / f".{stem}.tmp"
    final = folder / f"{stem}.parquet"
    try:
        pq.write_table(table, temporary)
        os.replace(temporary, final)
    finally:
        temporary.unlink(missing_ok=True)
    return final


def read_results(out: str | Path):
    """Every stored row of a sweep folder as a pandas DataFrame, one row per key,
    ordered by point and scenario."""
    import pandas as pd
    import pyarrow.parquet as pq

    frames = [pq.read_table(path).to_pandas() for path in part_files(out)]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(columns=["key", "point", "scenario", "status", "error"])
    table = pd.concat(frames, ignore_index=True)
    table = table.drop_duplicates("key", keep="last")
    for verdict in ("passed", "throw_completed"):       # absent if every run failed
        if verdict not in table:
            table[verdict] = False
    return table.sort_values(["point", "scenario"], kind="stable").reset_index(drop=True)
