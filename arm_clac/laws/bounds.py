"""The bounds of every comparison, as laws that do not learn: ``pd`` and ``oracle``.

Both keep the controller's feedback and certainty-equivalence structure,
``τ = −k_q e_f + Y(q, q̇, v, v̇) θ̂`` [N·m], with an estimate that never moves::

    pd:      θ̂ ≡ 0          τ = −k_q e_f                 (feedback only: learns nothing)
    oracle:  θ̂ ≡ θ          τ = −k_q e_f + Y θ           (knows the plant's true θ)

with the oracle's closed loop ``M ė_f + C e_f + k_q e_f = 0`` (θ̃ = 0) and PD's
``… = −Y θ`` (nothing learnt). The oracle bounds what θ̂ can learn, not necessarily the
tracking of an adaptive law: the law's tracking term ``−γ Yᵀ e_f`` is extra feedback on
``e_f`` that the oracle lacks (docs/concepts/bounds.md: on Case A spectral tracks better).
``initial.theta_hat0`` does not apply to them; the oracle follows the plant's θ when a
scenario or task switches it (payload on, payload off). They run with the ``none`` memory
(``pd`` = ``none+pd``), whose W is still recorded, so the excitation metrics are the
task's; paired with another memory (``spectral+oracle``) they record that memory's W, θ̂
unchanged. They are not estimators: ``--variants all`` leaves them out.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.laws.base import Law, register_law
from arm_clac.laws.composite import AdaptiveLawConfig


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
    learns = False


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
