"""Case C of the paper (§III, §IV-C): RBFNN dynamic surface control of a third-order system.

Modules: :mod:`~arm_clac.cases.case_c.config` (:class:`CaseCConfig`),
:mod:`~arm_clac.cases.case_c.simulation` (the plant, its equations and the runs, no I/O)
and :mod:`~arm_clac.cases.case_c.outputs` (figures and :func:`run_case_c`); the RBF network
is in :mod:`arm_clac.cases.rbf`, the dynamic surface control in :mod:`arm_clac.cases.dsc`.
"""

from __future__ import annotations

from arm_clac.cases.case_c.config import CaseCConfig, config_from_mapping
from arm_clac.cases.case_c.outputs import run_case_c
from arm_clac.cases.case_c.simulation import simulate_case_c

__all__ = ["CaseCConfig", "config_from_mapping", "run_case_c", "simulate_case_c"]
