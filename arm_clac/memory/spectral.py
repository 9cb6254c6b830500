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
every step: ``λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(Φ_j Φ_jᵀ)`` (Weyl's inequality).

**Frozen eigenbasis** (``estimator.eigen_period = N > 1``). V is W's eigenbasis at the last
decomposition and ``q_k = v_kᵀ W v_k`` are the Rayleigh quotients (W is no longer diagonal
in V). The form above would then break ``Z = W θ``: its Z decrement ``V diag(d/q) Vᵀ W θ``
equals its W decrement ``V diag(d) Vᵀ θ`` only if ``Vᵀ W V`` is diagonal. Instead, with
``u_k = W v_k`` for the forgotten directions S (``q_k > σ_min``) and
``a_k = d_k / q_k²`` (d_k as above, from q_k)::

    W ← W − W A W,   Z ← Z − W A Z,   A = Σ_{k∈S} a_k v_k v_kᵀ,

(``W A W = Σ a_k u_k u_kᵀ``, ``W A Z = Σ a_k u_k v_kᵀ Z``), the same left factor
``I − W A`` on W and Z, so ``Z − W θ`` is unchanged by forgetting (exactly, like
``directional``); W stays exactly symmetric; and where V is exact
(``u_k = q_k v_k``) it is the form above. With ``t = Σ_k a_k q_k = Σ_k d_k/q_k``,
``W − W A W = W^½ (I − W^½ A W^½) W^½ ⪰ (1 − t) W`` (``λ_max(W^½AW^½) ≤ tr = t``), so A
is scaled by ``1/t`` whenever ``t > 1``: W stays positive semidefinite for every N and N[W]
is never changed by forgetting. Cost ``O(p² |S|)`` per period instead of the eigh's.
Bounds: forgetting never increases W (``W A W ⪰ 0``), so between two decompositions
``λ_max`` grows by at most ``N dt max λ_max(Φ Φᵀ)`` (proved); tested at each recomputation
on the paper's arm and the three-link arm with exact data (not proved):
``λ_max(W) ≤ σ_max + (N + 1) dt max λ_max(Φ Φᵀ)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.linalg import dot, matmul, matvec
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, extra, frozen, lre_views


@dataclass(frozen=True)
class SpectralConfig:
    """Settings of the ``spectral`` memory (``[estimator.spectral]``; the paper's values).

    Attributes:
        sigma_min: σ_min: directions with ``λ ≤ σ_min`` are never forgotten. Units of W.
        sigma_max: σ_max: eigenvalues at or above it are forgotten at the full rate
            ``λ_max(Φ Φᵀ)``, which keeps them ≤ σ_max (Theorem 1 (ii)). Units of W.
    """

    sigma_min: float = 5.0
    sigma_max: float = 10.0

    def __post_init__(self) -> None:
        check_positive("estimator.spectral.sigma_min", self.sigma_min)
        check_positive("estimator.spectral.sigma_max", self.sigma_max)
        if self.sigma_min >= self.sigma_max:
            raise ConfigError(
                f"estimator.spectral.sigma_min must be < estimator.spectral.sigma_max, got "
                f"sigma_min={self.sigma_min!r} >= sigma_max={self.sigma_max!r}"
            )


@kernel
def gram_max_eigenvalue(phi: np.ndarray) -> float:
    """``λ_max(Φ Φᵀ)`` of a (p, m) regressor via the smaller Gram matrix (no eigh of W).

    Closed forms for ``min(p, m) ≤ 2``, else ``eigh`` of the min(p, m)² Gram matrix (the
    LAPACK routine W's decomposition compiles anyway).
    """
    rows, cols = phi.shape
    a = phi if cols <= rows else phi.T
    size = a.shape[1]
    gram = np.zeros((size, size))
    for i in range(size):
        for j in range(i, size):
            total = 0.0
            for r in range(a.shape[0]):
                total += a[r, i] * a[r, j]
            gram[i, j] = total
            gram[j, i] = total
    if size == 1:
        return gram[0, 0]
    if size == 2:
        x, y, z = gram[0, 0], gram[0, 1], gram[1, 1]
        return 0.5 * (x + z) + math.hypot(0.5 * (x - z), y)
    return np.linalg.eigh(gram)[0][-1]


@kernel
def rate(lam: float, gram_max: float, sigma_min: float, inverse_band: float) -> float:
    """The paper's β(λ) (eq. forgetting) of one eigenvalue.

    ``λ_max(ΦΦᵀ)/2 · (sat((λ − c)/w) + 1)`` for ``λ > σ_min``, 0 otherwise, computed as
    ``λ_max(ΦΦᵀ) · min(max(λ − σ_min, 0) / (σ_max − σ_min), 1)`` [1/s · units of W]
    (``inverse_band = 1/(σ_max − σ_min)``).
    """
    return gram_max * min(max(lam - sigma_min, 0.0) * inverse_band, 1.0)


@kernel
def forgetting_factor(
    lam: np.ndarray, gram_max: float, sigma_min: float, sigma_max: float
) -> np.ndarray:
    """:func:`rate` of every eigenvalue: (p,) β(λ_k).

    0 for ``λ_k ≤ σ_min``, ``λ_max(ΦΦᵀ)`` for ``λ_k ≥ σ_max``, linear in between.
    """
    out = np.empty_like(lam)
    for i in range(lam.shape[0]):
        out[i] = rate(lam[i], gram_max, sigma_min, 1.0 / (sigma_max - sigma_min))
    return out


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Subtract ``Σ_k d_k E_k`` from W and ``Σ_k d_k/λ_k E_k Z`` from Z, then accumulate."""
    w, z, lam, v = lre_views(state, params)[:4]
    dt, sigma_min, sigma_max = params[1], params[BASE_PARAMS], params[BASE_PARAMS + 1]
    beta = extra(state, params)
    p = lam.shape[0]
    if frozen(params):
        forget_frozen(w, z, lam, v, phi, beta, dt, sigma_min, sigma_max)
    elif lam[-1] <= sigma_min:  # ascending: nothing to forget
        beta[:] = 0.0
    else:
        gram_max, inverse_band = gram_max_eigenvalue(phi), 1.0 / (sigma_max - sigma_min)
        scaled = np.empty((p, p))
        ratio = np.empty(p)
        for k in range(p):
            beta[k] = rate(lam[k], gram_max, sigma_min, inverse_band)
            decrement = min(dt * beta[k], max(lam[k] - sigma_min, 0.0))
            # decrement is 0 wherever λ ≤ σ_min: dividing by max(λ, σ_min) > 0 divides
            # exactly the eigenvalues λ > σ_min by themselves and never touches a zero one.
            ratio[k] = decrement / max(lam[k], sigma_min)
            for i in range(p):
                scaled[i, k] = v[i, k] * decrement
        forgotten = matmul(scaled, v.T)  # V diag(d) Vᵀ
        projected = matvec(v.T, z)
        for k in range(p):
            projected[k] *= ratio[k]
        forgotten_z = matvec(v, projected)  # V diag(d/λ) Vᵀ Z
        for i in range(p):
            z[i] -= forgotten_z[i]
            for j in range(p):
                w[i, j] -= forgotten[i, j]
    accumulate(state, params, phi, dz)


@kernel
def forget_frozen(
    w: np.ndarray,
    z: np.ndarray,
    lam: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    beta: np.ndarray,
    dt: float,
    sigma_min: float,
    sigma_max: float,
) -> None:
    """``W −= W A W``, ``Z −= W A Z`` in the frozen basis V; λ (the quotients) updated exactly.

    ``λ_k −= Σ_{j∈S} a_j (u_jᵀ v_k)²``, the change of ``v_kᵀ W v_k`` (module docstring).
    """
    p = lam.shape[0]
    chosen = np.empty(p, np.int64)
    n = 0
    for k in range(p):
        beta[k] = 0.0
        if lam[k] > sigma_min:
            chosen[n] = k
            n += 1
    if n == 0:
        return
    gram_max, inverse_band = gram_max_eigenvalue(phi), 1.0 / (sigma_max - sigma_min)
    u = np.empty((p, n))  # u_j = W v_k for the j-th k ∈ S
    for i in range(p):
        for j in range(n):
            total = 0.0
            for c in range(p):
                total += w[i, c] * v[c, chosen[j]]
            u[i, j] = total
    weight = np.empty(n)  # a_k
    vz = np.empty(n)  # v_kᵀ Z
    trace = 0.0  # t = Σ a_k q_k
    for j in range(n):
        k = chosen[j]
        q = dot(v[:, k], u[:, j])
        beta[k] = rate(q, gram_max, sigma_min, inverse_band)
        decrement = min(dt * beta[k], max(q - sigma_min, 0.0))
        weight[j] = decrement / (max(q, sigma_min) * max(q, sigma_min))  # 0 unless q > σ_min
        trace += weight[j] * q
        vz[j] = dot(v[:, k], z)
    scale = 1.0 / trace if trace > 1.0 else 1.0  # keep W − W A W ⪰ (1 − t) W ⪰ 0
    scaled = np.empty((p, n))  # U diag(a)
    for j in range(n):
        weight[j] *= scale
        for i in range(p):
            scaled[i, j] = u[i, j] * weight[j]
    forgotten = matmul(scaled, u.T)  # W A W
    for i in range(p):
        z[i] -= dot(scaled[i], vz)
        for j in range(p):
            w[i, j] -= forgotten[i, j]
    overlap = matmul(u.T, v)  # u_jᵀ v_k
    for k in range(p):
        total = 0.0
        for j in range(n):
            total += weight[j] * overlap[j, k] * overlap[j, k]
        lam[k] -= total


@register_memory
class SpectralForgetting(Memory):
    """The paper's LRE with independent forgetting factors β(λ_k) per eigen-direction.

    Attributes:
        forgetting_rates: (p,) β(λ_k) of the last step, per eigenvector of the W it forgot
            from (a view of the state).
    """

    name = "spectral"
    Config = SpectralConfig
    step_kernel = step
    frozen_basis = True

    @classmethod
    def check(cls, config: SpectralConfig, dt: float, rank_threshold: float) -> None:
        """Refuse ``ε ≥ σ_min`` (forgetting could then lower the rank)."""
        cls.check_rank_kept(rank_threshold, config.sigma_min, "spectral.sigma_min", "forgetting")

    def own_params(self) -> tuple[float, ...]:
        """``σ_min, σ_max``."""
        return (self.config.sigma_min, self.config.sigma_max)

    def extra_size(self, p: int, m: int) -> int:
        """β(λ_k) of the last step."""
        return p

    @property
    def forgetting_rates(self) -> np.ndarray:
        """(p,) β(λ_k) of the last step."""
        return extra(self.state, self.params)
