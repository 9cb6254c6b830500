"""Composite learning adaptive control benchmark for robot arms (MuJoCo + Pinocchio + Rerun)."""

from arm_clac.adaptive_law import AdaptiveLawConfig, CompositeAdaptiveLaw
from arm_clac.errors import ArmClacError, ConfigError, ModelError, OutputError
from arm_clac.estimators import (
    ESTIMATORS,
    EstimatorConfig,
    LinearRegressionEquation,
    make_estimator,
)
from arm_clac.filters import LowPassFilter, substitution_increment

__version__ = "0.1.0"

__all__ = [
    "ESTIMATORS",
    "AdaptiveLawConfig",
    "ArmClacError",
    "CompositeAdaptiveLaw",
    "ConfigError",
    "EstimatorConfig",
    "LinearRegressionEquation",
    "LowPassFilter",
    "ModelError",
    "OutputError",
    "__version__",
    "make_estimator",
    "substitution_increment",
]
