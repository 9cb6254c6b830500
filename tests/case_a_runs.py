"""What the Case A tests share: a ``case-a`` run's metrics without its wall-clock fields."""

from __future__ import annotations

import json
from pathlib import Path

from arm_clac.cli import main
from arm_clac.metrics import WALL_CLOCK_FIELDS


def untimed_case_a(out: Path, *flags: str) -> dict:
    """Run ``arm-clac case-a --out OUT --quiet FLAGS``; its ``metrics.json`` less wall clock."""
    assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
    data = json.loads((out / "metrics.json").read_text())
    for run in data["runs"].values():
        for key in WALL_CLOCK_FIELDS:
            run.pop(key)
    return data
