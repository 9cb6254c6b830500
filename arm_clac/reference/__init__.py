"""Joint references q_r(t), q̇_r, q̈_r and their phases: one module per kind, a registry.

:data:`REFERENCES` maps a kind to its settings class and builder; ``[reference] kind``
chooses one and ``[reference.KIND]`` holds its settings (:class:`ReferenceConfig`). A new
kind is one module: its ``Config`` and a builder registered with
:func:`register_reference`, imported here.
"""

from __future__ import annotations

from arm_clac.reference import (
    excitation,
    file,
    intermittent,
    paper,
    pick_and_place,
    point_to_point,
    sinusoids,
)
from arm_clac.reference.base import (
    PHASE_KINDS,
    REFERENCES,
    STILL_KINDS,
    ArmInfo,
    Bounds,
    JointLimits,
    Phase,
    Reference,
    bounds,
    register_reference,
)
from arm_clac.reference.config import ReferenceConfig, simple_arm
from arm_clac.reference.paper import PaperCaseAReference, PaperConfig
from arm_clac.reference.sinusoids import SinusoidReference, SinusoidsConfig, sinusoid_excitation
from arm_clac.reference.task import Task

__all__ = [
    "PHASE_KINDS",
    "REFERENCES",
    "STILL_KINDS",
    "ArmInfo",
    "Bounds",
    "JointLimits",
    "PaperCaseAReference",
    "PaperConfig",
    "Phase",
    "Reference",
    "ReferenceConfig",
    "SinusoidReference",
    "SinusoidsConfig",
    "Task",
    "bounds",
    "excitation",
    "file",
    "intermittent",
    "paper",
    "pick_and_place",
    "point_to_point",
    "register_reference",
    "simple_arm",
    "sinusoid_excitation",
    "sinusoids",
]
