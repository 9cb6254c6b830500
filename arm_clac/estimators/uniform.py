"""``uniform``: one forgetting rate on the whole LRE (paper Case A.II, Cho et al.).

    Ż = Φ y − β Z,    Ẇ = Φ Φᵀ − β W.

Forward Euler: ``W ← (1 − β dt) W + dt Φ Φᵀ`` (and the same factor on Z), which needs
``β dt < 1`` to keep W positive semidefinite. For a constant regressor W converges to
``Φ Φᵀ / β`` exactly. Every direction is forgotten alike, so the weakest one is lost too.
"""

from __future__ import annotations

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.estimators.base import LinearRegressionEquation


class UniformForgetting(LinearRegressionEquation):
    """LRE with uniform exponential forgetting at rate β = ``config.forgetting_rate``."""

    name = "uniform"

    def _check_config(self) -> None:
        beta = self.config.forgetting_rate
        if beta * self.dt >= 1.0:
            raise ConfigError(
                f"estimator.forgetting_rate·dt must be < 1 for the uniform variant, got "
                f"{beta!r}·{self.dt!r} = {beta * self.dt!r}"
            )
        self._keep = 1.0 - beta * self.dt

    def _forget(self, regressor: np.ndarray) -> None:
        """``W ← (1 − β dt) W``, ``Z ← (1 − β dt) Z``."""
        self._W *= self._keep
        self._Z *= self._keep
