"""What the scenario tests share: the shipped configs with recording and figures off."""

from __future__ import annotations

import json

import pytest

from arm_clac.comparison import ArmExperimentConfig, load_config, run_comparison, with_overrides
from arm_clac.paths import experiment

SIGMA_MAX = 10.0
"""Spectral's σ_max in the shipped Case A configs."""
QUIET = {"output.recording": False, "output.figures": False}


def scenario_config(name: str, **changes: object) -> ArmExperimentConfig:
    """The shipped experiment ``name`` with ``changes`` and no recording or figures."""
    return with_overrides(load_config(experiment(name)), **{**QUIET, **changes})


def run_metrics(tmp_path_factory: pytest.TempPathFactory, cfg: ArmExperimentConfig) -> dict:
    """``metrics.json`` of the comparison ``cfg``, run into a fresh folder."""
    out = tmp_path_factory.mktemp(cfg.experiment) / "run"
    data, _ = run_comparison(cfg, out)
    return json.loads(json.dumps(data))


def below_sigma_max(run: dict) -> bool:
    """λ_max(W) stayed within σ_max, up to one step's growth."""
    return run["eigenvalue_max"] <= SIGMA_MAX + run["max_step_growth"]
