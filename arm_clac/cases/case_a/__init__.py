"""Case A (paper §IV-A): the forgetting variants compared on a MuJoCo arm at 1 kHz.

A run of the comparison is a pure function of its :class:`ArmExperimentConfig`
(:mod:`.config`): the config is validated and the robot loaded (:func:`prepare`,
:mod:`.setup`) before anything touches the disk; each variant then runs on a fresh plant,
controller, memory and law (:func:`run_variant`, :mod:`.run`); :func:`write_outputs`
(:mod:`.outputs`) writes ``metrics.json``, ``config.toml``, ``<experiment>.rrd`` and the
figures into a folder.

The shipped ``experiments/case_a.toml`` is the paper's experiment: two-link arm, the
paper's 7-parameter regressor (computed from Pinocchio), variants ``none`` (A.I),
``uniform`` (A.II) and ``spectral`` (A.III).
"""

from __future__ import annotations

from arm_clac.cases.case_a.config import (
    ArmExperimentConfig,
    RobotConfig,
    load_config,
    with_overrides,
)
from arm_clac.cases.case_a.outputs import run_comparison
from arm_clac.cases.case_a.run import default_jobs, run_variant
from arm_clac.cases.case_a.setup import prepare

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
