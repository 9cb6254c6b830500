"""Composite learning adaptive control benchmark for robot arms (MuJoCo + Pinocchio + Rerun)."""

from arm_clac.errors import ArmClacError, ConfigError, ModelError, OutputError
from arm_clac.filters import LowPassFilter, substitution_increment
from arm_clac.laws import LAWS, AdaptiveLawConfig, CompositeAdaptiveLaw, Law, register_law
from arm_clac.memory import MEMORIES, Memory, make_memory, register_memory
from arm_clac.variants import EstimatorConfig, build_estimator

__version__ = "0.1.0"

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
