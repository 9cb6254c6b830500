"""A sweep's folder read back: its sweep file, its rows, its tuning table.

A finished sweep (:mod:`arm_clac.sweep.store`) has ``sweep.toml`` and ``results.parquet``.
An unfinished one (interrupted: the tables are written at the end) has ``sweep.toml`` and
the runs it finished under ``runs/``: :func:`read_sweep` then plans the sweep again from
``sweep.toml`` and lists the planned runs that are missing; with ``partial`` it makes the
rows of the runs that are there (a failed run writes no folder, so it counts as missing).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arm_clac.errors import ConfigError
from arm_clac.sweep.plan import PlannedRun
from arm_clac.sweep.runner import prepare_sweep, test_runs
from arm_clac.sweep.spec import SweepSpec, load_sweep
from arm_clac.sweep.store import SweepStore
from arm_clac.sweep.summary import tuning_rows
from arm_clac.sweep.table import Row, make_row

SHOWN_MISSING = 5
"""Missing runs named in the error of an unfinished sweep."""


@dataclass
class SweepFolder:
    """What a report reads from a sweep's folder.

    Attributes:
        out: The folder.
        spec: Its resolved sweep file.
        swept: The swept columns (with the tuning seed key).
        rows: One row per run (results table order).
        tuning: ``tuning.csv``'s rows (empty without ``[tune]``).
        missing: Planned runs without outputs (only with ``partial``).
    """

    out: Path
    spec: SweepSpec
    swept: list[str]
    rows: list[Row]
    tuning: list[Row] = field(default_factory=list)
    missing: int = 0


def read_sweep(out: Path, partial: bool = False) -> SweepFolder:
    """Read the sweep folder ``out`` (see the module docstring).

    Raises:
        ConfigError: not a sweep folder; an unfinished sweep without ``partial`` (the
            missing runs named).
    """
    if not (out / "sweep.toml").is_file():
        raise ConfigError(f"{out}: not a sweep folder (no sweep.toml)")
    spec = load_sweep(out / "sweep.toml")
    tune = spec.tune
    swept = [*spec.swept_keys, *([tune.seed_key] if tune else [])]
    results = out / "results.parquet"
    if results.is_file():
        rows = _parquet(results)
        tuning = _csv_rows(out / "tuning.csv") if tune else []
        if tune is not None and not any("objective" in r for r in rows):
            rows, tuning = _one_objective(spec, swept, rows)
        return SweepFolder(out, spec, swept, rows, tuning)
    if tune is not None and tune.sampler == "tpe":
        raise ConfigError(
            f"{out}: unfinished sweep (no results table); a tpe search draws its runs batch by "
            f"batch, so they are not known in advance: finish it with arm-clac sweep "
            f"{out / 'sweep.toml'} --out {out} --resume"
        )
    rows, tuning, missing = _from_runs(out, spec, swept)
    if missing and not partial:
        names = ", ".join(f"{r.key} ({r.variant}, {r.phase})" for r in missing[:SHOWN_MISSING])
        more = f" and {len(missing) - SHOWN_MISSING} more" if len(missing) > SHOWN_MISSING else ""
        raise ConfigError(
            f"{out}: unfinished sweep, {len(missing)} runs missing: {names}{more}; finish it "
            f"with arm-clac sweep {out / 'sweep.toml'} --out {out} --resume, or pass --partial"
        )
    return SweepFolder(out, spec, swept, rows, tuning, len(missing))


def _from_runs(
    out: Path, spec: SweepSpec, swept: list[str]
) -> tuple[list[Row], list[Row], list[PlannedRun]]:
    """The rows of the finished runs under ``runs/``, ``tuning.csv``'s rows, the missing runs."""
    prepared = prepare_sweep(spec)
    store = SweepStore(out)
    tuning = spec.tune is not None

    def rows_of(runs: list[PlannedRun]) -> list[Row]:
        rows = []
        for r in runs:
            if store.done(r.key):
                rows.append({**make_row(r, swept, store.metrics(r.key), tuning), "_group": r.group})
        return rows

    missing = [r for r in prepared.first if not store.done(r.key)]
    rows = rows_of(prepared.first)
    if spec.tune is None:
        return _public(rows), [], missing
    table = tuning_rows(rows, swept, spec.tune.objectives)
    if missing:
        return _public(rows), table, missing
    tests = test_runs(prepared, rows)
    missing = list({r.key: r for r in tests if not store.done(r.key)}.values())
    return _public(rows + rows_of(tests)), table, missing


def _one_objective(
    spec: SweepSpec, swept: list[str], rows: list[Row]
) -> tuple[list[Row], list[Row]]:
    """A table written before tuning objectives, read as its one ``metric``.

    Its test rows get that objective's name; ``tuning.csv`` is made again from its tune
    rows (with ``chosen_by`` and the tuning curve).
    """
    from arm_clac.sweep.spec import is_seed_key
    from arm_clac.sweep.tune import objective_name

    tune = spec.tune
    assert tune is not None
    name = objective_name(tune.objectives[0])
    keys = [k for k in swept if not is_seed_key(k) and k not in tune.keys]
    groups: dict[str, int] = {}
    tune_rows = []
    for r in rows:
        if r.get("phase") == "tune":
            ident = repr([r.get(k) for k in keys])
            tune_rows.append({**r, "_group": groups.setdefault(ident, len(groups))})
    named = [{**r, "objective": name if r.get("phase") == "test" else None} for r in rows]
    return named, tuning_rows(tune_rows, swept, tune.objectives)


def _public(rows: list[Row]) -> list[Row]:
    return [{k: v for k, v in r.items() if k != "_group"} for r in rows]


def _parquet(path: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    return list(pq.read_table(path).to_pylist())


def _csv_rows(path: Path) -> list[dict[str, Any]]:
    """``tuning.csv`` rows with numbers parsed."""
    from arm_clac.sweep.table import read_csv

    if not path.is_file():
        return []
    return [{k: _parsed(v) for k, v in row.items()} for row in read_csv(path)]


def _parsed(text: str) -> Any:
    """A CSV cell: int, float, bool, None (empty) or the text."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
