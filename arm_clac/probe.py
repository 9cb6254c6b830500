"""The open-loop probe: the reference tracked exactly, through the controller's filter.

Along ``reference`` sampled at ``dt`` (``k = 0 … steps − 1``), ``Y = Y(q_r, q̇_r, q̇_r, q̈_r)``
is the regressor of perfect tracking and ``Φ_f`` is ``Yᵀ`` through the regression filter
``a/(s+a)`` (paper eq. LPFs). What it excites is the mean Gram matrix
``Ḡ = (1/T) Σ_k Φ_f Φ_fᵀ dt`` [units of W per s] with ``T = steps · dt``, what it needs
the peak feed-forward torque ``max_k |Y θ|`` [N·m]. :func:`arm_clac.tuning.tune` derives
the gains from it, :func:`arm_clac.param_scale.probe_scale` the parameter scale, and
:func:`arm_clac.task_metrics.task_excitation` a task's rank and condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm_clac.filters import LowPassFilter
from arm_clac.reference import Reference
from arm_clac.regressor import Regressor


def filtered_gram(
    regressor: Regressor, reference: Reference, dt: float, steps: int, filter_bandwidth: float
) -> tuple[np.ndarray, np.ndarray]:
    """``Σ_k Φ_f Φ_fᵀ`` and ``max_k |Y θ|`` along ``reference`` tracked exactly.

    Over the samples ``k = 0 … steps − 1`` at ``dt``: ``Y = Y(q_r, q̇_r, q̇_r, q̈_r)`` (the
    regressor of perfect tracking), ``Φ_f`` = ``Yᵀ`` through the filter ``a/(s+a)``.

    Returns:
        The (p, p) sum (multiply by ``dt`` for ``∫ Φ_f Φ_fᵀ dt``) and the (n,) peak torque.
    """
    p = regressor.n_params
    q_r, qd_r, qdd_r = reference.evaluate_many(np.arange(steps) * dt)
    lpf = LowPassFilter(filter_bandwidth, dt, (p, q_r.shape[1]))
    gram = np.zeros((p, p))
    peak = np.zeros(q_r.shape[1])
    theta = np.asarray(regressor.theta_true, dtype=float)
    for k in range(steps):
        y = regressor.full(q_r[k], qd_r[k], qdd_r[k])
        np.maximum(peak, np.abs(y @ theta), out=peak)
        phi_f = lpf.update(y.T)
        gram += phi_f @ phi_f.T
    return gram, peak


@dataclass(frozen=True)
class Probe:
    """What the probe measured.

    Attributes:
        gram: (p, p) mean Gram matrix ``Ḡ = (1/T) Σ_k Φ_f Φ_fᵀ dt`` [units of W per s].
        peak: (n,) peak feed-forward torque ``max_k |Y θ|`` per joint [N·m or N].
        steps: Samples taken (``T = steps · dt``).
    """

    gram: np.ndarray
    peak: np.ndarray
    steps: int

    @classmethod
    def of(
        cls,
        regressor: Regressor,
        reference: Reference,
        duration: float,
        *,
        dt: float,
        filter_bandwidth: float,
    ) -> Probe:
        """Probe ``duration`` seconds of ``reference`` (at least one sample)."""
        steps = max(1, round(duration / dt))
        gram, peak = filtered_gram(regressor, reference, dt, steps, filter_bandwidth)
        return cls(gram / steps, peak, steps)

    def rescaled(self, scale: np.ndarray) -> Probe:
        """The probe in parameters scaled by ``scale`` (:meth:`Regressor.rescale`).

        ``Φ_f,s = diag(s) Φ_f`` (the filter is linear), so ``Ḡ_s = diag(s) Ḡ diag(s)``;
        the torque ``Y_s θ_s = Y θ`` is unchanged.
        """
        s = np.asarray(scale, dtype=float)
        return Probe(s[:, None] * self.gram * s[None, :], self.peak, self.steps)
