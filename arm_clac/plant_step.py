"""The plant step: the explicit step of the held feedback torque, and per-joint gains keeping it.

With ``τ = −K_q e_f + Y θ̂`` held over a control period ``dt``, the filtered error's
fastest mode ``ė_f = −M⁻¹K_q e_f`` takes the step ``dt λ_max(M⁻¹K_q)`` per period (stable
below 2, :data:`arm_clac.tuning.STABILITY_LIMIT`). With a diagonal ``K_q = diag(k)``,
``M⁻¹K_q`` has the eigenvalues of the symmetric ``S = K^{1/2} M⁻¹ K^{1/2}``, whose
eigenvectors say which joints carry a mode.

:func:`limit_gains` lowers only the gains of the joints that carry a mode beyond the
target, instead of one factor for every joint: at each iteration, the worst mode over the
sampled postures (eigenvalue λ, unit eigenvector v of S) has the step ``h = dt λ``; when
``h`` exceeds the target ``h*``, every joint's gain is multiplied by
``(h*/h)^{v_i² / max_j v_j²}``: the joint that carries most of the mode by the whole
``h*/h``, a joint outside it by nearly 1. A mode on one joint is then met in one step, a
mode shared equally by every joint by the one common factor (the former global rule).
Gains only fall, so the result is at or below the requested ones; after
:data:`MAX_ITERATIONS` a common factor meets the target exactly. The rule depends only
on ``S``, so it is unchanged when masses and gains scale together (all masses × 100:
the same factors).
"""

from __future__ import annotations

import numpy as np

MAX_ITERATIONS = 200
"""Per-joint iterations of :func:`limit_gains` before the common factor closes the gap."""

TOLERANCE = 1e-9
"""Relative excess of the target the per-joint iteration stops at."""


def inverse_masses(masses: np.ndarray) -> np.ndarray:
    """(T, n, n) ``M⁻¹`` of each sampled (T, n, n) mass matrix, symmetrised [1/(kg·m²)]."""
    inv = np.linalg.inv(np.asarray(masses, dtype=float))
    return 0.5 * (inv + np.swapaxes(inv, 1, 2))


def worst_mode(inverse: np.ndarray, k_q: np.ndarray) -> tuple[float, np.ndarray]:
    """``max_t λ_max(M_t⁻¹ K_q)`` [1/s] and the unit eigenvector (n,) of ``S`` at that ``t``.

    Args:
        inverse: (T, n, n) ``M⁻¹`` along the reference (:func:`inverse_masses`).
        k_q: (n,) positive diagonal of K_q [N·m·s/rad].
    """
    root = np.sqrt(np.asarray(k_q, dtype=float))
    eig, vec = np.linalg.eigh(inverse * np.outer(root, root))
    t = int(np.argmax(eig[:, -1]))
    return float(eig[t, -1]), vec[t, :, -1]


def limit_gains(
    inverse: np.ndarray, k_q: np.ndarray, dt: float, target: float
) -> tuple[np.ndarray, float]:
    """The gains at or below ``k_q`` whose plant step ``dt max_t λ_max(M⁻¹K_q)`` is ≤ ``target``.

    Args:
        inverse: (T, n, n) ``M⁻¹`` along the reference (:func:`inverse_masses`).
        k_q: (n,) requested gains [N·m·s/rad or N·s/m].
        dt: Control period [s].
        target: Largest plant step allowed (``tuning.feedback_margin``).

    Returns:
        The (n,) gains (module docstring) and their plant step.
    """
    k = np.array(k_q, dtype=float)
    for _ in range(MAX_ITERATIONS):
        lam, v = worst_mode(inverse, k)
        step = dt * lam
        if step <= target * (1.0 + TOLERANCE):
            return k, step
        weight = v**2 / np.max(v**2)
        k = k * (target / step) ** weight
    lam, _ = worst_mode(inverse, k)
    if dt * lam > target:
        k = k * (target / (dt * lam))
    return k, dt * worst_mode(inverse, k)[0]
