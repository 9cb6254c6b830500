"""The bounds of every comparison, as laws that do not learn: ``pd`` and ``oracle``.

Both keep the controller's feedback and certainty-equivalence structure,
``τ = −k_q e_f + Y(q, q̇, v, v̇) θ̂`` [N·m], with an estimate that never moves::

    pd:      θ̂ ≡ 0          τ = −k_q e_f                 (feedback only: learns nothing)
    oracle:  θ̂ ≡ θ          τ = −k_q e_f + Y θ           (knows the plant's true θ)

so an estimator's tracking lies between them when it helps at all: the oracle's
``M ė_f + C e_f + k_q e_f = 0`` (θ̃ = 0) is the best this feedback can do, PD's
``… = −Y θ`` what it does with nothing learnt. ``initial.theta_hat0`` does not apply to
them; the oracle follows the plant's θ when a scenario or task switches it (payload on,
payload off). They run with the ``none`` memory (``pd`` = ``none+pd``; paired with no other
memory), whose W is still recorded, so excitation metrics are those of the task.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.laws.base import Law, register_law
from arm_clac.laws.composite import AdaptiveLawConfig
from arm_clac.memory import Memory


@kernel
def hold(
    theta: np.ndarray,
    params: np.ndarray,
    lre: np.ndarray,
    lre_params: np.ndarray,
    tracking: np.ndarray,
) -> None:
    """``θ̂⁺ = θ̂``: the estimate stays where it was set."""


class FixedEstimate(Law):
    """A law whose θ̂ is set once (:meth:`initial_estimate`) and never stepped."""

    Config = AdaptiveLawConfig
    default_memory = "none"
    step_kernel = hold

    @classmethod
    def check_memory(cls, memory: type[Memory]) -> None:
        """Only the ``none`` memory: a bound does not depend on a memory."""
        if memory.name != cls.default_memory:
            raise ConfigError(
                f"variant '{memory.name}+{cls.name}': {cls.name} is a bound that learns "
                f"nothing; name it alone ({cls.name!r})"
            )


@register_law
class PdBound(FixedEstimate):
    """``θ̂ ≡ 0``: the controller's feedback alone."""

    name = "pd"

    @classmethod
    def initial_estimate(
        cls, theta_hat0: np.ndarray | None, theta_true: np.ndarray | None
    ) -> np.ndarray | None:
        """Zero (the law's default θ̂), whatever ``initial.theta_hat0`` says."""
        return None


@register_law
class OracleBound(FixedEstimate):
    """``θ̂ ≡ θ``: the feedback plus the exact ``Y θ``."""

    name = "oracle"
    follows_plant: ClassVar[bool] = True

    @classmethod
    def initial_estimate(
        cls, theta_hat0: np.ndarray | None, theta_true: np.ndarray | None
    ) -> np.ndarray | None:
        """The plant's true θ."""
        if theta_true is None:
            raise ConfigError("the oracle bound needs the plant's true θ (theta_true)")
        return np.array(theta_true, dtype=float)
