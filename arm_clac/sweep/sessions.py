"""``sessions.csv``: what each ``arm-clac sweep`` invocation on a folder cost.

A study longer than a session is run with ``--resume`` over several; the runs' own
metrics hold each run's wall time, but not what the study took in all. Every invocation
appends one row when it ends (also when stopped)::

    started_utc, ended, wall_s, cpu_s, runs_run, runs_total

``ended`` is ``done``, ``stopped`` (a signal; rerun with ``--resume``) or ``error``.
``wall_s`` [s] is the invocation's elapsed time; ``cpu_s`` [s] is user + system time of
the sweep's process and of the worker processes it waited for (the local backend's forked
runs; not Ray's workers, which are not its children). The study's cost is the sum of its
rows.
"""

from __future__ import annotations

import csv
import io
import os
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from arm_clac.errors import ConfigError
from arm_clac.sweep.progress import clock
from arm_clac.sweep.store import SweepStore

SESSIONS = "sessions.csv"
"""File name, in the sweep folder."""

COLUMNS: tuple[str, ...] = ("started_utc", "ended", "wall_s", "cpu_s", "runs_run", "runs_total")


def _cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


@dataclass
class SessionClock:
    """Started when the sweep starts running; :meth:`row` when it ends."""

    started_utc: str = field(
        default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds")
    )
    ended: str = "error"
    wall0: float = field(default_factory=time.monotonic)
    cpu0: float = field(default_factory=_cpu_seconds)

    def row(self, runs_run: int, runs_total: int) -> dict[str, str]:
        """This session's ``sessions.csv`` row, measured now."""
        return {
            "started_utc": self.started_utc,
            "ended": self.ended,
            "wall_s": f"{time.monotonic() - self.wall0:.1f}",
            "cpu_s": f"{_cpu_seconds() - self.cpu0:.1f}",
            "runs_run": str(runs_run),
            "runs_total": str(runs_total),
        }


def append_session(store: SweepStore, row: dict[str, str]) -> None:
    """Append ``row`` to the folder's ``sessions.csv`` (header first), never half-written."""
    path = store.out / SESSIONS
    old = path.read_text() if path.is_file() else ""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    if not old:
        writer.writeheader()
    writer.writerow(row)
    store.write_text(SESSIONS, old + buffer.getvalue())


def read_sessions(out: Path) -> list[dict[str, str]]:
    """The rows of ``out/sessions.csv`` (none where the folder has no such file).

    Raises:
        ConfigError: a header other than :data:`COLUMNS`, or a value that is not a number.
    """
    path = out / SESSIONS
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ConfigError(f"{path}: header must be {','.join(COLUMNS)}")
    for line, row in enumerate(rows, 2):
        try:
            for key, kind in (("wall_s", float), ("cpu_s", float), ("runs_run", int),
                              ("runs_total", int)):  # fmt: skip
                kind(row[key])
        except (TypeError, ValueError):
            raise ConfigError(
                f"{path}: line {line}: wall_s, cpu_s, runs_* must be numbers"
            ) from None
    return rows


def cost_text(rows: list[dict[str, str]]) -> str:
    """One sentence of a report: the summed cost of the sweep's recorded invocations."""
    stopped = sum(r["ended"] == "stopped" for r in rows)
    wall = sum(float(r["wall_s"]) for r in rows)
    cpu = sum(float(r["cpu_s"]) for r in rows)
    ran = sum(int(r["runs_run"]) for r in rows)
    return (
        f"Cost: {len(rows)} invocation{'s' if len(rows) != 1 else ''} of `arm-clac sweep` "
        f"({stopped} stopped), which ran {ran} runs in {clock(wall)} of wall time and "
        f"{clock(cpu)} of CPU time (its process and its local workers; `sessions.csv`)."
    )
