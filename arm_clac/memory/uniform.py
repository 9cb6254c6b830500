"""``uniform``: one forgetting rate on the whole LRE (paper Case A.II, Cho et al.).

    Ż = Φ y − β Z,    Ẇ = Φ Φᵀ − β W.

Forward Euler: ``W ← (1 − β dt) W + dt Φ Φᵀ`` (and the same factor on Z), which needs
``β dt < 1`` to keep W positive semidefinite. For a constant regressor W converges to
``Φ Φᵀ / β`` exactly. Every direction is forgotten alike, so the weakest one is lost too.
With a frozen eigenbasis (``estimator.eigen_period > 1``) the Rayleigh quotients scale by
the same factor, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.jit import kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, forget_uniformly


@dataclass(frozen=True)
class UniformConfig:
    """Settings of the ``uniform`` memory (``[estimator.uniform]``).

    Attributes:
        forgetting_rate: β [1/s] (paper Case A.II: β = 5).
    """

    forgetting_rate: float = 5.0

    def __post_init__(self) -> None:
        check_positive("estimator.uniform.forgetting_rate", self.forgetting_rate)


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """``W ← (1 − β dt) W``, ``Z ← (1 − β dt) Z``, then the period's information."""
    forget_uniformly(state, params, params[BASE_PARAMS])
    accumulate(state, params, phi, dz)


@register_memory
class UniformForgetting(Memory):
    """LRE with uniform exponential forgetting at rate β."""

    name = "uniform"
    Config = UniformConfig
    step_kernel = step
    frozen_basis = True

    @classmethod
    def check(cls, config: UniformConfig, dt: float, rank_threshold: float) -> None:
        """Refuse ``β dt ≥ 1`` (W would lose positive semidefiniteness)."""
        cls.check_rate(config.forgetting_rate, dt)

    def own_params(self) -> tuple[float, ...]:
        """``1 − β dt``, the factor kept each period."""
        return (1.0 - self.config.forgetting_rate * self.dt,)
