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

    Args:
        eigenvalues: (p,) eigenvalues λ_k of W.
        regressor_max_eigenvalue: ``λ_max(Φ Φᵀ)`` of the current sample.
        sigma_min: σ_min.
        sigma_max: σ_max (> σ_min).

    Returns:
        (p,) β(λ_k) [1/s · units of W]: 0 for ``λ_k ≤ σ_min``, ``λ_max(ΦΦᵀ)`` for
        ``λ_k ≥ σ_max``, linear in between.
    """
    center = 0.5 * (sigma_max + sigma_min)
    width = 0.5 * (sigma_max - sigma_min)
    sat = np.clip((eigenvalues - center) / width, -1.0, 1.0)
    return 0.5 * regressor_max_eigenvalue * (sat + 1.0)


class SpectralForgetting(LinearRegressionEquation):
    """The paper's LRE with independent forgetting factors β(λ_k) per eigen-direction.

    Attributes:
        forgetting_rates: (p,) β(λ_k) used in the last step, per eigenvector of the W it
            forgot from (for logging).
    """

    name = "spectral"

    def _check_config(self) -> None:
        self.forgetting_rates = np.zeros(self.n_params)
        self._ratio = np.zeros(self.n_params)

    def _forget(self, regressor: np.ndarray) -> None:
        """Subtract ``Σ_k d_k E_k`` from W and ``Σ_k d_k/λ_k E_k Z`` from Z."""
        lam = self.eigenvalues
        smin = self.config.sigma_min
        active = lam > smin
        if not active.any():
            self.forgetting_rates[:] = 0.0
            return
        beta = forgetting_factor(
            lam, regressor_gram_max_eigenvalue(regressor), smin, self.config.sigma_max
        )
        self.forgetting_rates = beta
        decrement = np.minimum(self.dt * beta, np.maximum(lam - smin, 0.0))
        ratio = self._ratio
        ratio[:] = 0.0
        np.divide(decrement, lam, out=ratio, where=active)
        v = self.eigenvectors
        self._W -= (v * decrement) @ v.T
        self._Z -= v @ (ratio * (v.T @ self._Z))
