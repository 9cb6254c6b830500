"""Paired statistics of a sweep (arm_clac.sweep.statistics): ties, strict winners, losses."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from arm_clac.cli import main
from arm_clac.sweep.statistics import verdicts

SEEDS = "[0, 1, 2, 3, 4, 5]"

ALIAS = f"""
base = "case_a.toml"
variants = ["spectral", "spectral+composite"]   # one estimator under two names
[set]
"simulation.duration" = 0.5
"reference.kind" = "sinusoids"
[grid]
"reference.seed" = {SEEDS}
"""

WINNER = f"""
base = "case_a.toml"
variants = ["none", "spectral"]
[set]
"simulation.duration" = 1.5
"reference.kind" = "sinusoids"
"adaptive_law.discretisation" = "explicit"
[grid]
"reference.seed" = {SEEDS}
"""


def _statistics(tmp_path: Path, text: str) -> list[dict[str, str]]:
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--jobs", "2"]) == 0
    with (out / "statistics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_an_alias_ties(tmp_path: Path) -> None:
    rows = _statistics(tmp_path, ALIAS)
    tracking = [r for r in rows if r["metric"] == "rms_tracking_error"]
    assert [r["variant"] for r in tracking] == ["spectral", "spectral+composite"]
    alias = tracking[1]
    # The same runs under two names: every per-seed ratio is 1 (the runs are pure functions
    # of their configs), so the interval is [1, 1] and the signed-rank test has nothing.
    assert float(alias["ratio_low"]) <= 1.0 <= float(alias["ratio_high"])
    assert float(alias["p"]) >= 0.05
    assert {r["verdict"] for r in tracking} == {"tie"}
    assert {r["verdict"] for r in rows} == {"tie"}


def test_a_strict_winner_is_declared(tmp_path: Path) -> None:
    rows = _statistics(tmp_path, WINNER)
    tracking = [r for r in rows if r["metric"] == "rms_tracking_error"]
    assert [(r["variant"], r["verdict"]) for r in tracking] == [
        ("spectral", "best"),
        ("none", "worse"),
    ]
    none = tracking[1]
    assert none["diverged"] == "6" and none["ok"] == "0"  # the explicit update, no forgetting
    assert float(none["ratio_low"]) > 1.0 and float(none["win_rate"]) == 0.0


def _row(variant: str, seed: int, status: str, value: float) -> dict[str, object]:
    return {"variant": variant, "reference.seed": seed, "status": status, "m": value}


def test_failed_runs_are_excluded_and_diverged_runs_lose() -> None:
    rows = [_row("a", s, "ok", 1.0 + 0.01 * s) for s in range(8)]
    rows += [_row("b", s, "ok", 2.0 + 0.01 * s) for s in range(6)]
    rows += [_row("b", 6, "failed", math.nan), _row("b", 7, "diverged", math.nan)]
    (verdict,) = verdicts(rows, ["reference.seed"], [], ["m"])
    a, b = verdict.rows
    assert (verdict.best, a.variant, b.variant) == ("a", "a", "b")
    assert (b.runs, b.ok, b.diverged, b.failed, b.paired) == (8, 6, 1, 1, 7)
    assert b.win_rate == 0.0 and b.low > 1.0
    # The median over b's ok runs (2.00 … 2.05) ignores the diverged one; exact to
    # round-off of np.percentile.
    assert b.median == pytest.approx(2.025, rel=1e-12)


def test_a_crossing_pair_ties_with_a_small_sample() -> None:
    rows = [_row("a", s, "ok", 1.0 + 0.1 * (s % 2)) for s in range(6)]
    rows += [_row("b", s, "ok", 1.1 - 0.1 * (s % 2)) for s in range(6)]
    (verdict,) = verdicts(rows, ["reference.seed"], [], ["m"])
    assert verdict.best is None and verdict.ties == ("b",)
    assert verdict.rows[1].p >= 0.05


def test_a_metric_below_zero_is_not_compared() -> None:
    # A change (Δ‖θ̃_e‖ over the still phases is < 0 when the estimate improves) has no
    # meaningful ratio: the sweep's statistics leave it out, and `report --metric` refuses it.
    from arm_clac.sweep.statistics import compared_metrics, signed

    rows = [
        {"status": "ok", "variant": v, "reference.seed": s, "change": c, "rms_tracking_error": e}
        for v, s, c, e in [("a", 0, -0.1, 1.0), ("a", 1, 0.2, 2.0), ("b", 0, 0.3, 3.0)]
    ]
    assert signed(rows, "change") == -0.1
    assert signed(rows, "rms_tracking_error") is None
    assert compared_metrics(rows, ["change"]) == ["rms_tracking_error"]
