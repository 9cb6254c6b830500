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
    InitialConfig,
    OutputConfig,
    RobotConfig,
    load_config,
    with_overrides,
)
from arm_clac.cases.case_a.outputs import (
    RECORDING_VIEWS,
    figure_panels,
    run_comparison,
    write_outputs,
)
from arm_clac.cases.case_a.run import (
    Progress,
    VariantResult,
    default_jobs,
    run_variant,
    run_variants,
)
from arm_clac.cases.case_a.setup import ArmSetup, prepare

__all__ = [
    "RECORDING_VIEWS",
    "ArmExperimentConfig",
    "ArmSetup",
    "InitialConfig",
    "OutputConfig",
    "Progress",
    "RobotConfig",
    "VariantResult",
    "default_jobs",
    "figure_panels",
    "load_config",
    "prepare",
    "run_comparison",
    "run_variant",
    "run_variants",
    "with_overrides",
    "write_outputs",
]
