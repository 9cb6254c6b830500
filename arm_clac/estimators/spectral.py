"""``spectral``: independent forgetting per eigen-direction (the paper, eqs. Z, W, forgetting).

With ``W = Σ_k λ_k E_k`` (spectral projectors E_k, Lemma 1)::

    Ż = Φ y − Σ_k β(λ_k)/λ_k E_k Z,     Ẇ = Φ Φᵀ − Σ_k β(λ_k) E_k,

    β(λ) = 0                                          if λ ≤ σ_min,
    β(λ) = λ_max(Φ Φᵀ)/2 · (sat((λ − c)/w) + 1)       otherwise,
    c = (σ_max + σ_min)/2,  w = (σ_max − σ_min)/2.

Weak directions (λ ≤ σ_min) are never forgotten, strong ones are forgotten at up to
``λ_max(Φ Φᵀ)``, which bounds every eigenvalue by σ_max (Theorem 1 (ii)).

Discretisation (forward Euler over one period ``dt``, E_k frozen): the decrement of each
eigenvalue is ``d_k = min(dt β(λ_k), λ_k − σ_min)`` for ``λ_k > σ_min`` and 0 otherwise::

    W ← W − V diag(d) Vᵀ + dt Φ Φᵀ,     Z ← Z − V diag(d/λ) Vᵀ Z + (information).

The limit ``λ_k − σ_min`` is the continuous-time fact that forgetting stops at σ_min; it is
only active when ``dt λ_max(Φ Φᵀ) > σ_max − σ_min`` (where a plain Euler step of the
forgetting would overshoot below σ_min) and keeps W positive semidefinite and its rank
non-decreasing for any ``dt``. Only eigenvalues ``> σ_min > 0`` are divided by. Bound after
every step: ``λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(Φ_j Φ_jᵀ)`` (Weyl's inequality:
eigenvalues ≥ σ_max lose exactly what the new sample can add).
"""

from __future__ import annotations

import numpy as np

from arm_clac.estimators.base import LinearRegressionEquation, regressor_gram_max_eigenvalue


def forgetting_factor(
    eigenvalues: np.ndarray, regressor_max_eigenvalue: float, sigma_min: float, sigma_max: float
) -> np.ndarray:
    """The paper's forgetting factor β(λ_k) (eq. forgetting), vectorised.

    ``λ_max(ΦΦᵀ)/2 · (sat((λ − c)/w) + 1)`` for ``λ > σ_min``, 0 otherwise, computed in the
    equivalent form ``λ_max(ΦΦᵀ) · min(max((λ − σ_min)/(σ_max − σ_min), 0), 1)``
    (``(λ − c)/w + 1 = (λ − σ_min)/w`` and ``2w = σ_max − σ_min``).

    Args:
        eigenvalues: (p,) eigenvalues λ_k of W.
        regressor_max_eigenvalue: ``λ_max(Φ Φᵀ)`` of the current sample.
        sigma_min: σ_min.
        sigma_max: σ_max (> σ_min).

    Returns:
        (p,) β(λ_k) [1/s · units of W]: 0 for ``λ_k ≤ σ_min``, ``λ_max(ΦΦᵀ)`` for
        ``λ_k ≥ σ_max``, linear in between.
    """
    excess = np.maximum(eigenvalues - sigma_min, 0.0)
    return regressor_max_eigenvalue * np.minimum(excess / (sigma_max - sigma_min), 1.0)


class SpectralForgetting(LinearRegressionEquation):
    """The paper's LRE with independent forgetting factors β(λ_k) per eigen-direction.

    Attributes:
        forgetting_rates: (p,) β(λ_k) used in the last step, per eigenvector of the W it
            forgot from (for logging).
    """

    name = "spectral"

    def _check_config(self) -> None:
        self.forgetting_rates = np.zeros(self.n_params)
        self._inv_band = 1.0 / (self.config.sigma_max - self.config.sigma_min)

    def _forget(self, regressor: np.ndarray) -> None:
        """Subtract ``Σ_k d_k E_k`` from W and ``Σ_k d_k/λ_k E_k Z`` from Z."""
        lam = self.eigenvalues
        smin = self.config.sigma_min
        if lam[-1] <= smin:  # ascending: nothing to forget
            self.forgetting_rates = np.zeros(self.n_params)
            return
        gram_max = regressor_gram_max_eigenvalue(regressor)
        excess = lam - smin
        np.maximum(excess, 0.0, out=excess)
        beta = np.minimum(excess * self._inv_band, 1.0)
        beta *= gram_max
        self.forgetting_rates = beta
        decrement = np.minimum(self.dt * beta, excess)
        # decrement is 0 wherever λ ≤ σ_min, so dividing by max(λ, σ_min) > 0 divides
        # exactly the eigenvalues λ > σ_min by themselves and never touches a zero one.
        ratio = decrement / np.maximum(lam, smin)
        v = self.eigenvectors
        self._W -= (v * decrement) @ v.T
        self._Z -= v @ (ratio * (v.T @ self._Z))
