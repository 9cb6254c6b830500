"""Case B of the paper (§IV-B): a first-order system under sufficient and partial excitation.

Modules: :mod:`~arm_clac.cases.case_b.config` (:class:`CaseBConfig`),
:mod:`~arm_clac.cases.case_b.simulation` (the plant, its equations and the runs, no I/O)
and :mod:`~arm_clac.cases.case_b.outputs` (figures and :func:`run_case_b`).
"""

from __future__ import annotations

from arm_clac.cases.case_b.config import CaseBConfig, config_from_mapping
from arm_clac.cases.case_b.outputs import run_case_b
from arm_clac.cases.case_b.simulation import simulate_case_b

__all__ = ["CaseBConfig", "config_from_mapping", "run_case_b", "simulate_case_b"]
