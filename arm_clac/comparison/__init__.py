"""The comparison of estimators on a MuJoCo arm at 1 kHz: any arm, any config.

A run of the comparison is a pure function of its :class:`ArmExperimentConfig`
(:mod:`.config`): the config is validated and the robot loaded (:func:`prepare`,
:mod:`.setup`) before anything touches the disk; each variant then runs on a fresh plant,
controller, memory and law (:func:`run_variant`, :mod:`.run`); :func:`write_outputs`
(:mod:`.outputs`) writes ``metrics.json``, ``config.toml``, ``<experiment>.rrd`` and the
figures into a folder. ``case-a``, ``compare``, ``run``, ``sweep`` and ``bench`` all run
through it; the paper's Case A is one preset (:mod:`arm_clac.cases.case_a`).
"""

from __future__ import annotations

from arm_clac.comparison.config import (
    ArmExperimentConfig,
    RobotConfig,
    load_config,
    with_overrides,
)
from arm_clac.comparison.outputs import run_comparison
from arm_clac.comparison.run import default_jobs, run_variant
from arm_clac.comparison.setup import prepare

__all__ = [
    "ArmExperimentConfig",
    "RobotConfig",
    "default_jobs",
    "load_config",
    "prepare",
    "run_comparison",
    "run_variant",
    "with_overrides",
]
