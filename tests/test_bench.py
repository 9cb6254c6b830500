"""``arm-clac bench`` runs and reports every figure (speed itself is never asserted)."""

from __future__ import annotations

import json

import pytest

from arm_clac.cli import main


def test_bench_json_has_every_key(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bench", "--duration", "0.05", "--repeat", "1", "--variants", "uniform,spectral"]
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robot"] == "two_link_arm.xml" and data["duration"] == 0.05
    assert data["bare_rtf"] > 0
    terms = data["bare_terms_us"]
    assert set(terms) == {"mj_step", "regressors", "eigh"} and min(terms.values()) > 0
    assert set(data["runs"]) == {"uniform", "spectral"}
    for run in data["runs"].values():
        for key in ("rtf", "rtf_min", "rtf_max", "rtf_recorded", "overhead_ratio"):
            assert run[key] > 0
        assert run["rtf_min"] <= run["rtf"] <= run["rtf_max"]
        assert 0 < run["recording_share"] < 1
        assert run["loop"] == "compiled" and run["status"] == "ok"


def test_bench_table_and_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--duration", "0.02", "--repeat", "1", "--variants", "none"]) == 0
    out = capsys.readouterr().out
    assert "bare loop" in out and "none" in out and "floor per step: mj_step" in out
    assert main(["bench", "--repeat", "0"]) == 2
    assert "--repeat" in capsys.readouterr().err
