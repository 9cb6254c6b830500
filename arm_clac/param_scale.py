"""Parameters measured in units of their own size on the probe (``tuning.parameter_scale``).

In the physical base parameters (kg, kg·m, kg·m², N·m·s/rad) the columns of the filtered
regressor ``Φ_f`` differ by orders of magnitude: a light distal link moves little torque,
so its parameters' directions of ``W`` are small, fall below the rank threshold ε, and
an estimator treats them as unexcited although the reference excites them. On the ten 6-
and 7-joint arms of ``experiments/arms_panel.toml`` 28–38 of the probe Gram's 42–62
eigenvalues lie below ``10⁻³ λ_max`` in physical units (condition numbers 6e5–2e13),
1–5 after the scaling below with δ = 0 (condition numbers 1e3–6e4).

With ``tuning.parameter_scale = "probe"`` every parameter is measured in units of its own
size, the diagonal (Jacobi) scaling of the probe Gram ``Ḡ = (1/T) ∫ Φ_f Φ_fᵀ dt``
(:class:`arm_clac.probe.Probe`, the reference tracked exactly):

    s_j = (Ḡ_jj + δ max_k Ḡ_kk)^(-1/2),    θ_s = θ / s,    Y_s = Y diag(s),

so ``Y_s θ_s = Y θ`` (the plant and the torque are unchanged) and every diagonal entry of
the scaled Gram is at most 1. δ (``tuning.scale_floor``, default 0.01) caps the gain of a
column the probe barely moves at ``δ^(-1/2)`` = 10 times the largest column's. Measured
on the panel (explicit update, 20 s): at δ = 0 spectral diverges on Kinova, UR10 and
SO-100, with ``W`` far beyond the σ_max the derived ``k_θ`` assumes; at 0.01 on UR10 only
(``docs/how-to/any-arm.md``). The gains are then derived in the scaled parameters
(:func:`arm_clac.tuning.tune`), and every figure of θ (``‖θ̃‖``, ``θ̂`` in the viewer,
``initial.theta_hat0``) is in them: without the floor, ``θ_s,j = θ_j sqrt(Ḡ_jj)`` is the
RMS torque [N·m] that parameter moves on the probe.
"""

from __future__ import annotations

import numpy as np


def probe_scale(gram: np.ndarray, floor: float) -> np.ndarray:
    """``s_j = (Ḡ_jj + δ max_k Ḡ_kk)^(-1/2)`` (p,) of the probe's mean Gram matrix.

    Args:
        gram: (p, p) ``Ḡ`` of the unscaled parameters (:attr:`arm_clac.probe.Probe.gram`)
            [units of W per s].
        floor: δ (``tuning.scale_floor``), ≥ 0.

    Returns:
        The column scale, positive and finite (a column the probe does not move at all
        gets the floor's scale, or 1 when every column is zero).
    """
    mean_square = np.diag(gram)  # Ḡ_jj
    floored = mean_square + floor * float(mean_square.max())
    positive = floored > 0
    scale = np.ones_like(floored)
    scale[positive] = floored[positive] ** -0.5
    if not positive.all() and positive.any():
        scale[~positive] = scale[positive].max()
    return scale
