"""``directional``: Kulhavý–Zarrop directional forgetting (forget only where data arrive).

Kulhavý & Zarrop, "On a general concept of forgetting", Int. J. Control 58(4), 1993, and
Kulhavý, "Restricted exponential forgetting in real-time identification", Automatica 23(5),
1987. With the filtered regressor Φ (p, m) of the period, the continuous form is::

    Ẇ = −β W Φ (Φᵀ W Φ)⁻¹ Φᵀ W + Φ Φᵀ,      Ż = −β W Φ (Φᵀ W Φ)⁻¹ Φᵀ Z + Φ y,

the same linear operator ``L = β W Φ (Φᵀ W Φ)⁻¹ Φᵀ`` on W and Z, so ``Z − W θ`` obeys
``d/dt (Z − W θ) = −L (Z − W θ)`` and stays zero for exact data. In the covariance
``P = W⁻¹`` the forgetting is ``Ṗ = β Φ (Φᵀ W Φ)⁻¹ Φᵀ``: P grows only inside span Φ, and
information about directions the data do not touch is kept. (For W block-diagonal over
``S ⊕ S⊥`` with Φ in S, the S⊥ block of W is left exactly as it was.)

**Regularisation.** ``Φᵀ W Φ`` is singular when Φ is rank-deficient, zero, or lies in N[W],
and the unregularised forgetting is scale-free in Φ: a regressor of vanishing size still
forgets its direction at the full rate β (and one almost inside N[W] forgets the excited
directions W Φ at the full rate). We use a Tikhonov term δ::

    F = W Φ (Φᵀ W Φ + δ I_m)⁻¹ Φᵀ W = W^½ Π_δ W^½,    Π_δ = A (Aᵀ A + δ I)⁻¹ Aᵀ,
    A = W^½ Φ,

whose eigenvalues ``s_i² / (s_i² + δ)`` (``s_i²``: eigenvalues of ``Φᵀ W Φ``) lie in
[0, 1): the rate along a data direction is ``β s²/(s² + δ)``, the full β once ``Φᵀ W Φ ≫
δ`` and ~0 as Φ → 0 or Φ → N[W]. ``Φᵀ W Φ + δ I`` is always positive definite (a Cholesky
factorisation, no pivoting needed). For a scalar direction with ``|Φ| = φ`` the eigenvalue
along it settles at ``(φ² + √(φ⁴ + 4 β δ)) / (2 β)``: φ²/β (uniform's) for a strong
regressor, ``√(δ/β)`` in the limit of a weak one. δ has the units of ``W·|Φ|²``.

**Discretisation** (forward Euler over ``dt``, W's eigendecomposition ``V Λ Vᵀ`` of the
*current* W, negative round-off eigenvalues clipped to 0)::

    B = Λ₊ Vᵀ Φ,  G = Vᵀ Φ,  K = (Gᵀ B + δ I)⁻¹,  WΦ = V B,
    W ← W − β dt WΦ K (WΦ)ᵀ + dt Φ Φᵀ,     Z ← Z − β dt WΦ K Φᵀ Z + (information).

**Positivity.** ``W − β dt F = W^½ (I − β dt Π_δ) W^½ ⪰ (1 − β dt) W``, so with
``β dt < 1`` (refused otherwise) every forgotten direction keeps at least the fraction
``1 − β dt > 0`` of itself: W stays positive semidefinite, N[W] is unchanged by forgetting
and no eigenvalue crosses zero. Nothing is ever divided by an eigenvalue.

**Frozen eigenbasis** (``estimator.eigen_period > 1``): ``WΦ = W Φ`` directly (O(p² m),
no eigendecomposition needed; the positivity argument holds for any W ⪰ 0), the same
operator on W and Z, and the Rayleigh quotients ``v_kᵀ W v_k`` lose exactly
``β dt (v_kᵀ WΦ) K (v_kᵀ WΦ)ᵀ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.jit import kernel
from arm_clac.linalg import matmul
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, frozen, lre_views


@dataclass(frozen=True)
class DirectionalConfig:
    """Settings of the ``directional`` memory (``[estimator.directional]``).

    Attributes:
        forgetting_rate: β [1/s], the rate along the directions the data excite (the
            full rate when ``Φᵀ W Φ ≫ δ``). Default 5, uniform's Case A.II value.
        regularisation: δ > 0 [units of W·|Φ|²], added to ``Φᵀ W Φ``: forgetting fades
            out when ``Φᵀ W Φ ≲ δ`` (weak or unexcited data). Default 1: Case A's metrics
            barely change for δ from 1e-3 to 1e2 (the moving arm's ``Φᵀ W Φ`` is well
            above it, so the data forget at almost the full rate), while with δ = 1e4 they
            forget markedly less (λ_max(W) 63 instead of 31).
    """

    forgetting_rate: float = 5.0
    regularisation: float = 1.0

    def __post_init__(self) -> None:
        check_positive("estimator.directional.forgetting_rate", self.forgetting_rate)
        check_positive("estimator.directional.regularisation", self.regularisation)


@kernel
def spd_inverse(a: np.ndarray) -> np.ndarray:
    """Inverse of a small symmetric positive definite (m, m) matrix, by Cholesky (loops)."""
    m = a.shape[0]
    chol = np.zeros((m, m))
    for j in range(m):
        total = a[j, j]
        for k in range(j):
            total -= chol[j, k] * chol[j, k]
        chol[j, j] = math.sqrt(total)
        for i in range(j + 1, m):
            total = a[i, j]
            for k in range(j):
                total -= chol[i, k] * chol[j, k]
            chol[i, j] = total / chol[j, j]
    # inverse of the lower factor by forward substitution, then A⁻¹ = L⁻ᵀ L⁻¹
    low = np.zeros((m, m))
    for c in range(m):
        for i in range(c, m):
            total = 1.0 if i == c else 0.0
            for k in range(c, i):
                total -= chol[i, k] * low[k, c]
            low[i, c] = total / chol[i, i]
    out = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            total = 0.0
            for k in range(max(i, j), m):
                total += low[k, i] * low[k, j]
            out[i, j] = total
    return out


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Subtract ``β dt WΦ K (WΦ)ᵀ`` from W and ``β dt WΦ K Φᵀ Z`` from Z, then accumulate."""
    w, z, lam, v = lre_views(state, params)[:4]
    fraction, delta = params[BASE_PARAMS], params[BASE_PARAMS + 1]  # β dt, δ
    p, m = phi.shape
    if frozen(params):
        w_phi = matmul(w, phi)  # W Φ from W itself: V does not diagonalise W
        gram = matmul(phi.T, w_phi)  # Φᵀ W Φ + δ I
        for r in range(m):
            gram[r, r] += delta
    else:
        g = np.empty((p, m))  # Vᵀ Φ
        b = np.empty((p, m))  # Λ₊ Vᵀ Φ = Vᵀ W Φ
        for k in range(p):
            lam_k = max(lam[k], 0.0)
            for r in range(m):
                total = 0.0
                for i in range(p):
                    total += v[i, k] * phi[i, r]
                g[k, r] = total
                b[k, r] = lam_k * total
        gram = np.empty((m, m))  # Φᵀ W Φ + δ I
        for r in range(m):
            for s in range(m):
                total = delta if r == s else 0.0
                for k in range(p):
                    total += g[k, r] * b[k, s]
                gram[r, s] = total
        w_phi = np.empty((p, m))  # W Φ = V B
        for i in range(p):
            for r in range(m):
                total = 0.0
                for k in range(p):
                    total += v[i, k] * b[k, r]
                w_phi[i, r] = total
    gain = spd_inverse(gram)
    scaled = np.empty((p, m))  # β dt WΦ K
    for i in range(p):
        for s in range(m):
            total = 0.0
            for r in range(m):
                total += w_phi[i, r] * gain[r, s]
            scaled[i, s] = fraction * total
    phi_z = np.empty(m)  # Φᵀ Z
    for r in range(m):
        total = 0.0
        for i in range(p):
            total += phi[i, r] * z[i]
        phi_z[r] = total
    for i in range(p):
        total = 0.0
        for s in range(m):
            total += scaled[i, s] * phi_z[s]
        z[i] -= total
        for j in range(p):
            total = 0.0
            for s in range(m):
                total += scaled[i, s] * w_phi[j, s]
            w[i, j] -= total
    if frozen(params):  # v_kᵀ W v_k −= (v_kᵀ β dt WΦ K)(v_kᵀ WΦ)ᵀ
        left, right = matmul(v.T, scaled), matmul(v.T, w_phi)
        for k in range(p):
            total = 0.0
            for s in range(m):
                total += left[k, s] * right[k, s]
            lam[k] -= total
    accumulate(state, params, phi, dz)


@register_memory
class DirectionalForgetting(Memory):
    """LRE with Kulhavý–Zarrop directional forgetting at rate β along the data, δ-regularised."""

    name = "directional"
    Config = DirectionalConfig
    step_kernel = step
    frozen_basis = True

    @classmethod
    def check(cls, config: DirectionalConfig, dt: float, rank_threshold: float) -> None:
        """Refuse ``β dt ≥ 1`` (a forgotten direction could lose all or more of itself)."""
        cls.check_rate(config.forgetting_rate, dt)

    def own_params(self) -> tuple[float, ...]:
        """``β dt``, δ."""
        return (self.config.forgetting_rate * self.dt, self.config.regularisation)
