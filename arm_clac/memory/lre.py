"""The LRE state of every memory and the kernels that update it: ``Z = W θ`` accumulating.

A memory collects the excitation of a regression ``y = Φᵀ θ`` (``Φ``: (p, m) regressor,
``y``: (m,) output, ``θ``: (p,) unknown parameters) into the pair (paper §II-B)::

    Z(t) = W(t) θ,        Ż = Φ y − (forgetting of Z),   Ẇ = Φ Φᵀ − (forgetting of W),

with ``Z(0) = 0``, ``W(0) = 0``. Memories differ only in the forgetting, which is applied to
Z and W *consistently*, so ``Z − W θ`` stays at round-off whenever every sample is exact.

**State.** One float64 vector per memory (cheap to pass to a compiled kernel), sliced by
:func:`lre_views` into W (p, p), Z (p), the eigenvalues λ (p, ascending) and eigenvectors V
(p, p) of W, the unexcited mask (p; 1 where ``λ < ε``) and two counters (rank, steps),
followed by the memory's own entries (:func:`extra`). Its parameters are one float64 vector
too: ``[p, dt, ε, N, <the memory's own>]``.

**Frozen eigenbasis** (``estimator.eigen_period = N > 1``, opt-in; N = 1 is the exact path
below, unchanged). The ``eigh`` runs every N periods only; in between V is kept and λ holds
the Rayleigh quotients ``λ_k = v_kᵀ W v_k`` (in the frozen basis W is no longer diagonal),
updated by each step's exact change of W (O(p² m) for the information, the forgetting's own
amount), so no O(p³) work is needed for them. W and Z are still updated every period; the
mask is ``λ_k < ε`` (λ unordered). A memory that supports it sets ``frozen_basis = True``.

**Step.** A memory's kernel ``step(state, params, phi, dz)`` advances one period ``dt`` with
the sample ``Φ`` held over it and the already integrated increment ``dz`` of Z's information
term (``dt Φ y``, or Remark 1's "integration by substitution"): it subtracts its forgetting
(computed from the eigendecomposition of the *current* W; it never divides by an eigenvalue
that may be zero), then calls :func:`accumulate` — ``W += dt Φ Φᵀ``, ``Z += dz`` (forward
Euler), W symmetrised exactly, and the period's single ``eigh`` — and may act on the fresh
decomposition afterwards (periodic attenuation). That one decomposition serves everything
that needs one: the next forgetting, the rank, W⊥, the law, the recording.

Repeated eigenvalues need no grouping: the forgetting depends on the eigenvalue only, so
applying it eigenvector by eigenvector equals applying it through the spectral projectors
``E_k`` of each distinct eigenvalue (paper Lemma 1). The memory is plain NumPy and Numba: it
never imports MuJoCo, Pinocchio or Rerun, so Cases A, B and C share it.
"""

from __future__ import annotations

import math

import numpy as np

from arm_clac.jit import inlined, kernel
from arm_clac.linalg import matvec

BASE_PARAMS = 4
"""Entries of every memory's parameter vector before its own: ``p, dt, ε, N``.

N is ``estimator.eigen_period``: W's eigendecomposition is recomputed every N periods."""


@kernel
def base_size(p: int) -> int:
    """Length of the common part of a memory's state vector for ``p`` parameters."""
    return 2 * p * p + 3 * p + 2


@inlined
def lre_views(state: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, ...]:
    """Views ``(W, Z, λ, V, mask, counters)`` of a memory's state vector (shared memory).

    ``counters[0]`` is rank W (eigenvalues ``≥ ε``), ``counters[1]`` the steps taken.
    """
    p = int(params[0])
    w = state[: p * p].reshape((p, p))
    z = state[p * p : p * p + p]
    lam = state[p * p + p : p * p + 2 * p]
    v = state[p * p + 2 * p : 2 * p * p + 2 * p].reshape((p, p))
    mask = state[2 * p * p + 2 * p : 2 * p * p + 3 * p]
    counters = state[2 * p * p + 3 * p : 2 * p * p + 3 * p + 2]
    return w, z, lam, v, mask, counters


@inlined
def extra(state: np.ndarray, params: np.ndarray) -> np.ndarray:
    """The memory's own entries of its state vector (after :func:`lre_views`')."""
    return state[base_size(int(params[0])) :]


