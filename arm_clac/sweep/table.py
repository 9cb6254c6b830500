"""The results table: one row per run, written as ``results.csv`` and ``results.parquet``.

Columns, in this order: ``variant``; one per swept key, named by its dotted key (grid,
zip, the tuned keys, then ``tune.seed_key``); ``phase``, ``trial`` and ``objective`` (of
a test run: the objective it won) in a tuning study;
``status``, ``divergence_time``; every scalar of the run's object in ``metrics.json``
(numbers, and strings such as ``divergence_reason``; a nested table such as
``scenario.payload`` gives dotted columns; lists are left out); last ``run``, the run's
folder under ``runs/``. Rows follow the plan's order, not the order runs finished in, so
the same sweep file gives the same table on any backend and any number of workers (the
wall-clock columns :data:`~arm_clac.metrics.WALL_CLOCK_FIELDS` aside). A value that is
not a number or a string (e.g. a swept array) is written as JSON text.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arm_clac.sweep.plan import PlannedRun

Row = dict[str, Any]

LEADING = ("status", "divergence_time")
"""Metric columns placed first."""


def scalars(run: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The scalar entries of a run object (nested tables as dotted keys, lists dropped)."""
    out: dict[str, Any] = {}
    for key, value in run.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(scalars(value, f"{name}."))
        elif value is None or isinstance(value, bool | int | float | str):
            out[name] = value
    return out


def make_row(
    run: PlannedRun, swept: Sequence[str], metrics: Mapping[str, Any], tuning: bool
) -> Row:
    """The row of ``run`` with its metrics (``RunMetrics.to_dict`` / JSON form)."""
    row: Row = {"variant": run.variant}
    for key in swept:
        row[key] = run.values.get(key)
    if tuning:
        row["phase"] = run.phase
        row["trial"] = run.trial
        row["objective"] = run.objective or None
    values = scalars(metrics)
    values.pop("variant", None)
    for key in LEADING:
        row[key] = values.pop(key, None)
    row.update(values)
    row["run"] = run.key
    return row


def columns(rows: Sequence[Row]) -> list[str]:
    """Every column, in order of first appearance (``run`` last)."""
    names = list(dict.fromkeys(k for row in rows for k in row if k != "run"))
    return [*names, "run"] if any("run" in row for row in rows) else names


def cell(value: Any) -> Any:
    """A value as stored: numbers and strings as they are, anything else as JSON text."""
    if value is None or isinstance(value, str | int | float):
        return value
    return json.dumps(value)


def write_csv(path: Path, rows: Sequence[Row]) -> None:
    """``results.csv`` (empty cells for missing values; NaN as ``nan``)."""
    names = columns(rows)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in rows:
            writer.writerow(["" if row.get(k) is None else cell(row[k]) for k in names])


def write_parquet(path: Path, rows: Sequence[Row]) -> None:
    """``results.parquet`` (pyarrow; a column's type is inferred from its values)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = columns(rows)
    data = {}
    for name in names:
        values = [cell(row.get(name)) for row in rows]
        if any(isinstance(v, float) for v in values) and all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in values
        ):
            values = [None if v is None else float(v) for v in values]
        elif len({type(v) for v in values if v is not None}) > 1:
            values = [None if v is None else str(v) for v in values]
        data[name] = values
    pq.write_table(pa.table(data), path)


def read_csv(path: Path) -> list[dict[str, str]]:
    """``results.csv`` back as rows of text (for tests and tools)."""
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def number(value: Any) -> float:
    """A cell as a float (missing or not a number: NaN)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return math.nan
    return float(value)
