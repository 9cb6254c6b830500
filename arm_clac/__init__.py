"""Composite learning adaptive control benchmark for robot arms (MuJoCo + Pinocchio + Rerun)."""

from arm_clac.errors import ArmClacError, ConfigError, ModelError, OutputError

__version__ = "0.1.0"

__all__ = [
    "ArmClacError",
    "ConfigError",
    "ModelError",
    "OutputError",
    "__version__",
]
