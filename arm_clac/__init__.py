"""Composite learning adaptive control benchmark for robot arms (MuJoCo + Pinocchio + Rerun).

The names below are imported on first use (PEP 562), so ``import arm_clac`` (and the
``arm-clac`` command's entry point, :mod:`arm_clac.cli`) loads nothing heavy: the command
handles Ctrl-C before NumPy, Numba, MuJoCo, Pinocchio or Rerun start loading.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from arm_clac.errors import ArmClacError, ConfigError, ModelError, OutputError

__version__ = "0.1.0"

_SOURCES: dict[str, str] = {
    "LowPassFilter": "arm_clac.filters",
    "substitution_increment": "arm_clac.filters",
    "LAWS": "arm_clac.laws",
    "AdaptiveLawConfig": "arm_clac.laws",
    "CompositeAdaptiveLaw": "arm_clac.laws",
    "Law": "arm_clac.laws",
    "register_law": "arm_clac.laws",
    "MEMORIES": "arm_clac.memory",
    "Memory": "arm_clac.memory",
    "make_memory": "arm_clac.memory",
    "register_memory": "arm_clac.memory",
    "EstimatorConfig": "arm_clac.variants",
    "build_estimator": "arm_clac.variants",
}
"""Each name imported on first use → the module it comes from."""

__all__ = [
    "LAWS",
    "MEMORIES",
    "AdaptiveLawConfig",
    "ArmClacError",
    "CompositeAdaptiveLaw",
    "ConfigError",
    "EstimatorConfig",
    "Law",
    "LowPassFilter",
    "Memory",
    "ModelError",
    "OutputError",
    "__version__",
    "build_estimator",
    "make_memory",
    "register_law",
    "register_memory",
    "substitution_increment",
]


def __getattr__(name: str) -> Any:
    """Import an exported name from its module on first use."""
    if name not in _SOURCES:
        raise AttributeError(f"module 'arm_clac' has no attribute {name!r}")
    value = getattr(importlib.import_module(_SOURCES[name]), name)
    globals()[name] = value
    return value


if TYPE_CHECKING:
    from arm_clac.filters import LowPassFilter, substitution_increment
    from arm_clac.laws import LAWS, AdaptiveLawConfig, CompositeAdaptiveLaw, Law, register_law
    from arm_clac.memory import MEMORIES, Memory, make_memory, register_memory
    from arm_clac.variants import EstimatorConfig, build_estimator
