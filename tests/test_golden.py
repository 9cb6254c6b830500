"""The optimised loop reproduces, bit for bit, the metrics of the loop before optimisation.

``tests/data/golden_case_a_*_5s.json`` were written by ``arm-clac case-a --duration 5
--variants none,uniform,spectral,periodic --regressor KIND [--update semi-implicit]`` at
commit 084e87e (before the hot-loop optimisations of the performance issue), with the
wall-clock fields and the machine-specific model path removed. Every later speed-up must
leave every one of those figures unchanged (keys added since are ignored); a change of
results must regenerate them deliberately.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from arm_clac.cli import main
from arm_clac.metrics import WALL_CLOCK_FIELDS

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize(
    ("regressor", "update"),
    [
        ("paper", "explicit"),
        ("base", "explicit"),
        ("standard", "explicit"),
        ("base", "semi-implicit"),
    ],
)
def test_metrics_equal_the_golden_file(regressor: str, update: str, tmp_path: Path) -> None:
    suffix = "" if update == "explicit" else f"_{update}"
    golden = json.loads((DATA / f"golden_case_a_{regressor}{suffix}_5s.json").read_text())
    out = tmp_path / "run"
    flags = ["--regressor", regressor, "--update", update, "--duration", "5"]
    flags += ["--variants", "none,uniform,spectral,periodic"]
    assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    # Every recorded figure must be unchanged; keys added later (new metadata) are allowed.
    assert set(metrics["runs"]) == set(golden["runs"])
    for key, value in golden.items():
        if key != "runs":
            assert metrics[key] == value, key
    for name, run in golden["runs"].items():
        assert not set(run) & set(WALL_CLOCK_FIELDS)
        assert {k: metrics["runs"][name][k] for k in run} == run, name
