"""``periodic``: plain integration with periodic attenuation (paper Remark 3).

Between attenuation instants ``T_i = i Δt`` (i ≥ 1): ``Ż = Φ y``, ``Ẇ = Φ Φᵀ``
(eq. LRE-descrete-1). At each instant, with ``W = Σ_k λ_k E_k`` (eq. LRE-descrete-2)::

    W ← Σ_k min(λ_k, η) E_k,        Z ← Σ_k min(λ_k, η)/λ_k E_k Z,

so strong directions are cut back to η and weak ones (λ_k ≤ η) are left untouched. The
attenuation acts at the end of the first step whose end time reaches ``T_i``, on that
step's eigendecomposition (no second ``eigh``: the capped W has the same eigenvectors).
Only eigenvalues ``> η > 0`` are divided by.
"""

from __future__ import annotations

import math

import numpy as np

from arm_clac.estimators.base import LinearRegressionEquation


class PeriodicAttenuation(LinearRegressionEquation):
    """LRE with eigenvalues capped at η = ``config.eta`` every Δt = ``config.attenuation_period``.

    Attributes:
        attenuated: True when the last step ended at an attenuation instant (then every
            eigenvalue is ≤ η).
        attenuations: Number of attenuation instants passed so far.
    """

    name = "periodic"

    def _check_config(self) -> None:
        self.attenuated = False
        self.attenuations = 0
        self._next_instant = 1
        self._ratio = np.ones(self.n_params)

    @property
    def next_instant(self) -> int:
        """Index i of the next attenuation instant ``T_i = i Δt``."""
        return self._next_instant

    def restore_schedule(self, next_instant: int, attenuations: int, attenuated: bool) -> None:
        """Set the attenuation schedule's state (with :meth:`set_state`; the compiled loop)."""
        self._next_instant = int(next_instant)
        self.attenuations = int(attenuations)
        self.attenuated = bool(attenuated)

    def _forget(self, regressor: np.ndarray) -> None:
        """No forgetting between attenuation instants."""

    def _after_decomposition(self) -> None:
        """Cap the eigenvalues at η if this step ended at an attenuation instant."""
        period = self.config.attenuation_period
        # A relative slack of 1e-9 steps absorbs the round-off of steps·dt.
        t_end = self.steps * self.dt + 1e-9 * self.dt
        self.attenuated = t_end >= self._next_instant * period
        if not self.attenuated:
            return
        self.attenuations += 1
        self._next_instant = math.floor(t_end / period) + 1
        lam = self.eigenvalues
        eta = self.config.eta
        over = lam > eta
        if not over.any():
            return
        ratio = self._ratio
        ratio[:] = 1.0
        np.divide(eta, lam, out=ratio, where=over)
        v = self.eigenvectors
        self._Z[:] = v @ (ratio * (v.T @ self._Z))
        capped = np.minimum(lam, eta)
        self._W[:] = (v * capped) @ v.T
        np.add(self._W, self._W.T, out=self._W)
        self._W *= 0.5
        self.eigenvalues = capped
        self._update_masks()
