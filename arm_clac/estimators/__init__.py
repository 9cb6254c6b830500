"""LRE variants (``Z = W θ`` with different forgetting) behind one base class and a registry.

``ESTIMATORS`` maps a variant name to its class; :func:`make_estimator` builds one by name.
"""

from __future__ import annotations

from arm_clac.config import check_choice
from arm_clac.estimators.base import (
    EstimatorConfig,
    LinearRegressionEquation,
    regressor_gram_max_eigenvalue,
)
from arm_clac.estimators.none import NoForgetting
from arm_clac.estimators.periodic import PeriodicAttenuation
from arm_clac.estimators.spectral import SpectralForgetting, forgetting_factor
from arm_clac.estimators.uniform import UniformForgetting

ESTIMATORS: dict[str, type[LinearRegressionEquation]] = {
    cls.name: cls
    for cls in (NoForgetting, PeriodicAttenuation, SpectralForgetting, UniformForgetting)
}
"""Variant name → class, sorted by name."""


def check_variant(name: str, field: str = "variant") -> None:
    """Raise ConfigError unless ``name`` is a registered variant.

    The message reads ``unknown variant 'spectal'; choose one of: none, periodic,
    spectral, uniform``.
    """
    check_choice(field, name, ESTIMATORS)


def make_estimator(
    name: str, n_params: int, config: EstimatorConfig | None = None, *, dt: float
) -> LinearRegressionEquation:
    """Build the LRE variant ``name`` for ``n_params`` parameters.

    Args:
        name: A key of :data:`ESTIMATORS`.
        n_params: p, the number of parameters.
        config: Variant parameters (default :class:`EstimatorConfig`).
        dt: Sampling period [s].

    Raises:
        ConfigError: unknown ``name`` or invalid parameters.
    """
    check_variant(name)
    return ESTIMATORS[name](n_params, dt, config)


__all__ = [
    "ESTIMATORS",
    "EstimatorConfig",
    "LinearRegressionEquation",
    "NoForgetting",
    "PeriodicAttenuation",
    "SpectralForgetting",
    "UniformForgetting",
    "check_variant",
    "forgetting_factor",
    "make_estimator",
    "regressor_gram_max_eigenvalue",
]