@kernel
def project_unexcited(v: np.ndarray, mask: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``W⊥ x = V diag(mask) Vᵀ x``: the part of ``x`` in the unexcited subspace N[W]."""
    return matvec(v, mask * matvec(v.T, x))


@kernel
def decompose(w: np.ndarray, lam: np.ndarray, v: np.ndarray) -> None:
    """The period's single ``eigh`` of W into λ (ascending) and V.

    LAPACK is not called on a non-finite W: λ and V become NaN (the loop stops on it).
    """
    p = w.shape[0]
    for i in range(p):
        for j in range(p):
            if not math.isfinite(w[i, j]):
                lam[:] = math.nan
                v[:, :] = math.nan
                return
    lam_new, v_new = np.linalg.eigh(w)
    for i in range(p):
        lam[i] = lam_new[i]
        for j in range(p):
            v[i, j] = v_new[i, j]


@kernel
def update_rank(lam: np.ndarray, mask: np.ndarray, counters: np.ndarray, threshold: float) -> None:
    """Rank and unexcited mask from the ascending eigenvalues (``λ < ε``: unexcited)."""
    n_unexcited = 0  # λ ascending (NaN, from a non-finite W, counts as excited)
    while n_unexcited < lam.shape[0] and lam[n_unexcited] < threshold:
        n_unexcited += 1
    for i in range(lam.shape[0]):
        mask[i] = 1.0 if i < n_unexcited else 0.0
    counters[0] = lam.shape[0] - n_unexcited


@kernel
def update_rank_unordered(
    lam: np.ndarray, mask: np.ndarray, counters: np.ndarray, threshold: float
) -> None:
    """Rank and unexcited mask from eigenvalue estimates in any order (``λ_k < ε``: unexcited)."""
    n_unexcited = 0
    for i in range(lam.shape[0]):
        mask[i] = 1.0 if lam[i] < threshold else 0.0
        n_unexcited += int(mask[i])
    counters[0] = lam.shape[0] - n_unexcited


@kernel
def track_information(lam: np.ndarray, v: np.ndarray, phi: np.ndarray, step: float) -> None:
    """``λ_k += step ‖Φᵀ v_k‖²``: the Rayleigh quotients ``v_kᵀ W v_k`` after ``W += step Φ Φᵀ``."""
    p, m = phi.shape
    for k in range(p):
        total = 0.0
        for r in range(m):
            projected = 0.0
            for i in range(p):
                projected += v[i, k] * phi[i, r]
            total += projected * projected
        lam[k] += step * total


@inlined
def decomposes(params: np.ndarray, counters: np.ndarray) -> bool:
    """Whether the step just counted recomputes W's eigendecomposition (steps 1, N + 1, …)."""
    period = params[3]
    return period == 1.0 or (counters[1] - 1.0) % period == 0.0


@inlined
def frozen(params: np.ndarray) -> bool:
    """Whether the memory runs with a frozen eigenbasis between decompositions (N > 1)."""
    return params[3] != 1.0


@kernel
def symmetrise(w: np.ndarray) -> None:
    """``W ← (W + Wᵀ)/2``, exactly symmetric (``(a + b)/2`` is the same float as ``(b + a)/2``)."""
    for i in range(w.shape[0]):
        for j in range(i + 1, w.shape[0]):
            mean = (w[i, j] + w[j, i]) * 0.5
            w[i, j] = mean
            w[j, i] = mean


@kernel
def add_information(
    w: np.ndarray, z: np.ndarray, phi: np.ndarray, dz: np.ndarray, step: float, sign: float
) -> None:
    """``W += step Φ Φᵀ``, ``Z += sign dz`` — one sample's information (no eigh).

    With ``step = −dt``, ``sign = −1`` it removes exactly (bit for bit) what ``step = dt``,
    ``sign = 1`` added for the same sample: ``(−dt)·x = −(dt·x)`` (a window's leaving sample).
    """
    p, m = phi.shape
    for i in range(p):
        for j in range(p):
            total = 0.0
            for r in range(m):
                total += phi[i, r] * phi[j, r]
            w[i, j] += step * total
        z[i] += sign * dz[i]


@kernel
def accumulate(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """``W += dt Φ Φᵀ``, ``Z += dz``, W symmetrised, one step counted, then eigh and rank.

    With N > 1 (``params[3]``) the eigh runs on steps 1, N + 1, 2N + 1, …; in between V is
    kept and λ holds the Rayleigh quotients ``v_kᵀ W v_k`` (the forgetting updated them,
    :func:`track_information` adds the period's information), in no particular order.
    """
    w, z, lam, v, mask, counters = lre_views(state, params)
    add_information(w, z, phi, dz, params[1], 1.0)
    symmetrise(w)
    counters[1] += 1.0
    if decomposes(params, counters):
        decompose(w, lam, v)
        update_rank(lam, mask, counters, params[2])
    else:
        track_information(lam, v, phi, params[1])
        update_rank_unordered(lam, mask, counters, params[2])


@kernel
def forget_uniformly(state: np.ndarray, params: np.ndarray, keep: float) -> None:
    """``W ← keep·W``, ``Z ← keep·Z`` (and, frozen, the quotients ``v_kᵀ W v_k`` with them).

    One factor on the whole LRE (``keep = 1 − β dt`` for a rate β [1/s]), so ``Z = W θ``
    is kept exactly; with a frozen eigenbasis the Rayleigh quotients scale the same way.
    """
    w, z, lam = lre_views(state, params)[:3]
    w *= keep
    z *= keep
    if frozen(params):
        lam *= keep
