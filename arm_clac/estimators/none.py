"""``none``: the LRE without forgetting (paper Case A.I, Pan & Yu's composite learning).

    Ż = Φ y,    Ẇ = Φ Φᵀ.

W grows without bound under persistent excitation; an explicit parameter update then
becomes unstable once ``γ k_θ λ_max(W) dt > 2`` (DESIGN §3).
"""

from __future__ import annotations

import numpy as np

from arm_clac.estimators.base import LinearRegressionEquation


class NoForgetting(LinearRegressionEquation):
    """LRE with plain integration: ``Ż = Φ y``, ``Ẇ = Φ Φᵀ``."""

    name = "none"

    def _forget(self, regressor: np.ndarray) -> None:
        """No forgetting."""
