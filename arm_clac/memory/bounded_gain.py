"""``bounded_gain``: Slotine & Li's bounded-gain forgetting (uniform, rate scaled by ‖P‖).

Slotine & Li, *Applied Nonlinear Control*, Prentice Hall 1991, §8.7.6 ("bounded-gain
forgetting"): uniform exponential forgetting whose factor shrinks as the gain ``P = W⁻¹``
grows, so that ``‖P‖`` never exceeds the bound k₀::

    Ż = Φ y − β(t) Z,     Ẇ = Φ Φᵀ − β(t) W,     β(t) = β₀ (1 − ‖P‖ / k₀)⁺,

with ``‖P‖ = 1 / λ_min(W)``. W may be singular (partial excitation), so λ_min is taken over
the excited subspace: the smallest eigenvalue ``≥ ε`` (ε, the rank threshold, params[2]);
with nothing excited (every ``λ < ε``) there is no forgetting, ``β = 0``. Forgetting thus
runs at β₀ while every excited direction is rich (``λ_min ≫ 1/k₀``) and stops once
``λ_min ≤ 1/k₀``.

**Discretisation** (forward Euler over ``dt``, β(t) from the eigenvalues of the *current* W)::

    W ← (1 − β dt) W + dt Φ Φᵀ,     Z ← (1 − β dt) Z + (information).

With ``β₀ dt < 1`` (refused otherwise) the factor is in ``(0, 1]``, so W stays positive
semidefinite, and forgetting alone maps λ_min to ``1/k₀ + (1 − β₀ dt)(λ_min − 1/k₀)``:
it never takes λ_min below 1/k₀. With ``ε < 1/k₀`` (refused otherwise) it therefore never
lowers the rank. Only eigenvalues ``≥ ε > 0`` are divided by.

With a frozen eigenbasis (``estimator.eigen_period > 1``) λ_min is the smallest Rayleigh
quotient ``≥ ε`` (never below the true λ_min of W, so ‖P‖ is never overestimated), and the
quotients scale by ``1 − β dt`` with W, exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, extra, forget_uniformly, lre_views
from arm_clac.trace import SignalSpec


@dataclass(frozen=True)
class BoundedGainConfig:
    """Settings of the ``bounded_gain`` memory (``[estimator.bounded_gain]``).

    Attributes:
        forgetting_rate: β₀ [1/s], the rate while the gain is small. Default 5, uniform's
            Case A.II value.
        max_gain: k₀ [1/units of W], the bound on ``‖P‖ = 1/λ_min(W)``: forgetting stops
            once ``λ_min ≤ 1/k₀``. Default 0.2 (forgetting stops at λ_min = 5, Case A's
            σ_min, so the weakest excited direction keeps what ``spectral`` keeps). It
            bounds ‖P‖, not ‖W‖: while the weakest excited direction is below 1/k₀ nothing
            is forgotten and λ_max(W) grows as without forgetting (Case A with the explicit
            θ̂ update diverges like ``none`` for every k₀ from 0.2 to 90).
    """

    forgetting_rate: float = 5.0
    max_gain: float = 0.2

    def __post_init__(self) -> None:
        check_positive("estimator.bounded_gain.forgetting_rate", self.forgetting_rate)
        check_positive("estimator.bounded_gain.max_gain", self.max_gain)


@kernel
def rate(lam: np.ndarray, threshold: float, beta0: float, max_gain: float) -> float:
    """``β₀ (1 − 1/(k₀ λ_min))⁺`` with λ_min the smallest eigenvalue ``≥ ε`` (0 if none).

    ``lam`` in any order [units of W]; returns [1/s].
    """
    smallest = math.inf
    for k in range(lam.shape[0]):
        if lam[k] >= threshold:  # an excited eigenvalue (NaN never is)
            smallest = min(smallest, lam[k])
    if smallest == math.inf:
        return 0.0
    return beta0 * max(0.0, 1.0 - 1.0 / (max_gain * smallest))


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """``W ← (1 − β dt) W``, ``Z ← (1 − β dt) Z`` with β = β(‖P‖), then accumulate."""
    lam = lre_views(state, params)[2]
    dt, threshold = params[1], params[2]
    beta0, max_gain = params[BASE_PARAMS], params[BASE_PARAMS + 1]
    beta = rate(lam, threshold, beta0, max_gain)
    extra(state, params)[0] = beta
    forget_uniformly(state, params, 1.0 - beta * dt)
    accumulate(state, params, phi, dz)


@register_memory
class BoundedGainForgetting(Memory):
    """LRE with uniform forgetting scaled down as the gain ``‖W⁻¹‖`` approaches k₀.

    Attributes:
        forgetting_rate: β(t) [1/s] applied in the last step (0 before the first).
    """

    name = "bounded_gain"
    Config = BoundedGainConfig
    step_kernel = step
    frozen_basis = True

    @classmethod
    def check(cls, config: BoundedGainConfig, dt: float, rank_threshold: float) -> None:
        """Refuse ``β₀ dt ≥ 1`` (W could lose positive semidefiniteness) and ``ε ≥ 1/k₀``."""
        cls.check_rate(config.forgetting_rate, dt)
        floor = 1.0 / config.max_gain
        if rank_threshold >= floor:
            raise ConfigError(
                f"estimator.rank_threshold must be < 1/estimator.bounded_gain.max_gain "
                f"(= {floor!r}) so that forgetting never lowers the rank, got {rank_threshold!r}"
            )

    def own_params(self) -> tuple[float, ...]:
        """``β₀, k₀``."""
        return (self.config.forgetting_rate, self.config.max_gain)

    @classmethod
    def extra_size(cls, p: int, m: int) -> int:
        """β(t) of the last step."""
        return 1

    @property
    def forgetting_rate(self) -> float:
        """β(t) [1/s] of the last step (read-only; 0 before the first step)."""
        return float(extra(self.state, self.params)[0])

    def signals(self) -> list[tuple[SignalSpec, np.ndarray]]:
        """β(t), recorded at every sample."""
        spec = SignalSpec("forgetting_rate", ("β",), "1/s", "bounded-gain forgetting rate β(t)")
        return [(spec, extra(self.state, self.params)[:1])]
