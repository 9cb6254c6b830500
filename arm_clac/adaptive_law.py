"""The composite adaptive law (paper eq. adaptive-law) and its two discretisations.

    θ̂' = (tracking term) + γ k_θ (Z − W θ̂) − μ W⊥ θ̂

* The tracking (Lyapunov) term is supplied by the caller, *including* γ and its sign, which
  depends on the plant: ``+γ φ(x) e`` for the paper's first-order system (Case B, from
  ``V = ½eᵀe + ½γ⁻¹θ̃ᵀθ̃`` with ``ė = −k_e e + φᵀθ̃``), ``−γ Yᵀ e_f`` for the arm (the paper's
  Table IV prints ``+``, which diverges; DESIGN §3).
* The composite term pulls θ̂ towards the LRE's solution set, the μ-modification term pulls
  the unexcited component ``W⊥ θ̂`` to zero.

Discretisations over one control period ``dt``, using the LRE's current ``Z``, ``W`` and
its eigendecomposition:

* ``explicit`` (forward Euler, default): ``θ̂⁺ = θ̂ + dt θ̂'``; stable for the composite
  term only while ``dt γ k_θ λ_max(W) < 2``.
* ``semi-implicit``: ``−γ k_θ W θ̂`` taken at θ̂⁺::

      (I + dt γ k_θ W) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z − μ W⊥ θ̂),

  solved as ``V diag(1/(1 + dt γ k_θ λ)) Vᵀ (…)`` with the LRE's eigendecomposition
  (:meth:`~arm_clac.estimators.LinearRegressionEquation.solve_shifted`), no factorisation.
  Unconditionally stable for the composite term.

**Per-direction weights (paper Remark 7).** With ``W = Σ_k λ_k E_k`` the reconstructed LRE
``Z_s = Σ_k s_k E_k Z``, ``W_s = Σ_k s_k λ_k E_k`` replaces ``(Z, W)`` in the composite
term, which becomes ``γ k_θ V diag(s) Vᵀ (Z − W θ̂)`` (explicit) and
``(I + dt γ k_θ W_s) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z_s − μ W⊥ θ̂)`` (semi-implicit, solved
as ``V diag(1/(1 + dt γ k_θ s λ)) Vᵀ (…)``). With a ``noise_floor`` > 0, ``s_k = 0`` for
``λ_k <`` the floor and 1 otherwise: the paper's remedy for weak directions "overpowered"
by noise — their (impure) information no longer drives θ̂, only the tracking term does.
The μ-modification still acts on N[W] (``λ < ε``) only. ``noise_floor = 0`` (default)
takes the unweighted code path, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from arm_clac.config import check_choice, check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError
from arm_clac.estimators.base import LinearRegressionEquation

Discretisation = Literal["explicit", "semi-implicit"]
DISCRETISATIONS: tuple[str, ...] = ("explicit", "semi-implicit")


@dataclass(frozen=True)
class AdaptiveLawConfig:
    """Gains of the composite adaptive law (defaults: the paper's Case A values).

    Attributes:
        gamma: γ > 0, adaptation gain (also inside the caller's tracking term).
        k_theta: k_θ > 0, weight of the composite (prediction-error) term.
        mu: μ > 0, μ-modification gain on the unexcited subspace [1/s].
        discretisation: ``"explicit"`` or ``"semi-implicit"``.
    """

    gamma: float = 5.0
    k_theta: float = 10.0
    mu: float = 5.0
    discretisation: Discretisation = "explicit"

    def __post_init__(self) -> None:
        check_positive("adaptive_law.gamma", self.gamma)
        check_positive("adaptive_law.k_theta", self.k_theta)
        check_positive("adaptive_law.mu", self.mu)
        check_choice("adaptive_law.discretisation", self.discretisation, DISCRETISATIONS)


class CompositeAdaptiveLaw:
    """The parameter estimate θ̂ and its composite update.

    Args:
        n_params: p.
        dt: Control period [s].
        config: Gains and discretisation.
        theta_hat0: (p,) initial estimate θ̂(0) (default 0).
        noise_floor: Remark 7's floor on λ_k (units of W): ``s_k = 0`` below it; 0: off.

    Attributes:
        config: The :class:`AdaptiveLawConfig`.
        dt: Control period [s].
        theta_hat: (p,) the current estimate, updated in place (same array object).
    """

    def __init__(
        self,
        n_params: int,
        dt: float,
        config: AdaptiveLawConfig | None = None,
        theta_hat0: np.ndarray | None = None,
        noise_floor: float = 0.0,
    ) -> None:
        check_int_range("n_params", n_params, 1)
        check_positive("dt", dt)
        self.config = config if config is not None else AdaptiveLawConfig()
        self.dt = float(dt)
        self.theta_hat = np.zeros(n_params)
        if theta_hat0 is not None:
            theta0 = np.asarray(theta_hat0, dtype=float)
            if theta0.shape != (n_params,):
                raise ConfigError(
                    f"theta_hat0 must have {n_params} entries, got shape {theta0.shape}"
                )
            if not np.all(np.isfinite(theta0)):
                raise ConfigError("theta_hat0 must be finite")
            self.theta_hat[:] = theta0
        self._composite_gain = self.config.gamma * self.config.k_theta
        self._semi_implicit = self.config.discretisation == "semi-implicit"
        check_nonnegative("noise_floor", noise_floor)
        self.noise_floor = float(noise_floor)

    @property
    def composite_gain(self) -> float:
        """γ k_θ, the factor of the composite term ``Z − W θ̂``."""
        return self._composite_gain

    def direction_weights(self, lre: LinearRegressionEquation) -> np.ndarray:
        """(p,) Remark 7's ``s_k`` per eigenvector of W: 0 where ``λ_k < noise_floor``, else 1."""
        return (lre.eigenvalues >= self.noise_floor).astype(float)

    def rate(self, tracking_term: np.ndarray, lre: LinearRegressionEquation) -> np.ndarray:
        """θ̂' = tracking + γ k_θ (Z − W θ̂) − μ W⊥ θ̂ at the current θ̂ (units of θ per s)."""
        th = self.theta_hat
        r = lre.Z - lre.W @ th
        if self.noise_floor > 0:
            v = lre.eigenvectors
            r = v @ (self.direction_weights(lre) * (v.T @ r))
        r *= self._composite_gain
        r += tracking_term
        if lre.rank < lre.n_params:  # W⊥ = 0 at full rank
            r -= self.config.mu * lre.project_unexcited(th)
        return r

    def step(self, tracking_term: np.ndarray, lre: LinearRegressionEquation) -> np.ndarray:
        """Advance θ̂ by one period; returns :attr:`theta_hat`.

        Args:
            tracking_term: (p,) the Lyapunov term of θ̂' (with γ and the plant's sign).
            lre: The LRE whose ``Z``, ``W`` and eigendecomposition are used (time t_k).
        """
        th = self.theta_hat
        if not self._semi_implicit:
            th += self.dt * self.rate(tracking_term, lre)
            return th
        if self.noise_floor > 0:
            return self._weighted_semi_implicit_step(tracking_term, lre)
        rhs = self._composite_gain * lre.Z
        rhs += tracking_term
        if lre.rank < lre.n_params:
            rhs -= self.config.mu * lre.project_unexcited(th)
        rhs *= self.dt
        rhs += th
        th[:] = lre.solve_shifted(self.dt * self._composite_gain, rhs)
        return th

    def _weighted_semi_implicit_step(
        self, tracking_term: np.ndarray, lre: LinearRegressionEquation
    ) -> np.ndarray:
        """Semi-implicit step with Remark 7's reconstructed LRE ``(Z_s, W_s)``."""
        th = self.theta_hat
        v, s = lre.eigenvectors, self.direction_weights(lre)
        rhs = v @ (s * (v.T @ lre.Z))
        rhs *= self._composite_gain
        rhs += tracking_term
        if lre.rank < lre.n_params:
            rhs -= self.config.mu * lre.project_unexcited(th)
        rhs *= self.dt
        rhs += th
        shift = self.dt * self._composite_gain * s * lre.eigenvalues
        th[:] = v @ ((v.T @ rhs) / (1.0 + shift))
        return th
